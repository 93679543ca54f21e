//! `hexapod report RUN.mcap --out DIR`: the figures, summary and page of a recording.

use std::io::IsTerminal;
use std::path::PathBuf;

use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use supervisor::analyse::report::write_report;

use crate::cli::failure::Failure;
use crate::cli::output::check_output_dir;

#[derive(Debug, Args)]
pub struct ReportArgs {
    /// A recording of `hexapod run --record` (multi-process or in-process; also one repaired
    /// by `hexapod recover`, or cut off by a killed run: its complete ticks are used).
    recording: PathBuf,
    /// Directory for the PNGs, summary.json and index.html (created if missing).
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
}

pub fn run(args: ReportArgs) -> Result<(), Failure> {
    check_output_dir(&args.out)?;
    let bar = progress_bar();
    let progress = |read: u64, total: u64| {
        bar.set_length(total);
        bar.set_position(read);
    };
    let (recording, report) = write_report(&args.recording, &args.out, &progress)?;
    bar.finish_and_clear();
    if !recording.robot_recorded {
        eprintln!("warning: {} carries no robot description; the built-in robot was assumed", args.recording.display());
    }
    if let Some(why) = &recording.cut_short {
        eprintln!("warning: the recording ends early ({why}); its {} complete ticks are reported", report.ticks);
    }
    for (file, why) in &report.skipped {
        eprintln!("skipped {file}: {why}");
    }
    println!("{} ticks read from {}", report.ticks, args.recording.display());
    for figure in &report.figures {
        println!("wrote {}", figure.display());
    }
    println!("wrote {}", report.summary.display());
    println!("wrote {}", report.page.display());
    Ok(())
}

fn progress_bar() -> ProgressBar {
    if !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(0);
    bar.set_style(
        ProgressStyle::with_template("{spinner} reading [{bar:40}] {bytes}/{total_bytes} {msg}")
            .expect("a valid template")
            .progress_chars("=> "),
    );
    bar
}

//! `hexapod recover`: rebuild the index of an unfinished recording.

use std::path::PathBuf;

use clap::Args;

use crate::cli::failure::Failure;
use crate::cli::output::check_output_path;

#[derive(Debug, Args)]
pub struct RecoverArgs {
    /// The damaged MCAP file.
    input: PathBuf,
    /// Where to write the repaired copy.
    output: PathBuf,
}

pub fn run(args: RecoverArgs) -> Result<(), Failure> {
    check_output_path(&args.output)?;
    let copied = supervisor::observe::record::recover(&args.input, &args.output)?;
    println!("recovered {copied} messages from {} into {}", args.input.display(), args.output.display());
    Ok(())
}

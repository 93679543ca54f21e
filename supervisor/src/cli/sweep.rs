//! `hexapod sweep`: many in-process runs over seeds, velocities and terrains, in parallel, and the figures
//! per speed; `hexapod sweep merge` joins shards.

use std::path::{Path, PathBuf};
use std::sync::Mutex;

use body_agent::velocity::{BodyVelocity, VelocityProfile};
use clap::{Args, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use leg_agent::rules::{Rule, RuleSwitches};
use leg_agent::workspace::load_checked_robot;
use physics_agent::Terrain;
use rayon::prelude::*;
use supervisor::run::faults::FaultSpec;
use supervisor::run::preflight::{FreeGaitBound, check_speeds, check_workspace};
use supervisor::run::supervision::LegLossPolicy;
use supervisor::sweep::{self, Shard, SweepDocument, SweepRun, SweepSpec};

use crate::cli::choices::{GaitChoice, InitChoice};
use crate::cli::failure::Failure;
use crate::cli::output::{check_output_dir, check_output_path};

#[derive(Debug, Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct SweepArgs {
    #[command(subcommand)]
    merge: Option<SweepCommand>,
    #[command(flatten)]
    sweep: Option<SweepRunArgs>,
}

#[derive(Debug, Subcommand)]
pub enum SweepCommand {
    /// Join shards (`--shard I/N` documents of one sweep) into the figures of the whole.
    Merge {
        /// The shards' JSON documents.
        #[arg(required = true)]
        shards: Vec<PathBuf>,
        #[arg(long, value_name = "FILE.json")]
        json: PathBuf,
        /// Also draw the sweep's figures into this directory.
        #[arg(long, value_name = "DIR")]
        plot: Option<PathBuf>,
    },
}

#[derive(Debug, Args)]
pub struct SweepRunArgs {
    /// How many seeds per speed.
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=100_000))]
    seeds: u64,
    /// The first seed.
    #[arg(long, default_value_t = 0)]
    seed_base: u64,
    /// Commanded speeds (m/s), comma-separated.
    #[arg(long, value_delimiter = ',', default_value = "0.02,0.05,0.1,0.15,0.2", allow_negative_numbers = true, value_parser = crate::cli::values::finite)]
    speeds: Vec<f64>,
    /// Body velocities VX,VY,WZ (m/s, m/s, rad/s) instead of forward speeds (repeatable), e.g.
    /// --velocity 0,0.05,0 --velocity 0.1,0,0.1.
    #[arg(long, value_name = "VX,VY,WZ", allow_hyphen_values = true, conflicts_with = "speeds",
          value_parser = |s: &str| s.parse::<BodyVelocity>())]
    velocity: Vec<BodyVelocity>,
    #[arg(long, value_enum, default_value_t = GaitChoice::Free)]
    gait: GaitChoice,
    #[arg(long, value_enum, default_value_t = InitChoice::Random)]
    init: InitChoice,
    /// The ground to walk on (see `hexapod run --help`); repeat for several, e.g. --terrain flat
    /// --terrain rough:0.02: every seed and speed on each. A rough ground without a seed is
    /// made with each run's seed, so each start meets other ground.
    #[arg(long, default_value = "flat", allow_hyphen_values = true, value_parser = |s: &str| s.parse::<Terrain>())]
    terrain: Vec<Terrain>,
    /// Switch a local rule off in every run (see `hexapod run --help`).
    #[arg(long, value_name = "RULE", value_delimiter = ',', value_parser = crate::cli::values::rule())]
    disable_rule: Vec<Rule>,
    /// When a leg is lost for good: walk-on (the others walk on) or stop (the run ends
    /// there; it counts as not walked on), as in `hexapod run`.
    #[arg(long, value_name = "POLICY", value_enum, default_value_t = LegLossPolicy::WalkOn)]
    on_leg_loss: LegLossPolicy,
    /// A fault sweep: inject this fault too (repeatable), and run every seed without the
    /// faults as well. As in `hexapod run` (kill:L2@5, stop:R1@9+0.3, kill:body@6), or drawn
    /// from each run's seed: kill:random@4..8 (a random leg at a uniform time in [4, 8] s),
    /// stop:random@4..8+0.3, kill:body@4..8, lose:random@4..8 (a leg lost for good; two such
    /// specs draw two distinct legs, leaving each side two).
    #[arg(long = "fault", value_name = "SPEC", value_parser = |s: &str| s.parse::<FaultSpec>())]
    faults: Vec<FaultSpec>,
    /// When a tick's commands act, replacing physics.tick_schedule of the robot: serial or
    /// overlapped (see `hexapod run --help`).
    #[arg(long, value_name = "SCHEDULE", value_parser = crate::cli::values::tick_schedule)]
    tick_schedule: Option<schemas::TickSchedule>,
    /// Simulated duration of each run (s).
    #[arg(long, default_value_t = 20.0, value_parser = crate::cli::values::duration)]
    duration: f64,
    /// Runs at once [default: the number of CPUs].
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=1024))]
    jobs: Option<u64>,
    /// Write the sweep (per-speed figures and every run's summary) as JSON here.
    #[arg(long, value_name = "FILE.json")]
    json: PathBuf,
    /// Also draw the sweep's figures into this directory.
    #[arg(long, value_name = "DIR")]
    plot: Option<PathBuf>,
    /// Run only every N-th case, starting at case I (0 <= I < N), for a cluster's job array.
    #[arg(long, value_name = "I/N", default_value = "0/1", value_parser = |s: &str| s.parse::<Shard>())]
    shard: Shard,
}

pub fn run(args: SweepArgs, config: Option<&Path>) -> Result<(), Failure> {
    match (args.merge, args.sweep) {
        (Some(SweepCommand::Merge { shards, json, plot }), _) => merge(&shards, &json, plot.as_deref()),
        (None, Some(sweep)) => run_sweep(&sweep, config),
        (None, None) => Err(Failure::BadInput("hexapod sweep needs --seeds N and --json FILE (or: hexapod sweep merge ...)".into())),
    }
}

fn run_sweep(args: &SweepRunArgs, config: Option<&Path>) -> Result<(), Failure> {
    let mut robot = load_checked_robot(config)?;
    if let Some(schedule) = args.tick_schedule {
        robot.physics.tick_schedule = schedule;
    }
    check_output_path(&args.json)?;
    if let Some(dir) = &args.plot {
        check_output_dir(dir)?;
    }
    let mode = args.gait.mode();
    let (velocities, flag) = if args.velocity.is_empty() {
        (args.speeds.iter().map(|&v| BodyVelocity::forward(v)).collect::<Vec<_>>(), "--speeds")
    } else {
        (args.velocity.clone(), "--velocity")
    };
    for velocity in &velocities {
        let profile = VelocityProfile::Constant(*velocity);
        check_speeds(mode, &profile, &robot, FreeGaitBound::Theoretical).map_err(|e| Failure::BadInput(format!("{flag}: {e}")))?;
        check_workspace(mode, &profile, &robot).map_err(|e| Failure::BadInput(format!("{flag}: {e}")))?;
    }
    let spec = SweepSpec {
        robot,
        mode,
        gait: args.gait.name(),
        init: args.init.pose(),
        init_name: args.init.name(),
        duration: args.duration,
        seed_base: args.seed_base,
        seeds: args.seeds,
        velocities: velocities.clone(),
        shard: args.shard,
        terrains: args.terrain.clone(),
        switches: RuleSwitches::all_on_but(&args.disable_rule),
        faults: args.faults.clone(),
        on_leg_loss: args.on_leg_loss,
    };
    spec.check_faults().map_err(|e| Failure::BadInput(e.to_string()))?;
    let cases = spec.cases();
    let jobs = args.jobs.map_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()), |j| j as usize);
    eprintln!(
        "sweep: {} runs of {} s ({} seeds x {} velocities x {} terrains{}, shard {}/{}), {jobs} at once",
        cases.len(),
        args.duration,
        args.seeds,
        velocities.len(),
        args.terrain.len(),
        if args.faults.is_empty() { "" } else { " x without and with the faults" },
        args.shard.index,
        args.shard.count
    );
    let progress = ProgressBar::new(cases.len() as u64);
    if std::io::IsTerminal::is_terminal(&std::io::stderr()) {
        progress.set_style(
            ProgressStyle::with_template("{spinner} runs [{bar:40}] {pos}/{len} ({eta} left)")
                .expect("a valid template")
                .progress_chars("=> "),
        );
    } else {
        progress.set_draw_target(indicatif::ProgressDrawTarget::hidden());
    }
    let pool = rayon::ThreadPoolBuilder::new().num_threads(jobs).build().map_err(|e| Failure::Runtime(e.to_string()))?;
    let failure: Mutex<Option<String>> = Mutex::new(None);
    let runs: Vec<SweepRun> = pool.install(|| {
        cases
            .par_iter()
            .filter_map(|&case| {
                let run = spec
                    .run_case(case)
                    .map_err(|e| format!("terrain {} velocity {} seed {}: {e}", spec.terrains[case.terrain], case.velocity, case.seed));
                progress.inc(1);
                run.map_err(|e| *failure.lock().expect("not poisoned") = Some(e)).ok()
            })
            .collect()
    });
    progress.finish_and_clear();
    if let Some(error) = failure.into_inner().expect("not poisoned") {
        return Err(Failure::Runtime(error));
    }
    finish(&spec.document(runs), &args.json, args.plot.as_deref())
}

fn merge(shards: &[PathBuf], json: &Path, plot_dir: Option<&Path>) -> Result<(), Failure> {
    check_output_path(json)?;
    if let Some(dir) = plot_dir {
        check_output_dir(dir)?;
    }
    let documents = shards
        .iter()
        .map(|path| {
            let text = std::fs::read_to_string(path).map_err(|e| Failure::BadInput(format!("cannot read {}: {e}", path.display())))?;
            serde_json::from_str::<SweepDocument>(&text)
                .map_err(|e| Failure::BadInput(format!("{} is not a sweep's JSON: {e}", path.display())))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let merged = sweep::merge(&documents)?;
    finish(&merged, json, plot_dir)
}

/// Print the per-speed table, write the JSON, draw the figures.
fn finish(document: &SweepDocument, json: &Path, plot_dir: Option<&Path>) -> Result<(), Failure> {
    println!(
        "{:>18} {:>16} {:>8} {:>5} {:>8} {:>10} {:>22} {:>20} {:>20} {:>8} {:>9} {:>9} {:>9}  patterns",
        "terrain",
        "velocity",
        "speed",
        "runs",
        "success",
        "converged",
        "t_c median/p95/max",
        "t_c in cycles",
        "duty median [min,max]",
        "stride",
        "contacts",
        "adj swing",
        "speed CV"
    );
    let f = |v: Option<f64>, digits: usize| v.map_or("n/a".to_string(), |x| format!("{x:.digits$}"));
    for s in &document.speeds {
        let (t, d) = (s.convergence_s, s.duty_factor);
        println!(
            "{:>18} {:>16} {:>8} {:>5} {:>7.0}% {:>9.0}% {:>22} {:>20} {:>20} {:>8} {:>9} {:>9} {:>9}  {}",
            s.terrain(),
            s.velocity(),
            f(s.speed_mps, 3),
            s.runs,
            s.success_fraction * 100.0,
            s.converged_fraction * 100.0,
            format!("{}/{}/{} s", f(t.map(|t| t.median), 2), f(t.map(|t| t.p95), 2), f(t.map(|t| t.max), 2)),
            {
                let c = s.convergence_cycles;
                format!("{}/{}/{}", f(c.map(|c| c.median), 2), f(c.map(|c| c.p95), 2), f(c.map(|c| c.max), 2))
            },
            format!("{} [{}, {}]", f(d.map(|d| d.median), 3), f(d.map(|d| d.min), 3), f(d.map(|d| d.max), 3)),
            f(s.stride_m, 3),
            s.body_ground_contacts,
            s.adjacent_swing_ticks,
            f(s.speed_cv_median, 3),
            serde_json::to_string(&s.patterns).expect("counts serialise"),
        );
    }
    print_healing(document);
    std::fs::write(json, serde_json::to_string_pretty(document).expect("serialises") + "\n")
        .map_err(|e| Failure::Runtime(format!("cannot write {}: {e}", json.display())))?;
    if let Some(dir) = plot_dir {
        std::fs::create_dir_all(dir).map_err(|e| Failure::Runtime(format!("cannot create {}: {e}", dir.display())))?;
        let written = supervisor::sweep::figures::sweep_figures(dir, document)
            .map_err(|e| Failure::Runtime(format!("cannot draw into {}: {e}", dir.display())))?;
        eprintln!("wrote {}", written.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", "));
    }
    Ok(())
}

/// A fault sweep's second table: how the faulted runs healed, per terrain and velocity.
fn print_healing(document: &SweepDocument) {
    if document.faults.is_empty() {
        return;
    }
    println!("\nwith faults {}:", document.faults.join(" "));
    println!(
        "{:>18} {:>16} {:>5} {:>6} {:>30} {:>24} {:>20} {:>9} {:>10} {:>12}",
        "terrain",
        "velocity",
        "runs",
        "faults",
        "reconverged median/p95/max",
        "in cycles",
        "walked vs unfaulted",
        "contacts",
        "min height",
        "<3 loaded"
    );
    let f = |v: Option<f64>, digits: usize| v.map_or("n/a".to_string(), |x| format!("{x:.digits$}"));
    let with_nulls = |s: Option<supervisor::sweep::SpreadWithNulls>, unit: &str| {
        s.map_or("n/a".to_string(), |s| format!("{}/{}/{}{unit} ({} null)", f(s.median, 2), f(s.p95, 2), f(s.max, 2), s.null))
    };
    for s in &document.speeds {
        let Some(faulted) = s.faulted_runs else { continue };
        let walked = s.walked_fraction_of_unfaulted;
        println!(
            "{:>18} {:>16} {:>5} {:>6} {:>30} {:>24} {:>20} {:>9} {:>10} {:>12}",
            s.terrain(),
            s.velocity(),
            faulted.runs,
            faulted.faults,
            with_nulls(s.reconverged_after_s, " s"),
            with_nulls(s.reconverged_after_cycles, ""),
            walked.map_or("n/a".to_string(), |w| format!("{:.3} [min {:.3}]", w.median, w.min)),
            faulted.body_ground_contacts,
            faulted.min_body_height_m.map_or("n/a".to_string(), |h| format!("{h:.3} m")),
            faulted.fewer_than_three_loaded_feet_ticks,
        );
    }
    print_after_loss(document);
}

/// A fault sweep's third table, if its runs lost legs: how they walked on the legs left.
fn print_after_loss(document: &SweepDocument) {
    if document.speeds.iter().all(|s| s.after_loss.is_none()) {
        return;
    }
    println!(
        "
after the loss, on the legs left:"
    );
    println!(
        "{:>18} {:>16} {:>5} {:>10} {:>22} {:>24} {:>10} {:>9}",
        "terrain", "velocity", "runs", "walked on", "speed m/s median [min]", "margin >= 1 cm [min]", "<3 loaded", "contacts"
    );
    let range = |r: Option<supervisor::sweep::Range>, digits: usize| {
        r.map_or("n/a".to_string(), |r| format!("{:.digits$} [{:.digits$}]", r.median, r.min))
    };
    for s in &document.speeds {
        let Some(after) = s.after_loss else { continue };
        println!(
            "{:>18} {:>16} {:>5} {:>9.0}% {:>22} {:>24} {:>10} {:>9}",
            s.terrain(),
            s.velocity(),
            after.runs,
            after.walked_on_fraction * 100.0,
            range(after.speed_mps, 4),
            range(after.margin_at_least_1cm_fraction, 3),
            after.fewer_than_three_loaded_feet_ticks,
            after.body_ground_contacts,
        );
    }
}

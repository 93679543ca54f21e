//! `hexapod run`: walk the robot in physics and summarise what happened.

use std::collections::BTreeMap;
use std::io::{IsTerminal, Write};
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::time::Instant;

use body_agent::velocity::{BodyVelocity, VelocityProfile};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use leg_agent::GaitMode;
use leg_agent::rules::{Rule, RuleSwitches};
use leg_agent::workspace::{check_stride_fits, load_checked_robot};
use physics_agent::Terrain;
use physics_agent::miss_causes::MissCounts;
use schemas::Clock;
use supervisor::analyse::metrics::Metrics;
use supervisor::analyse::restarts::restart_entries;
use supervisor::analyse::summary::{RunFacts, Summary};
use supervisor::observe::channels::GROUND_TOPIC;
use supervisor::observe::live::{self, LiveView};
use supervisor::observe::record::{Recorder, RecordingOutcome, TopicCounts};
use supervisor::run::faults::{Fault, FaultSchedule};
use supervisor::run::identity::RunIdentity;
use supervisor::run::preflight::{FreeGaitBound, check_speeds, check_workspace};
use supervisor::run::remote::{self, HostLossPolicy, Placement};
use supervisor::run::setup::RunSetup;
use supervisor::run::stop::StoppedBy;
use supervisor::run::supervision::{FaultLog, LegLossPolicy};
use supervisor::run::{in_process, multi_process};
use supervisor::tick::TickMessages;

use crate::cli::choices::{GaitChoice, InitChoice};
use crate::cli::failure::Failure;
use crate::cli::output::check_output_path;
use crate::cli::values;

#[derive(Debug, Args)]
pub struct RunArgs {
    /// lockstep: physics waits for every agent each tick (deterministic); realtime: physics
    /// steps on the wall clock, late commands apply at the next step (multi-process only).
    #[arg(long, default_value = "lockstep", value_parser = |s: &str| s.parse::<Clock>())]
    clock: Clock,
    /// Run all agents in this process (the reference the multi-process run must equal);
    /// without it every agent is its own process on iceoryx2.
    #[arg(long)]
    in_process: bool,
    #[arg(long, value_enum, default_value_t = GaitChoice::Free)]
    gait: GaitChoice,
    /// Forward speed (m/s) [default: 0.1 for the free gait; a periodic gait's own speed
    /// v = S / t_stance for the robot's stride].
    #[arg(long, allow_negative_numbers = true, value_parser = values::finite, group = "walk")]
    speed: Option<f64>,
    /// Piecewise-constant speed schedule, seconds:m/s, e.g. 0:0.05,10:0.1,20:0.15.
    #[arg(long, value_name = "SCHEDULE", allow_hyphen_values = true, group = "walk")]
    speed_profile: Option<String>,
    /// Body velocity VX,VY,WZ: forward and lateral (m/s, body frame), yaw rate (rad/s), e.g.
    /// -0.05,0,0 backwards, 0,0.05,0 to the left, 0.1,0,0.1 a circle of radius 1 m.
    #[arg(long, value_name = "VX,VY,WZ", allow_hyphen_values = true, value_parser = |s: &str| s.parse::<BodyVelocity>(), group = "walk")]
    velocity: Option<BodyVelocity>,
    /// Piecewise-constant velocity schedule, seconds:VX,VY,WZ;..., e.g. 0:0.1,0,0;8:0.05,0,0.2.
    #[arg(long, value_name = "SCHEDULE", allow_hyphen_values = true, group = "walk")]
    velocity_profile: Option<String>,
    /// The ground: flat, rough:AMPLITUDE[,WAVELENGTH][,SEED] (m, m), slope:DEGREES,
    /// step:HEIGHT@X (m, m), or features joined by '+', e.g. slope:5+rough:0.01; a rough
    /// ground without its own SEED is made with --seed.
    #[arg(long, default_value = "flat", allow_hyphen_values = true, value_parser = |s: &str| s.parse::<Terrain>())]
    terrain: Terrain,
    /// Switch a local rule off (repeatable or comma-separated; an experiment, not a mode; the
    /// readings are in docs/gait.md, the code in leg-agent/src/rules/).
    #[arg(long, value_name = "RULE", value_delimiter = ',', value_parser = values::rule())]
    disable_rule: Vec<Rule>,
    #[command(flatten)]
    tick_schedule: values::TickScheduleArg,
    /// Simulated duration (s).
    #[arg(long, default_value_t = 20.0, value_parser = values::duration)]
    duration: f64,
    /// Seed for the random initial pose.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    #[arg(long, value_enum, default_value_t = InitChoice::Nominal)]
    init: InitChoice,
    /// Stride S (m), replacing gait.stride of the robot.
    #[arg(long, value_parser = values::positive)]
    stride: Option<f64>,
    /// Write the summary as JSON to this file.
    #[arg(long, value_name = "FILE.json")]
    summary: Option<PathBuf>,
    /// Record every message to this MCAP file.
    #[arg(long, value_name = "FILE.mcap")]
    record: Option<PathBuf>,
    /// Inject a fault (repeatable): kill:AGENT@T sends SIGKILL at simulation time T,
    /// stop:AGENT@T+D sends SIGSTOP at T and SIGCONT D seconds (wall) later; AGENT is
    /// L1..R3 or body. The supervisor restarts the agent; in-process the same is simulated.
    /// lose:LEG@T kills a leg for good: never restarted, physics folds it up (leg.tucked),
    /// the others walk on.
    #[arg(long = "fault", value_name = "SPEC", value_parser = |s: &str| s.parse::<Fault>())]
    faults: Vec<Fault>,
    /// Serve the run live to Foxglove on this address (a WebSocket, the recording's channels);
    /// without a value 127.0.0.1:8765, Foxglove's default; port 0 picks a free port.
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = live::DEFAULT_ADDRESS,
          value_parser = |s: &str| s.parse::<SocketAddr>().map_err(|e| format!("{e}: expected HOST:PORT, e.g. 127.0.0.1:8765")))]
    foxglove: Option<SocketAddr>,
    /// Run these agents (legs, body) on the host daemon listening at ENDPOINT (`hexapod
    /// host`), bridged over Zenoh (repeatable), e.g. L1,L2,L3@tcp/192.0.2.7:7447. Lockstep
    /// only; physics and the supervisor stay here.
    #[arg(long = "place", value_name = "AGENTS@ENDPOINT")]
    place: Vec<String>,
    /// When a host daemon vanishes with its agents: restart-here (start them on this
    /// machine; each counts against the restart intensity) or stop (end the run naming it).
    #[arg(long, value_name = "POLICY", default_value = "restart-here", value_parser = |s: &str| s.parse::<HostLossPolicy>())]
    on_host_loss: HostLossPolicy,
    /// When a leg is lost for good (a lose: fault, or more restarts of its own than
    /// supervision.agent_max_restarts allows): walk-on (the others walk on, while each side
    /// keeps two legs) or stop (end the run naming it; the summary is written either way).
    #[arg(long, value_name = "POLICY", value_enum, default_value_t = LegLossPolicy::WalkOn)]
    on_leg_loss: LegLossPolicy,
    /// Zenoh's own JSON5 configuration for the links to the hosts (TLS, authentication);
    /// its connect endpoints and scouting are replaced by ours.
    #[arg(long, value_name = "FILE")]
    zenoh_config: Option<PathBuf>,
}

pub fn run(args: RunArgs, config: Option<&Path>) -> Result<(), Failure> {
    let mut robot = load_checked_robot(config)?;
    args.tick_schedule.apply_to(&mut robot);
    if let Some(stride) = args.stride {
        robot.gait.stride = stride;
        robot.validate()?;
        check_stride_fits(&robot)?;
    }
    let mode = args.gait.mode();
    let profile = match (&args.speed_profile, &args.velocity_profile, args.speed, args.velocity) {
        (Some(text), ..) => {
            VelocityProfile::forward_schedule(text).map_err(|e| Failure::BadInput(format!("--speed-profile {text:?}: {e}")))?
        }
        (_, Some(text), ..) => text.parse().map_err(|e| Failure::BadInput(format!("--velocity-profile {text:?}: {e}")))?,
        (.., Some(speed), _) => VelocityProfile::forward(speed),
        (.., Some(velocity)) => VelocityProfile::Constant(velocity),
        _ => match mode {
            GaitMode::Free => VelocityProfile::forward(0.1),
            GaitMode::Periodic(gait) => VelocityProfile::forward(gait.velocity(robot.gait.stride, robot.gait.t_swing)),
        },
    };
    check_speeds(mode, &profile, &robot, FreeGaitBound::Measured)?;
    check_workspace(mode, &profile, &robot)?;
    if args.in_process && args.clock == Clock::Realtime {
        return Err(Failure::BadInput("--clock realtime needs separate processes: the in-process run is lockstep by construction".into()));
    }
    let mut placement = Placement::parse_all(&args.place, args.on_host_loss).map_err(|e| Failure::BadInput(e.to_string()))?;
    if let Some(path) = &args.zenoh_config {
        let text = std::fs::read_to_string(path).map_err(|e| Failure::BadInput(format!("--zenoh-config {}: {e}", path.display())))?;
        remote::zenoh_config(&text).map_err(|e| Failure::BadInput(format!("--zenoh-config {}: {e}", path.display())))?;
        placement.zenoh_config = Some(text);
    }
    if !placement.is_local() && (args.in_process || args.clock == Clock::Realtime) {
        return Err(Failure::BadInput(
            "--place needs separate processes on the lockstep clock (not --in-process, not --clock realtime)".into(),
        ));
    }
    for path in [&args.summary, &args.record].into_iter().flatten() {
        check_output_path(path)?;
    }
    let control_period = robot.physics.control_period;
    let faults = FaultSchedule::new(args.faults.clone(), args.duration, control_period, &robot.supervision)?;

    let switches = RuleSwitches::all_on_but(&args.disable_rule);
    let setup = RunSetup {
        robot,
        mode,
        profile: profile.clone(),
        init: args.init.pose(),
        seed: args.seed,
        switches,
        faults,
        terrain: args.terrain.with_default_seed(args.seed),
        placement,
        on_leg_loss: args.on_leg_loss,
    };
    let ticks = setup.ticks_for(args.duration);
    let identity = RunIdentity {
        mode: if args.in_process { "in-process" } else { "multi-process" }.into(),
        clock: args.clock.as_str().into(),
        gait: args.gait.name(),
        seed: args.seed,
        init: args.init.name().into(),
        commanded_speed_mps: profile.at(0.0).forward,
        physics_dt_s: setup.robot.physics.dt,
        control_period_s: control_period,
        terrain: setup.terrain.to_string(),
        disabled_rules: setup.switches.disabled_names().into_iter().map(String::from).collect(),
        tick_schedule: setup.robot.physics.tick_schedule.as_str().into(),
    };
    // From here on a signal stops the run in order: the summary and the recording are written.
    let stop = values::stop_on_signals()?;
    let mut recorder = match &args.record {
        Some(path) => Some(Recorder::create(path, &setup.robot, &setup.terrain, &identity)?),
        None => None,
    };
    let mut live = match args.foxglove {
        Some(address) => {
            let view = LiveView::start(address, &setup.robot, &setup.terrain)?;
            eprintln!(
                "live view on ws://{} (Foxglove: Open connection > Foxglove WebSocket; layout assets/foxglove/hexapod-layout.json)",
                view.address()
            );
            Some(view)
        }
        None => None,
    };
    let mut record = |tick: &TickMessages| {
        if let Some(recorder) = recorder.as_mut() {
            recorder.record(tick);
        }
        if let Some(live) = live.as_mut() {
            live.publish(tick);
        }
    };
    let progress = progress_bar(ticks);
    let started = Instant::now();
    let mut metrics = Metrics::new(&setup.robot, &setup.terrain);
    let mut observe = |tick: &TickMessages| {
        metrics.record(tick);
        record(tick);
        if tick.tick.is_multiple_of(100) {
            progress.set_position(tick.tick);
        }
    };
    let mut facts = if args.in_process {
        let ran = in_process::run(&setup, ticks, &stop, observe);
        RanFacts {
            deadline_misses: ran.deadline_misses(),
            faults: ran.faults,
            ik_failures: ran.ik_failures,
            stopped_by: ran.stopped_by,
            ..RanFacts::default()
        }
    } else {
        let ran = multi_process::run(&setup, args.clock, ticks, &stop, &mut observe)?;
        RanFacts {
            deadline_misses: ran.deadline_misses,
            leg_deadline_misses: Some(ran.leg_deadline_misses),
            leg_deadline_miss_causes: Some(ran.leg_miss_causes),
            faults: ran.faults,
            dropped: ran.dropped,
            pids: ran.pids,
            ik_failures: 0,
            stopped_by: ran.stopped_by,
        }
    };
    progress.finish_and_clear();
    let mut warnings = Vec::new();
    let mut recording_stopped = None;
    match recorder.map(Recorder::finish) {
        Some(RecordingOutcome::Finished(counts)) => {
            let lost = lost_messages(&counts, &metrics);
            if lost > 0 {
                warnings.push(format!(
                    "warning: the recording lacks {lost} messages: per-topic counts {counts:?} for {} ticks",
                    metrics.ticks()
                ));
            }
            facts.dropped += lost;
        }
        Some(RecordingOutcome::Stopped(stopped)) => {
            warnings.push(format!(
                "warning: the recording stopped at {:.2} s ({}); it ends at its last complete chunk, the walk went on",
                stopped.at_s, stopped.error
            ));
            recording_stopped = Some(stopped);
        }
        None => {}
    }
    if let Some(fall) = metrics.fall() {
        warnings.push(format!("warning: the robot fell at {:.2} s: {}", fall.at, fall.cause));
    }
    let summary = Summary::new(
        RunFacts {
            run: identity,
            wall_time: started.elapsed().as_secs_f64(),
            dropped: facts.dropped,
            deadline_misses: facts.deadline_misses,
            leg_deadline_misses: facts.leg_deadline_misses,
            leg_deadline_miss_causes: facts.leg_deadline_miss_causes,
            ik_failures: facts.ik_failures,
            record: args.record.as_ref().map(|p| p.display().to_string()),
            recording_stopped,
            pids: facts.pids,
            restarts: restart_entries(&facts.faults, metrics.gait(), metrics.sim_time(), control_period),
            stopped_by: facts.stopped_by.clone(),
        },
        &metrics,
    );
    // The file first: the terminal may be gone (SIGHUP), and printing fails then.
    if let Some(path) = &args.summary {
        std::fs::write(path, summary.to_json() + "\n").map_err(|e| Failure::Runtime(format!("cannot write {}: {e}", path.display())))?;
    }
    let _ = write!(std::io::stdout().lock(), "{}", summary.table());
    for warning in &warnings {
        let _ = writeln!(std::io::stderr().lock(), "{warning}");
    }
    let when = format!("at {:.2} s of {:.2} s; the summary and the recording are written", metrics.sim_time(), args.duration);
    let message = match &facts.stopped_by {
        StoppedBy::End => return Ok(()),
        StoppedBy::Signal(_) => format!("{} {when}", facts.stopped_by.describe().unwrap_or_default()),
        stopped => format!("error: {} ({when})", stopped.describe().unwrap_or_default()),
    };
    Err(Failure::Stopped { status: facts.stopped_by.exit_status(), message })
}

/// What either runner knew beyond the messages, for the summary.
#[derive(Debug, Default)]
struct RanFacts {
    faults: FaultLog,
    deadline_misses: u64,
    leg_deadline_misses: Option<u64>,
    leg_deadline_miss_causes: Option<MissCounts>,
    dropped: u64,
    pids: BTreeMap<String, u32>,
    ik_failures: u64,
    stopped_by: StoppedBy,
}

/// Messages missing from a recording: every message the run read, plus per tick the health
/// and the frame transforms, plus the robot model once (the ground, sent again as the robot
/// walks on, is not counted).
fn lost_messages(counts: &TopicCounts, metrics: &Metrics) -> u64 {
    let ticks = metrics.ticks();
    let expected = metrics.messages + 2 * ticks + 1;
    let recorded: u64 = counts.iter().filter(|(topic, _)| topic.as_str() != GROUND_TOPIC).map(|(_, count)| count).sum();
    expected.saturating_sub(recorded)
}

fn progress_bar(ticks: u64) -> ProgressBar {
    if !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(ticks);
    bar.set_style(
        ProgressStyle::with_template("{spinner} simulating [{bar:40}] {percent}% ({eta} left)")
            .expect("a valid template")
            .progress_chars("=> "),
    );
    bar
}

#[cfg(test)]
mod tests {
    use clap::{Args, Command};
    use leg_agent::rules::Rule;

    use super::RunArgs;

    #[test]
    fn the_help_names_every_rule_that_can_be_switched_off() {
        let help = RunArgs::augment_args(Command::new("run")).render_long_help().to_string().replace('\n', " ");
        for name in Rule::ALL.map(Rule::name) {
            assert!(help.contains(name), "--help does not name rule {name}");
        }
    }
}

//! `hexapod bench ...`: benchmarks of the running system, printed as a table and written as
//! JSON (`{"machine": ..., "throughput": ...}`; names kept stable across versions).

use std::path::{Path, PathBuf};
use std::time::Duration;

use clap::{Args, Subcommand};
use leg_agent::workspace::load_checked_robot;
use runtime::latency::Series;
use schemas::Clock;
use serde_json::json;
use supervisor::bench::figures::{CdfCurve, latency_cdf_figure};
use supervisor::bench::machine::Machine;
use supervisor::bench::{latency, live, realtime, soak, throughput};
use supervisor::run::setup::RunSetup;
use supervisor::run::stop::StopRequest;

use crate::cli::failure::Failure;
use crate::cli::output::check_output_path;
use crate::cli::values;

#[derive(Debug, Subcommand)]
pub enum BenchCommand {
    /// The cost of distribution: the paper's experiment run multi-process (lockstep) and
    /// in-process in one invocation; real-time factors, their ratio, physics step and
    /// control tick costs.
    Throughput(BenchArgs),
    /// The realtime clock: the paper's experiment with physics on the wall clock; leg
    /// commands that miss their tick (per 10,000 leg-ticks) and the tick start jitter.
    Realtime(BenchArgs),
    /// Per-hop latency (sensors, state, reaction, command, tick) of the robot's nine
    /// processes, then of a baseline with the same topology and messages at the same rate
    /// over iceoryx2 and Unix datagram sockets, blocking and spin-then-block.
    Latency(LatencyArgs),
    /// What the live Foxglove view costs a lockstep run: the same multi-process run without
    /// it, serving it with no client, and serving a client that reads every channel.
    Live(LiveArgs),
    /// A long multi-process walk at 0.1 m/s with a kill every few seconds, rotating over the
    /// six legs and the body: each process's resident memory and open files over time, what
    /// the run leaves behind, each fault's reconvergence, contacts and falls.
    Soak(SoakArgs),
}

#[derive(Debug, Args)]
pub struct SoakArgs {
    /// Simulated duration (s); on the realtime clock, as much wall time.
    #[arg(long, default_value_t = 600.0, allow_negative_numbers = true, value_parser = values::duration)]
    duration: f64,
    /// A kill every this many simulated seconds (s).
    #[arg(long, default_value_t = 4.0, allow_negative_numbers = true, value_parser = kill_interval)]
    every: f64,
    /// Sample the processes every this many simulated seconds (s).
    #[arg(long, default_value_t = 10.0, allow_negative_numbers = true, value_parser = sample_interval)]
    sample_every: f64,
    /// lockstep or realtime.
    #[arg(long, default_value = "lockstep", value_parser = |s: &str| s.parse::<Clock>())]
    clock: Clock,
    /// Also record the run to this MCAP file.
    #[arg(long, value_name = "FILE.mcap")]
    record: Option<PathBuf>,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Also write the results (every sample included) as JSON to this file.
    #[arg(long, value_name = "FILE.json")]
    json: Option<PathBuf>,
}

/// A kill interval: long enough for a restart (0.25 s) and a step after it, at most an hour.
fn kill_interval(text: &str) -> Result<f64, String> {
    let value = values::finite(text)?;
    if !(1.0..=3600.0).contains(&value) {
        return Err(format!("{value} s is outside the allowed 1 to 3600 s between kills"));
    }
    Ok(value)
}

fn sample_interval(text: &str) -> Result<f64, String> {
    let value = values::finite(text)?;
    if !(0.1..=600.0).contains(&value) {
        return Err(format!("{value} s is outside the allowed 0.1 to 600 s between samples"));
    }
    Ok(value)
}

#[derive(Debug, Args)]
pub struct LiveArgs {
    /// Simulated duration of each run (s).
    #[arg(long, default_value_t = 20.0, allow_negative_numbers = true, value_parser = values::duration)]
    duration: f64,
    /// Runs of each configuration, in turn.
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u64).range(1..=100))]
    repeats: u64,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Also write the results as JSON to this file.
    #[arg(long, value_name = "FILE.json")]
    json: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct LatencyArgs {
    /// Simulated duration of the robot's run (s); each baseline runs as many ticks. The
    /// default gives >= 10^5 samples of every per-leg hop (the tick hop has one per tick).
    #[arg(long, default_value_t = 85.0, allow_negative_numbers = true, value_parser = values::duration)]
    duration: f64,
    /// Seed of the random start.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Spin budget of the spin-then-block wait (us).
    #[arg(long, default_value_t = 20, value_parser = clap::value_parser!(u64).range(1..=10_000))]
    spin_us: u64,
    /// Also run the baseline pinned: clock on CPU 0, legs on CPU 1 (sched_setaffinity).
    #[arg(long)]
    pin: bool,
    /// Also write the results as JSON to this file.
    #[arg(long, value_name = "FILE.json")]
    json: Option<PathBuf>,
    /// Also draw the latency CDFs (per hop, per transport and wait; log-x) to this PNG.
    #[arg(long, value_name = "FILE.png")]
    plot: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct BenchArgs {
    /// Simulated duration of each run (s).
    #[arg(long, default_value_t = 20.0, allow_negative_numbers = true, value_parser = values::duration)]
    duration: f64,
    /// Seed of the random start.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    #[command(flatten)]
    tick_schedule: values::TickScheduleArg,
    /// Also write the results as JSON to this file.
    #[arg(long, value_name = "FILE.json")]
    json: Option<PathBuf>,
}

pub fn run(command: BenchCommand, config: Option<&Path>) -> Result<(), Failure> {
    match command {
        BenchCommand::Soak(args) => soak(&args, config),
        BenchCommand::Throughput(args) => {
            let (mut setup, ticks, stop) = prepare(args.duration, args.seed, &[&args.json], config)?;
            args.tick_schedule.apply_to(&mut setup.robot);
            let result = throughput::measure(&setup, ticks, &stop, |what| eprintln!("running: {what}, {} s simulated", args.duration))?;
            report(&args.json, "throughput", throughput_rows(&args, &setup, &result), &result)
        }
        BenchCommand::Latency(args) => latency(&args, config),
        BenchCommand::Live(args) => {
            let (setup, ticks, stop) = prepare(args.duration, args.seed, &[&args.json], config)?;
            let result = live::measure(&setup, ticks, args.repeats as usize, &stop, |what| {
                eprintln!("running: {what}, {} s simulated", args.duration)
            })?;
            let walls = |w: &[f64]| w.iter().map(|s| format!("{s:.2}")).collect::<Vec<_>>().join(", ");
            let rows = vec![
                (
                    "run",
                    format!(
                        "free gait from a random start (seed {}), {:.1} s simulated, lockstep, 9 processes",
                        args.seed, result.sim_time_s
                    ),
                ),
                ("without live view", format!("{} s wall", walls(&result.without_live_view_s))),
                ("live, no client", format!("{} s wall: median {:+.1} %", walls(&result.no_client_s), result.no_client_slowdown * 100.0)),
                (
                    "live, one client",
                    format!(
                        "{} s wall: median {:+.1} % (client read {} of {} messages)",
                        walls(&result.one_client_s),
                        result.one_client_slowdown * 100.0,
                        result.client_messages,
                        result.run_messages
                    ),
                ),
            ];
            report(&args.json, "live", rows, &result)
        }
        BenchCommand::Realtime(args) => {
            let (mut setup, ticks, stop) = prepare(args.duration, args.seed, &[&args.json], config)?;
            args.tick_schedule.apply_to(&mut setup.robot);
            eprintln!("running: realtime clock (9 processes), {} s of wall time", args.duration);
            let result = realtime::measure(&setup, ticks, &stop)?;
            let rows = vec![
                ("run", format!("free gait from a random start (seed {}), {} s, realtime clock", args.seed, args.duration)),
                (
                    "deadline misses",
                    format!("{} of {} leg-ticks: {:.2} per 10,000", result.deadline_misses, result.leg_ticks, result.misses_per_10k),
                ),
                ("miss causes", {
                    let c = &result.miss_causes;
                    format!(
                        "physics started the tick > 1 ms late {}, leg late {} (by at most {} us), leg skipped the tick {}, leg down {}",
                        c.physics_late, c.agent_late, c.agent_late_max_us, c.agent_skipped, c.agent_down
                    )
                }),
                ("body misses", format!("{} of {} ticks", result.body_deadline_misses, result.leg_ticks / 6)),
                (
                    "tick start",
                    format!(
                        "late by p50 {:.0} us, p99 {:.0} us, max {:.0} us (after the previous tick's step; measured by physics)",
                        result.tick_start_p50_us, result.tick_jitter_p99_us, result.tick_jitter_max_us
                    ),
                ),
                (
                    "clock slips",
                    format!(
                        "{} (physics not run for over half a period; {:.1} ms lost in all)",
                        result.clock_slips, result.clock_slipped_ms
                    ),
                ),
                (
                    "VM steal",
                    result.vm_steal_ms.map_or("not reported by the kernel".into(), |ms| {
                        format!("{ms:.0} ms of CPU taken by the hypervisor during the run")
                    }),
                ),
                ("restarts", format!("{} (agents silent for supervision.hang_periods ticks)", result.restarts)),
            ];
            report(&args.json, "realtime", rows, &result)
        }
    }
}

fn latency(args: &LatencyArgs, config: Option<&Path>) -> Result<(), Failure> {
    let (setup, ticks, stop) = prepare(args.duration, args.seed, &[&args.json, &args.plot], config)?;
    let options = latency::LatencyOptions { spin: Duration::from_micros(args.spin_us), pin: args.pin };
    let result = latency::measure(&setup, ticks, options, &stop, |what| eprintln!("running: {what}"))?;
    let machine = Machine::this();
    println!("machine  {}", machine.describe());
    println!(
        "runs     {} ticks each at {:.0} ticks/s (the robot's lockstep rate); spin budget {} us; times in us",
        result.ticks, result.rate_hz, args.spin_us
    );
    println!(
        "note     the robot's state hop is read at the neighbour's next tick (lockstep reads tick k-1): it includes the rest of the tick"
    );
    println!();
    println!(
        "{:<38} {:<9} {:>8} {:>8} {:>8} {:>8} {:>8} {:>9}",
        "system transport wait", "hop", "count", "p50", "p90", "p99", "p99.9", "max"
    );
    for measured in &result.measured {
        for row in measured.rows() {
            let p = &row.percentiles;
            println!(
                "{:<38} {:<9} {:>8} {:>8.1} {:>8.1} {:>8.1} {:>8.1} {:>9.1}",
                measured.label(),
                row.hop,
                p.count,
                p.p50_us,
                p.p90_us,
                p.p99_us,
                p.p999_us,
                p.max_us
            );
        }
    }
    if let Some(path) = &args.plot {
        let panels: Vec<(&str, Vec<CdfCurve>)> = Series::HOPS
            .into_iter()
            .map(|hop| {
                (hop.name(), result.measured.iter().map(|m| (m.label(), m.latency.cdf(hop))).filter(|(_, c)| !c.is_empty()).collect())
            })
            .collect();
        let title = format!("Hop latency CDFs: {} ticks at {:.0} ticks/s, {}", result.ticks, result.rate_hz, machine.describe());
        latency_cdf_figure(path, &title, &panels).map_err(|e| Failure::Runtime(format!("cannot draw {}: {e}", path.display())))?;
        eprintln!("wrote {}", path.display());
    }
    if let Some(path) = &args.json {
        let document =
            json!({"machine": machine, "latency": result.rows(), "latency_rate_hz": result.rate_hz, "latency_spin_us": args.spin_us});
        write_json(path, &document)?;
    }
    Ok(())
}

fn soak(args: &SoakArgs, config: Option<&Path>) -> Result<(), Failure> {
    let (setup, ticks, stop) = prepare(args.duration, args.seed, &[&args.json, &args.record], config)?;
    let options = soak::SoakOptions { every_s: args.every, sample_every_s: args.sample_every, clock: args.clock };
    eprintln!("running: soak, {} s simulated, {} clock, a kill every {} s", args.duration, args.clock.as_str(), args.every);
    let result = soak::measure(&setup, ticks, &options, args.record.as_deref(), &stop, |what| eprintln!("soak: {what}"))?;
    let f = &result.faults;
    let opt = |v: Option<f64>| v.map_or("n/a".to_string(), |v| format!("{v:.2}"));
    let mut rows = vec![
        (
            "run".to_string(),
            format!(
                "free gait from a random start (seed {}), 0.1 m/s, {:.0} s simulated in {:.0} s wall, {} clock, stopped by {}",
                args.seed, result.sim_time_s, result.wall_time_s, result.clock, result.stopped_by
            ),
        ),
        (
            "faults".to_string(),
            format!(
                "{} kills (every {} s over six legs and the body); {} reconverged before the next, in cycles p50 {}, p95 {}, max {}",
                f.injected,
                result.kill_every_s,
                f.reconverged,
                opt(f.cycles_p50),
                opt(f.cycles_p95),
                opt(f.cycles_max)
            ),
        ),
        (
            "body".to_string(),
            format!(
                "{:.1} m walked; {}; {}",
                result.distance_m,
                if result.body_ground_contact { "TOUCHED THE GROUND" } else { "never touched the ground" },
                result.fell_at_s.map_or("no fall".to_string(), |t| format!("FELL at {t:.2} s"))
            ),
        ),
    ];
    for (name, p) in &result.processes {
        rows.push((
            format!("process {name}"),
            format!(
                "RSS {:.1} -> {:.1} MB (max {:.1}), growth {}, fds {}..{}, {} incarnation(s)",
                p.rss_first_mb,
                p.rss_last_mb,
                p.rss_max_mb,
                p.rss_growth_mb_per_hour.map_or("n/a (lived < 10 min)".into(), |g| format!("{g:+.2} MB per simulated hour")),
                p.fds_min,
                p.fds_max,
                p.incarnations
            ),
        ));
    }
    let left = &result.leftovers;
    rows.push((
        "left behind".to_string(),
        if left.is_empty() {
            "nothing (processes, /dev/shm, /tmp/iceoryx2, run directory)".to_string()
        } else {
            format!("{} processes, {:?}, {:?}", left.processes.len(), left.shared_memory, left.files)
        },
    ));
    rows.push(("messages".to_string(), {
        let c = &result.leg_deadline_miss_causes;
        format!(
            "{} dropped, {} deadline misses (legs: physics late {}, leg late {}, leg skipped {}, leg down {})",
            result.messages_dropped, result.deadline_misses, c.physics_late, c.agent_late, c.agent_skipped, c.agent_down
        )
    }));
    if let Some(mb) = result.recording_mb {
        rows.push(("recording".to_string(), format!("{mb:.1} MB, finished: {}", result.recording_finished.unwrap_or(false))));
    }
    let rows: Vec<(&str, String)> = rows.iter().map(|(k, v)| (k.as_str(), v.clone())).collect();
    report(&args.json, "soak", rows, &result)
}

fn write_json(path: &Path, document: &serde_json::Value) -> Result<(), Failure> {
    std::fs::write(path, serde_json::to_string_pretty(document).expect("serialises") + "\n")
        .map_err(|e| Failure::Runtime(format!("cannot write {}: {e}", path.display())))
}

/// Check the arguments before anything runs; the setup, its ticks and the stop flag.
fn prepare(duration: f64, seed: u64, outputs: &[&Option<PathBuf>], config: Option<&Path>) -> Result<(RunSetup, u64, StopRequest), Failure> {
    let robot = load_checked_robot(config)?;
    for path in outputs.iter().copied().flatten() {
        check_output_path(path)?;
    }
    let setup = RunSetup::paper_experiment(robot, seed);
    let ticks = setup.ticks_for(duration).max(1);
    let stop = values::stop_on_signals()?;
    Ok((setup, ticks, stop))
}

/// Print the machine and `rows`; write `{"machine", key: result}` to the JSON file.
fn report(json: &Option<PathBuf>, key: &str, rows: Vec<(&str, String)>, result: &impl serde::Serialize) -> Result<(), Failure> {
    let machine = Machine::this();
    let mut rows = rows;
    rows.insert(0, ("machine", machine.describe()));
    let width = rows.iter().map(|(k, _)| k.len()).max().unwrap_or(0);
    for (name, value) in &rows {
        println!("{name:<width$}  {value}");
    }
    if let Some(path) = json {
        write_json(path, &json!({"machine": machine, key: result}))?;
    }
    Ok(())
}

fn throughput_rows(args: &BenchArgs, setup: &RunSetup, result: &throughput::Throughput) -> Vec<(&'static str, String)> {
    vec![
        (
            "run",
            format!(
                "free gait from a random start (seed {}), {:.1} s simulated, lockstep, {} tick schedule",
                args.seed,
                result.sim_time_s,
                setup.robot.physics.tick_schedule.as_str()
            ),
        ),
        (
            "multi-process",
            format!(
                "{:.2} s wall: x{:.2} real time (9 processes, start-up included)",
                result.multi_process_wall_s, result.multi_process_rtf
            ),
        ),
        ("in-process", format!("{:.2} s wall: x{:.2} real time", result.in_process_wall_s, result.in_process_rtf)),
        ("ratio", format!("{:.2} (multi-process / in-process real-time factor)", result.ratio)),
        (
            "cpu time",
            format!(
                "multi-process {:.2} s (physics' stepping thread {:.2} s), in-process {:.2} s",
                result.multi_process_cpu_s, result.physics_thread_cpu_s, result.in_process_cpu_s
            ),
        ),
        (
            "ratio bound",
            format!(
                "{:.2} from physics' thread (in-process wall / its CPU), {:.2} from the cores (cores x in-process wall / multi-process CPU)",
                result.ratio_bound_physics_thread, result.ratio_bound_cores
            ),
        ),
        (
            "legs remote",
            format!("x{:.2} real time, L1, L2, L3 on a host daemon over Zenoh (loopback TCP, same cores)", result.legs_remote_rtf),
        ),
        (
            "physics step",
            format!(
                "{:.0} us per {} ms step, {:.0} us per simulated ms (in-process)",
                result.physics_step_us,
                setup.robot.physics.dt * 1e3,
                result.physics_us_per_simulated_ms
            ),
        ),
        (
            "control tick",
            format!(
                "{:.0} us per {} ms tick, six legs + body (in-process)",
                result.control_tick_us,
                setup.robot.physics.control_period * 1e3
            ),
        ),
    ]
}

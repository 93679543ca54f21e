//! `physics-agent ...`: the world as its own process, and the clock of a lockstep run.
//!
//! Tick k: publish every leg's sensors(k) and the body state(k) and wake their readers;
//! wait (with a wall-clock deadline) until every leg's command(k) and the body command(k)
//! are in; apply them and step one control period. A command that misses the deadline
//! counts as a deadline miss and its leg goes limp or holds (by config) for that tick.
//! With `--clock realtime` it steps on the wall clock instead: each tick lasts one control
//! period; a command that is not in by the tick's end counts as a deadline miss, and the leg's
//! newest command (possibly an older tick's) is applied.
//! It prints `ready` on stdout once its listeners exist (the supervisor starts the other
//! agents then) and `deadline_misses=N` after its last tick.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use clap::Parser;
use physics_agent::PhysicsCore;
use schemas::bus::{self, BusError};
use schemas::{BodyCommand, BodyState, LegCommand, LegId, LegSensors, Namespace, RobotDescription};

#[derive(Debug, Parser)]
#[command(name = "physics-agent", about = "The physics world and lockstep clock, on the run's iceoryx2 bus")]
struct Args {
    #[arg(long)]
    namespace: String,
    #[arg(long)]
    config: PathBuf,
    #[arg(long)]
    ticks: u64,
    /// Initial joint angles, 18 numbers: legs L1..R3, three joints each, comma-separated.
    #[arg(long, allow_hyphen_values = true)]
    initial_angles: String,
    #[arg(long, default_value = "lockstep")]
    clock: bus::Clock,
    /// Lockstep: how long a tick waits for the agents' commands (ms).
    #[arg(long, default_value_t = 2000)]
    deadline_ms: u64,
    /// How long to wait for every agent to connect before tick 0 (s).
    #[arg(long, default_value_t = 30.0)]
    connect_timeout: f64,
}

fn main() -> ExitCode {
    let args = Args::parse();
    bus::run_agent("physics-agent", || run(&args))
}

fn parse_angles(text: &str) -> Result<[[f64; 3]; 6], String> {
    let values: Vec<f64> = text
        .split(',')
        .map(|v| v.trim().parse::<f64>().map_err(|_| format!("--initial-angles: {v:?} is not a number")))
        .collect::<Result<_, _>>()?;
    if values.len() != 18 {
        return Err(format!("--initial-angles: expected 18 numbers, got {}", values.len()));
    }
    Ok(std::array::from_fn(|leg| std::array::from_fn(|joint| values[leg * 3 + joint])))
}

fn run(args: &Args) -> Result<u64, String> {
    let namespace = Namespace::new(&args.namespace).map_err(|e| e.to_string())?;
    let robot = RobotDescription::load(&args.config).map_err(|e| e.to_string())?;
    let angles = parse_angles(&args.initial_angles)?;
    let node = bus::open_node(&namespace, "physics")?;
    let sensors_out: Vec<_> = LegId::ALL
        .into_iter()
        .map(|leg| {
            let name = namespace.leg_sensors(leg);
            Ok((bus::publisher::<LegSensors>(&node, &name)?, bus::notifier(&node, &Namespace::event_of(&name))?))
        })
        .collect::<Result<_, BusError>>()?;
    let body_out = bus::publisher::<BodyState>(&node, &namespace.body_state())?;
    let body_wake = bus::notifier(&node, &Namespace::event_of(&namespace.body_state()))?;
    let commands_in: Vec<_> = LegId::ALL
        .into_iter()
        .map(|leg| bus::subscriber::<LegCommand>(&node, &namespace.leg_command(leg)))
        .collect::<Result<_, BusError>>()?;
    let body_command_in = bus::subscriber::<BodyCommand>(&node, &namespace.body_command())?;
    let inbox = bus::listener(&node, &namespace.physics_inbox())?;
    let ready = bus::listener(&node, &bus::ready_service(&namespace))?;
    let finish = bus::listener(&node, &bus::finish_service(&namespace))?;
    // Tell the supervisor our listeners exist: now the other agents may start and announce.
    println!("ready");
    std::io::Write::flush(&mut std::io::stdout()).map_err(|e| e.to_string())?;

    // Start barrier: every leg, the body and the supervisor have their ports.
    let mut connected = [false; 8];
    let started = Instant::now();
    while !connected.iter().all(|&c| c) {
        for id in bus::wait_events(&ready, Duration::from_millis(100))? {
            if let Some(slot) = connected.get_mut(id) {
                *slot = true;
            }
        }
        if started.elapsed().as_secs_f64() > args.connect_timeout {
            return Err(format!("agents not connected after {} s: {connected:?}", args.connect_timeout));
        }
    }

    let mut core = PhysicsCore::new(&robot, angles, robot.standing_body_height());
    let deadline = Duration::from_millis(args.deadline_ms);
    let period = Duration::from_secs_f64(robot.physics.control_period);
    let mut misses = 0;
    // Realtime: the newest command of each leg so far, applied until a newer one arrives.
    let mut latest: [Option<LegCommand>; 6] = [None; 6];
    let run_started = Instant::now();
    for tick in 0..args.ticks {
        let observation = core.observe();
        for ((publisher, notifier), mut sensors) in sensors_out.iter().zip(observation.legs) {
            sensors.stamp.publish_ns = bus::monotonic_ns();
            bus::send(publisher, sensors)?;
            bus::notify(notifier, 0)?;
        }
        let mut body = observation.body;
        body.stamp.publish_ns = bus::monotonic_ns();
        bus::send(&body_out, body)?;
        bus::notify(&body_wake, 0)?;

        if args.clock == bus::Clock::Realtime {
            // Step on the wall clock: sleep to this tick's end, collecting whatever arrives.
            let tick_end = run_started + period * (tick as u32 + 1);
            let mut fresh = [false; 6];
            loop {
                for (leg, subscriber) in commands_in.iter().enumerate() {
                    for command in bus::drain(subscriber)? {
                        fresh[leg] |= command.stamp.tick == tick;
                        if latest[leg].is_none_or(|l| l.stamp.tick <= command.stamp.tick) {
                            latest[leg] = Some(command);
                        }
                    }
                }
                bus::drain(&body_command_in)?;
                let left = tick_end.saturating_duration_since(Instant::now());
                if left.is_zero() {
                    break;
                }
                bus::wait_events(&inbox, left)?;
            }
            misses += fresh.iter().filter(|f| !**f).count() as u64;
            core.apply_and_step(&latest);
            continue;
        }
        let mut commands: [Option<LegCommand>; 6] = [None; 6];
        let mut body_command_in_time = false;
        let tick_started = Instant::now();
        loop {
            for (slot, subscriber) in commands.iter_mut().zip(&commands_in) {
                if let Some(command) = bus::drain(subscriber)?.into_iter().find(|c| c.stamp.tick == tick) {
                    *slot = Some(command);
                }
            }
            body_command_in_time |= bus::drain(&body_command_in)?.iter().any(|c| c.stamp.tick == tick);
            if commands.iter().all(Option::is_some) && body_command_in_time {
                break;
            }
            let left = deadline.saturating_sub(tick_started.elapsed());
            if left.is_zero() {
                misses += commands.iter().filter(|c| c.is_none()).count() as u64 + u64::from(!body_command_in_time);
                break;
            }
            bus::wait_events(&inbox, left)?;
        }
        core.apply_and_step(&commands);
    }
    println!("deadline_misses={misses}");
    std::io::Write::flush(&mut std::io::stdout()).map_err(|e| e.to_string())?;
    bus::wait_events(&finish, Duration::from_secs(30))?;
    Ok(misses)
}

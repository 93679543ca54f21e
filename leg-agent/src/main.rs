//! `leg-agent --leg L2 ...`: one leg's controller as its own process. It moves bytes
//! between iceoryx2 and the pure [`LegController`]: it reads only its own sensors, the
//! states of the legs it observes and the body command, and publishes only its own state
//! and command.
//!
//! Lockstep: woken by its sensors of tick k, it takes its neighbours' states and the body
//! command *of tick k-1* (selected by tick, never "whatever is latest": a fast neighbour may
//! already have published tick k), steps, publishes state(k) then command(k), and tells
//! physics its command is out. On the wall clock (`--clock realtime`) it takes the newest
//! from before tick k instead. A body command of tick k-1 that does not exist (the body
//! agent is down) is replaced by the newest earlier one: the leg walks on as last told.
//!
//! A restarted incarnation (`--incarnation n --join-tick j`) starts from what it senses at
//! tick j, never from saved state; it connects a tick early, so it has seen its neighbours'
//! states of tick j-1.

use std::process::ExitCode;
use std::time::Duration;

use clap::Parser;
use leg_agent::rules::RuleSwitches;
use leg_agent::{ControllerConfig, GaitMode, LegController, LegInputs};
use runtime::bus::{self, BusError};
use runtime::latency::{LatencyRecorder, Series};
use runtime::launch::AgentLaunch;
use schemas::{AgentId, BodyCommand, LegCommand, LegId, LegSensors, LegState, Namespace};

#[derive(Debug, Parser)]
#[command(name = "leg-agent", about = "One leg's local controller, on the run's iceoryx2 bus")]
struct Args {
    #[arg(long, value_parser = |s: &str| s.parse::<LegId>().map_err(|e| e.to_string()))]
    leg: LegId,
    #[command(flatten)]
    launch: AgentLaunch,
    #[arg(long, default_value = "free")]
    gait: GaitMode,
    /// Rules to switch off, comma-separated (names as `Rule::name` gives them, e.g. `elevator,load-seeking`).
    #[arg(long, default_value = "")]
    disable_rules: String,
    /// Give up if no sensors arrive for this long (s).
    #[arg(long, default_value_t = 30.0)]
    idle_timeout: f64,
}

fn main() -> ExitCode {
    let args = Args::parse();
    bus::run_agent(&format!("leg-agent {}", args.leg), || run(&args))
}

fn run(args: &Args) -> Result<(), Box<dyn std::error::Error>> {
    let leg = args.leg;
    let launch = &args.launch;
    let run = launch.run_paths()?;
    let robot = launch.robot(&run)?;
    let namespace = &run.namespace;
    let node = bus::open_node(&run, &AgentId::Leg(leg).node_name())?;
    let sensors = bus::subscriber::<LegSensors>(&node, &namespace.leg_sensors(leg))?;
    let wake = bus::listener(&node, &Namespace::event_of(&namespace.leg_sensors(leg)))?;
    let body = bus::subscriber::<BodyCommand>(&node, &namespace.body_command())?;
    let observed: Vec<(LegId, _)> = leg
        .subscribed_legs()
        .into_iter()
        .map(|other| Ok((other, bus::subscriber::<LegState>(&node, &namespace.leg_state(other))?)))
        .collect::<Result<_, BusError>>()?;
    let state_out = bus::publisher::<LegState>(&node, &namespace.leg_state(leg))?;
    let command_out = bus::publisher::<LegCommand>(&node, &namespace.leg_command(leg))?;
    let finish = bus::listener(&node, &namespace.finish())?;
    let inbox = bus::notifier(&node, &namespace.physics_inbox())?;
    bus::notify(&bus::notifier(&node, &namespace.ready())?, leg.index())?;

    let mut config = ControllerConfig::new(&robot, robot.physics.control_period, args.gait);
    config.switches = RuleSwitches::all_on_except(&args.disable_rules).map_err(|e| format!("--disable-rules: {e}"))?;
    let mut controller: Option<LegController> = None;
    let mut states: [Vec<LegState>; 6] = Default::default();
    let mut commands: Vec<BodyCommand> = Vec::new();
    let mut latency = LatencyRecorder::new();
    loop {
        let batch = bus::next_batch(&wake, &sensors, Duration::from_secs_f64(args.idle_timeout))?;
        let sensed_ns = bus::monotonic_ns();
        for reading in batch {
            let tick = reading.stamp.tick;
            latency.record_since(Series::Sensors, reading.stamp.publish_ns, sensed_ns);
            // A neighbour's state is read when this leg needs it: at its next tick (lockstep
            // uses the previous tick's states), so this hop includes that wait.
            let states_read_ns = bus::monotonic_ns();
            for (other, subscriber) in &observed {
                let fresh = bus::drain(subscriber)?;
                for state in &fresh {
                    latency.record_since(Series::State, state.stamp.publish_ns, states_read_ns);
                }
                bus::keep_newest(&mut states[other.index()], fresh);
            }
            bus::remember(&mut commands, &body)?;
            if tick < launch.join_tick {
                continue;
            }
            let observed_states: [Option<LegState>; 6] =
                std::array::from_fn(|i| launch.clock.select_previous(&states[i], tick, |s| s.stamp.tick));
            // Tick 0 has no previous body command: stand (zero speed, nominal height).
            // The newest from before this tick: of tick k-1 while the body agent is alive
            // (lockstep guarantees it is in), the last one it sent while it is down.
            let command = schemas::clock::newest_before(&commands, tick, |c| c.stamp.tick).unwrap_or_default();
            let controller =
                controller.get_or_insert_with(|| LegController::new(leg, &robot, config.clone(), launch.incarnation, &reading));
            let mut output = controller.step(&LegInputs { tick, sensors: &reading, body: &command, observed: &observed_states });
            output.state.stamp.publish_ns = bus::monotonic_ns();
            bus::send(&state_out, output.state)?;
            output.command.stamp.publish_ns = bus::monotonic_ns();
            latency.record_since(Series::Reaction, sensed_ns, output.command.stamp.publish_ns);
            bus::send(&command_out, output.command)?;
            bus::notify(&inbox, leg.index())?;
            if tick + 1 >= launch.ticks {
                run.save_latency(&format!("leg-{leg}"), launch.incarnation, &latency)?;
                // Stay until the supervisor has read everything (or gives up on us).
                bus::wait_events(&finish, Duration::from_secs(30))?;
                return Ok(());
            }
        }
    }
}

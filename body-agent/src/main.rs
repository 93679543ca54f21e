//! `body-agent ...`: the body agent as its own process. Woken by physics' body state of
//! tick k, it computes the body command of tick k from the legs' states of tick k-1
//! (selected by tick), publishes it and tells physics. A restarted incarnation
//! (`--join-tick j`) acts from tick j on: the body command is a function of the tick, the
//! legs' states and the governor's last speed factor, which a new incarnation starts at full
//! speed (the in-process harness restarts its body controller the same way).

use std::process::ExitCode;
use std::time::Duration;

use body_agent::command::BodyController;
use body_agent::velocity::VelocityProfile;
use clap::Parser;
use runtime::bus::{self, BusError};
use runtime::launch::AgentLaunch;
use schemas::{AgentId, BodyCommand, BodyState, LegId, LegState, Namespace};

#[derive(Debug, Parser)]
#[command(name = "body-agent", about = "The body agent (walking command, stability governor), on the run's iceoryx2 bus")]
struct Args {
    #[command(flatten)]
    launch: AgentLaunch,
    /// Velocity profile: VX,VY,WZ (m/s, m/s, rad/s) or a schedule seconds:VX,VY,WZ;...
    #[arg(long, allow_hyphen_values = true)]
    velocity: String,
    /// The governor serves the free gait only.
    #[arg(long)]
    free_gait: bool,
    #[arg(long, default_value_t = 30.0)]
    idle_timeout: f64,
}

fn main() -> ExitCode {
    let args = Args::parse();
    bus::run_agent("body-agent", || run(&args))
}

fn run(args: &Args) -> Result<(), Box<dyn std::error::Error>> {
    let launch = &args.launch;
    let run = launch.run_paths()?;
    let robot = launch.robot(&run)?;
    let namespace = &run.namespace;
    let profile = args.velocity.parse::<VelocityProfile>().map_err(|e| format!("--velocity {:?}: {e}", args.velocity))?;
    let mut controller = BodyController::new(&robot, profile, robot.physics.control_period, args.free_gait);
    let node = bus::open_node(&run, &AgentId::Body.node_name())?;
    let body_state = bus::subscriber::<BodyState>(&node, &namespace.body_state())?;
    let wake = bus::listener(&node, &Namespace::event_of(&namespace.body_state()))?;
    let legs: Vec<_> =
        LegId::ALL.into_iter().map(|leg| bus::subscriber::<LegState>(&node, &namespace.leg_state(leg))).collect::<Result<_, BusError>>()?;
    let command_out = bus::publisher::<BodyCommand>(&node, &namespace.body_command())?;
    let finish = bus::listener(&node, &namespace.finish())?;
    let inbox = bus::notifier(&node, &namespace.physics_inbox())?;
    bus::notify(&bus::notifier(&node, &namespace.ready())?, schemas::services::READY_BODY)?;

    let mut states: [Vec<LegState>; 6] = Default::default();
    loop {
        for reading in bus::next_batch(&wake, &body_state, Duration::from_secs_f64(args.idle_timeout))? {
            let tick = reading.stamp.tick;
            for (history, subscriber) in states.iter_mut().zip(&legs) {
                bus::remember(history, subscriber)?;
            }
            if tick < launch.join_tick {
                continue;
            }
            let observed: [Option<LegState>; 6] = std::array::from_fn(|i| launch.clock.select_previous(&states[i], tick, |s| s.stamp.tick));
            let mut command = controller.command(tick, &observed);
            command.stamp.publish_ns = bus::monotonic_ns();
            bus::send(&command_out, command)?;
            bus::notify(&inbox, schemas::services::READY_BODY)?;
            if tick + 1 >= launch.ticks {
                // Stay until the supervisor has read everything (or gives up on us).
                bus::wait_events(&finish, Duration::from_secs(30))?;
                return Ok(());
            }
        }
    }
}

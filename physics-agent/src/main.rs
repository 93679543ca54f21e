//! `physics-agent ...`: the world as its own process, and the clock of the run.
//!
//! Tick k (lockstep): publish every leg's sensors(k) and the body state(k) and wake their
//! readers; wait until every agent that takes part in tick k has sent its command(k); apply
//! them and step one control period. With the overlapped tick schedule
//! (`physics.tick_schedule`) physics steps that period with the commands(k-1) right after
//! publishing, while the agents compute theirs, and then collects the commands(k) for the
//! next tick: the agents' wake-ups hide behind the step, which runs on a thread of its own
//! (`stepping.rs`) while this one does the bus work. The legs of agents that are down
//! go limp or hold (by config). An agent that has not answered within the hang deadline is
//! hung: down from tick k, and the supervisor kills and restarts it (see `clock.rs` for
//! holds, deaths and joins). With `--clock realtime` it steps on the wall clock instead: each tick lasts one
//! control period; a command that is not in by the tick's end counts as a deadline miss, and
//! the leg's newest command (possibly an older tick's) is applied; `hang_periods` ticks in a
//! row without one make the agent hung; when physics itself starts a tick more than half a
//! period late, the schedule slips (`schedule.rs`).
//! It prints `ready` on stdout once its listeners exist (the supervisor starts the other
//! agents then) and, after its last tick, `clock_slips=S clock_slipped_us=U`,
//! `leg_deadline_misses=L`, `thread_cpu_us=C` (the CPU time of the thread that ran its steps) and
//! `deadline_misses=N` (legs and body; the last line says physics is done). Its latency
//! histograms (`command`, `tick`; `tick_start` on the realtime clock) are in the run
//! directory by then.

mod clock;
mod starvation;
mod stepping;

use std::process::ExitCode;
use std::time::{Duration, Instant};

use clap::Parser;
use clock::SupervisedClock;
use physics_agent::miss_causes::MissCauses;
use physics_agent::schedule::Schedule;
use physics_agent::tick_policy::{AnswerWait, Answers, Heard, LockstepNext, RealtimeLedger, lockstep_next};
use physics_agent::{PhysicsCore, Terrain};
use runtime::bus::{self, BusError, EventListener, RunPaths, Sub};
use runtime::latency::{LatencyRecorder, Series};
use runtime::launch::AgentLaunch;
use schemas::{AgentId, BodyCommand, BodyState, DownCause, LegCommand, LegId, LegSensors, Namespace};
use starvation::Starvation;
use stepping::Stepping;

#[derive(Debug, Parser)]
#[command(name = "physics-agent", about = "The physics world and the clock, on the run's iceoryx2 bus")]
struct Args {
    #[command(flatten)]
    launch: AgentLaunch,
    /// Initial joint angles, 18 numbers: legs L1..R3, three joints each, comma-separated.
    #[arg(long, allow_hyphen_values = true)]
    initial_angles: String,
    /// Ticks at which the clock holds until the supervisor has sent that tick's faults.
    #[arg(long, value_delimiter = ',')]
    hold_ticks: Vec<u64>,
    /// The ground (see `physics_agent::terrain`): flat, rough:..., slope:..., step:...
    #[arg(long, default_value = "flat", allow_hyphen_values = true)]
    terrain: String,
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

/// What physics reads each tick.
struct Inputs {
    commands: Vec<Sub<LegCommand>>,
    body_command: Sub<BodyCommand>,
    inbox: EventListener,
}

fn run(args: &Args) -> Result<u64, Box<dyn std::error::Error>> {
    let launch = &args.launch;
    let run = launch.run_paths()?;
    let robot = launch.robot(&run)?;
    let namespace = &run.namespace;
    let angles = parse_angles(&args.initial_angles)?;
    let terrain = args.terrain.parse::<Terrain>().map_err(|e| format!("--terrain {:?}: {e}", args.terrain))?;
    let node = bus::open_node(&run, "physics")?;
    let sensors_out: Vec<_> = LegId::ALL
        .into_iter()
        .map(|leg| {
            let name = namespace.leg_sensors(leg);
            Ok((bus::publisher::<LegSensors>(&node, &name)?, bus::notifier(&node, &Namespace::event_of(&name))?))
        })
        .collect::<Result<_, BusError>>()?;
    let body_out = bus::publisher::<BodyState>(&node, &namespace.body_state())?;
    let body_wake = bus::notifier(&node, &Namespace::event_of(&namespace.body_state()))?;
    let inputs = Inputs {
        commands: LegId::ALL
            .into_iter()
            .map(|leg| bus::subscriber::<LegCommand>(&node, &namespace.leg_command(leg)))
            .collect::<Result<_, BusError>>()?,
        body_command: bus::subscriber::<BodyCommand>(&node, &namespace.body_command())?,
        inbox: bus::listener(&node, &namespace.physics_inbox())?,
    };
    let period = robot.physics.control_period;
    let mut clock = SupervisedClock::new(
        bus::publisher(&node, &namespace.physics_notes())?,
        bus::subscriber(&node, &namespace.supervisor_notes())?,
        bus::notifier(&node, &namespace.supervisor_inbox())?,
        bus::listener(&node, &namespace.ready())?,
        launch.clock == schemas::Clock::Lockstep,
        robot.supervision.clone(),
        period,
    );
    let finish = bus::listener(&node, &namespace.finish())?;
    // Tell the supervisor our listeners exist: now the other agents may start and announce.
    println!("ready");
    std::io::Write::flush(&mut std::io::stdout()).map_err(|e| e.to_string())?;
    clock.await_start(Duration::from_secs_f64(args.connect_timeout))?;

    let mut stepping = Stepping::new(PhysicsCore::new(&robot, &terrain, angles, robot.standing_body_height()));
    let hang_deadline = Duration::from_secs_f64(robot.supervision.hang_deadline);
    let mut realtime = RealtimeLedger::new(robot.supervision.hang_periods);
    let mut misses = Misses::default();
    let mut latency = LatencyRecorder::new();
    let mut schedule = Schedule::new(Instant::now(), Duration::from_secs_f64(period));
    let mut last_step = Duration::ZERO;
    for tick in 0..launch.ticks {
        // Lockstep: every agent up answered every tick before this one. Realtime: one that
        // was late or stopped may not have, and is down from its first tick without a command.
        let first_missing = match launch.clock {
            schemas::Clock::Lockstep => [tick; 7],
            schemas::Clock::Realtime => realtime.commanded_until().map(|until| until.min(tick)),
        };
        if args.hold_ticks.contains(&tick) {
            clock.hold(tick, first_missing, &inputs.inbox)?;
        }
        clock.take_deaths(tick, first_missing)?;
        if launch.clock == schemas::Clock::Lockstep {
            clock.await_joining(tick)?;
        }
        let observation = stepping.core().observe();
        // Overlapped, the period's step (with the commands of k-1) starts now, beside what
        // follows; serial, this does nothing.
        stepping.before_commands();
        // How late this tick starts beyond the previous tick's own step: physics was stalled.
        let mut stalled = Duration::ZERO;
        if launch.clock == schemas::Clock::Realtime {
            let started_late = schedule.start(tick, Instant::now());
            latency.record(Series::TickStart, started_late.as_nanos() as u64);
            stalled = started_late.saturating_sub(last_step);
        }
        let tick_published_ns = bus::monotonic_ns();
        for ((publisher, notifier), mut sensors) in sensors_out.iter().zip(observation.legs) {
            sensors.stamp.publish_ns = bus::monotonic_ns();
            bus::send(publisher, sensors)?;
            bus::notify(notifier, 0)?;
        }
        let mut body = observation.body;
        body.stamp.publish_ns = bus::monotonic_ns();
        bus::send(&body_out, body)?;
        bus::notify(&body_wake, 0)?;
        clock.tick_published()?;

        let commands = match launch.clock {
            schemas::Clock::Lockstep => {
                let commands = lockstep_commands(&inputs, &mut clock, &run, tick, hang_deadline, &mut misses, &mut latency)?;
                latency.record_since(Series::Tick, tick_published_ns, bus::monotonic_ns());
                commands
            }
            schemas::Clock::Realtime => {
                let window = Window { tick, stalled, end: schedule.end(tick) };
                realtime_commands(&mut realtime, &inputs, &mut clock, &window, &mut misses)?
            }
        };
        // Overlapped, the step ran beside the tick's window and this takes no time.
        let step_started = Instant::now();
        stepping.core().lose_legs(clock.liveness.lost_legs(tick));
        stepping.core().take_commands(commands);
        last_step = step_started.elapsed();
    }
    run.save_latency("physics", 0, &latency)?;
    let (slips, slipped) = schedule.slips();
    println!("clock_slips={slips} clock_slipped_us={}", slipped.as_micros());
    println!("{}", misses.causes.finish().to_line());
    println!("leg_deadline_misses={}", misses.legs);
    println!("thread_cpu_us={}", stepping.stepping_cpu().as_micros());
    println!("deadline_misses={}", misses.legs + misses.body);
    std::io::Write::flush(&mut std::io::stdout()).map_err(|e| e.to_string())?;
    bus::wait_events(&finish, Duration::from_secs(30))?;
    Ok(misses.legs + misses.body)
}

/// Commands that were not in by their tick's deadline, and why the legs' were not.
#[derive(Debug, Default)]
struct Misses {
    legs: u64,
    body: u64,
    causes: MissCauses,
}

impl Misses {
    fn add(&mut self, agents: u8) {
        self.body += u64::from(agents & AgentId::Body.bit() != 0);
        self.legs += u64::from((agents & !AgentId::Body.bit()).count_ones());
    }

    /// Agents found hung in `tick`: their misses of it and of their silent ticks are down.
    fn hung(&mut self, tick: u64, agents: u8) {
        self.add(agents);
        self.causes.missed(tick, agents, Duration::ZERO, bus::monotonic_ns());
        for agent in AgentId::in_mask(agents) {
            if let AgentId::Leg(leg) = agent {
                self.causes.hung(leg);
            }
        }
    }
}

/// One realtime tick's collection window: how much later physics started it than its own
/// step of the previous tick explains, and when it ends.
struct Window {
    tick: u64,
    stalled: Duration,
    end: Instant,
}

/// Lockstep: the commands of `tick` from every agent that takes part in it (see
/// `physics_agent::tick_policy`); an agent that has not answered by the hang deadline is
/// hung, down from this tick (time in which physics itself did not run, and time in which
/// the agent waited for a core, excluded).
fn lockstep_commands(
    inputs: &Inputs,
    clock: &mut SupervisedClock,
    run: &RunPaths,
    tick: u64,
    hang_deadline: Duration,
    misses: &mut Misses,
    latency: &mut LatencyRecorder,
) -> Result<[Option<LegCommand>; 6], Box<dyn std::error::Error>> {
    let mut commands: [Option<LegCommand>; 6] = [None; 6];
    let mut answers = Answers::default();
    let mut wait = AnswerWait::new(Instant::now());
    let mut starvation = Starvation::default();
    loop {
        // Wake-ups before commands: an agent notifies after its send, so a wake-up seen means
        // its command is readable. Drained here each time round, the wait below only sleeps.
        answers.woke(&bus::take_events(&inputs.inbox)?);
        for (leg, subscriber) in LegId::ALL.into_iter().zip(&inputs.commands) {
            if let Some(command) = bus::drain(subscriber)?.into_iter().find(|c| c.stamp.tick == tick) {
                latency.record_since(Series::Command, command.stamp.publish_ns, bus::monotonic_ns());
                commands[leg.index()] = Some(command);
                answers.command_in(AgentId::Leg(leg));
            }
        }
        if bus::drain(&inputs.body_command)?.iter().any(|c| c.stamp.tick == tick) {
            answers.command_in(AgentId::Body);
        }
        let answered = answers.answered();
        clock.take_deaths(tick, std::array::from_fn(|i| if answered & (1 << i) != 0 { tick + 1 } else { tick }))?;
        let expected = AgentId::ALL.into_iter().filter(|&a| clock.liveness.is_up(a, tick)).fold(0u8, |mask, a| mask | a.bit());
        let now = Instant::now();
        let waited = wait.waited(now);
        let starved = starvation.since_first_look(run, expected & !answered, waited);
        match lockstep_next(expected, answered, waited, wait.wall(now), &starved, hang_deadline) {
            LockstepNext::Step => break,
            LockstepNext::Hung(hung) => {
                let starved_s = |agent: AgentId| starved[agent.index()].as_secs_f64();
                eprintln!(
                    "warning: physics: hung at tick {tick}, no answer within the hang deadline ({:.2} s; physics itself stalled {:.2} s more, the agent waited for a core {}): {}",
                    hang_deadline.as_secs_f64(),
                    wait.stalled().as_secs_f64(),
                    AgentId::in_mask(hung).map(|a| format!("{a} {:.3} s", starved_s(a))).collect::<Vec<_>>().join(", "),
                    answers.describe_missing(hung)
                );
                misses.hung(tick, hung);
                clock.mark_down(hung, tick, DownCause::Hung)?;
                // The others still missing (starved of a core) keep their deadline.
            }
            LockstepNext::Wait(left) => bus::sleep_until_notified(&[&inputs.inbox], wait.slice(left))?,
        }
    }
    // Only the commands of agents that take part (a dead agent's late command is dropped).
    Ok(std::array::from_fn(|i| commands[i].filter(|_| clock.liveness.is_up(AgentId::Leg(LegId::ALL[i]), tick))))
}

/// Realtime: sleep to the tick's end collecting whatever arrives; the newest command of each
/// live leg (possibly an older tick's) is applied (see `physics_agent::tick_policy`).
fn realtime_commands(
    ledger: &mut RealtimeLedger,
    inputs: &Inputs,
    clock: &mut SupervisedClock,
    window: &Window,
    misses: &mut Misses,
) -> Result<[Option<LegCommand>; 6], Box<dyn std::error::Error>> {
    let (tick, tick_end) = (window.tick, window.end);
    loop {
        for (leg, subscriber) in LegId::ALL.into_iter().zip(&inputs.commands) {
            for command in bus::drain(subscriber)? {
                let heard = ledger.leg_command(command, tick, &clock.liveness);
                if let Heard::Counted { joins } = heard {
                    misses.causes.command(leg, command.stamp.tick, bus::monotonic_ns());
                    if joins {
                        clock.mark_joined(AgentId::Leg(leg), tick)?;
                    }
                }
            }
        }
        for command in bus::drain(&inputs.body_command)? {
            if let Heard::Counted { joins: true } = ledger.body_command(command.stamp.tick, tick, &clock.liveness) {
                clock.mark_joined(AgentId::Body, tick)?;
            }
        }
        clock.take_deaths(tick, ledger.commanded_until())?;
        let left = tick_end.saturating_duration_since(Instant::now());
        if left.is_zero() {
            break;
        }
        // Sleep, do not wait on the inbox: a listener's timed wait is a socket receive
        // timeout, which Linux rounds up to whole jiffies (asked 0.09 ms, slept 5.9 ms),
        // and that overshoot made one tick in ten start late. Commands are only applied
        // at the tick's end anyway.
        std::thread::sleep(left);
        bus::take_events(&inputs.inbox)?;
    }
    let end = ledger.end_tick(tick, &clock.liveness);
    misses.add(end.missed);
    misses.causes.missed(tick, end.missed, window.stalled, bus::monotonic_ns());
    for (agent, from) in end.hung {
        if let AgentId::Leg(leg) = agent {
            misses.causes.hung(leg);
        }
        clock.mark_down(agent.bit(), from, DownCause::Hung)?;
    }
    Ok(ledger.commands(&clock.liveness))
}

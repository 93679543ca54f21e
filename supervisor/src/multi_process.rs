//! The multi-process run: the supervisor launches physics, the body agent and six legs as
//! separate processes on a run-private iceoryx2 namespace, reads every message they
//! exchange (the recorder's view), and tears everything down in order at the end.
//!
//! Start: physics first (it prints `ready` once its listeners exist), then the body and the
//! legs; each announces on `system/ready` when its ports exist, the supervisor too after
//! its subscribers; physics starts tick 0 when all eight have. End: every agent waits on
//! `system/finish` after its last tick until the supervisor has read all ticks, so nothing
//! is lost when publishers go away. A child that exits with an error, or early, stops the
//! run with an error naming it. Every child dies with the supervisor (PR_SET_PDEATHSIG).

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver, Sender};
use std::time::{Duration, Instant};

use nix::sys::signal::{Signal, kill};
use nix::unistd::Pid;
use schemas::bus::{self, BusError, Node};
use schemas::{BodyCommand, BodyState, Health, LegCommand, LegId, LegSensors, LegState, Namespace};

use crate::harness::{RunSetup, TickMessages};
use crate::metrics::Metrics;

/// What only a multi-process run knows.
#[derive(Debug, Clone, Default)]
pub struct ProcessFacts {
    pub pids: BTreeMap<String, u32>,
    pub deadline_misses: u64,
    /// Messages expected but never read.
    pub dropped: u64,
}

/// Why a multi-process run failed.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error("{0}")]
    Setup(String),
    #[error("process {name} (pid {pid}) {what}")]
    Child { name: String, pid: u32, what: String },
    #[error("interrupted by a signal; all processes stopped")]
    Interrupted,
    #[error(transparent)]
    Bus(#[from] BusError),
}

/// A fresh namespace for one run: process id and time, so parallel runs never collide.
pub fn unique_namespace() -> Namespace {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.subsec_nanos());
    Namespace::new(&format!("r{}-{nanos:09}", std::process::id())).expect("a valid namespace")
}

/// The agent binaries, found next to this executable.
fn sibling(name: &str) -> Result<PathBuf, RunError> {
    let exe = std::env::current_exe().map_err(|e| RunError::Setup(format!("cannot locate myself: {e}")))?;
    let directory = exe.parent().ok_or_else(|| RunError::Setup("executable has no directory".into()))?;
    // Test binaries live one level deeper (target/debug/deps).
    [directory.join(name), directory.join("..").join(name)]
        .into_iter()
        .find(|p| p.is_file())
        .ok_or_else(|| {
            RunError::Setup(format!(
                "cannot find the {name} binary next to {}: build the whole workspace (cargo build --workspace)",
                exe.display()
            ))
        })
}

enum Event {
    Exited { name: String, status: std::io::Result<ExitStatus> },
    PhysicsSaid(String),
}

/// The children of a run, and their cleanup on every way out.
struct Children {
    pids: BTreeMap<String, u32>,
    running: BTreeMap<String, u32>,
    events: Receiver<Event>,
    sender: Sender<Event>,
}

impl Children {
    fn new() -> Children {
        let (sender, events) = mpsc::channel();
        Children { pids: BTreeMap::new(), running: BTreeMap::new(), events, sender }
    }

    /// Start a child; a thread waits for it, so it is reaped the moment it exits.
    fn spawn(&mut self, name: &str, mut command: Command, read_stdout: bool) -> Result<(), RunError> {
        command.env(bus::SUPERVISOR_PID_ENV, std::process::id().to_string());
        command.stdin(Stdio::null());
        command.stdout(if read_stdout { Stdio::piped() } else { Stdio::null() });
        let mut child: Child = command
            .spawn()
            .map_err(|e| RunError::Setup(format!("cannot start {name}: {e}")))?;
        let pid = child.id();
        if let Some(stdout) = child.stdout.take() {
            let sender = self.sender.clone();
            std::thread::spawn(move || {
                for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                    let _ = sender.send(Event::PhysicsSaid(line));
                }
            });
        }
        let sender = self.sender.clone();
        let owned = name.to_string();
        std::thread::spawn(move || {
            let status = child.wait();
            let _ = sender.send(Event::Exited { name: owned, status });
        });
        self.pids.insert(name.to_string(), pid);
        self.running.insert(name.to_string(), pid);
        Ok(())
    }

    /// SIGTERM every running child, wait for them (SIGKILL after a grace period).
    fn stop_all(&mut self) {
        for pid in self.running.values() {
            let _ = kill(Pid::from_raw(*pid as i32), Signal::SIGTERM);
        }
        let grace = Instant::now();
        while !self.running.is_empty() {
            match self.events.recv_timeout(Duration::from_millis(100)) {
                Ok(Event::Exited { name, .. }) => {
                    self.running.remove(&name);
                }
                Ok(Event::PhysicsSaid(_)) => {}
                Err(_) if grace.elapsed() > Duration::from_secs(3) => {
                    for pid in self.running.values() {
                        let _ = kill(Pid::from_raw(*pid as i32), Signal::SIGKILL);
                    }
                }
                Err(_) => {}
            }
        }
    }
}

/// Messages of ticks not yet complete.
#[derive(Default)]
struct Assembler {
    sensors: BTreeMap<u64, [Option<LegSensors>; 6]>,
    states: BTreeMap<u64, [Option<LegState>; 6]>,
    commands: BTreeMap<u64, [Option<LegCommand>; 6]>,
    body_states: BTreeMap<u64, BodyState>,
    body_commands: BTreeMap<u64, BodyCommand>,
}

impl Assembler {
    /// All messages of `tick`, if they are all in.
    fn take(&mut self, tick: u64) -> Option<TickMessages> {
        fn complete<T>(legs: Option<&[Option<T>; 6]>) -> bool {
            legs.is_some_and(|l| l.iter().all(Option::is_some))
        }
        if !(complete(self.sensors.get(&tick))
            && complete(self.states.get(&tick))
            && complete(self.commands.get(&tick))
            && self.body_states.contains_key(&tick)
            && self.body_commands.contains_key(&tick))
        {
            return None;
        }
        Some(TickMessages {
            tick,
            sensors: self.sensors.remove(&tick)?.map(Option::unwrap),
            leg_states: self.states.remove(&tick)?.map(Option::unwrap),
            leg_commands: self.commands.remove(&tick)?.map(Option::unwrap),
            body_state: self.body_states.remove(&tick)?,
            body_command: self.body_commands.remove(&tick)?,
        })
    }
}

/// The supervisor's subscriptions: every topic of the run.
struct Subscriptions {
    sensors: Vec<iceoryx2::port::subscriber::Subscriber<iceoryx2::prelude::ipc::Service, LegSensors, ()>>,
    states: Vec<iceoryx2::port::subscriber::Subscriber<iceoryx2::prelude::ipc::Service, LegState, ()>>,
    commands: Vec<iceoryx2::port::subscriber::Subscriber<iceoryx2::prelude::ipc::Service, LegCommand, ()>>,
    body_state: iceoryx2::port::subscriber::Subscriber<iceoryx2::prelude::ipc::Service, BodyState, ()>,
    body_command: iceoryx2::port::subscriber::Subscriber<iceoryx2::prelude::ipc::Service, BodyCommand, ()>,
}

impl Subscriptions {
    fn new(node: &Node, ns: &Namespace) -> Result<Subscriptions, BusError> {
        let each = |f: &dyn Fn(LegId) -> String| LegId::ALL.map(f);
        Ok(Subscriptions {
            sensors: each(&|l| ns.leg_sensors(l)).iter().map(|n| bus::subscriber(node, n)).collect::<Result<_, _>>()?,
            states: each(&|l| ns.leg_state(l)).iter().map(|n| bus::subscriber(node, n)).collect::<Result<_, _>>()?,
            commands: each(&|l| ns.leg_command(l)).iter().map(|n| bus::subscriber(node, n)).collect::<Result<_, _>>()?,
            body_state: bus::subscriber(node, &ns.body_state())?,
            body_command: bus::subscriber(node, &ns.body_command())?,
        })
    }

    fn read_into(&self, assembler: &mut Assembler) -> Result<(), BusError> {
        for leg in 0..6 {
            for m in bus::drain(&self.sensors[leg])? {
                assembler.sensors.entry(m.stamp.tick).or_default()[leg] = Some(m);
            }
            for m in bus::drain(&self.states[leg])? {
                assembler.states.entry(m.stamp.tick).or_default()[leg] = Some(m);
            }
            for m in bus::drain(&self.commands[leg])? {
                assembler.commands.entry(m.stamp.tick).or_default()[leg] = Some(m);
            }
        }
        for m in bus::drain(&self.body_state)? {
            assembler.body_states.insert(m.stamp.tick, m);
        }
        for m in bus::drain(&self.body_command)? {
            assembler.body_commands.insert(m.stamp.tick, m);
        }
        Ok(())
    }
}

/// Run `ticks` control ticks of `setup` as separate processes; `on_tick` sees every tick's
/// messages in order. The run's resources are removed on every way out.
pub fn run(
    setup: &RunSetup,
    clock: bus::Clock,
    speed: &str,
    ticks: u64,
    stop: &Arc<AtomicBool>,
    mut on_tick: impl FnMut(&TickMessages, &Health),
) -> Result<(Metrics, ProcessFacts), RunError> {
    let namespace = unique_namespace();
    let run_dir = PathBuf::from(format!("/tmp/hexapod-run-{namespace}"));
    let mut children = Children::new();
    let result = run_in(setup, clock, speed, ticks, stop, &namespace, &run_dir, &mut children, &mut on_tick);
    children.stop_all();
    bus::remove_run_resources(&namespace);
    let _ = std::fs::remove_dir_all(&run_dir);
    result.map(|(metrics, mut facts)| {
        facts.pids = children.pids.clone();
        (metrics, facts)
    })
}

#[allow(clippy::too_many_arguments)]
fn run_in(
    setup: &RunSetup,
    clock: bus::Clock,
    speed: &str,
    ticks: u64,
    stop: &Arc<AtomicBool>,
    namespace: &Namespace,
    run_dir: &Path,
    children: &mut Children,
    on_tick: &mut dyn FnMut(&TickMessages, &Health),
) -> Result<(Metrics, ProcessFacts), RunError> {
    std::fs::create_dir_all(run_dir).map_err(|e| RunError::Setup(format!("cannot create {}: {e}", run_dir.display())))?;
    let config = run_dir.join("robot.toml");
    std::fs::write(&config, setup.robot.to_toml_string())
        .map_err(|e| RunError::Setup(format!("cannot write {}: {e}", config.display())))?;
    let common = |command: &mut Command| {
        command
            .arg("--namespace")
            .arg(namespace.as_str())
            .arg("--config")
            .arg(&config)
            .arg("--ticks")
            .arg(ticks.to_string())
            .arg("--clock")
            .arg(clock.as_str());
    };
    let angles: Vec<String> = setup.initial_joint_angles().iter().flatten().map(|a| format!("{a:?}")).collect();

    let mut physics = Command::new(sibling("physics-agent")?);
    common(&mut physics);
    physics.arg("--initial-angles").arg(angles.join(","));
    children.spawn("physics-agent", physics, true)?;
    wait_for_physics_line(children, "ready", stop)?;

    let node = bus::open_node(namespace, "supervisor")?;
    let subscriptions = Subscriptions::new(&node, namespace)?;
    let wake = bus::listener(&node, &Namespace::event_of(&namespace.body_state()))?;
    let finish = bus::notifier(&node, &bus::finish_service(namespace))?;
    let health_out = bus::publisher::<Health>(&node, &namespace.health())?;

    let mut body = Command::new(sibling("body-agent")?);
    common(&mut body);
    body.arg("--speed").arg(speed);
    if setup.mode == leg_agent::GaitMode::Free {
        body.arg("--free-gait");
    }
    children.spawn("body-agent", body, false)?;
    for leg in LegId::ALL {
        let mut command = Command::new(sibling("leg-agent")?);
        common(&mut command);
        command.arg("--leg").arg(leg.as_str()).arg("--gait").arg(setup.mode.to_string());
        children.spawn(&format!("leg-agent {leg}"), command, false)?;
    }
    bus::notify(&bus::notifier(&node, &bus::ready_service(namespace))?, bus::READY_SUPERVISOR)?;

    let mut metrics = Metrics::new(setup.robot.physics.control_period);
    let mut assembler = Assembler::default();
    let mut next = 0;
    let mut facts = ProcessFacts::default();
    let mut finished = 0;
    while finished < children.pids.len() {
        if stop.load(Ordering::Relaxed) {
            return Err(RunError::Interrupted);
        }
        bus::wait_events(&wake, Duration::from_millis(20))?;
        subscriptions.read_into(&mut assembler)?;
        while let Some(tick) = assembler.take(next) {
            metrics.record(&tick);
            // Every leg that sent this tick's messages was alive in its incarnation.
            let mut health = Health::all_alive(tick.tick, tick.leg_states.map(|s| s.incarnation));
            health.stamp.publish_ns = bus::monotonic_ns();
            bus::send(&health_out, health)?;
            on_tick(&tick, &health);
            next += 1;
        }
        if next == ticks {
            bus::notify(&finish, 0)?;
        }
        while let Ok(event) = children.events.try_recv() {
            match event {
                Event::PhysicsSaid(line) => {
                    if let Some(n) = line.strip_prefix("deadline_misses=") {
                        facts.deadline_misses = n.trim().parse().unwrap_or(0);
                    }
                }
                Event::Exited { name, status } => {
                    let pid = children.running.remove(&name).unwrap_or(0);
                    match status {
                        Ok(status) if status.success() && next == ticks => finished += 1,
                        Ok(status) if status.success() => {
                            return Err(RunError::Child { name, pid, what: format!("exited early, at tick {next} of {ticks}") });
                        }
                        Ok(status) => return Err(RunError::Child { name, pid, what: format!("failed: {status}") }),
                        Err(e) => return Err(RunError::Child { name, pid, what: format!("could not be waited for: {e}") }),
                    }
                }
            }
        }
    }
    facts.dropped = (ticks - next) * Metrics::MESSAGES_PER_TICK;
    Ok((metrics, facts))
}

fn wait_for_physics_line(children: &mut Children, expected: &str, stop: &Arc<AtomicBool>) -> Result<(), RunError> {
    let started = Instant::now();
    loop {
        if stop.load(Ordering::Relaxed) {
            return Err(RunError::Interrupted);
        }
        match children.events.recv_timeout(Duration::from_millis(100)) {
            Ok(Event::PhysicsSaid(line)) if line == expected => return Ok(()),
            Ok(Event::PhysicsSaid(_)) => {}
            Ok(Event::Exited { name, status }) => {
                let pid = children.running.remove(&name).unwrap_or(0);
                return Err(RunError::Child { name, pid, what: format!("exited before it was ready: {status:?}") });
            }
            Err(_) if started.elapsed() > Duration::from_secs(30) => {
                return Err(RunError::Setup("physics-agent did not get ready within 30 s".into()));
            }
            Err(_) => {}
        }
    }
}

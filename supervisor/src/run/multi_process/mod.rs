//! The multi-process run: the supervisor launches physics, the body agent and six legs as
//! separate processes on a run-private iceoryx2 namespace, reads every message they
//! exchange (the recorder's view), supervises them, and tears everything down at the end.
//!
//! Start: physics first (it prints `ready` once its listeners exist), then the body and the
//! legs; each announces on `system/ready` when its ports exist, the supervisor too after
//! its subscribers; physics starts tick 0 when all eight have. End: every agent waits on
//! `system/finish` after its last tick until the supervisor has read all ticks, so nothing
//! is lost when publishers go away. Every child dies with the supervisor (PR_SET_PDEATHSIG).
//!
//! Supervision (OTP-style, one-for-one): a scheduled fault is sent while physics holds the
//! clock at its tick; a leg or the body that dies (reaped at once) is reported to physics,
//! which takes it down; one that physics finds hung is killed. Either way the supervisor
//! removes the dead node's iceoryx2 resources and starts the next incarnation, which joins
//! at the tick physics fixed. More restarts than the restart intensity allows stop the run.
//! Physics dying ends the run with an error naming it.
//!
//! Modules: `children` (spawn, reap, stop; `job_control`: Ctrl-Z and fg carried over to
//! them), `assembly` (the recorder's view, tick by tick),
//! `injection` (faults and restarts), `status` (the control socket's requests); this file
//! is the run itself: start, the supervision loop, physics' notes, children's exits.

mod assembly;
mod children;
mod injection;
mod job_control;
mod status;

use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;
use std::process::{Command, ExitStatus};
use std::time::{Duration, Instant};

use physics_agent::miss_causes::MissCounts;
use runtime::bus::{self, BusError, EventNotifier, Node, Pub, RunPaths, Sub};
use runtime::latency::LatencyRecorder;
use runtime::launch::AgentLaunch;
use schemas::{AgentId, DownCause, Health, LegId, Liveness, Namespace, NoteKind, SupervisionNote};

use self::assembly::{Assembler, Subscriptions};
use self::children::{Children, Event};
use crate::run::RunError;
use crate::run::control::ControlSocket;
use crate::run::registry;
use crate::run::remote::HostLossPolicy;
use crate::run::setup::RunSetup;
use crate::run::stop::{StopRequest, StoppedBy};
use crate::run::supervision::{FaultLog, RestartPolicy, judge_loss};
use crate::tick::{TickMessages, expected_message_count};

/// How long the supervisor waits for a killed child to be reaped.
const REAP_TIMEOUT: Duration = Duration::from_secs(5);
/// How long physics may take to say it is ready.
const READY_TIMEOUT: Duration = Duration::from_secs(30);

/// What only a multi-process run knows.
#[derive(Debug, Clone, Default)]
pub struct ProcessFacts {
    /// The newest process of each agent.
    pub pids: BTreeMap<String, u32>,
    pub deadline_misses: u64,
    /// Of those, the legs' (the rest are the body's).
    pub leg_deadline_misses: u64,
    /// Why each of the legs' misses happened (realtime clock; in lockstep only hangs miss).
    pub leg_miss_causes: MissCounts,
    /// Messages expected but never read.
    pub dropped: u64,
    pub faults: FaultLog,
    /// Dead iceoryx2 nodes the supervisor removed.
    pub dead_nodes_removed: u64,
    /// The in-band latency histograms of all processes, merged.
    pub latency: LatencyRecorder,
    /// The same of each process incarnation, by `<process>-<incarnation>` (`leg-L2-1`).
    pub latency_by_process: BTreeMap<String, LatencyRecorder>,
    /// Realtime clock: how often physics started a tick so late that the schedule slipped,
    /// and the time lost in all (us).
    pub clock_slips: u64,
    pub clock_slipped_us: u64,
    /// CPU time physics' stepping thread spent in the run (us): no run can take less wall time.
    pub physics_thread_cpu_us: u64,
    /// Whether the run ended at its last tick or was stopped before.
    pub stopped_by: StoppedBy,
}

impl ProcessFacts {
    /// The facts of a run that had to run to its end (a benchmark's), or why it did not.
    pub fn completed(self) -> Result<ProcessFacts, RunError> {
        match self.stopped_by.as_error() {
            Some(stopped) => Err(stopped),
            None => Ok(self),
        }
    }
}

/// A fresh namespace for one run: process id and time, so parallel runs never collide.
pub fn unique_namespace() -> Namespace {
    let nanos = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.subsec_nanos());
    Namespace::new(&format!("r{}-{nanos:09}", std::process::id())).expect("a valid namespace")
}

/// A binary of the workspace that could not be found next to this executable.
#[derive(Debug, thiserror::Error)]
pub enum FindBinaryError {
    #[error("cannot locate myself: {source}")]
    CurrentExe { source: std::io::Error },
    #[error("executable {} has no directory", exe.display())]
    NoDirectory { exe: PathBuf },
    #[error("cannot find the {name} binary next to {}: build the whole workspace (cargo build --workspace)", exe.display())]
    NotFound { name: String, exe: PathBuf },
}

/// The agent binaries, found next to this executable.
pub(crate) fn sibling(name: &str) -> Result<PathBuf, FindBinaryError> {
    let exe = std::env::current_exe().map_err(|source| FindBinaryError::CurrentExe { source })?;
    let directory = exe.parent().ok_or_else(|| FindBinaryError::NoDirectory { exe: exe.clone() })?;
    // Test binaries live one level deeper (target/<profile>/deps).
    [directory.join(name), directory.join("..").join(name)]
        .into_iter()
        .find(|p| p.is_file())
        .ok_or_else(|| FindBinaryError::NotFound { name: name.to_string(), exe: exe.clone() })
}

/// Run `ticks` control ticks of `setup` as separate processes; `on_tick` sees every tick's
/// messages and health in order (what it makes of them is the caller's business). Stale runs of this machine are cleaned first; this run's
/// resources are removed on every way out.
pub fn run(
    setup: &RunSetup,
    clock: schemas::Clock,
    ticks: u64,
    stop: &StopRequest,
    mut on_tick: impl FnMut(&TickMessages),
) -> Result<ProcessFacts, RunError> {
    registry::clean_stale();
    let namespace = unique_namespace();
    let paths = registry::create(&namespace)?;
    let mut children = Children::new();
    let result =
        Supervisor::start(setup, clock, ticks, &paths, &mut children).and_then(|mut supervisor| supervisor.supervise(stop, &mut on_tick));
    children.stop_all();
    // Every process has ended: its latency histograms are complete.
    let latency = LatencyRecorder::load_each(&paths.latency_dir());
    bus::remove_run_resources(&paths);
    let mut facts = result?;
    facts.pids = children.pids.clone();
    facts.latency_by_process = latency?;
    for recorder in facts.latency_by_process.values() {
        facts.latency.merge(recorder);
    }
    Ok(facts)
}

/// One multi-process run in progress.
struct Supervisor<'a> {
    setup: &'a RunSetup,
    clock: schemas::Clock,
    ticks: u64,
    paths: &'a RunPaths,
    children: &'a mut Children,
    node: Node,
    subscriptions: Subscriptions,
    /// The messages read so far of ticks not yet complete.
    assembler: Assembler,
    wake: bus::EventListener,
    finish: EventNotifier,
    health_out: Pub<Health>,
    notes_out: Pub<SupervisionNote>,
    notes_in: Sub<SupervisionNote>,
    physics_inbox: EventNotifier,
    control: ControlSocket,
    liveness: Liveness,
    log: FaultLog,
    policy: RestartPolicy,
    /// Processes the supervisor killed itself: their exits are no crash.
    killed: BTreeSet<u32>,
    /// The incarnation each agent process runs, by pid.
    incarnations: BTreeMap<u32, u32>,
    /// SIGCONTs due: when, to which process.
    continues: Vec<(Instant, String, u32)>,
    /// The next tick to assemble.
    next: u64,
    physics_finished: bool,
    facts: ProcessFacts,
}

impl<'a> Supervisor<'a> {
    fn start(
        setup: &'a RunSetup,
        clock: schemas::Clock,
        ticks: u64,
        paths: &'a RunPaths,
        children: &'a mut Children,
    ) -> Result<Supervisor<'a>, RunError> {
        let config = paths.robot_config();
        std::fs::write(&config, setup.robot.to_toml_string()).map_err(|source| RunError::WriteRobot { path: config.clone(), source })?;
        let control = ControlSocket::bind(&paths.control_socket())?;
        let namespace = &paths.namespace;
        let angles: Vec<String> = setup.initial_joint_angles().iter().flatten().map(|a| format!("{a:?}")).collect();
        let hold_ticks: Vec<String> = setup.faults.hold_ticks().iter().map(u64::to_string).collect();
        // The hosts first: one that cannot be reached stops the run before anything runs.
        for host in &setup.placement.hosts {
            children.add_host(paths, setup.robot.to_toml_string(), host, setup.placement.zenoh_config.as_deref())?;
        }
        let mut physics = Command::new(sibling("physics-agent")?);
        physics.args(launch(paths, ticks, clock, 1, 0).to_args()).arg("--initial-angles").arg(angles.join(","));
        physics.arg("--terrain").arg(setup.terrain.to_string());
        if !hold_ticks.is_empty() {
            physics.arg("--hold-ticks").arg(hold_ticks.join(","));
        }
        children.spawn("physics-agent", physics, true)?;
        wait_for_physics_line(children, "ready")?;

        let node = bus::open_node(paths, "supervisor")?;
        let mut supervisor = Supervisor {
            setup,
            clock,
            ticks,
            paths,
            subscriptions: Subscriptions::new(&node, namespace)?,
            assembler: Assembler::default(),
            wake: bus::listener(&node, &namespace.supervisor_inbox())?,
            finish: bus::notifier(&node, &namespace.finish())?,
            health_out: bus::publisher::<Health>(&node, &namespace.health())?,
            notes_out: bus::publisher(&node, &namespace.supervisor_notes())?,
            notes_in: bus::subscriber(&node, &namespace.physics_notes())?,
            physics_inbox: bus::notifier(&node, &namespace.physics_inbox())?,
            node,
            children,
            control,
            liveness: Liveness::new(),
            log: FaultLog::default(),
            policy: RestartPolicy::new(&setup.robot.supervision, setup.robot.physics.control_period),
            killed: BTreeSet::new(),
            incarnations: BTreeMap::new(),
            continues: Vec::new(),
            next: 0,
            physics_finished: false,
            facts: ProcessFacts::default(),
        };
        for agent in AgentId::ALL {
            supervisor.spawn_agent(agent, 1, 0)?;
        }
        bus::notify(&bus::notifier(&supervisor.node, &namespace.ready())?, schemas::services::READY_SUPERVISOR)?;
        Ok(supervisor)
    }

    /// Start an incarnation of `agent` that acts from `join_tick` on, here or on the host
    /// daemon it is placed on.
    fn spawn_agent(&mut self, agent: AgentId, incarnation: u32, join_tick: u64) -> Result<u32, RunError> {
        let launch = launch(self.paths, self.ticks, self.clock, incarnation, join_tick);
        let (binary, own): (&str, Vec<String>) = match agent {
            AgentId::Leg(leg) => (
                "leg-agent",
                vec![
                    "--leg".into(),
                    leg.as_str().into(),
                    "--gait".into(),
                    self.setup.mode.to_string(),
                    "--disable-rules".into(),
                    self.setup.switches.disabled(),
                ],
            ),
            AgentId::Body => {
                let mut own = vec!["--velocity".into(), self.setup.profile.to_string()];
                if self.setup.mode == leg_agent::GaitMode::Free {
                    own.push("--free-gait".into());
                }
                ("body-agent", own)
            }
        };
        // On its host, unless that host was lost (then here).
        let pid = if let Some(host) = self.setup.placement.host_of(agent).and_then(|h| self.children.live_host_index(h)) {
            self.children.spawn_remote(&agent.process_name(), host, binary, &launch, own)?
        } else {
            let mut command = Command::new(sibling(binary)?);
            command.args(launch.to_args()).args(own);
            self.children.spawn(&agent.process_name(), command, false)?
        };
        self.incarnations.insert(pid, incarnation);
        Ok(pid)
    }

    /// A note to physics' clock about `agents`, those in `lost` killed for good.
    fn tell_physics(&self, kind: NoteKind, tick: u64, agents: u8, lost: u8) -> Result<(), BusError> {
        let mut note = SupervisionNote::new(kind, tick, agents);
        note.lost = lost;
        self.send_to_physics(note)
    }

    fn send_to_physics(&self, mut note: SupervisionNote) -> Result<(), BusError> {
        note.stamp.publish_ns = bus::monotonic_ns();
        bus::send(&self.notes_out, note)?;
        bus::notify(&self.physics_inbox, schemas::services::READY_SUPERVISOR)
    }

    /// Read everything until the last tick is assembled and every child has exited, or until
    /// the run is stopped: by `stop`, the restart intensity, or a lost host by the placement's
    /// policy (`facts.stopped_by` says which; the children are stopped by the caller).
    fn supervise(&mut self, stop: &StopRequest, on_tick: &mut dyn FnMut(&TickMessages)) -> Result<ProcessFacts, RunError> {
        let mut messages = 0;
        let mut finish_sent = false;
        while !(self.next == self.ticks && self.children.running.is_empty()) {
            if let Some(signal) = stop.requested() {
                self.facts.stopped_by = StoppedBy::Signal(signal);
                break;
            }
            match self.supervise_once(&mut messages, &mut finish_sent, on_tick) {
                Ok(()) => {}
                Err(RunError::RestartIntensity(exceeded)) => {
                    self.facts.stopped_by = StoppedBy::RestartIntensity(exceeded);
                    break;
                }
                Err(RunError::HostLost { placement }) => {
                    self.facts.stopped_by = StoppedBy::HostLost { placement };
                    break;
                }
                Err(RunError::LegLoss(stop)) => {
                    self.facts.stopped_by = StoppedBy::LegLoss(stop);
                    break;
                }
                Err(failure) => return Err(failure),
            }
        }
        let expected: u64 = (0..self.next).map(|t| self.expected_messages(t)).sum();
        self.facts.dropped = expected.saturating_sub(messages);
        self.facts.faults = self.log.clone();
        Ok(std::mem::take(&mut self.facts))
    }

    /// One round of supervision: wait for news, assemble the ticks that are complete, hear
    /// the notes, the children's exits and the control socket.
    fn supervise_once(
        &mut self,
        messages: &mut u64,
        finish_sent: &mut bool,
        on_tick: &mut dyn FnMut(&TickMessages),
    ) -> Result<(), RunError> {
        bus::wait_events(&self.wake, Duration::from_millis(20))?;
        self.subscriptions.read_into(&mut self.assembler)?;
        for note in bus::drain(&self.notes_in)? {
            self.on_note(note)?;
        }
        while let Some(tick) = self.assembler.take(self.next, &self.liveness, self.physics_finished) {
            *messages += tick.message_count();
            self.assembled(&tick, on_tick)?;
        }
        if self.next == self.ticks && !*finish_sent {
            bus::notify(&self.finish, 0)?;
            *finish_sent = true;
        }
        while let Some(event) = self.children.try_event() {
            self.on_child_event(event)?;
        }
        self.send_due_continues();
        for pending in self.control.poll() {
            self.answer(pending);
        }
        Ok(())
    }

    /// Messages tick `tick` should hold: the sensors and body state always, a state and a
    /// command from every leg and a command from the body that took part.
    fn expected_messages(&self, tick: u64) -> u64 {
        let up_legs = LegId::ALL.iter().filter(|&&l| self.liveness.is_up(AgentId::Leg(l), tick)).count();
        expected_message_count(up_legs, self.liveness.is_up(AgentId::Body, tick))
    }

    fn assembled(&mut self, tick: &TickMessages, on_tick: &mut dyn FnMut(&TickMessages)) -> Result<(), BusError> {
        // A new incarnation's first command ends its restart's accounting.
        for agent in AgentId::in_mask(self.liveness.joining_at(tick.tick)) {
            let command = match agent {
                AgentId::Leg(leg) => tick.leg_commands[leg.index()].map(|c| c.stamp),
                AgentId::Body => tick.body_command.map(|c| c.stamp),
            };
            if let Some(stamp) = command {
                self.log.commanded(agent, tick.tick, stamp.publish_ns);
            }
        }
        let mut health = self.liveness.health(tick.tick);
        health.stamp.publish_ns = bus::monotonic_ns();
        bus::send(&self.health_out, health)?;
        on_tick(&TickMessages { health: Some(health), ..*tick });
        self.next += 1;
        Ok(())
    }

    fn on_note(&mut self, note: SupervisionNote) -> Result<(), RunError> {
        match note.kind() {
            NoteKind::Holding => self.inject_scheduled(note.stamp.tick),
            NoteKind::Down => {
                let cause = DownCause::from_code(note.cause).unwrap_or(DownCause::Dead);
                let join = (note.join_tick > 0).then_some(note.join_tick);
                for agent in AgentId::in_mask(note.agents) {
                    let window = if note.lost & agent.bit() != 0 {
                        self.liveness.mark_lost(agent, note.stamp.tick, cause)
                    } else {
                        self.liveness.mark_down(agent, note.stamp.tick, join, cause)
                    };
                    let detected = (cause == DownCause::Hung).then_some(note.stamp.publish_ns);
                    self.log.went_down(window, detected);
                    self.policy.check(&self.liveness, &window)?;
                    let robot = &self.setup.robot;
                    judge_loss(
                        self.setup.on_leg_loss,
                        &self.liveness,
                        &self.log,
                        &window,
                        &robot.supervision,
                        robot.physics.control_period,
                    )?;
                    self.restart(window)?;
                }
                Ok(())
            }
            NoteKind::Joined => {
                for agent in AgentId::in_mask(note.agents) {
                    self.liveness.set_join(agent, note.stamp.tick);
                    self.log.joined(agent, note.stamp.tick);
                }
                Ok(())
            }
            _ => Ok(()),
        }
    }

    fn on_child_event(&mut self, event: Event) -> Result<(), RunError> {
        match event {
            Event::PhysicsSaid(line) => {
                if let Some(slips) = line.strip_prefix("clock_slips=") {
                    let mut numbers = slips.split(" clock_slipped_us=").map(|n| n.trim().parse().unwrap_or(0));
                    self.facts.clock_slips = numbers.next().unwrap_or(0);
                    self.facts.clock_slipped_us = numbers.next().unwrap_or(0);
                }
                if let Some(causes) = MissCounts::from_line(&line) {
                    self.facts.leg_miss_causes = causes;
                }
                if let Some(n) = line.strip_prefix("leg_deadline_misses=") {
                    self.facts.leg_deadline_misses = n.trim().parse().unwrap_or(0);
                }
                if let Some(n) = line.strip_prefix("thread_cpu_us=") {
                    self.facts.physics_thread_cpu_us = n.trim().parse().unwrap_or(0);
                }
                if let Some(n) = line.strip_prefix("deadline_misses=") {
                    self.facts.deadline_misses = n.trim().parse().unwrap_or(0);
                    self.physics_finished = true;
                }
                Ok(())
            }
            Event::HostLost { placement } => self.host_lost(&placement),
            Event::Exited { name, pid, status, at_ns } => {
                self.children.reaped(&name, pid);
                let incarnation = self.incarnations.remove(&pid).unwrap_or(0);
                if self.killed.remove(&pid) {
                    return Ok(());
                }
                let agent = AgentId::ALL.into_iter().find(|a| a.process_name() == name);
                match (agent, status) {
                    (_, Ok(status)) if status.success() && self.next == self.ticks => Ok(()),
                    // Before the first tick a death is a failure to start, not a fault to heal.
                    (Some(_), status) if self.next == 0 => Err(RunError::Child { name, pid, what: describe(&status) }),
                    (Some(agent), status) if !self.physics_finished => {
                        // Died by itself (or by a signal from outside): physics takes it down
                        // (a new incarnation that dies before it connects: when it has not
                        // connected in time, see `physics_agent::clock`).
                        eprintln!("warning: {name} (pid {pid}) {}", describe(&status));
                        self.log.detected(agent, at_ns);
                        let mut note = SupervisionNote::new(NoteKind::Died, self.next, agent.bit());
                        note.incarnation = incarnation;
                        self.send_to_physics(note)?;
                        Ok(())
                    }
                    // An agent that stepped every tick waits for the recorder's finish, and
                    // gives up after a while: the recorder is stuck at an incomplete tick.
                    (_, Ok(status)) if status.success() => {
                        let missing: Vec<String> = self.assembler.lacking(self.next, &self.liveness).map(|p| p.to_string()).collect();
                        let missing = missing.join(", ");
                        let what = format!(
                            "stepped every tick and stopped waiting for the recorder, which is stuck at tick {} of {}: it lacks {missing}",
                            self.next, self.ticks
                        );
                        Err(RunError::Child { name, pid, what })
                    }
                    (_, status) => Err(RunError::Child { name, pid, what: describe(&status) }),
                }
            }
        }
    }
}

impl Supervisor<'_> {
    /// A host daemon vanished, and its agents with it: by the placement's policy, stop the
    /// run naming it, or tell physics they died (their restarts start here, `spawn_agent`).
    fn host_lost(&mut self, placement: &str) -> Result<(), RunError> {
        let gone = RunError::HostLost { placement: placement.to_string() };
        if self.physics_finished {
            return Ok(());
        }
        if self.next == 0 || self.setup.placement.on_host_loss == HostLossPolicy::Stop {
            return Err(gone);
        }
        let host = self.setup.placement.hosts.iter().find(|h| h.to_string() == placement);
        let agents: Vec<AgentId> = host.map(|h| h.agents.clone()).unwrap_or_default();
        eprintln!("warning: {gone}: restarting {} here", agents.iter().map(|a| a.to_string()).collect::<Vec<_>>().join(", "));
        let now = bus::monotonic_ns();
        let mut mask = 0;
        for agent in agents {
            self.log.host_lost(agent, now);
            mask |= agent.bit();
        }
        Ok(self.tell_physics(NoteKind::Died, self.next, mask, 0)?)
    }
}

/// The launch arguments of an agent of this run.
fn launch(paths: &RunPaths, ticks: u64, clock: schemas::Clock, incarnation: u32, join_tick: u64) -> AgentLaunch {
    AgentLaunch { namespace: paths.namespace.to_string(), run_dir: paths.dir.clone(), ticks, clock, incarnation, join_tick }
}

fn describe(status: &std::io::Result<ExitStatus>) -> String {
    match status {
        Ok(status) => format!("exited before the run ended: {status}"),
        Err(e) => format!("could not be waited for: {e}"),
    }
}

fn wait_for_physics_line(children: &mut Children, expected: &str) -> Result<(), RunError> {
    let started = Instant::now();
    loop {
        match children.event_within(Duration::from_millis(100)) {
            Some(Event::PhysicsSaid(line)) if line == expected => return Ok(()),
            Some(Event::PhysicsSaid(_) | Event::HostLost { .. }) => {}
            Some(Event::Exited { name, pid, status, .. }) => {
                children.reaped(&name, pid);
                return Err(RunError::Child { name, pid, what: format!("exited before it was ready: {status:?}") });
            }
            None if started.elapsed() > READY_TIMEOUT => {
                return Err(RunError::PhysicsNotReady { seconds: READY_TIMEOUT.as_secs() });
            }
            None => {}
        }
    }
}

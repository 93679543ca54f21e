//! The bus: how every process opens the run's iceoryx2 node and services, with the same
//! limits everywhere (a service created by one process must be openable by all others).
//!
//! Isolation: every run has its own private directory (which holds its iceoryx2 root) and a
//! shared-memory prefix derived from its [`Namespace`], so parallel runs (and tests) never
//! see each other and a run's leftovers can be removed by name ([`remove_run_resources`]).

use std::fmt::Debug;
use std::path::PathBuf;
use std::time::Duration;

use iceoryx2::node::{NodeCreationFailure, NodeListFailure};
use iceoryx2::port::listener::{Listener, ListenerCreateError, ListenerWaitError};
use iceoryx2::port::notifier::{Notifier, NotifierCreateError, NotifierNotifyError};
use iceoryx2::port::publisher::{Publisher, PublisherCreateError};
use iceoryx2::port::subscriber::{Subscriber, SubscriberCreateError};
use iceoryx2::port::{ReceiveError, SendError};
use iceoryx2::prelude::*;
use iceoryx2::service::builder::event::EventOpenOrCreateError;
use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenOrCreateError;
use iceoryx2::service::service_name::ServiceNameError;

use schemas::Namespace;

/// Nodes of a run: physics, body, six legs (and restarted incarnations), the supervisor.
pub const MAX_NODES: usize = 32;
/// Publishers per topic: one, plus a restarted incarnation overlapping a dead one.
pub const MAX_PUBLISHERS: usize = 4;
/// Subscribers per topic: a leg's state is read by up to five legs, the body and the recorder.
pub const MAX_SUBSCRIBERS: usize = 16;
/// Samples a subscriber can hold unread: lockstep readers take one a tick; the recorder may
/// fall behind by this many ticks (1.3 s at 200 Hz) before it loses data.
pub const SUBSCRIBER_BUFFER: usize = 256;

/// Where one run lives: its namespace and its private directory (created fresh with mode
/// 0700 by the supervisor), which holds the robot description the agents read, the iceoryx2
/// root, the supervisor's control socket and `run.json`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RunPaths {
    pub namespace: Namespace,
    pub dir: PathBuf,
}

impl RunPaths {
    pub fn new(namespace: Namespace, dir: impl Into<PathBuf>) -> RunPaths {
        RunPaths { namespace, dir: dir.into() }
    }

    /// The iceoryx2 root directory (its files live there, nowhere else).
    pub fn iceoryx_root(&self) -> String {
        format!("{}/iox2/", self.dir.display())
    }

    /// The robot description every agent of the run reads.
    pub fn robot_config(&self) -> PathBuf {
        self.dir.join("robot.toml")
    }

    /// The supervisor's control socket (`hexapod ps`, `hexapod fault`).
    pub fn control_socket(&self) -> PathBuf {
        self.dir.join("control.sock")
    }

    /// Where each process leaves its latency histograms when it ends (see [`crate::latency`]).
    pub fn latency_dir(&self) -> PathBuf {
        self.dir.join("latency")
    }

    /// Write one process's latency histograms into [`RunPaths::latency_dir`]; each
    /// incarnation its own file.
    pub fn save_latency(
        &self,
        process: &str,
        incarnation: u32,
        recorder: &crate::latency::LatencyRecorder,
    ) -> Result<(), crate::latency::LatencyFileError> {
        let dir = self.latency_dir();
        std::fs::create_dir_all(&dir).map_err(|source| crate::latency::LatencyFileError::Io { path: dir.clone(), source })?;
        recorder.save(&dir.join(format!("{process}-{incarnation}.hdr")))
    }

    /// What `hexapod ps` reads of a run: namespace and supervisor (see the supervisor's
    /// `live_runs`).
    pub fn info_file(&self) -> PathBuf {
        self.dir.join("run.json")
    }
}

/// A failure of the bus: the operation, the service or name it was on where the call knows
/// it, and iceoryx2's own error as the source.
#[derive(Debug, Clone, thiserror::Error)]
pub enum BusError {
    #[error("iceoryx2: root path {path:?}: {source}")]
    RootPath { path: String, source: SemanticStringError },
    #[error("iceoryx2: shared-memory prefix {prefix:?}: {source}")]
    Prefix { prefix: String, source: SemanticStringError },
    #[error("iceoryx2: node name {name:?}: {source}")]
    NodeName { name: String, source: SemanticStringError },
    #[error("iceoryx2: cannot create node {name}: {source}")]
    CreateNode { name: String, source: NodeCreationFailure },
    #[error("iceoryx2: service name {name:?}: {source}")]
    ServiceName { name: String, source: ServiceNameError },
    #[error("iceoryx2: cannot open {service}: {source}")]
    OpenPubSub { service: String, source: PublishSubscribeOpenOrCreateError },
    #[error("iceoryx2: cannot open event {service}: {source}")]
    OpenEvent { service: String, source: EventOpenOrCreateError },
    #[error("iceoryx2: cannot create a publisher of {service}: {source}")]
    CreatePublisher { service: String, source: PublisherCreateError },
    #[error("iceoryx2: cannot create a subscriber of {service}: {source}")]
    CreateSubscriber { service: String, source: SubscriberCreateError },
    #[error("iceoryx2: cannot create a notifier of {service}: {source}")]
    CreateNotifier { service: String, source: NotifierCreateError },
    #[error("iceoryx2: cannot create a listener of {service}: {source}")]
    CreateListener { service: String, source: ListenerCreateError },
    #[error("iceoryx2: cannot send: {source}")]
    Send { source: SendError },
    #[error("iceoryx2: cannot receive: {source}")]
    Receive { source: ReceiveError },
    #[error("iceoryx2: cannot notify: {source}")]
    Notify { source: NotifierNotifyError },
    #[error("iceoryx2: cannot take a listener's events: {source}")]
    Listen { source: ListenerWaitError },
    #[error("iceoryx2: cannot poll the listeners: {source}")]
    Poll { source: nix::errno::Errno },
    #[error("iceoryx2: cannot list the run's nodes: {source}")]
    ListNodes { source: NodeListFailure },
    /// [`next_batch`]: nothing arrived for this long (the run is gone).
    #[error("no input for {seconds} s")]
    Idle { seconds: f64 },
}

pub type Node = iceoryx2::node::Node<ipc::Service>;
pub type Pub<T> = Publisher<ipc::Service, T, ()>;
pub type Sub<T> = Subscriber<ipc::Service, T, ()>;
pub type EventListener = Listener<ipc::Service>;
pub type EventNotifier = Notifier<ipc::Service>;

/// The shared-memory name prefix of a run (its `/dev/shm` entries all start with it).
pub fn run_prefix(namespace: &Namespace) -> String {
    format!("hexapod_{namespace}_")
}

/// The iceoryx2 configuration of a run.
pub fn run_config(run: &RunPaths) -> Result<Config, BusError> {
    let mut config = Config::default();
    let path = run.iceoryx_root();
    let root = Path::new(path.as_bytes()).map_err(|source| BusError::RootPath { path: path.clone(), source })?;
    config.global.set_root_path(&root);
    let prefix = run_prefix(&run.namespace);
    config.global.prefix = FileName::new(prefix.as_bytes()).map_err(|source| BusError::Prefix { prefix: prefix.clone(), source })?;
    Ok(config)
}

/// Open this process's node in the run. iceoryx2's own logging is limited to errors.
pub fn open_node(run: &RunPaths, name: &str) -> Result<Node, BusError> {
    set_log_level(LogLevel::Error);
    let config = run_config(run)?;
    let node_name = NodeName::new(name).map_err(|source| BusError::NodeName { name: name.to_string(), source })?;
    NodeBuilder::new()
        .name(&node_name)
        .config(&config)
        .create::<ipc::Service>()
        .map_err(|source| BusError::CreateNode { name: name.to_string(), source })
}

fn service_name(name: &str) -> Result<ServiceName, BusError> {
    ServiceName::new(name).map_err(|source| BusError::ServiceName { name: name.to_string(), source })
}

fn pubsub<T: ZeroCopySend + Debug + 'static>(
    node: &Node,
    name: &str,
) -> Result<iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, T, ()>, BusError> {
    node.service_builder(&service_name(name)?)
        .publish_subscribe::<T>()
        .max_publishers(MAX_PUBLISHERS)
        .max_subscribers(MAX_SUBSCRIBERS)
        .max_nodes(MAX_NODES)
        .history_size(0)
        .subscriber_max_buffer_size(SUBSCRIBER_BUFFER)
        .subscriber_max_borrowed_samples(2)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(|source| BusError::OpenPubSub { service: name.to_string(), source })
}

fn event(node: &Node, name: &str) -> Result<iceoryx2::service::port_factory::event::PortFactory<ipc::Service>, BusError> {
    node.service_builder(&service_name(name)?)
        .event()
        .max_notifiers(MAX_NODES)
        .max_listeners(MAX_SUBSCRIBERS)
        .max_nodes(MAX_NODES)
        .event_id_max_value(15)
        .open_or_create()
        .map_err(|source| BusError::OpenEvent { service: name.to_string(), source })
}

pub fn publisher<T: ZeroCopySend + Debug + 'static>(node: &Node, name: &str) -> Result<Publisher<ipc::Service, T, ()>, BusError> {
    pubsub::<T>(node, name)?.publisher_builder().create().map_err(|source| BusError::CreatePublisher { service: name.to_string(), source })
}

pub fn subscriber<T: ZeroCopySend + Debug + 'static>(node: &Node, name: &str) -> Result<Subscriber<ipc::Service, T, ()>, BusError> {
    pubsub::<T>(node, name)?
        .subscriber_builder()
        .create()
        .map_err(|source| BusError::CreateSubscriber { service: name.to_string(), source })
}

/// A notifier of the event service `name` (e.g. `Namespace::event_of(pubsub)`, the
/// companion event of a pub-sub service).
pub fn notifier(node: &Node, name: &str) -> Result<Notifier<ipc::Service>, BusError> {
    event(node, name)?.notifier_builder().create().map_err(|source| BusError::CreateNotifier { service: name.to_string(), source })
}

/// A listener of the event service `name`.
pub fn listener(node: &Node, name: &str) -> Result<Listener<ipc::Service>, BusError> {
    event(node, name)?.listener_builder().create().map_err(|source| BusError::CreateListener { service: name.to_string(), source })
}

/// `CLOCK_MONOTONIC` in nanoseconds: the publish time stamped on every message.
pub fn monotonic_ns() -> u64 {
    let now = nix::time::clock_gettime(nix::time::ClockId::CLOCK_MONOTONIC).expect("CLOCK_MONOTONIC is available");
    now.tv_sec() as u64 * 1_000_000_000 + now.tv_nsec() as u64
}

/// Make this process die with its parent (the supervisor), even if the parent is killed:
/// `PR_SET_PDEATHSIG` with SIGTERM (the agents install no handler, so it ends them; the
/// supervisor, or the next run's cleanup, removes what they leave).
/// If the parent is already gone (it died between fork and here), exit at once.
pub fn die_with_parent(expected_parent: Option<i32>) {
    let _ = nix::sys::prctl::set_pdeathsig(nix::sys::signal::Signal::SIGTERM);
    if expected_parent.is_some_and(|parent| nix::unistd::getppid().as_raw() != parent) {
        std::process::exit(1);
    }
}

/// An agent binary's `main` after argument parsing: die with the supervisor, run, and turn
/// the outcome into the exit code (failures are printed as `<who>: <error>`).
pub fn run_agent<T, E: std::fmt::Display>(who: &str, run: impl FnOnce() -> Result<T, E>) -> std::process::ExitCode {
    die_with_parent(std::env::var(SUPERVISOR_PID_ENV).ok().and_then(|p| p.parse().ok()));
    match run() {
        Ok(_) => std::process::ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("{who}: {error}");
            std::process::ExitCode::FAILURE
        }
    }
}

/// The environment variable through which the supervisor tells a child its pid.
pub const SUPERVISOR_PID_ENV: &str = "HEXAPOD_SUPERVISOR_PID";

/// Publish one sample (copied into shared memory).
pub fn send<T: ZeroCopySend + Debug + Copy + 'static>(publisher: &Publisher<ipc::Service, T, ()>, value: T) -> Result<(), BusError> {
    publisher.send_copy(value).map(|_| ()).map_err(|source| BusError::Send { source })
}

/// Wake the listeners of an event service, with an event id.
pub fn notify(notifier: &Notifier<ipc::Service>, id: usize) -> Result<(), BusError> {
    notifier.notify_with_custom_event_id(EventId::new(id)).map(|_| ()).map_err(|source| BusError::Notify { source })
}

/// Every sample waiting in a subscriber's queue, oldest first.
pub fn drain<T: ZeroCopySend + Debug + Copy + 'static>(subscriber: &Subscriber<ipc::Service, T, ()>) -> Result<Vec<T>, BusError> {
    let mut samples = Vec::new();
    while let Some(sample) = subscriber.receive().map_err(|source| BusError::Receive { source })? {
        samples.push(*sample.payload());
    }
    Ok(samples)
}

/// An agent's input loop: block until `subscriber` has samples, woken by `wake`; an error
/// if nothing arrives for `idle_timeout` (the run is gone).
pub fn next_batch<T: ZeroCopySend + Debug + Copy + 'static>(
    wake: &Listener<ipc::Service>,
    subscriber: &Subscriber<ipc::Service, T, ()>,
    idle_timeout: Duration,
) -> Result<Vec<T>, BusError> {
    let started = std::time::Instant::now();
    loop {
        wait_events(wake, Duration::from_millis(200))?;
        let batch = drain(subscriber)?;
        if !batch.is_empty() {
            return Ok(batch);
        }
        if started.elapsed() > idle_timeout {
            return Err(BusError::Idle { seconds: idle_timeout.as_secs_f64() });
        }
    }
}

/// Append a subscriber's new samples to a short history (oldest first) from which an agent
/// picks the sample of a given tick; only the newest few are kept.
pub fn remember<T: ZeroCopySend + Debug + Copy + 'static>(
    history: &mut Vec<T>,
    subscriber: &Subscriber<ipc::Service, T, ()>,
) -> Result<(), BusError> {
    keep_newest(history, drain(subscriber)?);
    Ok(())
}

/// Append `fresh` samples to a short history, keeping only the newest few.
pub fn keep_newest<T>(history: &mut Vec<T>, fresh: Vec<T>) {
    history.extend(fresh);
    let excess = history.len().saturating_sub(4);
    history.drain(..excess);
}

/// Consume a listener's pending events; returns their ids.
pub fn take_events(listener: &Listener<ipc::Service>) -> Result<Vec<usize>, BusError> {
    let mut ids = Vec::new();
    match listener.try_wait(|activation| ids.push(activation.id.as_value())) {
        Ok(_) | Err(ListenerWaitError::InterruptSignal) => Ok(ids),
        Err(source) => Err(BusError::Listen { source }),
    }
}

/// Wait up to `timeout` for a listener's events; returns their ids (empty on timeout or
/// when a signal interrupted the wait).
///
/// Why not `Listener::timed_wait`: it switches the listener's Unix datagram socket to
/// blocking, sets a receive timeout, receives, and switches back around every wait: seven
/// system calls per wake-up (measured with strace on a leg agent, 1,000 lockstep ticks:
/// 4.3 fcntl, 1.0 setsockopt, 2.0 recvfrom per tick). Waiting on the socket's file
/// descriptor (`ppoll`, nanosecond timeout) and draining it without blocking (`try_wait`)
/// needs about five (strace, same run: 1.00 ppoll + 3.67 recvfrom per tick): the first
/// drain (two receives that find nothing), ppoll, the receive, the one that finds it empty.
///
/// Why the first drain: a notification is not always a datagram. iceoryx2 sets the event's
/// bit in shared memory, and sends a datagram only if the listener's notification state is
/// not "notified" yet. A notifier that sends while the listener drains can leave that state
/// "notified" with its datagram already read; every later notifier then sets its bit and
/// sends nothing, and a listener that only polls the descriptor sleeps on events that are
/// there (physics once found six agents hung whose commands were all in: their wake-ups
/// were bits without datagrams). `try_wait` resets the state as it drains, so draining
/// first, and again after every poll (also one that timed out), sees every bit; a drain
/// that finds nothing leaves the state idle, so the next notifier sends a datagram that
/// wakes the poll.
pub fn wait_events(listener: &Listener<ipc::Service>, timeout: Duration) -> Result<Vec<usize>, BusError> {
    Ok(wait_any(&[listener], timeout)?.swap_remove(0))
}

/// Wait up to `timeout` until any of `listeners` has events; the ids of each, in the order
/// given (all empty on timeout or when a signal interrupted the wait). `ppoll` on all
/// their descriptors, each drained before and after (see [`wait_events`] why; the bridge
/// waits on several), in slices of at most [`LOST_WAKE_UP_SLICE`].
pub fn wait_any(listeners: &[&Listener<ipc::Service>], timeout: Duration) -> Result<Vec<Vec<usize>>, BusError> {
    let take_all = || listeners.iter().map(|l| take_events(l)).collect::<Result<Vec<_>, _>>();
    let deadline = std::time::Instant::now() + timeout;
    loop {
        let pending = take_all()?;
        let left = deadline.saturating_duration_since(std::time::Instant::now());
        if pending.iter().any(|ids| !ids.is_empty()) || left.is_zero() {
            return Ok(pending);
        }
        if poll(listeners, left.min(LOST_WAKE_UP_SLICE))? == Woken::Interrupted {
            return take_all();
        }
    }
}

/// The longest a wait sleeps before it drains again. A wake-up can still be lost: a
/// notifier that sent its datagram while the listener drained (the drain reads it) and only
/// then marks the listener "notified" leaves that state with no datagram behind it, and
/// every notifier after it sets its bit and sends nothing (iceoryx2 0.10's
/// `notification_state`; iceoryx2's own blocking wait checks the state first, our poll
/// cannot). The drain after each slice finds those bits: a lost wake-up costs at most this,
/// not a whole wait (12-24 runs at once on 2 cores found agents asleep in their 200 ms
/// wait for sensors that had come: hung at a 50 ms deadline).
pub const LOST_WAKE_UP_SLICE: Duration = Duration::from_millis(10);

/// How a poll of listeners' descriptors ended: a datagram came or the time ran out, or a
/// signal interrupted it (the caller may want to look at why).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Woken {
    ReadableOrTimedOut,
    Interrupted,
}

/// Block until one of the listeners' descriptors is readable (a notification's datagram),
/// `timeout` passed or a signal arrived. Only right after a [`take_events`] of each that
/// found nothing (see [`wait_events`] why): for a reader that drains its events before every
/// read anyway and would otherwise drain twice in a row.
pub fn sleep_until_notified(listeners: &[&Listener<ipc::Service>], timeout: Duration) -> Result<(), BusError> {
    poll(listeners, timeout).map(|_| ())
}

fn poll(listeners: &[&Listener<ipc::Service>], timeout: Duration) -> Result<Woken, BusError> {
    use nix::poll::{PollFd, PollFlags, ppoll};
    use nix::sys::time::TimeSpec;

    let mut fds: Vec<PollFd> = listeners.iter().map(|l| PollFd::new(descriptor(l), PollFlags::POLLIN)).collect();
    match ppoll(&mut fds, Some(TimeSpec::from_duration(timeout)), None) {
        Ok(_) => Ok(Woken::ReadableOrTimedOut),
        Err(nix::errno::Errno::EINTR) => Ok(Woken::Interrupted),
        Err(source) => Err(BusError::Poll { source }),
    }
}

/// A listener's file descriptor, borrowed for as long as the listener.
// The project's only unsafe code: iceoryx2 hands out a listener's descriptor as a raw number
// only (`native_handle` is unsafe because the number must not outlive the listener).
#[allow(unsafe_code)]
fn descriptor(listener: &Listener<ipc::Service>) -> std::os::fd::BorrowedFd<'_> {
    // SAFETY: the borrow lives as long as the listener, which owns the descriptor and closes
    // it only when dropped.
    unsafe { std::os::fd::BorrowedFd::borrow_raw(listener.file_descriptor().native_handle()) }
}

/// Remove the iceoryx2 resources of the run's dead nodes (a killed agent leaves its node,
/// ports and shared memory behind; iceoryx2 sees it as dead once its parent has reaped it).
/// Returns how many dead nodes were removed.
pub fn remove_dead_nodes(node: &Node) -> u64 {
    node.try_cleanup_dead_nodes().cleanups
}

/// Remove what a run can leave behind after all its processes are gone: its directory (with
/// the iceoryx2 root) and its shared-memory segments (iceoryx2 keeps a node-counter segment
/// by design, and a killed process leaves its ports). The directory goes last: it is the
/// record that the run has something to remove, so a cleaner that finds it gone knows the
/// segments are gone too (also when another process was cleaning the run at the same time),
/// and one interrupted half-way leaves the record for the next.
pub fn remove_run_resources(run: &RunPaths) {
    let prefix = run_prefix(&run.namespace);
    if let Ok(entries) = std::fs::read_dir("/dev/shm") {
        for entry in entries.flatten() {
            if entry.file_name().to_string_lossy().starts_with(&prefix) {
                let _ = std::fs::remove_file(entry.path());
            }
        }
    }
    let _ = std::fs::remove_dir_all(&run.dir);
}

/// The process of each node alive in a run, by node name (`leg-L1`, `body`; see
/// `schemas::AgentId::node_name`): the pid iceoryx2 recorded as it created the node. Nodes
/// whose process is dead, or whose details cannot be read, are left out.
pub fn alive_node_pids(run: &RunPaths) -> Result<Vec<(String, u32)>, BusError> {
    use iceoryx2::node::NodeView;
    let config = run_config(run)?;
    let mut pids = Vec::new();
    Node::list(&config, |state| {
        if let NodeState::Alive(node) = state
            && let (Some(details), Ok(pid)) = (node.details(), node.id().pid::<ipc::Service>())
        {
            pids.push((details.name().as_str().to_string(), pid.value() as u32));
        }
        CallbackProgression::Continue
    })
    .map_err(|source| BusError::ListNodes { source })?;
    Ok(pids)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A run root of its own under /tmp, removed when dropped.
    struct ScratchRun(RunPaths);

    impl ScratchRun {
        fn new(name: &str) -> ScratchRun {
            let namespace = Namespace::new(&format!("{name}-{}", std::process::id())).unwrap();
            let paths = RunPaths::new(namespace.clone(), format!("/tmp/hx-{namespace}"));
            std::fs::create_dir_all(&paths.dir).unwrap();
            ScratchRun(paths)
        }
    }

    impl Drop for ScratchRun {
        fn drop(&mut self) {
            remove_run_resources(&self.0);
        }
    }

    /// The race's outcome, made by hand: the notification state is "notified" and its
    /// datagram is gone (read here behind iceoryx2's back, as a listener's own drain can read
    /// it while a notifier sends), so later notifiers only set their bits.
    fn swallow_the_datagram(listener: &Listener<ipc::Service>) {
        let mut byte = [0u8; 16];
        nix::unistd::read(descriptor(listener), &mut byte).expect("one datagram is waiting");
    }

    #[test]
    fn a_wait_sees_notifications_that_came_without_a_datagram() {
        let run = ScratchRun::new("bus-bits");
        let node = open_node(&run.0, "test").unwrap();
        let listener = listener(&node, "hexapod/test/inbox").unwrap();
        let notifier = notifier(&node, "hexapod/test/inbox").unwrap();
        notify(&notifier, 3).unwrap();
        swallow_the_datagram(&listener);
        notify(&notifier, 5).unwrap();
        // Polling the descriptor alone would time out here: no datagram is waiting.
        let mut ids = wait_events(&listener, Duration::from_millis(10)).unwrap();
        ids.sort();
        assert_eq!(ids, [3, 5]);
        // The drain left the state idle: the next notification sends a datagram again.
        notify(&notifier, 4).unwrap();
        assert_eq!(wait_any(&[&listener], Duration::from_secs(5)).unwrap(), [vec![4]]);
    }

    #[test]
    fn a_runs_live_nodes_are_found_by_name_with_their_process() {
        let run = ScratchRun::new("bus-pids");
        let _node = open_node(&run.0, "leg-L2").unwrap();
        assert_eq!(alive_node_pids(&run.0).unwrap(), [("leg-L2".to_string(), std::process::id())]);
    }
}

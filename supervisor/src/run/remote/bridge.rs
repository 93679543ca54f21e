//! The bridge between one host's iceoryx2 root and Zenoh: the home side (physics, the body,
//! the supervisor and the legs kept there) and the away side (the legs placed on a host
//! daemon) each run one, and between them a lockstep run behaves as on one machine.
//!
//! What crosses: only what the other side reads. Home exports the away legs' sensors (and
//! the body state if the body is away), the states of the legs not away that an away agent
//! reads (a leg its observed neighbours', the body all six), the body command if legs are
//! away without it, and the end-of-run `system/finish`; away exports its agents' states and
//! commands and their `physics/inbox` and `system/ready` events. With several hosts, what
//! one host's legs read of another's arrives through the home root, in the same order. On Zenoh each sample is protobuf (`runtime::wire`) under its
//! service name in the run's namespace (`hexapod/<run>/leg/L2/state`); an event is a key of
//! its own whose payload is the event ids. Zenoh's reliable, blocking, express delivery on
//! one session keeps everything lossless and in order.
//!
//! Why lockstep stays lockstep, bit for bit: a reader must never be woken before the data it
//! will read is there. (1) The receiving side publishes each sample, then notifies its
//! companion event (a leg wakes on its sensors' event, the body on its state's): never an
//! event alone. (2) An event
//! with no data of its own (a leg's "my command is out" on `physics/inbox`) is relayed after
//! the samples its sender published before it, which are drained first. (3) What physics'
//! sensors of tick k depend on (the states and body command of tick k-1, published before
//! the commands physics waited for) is sent before those sensors: the exporter takes
//! physics' outputs first and the agents' after, so every state published before a sensor
//! it took is in its hands, and sends the agents' first.
//!
//! Each side's local service names use its own namespace (the away side's differs, so that
//! two roots on one machine never share a shared-memory name); the Zenoh keys always use
//! the run's.

use std::collections::HashMap;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use iceoryx2::prelude::ZeroCopySend;
use runtime::bus::{self, BusError, EventListener, EventNotifier, Pub, RunPaths, Sub};
use runtime::wire::{self, WireMessage};
use schemas::{AgentId, BodyCommand, BodyState, LegCommand, LegId, LegSensors, LegState, Namespace};
use zenoh::Wait;

/// Which end of a run this bridge serves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// Physics, the body, the supervisor and the legs not placed elsewhere.
    Home,
    /// A host daemon's legs.
    Away,
}

/// What one bridge serves.
#[derive(Debug, Clone)]
pub struct BridgeSpec {
    /// The run's namespace: the Zenoh keys.
    pub run: Namespace,
    /// This host's iceoryx2 root and local namespace.
    pub local: RunPaths,
    /// The agents on the away side of this link.
    pub away: Vec<AgentId>,
    pub side: Side,
}

/// Why a bridge could not start or stopped.
#[derive(Debug, Clone, thiserror::Error)]
pub enum BridgeError {
    #[error(transparent)]
    Bus(#[from] BusError),
    #[error("zenoh: {0}")]
    Zenoh(String),
    #[error("{key}: {error}")]
    Decode { key: String, error: wire::DecodeError },
}

fn zenoh_error(error: impl std::fmt::Display) -> BridgeError {
    BridgeError::Zenoh(error.to_string())
}

/// One relayed pub-sub service.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Topic {
    Sensors(LegId),
    State(LegId),
    Command(LegId),
    BodyCommand,
    BodyState,
}

impl Topic {
    fn service(self, namespace: &Namespace) -> String {
        match self {
            Topic::Sensors(leg) => namespace.leg_sensors(leg),
            Topic::State(leg) => namespace.leg_state(leg),
            Topic::Command(leg) => namespace.leg_command(leg),
            Topic::BodyCommand => namespace.body_command(),
            Topic::BodyState => namespace.body_state(),
        }
    }
}

/// One relayed event service (no data of its own).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Signal {
    Inbox,
    Ready,
    Finish,
}

impl Signal {
    fn service(self, namespace: &Namespace) -> String {
        match self {
            Signal::Inbox => namespace.physics_inbox(),
            Signal::Ready => namespace.ready(),
            Signal::Finish => namespace.finish(),
        }
    }
}

/// What one side sends: `first` is taken before `then` and sent after it (rule 3 above);
/// `signals` after both (rule 2).
#[derive(Debug, Clone, Default, PartialEq)]
struct Exports {
    first: Vec<Topic>,
    then: Vec<Topic>,
    signals: Vec<Signal>,
}

impl Exports {
    fn of(side: Side, away: &[AgentId]) -> Exports {
        let away_legs: Vec<LegId> = away.iter().filter_map(|a| if let AgentId::Leg(leg) = a { Some(*leg) } else { None }).collect();
        let body_away = away.contains(&AgentId::Body);
        match side {
            Side::Home => {
                let read_away = |leg: &LegId| body_away || away_legs.iter().any(|away| away.subscribed_legs().contains(leg));
                let mut then: Vec<Topic> =
                    LegId::ALL.into_iter().filter(|leg| !away_legs.contains(leg)).filter(read_away).map(Topic::State).collect();
                if !body_away && !away_legs.is_empty() {
                    then.push(Topic::BodyCommand);
                }
                let mut first: Vec<Topic> = away_legs.iter().map(|&leg| Topic::Sensors(leg)).collect();
                if body_away {
                    first.push(Topic::BodyState);
                }
                Exports { first, then, signals: vec![Signal::Finish] }
            }
            Side::Away => {
                let mut then: Vec<Topic> = away_legs.iter().flat_map(|&leg| [Topic::State(leg), Topic::Command(leg)]).collect();
                if body_away {
                    then.push(Topic::BodyCommand);
                }
                Exports { first: Vec::new(), then, signals: vec![Signal::Inbox, Signal::Ready] }
            }
        }
    }

    fn topics(&self) -> impl Iterator<Item = Topic> + '_ {
        self.first.iter().chain(&self.then).copied()
    }
}

/// A running bridge: two threads (out of iceoryx2 into Zenoh, and back), stopped and joined
/// when dropped.
#[derive(Debug)]
pub struct Bridge {
    stop: Arc<AtomicBool>,
    threads: Vec<JoinHandle<Result<(), BridgeError>>>,
}

impl Bridge {
    /// Start both directions; returns once every port and the Zenoh subscriber exist (so
    /// nothing sent after this is missed), or the first error.
    pub fn start(spec: BridgeSpec, session: zenoh::Session) -> Result<Bridge, BridgeError> {
        let stop = Arc::new(AtomicBool::new(false));
        let (ready_tx, ready_rx) = std::sync::mpsc::channel();
        let mut threads = Vec::new();
        for direction in [export as fn(&BridgeSpec, &zenoh::Session, &dyn Fn(), &AtomicBool) -> _, import] {
            let (spec, session, stop, ready) = (spec.clone(), session.clone(), stop.clone(), ready_tx.clone());
            threads.push(std::thread::spawn(move || {
                let result = direction(&spec, &session, &|| drop(ready.send(Ok(()))), &stop);
                if let Err(error) = &result {
                    // Before it was ready `start` returns it; after (`start` has returned, so
                    // nobody receives) say so now: the run stalls on what no longer crosses
                    // until hang detection acts.
                    if ready.send(Err(error.clone())).is_err() {
                        eprintln!("bridge ({} side) of run {}: {error}", side_name(spec.side), spec.run);
                    }
                }
                result
            }));
        }
        let bridge = Bridge { stop, threads };
        for _ in 0..2 {
            match ready_rx.recv() {
                Ok(Ok(())) => {}
                Ok(Err(error)) => return Err(error),
                Err(_) => return Err(BridgeError::Zenoh("a bridge thread ended before it was ready".into())),
            }
        }
        Ok(bridge)
    }

    /// Stop both threads; the first error either had.
    pub fn stop(mut self) -> Result<(), BridgeError> {
        self.halt()
    }

    fn halt(&mut self) -> Result<(), BridgeError> {
        self.stop.store(true, Ordering::Relaxed);
        let mut outcome = Ok(());
        for thread in self.threads.drain(..) {
            let result = thread.join().unwrap_or_else(|_| Err(BridgeError::Zenoh("a bridge thread panicked".into())));
            outcome = outcome.and(result);
        }
        outcome
    }
}

impl Drop for Bridge {
    fn drop(&mut self) {
        let _ = self.halt();
    }
}

/// How long a direction waits before it looks at its stop flag again.
const POLL: Duration = Duration::from_millis(50);

/// A subscriber whose samples leave as protobuf.
enum Inlet {
    Sensors(Sub<LegSensors>),
    State(Sub<LegState>),
    Command(Sub<LegCommand>),
    Body(Sub<BodyCommand>),
    BodyState(Sub<BodyState>),
}

impl Inlet {
    fn open(node: &bus::Node, topic: Topic, namespace: &Namespace) -> Result<Inlet, BusError> {
        let name = topic.service(namespace);
        Ok(match topic {
            Topic::Sensors(_) => Inlet::Sensors(bus::subscriber(node, &name)?),
            Topic::State(_) => Inlet::State(bus::subscriber(node, &name)?),
            Topic::Command(_) => Inlet::Command(bus::subscriber(node, &name)?),
            Topic::BodyCommand => Inlet::Body(bus::subscriber(node, &name)?),
            Topic::BodyState => Inlet::BodyState(bus::subscriber(node, &name)?),
        })
    }

    fn drain(&self) -> Result<Vec<Vec<u8>>, BusError> {
        fn encoded<T: ZeroCopySend + WireMessage + Copy + std::fmt::Debug + 'static>(sub: &Sub<T>) -> Result<Vec<Vec<u8>>, BusError> {
            Ok(bus::drain(sub)?.iter().map(wire::encode).collect())
        }
        match self {
            Inlet::Sensors(sub) => encoded(sub),
            Inlet::State(sub) => encoded(sub),
            Inlet::Command(sub) => encoded(sub),
            Inlet::Body(sub) => encoded(sub),
            Inlet::BodyState(sub) => encoded(sub),
        }
    }
}

/// iceoryx2 into Zenoh.
fn export(spec: &BridgeSpec, session: &zenoh::Session, ready: &dyn Fn(), stop: &AtomicBool) -> Result<(), BridgeError> {
    let exports = Exports::of(spec.side, &spec.away);
    let local = &spec.local.namespace;
    let node = bus::open_node(&spec.local, &format!("bridge-out-{}", side_name(spec.side)))?;
    let publisher = |key: String| {
        session.declare_publisher(key).congestion_control(zenoh::qos::CongestionControl::Block).express(true).wait().map_err(zenoh_error)
    };
    let open = |topics: &[Topic]| -> Result<Vec<_>, BridgeError> {
        topics.iter().map(|&t| Ok((Inlet::open(&node, t, local)?, publisher(t.service(&spec.run))?))).collect()
    };
    let (first, then) = (open(&exports.first)?, open(&exports.then)?);
    // Woken by the signals it relays and by the companion events of what it sends first.
    let mut listeners: Vec<EventListener> =
        exports.signals.iter().map(|s| bus::listener(&node, &s.service(local))).collect::<Result<_, _>>()?;
    for topic in &exports.first {
        listeners.push(bus::listener(&node, &Namespace::event_of(&topic.service(local)))?);
    }
    let signal_out = exports.signals.iter().map(|s| publisher(s.service(&spec.run))).collect::<Result<Vec<_>, _>>()?;
    ready();
    while !stop.load(Ordering::Relaxed) {
        let woken: Vec<&EventListener> = listeners.iter().collect();
        let ids = bus::wait_any(&woken, POLL)?;
        let taken_first = first.iter().map(|(inlet, _)| inlet.drain()).collect::<Result<Vec<_>, _>>()?;
        let taken_then = then.iter().map(|(inlet, _)| inlet.drain()).collect::<Result<Vec<_>, _>>()?;
        for ((_, out), samples) in then.iter().zip(taken_then).chain(first.iter().zip(taken_first)) {
            for sample in samples {
                out.put(sample).wait().map_err(zenoh_error)?;
            }
        }
        for (out, ids) in signal_out.iter().zip(&ids) {
            if !ids.is_empty() {
                out.put(ids.iter().map(|&id| id as u8).collect::<Vec<u8>>()).wait().map_err(zenoh_error)?;
            }
        }
    }
    Ok(())
}

/// A publisher that republishes what arrives from Zenoh.
enum Outlet {
    /// With the companion event its readers wake on.
    Sensors(Pub<LegSensors>, EventNotifier),
    State(Pub<LegState>),
    Command(Pub<LegCommand>),
    Body(Pub<BodyCommand>),
    /// With the companion event the body wakes on.
    BodyState(Pub<BodyState>, EventNotifier),
    Signal(EventNotifier),
}

impl Outlet {
    fn open(node: &bus::Node, topic: Topic, namespace: &Namespace) -> Result<Outlet, BusError> {
        let name = topic.service(namespace);
        Ok(match topic {
            Topic::Sensors(_) => Outlet::Sensors(bus::publisher(node, &name)?, bus::notifier(node, &Namespace::event_of(&name))?),
            Topic::State(_) => Outlet::State(bus::publisher(node, &name)?),
            Topic::Command(_) => Outlet::Command(bus::publisher(node, &name)?),
            Topic::BodyCommand => Outlet::Body(bus::publisher(node, &name)?),
            Topic::BodyState => Outlet::BodyState(bus::publisher(node, &name)?, bus::notifier(node, &Namespace::event_of(&name))?),
        })
    }

    fn deliver(&self, key: &str, payload: &[u8]) -> Result<(), BridgeError> {
        fn decoded<T: ZeroCopySend + WireMessage + Copy + std::fmt::Debug + 'static>(
            publisher: &Pub<T>,
            key: &str,
            payload: &[u8],
        ) -> Result<(), BridgeError> {
            let message = T::decode(payload).map_err(|error| BridgeError::Decode { key: key.to_string(), error })?;
            Ok(bus::send(publisher, message)?)
        }
        match self {
            Outlet::Sensors(publisher, wake) => {
                decoded(publisher, key, payload)?;
                // Physics notifies with id 0; so does the bridge, after the sample (rule 1).
                Ok(bus::notify(wake, 0)?)
            }
            Outlet::State(publisher) => decoded(publisher, key, payload),
            Outlet::Command(publisher) => decoded(publisher, key, payload),
            Outlet::Body(publisher) => decoded(publisher, key, payload),
            Outlet::BodyState(publisher, wake) => {
                decoded(publisher, key, payload)?;
                Ok(bus::notify(wake, 0)?)
            }
            Outlet::Signal(notifier) => {
                for &id in payload {
                    bus::notify(notifier, usize::from(id))?;
                }
                Ok(())
            }
        }
    }
}

/// Zenoh into iceoryx2: what the other side exports, republished under this side's names.
fn import(spec: &BridgeSpec, session: &zenoh::Session, ready: &dyn Fn(), stop: &AtomicBool) -> Result<(), BridgeError> {
    let other = match spec.side {
        Side::Home => Side::Away,
        Side::Away => Side::Home,
    };
    let imports = Exports::of(other, &spec.away);
    let local = &spec.local.namespace;
    let node = bus::open_node(&spec.local, &format!("bridge-in-{}", side_name(spec.side)))?;
    let mut outlets = HashMap::new();
    for topic in imports.topics() {
        outlets.insert(topic.service(&spec.run), Outlet::open(&node, topic, local)?);
    }
    for signal in &imports.signals {
        outlets.insert(signal.service(&spec.run), Outlet::Signal(bus::notifier(&node, &signal.service(local))?));
    }
    // One subscriber for all keys: one queue, so samples are delivered in the order sent.
    let subscriber = session
        .declare_subscriber(format!("hexapod/{}/**", spec.run))
        .allowed_origin(zenoh::sample::Locality::Remote)
        .wait()
        .map_err(zenoh_error)?;
    ready();
    while !stop.load(Ordering::Relaxed) {
        let Some(sample) = subscriber.recv_timeout(POLL).map_err(zenoh_error)? else { continue };
        let key = sample.key_expr().as_str();
        if let Some(outlet) = outlets.get(key) {
            outlet.deliver(key, &sample.payload().to_bytes())?;
        }
    }
    Ok(())
}

fn side_name(side: Side) -> &'static str {
    match side {
        Side::Home => "home",
        Side::Away => "away",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn legs(legs: &[LegId]) -> Vec<AgentId> {
        legs.iter().map(|&leg| AgentId::Leg(leg)).collect()
    }

    #[test]
    fn home_sends_the_away_legs_sensors_first_and_what_they_observe_after() {
        let exports = Exports::of(Side::Home, &legs(&[LegId::L1, LegId::L2, LegId::L3]));
        assert_eq!(exports.first, vec![Topic::Sensors(LegId::L1), Topic::Sensors(LegId::L2), Topic::Sensors(LegId::L3)]);
        // The left legs observe their neighbours across the body; the body command is read by all.
        assert!(exports.then.contains(&Topic::BodyCommand));
        assert!(exports.then.iter().all(|t| !matches!(t, Topic::State(LegId::L1 | LegId::L2 | LegId::L3))));
        assert_eq!(exports.signals, vec![Signal::Finish]);
    }

    #[test]
    fn away_sends_its_legs_states_and_commands_and_their_events() {
        let exports = Exports::of(Side::Away, &legs(&[LegId::R2]));
        assert!(exports.first.is_empty());
        assert_eq!(exports.then, vec![Topic::State(LegId::R2), Topic::Command(LegId::R2)]);
        assert_eq!(exports.signals, vec![Signal::Inbox, Signal::Ready]);
    }

    #[test]
    fn home_sends_only_the_states_an_away_leg_observes() {
        let exports = Exports::of(Side::Home, &legs(&[LegId::R2]));
        let states: Vec<LegId> = exports.then.iter().filter_map(|t| if let Topic::State(l) = t { Some(*l) } else { None }).collect();
        let mut observed = LegId::R2.observed_legs();
        observed.sort();
        let mut states_sorted = states.clone();
        states_sorted.sort();
        assert_eq!(states_sorted, observed);
    }

    #[test]
    fn an_away_body_gets_its_state_first_and_every_home_legs_state_and_sends_its_command() {
        let home = Exports::of(Side::Home, &[AgentId::Body]);
        assert_eq!(home.first, vec![Topic::BodyState]);
        assert_eq!(home.then, LegId::ALL.map(Topic::State).to_vec(), "the body reads all six, and no body command goes out");
        let away = Exports::of(Side::Away, &[AgentId::Body]);
        assert_eq!(away.then, vec![Topic::BodyCommand]);
    }
}

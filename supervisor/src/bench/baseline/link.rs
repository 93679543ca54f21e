//! How a baseline process talks to the others: the same three messages as the robot
//! (`LegSensors`, `LegState`, `LegCommand`, at their real sizes), over iceoryx2 (the robot's
//! own services and wake-up events, [`runtime::bus`]) or over Unix datagram sockets (one
//! socket per process; a message to several readers is sent to each).
//!
//! A receiver waits with one of two strategies: `block` sleeps in the kernel until woken;
//! `spin-block` first polls for up to `spin` (no system call, no wake-up to pay when the
//! message comes within it), then blocks. The receive time of a message is taken when the
//! poll that found it returns.

use std::io::ErrorKind;
use std::os::fd::AsFd;
use std::os::unix::net::UnixDatagram;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use runtime::bus::{self, BusError, EventListener, EventNotifier, Node, Pub, RunPaths, Sub};
use schemas::{LegCommand, LegId, LegSensors, LegState, Namespace, Stamp};

/// Why a baseline process could not send or receive.
#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    #[error(transparent)]
    Bus(#[from] BusError),
    #[error("{what}: {source}")]
    Io { what: String, source: std::io::Error },
    #[error("cannot poll: {0}")]
    Poll(nix::errno::Errno),
    #[error("nothing received for {} s", GIVE_UP.as_secs())]
    Silent,
    /// A message this process should not get or cannot send: the baseline is broken.
    #[error("{0}")]
    Protocol(String),
}

impl LinkError {
    fn io(what: impl Into<String>) -> impl FnOnce(std::io::Error) -> LinkError {
        let what = what.into();
        move |source| LinkError::Io { what, source }
    }
}

/// How long a receiver waits for anything before it gives the run up.
const GIVE_UP: Duration = Duration::from_secs(5);

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Transport {
    Iceoryx2,
    Uds,
}

impl Transport {
    pub fn name(self) -> &'static str {
        match self {
            Transport::Iceoryx2 => "iceoryx2",
            Transport::Uds => "uds",
        }
    }
}

/// How a receiver waits for its next message.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wait {
    Block,
    SpinThenBlock { spin: Duration },
}

impl Wait {
    pub fn name(self) -> &'static str {
        match self {
            Wait::Block => "block",
            Wait::SpinThenBlock { .. } => "spin-block",
        }
    }
}

/// Who is talking: the clock (physics' place) or one leg.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    Clock,
    Leg(LegId),
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Message {
    /// From the clock to one leg.
    Sensors(LegId, Stamp),
    /// From a leg to every leg that observes it.
    State(LegId, Stamp),
    /// From a leg to the clock.
    Command(LegId, Stamp),
}

/// A message and when its receiver had it (`CLOCK_MONOTONIC`, ns).
#[derive(Debug, Clone, Copy)]
pub struct Received {
    pub message: Message,
    pub received_ns: u64,
}

/// The legs that read `leg`'s state: those that observe it in the robot.
pub fn observers(leg: LegId) -> Vec<LegId> {
    LegId::ALL.into_iter().filter(|other| other.observed_legs().contains(&leg)).collect()
}

/// One process's end of the baseline's connections.
pub trait Link {
    fn send(&mut self, message: Message) -> Result<(), LinkError>;
    /// Wait (by `wait`) until at least one message is in; append all that are.
    fn receive(&mut self, wait: Wait, into: &mut Vec<Received>) -> Result<(), LinkError>;
}

/// Poll with `try_receive` under `wait`, blocking with `block` between polls.
fn wait_with(
    wait: Wait,
    into: &mut Vec<Received>,
    mut try_receive: impl FnMut(&mut Vec<Received>) -> Result<(), LinkError>,
    mut block: impl FnMut(Duration) -> Result<(), LinkError>,
) -> Result<(), LinkError> {
    let started = Instant::now();
    let before = into.len();
    if let Wait::SpinThenBlock { spin } = wait {
        while started.elapsed() < spin {
            try_receive(into)?;
            if into.len() > before {
                return Ok(());
            }
            std::hint::spin_loop();
        }
    }
    loop {
        try_receive(into)?;
        if into.len() > before {
            return Ok(());
        }
        if started.elapsed() > GIVE_UP {
            return Err(LinkError::Silent);
        }
        block(Duration::from_secs(1))?;
    }
}

/// Over iceoryx2: a publisher per message stream, a wake-up event per process.
pub struct IceoryxLink {
    node: Node,
    sensors_out: Vec<(LegId, Pub<LegSensors>, EventNotifier)>,
    state_out: Option<(LegId, Pub<LegState>, Vec<EventNotifier>)>,
    command_out: Option<(LegId, Pub<LegCommand>, EventNotifier)>,
    sensors_in: Option<(LegId, Sub<LegSensors>)>,
    states_in: Vec<(LegId, Sub<LegState>)>,
    commands_in: Vec<(LegId, Sub<LegCommand>)>,
    wake: EventListener,
}

impl std::fmt::Debug for IceoryxLink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("IceoryxLink")
    }
}

fn wake_service(namespace: &Namespace, role: Role) -> String {
    match role {
        Role::Clock => format!("hexapod/{namespace}/baseline/clock/wake"),
        Role::Leg(leg) => format!("hexapod/{namespace}/baseline/{leg}/wake"),
    }
}

impl IceoryxLink {
    pub fn open(run: &RunPaths, role: Role) -> Result<IceoryxLink, LinkError> {
        let ns = &run.namespace;
        let name = match role {
            Role::Clock => "baseline-clock".to_string(),
            Role::Leg(leg) => format!("baseline-{leg}"),
        };
        let node = bus::open_node(run, &name)?;
        let wake = bus::listener(&node, &wake_service(ns, role))?;
        let mut link = IceoryxLink {
            sensors_out: Vec::new(),
            state_out: None,
            command_out: None,
            sensors_in: None,
            states_in: Vec::new(),
            commands_in: Vec::new(),
            wake,
            node,
        };
        let node = &link.node;
        match role {
            Role::Clock => {
                for leg in LegId::ALL {
                    let notifier = bus::notifier(node, &wake_service(ns, Role::Leg(leg)))?;
                    link.sensors_out.push((leg, bus::publisher(node, &ns.leg_sensors(leg))?, notifier));
                    link.commands_in.push((leg, bus::subscriber(node, &ns.leg_command(leg))?));
                }
            }
            Role::Leg(leg) => {
                link.sensors_in = Some((leg, bus::subscriber(node, &ns.leg_sensors(leg))?));
                for other in leg.observed_legs() {
                    link.states_in.push((other, bus::subscriber(node, &ns.leg_state(other))?));
                }
                let observers =
                    observers(leg).into_iter().map(|o| bus::notifier(node, &wake_service(ns, Role::Leg(o)))).collect::<Result<_, _>>()?;
                link.state_out = Some((leg, bus::publisher(node, &ns.leg_state(leg))?, observers));
                link.command_out =
                    Some((leg, bus::publisher(node, &ns.leg_command(leg))?, bus::notifier(node, &wake_service(ns, Role::Clock))?));
            }
        }
        Ok(link)
    }

    fn try_receive(&self, into: &mut Vec<Received>) -> Result<(), LinkError> {
        // Consume the wake-ups of what is about to be read, also when it is read without
        // waiting (it was in before the wait, or spinning found it): an event is a datagram
        // on the listener's socket, whose queue holds 10 (`net.unix.max_dgram_qlen`), and a
        // notifier whose send finds it full stops notifying that listener. Unconsumed, the
        // clock's six per tick filled it within a few thousand ticks, and from then on every
        // tick waited out the 1 s re-poll ("baseline process L1 did not finish in time", most
        // runs of 17,000 ticks).
        bus::take_events(&self.wake)?;
        let mut push = |message: Message| into.push(Received { message, received_ns: bus::monotonic_ns() });
        if let Some((leg, sub)) = &self.sensors_in {
            for s in bus::drain(sub)? {
                push(Message::Sensors(*leg, s.stamp));
            }
        }
        for (leg, sub) in &self.states_in {
            for s in bus::drain(sub)? {
                push(Message::State(*leg, s.stamp));
            }
        }
        for (leg, sub) in &self.commands_in {
            for c in bus::drain(sub)? {
                push(Message::Command(*leg, c.stamp));
            }
        }
        Ok(())
    }
}

impl Link for IceoryxLink {
    fn send(&mut self, message: Message) -> Result<(), LinkError> {
        match message {
            Message::Sensors(leg, stamp) => {
                let (_, publisher, notifier) =
                    self.sensors_out.iter().find(|(l, ..)| *l == leg).ok_or(LinkError::Protocol("only the clock sends sensors".into()))?;
                bus::send(publisher, LegSensors { stamp, ..LegSensors::default() })?;
                bus::notify(notifier, 0)?;
            }
            Message::State(_, stamp) => {
                let (_, publisher, observers) =
                    self.state_out.as_ref().ok_or(LinkError::Protocol("only a leg sends states and commands".into()))?;
                bus::send(publisher, LegState { stamp, ..LegState::default() })?;
                for notifier in observers {
                    bus::notify(notifier, 0)?;
                }
            }
            Message::Command(_, stamp) => {
                let (_, publisher, notifier) =
                    self.command_out.as_ref().ok_or(LinkError::Protocol("only a leg sends states and commands".into()))?;
                bus::send(publisher, LegCommand { stamp, ..LegCommand::default() })?;
                bus::notify(notifier, 0)?;
            }
        }
        Ok(())
    }

    fn receive(&mut self, wait: Wait, into: &mut Vec<Received>) -> Result<(), LinkError> {
        let this = &*self;
        // `try_receive` drains the events before it reads, so the block only sleeps.
        wait_with(wait, into, |into| this.try_receive(into), |timeout| Ok(bus::sleep_until_notified(&[&this.wake], timeout)?))
    }
}

/// Over Unix datagram sockets: one bound socket per process, in the run directory.
#[derive(Debug)]
pub struct UdsLink {
    socket: UnixDatagram,
    /// Every process's socket: the six legs', then the clock's.
    peers: Vec<PathBuf>,
    role: Role,
    buffer: Vec<u8>,
}

/// A message on the wire: as long as its iceoryx2 payload; kind and leg in the first two
/// bytes, the stamp's tick and publish time in bytes 8..24, the rest zero.
fn encode(message: Message) -> Vec<u8> {
    let (kind, leg, stamp, size) = match message {
        Message::Sensors(leg, s) => (0u8, leg, s, size_of::<LegSensors>()),
        Message::State(leg, s) => (1, leg, s, size_of::<LegState>()),
        Message::Command(leg, s) => (2, leg, s, size_of::<LegCommand>()),
    };
    let mut bytes = vec![0u8; size];
    bytes[0] = kind;
    bytes[1] = leg.index() as u8;
    bytes[8..16].copy_from_slice(&stamp.tick.to_le_bytes());
    bytes[16..24].copy_from_slice(&stamp.publish_ns.to_le_bytes());
    bytes
}

fn decode(bytes: &[u8]) -> Option<Message> {
    let leg = LegId::from_index(*bytes.get(1)? as usize)?;
    let word = |range: std::ops::Range<usize>| Some(u64::from_le_bytes(bytes.get(range)?.try_into().ok()?));
    let stamp = Stamp { tick: word(8..16)?, publish_ns: word(16..24)? };
    match bytes[0] {
        0 => Some(Message::Sensors(leg, stamp)),
        1 => Some(Message::State(leg, stamp)),
        2 => Some(Message::Command(leg, stamp)),
        _ => None,
    }
}

pub fn socket_path(dir: &Path, role: Role) -> PathBuf {
    match role {
        Role::Clock => dir.join("clock.sock"),
        Role::Leg(leg) => dir.join(format!("{leg}.sock")),
    }
}

impl UdsLink {
    pub fn open(dir: &Path, role: Role) -> Result<UdsLink, LinkError> {
        let path = socket_path(dir, role);
        let socket = UnixDatagram::bind(&path).map_err(LinkError::io(format!("cannot bind {}", path.display())))?;
        socket.set_nonblocking(true).map_err(LinkError::io(format!("cannot bind {}", path.display())))?;
        let peers = LegId::ALL.into_iter().map(Role::Leg).chain([Role::Clock]).map(|r| socket_path(dir, r)).collect();
        Ok(UdsLink { socket, peers, role, buffer: vec![0; 4096] })
    }

    fn send_to(&self, to: Role, bytes: &[u8]) -> Result<(), LinkError> {
        let path = match to {
            Role::Leg(leg) => &self.peers[leg.index()],
            Role::Clock => &self.peers[LegId::COUNT],
        };
        loop {
            match self.socket.send_to(bytes, path) {
                Ok(_) => return Ok(()),
                // The reader's queue is full: it is behind; wait for room.
                Err(e) if e.kind() == ErrorKind::WouldBlock => std::thread::yield_now(),
                Err(e) => return Err(LinkError::io(format!("cannot send to {}", path.display()))(e)),
            }
        }
    }
}

fn try_receive_datagrams(socket: &UnixDatagram, buffer: &mut [u8], into: &mut Vec<Received>) -> Result<(), LinkError> {
    loop {
        match socket.recv(buffer) {
            Ok(n) => {
                let received_ns = bus::monotonic_ns();
                let message = decode(&buffer[..n]).ok_or(LinkError::Protocol("a datagram that is not ours".into()))?;
                into.push(Received { message, received_ns });
            }
            Err(e) if e.kind() == ErrorKind::WouldBlock => return Ok(()),
            Err(e) => return Err(LinkError::io("cannot receive")(e)),
        }
    }
}

impl Link for UdsLink {
    fn send(&mut self, message: Message) -> Result<(), LinkError> {
        let bytes = encode(message);
        match (self.role, message) {
            (Role::Clock, Message::Sensors(leg, _)) => self.send_to(Role::Leg(leg), &bytes),
            (Role::Leg(me), Message::State(..)) => observers(me).into_iter().try_for_each(|o| self.send_to(Role::Leg(o), &bytes)),
            (Role::Leg(_), Message::Command(..)) => self.send_to(Role::Clock, &bytes),
            _ => Err(LinkError::Protocol(format!("{:?} does not send {message:?}", self.role))),
        }
    }

    fn receive(&mut self, wait: Wait, into: &mut Vec<Received>) -> Result<(), LinkError> {
        let (socket, buffer) = (&self.socket, &mut self.buffer);
        wait_with(
            wait,
            into,
            |into| try_receive_datagrams(socket, buffer, into),
            |timeout| {
                let mut fds = [nix::poll::PollFd::new(socket.as_fd(), nix::poll::PollFlags::POLLIN)];
                let millis = u16::try_from(timeout.as_millis()).unwrap_or(u16::MAX);
                match nix::poll::poll(&mut fds, nix::poll::PollTimeout::from(millis)) {
                    Ok(_) | Err(nix::errno::Errno::EINTR) => Ok(()),
                    Err(e) => Err(LinkError::Poll(e)),
                }
            },
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_datagram_is_as_long_as_the_payload_and_carries_its_stamp() {
        let stamp = Stamp { tick: 42, publish_ns: 123_456_789 };
        for message in [Message::Sensors(LegId::R2, stamp), Message::State(LegId::L1, stamp), Message::Command(LegId::L3, stamp)] {
            let bytes = encode(message);
            assert_eq!(decode(&bytes), Some(message));
        }
        assert_eq!(encode(Message::Sensors(LegId::L1, stamp)).len(), size_of::<LegSensors>());
    }

    #[test]
    fn every_leg_is_observed_by_someone_and_observers_are_the_inverse_of_observed() {
        for leg in LegId::ALL {
            assert!(!observers(leg).is_empty());
            for observer in observers(leg) {
                assert!(observer.observed_legs().contains(&leg));
            }
        }
    }
}

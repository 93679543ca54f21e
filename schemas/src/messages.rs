//! The messages exchanged between processes.
//!
//! Every payload is a fixed-size `#[repr(C)]` type that iceoryx2 can place in shared memory
//! (`ZeroCopySend`). iceoryx2 identifies a payload by its type name, so each type carries an
//! explicit, versioned `type_name`: change a layout, bump the version. Every message starts
//! with a [`Stamp`]: the simulation tick it belongs to and the monotonic time it was
//! published, so latency is measured in-band. Vectors are in SI units, in the body frame
//! unless a field says otherwise; arrays of three joints are ordered
//! body-coxa (yaw), coxa-femur (pitch), femur-tibia (pitch).
//!
//! The same types are recorded to MCAP as protobuf (`foxglove::Encode`, field numbers in
//! declaration order): once recordings exist, append fields only, never reorder or remove.

use iceoryx2::prelude::ZeroCopySend;

use crate::legs::LegId;

/// When a message was made: the simulation tick and the publisher's monotonic clock.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend, foxglove::Encode)]
#[type_name("hexapod.Stamp.v1")]
#[repr(C)]
pub struct Stamp {
    /// Control tick this message belongs to (0 is the first tick of the run).
    pub tick: u64,
    /// `CLOCK_MONOTONIC` in nanoseconds when the message was published.
    pub publish_ns: u64,
}

/// The phase of one leg's step cycle.
///
/// Stored as `u8` in [`LegState::phase`]; `LiftOff` and `TouchDown` are the paper's
/// transition buffers B1 (after lift-off at PEP) and B2 (before and through touch-down at AEP).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum LegPhase {
    /// No controller has published for this leg yet (or it is dead).
    Unknown = 0,
    /// Foot on the ground, moving rearwards at minus the body velocity.
    Stance = 1,
    /// Buffer B1: lifting off at PEP while ramping the foot velocity into the swing.
    LiftOff = 2,
    /// Return stroke through the apex.
    Swing = 3,
    /// Buffer B2: descending onto AEP while ramping back to the stance velocity.
    TouchDown = 4,
    /// No contact at AEP: lowering the foot, bounded, until the ground is felt.
    Search = 5,
}

impl LegPhase {
    /// Whether the foot is (meant to be) off the ground: the paper's SWING state.
    pub fn is_swing(self) -> bool {
        matches!(self, LegPhase::LiftOff | LegPhase::Swing | LegPhase::TouchDown | LegPhase::Search)
    }

    pub fn as_str(self) -> &'static str {
        match self {
            LegPhase::Unknown => "unknown",
            LegPhase::Stance => "stance",
            LegPhase::LiftOff => "lift-off",
            LegPhase::Swing => "swing",
            LegPhase::TouchDown => "touch-down",
            LegPhase::Search => "search",
        }
    }
}

impl From<u8> for LegPhase {
    /// Unknown codes decode as [`LegPhase::Unknown`]: a corrupt phase is treated like a missing leg.
    fn from(code: u8) -> Self {
        match code {
            1 => LegPhase::Stance,
            2 => LegPhase::LiftOff,
            3 => LegPhase::Swing,
            4 => LegPhase::TouchDown,
            5 => LegPhase::Search,
            _ => LegPhase::Unknown,
        }
    }
}

/// Physics -> leg: what the leg's own sensors read after the last physics step.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, foxglove::Encode)]
#[type_name("hexapod.LegSensors.v2")]
#[repr(C)]
pub struct LegSensors {
    pub stamp: Stamp,
    /// Joint angles (rad).
    pub joint_angle: [f64; 3],
    /// Joint angular velocities (rad/s).
    pub joint_velocity: [f64; 3],
    /// Motor torques (N m); the paper's one-axis sensors at body-coxa and coxa-femur are the
    /// first two.
    pub joint_torque: [f64; 3],
    /// Ground reaction force on the foot, body frame (N).
    pub foot_force: [f64; 3],
    /// The foot force exceeds the contact threshold.
    pub contact: bool,
    /// Leg index ([`LegId::index`]).
    pub leg: u8,
    /// The legs lost for good by this tick, as physics' supervision declared them (bit mask
    /// of [`crate::AgentId::bit`]): what the legs beside a gap learn the gap from.
    pub lost_legs: u8,
}

/// Leg -> physics: joint position targets for the leg's motors.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, foxglove::Encode)]
#[type_name("hexapod.LegCommand.v1")]
#[repr(C)]
pub struct LegCommand {
    pub stamp: Stamp,
    /// Target joint angles (rad).
    pub joint_target: [f64; 3],
    /// Feed-forward joint velocities (rad/s).
    pub joint_velocity: [f64; 3],
    /// Incarnation of the controller that sent this (increments on every restart).
    pub incarnation: u32,
    pub leg: u8,
}

/// Leg -> neighbours, body and recorder: where the leg is in its step cycle.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, foxglove::Encode)]
#[type_name("hexapod.LegState.v1")]
#[repr(C)]
pub struct LegState {
    pub stamp: Stamp,
    /// Progress through the current phase, 0..1.
    pub progress: f64,
    /// Current (rule-shifted) posterior extreme position, body frame (m).
    pub pep: [f64; 3],
    /// Current (rule-shifted) anterior extreme position, body frame (m).
    pub aep: [f64; 3],
    /// Commanded foot position, body frame (m).
    pub foot: [f64; 3],
    pub incarnation: u32,
    /// [`LegPhase`] as `u8`.
    pub phase: u8,
    pub contact: bool,
    /// In stance and past its (shifted) PEP: the leg wants to lift off. Part of the
    /// lift-off handshake that keeps adjacent legs from starting to swing on the same tick
    /// (see `leg_agent::rules`).
    pub swing_request: bool,
    pub leg: u8,
    /// In stance and held back by rule 1 because an adjacent leg swings (a missing or
    /// searching neighbour does not count). The legs two steps away read it: the swinging
    /// leg is in their half of the legs, their neighbours in the other (rules 8-10, see
    /// `leg_agent::rules`).
    pub held_by_swing: bool,
    /// In stance, past its PEP, and held back by rule 1 because an adjacent leg gives no
    /// support without swinging (it is missing or searching for the ground). The legs of its
    /// half wait for it (rule 12, see `leg_agent::rules`). Fields are added last, so that
    /// recordings made before them still read.
    pub waiting_for_support: bool,
    /// The latest disturbance this leg knows of (rule 11, see `leg_agent::rules`): a number
    /// that a leg seeing a disturbance raises past every one it heard of, and every leg
    /// takes over from its observed legs. A higher number than before makes the next step a
    /// first step.
    pub disturbance: u32,
}

impl LegState {
    pub fn phase(&self) -> LegPhase {
        LegPhase::from(self.phase)
    }

    pub fn leg_id(&self) -> Option<LegId> {
        LegId::from_index(self.leg as usize)
    }
}

/// Body -> legs: the walking command.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, foxglove::Encode)]
#[type_name("hexapod.BodyCommand.v1")]
#[repr(C)]
pub struct BodyCommand {
    pub stamp: Stamp,
    /// Forward body velocity (m/s, body x).
    pub forward_velocity: f64,
    /// Lateral body velocity (m/s, body y).
    pub lateral_velocity: f64,
    /// Yaw rate (rad/s, about body z).
    pub yaw_rate: f64,
    /// Body height above the ground (m).
    pub height: f64,
    /// The posture correction (body frame): the body rises at `vertical_velocity` (m/s) and
    /// turns at `roll_rate` and `pitch_rate` (rad/s, about body x and y) relative to the
    /// ground its stance feet stand on, to sit at `height` above that ground and parallel to
    /// it (`body_agent::posture`). Zero without an estimate of the ground.
    pub vertical_velocity: f64,
    pub roll_rate: f64,
    pub pitch_rate: f64,
    /// The share of the walk's velocity (the profile's) that the body agent's stability
    /// governor lets the body move at now: 1 while it does not slow the body, 0 at a
    /// standstill. The velocities above are already scaled by it; the legs divide by it to
    /// know the walk they are in (rules 11 and 13), which the governor's slowing is not.
    pub governor_scale: f64,
}

impl BodyCommand {
    /// The velocity (body frame) at which a foot at `foot` must move to stay fixed on the
    /// ground while the body moves as commanded: horizontally `-(v + omega x foot)` with the
    /// walking velocity and yaw rate; vertically the posture correction
    /// `-(vz + roll_rate y - pitch_rate x)`. The roll and pitch turn the body about axes at the
    /// feet's level (not through the body origin), so to first order they move the feet only
    /// vertically: a posture correction never shifts a foot along its stride, which would
    /// change when it reaches its PEP (measured: turning about the body origin instead
    /// lengthened the slowest convergence times of 100 random starts from 6.5 to 8.1 s).
    pub fn stance_velocity_at(&self, foot: [f64; 3]) -> [f64; 3] {
        let omega = self.yaw_rate;
        [
            -(self.forward_velocity - omega * foot[1]),
            -(self.lateral_velocity + omega * foot[0]),
            -(self.vertical_velocity + self.roll_rate * foot[1] - self.pitch_rate * foot[0]),
        ]
    }
}

/// Physics -> body and recorder: ground-truth body pose and twist, and an IMU-like reading.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, foxglove::Encode)]
#[type_name("hexapod.BodyState.v1")]
#[repr(C)]
pub struct BodyState {
    pub stamp: Stamp,
    /// Body origin in the world frame (m).
    pub position: [f64; 3],
    /// Body orientation in the world frame, quaternion `[x, y, z, w]`.
    pub orientation: [f64; 4],
    /// Linear velocity, world frame (m/s).
    pub linear_velocity: [f64; 3],
    /// Angular velocity, world frame (rad/s).
    pub angular_velocity: [f64; 3],
    /// IMU specific force (accelerometer), body frame (m/s^2).
    pub imu_acceleration: [f64; 3],
    /// IMU angular rate (gyroscope), body frame (rad/s).
    pub imu_angular_rate: [f64; 3],
    /// Any part of the body (not a foot) touches the ground.
    pub body_ground_contact: bool,
}

/// What the supervisor knows of an agent on a tick (stored as `u8` in [`Health`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum AgentStatus {
    Unknown = 0,
    /// Its controller takes part in this tick.
    Alive = 1,
    /// This is the first tick it missed: its process died (killed or crashed).
    Dead = 2,
    /// This is the first tick it missed: it did not answer within the hang deadline, and is
    /// killed and restarted like a dead one.
    Hung = 3,
    /// Down since an earlier tick; its new incarnation joins at a tick fixed by the schedule.
    Restarting = 4,
    /// Down since an earlier tick, for good: no incarnation follows (a leg lost).
    Lost = 5,
}

impl AgentStatus {
    pub fn as_str(self) -> &'static str {
        match self {
            AgentStatus::Unknown => "unknown",
            AgentStatus::Alive => "alive",
            AgentStatus::Dead => "dead",
            AgentStatus::Hung => "hung",
            AgentStatus::Restarting => "restarting",
            AgentStatus::Lost => "lost",
        }
    }
}

impl From<u8> for AgentStatus {
    fn from(code: u8) -> Self {
        match code {
            1 => AgentStatus::Alive,
            2 => AgentStatus::Dead,
            3 => AgentStatus::Hung,
            4 => AgentStatus::Restarting,
            5 => AgentStatus::Lost,
            _ => AgentStatus::Unknown,
        }
    }
}

/// Supervisor -> all, and the recording: which agents take part in a tick, their
/// incarnations and how often each was restarted. Per-leg arrays by [`LegId::index`].
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, foxglove::Encode)]
#[type_name("hexapod.Health.v2")]
#[repr(C)]
pub struct Health {
    pub stamp: Stamp,
    /// Incarnation per leg; 0 means never started.
    pub incarnation: [u32; 6],
    /// Per leg: its controller takes part in this tick (status alive).
    pub alive: [bool; 6],
    /// Per leg: [`AgentStatus`] as `u8`.
    pub status: [u8; 6],
    /// Per leg: restarts so far.
    pub restarts: [u32; 6],
    /// The body agent's [`AgentStatus`], incarnation and restarts.
    pub body_status: u8,
    pub body_incarnation: u32,
    pub body_restarts: u32,
}

/// What a supervision note says (stored as `u8` in [`SupervisionNote::kind`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u8)]
pub enum NoteKind {
    Unknown = 0,
    /// Physics -> supervisor: the clock holds at `stamp.tick`, before its sensors, until
    /// the supervisor has sent the faults scheduled for that tick.
    Holding = 1,
    /// Supervisor -> physics: the faults of `stamp.tick` are sent; `agents` were killed
    /// (and reaped), those in `lost` for good (a `lose:` fault).
    Released = 2,
    /// Supervisor -> physics: `agents` died outside any schedule (a live fault, a crash); a
    /// new incarnation (`incarnation`) may die before it joins.
    Died = 3,
    /// Physics -> supervisor: `agents` take no part from `stamp.tick` on (`cause`); their
    /// new incarnations join at `join_tick` (0: as soon as they are connected), except those
    /// in `lost`, which are down for good.
    Down = 4,
    /// Physics -> supervisor (realtime clock): the new incarnations of `agents` took part
    /// from `stamp.tick` on.
    Joined = 5,
}

impl From<u8> for NoteKind {
    fn from(code: u8) -> Self {
        match code {
            1 => NoteKind::Holding,
            2 => NoteKind::Released,
            3 => NoteKind::Died,
            4 => NoteKind::Down,
            5 => NoteKind::Joined,
            _ => NoteKind::Unknown,
        }
    }
}

/// Why an agent went down (stored as `u8` in [`SupervisionNote::cause`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum DownCause {
    /// Its process died.
    Dead = 1,
    /// It missed the hang deadline.
    Hung = 2,
}

impl DownCause {
    pub fn from_code(code: u8) -> Option<DownCause> {
        match code {
            1 => Some(DownCause::Dead),
            2 => Some(DownCause::Hung),
            _ => None,
        }
    }

    /// The [`AgentStatus`] on the first tick it missed.
    pub fn status(self) -> AgentStatus {
        match self {
            DownCause::Dead => AgentStatus::Dead,
            DownCause::Hung => AgentStatus::Hung,
        }
    }
}

/// Physics <-> supervisor: the clock's side of supervision (see [`NoteKind`]).
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[type_name("hexapod.SupervisionNote.v1")]
#[repr(C)]
pub struct SupervisionNote {
    pub stamp: Stamp,
    /// See [`NoteKind::Down`].
    pub join_tick: u64,
    /// [`NoteKind`] as `u8`.
    pub kind: u8,
    /// Bit mask of [`crate::AgentId::bit`].
    pub agents: u8,
    /// [`DownCause`] as `u8` (for `Down`).
    pub cause: u8,
    /// Bit mask of the agents among `agents` lost for good (for `Released`, `Died` and
    /// `Down`).
    pub lost: u8,
    /// `Died`: the incarnation that died (of the one agent in `agents`; 0: not known).
    pub incarnation: u32,
}

impl SupervisionNote {
    pub fn new(kind: NoteKind, tick: u64, agents: u8) -> SupervisionNote {
        SupervisionNote { stamp: Stamp { tick, publish_ns: 0 }, kind: kind as u8, agents, ..SupervisionNote::default() }
    }

    pub fn kind(&self) -> NoteKind {
        NoteKind::from(self.kind)
    }
}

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
        matches!(
            self,
            LegPhase::LiftOff | LegPhase::Swing | LegPhase::TouchDown | LegPhase::Search
        )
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
#[type_name("hexapod.LegSensors.v1")]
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

impl Health {
    /// Health at `tick` with every leg alive in the given incarnations.
    pub fn all_alive(tick: u64, incarnation: [u32; 6]) -> Health {
        Health { stamp: Stamp { tick, publish_ns: 0 }, incarnation, alive: [true; 6] }
    }
}

/// Supervisor -> all: which leg controllers are alive and their incarnations.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, foxglove::Encode)]
#[type_name("hexapod.Health.v1")]
#[repr(C)]
pub struct Health {
    pub stamp: Stamp,
    /// Incarnation per leg (index [`LegId::index`]); 0 means never started.
    pub incarnation: [u32; 6],
    /// Per leg: the controller process is alive.
    pub alive: [bool; 6],
}

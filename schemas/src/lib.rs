//! The contract between Hexapod processes: what every process agrees on, and nothing about
//! how bytes move (that is the `runtime` crate beside this one, `schemas/runtime`).
//!
//! - [`agents`]: the restartable agents (six legs and the body);
//! - [`clock`]: how a run keeps time (lockstep or realtime), and which sample of a history an
//!   agent acting at a tick uses;
//! - [`config`]: the robot description and gait parameters, with validation;
//! - [`legs`]: leg ids, the neighbour topology and the promotion hierarchy of the paper;
//! - [`liveness`]: which agents take part in which ticks (down windows, health);
//! - [`messages`]: the fixed-size shared-memory payloads (`#[repr(C)]`, iceoryx2's
//!   `ZeroCopySend`, protobuf field order by `foxglove::Encode`);
//! - [`services`]: every service name within a run namespace, and the event ids on them.

pub mod agents;
pub mod clock;
pub mod config;
pub mod legs;
pub mod liveness;
pub mod messages;
pub mod services;

pub use agents::AgentId;
pub use clock::Clock;
pub use config::{
    BodyControlSpec, ConfigError, GaitSpec, MissingLegMode, PhysicsSpec, RobotDescription, RuleSpec, SupervisionSpec, TickSchedule,
};
pub use legs::{LegId, Segment, Side, Travel, no_stable_walk_without};
pub use liveness::{DownWindow, Liveness};
pub use messages::{
    AgentStatus, BodyCommand, BodyState, DownCause, Health, LegCommand, LegPhase, LegSensors, LegState, NoteKind, Stamp, SupervisionNote,
};
pub use services::Namespace;

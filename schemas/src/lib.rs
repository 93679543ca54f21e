//! The contract between Hexapod processes.
//!
//! - [`agents`]: the restartable agents (six legs and the body);
//! - [`launch`]: the arguments every agent binary takes;
//! - [`latency`]: in-band latency histograms, recorded by receivers, merged per run;
//! - [`legs`]: leg ids, the neighbour topology and the promotion hierarchy of the paper;
//! - [`liveness`]: which agents take part in which ticks (down windows, health);
//! - [`messages`]: the fixed-size shared-memory payloads;
//! - [`services`]: service names within a run namespace;
//! - [`config`]: the robot description and gait parameters, with validation;
//! - [`bus`]: opening a run's iceoryx2 node and services, with the same limits everywhere;
//! - [`wire`]: the messages as protobuf outside shared memory (schemas named `hexapod.*`, decoding).

pub mod agents;
pub mod bus;
pub mod config;
pub mod latency;
pub mod launch;
pub mod legs;
pub mod liveness;
pub mod messages;
pub mod services;
pub mod wire;

pub use agents::AgentId;
pub use config::{BodyControlSpec, ConfigError, GaitSpec, MissingLegMode, PhysicsSpec, RobotDescription, RuleSpec, SupervisionSpec};
pub use legs::{LegId, Segment, Side, Travel};
pub use liveness::{DownWindow, Liveness};
pub use messages::{
    AgentStatus, BodyCommand, BodyState, DownCause, Health, LegCommand, LegPhase, LegSensors, LegState, NoteKind, Stamp, SupervisionNote,
};
pub use services::Namespace;

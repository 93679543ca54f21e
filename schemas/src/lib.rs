//! The contract between Hexapod processes.
//!
//! - [`legs`]: leg ids, the neighbour topology and the promotion hierarchy of the paper;
//! - [`messages`]: the fixed-size shared-memory payloads;
//! - [`services`]: service names within a run namespace;
//! - [`config`]: the robot description and gait parameters, with validation;
//! - [`bus`]: opening a run's iceoryx2 node and services, with the same limits everywhere.

pub mod bus;
pub mod config;
pub mod legs;
pub mod messages;
pub mod services;

pub use config::{BodyControlSpec, ConfigError, GaitSpec, MissingLegMode, PhysicsSpec, RobotDescription, RuleSpec};
pub use legs::{LegId, Segment, Side};
pub use messages::{BodyCommand, BodyState, Health, LegCommand, LegPhase, LegSensors, LegState, Stamp};
pub use services::Namespace;

//! One leg's local controller and the geometry it needs.
//!
//! Pure library code: no IO, no clock, no iceoryx2. The `leg-agent` binary wires one
//! controller to the bus; the in-process harness runs six of them together.
//!
//! - [`kinematics`]: forward (D-H chain and closed form), inverse, Jacobian;
//! - [`workspace`]: the reachable set and the stride x lift rectangle;
//! - [`gaits`]: the periodic gaits and the paper's speed relations;
//! - [`trajectory`]: the buffered foot trajectory;
//! - [`rules`]: the local coordination rules 1-19 (the paper's, as we read them, and ours), by topic,
//!   each a [`rules::Rule`] that can be switched off;
//! - [`controller`]: the leg's state machine: its API types, lift-off decisions, swing and
//!   search, outputs.

pub mod controller;
pub mod gaits;
pub mod kinematics;
pub mod rules;
pub mod trajectory;
pub mod workspace;

pub use controller::{ControllerConfig, GaitMode, LegController, LegInputs, LegOutputs};

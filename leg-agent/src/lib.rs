//! One leg's local controller and the geometry it needs.
//!
//! Pure library code: no IO, no clock, no iceoryx2. The `leg-agent` binary wires one
//! controller to the bus; the in-process harness runs six of them together.
//!
//! - [`kinematics`]: forward (D-H chain and closed form), inverse, Jacobian;
//! - [`workspace`]: the reachable set and the stride x lift rectangle.

pub mod kinematics;
pub mod workspace;

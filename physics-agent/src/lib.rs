//! The world: the robot in rapier3d, built from the robot description, and its sensors.
//! Pure library code (no IO, no clock); the `physics-agent` binary wires it to the bus.
//!
//! - [`world`]: bodies, joints, motors, ground; limp and hold modes;
//! - [`ground`]: the ground's colliders around the robot as it walks (no edge);
//! - [`terrain`]: the ground's shape from its description (flat, rough, slope, step);
//! - [`sensors`]: joint angles, velocities and torques, foot forces, body pose, IMU;
//! - [`core`]: one control tick (apply commands, step, report);
//! - [`schedule`]: when each tick is due on the realtime clock;
//! - [`tick_policy`]: whom the clock waits for at a tick, and when an agent is late or hung;
//! - [`miss_causes`]: why each leg's deadline miss on the realtime clock happened.

pub mod core;
pub mod ground;
pub mod miss_causes;
pub mod schedule;
pub mod sensors;
pub mod terrain;
pub mod tick_policy;
pub mod world;

pub use crate::core::{Applied, Observation, PhysicsCore};
pub use terrain::Terrain;
pub use world::{HexapodWorld, JointTarget, LegMode};

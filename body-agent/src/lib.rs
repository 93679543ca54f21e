//! The body's view of the walk: pure library code, no IO.
//!
//! - [`velocity`]: the commanded body velocity over time (forward, lateral, yaw rate);
//! - [`command`]: the body command from a velocity profile, with the stability governor;
//! - [`posture`]: the ground plane of the stance feet and the correction to it;
//! - [`stability`]: the static stability margin of the support polygon;
//! - [`gait_analysis`]: step events, duty factor, convergence and the emerging pattern;
//! - [`odometry`]: the body's displacement estimated from the stance legs.

pub mod command;
pub mod gait_analysis;
pub mod odometry;
pub mod posture;
pub mod stability;
pub mod velocity;

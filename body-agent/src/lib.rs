//! The body's view of the walk: pure library code, no IO.
//!
//! - [`stability`]: the static stability margin of the support polygon;
//! - [`gait_analysis`]: step events, duty factor, convergence and the emerging pattern.

pub mod gait_analysis;
pub mod stability;

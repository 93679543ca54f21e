//! One module per `hexapod` subcommand.

pub mod config;
pub mod gaits;
pub mod kinematics;
pub mod run;

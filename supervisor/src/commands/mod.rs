//! One module per `hexapod` subcommand.

pub mod config;
pub mod kinematics;

//! One module per `hexapod` subcommand.

pub mod bench;
pub mod config;
pub mod fault;
pub mod gaits;
pub mod kinematics;
pub mod ps;
pub mod report;
pub mod run;
pub mod sweep;

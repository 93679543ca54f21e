//! The `hexapod` command line: one module per subcommand, each parsing its arguments,
//! calling the library and printing; and what they share: the values several accept
//! (`values`, `choices`), the checks of output files (`output`), how a command fails and
//! its exit code (`failure`).

pub mod bench;
pub mod choices;
pub mod config;
pub mod failure;
pub mod fault;
pub mod gaits;
pub mod host;
pub mod kinematics;
pub mod output;
pub mod ps;
pub mod recover;
pub mod report;
pub mod run;
pub mod sweep;
pub mod values;

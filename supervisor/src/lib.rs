//! The supervisor's library: how runs are set up, executed in one process, measured and
//! summarised. The `hexapod` binary is its command-line front end.

pub mod digest;
pub mod harness;
pub mod multi_process;
pub mod record;
pub mod metrics;
pub mod summary;

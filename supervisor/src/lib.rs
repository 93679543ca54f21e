//! The supervisor's library: how runs are set up, executed in one process, measured and
//! summarised. The `hexapod` binary is its command-line front end.

pub mod bench;
pub mod channels;
pub mod control;
pub mod digest;
pub mod faults;
pub mod ground_view;
pub mod harness;
pub mod live;
pub mod metrics;
pub mod multi_process;
pub mod plot;
pub mod record;
pub mod report;
pub mod runs;
pub mod speed_limits;
pub mod summary;
pub mod supervision;
pub mod sweep;

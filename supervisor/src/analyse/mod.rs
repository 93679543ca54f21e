//! Analysing a run from its messages alone, live or from a recording: the message digest
//! (`digest`), the walk after a leg's loss (`after_loss`), the measurements (`metrics`), the fault accounting (`restarts`), the summary
//! (`summary`) and the report of a recording (`report`); and the figure of a leg's reach
//! (`workspace_figure`).

pub mod after_loss;
pub mod digest;
pub mod metrics;
pub mod moments;
pub mod report;
pub mod restarts;
pub mod summary;
pub mod workspace_figure;

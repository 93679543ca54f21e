//! Running a robot: what defines a run (`setup`, `identity`), the checks before it starts
//! (`preflight`), the two ways to execute it — all agents in this process (`in_process`) or
//! nine processes on iceoryx2 (`multi_process`) — and what both share: fault schedules
//! (`faults`), the restart policy and fault log (`supervision`), how a run ends (`stop`) or
//! fails (`error`).
//! A multi-process run also has its registry (`registry`: `hexapod ps`) and control socket
//! (`control`: `hexapod fault`). Nothing here analyses or records a run: both runners hand
//! every tick to the caller's observer.

pub mod control;
mod error;
pub mod faults;
pub mod identity;
pub mod in_process;
pub mod multi_process;
pub mod preflight;
pub mod registry;
pub mod remote;
pub mod setup;
pub mod stop;
pub mod supervision;

pub use error::RunError;

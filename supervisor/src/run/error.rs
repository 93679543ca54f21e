//! Why a run stopped before its end (exit code 1: the run was valid, the system failed).

use runtime::bus::BusError;

use crate::run::control::ControlError;
use crate::run::multi_process::FindBinaryError;
use crate::run::registry::RegistryError;
use crate::run::supervision::IntensityExceeded;

/// A run, in-process or multi-process, that did not finish.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// What a run needs could not be set up (its directory, a binary, a socket).
    #[error("{0}")]
    Setup(String),
    #[error(transparent)]
    Binary(#[from] FindBinaryError),
    #[error(transparent)]
    Registry(#[from] RegistryError),
    #[error(transparent)]
    Control(#[from] ControlError),
    #[error("cannot start {name}: {source}")]
    Spawn { name: String, source: std::io::Error },
    #[error("{name} (pid {pid}) did not exit within {seconds} s of SIGKILL")]
    NotReaped { name: String, pid: u32, seconds: f64 },
    #[error("process {name} (pid {pid}) {what}")]
    Child { name: String, pid: u32, what: String },
    /// A fault could not be injected or healed as the supervisor meant to.
    #[error("{0}")]
    Supervision(String),
    #[error(transparent)]
    RestartIntensity(#[from] IntensityExceeded),
    #[error("the run's latency histograms: {0}")]
    Latency(#[from] runtime::latency::LatencyFileError),
    #[error("interrupted by a signal; all processes stopped")]
    Interrupted,
    #[error(transparent)]
    Bus(#[from] BusError),
    /// A host daemon could not be reached, or did not do what it was asked.
    #[error("{0}")]
    Remote(String),
}

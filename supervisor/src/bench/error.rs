//! Why a benchmark did not finish (exit code 1: the machine or the system under test failed).

use std::path::PathBuf;

use crate::bench::baseline::link::LinkError;
use crate::observe::live::LiveError;
use crate::run::RunError;
use crate::run::multi_process::FindBinaryError;
use crate::run::registry::RegistryError;
use crate::run::supervision::IntensityExceeded;

#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    #[error(transparent)]
    Run(#[from] RunError),
    #[error(transparent)]
    RestartIntensity(#[from] IntensityExceeded),
    #[error(transparent)]
    Live(#[from] LiveError),
    #[error(transparent)]
    Registry(#[from] RegistryError),
    #[error(transparent)]
    Link(#[from] LinkError),
    #[error(transparent)]
    Binary(#[from] FindBinaryError),
    /// The soak's kills do not fit its run.
    #[error("the soak's faults: {0}")]
    Schedule(#[from] crate::run::faults::ScheduleError),
    #[error(transparent)]
    Record(#[from] crate::observe::record::RecordError),
    #[error("cannot start {binary}: {source}")]
    Spawn { binary: PathBuf, source: std::io::Error },
    #[error("cannot pin pid {pid} to CPU {cpu}: {source}")]
    Pin { pid: u32, cpu: usize, source: nix::errno::Errno },
    #[error("baseline process {name} {what}")]
    BaselineProcess { name: String, what: String },
    #[error("the latency histograms: {0}")]
    Histograms(#[from] runtime::latency::LatencyFileError),
    /// The benchmark's own WebSocket client of the live view.
    #[error("the benchmark's client {0}")]
    Client(String),
    /// A run that ended without the data the benchmark reports.
    #[error("{0}")]
    NoData(&'static str),
    #[error("{0}: an agent was restarted mid-run, so the run measured its restart; run the benchmark again on a quieter machine")]
    Restarted(&'static str),
    #[error("interrupted by a signal")]
    Interrupted,
}

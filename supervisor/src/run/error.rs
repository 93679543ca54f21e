//! Why a run stopped before its end (exit code 1: the run was valid, the system failed).

use std::path::PathBuf;

use runtime::bus::BusError;

use crate::run::control::ControlError;
use crate::run::multi_process::FindBinaryError;
use crate::run::registry::RegistryError;
use crate::run::remote::link;
use crate::run::supervision::{IntensityExceeded, LossStop};

/// A run, in-process or multi-process, that did not finish.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error(transparent)]
    Binary(#[from] FindBinaryError),
    /// The robot description the agents read, written into the run's directory.
    #[error("cannot write {}: {source}", path.display())]
    WriteRobot { path: PathBuf, source: std::io::Error },
    #[error("physics-agent did not get ready within {seconds} s")]
    PhysicsNotReady { seconds: u64 },
    /// The benchmarks' host daemon on this machine ([`crate::run::remote::loopback`]).
    #[error("no free loopback port: {source}")]
    NoLoopbackPort { source: std::io::Error },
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
    /// A fault could not be injected: its target has no process now.
    #[error("cannot signal {name}: it is not running (restarting?)")]
    NotRunning { name: String },
    #[error(transparent)]
    RestartIntensity(#[from] IntensityExceeded),
    #[error(transparent)]
    LegLoss(#[from] LossStop),
    #[error("the run's latency histograms: {0}")]
    Latency(#[from] runtime::latency::LatencyFileError),
    #[error("stopped by {signal}")]
    Interrupted { signal: String },
    #[error(transparent)]
    Bus(#[from] BusError),
    #[error(transparent)]
    OpenHost(#[from] link::OpenError),
    #[error(transparent)]
    SpawnOnHost(#[from] link::SpawnError),
    /// The host's liveliness token went away while the placement's policy says stop (or
    /// before the first tick).
    #[error("the host daemon of --place {placement} is gone (its liveliness token was dropped: it died or the link was cut)")]
    HostLost { placement: String },
    /// The benchmarks' host daemon on this machine did not say it listens (what it said).
    #[error("the loopback host daemon did not start: {said}")]
    LoopbackHost { said: String },
}

//! How a run ends: at its last tick, or stopped early (a signal, the restart intensity, a lost
//! host, a lost leg), and the request to stop that a signal makes. Either runner returns what it ran
//! with its [`StoppedBy`], so that the caller writes the summary and finishes the recording
//! whichever way the run ended.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use crate::run::RunError;
use crate::run::supervision::{IntensityExceeded, LossStop};

/// Why a run ended.
#[derive(Debug, Clone, Default)]
pub enum StoppedBy {
    /// It ran every tick it was asked to.
    #[default]
    End,
    /// This signal (SIGINT, SIGTERM, SIGHUP) asked the supervisor to stop.
    Signal(i32),
    /// More restarts than the restart policy allows.
    RestartIntensity(IntensityExceeded),
    /// A host daemon went away and the placement says stop (`--on-host-loss stop`).
    HostLost { placement: String },
    /// A leg was lost for good, and `--on-leg-loss stop` says stop, or no walk is left.
    LegLoss(LossStop),
}

impl StoppedBy {
    /// What the summary's `stopped_by` says: `end`, the signal's name (`SIGINT`),
    /// `restart_intensity`, `host_lost`, `leg_lost`, `no_stable_walk`.
    pub fn as_str(&self) -> String {
        match self {
            StoppedBy::End => "end".into(),
            StoppedBy::Signal(signal) => signal_name(*signal),
            StoppedBy::RestartIntensity(_) => "restart_intensity".into(),
            StoppedBy::HostLost { .. } => "host_lost".into(),
            StoppedBy::LegLoss(LossStop::Policy { .. }) => "leg_lost".into(),
            StoppedBy::LegLoss(LossStop::NoStableWalk { .. }) => "no_stable_walk".into(),
        }
    }

    /// The conventional exit status: 0 at the end, 128 + n for signal n, 1 for a failure.
    pub fn exit_status(&self) -> u8 {
        match self {
            StoppedBy::End => 0,
            StoppedBy::Signal(signal) => 128 + *signal as u8,
            StoppedBy::RestartIntensity(_) | StoppedBy::HostLost { .. } | StoppedBy::LegLoss(_) => 1,
        }
    }

    /// Why, in words (`None` at the end).
    pub fn describe(&self) -> Option<String> {
        self.as_error().map(|error| error.to_string())
    }

    /// A run that had to run to its end (a benchmark's) and did not: why, as an error.
    pub fn as_error(&self) -> Option<RunError> {
        match self {
            StoppedBy::End => None,
            StoppedBy::Signal(signal) => Some(RunError::Interrupted { signal: signal_name(*signal) }),
            StoppedBy::RestartIntensity(exceeded) => Some(RunError::RestartIntensity(exceeded.clone())),
            StoppedBy::HostLost { placement } => Some(RunError::HostLost { placement: placement.clone() }),
            StoppedBy::LegLoss(stop) => Some(RunError::LegLoss(stop.clone())),
        }
    }
}

fn signal_name(signal: i32) -> String {
    nix::sys::signal::Signal::try_from(signal).map_or_else(|_| format!("signal {signal}"), |s| s.as_str().to_string())
}

/// The signals that stop a run in order: Ctrl-C, `kill`, the terminal going away.
pub const STOP_SIGNALS: [i32; 3] = [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM, signal_hook::consts::SIGHUP];

/// A request to stop a run early, set by a signal; checked by the runners once per tick.
#[derive(Debug, Clone, Default)]
pub struct StopRequest {
    /// The signal that asked, 0 while none has.
    signal: Arc<AtomicUsize>,
}

impl StopRequest {
    /// A request that no signal sets (sweeps, benchmarks of one's own making, tests).
    pub fn never() -> StopRequest {
        StopRequest::default()
    }

    /// A request set by [`STOP_SIGNALS`]. A second signal while the run stops ends the
    /// process at once with status 128 + n, as a user pressing Ctrl-C twice expects.
    pub fn on_signals() -> std::io::Result<StopRequest> {
        let request = StopRequest::default();
        let asked = Arc::new(AtomicBool::new(false));
        for signal in STOP_SIGNALS {
            signal_hook::flag::register_conditional_shutdown(signal, 128 + signal, Arc::clone(&asked))?;
            signal_hook::flag::register(signal, Arc::clone(&asked))?;
            signal_hook::flag::register_usize(signal, Arc::clone(&request.signal), signal as usize)?;
        }
        Ok(request)
    }

    /// The signal that asked to stop, if one has.
    pub fn requested(&self) -> Option<i32> {
        match self.signal.load(Ordering::Relaxed) {
            0 => None,
            signal => Some(signal as i32),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_way_out_has_its_name_and_conventional_status() {
        assert_eq!((StoppedBy::End.as_str(), StoppedBy::End.exit_status()), ("end".to_string(), 0));
        let interrupted = StoppedBy::Signal(signal_hook::consts::SIGINT);
        assert_eq!((interrupted.as_str(), interrupted.exit_status()), ("SIGINT".to_string(), 130));
        assert_eq!(StoppedBy::Signal(signal_hook::consts::SIGTERM).exit_status(), 143);
        assert_eq!(StoppedBy::Signal(signal_hook::consts::SIGHUP).exit_status(), 129);
        assert_eq!(StoppedBy::HostLost { placement: "L1@tcp/10.0.0.2:7447".into() }.exit_status(), 1);
        assert_eq!(interrupted.describe().unwrap(), "stopped by SIGINT");
        assert_eq!(StopRequest::never().requested(), None);
    }
}

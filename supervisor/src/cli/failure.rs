//! How a command fails, and the exit code each kind of failure gets.

use std::fmt;

/// A command that did not do its job.
#[derive(Debug)]
pub enum Failure {
    /// The user asked for something invalid (bad value, unreadable or invalid config,
    /// unreachable target): exit code 2, nothing was started.
    BadInput(String),
    /// The command was valid but could not complete: exit code 1.
    Runtime(String),
    /// A run stopped before its end, having written what it ran (a signal: 128 + n; the
    /// restart intensity or a lost host: 1).
    Stopped { status: u8, message: String },
}

impl Failure {
    pub fn exit_code(&self) -> u8 {
        match self {
            Failure::BadInput(_) => 2,
            Failure::Runtime(_) => 1,
            Failure::Stopped { status, .. } => *status,
        }
    }
}

impl fmt::Display for Failure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Failure::BadInput(message) | Failure::Runtime(message) | Failure::Stopped { message, .. } => f.write_str(message),
        }
    }
}

impl From<schemas::ConfigError> for Failure {
    fn from(error: schemas::ConfigError) -> Self {
        Failure::BadInput(error.to_string())
    }
}

/// The error types of the library decide the exit code: what the user asked for is bad input
/// (2), a run or the machine that failed is a runtime failure (1).
macro_rules! failure_from {
    ($variant:ident: $($error:ty),+) => {
        $(impl From<$error> for Failure {
            fn from(error: $error) -> Self {
                Failure::$variant(error.to_string())
            }
        })+
    };
}

failure_from!(
    BadInput: supervisor::run::preflight::PreflightError,
    supervisor::run::faults::ScheduleError,
    supervisor::sweep::MergeError,
    supervisor::analyse::report::recording::RecordingError
);
failure_from!(
    Runtime: supervisor::bench::BenchError,
    supervisor::run::RunError,
    supervisor::run::supervision::IntensityExceeded,
    supervisor::run::control::ControlError,
    supervisor::run::remote::host::ServeError
);

/// Errors that are bad input or a runtime failure by their variant.
macro_rules! failure_by_variant {
    ($($error:ty),+) => {
        $(impl From<$error> for Failure {
            fn from(error: $error) -> Self {
                if error.is_bad_input() { Failure::BadInput(error.to_string()) } else { Failure::Runtime(error.to_string()) }
            }
        })+
    };
}

failure_by_variant!(
    supervisor::run::registry::RegistryError,
    supervisor::observe::record::RecordError,
    supervisor::observe::live::LiveError,
    supervisor::analyse::report::ReportError
);

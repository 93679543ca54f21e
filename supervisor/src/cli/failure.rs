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
}

impl Failure {
    pub fn exit_code(&self) -> i32 {
        match self {
            Failure::BadInput(_) => 2,
            Failure::Runtime(_) => 1,
        }
    }
}

impl fmt::Display for Failure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Failure::BadInput(message) | Failure::Runtime(message) => f.write_str(message),
        }
    }
}

impl From<schemas::ConfigError> for Failure {
    fn from(error: schemas::ConfigError) -> Self {
        Failure::BadInput(error.to_string())
    }
}

/// A run that did not finish: a runtime failure.
impl From<supervisor::run::RunError> for Failure {
    fn from(error: supervisor::run::RunError) -> Self {
        Failure::Runtime(error.to_string())
    }
}

impl From<supervisor::run::supervision::IntensityExceeded> for Failure {
    fn from(error: supervisor::run::supervision::IntensityExceeded) -> Self {
        Failure::Runtime(error.to_string())
    }
}

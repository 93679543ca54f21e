//! What the supervisor's tests share: the `hexapod` binary of this build, and walks of the
//! robot in physics with every agent in this process (the one in-process runner).

#![allow(dead_code)] // each test binary uses a part of this

use std::process::{Command, Output};

use schemas::RobotDescription;
use supervisor::analyse::metrics::Metrics;
use supervisor::run::in_process;
use supervisor::run::setup::RunSetup;
use supervisor::run::stop::{StopRequest, StoppedBy};
use supervisor::tick::TickMessages;

pub fn hexapod(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hexapod")).args(args).output().expect("hexapod runs")
}

/// The one JSON object a successful command printed.
pub fn stdout_json(output: &Output) -> serde_json::Value {
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    serde_json::from_slice(&output.stdout).expect("one JSON object on stdout")
}

pub fn stderr(output: &Output) -> String {
    String::from_utf8_lossy(&output.stderr).into_owned()
}

/// A scratch directory for one test, removed when the test ends.
pub fn scratch() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

/// The usual run of the built-in robot (see `RunSetup::new`).
pub fn default_setup() -> RunSetup {
    RunSetup::new(RobotDescription::default_robot())
}

/// Walk `setup` for `seconds` in this process; `each_tick` sees every tick's messages.
pub fn walk_watching(setup: &RunSetup, seconds: f64, mut each_tick: impl FnMut(&TickMessages)) -> Metrics {
    let mut metrics = Metrics::new(&setup.robot, &setup.terrain);
    let ran = in_process::run(setup, setup.ticks_for(seconds), &StopRequest::never(), |tick| {
        each_tick(tick);
        metrics.record(tick);
    });
    assert!(matches!(ran.stopped_by, StoppedBy::End), "no restart beyond the policy: {:?}", ran.stopped_by.describe());
    metrics
}

/// Walk `setup` for `seconds` in this process and measure it.
pub fn walk(setup: &RunSetup, seconds: f64) -> Metrics {
    walk_watching(setup, seconds, |_| {})
}

//! Parsers for command-line values, and the stop request every long command takes.

use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};
use leg_agent::rules::Rule;
use supervisor::run::stop::StopRequest;

use crate::cli::failure::Failure;

/// Three comma-separated finite numbers, e.g. `0.1,0.4,-1.2`.
pub fn triple(text: &str) -> Result<[f64; 3], String> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    let numbers: Result<Vec<f64>, _> = parts.iter().map(|p| p.parse::<f64>()).collect();
    match numbers {
        Ok(values) if values.len() == 3 && values.iter().all(|v| v.is_finite()) => Ok([values[0], values[1], values[2]]),
        _ => Err(format!("{text:?} is not three comma-separated finite numbers (for example 0.1,0.4,-1.2)")),
    }
}

/// A finite number.
pub fn finite(text: &str) -> Result<f64, String> {
    match text.trim().parse::<f64>() {
        Ok(value) if value.is_finite() => Ok(value),
        _ => Err(format!("{text:?} is not a finite number")),
    }
}

/// A number greater than zero.
pub fn positive(text: &str) -> Result<f64, String> {
    match finite(text)? {
        value if value > 0.0 => Ok(value),
        value => Err(format!("{value} must be greater than 0")),
    }
}

/// The longest simulated duration a command accepts (s): an hour of simulation, about a
/// quarter of an hour of wall time at the in-process speed.
pub const MAX_DURATION_S: f64 = 3600.0;

/// A simulated duration (s): greater than 0, at most [`MAX_DURATION_S`].
pub fn duration(text: &str) -> Result<f64, String> {
    match finite(text)? {
        value if value > 0.0 && value <= MAX_DURATION_S => Ok(value),
        value => Err(format!("{value} s is outside the allowed (0, {MAX_DURATION_S}] s of simulation")),
    }
}

/// A local rule's name (`--disable-rule`): every rule of `Rule::ALL`, each listed in the help
/// with its number and what it does.
pub fn rule() -> impl clap::builder::TypedValueParser<Value = Rule> {
    let names = Rule::ALL.map(|rule| PossibleValue::new(rule.name()).help(format!("rule {}: {}", rule.number(), rule.summary())));
    PossibleValuesParser::new(names).map(|name| name.parse::<Rule>().expect("a possible value is a rule's name"))
}

/// The request that SIGINT, SIGTERM and SIGHUP set: a run, a benchmark or the host daemon
/// stops at it in order ([`StopRequest::on_signals`]).
pub fn stop_on_signals() -> Result<StopRequest, Failure> {
    StopRequest::on_signals().map_err(|e| Failure::Runtime(format!("cannot handle signals: {e}")))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn triples() {
        assert_eq!(triple("0.1,0.4,-1.2"), Ok([0.1, 0.4, -1.2]));
        assert_eq!(triple(" 1 , 2 ,3"), Ok([1.0, 2.0, 3.0]));
        assert!(triple("1,2").is_err());
        assert!(triple("1,2,x").is_err());
        assert!(triple("1,2,nan").is_err());
        assert!(triple("1,2,3,4").is_err());
    }

    #[test]
    fn numbers() {
        assert_eq!(finite("-0.10"), Ok(-0.1));
        assert!(finite("inf").is_err());
        assert!(positive("0").is_err());
        assert_eq!(positive("0.5"), Ok(0.5));
    }
}

/// `--tick-schedule`, shared by `run` and the benchmarks of a run (`sweep` has its own
/// field: clap does not see an argument flattened into its optional flattened arguments).
#[derive(Debug, clap::Args)]
pub struct TickScheduleArg {
    /// When a tick's commands act, replacing physics.tick_schedule of the robot: serial (in
    /// the period right after the tick's sensors) or overlapped (one period later, physics
    /// stepping while the agents compute).
    #[arg(long, value_name = "SCHEDULE", value_parser = tick_schedule)]
    tick_schedule: Option<schemas::TickSchedule>,
}

/// `serial` or `overlapped` (`physics.tick_schedule`).
pub fn tick_schedule(text: &str) -> Result<schemas::TickSchedule, String> {
    text.parse()
}

impl TickScheduleArg {
    /// The robot with the schedule asked for, if one was.
    pub fn apply_to(&self, robot: &mut schemas::RobotDescription) {
        if let Some(schedule) = self.tick_schedule {
            robot.physics.tick_schedule = schedule;
        }
    }
}

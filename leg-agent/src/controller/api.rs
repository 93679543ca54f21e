//! What a controller is configured with, and what it takes and gives each tick.

use schemas::config::{GaitSpec, RuleSpec};
use schemas::{BodyCommand, LegCommand, LegSensors, LegState};

use crate::gaits::{PeriodicGait, UnknownGait};
use crate::rules::RuleSwitches;

/// How lift-off is decided.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GaitMode {
    /// Free gait: the local rules decide.
    Free,
    /// A fixed periodic gait's phase table decides.
    Periodic(PeriodicGait),
}

impl std::str::FromStr for GaitMode {
    type Err = UnknownGait;

    /// `free`, `tripod`, `tetrapod` or `pentapod`.
    fn from_str(text: &str) -> Result<Self, Self::Err> {
        match text {
            "free" => Ok(GaitMode::Free),
            other => other
                .parse::<PeriodicGait>()
                .map(GaitMode::Periodic)
                .map_err(|_| UnknownGait { name: other.to_string(), allowed: "free, tripod, tetrapod, pentapod" }),
        }
    }
}

impl std::fmt::Display for GaitMode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            GaitMode::Free => f.write_str("free"),
            GaitMode::Periodic(gait) => write!(f, "{gait}"),
        }
    }
}

/// Everything a controller is configured with.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerConfig {
    /// Control period (s).
    pub dt: f64,
    pub mode: GaitMode,
    pub switches: RuleSwitches,
    pub gait: GaitSpec,
    pub rules: RuleSpec,
}

impl ControllerConfig {
    pub fn new(robot: &schemas::RobotDescription, dt: f64, mode: GaitMode) -> ControllerConfig {
        ControllerConfig { dt, mode, switches: RuleSwitches::ALL_ON, gait: robot.gait.clone(), rules: robot.rules.clone() }
    }
}

/// One control tick's inputs.
#[derive(Debug, Clone, Copy)]
pub struct LegInputs<'a> {
    pub tick: u64,
    pub sensors: &'a LegSensors,
    pub body: &'a BodyCommand,
    /// The previous tick's state of each leg, by index; `None` where missing. Only the legs
    /// this leg observes ([`LegId::observed_legs`]) are read.
    pub observed: &'a [Option<LegState>; 6],
}

/// One control tick's outputs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegOutputs {
    pub command: LegCommand,
    pub state: LegState,
}

//! What identifies a run: known before it starts, and recorded with it (so a recording's
//! report names the same run).

use physics_agent::Terrain;
use serde::{Deserialize, Serialize};

/// What identifies a run: known before it starts, and recorded with it (so a recording's
/// report names the same run).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunIdentity {
    pub mode: String,
    pub clock: String,
    pub gait: String,
    pub seed: u64,
    pub init: String,
    pub commanded_speed_mps: f64,
    pub physics_dt_s: f64,
    pub control_period_s: f64,
    /// The ground's description (`physics_agent::terrain`); recordings made before terrain
    /// existed were on flat ground.
    #[serde(default = "flat")]
    pub terrain: String,
    /// The local rules switched off (none, normally).
    #[serde(default)]
    pub disabled_rules: Vec<String>,
    /// When a tick's commands act (`physics.tick_schedule`); recordings made before the
    /// overlapped schedule existed were serial.
    #[serde(default = "serial")]
    pub tick_schedule: String,
}

fn flat() -> String {
    "flat".into()
}

fn serial() -> String {
    "serial".into()
}

impl RunIdentity {
    /// An in-process run (lockstep by construction).
    pub fn in_process(
        gait: String,
        init: &str,
        seed: u64,
        speed: f64,
        robot: &schemas::RobotDescription,
        terrain: &Terrain,
    ) -> RunIdentity {
        RunIdentity {
            mode: "in-process".into(),
            clock: "lockstep".into(),
            gait,
            seed,
            init: init.into(),
            commanded_speed_mps: speed,
            physics_dt_s: robot.physics.dt,
            control_period_s: robot.physics.control_period,
            terrain: terrain.to_string(),
            disabled_rules: Vec::new(),
            tick_schedule: robot.physics.tick_schedule.as_str().into(),
        }
    }
}

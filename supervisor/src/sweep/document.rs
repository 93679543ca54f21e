//! A sweep's JSON document as types: the sweep's description, its figures per terrain and
//! velocity (`speeds`), and every run. The keys and values are those the document has always
//! had; documents from before terrains or velocities existed still read (flat ground,
//! straight ahead at the run's `speed_mps`).

use std::collections::BTreeMap;

use body_agent::velocity::BodyVelocity;
use serde::{Deserialize, Serialize};
use serde_json::Value;

use crate::analyse::after_loss::AfterLoss;
use crate::analyse::restarts::RestartEntry;
use crate::analyse::summary::{MeasuredStability, StabilityFigure};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepDocument {
    pub gait: String,
    pub init: String,
    pub duration_s: f64,
    pub seeds: u64,
    pub seed_base: u64,
    /// `I/N`: which shard of the sweep this document holds (`0/1`: all of it).
    pub shard: String,
    #[serde(default = "default_t_swing")]
    pub t_swing_s: f64,
    #[serde(default = "default_stride")]
    pub stride_nominal_m: f64,
    #[serde(default = "default_max_stride")]
    pub stride_max_m: f64,
    #[serde(default)]
    pub terrains: Vec<String>,
    #[serde(default)]
    pub disabled_rules: Vec<String>,
    /// The `--fault` specs of a fault sweep (each seed then runs with and without them).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub faults: Vec<String>,
    /// The figures per terrain and velocity (named for when there were only speeds).
    pub speeds: Vec<SweepEntry>,
    pub runs: Vec<SweepRun>,
}

// The built-in robot's values, for documents written before the sweep recorded them.
fn default_t_swing() -> f64 {
    1.0
}

fn default_stride() -> f64 {
    0.1
}

fn default_max_stride() -> f64 {
    0.2
}

/// One run of a sweep: the fields its figures are computed from, typed; every other field of
/// the run's summary is carried along as it is (`rest`), so merged shards keep them all.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepRun {
    pub seed: u64,
    /// `VX,VY,WZ`; absent in documents from before velocities.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub velocity: Option<String>,
    /// The forward speed when walking straight ahead or back, otherwise the speed of the
    /// fastest stance foot, which sets the stride.
    #[serde(default)]
    pub speed_mps: f64,
    /// The stride its gait used (m).
    #[serde(default)]
    pub stride_m: Option<f64>,
    /// The sweep's description of its ground (the summary's `terrain` is the seeded one it
    /// walked on); absent in documents from before terrains.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub terrain_case: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub terrain: Option<String>,
    pub convergence_time_s: Option<f64>,
    #[serde(default)]
    pub convergence_cycles: Option<f64>,
    pub duty_factor: Option<f64>,
    pub gait_pattern: String,
    /// Walked at least `SUCCESS_DISTANCE` of the commanded distance, upright, body off the
    /// ground.
    #[serde(default)]
    pub success: bool,
    /// Along the commanded direction over the distance commanded (`None` when turning).
    #[serde(default)]
    pub walked_fraction: Option<f64>,
    pub body_ground_contact: bool,
    /// When the robot fell; absent in documents from before falls were events.
    #[serde(default)]
    pub fell_at_s: Option<f64>,
    #[serde(default)]
    pub min_body_height_m: Option<f64>,
    #[serde(default)]
    pub adjacent_swing_ticks: u64,
    pub speed_cv: Option<f64>,
    pub stability_planned: StabilityFigure,
    pub stability_measured: MeasuredStability,
    /// The faults drawn for this run (`kill:L2@5.31`); empty for a run without faults.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub faults: Vec<String>,
    /// Every fault and how the gait healed from it.
    #[serde(default)]
    pub restarts: Vec<RestartEntry>,
    /// The walk on the legs left after a leg was lost for good (`null`: none was).
    #[serde(default)]
    pub after_loss: Option<AfterLoss>,
    /// How the run ended (the summary's `stopped_by`: `end`, or `leg_lost` and
    /// `no_stable_walk` at a leg's loss).
    #[serde(default = "SweepRun::ran_to_the_end")]
    pub stopped_by: String,
    #[serde(flatten)]
    pub rest: serde_json::Map<String, Value>,
}

impl SweepRun {
    fn ran_to_the_end() -> String {
        "end".into()
    }

    /// The ground it walked, as the sweep named it.
    pub fn terrain_case(&self) -> &str {
        self.terrain_case.as_deref().or(self.terrain.as_deref()).unwrap_or("flat")
    }

    /// The velocity it walked (`VX,VY,WZ`).
    pub fn velocity(&self) -> String {
        self.velocity.clone().unwrap_or_else(|| BodyVelocity::forward(self.speed_mps).to_string())
    }

    /// A fault sweep's faulted run (its twin without faults has the same seed).
    pub fn faulted(&self) -> bool {
        !self.faults.is_empty()
    }
}

/// The figures of one terrain and velocity.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepEntry {
    #[serde(default)]
    pub terrain: Option<String>,
    #[serde(default)]
    pub velocity: Option<String>,
    pub speed_mps: Option<f64>,
    pub runs: usize,
    #[serde(default)]
    pub success_fraction: f64,
    #[serde(default)]
    pub walked_fraction: Option<Range>,
    pub converged_fraction: f64,
    pub convergence_s: Option<Spread>,
    /// The convergence times in each run's steady step periods P*.
    #[serde(default)]
    pub convergence_cycles: Option<Spread>,
    pub duty_factor: Option<SpreadWithin>,
    pub patterns: BTreeMap<String, u64>,
    pub stride_m: Option<f64>,
    pub body_ground_contacts: usize,
    /// Runs in which the robot fell (`fell_at_s`).
    #[serde(default)]
    pub falls: usize,
    /// The least height of the body above the ground in any run (m).
    #[serde(default)]
    pub min_body_height_m: Option<f64>,
    #[serde(default)]
    pub adjacent_swing_ticks: u64,
    pub speed_cv_median: Option<f64>,
    pub stability_planned: StabilityOverRuns,
    pub stability_measured: MeasuredOverRuns,
    /// A fault sweep's faulted runs: when the gait was steady again after each fault (s),
    /// over every fault of every run (`null`: how many never were before the next fault or
    /// the end)...
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reconverged_after_s: Option<SpreadWithNulls>,
    /// ...the same in steady step periods of the faulted run...
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reconverged_after_cycles: Option<SpreadWithNulls>,
    /// ...how far each walked against its twin without faults...
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub walked_fraction_of_unfaulted: Option<Range>,
    /// ...and their body contacts, body height and loaded feet. (All other figures of the
    /// entry are of the runs without faults.)
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub faulted_runs: Option<FaultedRuns>,
    /// ...and, of those that lost a leg for good, how they walked on the legs left.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub after_loss: Option<AfterLossOverRuns>,
}

/// How the faulted runs of an entry that lost a leg walked on the legs left.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AfterLossOverRuns {
    /// Faulted runs that lost a leg.
    pub runs: usize,
    /// Of those, the share that walked on to the end: not stopped, no fall, the body off the
    /// ground.
    pub walked_on_fraction: f64,
    /// Forward speed on the legs left (m/s).
    pub speed_mps: Option<Range>,
    /// The share of each run's ticks after the loss whose loaded feet's margin was >= 1 cm.
    pub margin_at_least_1cm_fraction: Option<Range>,
    /// Ticks with fewer than three loaded feet after the loss, over all those runs.
    pub fewer_than_three_loaded_feet_ticks: u64,
    pub body_ground_contacts: usize,
}

/// What the faulted runs of an entry did to the body.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct FaultedRuns {
    pub runs: usize,
    pub faults: usize,
    pub body_ground_contacts: usize,
    #[serde(default)]
    pub falls: usize,
    pub min_body_height_m: Option<f64>,
    pub adjacent_swing_ticks: u64,
    /// Ticks with fewer than three loaded feet, over all faulted runs.
    pub fewer_than_three_loaded_feet_ticks: u64,
}

/// Median, 95th percentile and greatest of the values that exist, and how many do not.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SpreadWithNulls {
    pub median: Option<f64>,
    pub p95: Option<f64>,
    pub max: Option<f64>,
    pub null: usize,
}

impl SweepEntry {
    pub fn terrain(&self) -> &str {
        self.terrain.as_deref().unwrap_or("flat")
    }

    pub fn velocity(&self) -> String {
        self.velocity.clone().unwrap_or_else(|| BodyVelocity::forward(self.speed_mps.unwrap_or(0.0)).to_string())
    }
}

/// Median and least.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Range {
    pub median: f64,
    pub min: f64,
}

/// Median, 95th percentile (nearest rank) and greatest.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Spread {
    pub median: f64,
    pub p95: f64,
    pub max: f64,
}

/// Median, least and greatest.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SpreadWithin {
    pub median: f64,
    pub min: f64,
    pub max: f64,
}

/// One stability figure over the runs of an entry: the least margin of any run, the mean
/// fraction of ticks below zero, the ticks with fewer than three feet of all runs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StabilityOverRuns {
    pub min_margin_m: Option<f64>,
    pub below_zero_fraction_mean: f64,
    pub fewer_than_three_feet_ticks: u64,
}

/// The loaded feet's figure over the runs, and the centre of pressure's least margin.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MeasuredOverRuns {
    #[serde(flatten)]
    pub support: StabilityOverRuns,
    #[serde(default)]
    pub centre_of_pressure_min_margin_m: Option<f64>,
}

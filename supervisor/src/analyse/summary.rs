//! The run summary: one JSON object (SI units) and a readable table.

use serde::{Deserialize, Serialize};

use body_agent::stability::StabilityRecord;

use physics_agent::miss_causes::MissCounts;

use crate::analyse::after_loss::AfterLoss;
use crate::analyse::metrics::Metrics;
use crate::analyse::restarts::{LostLeg, Outcome, RestartEntry, lost_legs};
use crate::observe::record::RecordingStopped;
use crate::run::identity::RunIdentity;
use crate::run::stop::StoppedBy;
use crate::run::supervision::LossReason;

#[derive(Debug, Clone, Serialize)]
pub struct MessageCounts {
    pub total: u64,
    pub dropped: u64,
}

/// What a run's messages show: computed by [`Metrics`] from the messages of every tick, so
/// a live run and its recording (`hexapod report`) give the same values.
#[derive(Debug, Clone, Serialize)]
pub struct Measured {
    pub sim_time_s: f64,
    pub distance_m: f64,
    /// The same distance estimated by kinematic odometry from the stance legs.
    pub odometry_distance_m: f64,
    pub lateral_drift_m: f64,
    pub yaw_change_deg: f64,
    pub mean_speed_mps: Option<f64>,
    pub speed_cv: Option<f64>,
    pub convergence_time_s: Option<f64>,
    /// The convergence time in steady step periods P* (a cycle is ~6 s at 0.02 m/s, ~2 s
    /// at 0.1 m/s).
    pub convergence_cycles: Option<f64>,
    /// The steady step period P* (s): the median over the last third of the run.
    pub steady_period_s: Option<f64>,
    pub gait_pattern: &'static str,
    pub duty_factor: Option<f64>,
    /// Ticks on which two adjacent legs were both off the ground by their published phases
    /// (swinging or searching): what rule 1 exists to prevent.
    pub adjacent_swing_ticks: usize,
    /// Static stability by the legs' published phases: what the rules control.
    pub stability_planned: StabilityFigure,
    /// Static stability by the feet that carry load, and their centre of pressure.
    pub stability_measured: MeasuredStability,
    /// Least height of the body origin above the ground below it.
    pub min_body_height_m: f64,
    /// The most the body leaned from upright (its z axis from the vertical).
    pub max_body_tilt_deg: f64,
    pub body_ground_contact: bool,
    /// When the robot fell (`analyse::metrics::FALL_TILT_DEG`): the body touched the ground
    /// or tilted past the limit; `null` if it never did.
    pub fell_at_s: Option<f64>,
    pub max_joint_speed_radps: f64,
    pub max_joint_acceleration_radps2: f64,
    pub final_body_pose: [f64; 7],
    /// Digest of every message's content (publish times left out): equal digests, equal runs.
    pub message_digest: String,
    pub leg_reaction_time: Option<ReactionTime>,
    /// From the first tick with a leg lost for good: speed and stability on the legs left
    /// (`null` if none was lost).
    pub after_loss: Option<AfterLoss>,
}

impl Measured {
    pub fn new(metrics: &Metrics) -> Measured {
        let (lateral, yaw) = metrics.lateral_and_yaw();
        Measured {
            sim_time_s: metrics.sim_time(),
            distance_m: metrics.distance(),
            odometry_distance_m: metrics.odometry_distance(),
            lateral_drift_m: lateral,
            yaw_change_deg: yaw,
            mean_speed_mps: metrics.mean_speed(),
            speed_cv: metrics.speed_cv(),
            convergence_time_s: metrics.convergence_time(),
            convergence_cycles: metrics.convergence_cycles(),
            steady_period_s: metrics.gait().steady_period(),
            gait_pattern: metrics.pattern().as_str(),
            duty_factor: metrics.duty_factor(),
            adjacent_swing_ticks: metrics.gait().adjacent_overlap_ticks(),
            stability_planned: StabilityFigure::from(metrics.planned_stability()),
            stability_measured: MeasuredStability::from(metrics.measured_stability()),
            min_body_height_m: metrics.min_body_height(),
            max_body_tilt_deg: metrics.max_tilt_deg(),
            body_ground_contact: metrics.body_ground_contact(),
            fell_at_s: metrics.fall().map(|fall| fall.at),
            max_joint_speed_radps: metrics.max_joint_speed(),
            max_joint_acceleration_radps2: metrics.max_joint_acceleration(),
            final_body_pose: metrics.final_pose(),
            message_digest: metrics.digest(),
            leg_reaction_time: metrics.reaction_time_us().map(|(p50_us, p99_us, max_us)| ReactionTime { p50_us, p99_us, max_us }),
            after_loss: metrics.after_loss(),
        }
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    #[serde(flatten)]
    pub run: RunIdentity,
    pub wall_time_s: f64,
    pub real_time_factor: f64,
    #[serde(flatten)]
    pub measured: Measured,
    /// Every fault and how it healed.
    pub restarts: Vec<RestartEntry>,
    /// The legs lost for good, when and why (empty: none).
    pub lost_legs: Vec<LostLeg>,
    pub messages: MessageCounts,
    /// Process ids of the agents (multi-process runs).
    pub pids: std::collections::BTreeMap<String, u32>,
    pub deadline_misses: u64,
    /// Of those, the legs' (multi-process runs; the rest are the body's).
    pub leg_deadline_misses: Option<u64>,
    /// Why each of the legs' misses happened (multi-process runs; `physics_agent::miss_causes`).
    pub leg_deadline_miss_causes: Option<MissCounts>,
    pub ik_failures: u64,
    pub record: Option<String>,
    /// When the recording stopped before the run (simulation time of the last tick it holds)
    /// and the error that stopped it; `null` for a recording that covers the run.
    pub recording_stopped_at_s: Option<f64>,
    pub recording_error: Option<String>,
    /// Why the run ended: `end` (its last tick), `SIGINT`, `SIGTERM`, `SIGHUP`,
    /// `restart_intensity`, `host_lost`, `leg_lost` (`--on-leg-loss stop`), `no_stable_walk`;
    /// `stop_reason` says more for any but `end`.
    pub stopped_by: String,
    pub stop_reason: Option<String>,
}

/// One stability figure of a run: the least margin of the centre of mass (body origin) in
/// the support polygon over the ticks that had one (m, `null` if none did), the fraction of
/// ticks below zero or without a polygon, and the ticks with fewer than three feet.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StabilityFigure {
    pub min_margin_m: Option<f64>,
    pub below_zero_fraction: f64,
    pub fewer_than_three_feet_ticks: u64,
}

impl From<StabilityRecord> for StabilityFigure {
    fn from(record: StabilityRecord) -> StabilityFigure {
        StabilityFigure {
            min_margin_m: record.min_margin,
            below_zero_fraction: record.below_zero_fraction(),
            fewer_than_three_feet_ticks: record.fewer_than_three_feet,
        }
    }
}

impl StabilityFigure {
    fn describe(&self, feet: &str) -> String {
        let margin = self.min_margin_m.map_or("n/a".to_string(), |m| format!("{m:.3} m"));
        format!(
            "min margin {margin}, {:.2} % of ticks below 0, {} ticks with fewer than 3 {feet}",
            self.below_zero_fraction * 100.0,
            self.fewer_than_three_feet_ticks
        )
    }
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MeasuredStability {
    #[serde(flatten)]
    pub support: StabilityFigure,
    /// The least margin of the measured ground forces' centre of pressure in the polygon of
    /// the loaded feet (m): how close the load came to an edge.
    pub centre_of_pressure_min_margin_m: Option<f64>,
}

impl From<(StabilityRecord, StabilityRecord)> for MeasuredStability {
    fn from((support, cop): (StabilityRecord, StabilityRecord)) -> MeasuredStability {
        MeasuredStability { support: support.into(), centre_of_pressure_min_margin_m: cop.min_margin }
    }
}

/// How the run was set up and what only the live run knows, for the summary.
#[derive(Debug, Clone)]
pub struct RunFacts {
    pub run: RunIdentity,
    pub wall_time: f64,
    pub dropped: u64,
    pub deadline_misses: u64,
    pub leg_deadline_misses: Option<u64>,
    pub leg_deadline_miss_causes: Option<MissCounts>,
    pub ik_failures: u64,
    pub record: Option<String>,
    /// The recording ended before the run (a full disk).
    pub recording_stopped: Option<RecordingStopped>,
    pub pids: std::collections::BTreeMap<String, u32>,
    pub restarts: Vec<RestartEntry>,
    pub stopped_by: StoppedBy,
}

/// Sensors-to-command time of the legs (multi-process runs), microseconds, from the
/// publish times every message carries (CLOCK_MONOTONIC, one clock for all processes).
#[derive(Debug, Clone, Serialize)]
pub struct ReactionTime {
    pub p50_us: f64,
    pub p99_us: f64,
    pub max_us: f64,
}

/// The walk on the legs left, as a table row.
fn after_loss_row(after: &AfterLoss) -> String {
    format!(
        "without {} from {:.2} s: {:.4} m/s, loaded feet's margin >= 1 cm on {:.1} % of ticks, min {}, {} ticks with fewer than 3 loaded feet{}",
        after.lost_legs.join(", "),
        after.from_s,
        after.speed_mps,
        after.margin_at_least_1cm_fraction * 100.0,
        after.min_margin_m.map_or("n/a".to_string(), |m| format!("{m:.3} m")),
        after.fewer_than_three_loaded_feet_ticks,
        if after.body_ground_contact { ", BODY TOUCHED THE GROUND" } else { "" }
    )
}

/// One fault as a table row (wall-clock latencies only where they were measured).
fn restart_row(r: &RestartEntry) -> String {
    let opt = |v: Option<f64>, unit: &str, digits: usize| v.map_or("n/a".to_string(), |v| format!("{v:.digits$} {unit}"));
    let at = opt(r.at_s, "s", 3);
    let reconverged = format!(
        "reconverged after {}{}",
        opt(r.healing.reconverged_after_s, "s", 2),
        r.healing.reconverged_after_cycles.map_or(String::new(), |c| format!(" ({c:.2} cycles)"))
    );
    if r.outcome == Outcome::Delay {
        return format!("{} {} at {at}: only a delay (shorter than the hang deadline), no restart, {reconverged}", r.fault, r.leg);
    }
    if r.outcome == Outcome::Lost {
        let why = match LossReason::of(r.fault) {
            LossReason::Fault => "a lose: fault",
            LossReason::OwnIntensity => "one restart past its own restart intensity",
        };
        return format!("{} {} at {at}: lost for good ({why}): never restarted, folded up by physics", r.fault, r.leg);
    }
    let latencies = match (r.detected_after_ms, r.restarted_after_ms) {
        (None, None) => String::new(),
        (detected, restarted) => format!(", detected after {}, restarted after {}", opt(detected, "ms", 1), opt(restarted, "ms", 1)),
    };
    format!("{} {} at {at}: {}{latencies}, down {:.3} s, {reconverged}", r.fault, r.leg, r.outcome, r.down_s,)
}

impl Summary {
    pub fn new(facts: RunFacts, metrics: &Metrics) -> Summary {
        let sim_time = metrics.sim_time();
        Summary {
            run: facts.run,
            wall_time_s: facts.wall_time,
            real_time_factor: if facts.wall_time > 0.0 { sim_time / facts.wall_time } else { 0.0 },
            measured: Measured::new(metrics),
            lost_legs: lost_legs(&facts.restarts),
            restarts: facts.restarts,
            messages: MessageCounts { total: metrics.messages, dropped: facts.dropped },
            pids: facts.pids,
            deadline_misses: facts.deadline_misses,
            leg_deadline_misses: facts.leg_deadline_misses,
            leg_deadline_miss_causes: facts.leg_deadline_miss_causes,
            ik_failures: facts.ik_failures,
            record: facts.record,
            recording_stopped_at_s: facts.recording_stopped.as_ref().map(|stopped| stopped.at_s),
            recording_error: facts.recording_stopped.map(|stopped| stopped.error),
            stopped_by: facts.stopped_by.as_str(),
            stop_reason: facts.stopped_by.describe(),
        }
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a summary always serialises")
    }

    /// A readable table for the terminal.
    pub fn table(&self) -> String {
        let opt = |v: Option<f64>, unit: &str, digits: usize| v.map_or("n/a".to_string(), |v| format!("{v:.digits$} {unit}"));
        let rows: Vec<(&str, String)> = vec![
            ("mode", format!("{} ({} clock)", self.run.mode, self.run.clock)),
            ("gait", format!("{} (seed {}, init {})", self.run.gait, self.run.seed, self.run.init)),
            ("commanded speed", format!("{:.3} m/s", self.run.commanded_speed_mps)),
            (
                "simulated",
                format!("{:.2} s in {:.2} s wall (x{:.2} real time)", self.measured.sim_time_s, self.wall_time_s, self.real_time_factor),
            ),
            (
                "steps",
                format!(
                    "physics {} ms, control {} ms, {} tick schedule",
                    self.run.physics_dt_s * 1e3,
                    self.run.control_period_s * 1e3,
                    self.run.tick_schedule
                ),
            ),
            (
                "distance",
                format!(
                    "{:.3} m forward, {:.3} m sideways, {:.2} deg yaw",
                    self.measured.distance_m, self.measured.lateral_drift_m, self.measured.yaw_change_deg
                ),
            ),
            ("odometry", format!("{:.3} m forward from the stance legs", self.measured.odometry_distance_m)),
            ("mean speed (after 3 s)", opt(self.measured.mean_speed_mps, "m/s", 4)),
            ("speed CV (after convergence)", opt(self.measured.speed_cv, "", 3)),
            (
                "convergence time",
                match self.measured.convergence_cycles {
                    Some(cycles) => format!(
                        "{} ({cycles:.2} cycles of {})",
                        opt(self.measured.convergence_time_s, "s", 2),
                        opt(self.measured.steady_period_s, "s", 2)
                    ),
                    None => opt(self.measured.convergence_time_s, "s", 2),
                },
            ),
            ("gait pattern", format!("{} (duty factor {})", self.measured.gait_pattern, opt(self.measured.duty_factor, "", 3))),
            ("adjacent legs off the ground together", format!("{} ticks", self.measured.adjacent_swing_ticks)),
            ("stability (stance phases)", self.measured.stability_planned.describe("legs in stance")),
            ("stability (loaded feet)", self.measured.stability_measured.support.describe("loaded feet")),
            (
                "centre of pressure",
                format!(
                    "min margin {} in the loaded feet's polygon",
                    self.measured.stability_measured.centre_of_pressure_min_margin_m.map_or("n/a".into(), |m| format!("{m:.3} m"))
                ),
            ),
            (
                "body",
                format!(
                    "min {:.3} m above the ground, max tilt {:.1} deg{}",
                    self.measured.min_body_height_m,
                    self.measured.max_body_tilt_deg,
                    match (self.measured.fell_at_s, self.measured.body_ground_contact) {
                        (Some(at), _) => format!(" (FELL at {at:.2} s)"),
                        (None, true) => " (BODY TOUCHED THE GROUND)".to_string(),
                        (None, false) => String::new(),
                    }
                ),
            ),
            (
                "joints",
                format!(
                    "max {:.2} rad/s, max {:.1} rad/s^2 after 3 s",
                    self.measured.max_joint_speed_radps, self.measured.max_joint_acceleration_radps2
                ),
            ),
            (
                "leg reaction time",
                self.measured.leg_reaction_time.as_ref().map_or("n/a (in-process)".to_string(), |r| {
                    format!("sensors -> command median {:.0} us, p99 {:.0} us, max {:.0} us", r.p50_us, r.p99_us, r.max_us)
                }),
            ),
            (
                "messages",
                format!(
                    "{} total, {} dropped, {} deadline misses{}",
                    self.messages.total,
                    self.messages.dropped,
                    self.deadline_misses,
                    self.leg_deadline_miss_causes.filter(|c| c.total() > 0).map_or(String::new(), |c| format!(
                        " (legs: physics late {}, leg late {}, leg skipped {}, leg down {})",
                        c.physics_late, c.agent_late, c.agent_skipped, c.agent_down
                    ))
                ),
            ),
            (
                "recording",
                match (&self.record, self.recording_stopped_at_s) {
                    (None, _) => "none".to_string(),
                    (Some(path), None) => path.clone(),
                    (Some(path), Some(at)) => format!("{path} (STOPPED at {at:.2} s: {})", self.recording_error.as_deref().unwrap_or("")),
                },
            ),
        ];
        let mut rows = rows;
        if let Some(after) = &self.measured.after_loss {
            rows.push(("after the loss", after_loss_row(after)));
        }
        rows.extend(self.restarts.iter().map(|r| ("fault", restart_row(r))));
        if let Some(reason) = &self.stop_reason {
            rows.push(("STOPPED EARLY", reason.clone()));
        }
        let width = rows.iter().map(|(k, _)| k.len()).max().unwrap_or(0);
        rows.iter().map(|(k, v)| format!("{k:<width$}  {v}\n")).collect()
    }
}

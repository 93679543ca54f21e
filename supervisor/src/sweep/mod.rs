//! `hexapod sweep`: many in-process runs (terrains x velocities x seeds), in parallel,
//! summarised per terrain and velocity.
//!
//! A velocity is a forward speed (`--speeds`) or any body velocity (`--velocity VX,VY,WZ`).
//! Every run's summary goes into the sweep's `runs`, with its seed, `velocity` ("VX,VY,WZ"),
//! `speed_mps` (the forward speed when walking straight ahead or back, otherwise the speed
//! of the fastest stance foot, which sets the stride), and the stride its gait used; the
//! figures are computed from those entries alone ([`aggregate`]),
//! so a sweep split into shards (`--shard I/N`: every N-th case) and merged afterwards
//! ([`merge`]) gives exactly the figures of the unsplit sweep.
//!
//! A *fault sweep* (`--fault SPEC`, see [`FaultSpec`]) runs every seed twice, without and
//! with the faults its specs draw from the seed: the figures of a terrain and velocity are
//! those of the runs without faults, plus how the faulted runs healed and how far they
//! walked against their twins.

use body_agent::velocity::{BodyVelocity, VelocityProfile};
use leg_agent::GaitMode;
use leg_agent::gaits::free_gait_stride;
use leg_agent::rules::RuleSwitches;
use physics_agent::Terrain;
use schemas::RobotDescription;

use crate::analyse::after_loss::AfterLoss;
use crate::analyse::metrics::Metrics;
use crate::analyse::restarts::restart_entries;
use crate::analyse::summary::{MeasuredStability, RunFacts, StabilityFigure, Summary};
use crate::run::faults::{FaultSchedule, FaultSpec, ScheduleError};
use crate::run::identity::RunIdentity;
use crate::run::in_process;
use crate::run::setup::{InitialPose, RunSetup};
use crate::run::stop::{StopRequest, StoppedBy};
use crate::run::supervision::{IntensityExceeded, LegLossPolicy};

mod document;
pub mod figures;

pub use document::{
    AfterLossOverRuns, FaultedRuns, MeasuredOverRuns, Range, Spread, SpreadWithNulls, SpreadWithin, StabilityOverRuns, SweepDocument,
    SweepEntry, SweepRun,
};

/// Which part of a sweep this invocation runs: the cases whose index is `index` modulo
/// `count` (`0/1`: all of them).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Shard {
    pub index: u64,
    pub count: u64,
}

/// A `--shard` that is not I/N with 0 <= I < N.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{text:?}: {why}")]
pub struct ShardError {
    pub text: String,
    pub why: &'static str,
}

impl std::str::FromStr for Shard {
    type Err = ShardError;
    fn from_str(text: &str) -> Result<Shard, ShardError> {
        let bad = |why| ShardError { text: text.to_string(), why };
        let (index, count) = text.split_once('/').ok_or_else(|| bad("expected I/N, e.g. 0/4"))?;
        let (index, count): (u64, u64) = (
            index.trim().parse().map_err(|_| bad("I is not a whole number"))?,
            count.trim().parse().map_err(|_| bad("N is not a whole number"))?,
        );
        if count == 0 || index >= count {
            return Err(bad("need N >= 1 and 0 <= I < N (shards are numbered from 0)"));
        }
        Ok(Shard { index, count })
    }
}

/// Shards that do not make one sweep (bad input).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MergeError {
    #[error("nothing to merge")]
    Nothing,
    #[error("the shards differ in {key}: {first} and {other}")]
    Differ { key: &'static str, first: String, other: String },
    #[error("terrain {terrain} velocity {velocity} seed {seed} (faults: {faults}) is in more than one shard")]
    Twice { terrain: String, velocity: String, seed: String, faults: String },
}

/// Why one run of a sweep could not be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CaseError {
    #[error(transparent)]
    Intensity(#[from] IntensityExceeded),
    /// The faults drawn for a seed do not fit its run (bad input: [`SweepSpec::check_faults`]).
    #[error("seed {seed}: {error}")]
    Schedule { seed: u64, error: ScheduleError },
}

/// What to sweep.
#[derive(Debug, Clone)]
pub struct SweepSpec {
    pub robot: RobotDescription,
    pub mode: GaitMode,
    pub gait: String,
    pub init: InitialPose,
    pub init_name: &'static str,
    pub duration: f64,
    pub seed_base: u64,
    pub seeds: u64,
    pub velocities: Vec<BodyVelocity>,
    pub shard: Shard,
    /// The grounds to walk on (each rough one without a seed meets each run's own seed).
    pub terrains: Vec<Terrain>,
    /// Which local rules are on (all, normally).
    pub switches: RuleSwitches,
    /// A fault sweep's fault specs (none: a sweep without faults).
    pub faults: Vec<FaultSpec>,
    /// What a leg lost for good does to a run (walk on, normally).
    pub on_leg_loss: LegLossPolicy,
}

/// One run of a sweep.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Case {
    /// Index into [`SweepSpec::terrains`].
    pub terrain: usize,
    pub velocity: BodyVelocity,
    pub seed: u64,
    /// With the faults its seed draws (a fault sweep's twin of the run without).
    pub faulted: bool,
}

/// A velocity's `speed_mps` (see the module's documentation).
pub fn speed_of(velocity: &BodyVelocity, robot: &RobotDescription) -> f64 {
    if velocity.lateral == 0.0 && velocity.yaw_rate == 0.0 { velocity.forward } else { velocity.fastest_foot(robot).1 }
}

/// A run succeeded on its ground when it walked at least this fraction of the commanded
/// distance and did not fall (its body never touched the ground, and it stayed within
/// `analyse::metrics::FALL_TILT_DEG` of upright).
pub const SUCCESS_DISTANCE: f64 = 0.9;

impl SweepSpec {
    /// This shard's cases: terrain-major, then velocity, then seed (in a fault sweep each
    /// seed without, then with its faults).
    pub fn cases(&self) -> Vec<Case> {
        let seeds = self.seed_base..self.seed_base + self.seeds;
        let twins: &[bool] = if self.faults.is_empty() { &[false] } else { &[false, true] };
        let all = (0..self.terrains.len()).flat_map(|terrain| {
            let seeds = seeds.clone();
            self.velocities.iter().flat_map(move |&velocity| {
                seeds.clone().flat_map(move |seed| twins.iter().map(move |&faulted| Case { terrain, velocity, seed, faulted }))
            })
        });
        all.enumerate().filter(|(i, _)| *i as u64 % self.shard.count == self.shard.index).map(|(_, c)| c).collect()
    }

    /// The faults the sweep's specs draw for the run with `seed`, checked against the run.
    pub fn fault_schedule(&self, seed: u64) -> Result<FaultSchedule, ScheduleError> {
        let faults = crate::run::faults::draw_run(&self.faults, seed);
        FaultSchedule::new(faults, self.duration, self.robot.physics.control_period, &self.robot.supervision)
    }

    /// Whether every seed's faults fit its run (before anything runs).
    pub fn check_faults(&self) -> Result<(), CaseError> {
        (self.seed_base..self.seed_base + self.seeds)
            .try_for_each(|seed| self.fault_schedule(seed).map(drop).map_err(|error| CaseError::Schedule { seed, error }))
    }

    /// The stride the gait walks `speed` (of the fastest foot) with (m).
    pub fn stride_at(&self, speed: f64) -> f64 {
        let speed = speed.abs();
        let gait = &self.robot.gait;
        match self.mode {
            GaitMode::Free => free_gait_stride(gait.stride, gait.max_stride, speed, gait.t_swing),
            GaitMode::Periodic(periodic) => speed * periodic.stance_time(gait.t_swing),
        }
    }

    /// One run: its summary, with `seed`, `velocity`, `speed_mps`, `stride_m`, the sweep's
    /// description of its ground `terrain_case` (the summary's `terrain` is the seeded one it
    /// walked on), `walked_fraction` of the commanded distance and `success`.
    pub fn run_case(&self, case: Case) -> Result<SweepRun, CaseError> {
        let Case { velocity, seed, .. } = case;
        let speed = speed_of(&velocity, &self.robot);
        let terrain = self.terrains[case.terrain].with_default_seed(seed);
        let faults = if case.faulted {
            self.fault_schedule(seed).map_err(|error| CaseError::Schedule { seed, error })?
        } else {
            FaultSchedule::none()
        };
        let setup = RunSetup {
            faults,
            mode: self.mode,
            profile: VelocityProfile::Constant(velocity),
            init: self.init,
            seed,
            switches: self.switches,
            terrain: terrain.clone(),
            on_leg_loss: self.on_leg_loss,
            ..RunSetup::new(self.robot.clone())
        };
        let started = std::time::Instant::now();
        let mut metrics = Metrics::new(&setup.robot, &setup.terrain);
        let ran = in_process::run(&setup, setup.ticks_for(self.duration), &StopRequest::never(), |tick| metrics.record(tick));
        // A run that stops at a leg's loss is a result (its `stopped_by` says so, and it did
        // not walk on); one past the restart intensity is a failure of the sweep.
        if let StoppedBy::RestartIntensity(exceeded) = &ran.stopped_by {
            return Err(CaseError::Intensity(exceeded.clone()));
        }
        let mut identity = RunIdentity::in_process(self.gait.clone(), self.init_name, seed, velocity.forward, &self.robot, &terrain);
        identity.disabled_rules = self.switches.disabled_names().into_iter().map(String::from).collect();
        let control_period = setup.robot.physics.control_period;
        let facts = RunFacts {
            run: identity,
            wall_time: started.elapsed().as_secs_f64(),
            dropped: 0,
            deadline_misses: ran.deadline_misses(),
            leg_deadline_misses: None,
            leg_deadline_miss_causes: None,
            ik_failures: ran.ik_failures,
            record: None,
            recording_stopped: None,
            pids: Default::default(),
            restarts: restart_entries(&ran.faults, metrics.gait(), metrics.sim_time(), control_period),
            stopped_by: ran.stopped_by,
        };
        let summary = serde_json::to_value(Summary::new(facts, &metrics)).expect("a summary always serialises");
        let mut run: SweepRun = serde_json::from_value(summary).expect("a summary has every field of a sweep's run");
        let walked = walked_fraction(&velocity, &metrics, self.duration);
        let upright = metrics.fall().is_none();
        run.velocity = Some(velocity.to_string());
        run.speed_mps = speed;
        run.stride_m = Some(self.stride_at(speed));
        run.terrain_case = Some(self.terrains[case.terrain].to_string());
        run.walked_fraction = walked;
        run.success = upright && walked.is_none_or(|w| w >= SUCCESS_DISTANCE);
        run.faults = setup.faults.faults().iter().map(ToString::to_string).collect();
        Ok(run)
    }

    fn terrain_names(&self) -> Vec<String> {
        self.terrains.iter().map(Terrain::to_string).collect()
    }

    fn velocity_names(&self) -> Vec<String> {
        self.velocities.iter().map(BodyVelocity::to_string).collect()
    }

    /// The sweep's document from its runs.
    pub fn document(&self, runs: Vec<SweepRun>) -> SweepDocument {
        SweepDocument {
            gait: self.gait.clone(),
            init: self.init_name.to_string(),
            duration_s: self.duration,
            seeds: self.seeds,
            seed_base: self.seed_base,
            shard: format!("{}/{}", self.shard.index, self.shard.count),
            t_swing_s: self.robot.gait.t_swing,
            stride_nominal_m: self.robot.gait.stride,
            stride_max_m: self.robot.gait.max_stride,
            terrains: self.terrain_names(),
            disabled_rules: self.switches.disabled_names().into_iter().map(String::from).collect(),
            faults: self.faults.iter().map(ToString::to_string).collect(),
            speeds: aggregate(&self.terrain_names(), &self.velocity_names(), &runs),
            runs,
        }
    }
}

/// The displacement along the commanded direction over the distance commanded, for a
/// command without turning; `None` when it turns (a curve's displacement is no measure of it)
/// or stands.
fn walked_fraction(velocity: &BodyVelocity, metrics: &Metrics, duration: f64) -> Option<f64> {
    let speed = velocity.forward.hypot(velocity.lateral);
    if velocity.yaw_rate != 0.0 || speed == 0.0 {
        return None;
    }
    let (lateral, _) = metrics.lateral_and_yaw();
    let along = (metrics.distance() * velocity.forward + lateral * velocity.lateral) / speed;
    Some(along / (speed * duration))
}

/// Median, 95th percentile (nearest rank) and maximum; `None` for no values.
fn spread(mut values: Vec<f64>) -> Option<Spread> {
    if values.is_empty() {
        return None;
    }
    values.sort_by(f64::total_cmp);
    let at = |q: f64| values[((values.len() - 1) as f64 * q).round() as usize];
    Some(Spread { median: at(0.5), p95: at(0.95), max: values[values.len() - 1] })
}

/// Median and least; `None` for no values.
fn range(values: Vec<f64>) -> Option<Range> {
    let least = least(values.iter().copied());
    spread(values).zip(least).map(|(s, min)| Range { median: s.median, min })
}

/// The spread of the values that exist, and how many do not; `None` for no values at all.
fn spread_with_nulls(values: Vec<Option<f64>>) -> Option<SpreadWithNulls> {
    if values.is_empty() {
        return None;
    }
    let null = values.iter().filter(|v| v.is_none()).count();
    let spread = spread(values.into_iter().flatten().collect());
    Some(SpreadWithNulls { median: spread.map(|s| s.median), p95: spread.map(|s| s.p95), max: spread.map(|s| s.max), null })
}

fn least(values: impl Iterator<Item = f64>) -> Option<f64> {
    values.reduce(f64::min)
}

/// One stability figure over runs.
fn over_runs(figures: &[&StabilityFigure]) -> StabilityOverRuns {
    StabilityOverRuns {
        min_margin_m: least(figures.iter().filter_map(|f| f.min_margin_m)),
        below_zero_fraction_mean: figures.iter().map(|f| f.below_zero_fraction).sum::<f64>() / figures.len().max(1) as f64,
        fewer_than_three_feet_ticks: figures.iter().map(|f| f.fewer_than_three_feet_ticks).sum(),
    }
}

/// The figures per terrain and velocity of `runs`, in the order of `terrains`, then
/// `velocities` ("VX,VY,WZ"). Runs of documents from before terrains existed (no
/// `terrain_case`) were on flat ground.
pub fn aggregate(terrains: &[String], velocities: &[String], runs: &[SweepRun]) -> Vec<SweepEntry> {
    let cases = terrains.iter().flat_map(|terrain| velocities.iter().map(move |velocity| (terrain, velocity)));
    cases.map(|(terrain, velocity)| entry(terrain, velocity, runs)).collect()
}

fn entry(terrain: &str, velocity: &str, runs: &[SweepRun]) -> SweepEntry {
    let mut here: Vec<&SweepRun> = runs.iter().filter(|r| r.terrain_case() == terrain && r.velocity() == velocity).collect();
    here.sort_by_key(|r| r.seed);
    let (faulted, at): (Vec<&SweepRun>, Vec<&SweepRun>) = here.into_iter().partition(|r| r.faulted());
    let fraction = |n: usize| if at.is_empty() { 0.0 } else { n as f64 / at.len() as f64 };
    let converged: Vec<f64> = at.iter().filter_map(|r| r.convergence_time_s).collect();
    let duty: Vec<f64> = at.iter().filter_map(|r| r.duty_factor).collect();
    let walked: Vec<f64> = at.iter().filter_map(|r| r.walked_fraction).collect();
    let cycles: Vec<f64> = at.iter().filter_map(|r| r.convergence_cycles).collect();
    let mut patterns = std::collections::BTreeMap::new();
    for run in &at {
        *patterns.entry(run.gait_pattern.clone()).or_insert(0) += 1;
    }
    let measured: Vec<&MeasuredStability> = at.iter().map(|r| &r.stability_measured).collect();
    let healing = healing(&faulted, &at);
    SweepEntry {
        terrain: Some(terrain.to_string()),
        velocity: Some(velocity.to_string()),
        speed_mps: at.first().map(|r| r.speed_mps),
        runs: at.len(),
        success_fraction: fraction(at.iter().filter(|r| r.success).count()),
        walked_fraction: range(walked),
        converged_fraction: fraction(converged.len()),
        convergence_s: spread(converged),
        convergence_cycles: spread(cycles),
        duty_factor: spread(duty.clone()).map(|s| SpreadWithin {
            median: s.median,
            min: duty.iter().copied().fold(f64::INFINITY, f64::min),
            max: duty.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        }),
        patterns,
        stride_m: at.first().and_then(|r| r.stride_m),
        body_ground_contacts: at.iter().filter(|r| r.body_ground_contact).count(),
        falls: at.iter().filter(|r| r.fell_at_s.is_some()).count(),
        min_body_height_m: least(at.iter().filter_map(|r| r.min_body_height_m)),
        adjacent_swing_ticks: at.iter().map(|r| r.adjacent_swing_ticks).sum(),
        speed_cv_median: spread(at.iter().filter_map(|r| r.speed_cv).collect()).map(|s| s.median),
        stability_planned: over_runs(&at.iter().map(|r| &r.stability_planned).collect::<Vec<_>>()),
        stability_measured: MeasuredOverRuns {
            support: over_runs(&measured.iter().map(|m| &m.support).collect::<Vec<_>>()),
            centre_of_pressure_min_margin_m: least(measured.iter().filter_map(|m| m.centre_of_pressure_min_margin_m)),
        },
        reconverged_after_s: healing.reconverged_after_s,
        reconverged_after_cycles: healing.reconverged_after_cycles,
        walked_fraction_of_unfaulted: healing.walked_fraction_of_unfaulted,
        faulted_runs: healing.faulted_runs,
        after_loss: after_loss(&faulted),
    }
}

/// How the `faulted` runs that lost a leg walked on the legs left (a run stopped at the loss
/// did not walk on); `None` if none lost one.
fn after_loss(faulted: &[&SweepRun]) -> Option<AfterLossOverRuns> {
    let lost: Vec<&SweepRun> = faulted.iter().copied().filter(|r| r.after_loss.is_some() || r.stopped_by != "end").collect();
    if lost.is_empty() {
        return None;
    }
    let figures: Vec<&AfterLoss> = lost.iter().filter_map(|r| r.after_loss.as_ref()).collect();
    let walked_on = lost
        .iter()
        .filter(|run| run.stopped_by == "end" && run.fell_at_s.is_none() && run.after_loss.as_ref().is_some_and(|a| !a.body_ground_contact))
        .count();
    Some(AfterLossOverRuns {
        runs: lost.len(),
        walked_on_fraction: walked_on as f64 / lost.len() as f64,
        speed_mps: range(figures.iter().map(|a| a.speed_mps).collect()),
        margin_at_least_1cm_fraction: range(figures.iter().map(|a| a.margin_at_least_1cm_fraction).collect()),
        fewer_than_three_loaded_feet_ticks: figures.iter().map(|a| a.fewer_than_three_loaded_feet_ticks).sum(),
        body_ground_contacts: figures.iter().filter(|a| a.body_ground_contact).count(),
    })
}

/// The figures of a fault sweep's faulted runs (see [`SweepEntry`]).
#[derive(Debug, Default)]
struct HealingFigures {
    reconverged_after_s: Option<SpreadWithNulls>,
    reconverged_after_cycles: Option<SpreadWithNulls>,
    walked_fraction_of_unfaulted: Option<Range>,
    faulted_runs: Option<FaultedRuns>,
}

/// The fault figures of an entry from its `faulted` runs and their `twins` without faults
/// (the same seeds); none for a sweep without faults.
fn healing(faulted: &[&SweepRun], twins: &[&SweepRun]) -> HealingFigures {
    if faulted.is_empty() {
        return HealingFigures::default();
    }
    let restarts = || faulted.iter().flat_map(|r| &r.restarts);
    let walked_against_twin = faulted.iter().filter_map(|run| {
        let twin = twins.iter().find(|t| t.seed == run.seed)?;
        Some(run.walked_fraction? / twin.walked_fraction.filter(|&w| w != 0.0)?)
    });
    HealingFigures {
        reconverged_after_s: spread_with_nulls(restarts().map(|r| r.healing.reconverged_after_s).collect()),
        reconverged_after_cycles: spread_with_nulls(restarts().map(|r| r.healing.reconverged_after_cycles).collect()),
        walked_fraction_of_unfaulted: range(walked_against_twin.collect()),
        faulted_runs: Some(FaultedRuns {
            runs: faulted.len(),
            faults: restarts().count(),
            body_ground_contacts: faulted.iter().filter(|r| r.body_ground_contact).count(),
            falls: faulted.iter().filter(|r| r.fell_at_s.is_some()).count(),
            min_body_height_m: least(faulted.iter().filter_map(|r| r.min_body_height_m)),
            adjacent_swing_ticks: faulted.iter().map(|r| r.adjacent_swing_ticks).sum(),
            fewer_than_three_loaded_feet_ticks: faulted.iter().map(|r| r.stability_measured.support.fewer_than_three_feet_ticks).sum(),
        }),
    }
}

/// Drop every element equal to an earlier one, keeping the order.
fn keep_first_of_each<T: PartialEq + Clone>(list: &mut Vec<T>) {
    let mut kept: Vec<T> = Vec::with_capacity(list.len());
    for item in list.drain(..) {
        if !kept.contains(&item) {
            kept.push(item);
        }
    }
    *list = kept;
}

/// One value that every shard of a sweep must share, as text.
type DocumentKey = fn(&SweepDocument) -> String;

/// Join shard documents into the document of the whole sweep: the same gait, init, duration
/// and seeds in each; every case exactly once.
pub fn merge(shards: &[SweepDocument]) -> Result<SweepDocument, MergeError> {
    let first = shards.first().ok_or(MergeError::Nothing)?;
    let differ = |key: &'static str, of: DocumentKey| {
        shards.iter().find(|s| of(s) != of(first)).map(|other| MergeError::Differ { key, first: of(first), other: of(other) })
    };
    let checks: [(&'static str, DocumentKey); 7] = [
        ("gait", |d| d.gait.clone()),
        ("init", |d| d.init.clone()),
        ("duration_s", |d| d.duration_s.to_string()),
        ("seeds", |d| d.seeds.to_string()),
        ("seed_base", |d| d.seed_base.to_string()),
        ("disabled_rules", |d| d.disabled_rules.join(",")),
        ("faults", |d| d.faults.join(" ")),
    ];
    if let Some(error) = checks.into_iter().find_map(|(key, of)| differ(key, of)) {
        return Err(error);
    }
    let mut runs: Vec<SweepRun> = shards.iter().flat_map(|s| s.runs.iter().cloned()).collect();
    let mut seen = std::collections::BTreeSet::new();
    for run in &runs {
        let case = (run.terrain_case().to_string(), run.velocity(), run.seed.to_string(), run.faults.join(" "));
        if !seen.insert(case.clone()) {
            let (terrain, velocity, seed, faults) = case;
            return Err(MergeError::Twice { terrain, velocity, seed, faults });
        }
    }
    let mut velocities: Vec<String> = first.speeds.iter().map(SweepEntry::velocity).collect();
    let mut terrains: Vec<String> = first.speeds.iter().map(|e| e.terrain().to_string()).collect();
    keep_first_of_each(&mut velocities);
    keep_first_of_each(&mut terrains);
    runs.sort_by_key(|r| {
        (terrains.iter().position(|t| t == r.terrain_case()), velocities.iter().position(|v| *v == r.velocity()), r.seed, r.faulted())
    });
    Ok(SweepDocument { shard: "0/1".into(), speeds: aggregate(&terrains, &velocities, &runs), runs, ..first.clone() })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_split_the_cases_between_them_once_each() {
        let spec = |shard| SweepSpec {
            robot: RobotDescription::default_robot(),
            mode: GaitMode::Free,
            gait: "free".into(),
            init: InitialPose::Random,
            init_name: "random",
            duration: 1.0,
            seed_base: 10,
            seeds: 3,
            velocities: vec![BodyVelocity::forward(0.05), BodyVelocity::forward(0.1)],
            shard,
            terrains: vec![Terrain::flat(), "rough:0.02".parse().unwrap()],
            switches: RuleSwitches::ALL_ON,
            faults: Vec::new(),
            on_leg_loss: LegLossPolicy::WalkOn,
        };
        let all = spec(Shard { index: 0, count: 1 }).cases();
        assert_eq!(all.len(), 12);
        let mut joined: Vec<_> = (0..4).flat_map(|i| spec(Shard { index: i, count: 4 }).cases()).collect();
        let key = |c: &Case| (c.terrain, (c.velocity.forward * 1000.0) as u64, c.seed);
        joined.sort_by_key(key);
        assert_eq!(joined, all);
    }

    #[test]
    fn a_shard_is_refused_unless_it_is_one_of_n() {
        assert_eq!("1/4".parse::<Shard>(), Ok(Shard { index: 1, count: 4 }));
        for bad in ["4/4", "1/0", "x/2", "3"] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
    }

    #[test]
    fn figures_per_speed_count_runs_patterns_and_convergence() {
        let run = |seed: u64, t: Option<f64>, pattern: &str| -> SweepRun {
            serde_json::from_value(
                serde_json::json!({"seed": seed, "speed_mps": 0.1, "stride_m": 0.1, "convergence_time_s": t, "duty_factor": 0.53,
                   "gait_pattern": pattern, "body_ground_contact": false, "speed_cv": 0.05,
                   "stability_planned": {"min_margin_m": 0.02, "below_zero_fraction": 0.0, "fewer_than_three_feet_ticks": 0},
                   "stability_measured": {"min_margin_m": 0.01, "below_zero_fraction": 0.0, "fewer_than_three_feet_ticks": 1,
                                          "centre_of_pressure_min_margin_m": 0.012}}),
            )
            .unwrap()
        };
        let runs = [run(0, Some(3.0), "tripod-like"), run(1, Some(4.0), "tripod-like"), run(2, None, "irregular")];
        let figures = &aggregate(&["flat".to_string()], &[BodyVelocity::forward(0.1).to_string()], &runs)[0];
        assert_eq!(figures.runs, 3);
        assert!((figures.converged_fraction - 2.0 / 3.0).abs() < 1e-12);
        assert_eq!(figures.convergence_s.map(|c| c.max), Some(4.0));
        assert_eq!(figures.patterns["tripod-like"], 2);
        assert_eq!(figures.stability_measured.support.fewer_than_three_feet_ticks, 3);
        assert_eq!(figures.stability_measured.centre_of_pressure_min_margin_m, Some(0.012));
    }
}

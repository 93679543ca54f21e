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

use serde_json::{Value, json};

use body_agent::velocity::{BodyVelocity, VelocityProfile};
use leg_agent::GaitMode;
use leg_agent::gaits::free_gait_stride;
use leg_agent::rules::RuleSwitches;
use physics_agent::Terrain;
use schemas::RobotDescription;

use crate::analyse::metrics::Metrics;
use crate::analyse::summary::{RunFacts, Summary};
use crate::run::identity::RunIdentity;
use crate::run::in_process;
use crate::run::setup::{InitialPose, RunSetup};
use crate::run::supervision::IntensityExceeded;

pub mod figures;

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
    Differ { key: &'static str, first: Value, other: Value },
    #[error("terrain {terrain} velocity {velocity} seed {seed} is in more than one shard")]
    Twice { terrain: String, velocity: String, seed: String },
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
}

/// One run of a sweep.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Case {
    /// Index into [`SweepSpec::terrains`].
    pub terrain: usize,
    pub velocity: BodyVelocity,
    pub seed: u64,
}

/// A velocity's `speed_mps` (see the module's documentation).
pub fn speed_of(velocity: &BodyVelocity, robot: &RobotDescription) -> f64 {
    if velocity.lateral == 0.0 && velocity.yaw_rate == 0.0 { velocity.forward } else { velocity.fastest_foot(robot).1 }
}

/// A run succeeded on its ground when it walked at least this fraction of the commanded
/// distance, its body never touched the ground, and it stayed upright (below `UPRIGHT_DEG`).
pub const SUCCESS_DISTANCE: f64 = 0.9;
pub const UPRIGHT_DEG: f64 = 45.0;

impl SweepSpec {
    /// This shard's cases: terrain-major, then velocity, then seed.
    pub fn cases(&self) -> Vec<Case> {
        let seeds = self.seed_base..self.seed_base + self.seeds;
        let all = (0..self.terrains.len()).flat_map(|terrain| {
            let seeds = seeds.clone();
            self.velocities.iter().flat_map(move |&velocity| seeds.clone().map(move |seed| Case { terrain, velocity, seed }))
        });
        all.enumerate().filter(|(i, _)| *i as u64 % self.shard.count == self.shard.index).map(|(_, c)| c).collect()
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
    pub fn run_case(&self, case: Case) -> Result<Value, IntensityExceeded> {
        let Case { velocity, seed, .. } = case;
        let speed = speed_of(&velocity, &self.robot);
        let terrain = self.terrains[case.terrain].with_default_seed(seed);
        let setup = RunSetup {
            mode: self.mode,
            profile: VelocityProfile::Constant(velocity),
            init: self.init,
            seed,
            switches: self.switches,
            terrain: terrain.clone(),
            ..RunSetup::new(self.robot.clone())
        };
        let started = std::time::Instant::now();
        let mut metrics = Metrics::new(&setup.robot, &setup.terrain);
        let ran = in_process::run(&setup, setup.ticks_for(self.duration), |tick, _| metrics.record(tick))?;
        let mut identity = RunIdentity::in_process(self.gait.clone(), self.init_name, seed, velocity.forward, &self.robot, &terrain);
        identity.disabled_rules = self.switches.disabled_names().into_iter().map(String::from).collect();
        let facts = RunFacts {
            run: identity,
            wall_time: started.elapsed().as_secs_f64(),
            dropped: 0,
            deadline_misses: 0,
            ik_failures: ran.ik_failures,
            record: None,
            pids: Default::default(),
            restarts: Vec::new(),
        };
        let mut run = serde_json::to_value(Summary::new(facts, &metrics)).expect("a summary always serialises");
        run["velocity"] = json!(velocity.to_string());
        run["speed_mps"] = json!(speed);
        run["stride_m"] = json!(self.stride_at(speed));
        run["terrain_case"] = json!(self.terrains[case.terrain].to_string());
        let walked = walked_fraction(&velocity, &metrics, self.duration);
        run["walked_fraction"] = json!(walked);
        let upright = !metrics.body_ground_contact() && metrics.max_tilt_deg() < UPRIGHT_DEG;
        run["success"] = json!(upright && walked.is_none_or(|w| w >= SUCCESS_DISTANCE));
        Ok(run)
    }

    fn terrain_names(&self) -> Vec<String> {
        self.terrains.iter().map(Terrain::to_string).collect()
    }

    fn velocity_names(&self) -> Vec<String> {
        self.velocities.iter().map(BodyVelocity::to_string).collect()
    }

    /// The sweep's document from its runs.
    pub fn document(&self, runs: Vec<Value>) -> Value {
        json!({
            "gait": self.gait,
            "init": self.init_name,
            "duration_s": self.duration,
            "seeds": self.seeds,
            "seed_base": self.seed_base,
            "shard": format!("{}/{}", self.shard.index, self.shard.count),
            "t_swing_s": self.robot.gait.t_swing,
            "stride_nominal_m": self.robot.gait.stride,
            "stride_max_m": self.robot.gait.max_stride,
            "terrains": self.terrains.iter().map(Terrain::to_string).collect::<Vec<_>>(),
            "disabled_rules": self.switches.disabled_names(),
            "speeds": aggregate(&self.terrain_names(), &self.velocity_names(), &runs),
            "runs": runs,
        })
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

/// The sweep's description of the ground a run walked (its `terrain_case`; the summary's own
/// `terrain` is the seeded one) or an entry is for (its `terrain`). Documents from before
/// terrains existed have neither: flat ground.
pub fn terrain_of(document: &Value) -> &str {
    document["terrain_case"].as_str().or(document["terrain"].as_str()).unwrap_or("flat")
}

/// The velocity a run of a sweep walked: its `velocity`, or (documents from before velocities)
/// straight ahead at its `speed_mps`.
pub fn velocity_of(run: &Value) -> String {
    match run["velocity"].as_str() {
        Some(velocity) => velocity.to_string(),
        None => BodyVelocity::forward(run["speed_mps"].as_f64().unwrap_or(0.0)).to_string(),
    }
}

/// Median, 95th percentile (nearest rank) and maximum; `None` for no values.
fn spread(mut values: Vec<f64>) -> Option<(f64, f64, f64)> {
    if values.is_empty() {
        return None;
    }
    values.sort_by(f64::total_cmp);
    let at = |q: f64| values[((values.len() - 1) as f64 * q).round() as usize];
    Some((at(0.5), at(0.95), values[values.len() - 1]))
}

fn numbers<'a>(runs: &'a [&Value], key: &'a str) -> impl Iterator<Item = f64> + 'a {
    runs.iter().filter_map(move |r| r[key].as_f64())
}

/// The figures per terrain and velocity of `runs`, in the order of `terrains`, then
/// `velocities` ("VX,VY,WZ"). Runs of documents from before terrains existed (no
/// `terrain_case`) were on flat ground.
pub fn aggregate(terrains: &[String], velocities: &[String], runs: &[Value]) -> Vec<Value> {
    let cases = terrains.iter().flat_map(|terrain| velocities.iter().map(move |velocity| (terrain, velocity)));
    cases
        .map(|(terrain, velocity)| {
            let on = |r: &&Value| terrain_of(r) == terrain && velocity_of(r) == *velocity;
            let mut at: Vec<&Value> = runs.iter().filter(on).collect();
            let speed = at.first().and_then(|r| r["speed_mps"].as_f64());
            at.sort_by_key(|r| r["seed"].as_u64());
            let converged: Vec<f64> = numbers(&at, "convergence_time_s").collect();
            let duty: Vec<f64> = numbers(&at, "duty_factor").collect();
            let mut patterns = serde_json::Map::new();
            for run in &at {
                let name = run["gait_pattern"].as_str().unwrap_or("unknown").to_string();
                let n = patterns.get(&name).and_then(Value::as_u64).unwrap_or(0);
                patterns.insert(name, json!(n + 1));
            }
            let stability = |key: &str| {
                let figures: Vec<&Value> = at.iter().map(|r| &r[key]).collect();
                let least = |field: &str| figures.iter().filter_map(|f| f[field].as_f64()).reduce(f64::min);
                let mut figure = json!({
                    "min_margin_m": least("min_margin_m"),
                    "below_zero_fraction_mean": figures.iter().filter_map(|f| f["below_zero_fraction"].as_f64()).sum::<f64>() / figures.len().max(1) as f64,
                    "fewer_than_three_feet_ticks": figures.iter().filter_map(|f| f["fewer_than_three_feet_ticks"].as_u64()).sum::<u64>(),
                });
                if key == "stability_measured" {
                    figure["centre_of_pressure_min_margin_m"] = json!(least("centre_of_pressure_min_margin_m"));
                }
                figure
            };
            let (c, d) = (spread(converged.clone()), spread(duty.clone()));
            let walked: Vec<f64> = numbers(&at, "walked_fraction").collect();
            json!({
                "terrain": terrain,
                "velocity": velocity,
                "speed_mps": speed,
                "runs": at.len(),
                "success_fraction": if at.is_empty() { 0.0 } else {
                    at.iter().filter(|r| r["success"].as_bool() == Some(true)).count() as f64 / at.len() as f64
                },
                "walked_fraction": spread(walked.clone()).map(|(median, _, _)| json!({
                    "median": median,
                    "min": walked.iter().copied().fold(f64::INFINITY, f64::min),
                })),
                "converged_fraction": if at.is_empty() { 0.0 } else { converged.len() as f64 / at.len() as f64 },
                "convergence_s": c.map(|(median, p95, max)| json!({"median": median, "p95": p95, "max": max})),
                "duty_factor": d.map(|(median, _, _)| json!({
                    "median": median,
                    "min": duty.iter().copied().fold(f64::INFINITY, f64::min),
                    "max": duty.iter().copied().fold(f64::NEG_INFINITY, f64::max),
                })),
                "patterns": patterns,
                "stride_m": at.first().and_then(|r| r["stride_m"].as_f64()),
                "body_ground_contacts": at.iter().filter(|r| r["body_ground_contact"].as_bool() == Some(true)).count(),
                "adjacent_swing_ticks": at.iter().filter_map(|r| r["adjacent_swing_ticks"].as_u64()).sum::<u64>(),
                "speed_cv_median": spread(numbers(&at, "speed_cv").collect()).map(|s| s.0),
                "stability_planned": stability("stability_planned"),
                "stability_measured": stability("stability_measured"),
            })
        })
        .collect()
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

/// Join shard documents into the document of the whole sweep: the same gait, init, duration
/// and seeds in each; every case exactly once.
pub fn merge(shards: &[Value]) -> Result<Value, MergeError> {
    let first = shards.first().ok_or(MergeError::Nothing)?;
    for key in ["gait", "init", "duration_s", "seeds", "seed_base", "disabled_rules"] {
        if let Some(other) = shards.iter().find(|s| s[key] != first[key]) {
            return Err(MergeError::Differ { key, first: first[key].clone(), other: other[key].clone() });
        }
    }
    let mut runs: Vec<Value> = shards.iter().flat_map(|s| s["runs"].as_array().cloned().unwrap_or_default()).collect();
    let mut seen = std::collections::BTreeSet::new();
    for run in &runs {
        let case = (terrain_of(run).to_string(), velocity_of(run), run["seed"].to_string());
        if !seen.insert(case.clone()) {
            let (terrain, velocity, seed) = case;
            return Err(MergeError::Twice { terrain, velocity, seed });
        }
    }
    let entries = first["speeds"].as_array().cloned().unwrap_or_default();
    let mut velocities: Vec<String> = entries.iter().map(velocity_of).collect();
    let mut terrains: Vec<String> = entries.iter().map(|s| terrain_of(s).to_string()).collect();
    keep_first_of_each(&mut velocities);
    keep_first_of_each(&mut terrains);
    runs.sort_by(|a, b| {
        let key = |r: &Value| {
            (terrains.iter().position(|t| *t == terrain_of(r)), velocities.iter().position(|v| *v == velocity_of(r)), r["seed"].as_u64())
        };
        key(a).cmp(&key(b))
    });
    let mut merged = first.clone();
    merged["shard"] = json!("0/1");
    merged["speeds"] = json!(aggregate(&terrains, &velocities, &runs));
    merged["runs"] = json!(runs);
    Ok(merged)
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
        let run = |seed: u64, t: Option<f64>, pattern: &str| {
            json!({"seed": seed, "speed_mps": 0.1, "stride_m": 0.1, "convergence_time_s": t, "duty_factor": 0.53,
                   "gait_pattern": pattern, "body_ground_contact": false, "speed_cv": 0.05,
                   "stability_planned": {"min_margin_m": 0.02, "below_zero_fraction": 0.0, "fewer_than_three_feet_ticks": 0},
                   "stability_measured": {"min_margin_m": 0.01, "below_zero_fraction": 0.0, "fewer_than_three_feet_ticks": 1,
                                          "centre_of_pressure_min_margin_m": 0.012}})
        };
        let runs = [run(0, Some(3.0), "tripod-like"), run(1, Some(4.0), "tripod-like"), run(2, None, "irregular")];
        let figures = &aggregate(&["flat".to_string()], &[BodyVelocity::forward(0.1).to_string()], &runs)[0];
        assert_eq!(figures["runs"], 3);
        assert!((figures["converged_fraction"].as_f64().unwrap() - 2.0 / 3.0).abs() < 1e-12);
        assert_eq!(figures["convergence_s"]["max"], 4.0);
        assert_eq!(figures["patterns"]["tripod-like"], 2);
        assert_eq!(figures["stability_measured"]["fewer_than_three_feet_ticks"], 3);
    }
}

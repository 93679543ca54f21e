//! A long multi-process walk with a kill every few seconds, rotating over the seven agents
//! (six legs and the body): what stays flat and what leaks. Every `sample_every` simulated
//! seconds it samples each process of the run (the supervisor, physics and the agents' live
//! incarnations) from `/proc`: resident memory and open file descriptors. Afterwards: what
//! the run left behind, each fault's reconvergence, body contacts and falls.
//!
//! Memory growth is the slope of a least-squares line through a process's samples after the
//! first minute (start-up and the first allocations are over by then), per simulated hour.
//! An agent's incarnations live 28 s at a kill every 4 s, too short for a slope: for them
//! the largest resident memory of any incarnation stands instead.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

use schemas::{AgentId, Clock, LegId};
use serde::Serialize;

use crate::analyse::metrics::Metrics;
use crate::analyse::restarts::restart_entries;
use crate::bench::BenchError;
use crate::observe::record::{Recorder, RecordingOutcome};
use crate::run::faults::{Fault, FaultKind, FaultSchedule};
use crate::run::identity::RunIdentity;
use crate::run::multi_process;
use crate::run::setup::RunSetup;
use crate::run::stop::StopRequest;

/// Samples before this much simulated time are start-up (s).
const SETTLED_AFTER_S: f64 = 60.0;

/// What to soak.
#[derive(Debug, Clone)]
pub struct SoakOptions {
    /// A kill every this many simulated seconds (s).
    pub every_s: f64,
    /// Sample the processes every this many simulated seconds (s).
    pub sample_every_s: f64,
    pub clock: Clock,
}

/// One process at one sample.
#[derive(Debug, Clone, Serialize)]
pub struct ProcessSample {
    pub pid: u32,
    pub rss_kb: u64,
    pub fds: u64,
}

/// Every process of the run at one simulated time.
#[derive(Debug, Clone, Serialize)]
pub struct Sample {
    pub sim_time_s: f64,
    /// By process: `supervisor`, `physics`, `body`, `L1` ... `R3`.
    pub processes: BTreeMap<String, ProcessSample>,
}

/// One process's figures over the run.
#[derive(Debug, Clone, Serialize)]
pub struct ProcessFigures {
    pub incarnations: usize,
    /// Growth of the longest-lived incarnation after the first minute (MB per simulated hour);
    /// `null` for one that lived less than ten minutes after it.
    pub rss_growth_mb_per_hour: Option<f64>,
    pub rss_first_mb: f64,
    pub rss_last_mb: f64,
    pub rss_max_mb: f64,
    pub fds_min: u64,
    pub fds_max: u64,
}

/// What the run left behind.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Leftovers {
    /// Processes of the run still alive.
    pub processes: Vec<u32>,
    /// Its entries in `/dev/shm`.
    pub shared_memory: Vec<String>,
    /// Its files under `/tmp/iceoryx2` and its run directory.
    pub files: Vec<String>,
}

impl Leftovers {
    pub fn is_empty(&self) -> bool {
        self.processes.is_empty() && self.shared_memory.is_empty() && self.files.is_empty()
    }
}

#[derive(Debug, Clone, Serialize)]
pub struct FaultFigures {
    pub injected: usize,
    /// Of those, the gait was steady again before the next fault (or the end).
    pub reconverged: usize,
    /// Reconvergence in steady step periods over the faults that reconverged.
    pub cycles_p50: Option<f64>,
    pub cycles_p95: Option<f64>,
    pub cycles_max: Option<f64>,
    /// Each fault: `kill L1 at 4.000 s` and its reconvergence (cycles, `null`: not before
    /// the next).
    pub each: Vec<(String, Option<f64>)>,
}

#[derive(Debug, Clone, Serialize)]
pub struct Soak {
    pub sim_time_s: f64,
    pub wall_time_s: f64,
    pub clock: String,
    pub kill_every_s: f64,
    pub stopped_by: String,
    pub processes: BTreeMap<String, ProcessFigures>,
    pub leftovers: Leftovers,
    pub faults: FaultFigures,
    pub body_ground_contact: bool,
    pub fell_at_s: Option<f64>,
    pub distance_m: f64,
    pub deadline_misses: u64,
    pub leg_deadline_miss_causes: physics_agent::miss_causes::MissCounts,
    pub messages_dropped: u64,
    /// The recording (with `--record`): its size and whether it was finished.
    pub recording_mb: Option<f64>,
    pub recording_finished: Option<bool>,
    pub samples: Vec<Sample>,
}

/// The kills: one every `every_s`, in turn L1, L2, L3, R1, R2, R3, body, ..., none in the
/// last `every_s` of the run.
pub fn kill_rotation(duration: f64, every_s: f64) -> Vec<Fault> {
    let agents: Vec<AgentId> = LegId::ALL.into_iter().map(AgentId::Leg).chain([AgentId::Body]).collect();
    (1..)
        .map(|k| k as f64 * every_s)
        .take_while(|&at| at < duration - every_s)
        .zip(agents.iter().copied().cycle())
        .map(|(at, target)| Fault { kind: FaultKind::Kill, target, at })
        .collect()
}

/// Soak `setup` for `ticks` with `options`; `record` writes the run to that file too;
/// `progress` hears how far it is.
pub fn measure(
    setup: &RunSetup,
    ticks: u64,
    options: &SoakOptions,
    record: Option<&Path>,
    stop: &StopRequest,
    mut progress: impl FnMut(&str),
) -> Result<Soak, BenchError> {
    let period = setup.robot.physics.control_period;
    let duration = ticks as f64 * period;
    let faults = FaultSchedule::new(kill_rotation(duration, options.every_s), duration, period, &setup.robot.supervision)?;
    let setup = RunSetup { faults, ..setup.clone() };
    let identity = RunIdentity {
        mode: "multi-process".into(),
        clock: options.clock.as_str().into(),
        ..RunIdentity::in_process("free".into(), "random", setup.seed, 0.1, &setup.robot, &setup.terrain)
    };
    let mut recorder = match record {
        Some(path) => Some(Recorder::create(path, &setup.robot, &setup.terrain, &identity)?),
        None => None,
    };
    let mut metrics = Metrics::new(&setup.robot, &setup.terrain);
    let sample_every = ((options.sample_every_s / period).round() as u64).max(1);
    let progress_every = (60.0 / period).round() as u64;
    let mut samples = Vec::new();
    let mut seen = BTreeSet::new();
    let started = std::time::Instant::now();
    let facts = multi_process::run(&setup, options.clock, ticks, stop, |tick| {
        metrics.record(tick);
        if let Some(recorder) = recorder.as_mut() {
            recorder.record(tick);
        }
        if tick.tick.is_multiple_of(sample_every) {
            let sample = sample_processes(tick.tick as f64 * period);
            seen.extend(sample.processes.values().map(|p| p.pid));
            samples.push(sample);
        }
        if tick.tick > 0 && tick.tick.is_multiple_of(progress_every) {
            let supervisor = samples.last().and_then(|s: &Sample| s.processes.get("supervisor")).map_or(0, |p| p.rss_kb);
            progress(&format!(
                "{:.0} of {duration:.0} s simulated in {:.0} s wall, supervisor {:.1} MB",
                tick.tick as f64 * period,
                started.elapsed().as_secs_f64(),
                supervisor as f64 / 1024.0
            ));
        }
    })?;
    let wall_time_s = started.elapsed().as_secs_f64();
    let recording = recorder.map(Recorder::finish);
    seen.extend(facts.pids.values().copied());
    seen.remove(&std::process::id());
    std::thread::sleep(std::time::Duration::from_millis(200));
    let entries = restart_entries(&facts.faults, metrics.gait(), metrics.sim_time(), period);
    let each: Vec<(String, Option<f64>)> = entries
        .iter()
        .map(|e| (format!("{} {} at {:.3} s", e.fault, e.leg, e.at_s.unwrap_or(f64::NAN)), e.healing.reconverged_after_cycles))
        .collect();
    let mut cycles: Vec<f64> = each.iter().filter_map(|(_, c)| *c).collect();
    cycles.sort_by(f64::total_cmp);
    let quantile = |q: f64| (!cycles.is_empty()).then(|| cycles[((cycles.len() - 1) as f64 * q).round() as usize]);
    Ok(Soak {
        sim_time_s: metrics.sim_time(),
        wall_time_s,
        clock: options.clock.as_str().into(),
        kill_every_s: options.every_s,
        stopped_by: facts.stopped_by.as_str(),
        processes: process_figures(&samples),
        leftovers: leftovers(&seen),
        faults: FaultFigures {
            injected: entries.len(),
            reconverged: cycles.len(),
            cycles_p50: quantile(0.5),
            cycles_p95: quantile(0.95),
            cycles_max: cycles.last().copied(),
            each,
        },
        body_ground_contact: metrics.body_ground_contact(),
        fell_at_s: metrics.fall().map(|f| f.at),
        distance_m: metrics.distance(),
        deadline_misses: facts.deadline_misses,
        leg_deadline_miss_causes: facts.leg_miss_causes,
        messages_dropped: facts.dropped,
        recording_mb: record.and_then(|p| std::fs::metadata(p).ok()).map(|m| m.len() as f64 / 1e6),
        recording_finished: recording.map(|r| matches!(r, RecordingOutcome::Finished(_))),
        samples,
    })
}

/// The supervisor and its children now (the agents are spawned by its main thread).
fn sample_processes(sim_time_s: f64) -> Sample {
    let me = std::process::id();
    let children = std::fs::read_to_string(format!("/proc/{me}/task/{me}/children")).unwrap_or_default();
    let mut processes = BTreeMap::new();
    for pid in std::iter::once(me).chain(children.split_whitespace().filter_map(|p| p.parse().ok())) {
        let cmdline = std::fs::read_to_string(format!("/proc/{pid}/cmdline")).unwrap_or_default().replace('\0', " ");
        let Some(name) = process_name(pid == me, &cmdline) else { continue };
        let rss_kb = std::fs::read_to_string(format!("/proc/{pid}/status"))
            .unwrap_or_default()
            .lines()
            .find_map(|l| l.strip_prefix("VmRSS:").and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok()))
            .unwrap_or(0);
        let fds = std::fs::read_dir(format!("/proc/{pid}/fd")).map_or(0, |d| d.count() as u64);
        processes.insert(name, ProcessSample { pid, rss_kb, fds });
    }
    Sample { sim_time_s, processes }
}

/// `supervisor`, `physics`, `body` or the leg's name, from a process's command line.
fn process_name(is_supervisor: bool, cmdline: &str) -> Option<String> {
    if is_supervisor {
        return Some("supervisor".into());
    }
    let mut words = cmdline.split_whitespace();
    let program = words.next()?.rsplit('/').next()?;
    match program {
        "physics-agent" => Some("physics".into()),
        "body-agent" => Some("body".into()),
        "leg-agent" => cmdline.split_whitespace().skip_while(|w| *w != "--leg").nth(1).map(String::from),
        _ => None,
    }
}

fn process_figures(samples: &[Sample]) -> BTreeMap<String, ProcessFigures> {
    let mut by_name: BTreeMap<&str, BTreeMap<u32, Vec<(f64, &ProcessSample)>>> = BTreeMap::new();
    for sample in samples {
        for (name, process) in &sample.processes {
            by_name.entry(name).or_default().entry(process.pid).or_default().push((sample.sim_time_s, process));
        }
    }
    by_name
        .into_iter()
        .map(|(name, incarnations)| {
            let all: Vec<&ProcessSample> = incarnations.values().flatten().map(|(_, p)| *p).collect();
            let longest = incarnations.values().max_by_key(|s| s.len()).expect("a process has samples");
            let settled: Vec<(f64, f64)> =
                longest.iter().filter(|(t, _)| *t >= SETTLED_AFTER_S).map(|(t, p)| (*t, p.rss_kb as f64 / 1024.0)).collect();
            let lived = settled.last().zip(settled.first()).map_or(0.0, |(last, first)| last.0 - first.0);
            let mb = |kb: u64| kb as f64 / 1024.0;
            let figures = ProcessFigures {
                incarnations: incarnations.len(),
                rss_growth_mb_per_hour: (lived >= 600.0).then(|| slope(&settled) * 3600.0),
                rss_first_mb: settled.first().map_or(mb(longest[0].1.rss_kb), |s| s.1),
                rss_last_mb: mb(longest.last().expect("samples").1.rss_kb),
                rss_max_mb: mb(all.iter().map(|p| p.rss_kb).max().unwrap_or(0)),
                fds_min: all.iter().map(|p| p.fds).min().unwrap_or(0),
                fds_max: all.iter().map(|p| p.fds).max().unwrap_or(0),
            };
            (name.to_string(), figures)
        })
        .collect()
}

/// The least-squares slope of y over x.
fn slope(points: &[(f64, f64)]) -> f64 {
    let n = points.len() as f64;
    let (mx, my) = (points.iter().map(|p| p.0).sum::<f64>() / n, points.iter().map(|p| p.1).sum::<f64>() / n);
    let sxy: f64 = points.iter().map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = points.iter().map(|(x, _)| (x - mx).powi(2)).sum();
    if sxx > 0.0 { sxy / sxx } else { 0.0 }
}

/// What of this supervisor's run is still there: its processes, its shared memory (named
/// after its namespace, `r<pid>-...`) and files.
fn leftovers(pids: &BTreeSet<u32>) -> Leftovers {
    let tag = format!("r{}-", std::process::id());
    let alive = |pid: &u32| runtime::cpu::state(*pid).is_some_and(|state| state != 'Z');
    let names_in = |dir: &str| -> Vec<String> {
        let mut found = Vec::new();
        let mut pending = vec![std::path::PathBuf::from(dir)];
        while let Some(dir) = pending.pop() {
            for entry in std::fs::read_dir(&dir).into_iter().flatten().flatten() {
                let path = entry.path();
                if path.is_dir() {
                    pending.push(path.clone());
                }
                if entry.file_name().to_string_lossy().contains(&tag) {
                    found.push(path.display().to_string());
                }
            }
        }
        found
    };
    let mut files = names_in("/tmp/iceoryx2");
    files.extend(
        std::fs::read_dir("/tmp")
            .into_iter()
            .flatten()
            .flatten()
            .filter(|e| e.file_name().to_string_lossy().starts_with("hexapod-run-") && e.file_name().to_string_lossy().contains(&tag))
            .map(|e| e.path().display().to_string()),
    );
    Leftovers { processes: pids.iter().copied().filter(alive).collect(), shared_memory: names_in("/dev/shm"), files }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_kills_rotate_over_all_seven_agents_and_stop_before_the_end() {
        let kills = kill_rotation(40.0, 4.0);
        assert_eq!(kills.len(), 8);
        let targets: Vec<String> = kills.iter().map(|k| k.target.to_string()).collect();
        assert_eq!(targets, ["L1", "L2", "L3", "R1", "R2", "R3", "body", "L1"]);
        assert_eq!(kills[7].at, 32.0);
    }

    #[test]
    fn processes_are_named_by_their_agent() {
        assert_eq!(process_name(false, "/x/target/release/leg-agent --leg R2 --namespace r1-2 "), Some("R2".into()));
        assert_eq!(process_name(false, "/x/physics-agent --namespace r1 "), Some("physics".into()));
        assert_eq!(process_name(false, "/bin/sleep 1"), None);
        assert!((slope(&[(0.0, 1.0), (1.0, 3.0), (2.0, 5.0)]) - 2.0).abs() < 1e-12);
    }
}

//! `hexapod report`: figures, a summary and a page from any recording of ours.
//!
//! - [`recording`]: the file read back, as a stream, into the messages of each tick;
//! - [`series`]: the time series the figures draw (every tick up to 300 s, then every
//!   other one, halving again as the run goes on);
//! - [`figures`]: one function per PNG;
//! - [`windows`]: the stretches of a long run its gait diagram shows at full resolution;
//! - [`page`]: the page, `index.html`.
//!
//! The summary is recomputed by the same [`Metrics`] a run uses, fed the recorded ticks as
//! they are read, so on every field both have it equals the run's own summary. Nothing holds
//! every tick: an hour's recording is reported in bounded memory.

pub mod figures;
pub mod page;
pub mod recording;
pub mod series;
pub mod windows;

use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::analyse::metrics::Metrics;
use crate::analyse::restarts::Healing;
use crate::analyse::summary::Measured;
use crate::observe::channels::topic_leg;
use crate::plot::PlotError;
use crate::run::identity::RunIdentity;
use page::Figure;
use physics_agent::Terrain;
use recording::Recording;
use schemas::LegId;
use series::{Series, SeriesBuilder};
use windows::{FaultMoment, gait_windows, window_width};

/// Why a report could not be written.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error("cannot create {path}: {source}")]
    Create { path: PathBuf, source: std::io::Error },
    #[error("cannot write {path}: {source}")]
    Write { path: PathBuf, source: std::io::Error },
    /// The recording names a ground this build does not know (bad input).
    #[error("{recording}: the recorded terrain {terrain:?}: {why}")]
    Terrain { recording: PathBuf, terrain: String, why: String },
    #[error("cannot draw {path}: {source}")]
    Draw { path: PathBuf, source: PlotError },
    #[error(transparent)]
    Recording(#[from] recording::RecordingError),
}

impl ReportError {
    pub fn is_bad_input(&self) -> bool {
        match self {
            // The recording named by the user cannot be read: bad input.
            ReportError::Terrain { .. } | ReportError::Recording(_) => true,
            _ => false,
        }
    }
}

/// The run's summary as far as a recording can tell it.
#[derive(Debug, Clone, Serialize)]
pub struct RecordingSummary {
    pub recording: String,
    #[serde(flatten)]
    pub run: Option<RunIdentity>,
    #[serde(flatten)]
    pub measured: Measured,
    pub messages: RecordedMessages,
    /// Ticks whose messages were incomplete (left out), and why reading stopped early.
    pub incomplete_ticks: u64,
    pub cut_short: Option<String>,
    /// Every time an agent was down, by the recorded health, and how the gait healed.
    pub faults: Vec<HealedFault>,
}

/// One down window of an agent and when the legs stepped steadily again after it came back
/// (as the run's summary measures it, from the health messages instead of the fault log).
#[derive(Debug, Clone, Serialize)]
pub struct HealedFault {
    pub agent: String,
    pub down_from_s: f64,
    pub back_at_s: f64,
    #[serde(flatten)]
    pub healing: Healing,
}

impl HealedFault {
    /// One line for the page.
    fn describe(&self) -> String {
        let s = |v: Option<f64>| v.map_or("not before the next fault or the end".to_string(), |v| format!("{v:.2} s"));
        let legs: Vec<String> = self.healing.legs_steady_again_s.iter().map(|(leg, t)| format!("{leg} {}", s(*t))).collect();
        format!(
            "{} down from {:.3} s to {:.3} s; the gait was steady again after {}{} (each leg: {})",
            self.agent,
            self.down_from_s,
            self.back_at_s,
            s(self.healing.reconverged_after_s),
            self.healing.reconverged_after_cycles.map_or(String::new(), |c| format!(" = {c:.2} cycles")),
            legs.join(", ")
        )
    }
}

/// How the gait healed from each down window of `series`.
fn healed_faults(series: &Series, metrics: &Metrics) -> Vec<HealedFault> {
    let windows = series.down_windows();
    windows
        .iter()
        .map(|(agent, (from, back))| {
            let until = windows.iter().map(|(_, w)| w.0).find(|&next| next > *back).unwrap_or(series.duration());
            HealedFault {
                agent: agent.clone(),
                down_from_s: *from,
                back_at_s: *back,
                healing: Healing::after(metrics.gait(), *back, until),
            }
        })
        .collect()
}

#[derive(Debug, Clone, Serialize)]
pub struct RecordedMessages {
    pub total: u64,
}

/// What a report wrote.
#[derive(Debug, Clone)]
pub struct Report {
    pub figures: Vec<PathBuf>,
    /// Figures not drawn, with the reason.
    pub skipped: Vec<(String, String)>,
    pub summary: PathBuf,
    pub page: PathBuf,
    pub ticks: u64,
}

/// The ground a recording's run walked on (flat for recordings from before terrain).
fn terrain_of(run: &Option<RunIdentity>, input: &Path) -> Result<Terrain, ReportError> {
    match run {
        Some(run) => run.terrain.parse::<Terrain>().map_err(|why| ReportError::Terrain {
            recording: input.to_path_buf(),
            terrain: run.terrain.clone(),
            why: why.to_string(),
        }),
        None => Ok(Terrain::flat()),
    }
}

/// Read the recording `input` as a stream and write its report into `out` (created if
/// missing); `progress(bytes_read, bytes_in_file)` hears the reading. The summary's figures
/// are running figures and the series are bounded ([`series::MAX_POINTS`]), so memory does
/// not grow with the recording's length.
pub fn write_report(input: &Path, out: &Path, progress: &dyn Fn(u64, u64)) -> Result<(Recording, Report), ReportError> {
    std::fs::create_dir_all(out).map_err(|source| ReportError::Create { path: out.to_path_buf(), source })?;
    let mut built: Option<Result<(Metrics, SeriesBuilder), ReportError>> = None;
    let recording = Recording::read(input, progress, &mut |run, robot, tick| {
        let state = built.get_or_insert_with(|| {
            terrain_of(run, input).map(|terrain| (Metrics::new(robot, &terrain), SeriesBuilder::new(robot, &terrain)))
        });
        if let Ok((metrics, series)) = state {
            metrics.record(tick);
            series.push(tick);
        }
    })?;
    let (metrics, series) = built.expect("a recording without a complete tick is an error")?;
    let series = series.finish();
    let summary = RecordingSummary {
        recording: input.display().to_string(),
        run: recording.run.clone(),
        measured: Measured::new(&metrics),
        messages: RecordedMessages { total: metrics.messages },
        incomplete_ticks: recording.incomplete_ticks,
        cut_short: recording.cut_short.clone(),
        faults: healed_faults(&series, &metrics),
    };
    // Where each leg was steady again after each fault, for the gait diagram.
    let steady_again: Vec<(LegId, f64)> = summary
        .faults
        .iter()
        .flat_map(|f| LegId::ALL.into_iter().filter_map(move |leg| f.healing.leg_steady_again(leg).map(|t| (leg, f.back_at_s + t))))
        .collect();
    let summary_json = serde_json::to_value(&summary).expect("a summary always serialises");
    let summary_path = out.join("summary.json");
    write(&summary_path, &(serde_json::to_string_pretty(&summary_json).expect("a summary always serialises") + "\n"))?;

    let title = title(&summary);
    let m = &summary.measured;
    let convergence = m.convergence_time_s;
    let marks = figures::GaitMarks { convergence, steady_again: &steady_again, fell_at: m.fell_at_s };
    let has_states = LegId::ALL.iter().any(|&leg| recording.has(&topic_leg(leg, "state")));
    // A figure is drawn, or skipped for the reason given.
    let no_states = Some("the recording has no leg state topics (/leg/*/state)".to_string());
    let mut figures = Vec::new();
    let mut skipped = Vec::new();
    let mut draw = |file: &str, title: &str, caption: String, skip: Option<String>, plot: &dyn Fn(&Path) -> crate::plot::PlotResult| {
        match skip {
            None => {
                let path = out.join(file);
                plot(&path).map_err(|source| ReportError::Draw { path, source })?;
                figures.push(Figure { file: file.into(), title: title.into(), caption });
            }
            Some(why) => skipped.push((file.to_string(), why)),
        }
        Ok::<(), ReportError>(())
    };
    let states = if has_states { None } else { no_states.clone() };
    let opt = |v: Option<f64>, digits: usize| v.map_or("n/a".to_string(), |v| format!("{v:.digits$}"));
    let faults = if series.any_fault() {
        format!(
            " Red: agents down ({} leg windows, {} body windows); green crosses: where each leg stepped steadily again after a fault.",
            series.leg_down.iter().map(Vec::len).sum::<usize>(),
            series.body_down.len()
        )
    } else if series.has_health {
        " No agent was down.".to_string()
    } else {
        " (No health messages: faults cannot be marked.)".to_string()
    };
    draw(
        "gait_diagram.png",
        "Gait diagram",
        format!(
            "Stance (dark) and swing (blank) of every leg; {} with duty factor {}, converged at {} s.{faults}{}",
            m.gait_pattern,
            opt(m.duty_factor, 3),
            opt(convergence, 2),
            m.fell_at_s.map_or(String::new(), |t| format!(" The robot FELL at {t:.2} s (black line)."))
        ),
        states.clone(),
        &|p| figures::gait_diagram(p, &series, marks, &title),
    )?;
    let moments: Vec<FaultMoment> =
        summary.faults.iter().map(|f| FaultMoment { down_at: f.down_from_s, healed_after: f.healing.reconverged_after_s }).collect();
    let width = window_width(metrics.gait().median_period());
    let windows = gait_windows(series.duration(), width, &moments, m.fell_at_s);
    let too_short = format!("the run ({:.0} s) is short enough for the gait diagram to show every step", series.duration());
    draw(
        "gait_windows.png",
        "Gait diagram, windows at full resolution",
        format!(
            "The gait diagram tick by tick in windows of {:.1} s (8 median step cycles, within 6-40 s): {}.",
            width,
            windows.iter().map(|w| format!("{} ({:.1}-{:.1} s)", w.name, w.from, w.to)).collect::<Vec<_>>().join(", ")
        ),
        states.clone().or(windows.is_empty().then_some(too_short)),
        &|p| figures::gait_windows(p, &series, &windows, marks, &title),
    )?;
    draw(
        "joints.png",
        "Joint angles and velocities (paper Figs 15-17)",
        format!(
            "Front, middle and rear leg of the left side, from the joint sensors; max joint speed {:.2} rad/s and acceleration {:.0} rad/s^2 after 3 s.",
            m.max_joint_speed_radps, m.max_joint_acceleration_radps2
        ),
        None,
        &|p| figures::joints(p, &series, &title),
    )?;
    draw(
        "body_motion.png",
        "Body velocity against the command (paper Fig 18), and height",
        format!(
            "Mean speed {} m/s after 3 s (commanded {}), speed CV {} after convergence; min height {:.3} m{}.",
            opt(m.mean_speed_mps, 4),
            summary.run.as_ref().map_or("n/a".into(), |r| format!("{:.3} m/s", r.commanded_speed_mps)),
            opt(m.speed_cv, 3),
            m.min_body_height_m,
            if m.body_ground_contact { ", THE BODY TOUCHED THE GROUND" } else { ", the body never touched the ground" }
        ),
        None,
        &|p| figures::body_motion(p, &series, recording.robot.standing_body_height(), &title),
    )?;
    draw(
        "stability.png",
        "Static stability over time",
        format!(
            "Planned (stance legs by phase): min {} m, {} ticks with fewer than 3 legs in stance. Measured (loaded feet): min {} m, {} ticks with fewer than 3 loaded feet; centre of pressure min {} m.",
            opt(m.stability_planned.min_margin_m, 3),
            m.stability_planned.fewer_than_three_feet_ticks,
            opt(m.stability_measured.support.min_margin_m, 3),
            m.stability_measured.support.fewer_than_three_feet_ticks,
            opt(m.stability_measured.centre_of_pressure_min_margin_m, 3),
        ),
        states.clone(),
        &|p| figures::stability(p, &series, &title),
    )?;
    let phases: Vec<(LegId, Vec<(f64, f64)>)> = LegId::ALL.into_iter().map(|leg| (leg, metrics.gait().relative_phases(leg))).collect();
    draw(
        "relative_phases.png",
        "Relative leg phases",
        format!(
            "Each lift-off as a phase of L1's step cycle: scattered after the start, locked once converged ({} s: every leg within 0.05 cycle of its steady phase, periods within 5 %).{}",
            opt(convergence, 2),
            if series.any_fault() { " Red: agents down." } else { "" }
        ),
        states.clone(),
        &|p| figures::relative_phases(p, &phases, series.duration(), convergence, &series.down_windows(), &title),
    )?;
    draw(
        "foot_trajectories.png",
        "Foot paths in the body frame",
        format!(
            "Side view of every foot where the joint sensors put it, coloured by phase, over the planned rectangle; nominal stride {:.3} m, lift {:.3} m.",
            recording.robot.gait.stride, recording.robot.gait.lift
        ),
        states,
        &|p| figures::foot_trajectories(p, &series, &recording.robot, &title),
    )?;

    let page_path = out.join("index.html");
    let heading =
        format!("Hexapod run report: {}", input.file_name().map_or(input.display().to_string(), |f| f.to_string_lossy().into_owned()));
    let faults: Vec<String> = summary.faults.iter().map(HealedFault::describe).collect();
    write(&page_path, &page::index_html(&heading, &figures, &skipped, &faults, &summary_json))?;
    let report = Report {
        figures: figures.iter().map(|f| out.join(&f.file)).collect(),
        skipped,
        summary: summary_path,
        page: page_path,
        ticks: recording.ticks,
    };
    Ok((recording, report))
}

/// What every figure's title names: the run.
fn title(summary: &RecordingSummary) -> String {
    match &summary.run {
        Some(run) => format!(
            "{} gait, init {}, seed {}, {:.2} m/s, {} ({} clock)",
            run.gait, run.init, run.seed, run.commanded_speed_mps, run.mode, run.clock
        ),
        None => "run of unknown setup".to_string(),
    }
}

fn write(path: &Path, text: &str) -> Result<(), ReportError> {
    std::fs::write(path, text).map_err(|source| ReportError::Write { path: path.to_path_buf(), source })
}

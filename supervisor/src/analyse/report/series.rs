//! The time series the report's figures draw, taken tick by tick from a recording.

use leg_agent::kinematics::LegKinematics;
use schemas::{AgentStatus, LegId, LegPhase};

use crate::analyse::metrics::{TickStability, forward_speed};
use crate::tick::TickMessages;
use physics_agent::Terrain;
use schemas::RobotDescription;

/// When an agent was down (s): from the first tick it missed to the first tick it took part again.
pub type DownWindow = (f64, f64);

/// The most ticks a series holds: beyond, it keeps every other one and halves again as the
/// run goes on (a 300 s run is drawn tick by tick; an hour's every 16th tick, 80 ms apart).
/// The down windows and the phase runs are kept at every tick.
pub const MAX_POINTS: usize = 60_000;

/// A stretch of ticks over which a leg published one phase (s, end exclusive): kept exactly
/// for the whole run, so the gait diagram's windows show every step of an hour's run. A walking
/// leg changes phase about four times a cycle: some 90,000 runs an hour over six legs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhaseRun {
    pub from: f64,
    pub to: f64,
    pub phase: LegPhase,
}

#[derive(Debug, Clone, Default)]
pub struct Series {
    pub time: Vec<f64>,
    /// Per leg and sample: the phase its controller published (`Unknown` while it was down).
    pub phase: [Vec<LegPhase>; 6],
    /// Per leg, at every tick: the runs of equal phase, in time order.
    pub phase_runs: [Vec<PhaseRun>; 6],
    /// Per leg and tick, from the leg's sensors: joint angles (rad) and velocities (rad/s).
    pub joint_angle: [Vec<[f64; 3]>; 6],
    pub joint_velocity: [Vec<[f64; 3]>; 6],
    /// Per leg and tick: the foot where the sensed joint angles put it (body frame, m).
    pub foot: [Vec<[f64; 3]>; 6],
    /// Body velocity along its heading (m/s) and the body agent's command (none while it was down).
    pub forward_speed: Vec<f64>,
    pub commanded_speed: Vec<Option<f64>>,
    /// Height of the body origin above the ground below it (m).
    pub height: Vec<f64>,
    pub stability: Vec<TickStability>,
    /// Down windows per leg, and of the body agent (from the supervisor's health messages).
    pub leg_down: [Vec<DownWindow>; 6],
    pub body_down: Vec<DownWindow>,
    /// Whether the recording had health messages (faults can only be marked with them).
    pub has_health: bool,
    /// Every how many ticks a sample is kept (a power of two, see [`MAX_POINTS`]).
    pub stride: u64,
}

/// Takes a recording's ticks one at a time into a [`Series`].
#[derive(Debug, Clone)]
pub struct SeriesBuilder {
    series: Series,
    kinematics: [LegKinematics; 6],
    terrain: Terrain,
    period: f64,
    leg_down_since: [Option<f64>; 6],
    body_down_since: Option<f64>,
    last_time: f64,
}

impl SeriesBuilder {
    pub fn new(robot: &RobotDescription, terrain: &Terrain) -> SeriesBuilder {
        SeriesBuilder {
            series: Series { stride: 1, ..Series::default() },
            kinematics: LegKinematics::all(robot),
            terrain: terrain.clone(),
            period: robot.physics.control_period,
            leg_down_since: [None; 6],
            body_down_since: None,
            last_time: 0.0,
        }
    }

    pub fn push(&mut self, m: &TickMessages) {
        let time = m.tick as f64 * self.period;
        self.last_time = time;
        let series = &mut self.series;
        if let Some(health) = &m.health {
            series.has_health = true;
            for ((status, since), windows) in health.status.iter().zip(&mut self.leg_down_since).zip(&mut series.leg_down) {
                track_down(since, windows, AgentStatus::from(*status) == AgentStatus::Alive, time);
            }
            let alive = AgentStatus::from(health.body_status) == AgentStatus::Alive;
            track_down(&mut self.body_down_since, &mut series.body_down, alive, time);
        }
        for (runs, state) in series.phase_runs.iter_mut().zip(&m.leg_states) {
            extend_runs(runs, state.map_or(LegPhase::Unknown, |s| s.phase()), time, self.period);
        }
        if !m.tick.is_multiple_of(series.stride) {
            return;
        }
        series.time.push(time);
        for leg in LegId::ALL {
            let i = leg.index();
            series.phase[i].push(m.leg_states[i].map_or(LegPhase::Unknown, |s| s.phase()));
            series.joint_angle[i].push(m.sensors[i].joint_angle);
            series.joint_velocity[i].push(m.sensors[i].joint_velocity);
            series.foot[i].push(self.kinematics[i].forward(&m.sensors[i].joint_angle).into());
        }
        series.forward_speed.push(forward_speed(&m.body_state));
        series.commanded_speed.push(m.body_command.map(|c| c.forward_velocity));
        let [x, y, z] = m.body_state.position;
        series.height.push(z - self.terrain.height_at(x, y));
        series.stability.push(TickStability::of(m, &self.kinematics));
        if series.time.len() > MAX_POINTS {
            series.halve();
        }
    }

    /// The series, with the windows of agents still down at the end closed there.
    pub fn finish(mut self) -> Series {
        let end = self.last_time + self.period;
        for (since, windows) in self.leg_down_since.iter().zip(&mut self.series.leg_down) {
            windows.extend(since.map(|from| (from, end)));
        }
        self.series.body_down.extend(self.body_down_since.map(|from| (from, end)));
        self.series
    }
}

/// Every other element, from the first.
fn keep_every_other<T>(values: &mut Vec<T>) {
    let mut index = 0;
    values.retain(|_| {
        index += 1;
        index % 2 == 1
    });
}

impl Series {
    /// Keep every other sample (the stride doubles).
    fn halve(&mut self) {
        keep_every_other(&mut self.time);
        for leg in 0..6 {
            keep_every_other(&mut self.phase[leg]);
            keep_every_other(&mut self.joint_angle[leg]);
            keep_every_other(&mut self.joint_velocity[leg]);
            keep_every_other(&mut self.foot[leg]);
        }
        keep_every_other(&mut self.forward_speed);
        keep_every_other(&mut self.commanded_speed);
        keep_every_other(&mut self.height);
        keep_every_other(&mut self.stability);
        self.stride *= 2;
    }

    pub fn duration(&self) -> f64 {
        self.time.last().copied().unwrap_or(0.0)
    }

    /// The runs of `leg`'s phase that overlap `from..to` (s), cut to it.
    pub fn phase_runs_within(&self, leg: LegId, from: f64, to: f64) -> impl Iterator<Item = PhaseRun> + '_ {
        let runs = &self.phase_runs[leg.index()];
        let first = runs.partition_point(|run| run.to <= from);
        runs[first..].iter().take_while(move |run| run.from < to).map(move |run| PhaseRun {
            from: run.from.max(from),
            to: run.to.min(to),
            phase: run.phase,
        })
    }

    pub fn any_fault(&self) -> bool {
        !self.body_down.is_empty() || self.leg_down.iter().any(|w| !w.is_empty())
    }

    /// Every down window of every agent (`L1` ... `R3`, `body`), in time order.
    pub fn down_windows(&self) -> Vec<(String, DownWindow)> {
        let legs = LegId::ALL.into_iter().flat_map(|leg| self.leg_down[leg.index()].iter().map(move |&w| (leg.to_string(), w)));
        let mut windows: Vec<(String, DownWindow)> = legs.chain(self.body_down.iter().map(|&w| ("body".to_string(), w))).collect();
        windows.sort_by(|a, b| a.1.0.total_cmp(&b.1.0));
        windows
    }
}

/// One tick of `phase` at `time` (s) on a leg's runs: the last run grows, or a new one starts.
fn extend_runs(runs: &mut Vec<PhaseRun>, phase: LegPhase, time: f64, period: f64) {
    match runs.last_mut() {
        Some(run) if run.phase == phase => run.to = time + period,
        _ => runs.push(PhaseRun { from: time, to: time + period, phase }),
    }
}

fn track_down(since: &mut Option<f64>, windows: &mut Vec<DownWindow>, alive: bool, time: f64) {
    match (alive, *since) {
        (false, None) => *since = Some(time),
        (true, Some(from)) => {
            windows.push((from, time));
            *since = None;
        }
        _ => {}
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_long_series_keeps_every_other_tick_each_time_it_fills_and_says_its_stride() {
        let robot = RobotDescription::default_robot();
        let mut builder = SeriesBuilder::new(&robot, &Terrain::flat());
        let ticks = 3 * MAX_POINTS as u64;
        for t in 0..ticks {
            builder.push(&TickMessages::at_rest(t));
        }
        let series = builder.finish();
        assert_eq!(series.stride, 4);
        assert!(series.time.len() <= MAX_POINTS && series.time.len() > MAX_POINTS / 2, "{}", series.time.len());
        let period = robot.physics.control_period;
        assert!(series.time.iter().enumerate().all(|(i, &t)| t == (4 * i) as f64 * period), "evenly every 4th tick from the first");
        assert!(series.phase.iter().all(|p| p.len() == series.time.len()));
        assert_eq!(series.height.len(), series.time.len());
    }
}

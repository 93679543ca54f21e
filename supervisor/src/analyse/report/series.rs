//! The time series the report's figures draw, taken tick by tick from a recording.

use leg_agent::kinematics::LegKinematics;
use schemas::{AgentStatus, LegId, LegPhase};

use crate::analyse::metrics::{TickStability, forward_speed};
use crate::analyse::report::recording::Recording;
use physics_agent::Terrain;

/// When an agent was down (s): from the first tick it missed to the first tick it took part again.
pub type DownWindow = (f64, f64);

#[derive(Debug, Clone, Default)]
pub struct Series {
    pub time: Vec<f64>,
    /// Per leg and tick: the phase its controller published (`Unknown` while it was down).
    pub phase: [Vec<LegPhase>; 6],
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
}

impl Series {
    pub fn of(recording: &Recording, terrain: &Terrain) -> Series {
        let kinematics = LegKinematics::all(&recording.robot);
        let period = recording.control_period();
        let mut series = Series::default();
        let mut leg_down_since: [Option<f64>; 6] = [None; 6];
        let mut body_down_since = None;
        for tick in &recording.ticks {
            let m = tick;
            let time = m.tick as f64 * period;
            series.time.push(time);
            for leg in LegId::ALL {
                let i = leg.index();
                series.phase[i].push(m.leg_states[i].map_or(LegPhase::Unknown, |s| s.phase()));
                series.joint_angle[i].push(m.sensors[i].joint_angle);
                series.joint_velocity[i].push(m.sensors[i].joint_velocity);
                series.foot[i].push(kinematics[i].forward(&m.sensors[i].joint_angle).into());
            }
            series.forward_speed.push(forward_speed(&m.body_state));
            series.commanded_speed.push(m.body_command.map(|c| c.forward_velocity));
            let [x, y, z] = m.body_state.position;
            series.height.push(z - terrain.height_at(x, y));
            series.stability.push(TickStability::of(m, &kinematics));
            if let Some(health) = &m.health {
                series.has_health = true;
                for ((status, since), windows) in health.status.iter().zip(&mut leg_down_since).zip(&mut series.leg_down) {
                    track_down(since, windows, AgentStatus::from(*status) == AgentStatus::Alive, time);
                }
                let alive = AgentStatus::from(health.body_status) == AgentStatus::Alive;
                track_down(&mut body_down_since, &mut series.body_down, alive, time);
            }
        }
        let end = series.time.last().copied().unwrap_or(0.0) + period;
        for (since, windows) in leg_down_since.iter().zip(&mut series.leg_down) {
            windows.extend(since.map(|from| (from, end)));
        }
        series.body_down.extend(body_down_since.map(|from| (from, end)));
        series
    }

    pub fn duration(&self) -> f64 {
        self.time.last().copied().unwrap_or(0.0)
    }

    /// Runs of equal phase per leg: (start, end, phase), end exclusive.
    pub fn phase_runs(&self, leg: LegId) -> Vec<(f64, f64, LegPhase)> {
        let phases = &self.phase[leg.index()];
        let period = if self.time.len() > 1 { self.time[1] - self.time[0] } else { 0.0 };
        let mut runs: Vec<(f64, f64, LegPhase)> = Vec::new();
        for (&t, &phase) in self.time.iter().zip(phases) {
            match runs.last_mut() {
                Some(run) if run.2 == phase => run.1 = t + period,
                _ => runs.push((t, t + period, phase)),
            }
        }
        runs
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

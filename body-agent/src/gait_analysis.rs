//! What gait the legs are walking: step events, duty factor, convergence and pattern.
//!
//! Fed once per control tick with which legs swing. The **convergence metric**:
//!
//! - a *cycle* runs from one lift-off of L1 to the next;
//! - in a cycle, every other leg lifts off exactly once; its *relative phase* is the time of
//!   that lift-off after the cycle's start, as a fraction of the cycle;
//! - a cycle is *steady* when, compared with the previous cycle, every leg's step period
//!   (between its own consecutive lift-offs) changed by less than [`PERIOD_TOLERANCE`]
//!   (5 %) and every leg's relative phase by less than [`PHASE_TOLERANCE`] (0.05 cycle);
//! - the gait has *converged at t_c* when every complete cycle from the one starting at t_c
//!   to the end of the record is steady, and there are at least [`MIN_STEADY_CYCLES`] of them.
//!   `t_c` is the start of the first of those cycles (the earliest such time).

use schemas::LegId;

pub const PERIOD_TOLERANCE: f64 = 0.05;
pub const PHASE_TOLERANCE: f64 = 0.05;
pub const MIN_STEADY_CYCLES: usize = 3;

/// Accumulates per-tick swing flags.
#[derive(Debug, Clone, Default)]
pub struct GaitRecorder {
    was_swinging: [bool; 6],
    started: bool,
    lift_offs: [Vec<f64>; 6],
    touch_downs: [Vec<f64>; 6],
    /// (time, swinging flags) of every tick, for duty factor and overlap queries.
    ticks: Vec<(f64, [bool; 6])>,
}

impl GaitRecorder {
    pub fn new() -> GaitRecorder {
        GaitRecorder::default()
    }

    /// Record one tick: which legs are in a swing phase at `time` (s).
    pub fn record(&mut self, time: f64, swinging: [bool; 6]) {
        if self.started {
            for leg in 0..6 {
                match (self.was_swinging[leg], swinging[leg]) {
                    (false, true) => self.lift_offs[leg].push(time),
                    (true, false) => self.touch_downs[leg].push(time),
                    _ => {}
                }
            }
        }
        self.started = true;
        self.was_swinging = swinging;
        self.ticks.push((time, swinging));
    }

    pub fn lift_offs(&self, leg: LegId) -> &[f64] {
        &self.lift_offs[leg.index()]
    }

    pub fn touch_downs(&self, leg: LegId) -> &[f64] {
        &self.touch_downs[leg.index()]
    }

    /// Ticks on which two adjacent legs were both swinging.
    pub fn adjacent_overlap_ticks(&self) -> usize {
        self.ticks
            .iter()
            .filter(|(_, swinging)| {
                LegId::ALL.into_iter().any(|a| {
                    swinging[a.index()] && a.neighbours().into_iter().any(|b| swinging[b.index()])
                })
            })
            .count()
    }

    /// The largest number of legs swinging on one tick.
    pub fn max_swinging(&self) -> usize {
        self.ticks.iter().map(|(_, s)| s.iter().filter(|&&x| x).count()).max().unwrap_or(0)
    }

    /// Fraction of leg-ticks in stance from `since` (s) on; `None` without ticks.
    pub fn duty_factor(&self, since: f64) -> Option<f64> {
        let window: Vec<_> = self.ticks.iter().filter(|(t, _)| *t >= since).collect();
        if window.is_empty() {
            return None;
        }
        let stance: usize = window.iter().map(|(_, s)| s.iter().filter(|&&x| !x).count()).sum();
        Some(stance as f64 / (6 * window.len()) as f64)
    }

    /// Each L1 cycle's start, and per leg its lift-off phase in that cycle (None if the leg
    /// did not lift off exactly once in it).
    fn cycles(&self) -> Vec<(f64, f64, [Option<f64>; 6])> {
        let l1 = &self.lift_offs[LegId::L1.index()];
        l1.windows(2)
            .map(|w| {
                let (start, end) = (w[0], w[1]);
                let phases = std::array::from_fn(|leg| {
                    let inside: Vec<f64> =
                        self.lift_offs[leg].iter().copied().filter(|&t| t >= start && t < end).collect();
                    (inside.len() == 1).then(|| (inside[0] - start) / (end - start))
                });
                (start, end, phases)
            })
            .collect()
    }

    /// Whether leg `leg`'s step periods ending in [start, end) changed by less than the
    /// tolerance from the period before each.
    fn periods_steady(&self, leg: usize, start: f64, end: f64) -> bool {
        let lift_offs = &self.lift_offs[leg];
        (2..lift_offs.len()).filter(|&i| lift_offs[i] >= start && lift_offs[i] < end).all(|i| {
            let (previous, current) = (lift_offs[i - 1] - lift_offs[i - 2], lift_offs[i] - lift_offs[i - 1]);
            previous > 0.0 && (current / previous - 1.0).abs() < PERIOD_TOLERANCE
        })
    }

    /// When the gait converged (see the module docs); `None` if it did not.
    pub fn convergence_time(&self) -> Option<f64> {
        let cycles = self.cycles();
        let steady: Vec<bool> = (0..cycles.len())
            .map(|n| {
                if n == 0 {
                    return false;
                }
                let (start, end, phases) = cycles[n];
                let (_, _, previous) = cycles[n - 1];
                (0..6).all(|leg| {
                    let phase_steady = match (phases[leg], previous[leg]) {
                        (Some(now), Some(before)) => circular_distance(now, before) < PHASE_TOLERANCE,
                        _ => false,
                    };
                    phase_steady && self.periods_steady(leg, start, end)
                })
            })
            .collect();
        let tail = steady.iter().rev().take_while(|&&s| s).count();
        (tail >= MIN_STEADY_CYCLES).then(|| cycles[cycles.len() - tail].0)
    }

    /// Mean step period (s) of all legs from `since` on.
    pub fn mean_period(&self, since: f64) -> Option<f64> {
        let periods: Vec<f64> = self
            .lift_offs
            .iter()
            .flat_map(|t| t.windows(2).filter(|w| w[0] >= since).map(|w| w[1] - w[0]))
            .collect();
        (!periods.is_empty()).then(|| periods.iter().sum::<f64>() / periods.len() as f64)
    }

    /// Name the pattern: by the duty factor of the converged gait; "irregular" if it never
    /// converged.
    pub fn pattern(&self) -> GaitPattern {
        match self.convergence_time().and_then(|t| self.duty_factor(t)) {
            None => GaitPattern::Irregular,
            Some(beta) => GaitPattern::from_duty_factor(beta),
        }
    }
}

/// The periodic gait a converged free gait resembles.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GaitPattern {
    TripodLike,
    TetrapodLike,
    PentapodLike,
    Irregular,
}

impl GaitPattern {
    /// Nearest of beta = 1/2, 2/3, 5/6 (boundaries halfway between them).
    pub fn from_duty_factor(beta: f64) -> GaitPattern {
        if beta < (0.5 + 2.0 / 3.0) / 2.0 {
            GaitPattern::TripodLike
        } else if beta < (2.0 / 3.0 + 5.0 / 6.0) / 2.0 {
            GaitPattern::TetrapodLike
        } else {
            GaitPattern::PentapodLike
        }
    }

    pub fn as_str(self) -> &'static str {
        match self {
            GaitPattern::TripodLike => "tripod-like",
            GaitPattern::TetrapodLike => "tetrapod-like",
            GaitPattern::PentapodLike => "pentapod-like",
            GaitPattern::Irregular => "irregular",
        }
    }
}

/// Distance between two phases on the unit circle.
fn circular_distance(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(1.0);
    d.min(1.0 - d)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A synthetic periodic gait: leg `i` swings for `swing` s starting at `offset[i]` in each
    /// `period`.
    fn periodic(period: f64, swing: f64, offsets: [f64; 6], duration: f64) -> GaitRecorder {
        let mut recorder = GaitRecorder::new();
        let dt = 0.01;
        for k in 0..(duration / dt) as usize {
            let t = k as f64 * dt;
            let swinging = std::array::from_fn(|leg| (t - offsets[leg]).rem_euclid(period) < swing && t >= offsets[leg]);
            recorder.record(t, swinging);
        }
        recorder
    }

    #[test]
    fn a_periodic_tetrapod_converges_at_once() {
        let recorder = periodic(3.0, 0.98, [2.05, 1.05, 0.05, 1.05, 0.05, 2.05], 30.0);
        let t_c = recorder.convergence_time().unwrap();
        assert!(t_c < 6.0, "{t_c}");
        let beta = recorder.duty_factor(t_c).unwrap();
        assert!((beta - 2.0 / 3.0).abs() < 0.02, "{beta}");
        assert_eq!(recorder.pattern(), GaitPattern::TetrapodLike);
        assert_eq!(recorder.adjacent_overlap_ticks(), 0);
        assert!((recorder.mean_period(0.0).unwrap() - 3.0).abs() < 0.02);
    }

    #[test]
    fn a_drifting_gait_does_not_converge() {
        // R3's period differs from the others': its phase relative to L1 keeps drifting.
        let mut recorder = GaitRecorder::new();
        let dt = 0.01;
        for k in 0..3000 {
            let t = k as f64 * dt;
            let swinging = std::array::from_fn(|leg| {
                let period = if leg == LegId::R3.index() { 2.7 } else { 3.0 };
                (t + leg as f64 * 0.5).rem_euclid(period) < 1.0
            });
            recorder.record(t, swinging);
        }
        assert_eq!(recorder.convergence_time(), None);
        assert_eq!(recorder.pattern(), GaitPattern::Irregular);
    }

    #[test]
    fn circular_phase_distance_wraps() {
        assert!((circular_distance(0.98, 0.02) - 0.04).abs() < 1e-12);
        assert!((circular_distance(0.2, 0.5) - 0.3).abs() < 1e-12);
    }
}

//! What gait the legs are walking: step events, duty factor, convergence and pattern.
//!
//! Fed once per control tick with which legs swing. The **convergence metric**:
//!
//! - the *steady period* P* is the median step period (between a leg's consecutive
//!   lift-offs) over the last third of the record; a leg's *relative phase* at a lift-off is
//!   how far into L1's current cycle (from one L1 lift-off to the next) it falls, 0..1, and
//!   its *steady phase* is the circular mean of its relative phases over the last third;
//! - a leg has settled from its lift-off at t_i on if from there every one of its step
//!   periods is within [`PERIOD_TOLERANCE`] (5 %) of P* and every relative phase within
//!   [`PHASE_TOLERANCE`] (0.05 cycle) of its steady phase, a phase being judged only in a
//!   cycle of L1 that is itself a steady step (in a disturbed one the period alone judges);
//! - the gait has *converged at t_c* = the latest t_i over the six legs, provided at least
//!   [`MIN_STEADY_CYCLES`] steady periods follow t_c in the record. Otherwise it has not
//!   converged (too short a record, or still drifting).

use schemas::LegId;

pub const PERIOD_TOLERANCE: f64 = 0.05;
pub const PHASE_TOLERANCE: f64 = 0.05;
pub const MIN_STEADY_CYCLES: usize = 3;

/// Accumulates per-tick swing flags into step events and running counts: what it keeps grows
/// with the steps (each leg's lift-off and touch-down times, a [`Checkpoint`] per tick with a
/// lift-off and per second), not with the ticks, so an hour's walk is a few hundred kB.
#[derive(Debug, Clone, Default)]
pub struct GaitRecorder {
    was_swinging: [bool; 6],
    lift_offs: [Vec<f64>; 6],
    touch_downs: [Vec<f64>; 6],
    /// Time (s) of the first and the last tick recorded.
    span: Option<(f64, f64)>,
    /// Over the ticks so far.
    counts: Counts,
    adjacent_overlap_ticks: usize,
    max_swinging: usize,
    checkpoints: Vec<Checkpoint>,
}

/// Running counts of a record.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Counts {
    pub ticks: u64,
    /// Leg-ticks in stance.
    pub stance: u64,
}

/// Where a later part of the record may start: the counts before the first tick at or after
/// `time`. There is one at every tick on which a leg lifted off (the convergence time is one
/// of those) and at the first tick of every whole second (the warm-up ends at one), so the
/// figures "from t on" are exact at those times.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Checkpoint {
    pub time: f64,
    pub before: Counts,
}

impl GaitRecorder {
    pub fn new() -> GaitRecorder {
        GaitRecorder::default()
    }

    /// Record one tick: which legs are in a swing phase at `time` (s). True when the tick is
    /// a checkpoint (so that callers keeping running figures of their own checkpoint with it).
    pub fn record(&mut self, time: f64, swinging: [bool; 6]) -> bool {
        let mut lifted = false;
        if self.span.is_some() {
            for (leg, (&was, &is)) in self.was_swinging.iter().zip(&swinging).enumerate() {
                match (was, is) {
                    (false, true) => {
                        self.lift_offs[leg].push(time);
                        lifted = true;
                    }
                    (true, false) => self.touch_downs[leg].push(time),
                    _ => {}
                }
            }
        }
        let new_second = self.span.is_none_or(|(_, last)| time.floor() > last.floor());
        let checkpoint = lifted || new_second;
        if checkpoint {
            self.checkpoints.push(Checkpoint { time, before: self.counts });
        }
        self.span = Some((self.span.map_or(time, |(first, _)| first), time));
        self.was_swinging = swinging;
        let swinging_legs = swinging.iter().filter(|&&x| x).count();
        self.counts.ticks += 1;
        self.counts.stance += (6 - swinging_legs) as u64;
        self.max_swinging = self.max_swinging.max(swinging_legs);
        if LegId::ALL.into_iter().any(|a| swinging[a.index()] && a.neighbours().into_iter().any(|b| swinging[b.index()])) {
            self.adjacent_overlap_ticks += 1;
        }
        checkpoint
    }

    /// The counts of the ticks from the first checkpoint at or after `since` (s) to the end;
    /// `None` if there is none.
    pub fn counts_since(&self, since: f64) -> Option<Counts> {
        let at = self.checkpoints.partition_point(|c| c.time < since);
        let before = self.checkpoints.get(at)?.before;
        Some(Counts { ticks: self.counts.ticks - before.ticks, stance: self.counts.stance - before.stance })
    }

    pub fn lift_offs(&self, leg: LegId) -> &[f64] {
        &self.lift_offs[leg.index()]
    }

    pub fn touch_downs(&self, leg: LegId) -> &[f64] {
        &self.touch_downs[leg.index()]
    }

    /// Ticks on which two adjacent legs were both swinging.
    pub fn adjacent_overlap_ticks(&self) -> usize {
        self.adjacent_overlap_ticks
    }

    /// The largest number of legs swinging on one tick.
    pub fn max_swinging(&self) -> usize {
        self.max_swinging
    }

    /// Fraction of leg-ticks in stance from the first checkpoint at or after `since` (s) on
    /// (exact at a lift-off and at a whole second); `None` without ticks there.
    pub fn duty_factor(&self, since: f64) -> Option<f64> {
        let window = self.counts_since(since).filter(|c| c.ticks > 0)?;
        Some(window.stance as f64 / (6 * window.ticks) as f64)
    }

    /// The cycle of L1 (from one of its lift-offs to the next) that `t` falls in.
    fn reference_cycle(&self, t: f64) -> Option<(f64, f64)> {
        let l1 = &self.lift_offs[LegId::L1.index()];
        l1.windows(2).find(|w| w[0] <= t && t < w[1]).map(|w| (w[0], w[1]))
    }

    /// Relative phase of a lift-off at `t` in L1's cycle; `None` outside a complete cycle.
    fn relative_phase(&self, t: f64) -> Option<f64> {
        self.reference_cycle(t).map(|(start, end)| (t - start) / (end - start))
    }

    /// The relative phase the convergence metric judges a lift-off at `t` by: its phase in
    /// L1's cycle, if that cycle is itself a steady step (within [`PERIOD_TOLERANCE`] of
    /// `steady_period`). In a disturbed cycle of L1 (L1 waited for a missing neighbour, or
    /// stood through a reversal) the phase says how L1 stepped, not how the leg did: `None`,
    /// and the leg's period alone judges that lift-off. Measured, the reversal of the
    /// directions table: R1 lifted off 1.0 s before L1 and 1.0 s after it, periods 2.00
    /// and 2.01 s of 2.005, but its first lift-off fell in L1's 3.41 s cycle across the
    /// reversal, at phase 0.70 there against 0.51 in the steady ones, and the metric dated
    /// R1 a whole step late. This costs the metric nothing: a leg's lift-offs in a disturbed
    /// cycle of L1 come before L1 itself is steady again, which dates the gait.
    fn judged_phase(&self, t: f64, steady_period: f64) -> Option<f64> {
        let (start, end) = self.reference_cycle(t)?;
        is_steady_period(end - start, steady_period).then(|| (t - start) / (end - start))
    }

    /// Each lift-off of `leg` inside a complete L1 cycle, with its relative phase there:
    /// (time, phase 0..1), what the convergence metric compares.
    pub fn relative_phases(&self, leg: LegId) -> Vec<(f64, f64)> {
        self.lift_offs[leg.index()].iter().filter_map(|&t| self.relative_phase(t).map(|phase| (t, phase))).collect()
    }

    /// Start of the last third of the record, over which steady values are taken.
    fn tail_start(&self) -> Option<f64> {
        let (first, last) = self.span?;
        Some(last - (last - first) / 3.0)
    }

    /// The steady period P*: the median step period over the last third of the record.
    pub fn steady_period(&self) -> Option<f64> {
        let tail_start = self.tail_start()?;
        let mut tail_periods: Vec<f64> =
            self.lift_offs.iter().flat_map(|t| t.windows(2).filter(|w| w[0] >= tail_start).map(|w| w[1] - w[0])).collect();
        if tail_periods.is_empty() {
            return None;
        }
        tail_periods.sort_by(f64::total_cmp);
        Some(tail_periods[tail_periods.len() / 2])
    }

    /// The median step period of the whole record: the healthy gait's period when most steps
    /// are undisturbed (the last third may hold faults).
    pub fn median_period(&self) -> Option<f64> {
        let mut periods: Vec<f64> = self.lift_offs.iter().flat_map(|t| t.windows(2).map(|w| w[1] - w[0])).collect();
        if periods.is_empty() {
            return None;
        }
        periods.sort_by(f64::total_cmp);
        Some(periods[periods.len() / 2])
    }

    /// After a disturbance at `from` (a leg's new incarnation took over), when the gait was
    /// steady again before `until` (the next disturbance, or the end of the record), as time
    /// since `from`: the earliest time after which every leg steps with the median period
    /// (within [`PERIOD_TOLERANCE`]) and keeps its phase in L1's cycle from one step to the
    /// next (within [`PHASE_TOLERANCE`]; judged in L1's steady cycles only, see
    /// [`Self::judged_phase`]), each leg confirming it with at least one such step.
    /// A leg whose step across `from` was already steady was not disturbed: 0 s for it.
    /// This needs no reference pattern: after a fault the legs may lock into the same
    /// pattern or another one. `None` if some leg is not steady again before `until`.
    pub fn reconvergence_time(&self, from: f64, until: f64) -> Option<f64> {
        last_steady_again(&self.legs_steady_again(from, until))
    }

    /// For each leg, when it stepped steadily again after a disturbance at `from` (as time
    /// since `from`), by the rule of [`Self::reconvergence_time`]; `None` for a leg that was
    /// not steady again before `until`.
    pub fn legs_steady_again(&self, from: f64, until: f64) -> [Option<f64>; 6] {
        let Some(steady_period) = self.median_period() else { return [None; 6] };
        let phase = |t| self.judged_phase(t, steady_period);
        std::array::from_fn(|leg| {
            let lift_offs = &self.lift_offs[leg];
            // From the last lift-off before the disturbance: a leg whose step across it was
            // steady was not disturbed at all.
            let first = lift_offs.iter().rposition(|&t| t < from).unwrap_or(0);
            let window: Vec<f64> = lift_offs[first..].iter().copied().filter(|&t| t < until).collect();
            // Step i runs from lift-off i-1 to lift-off i.
            let steady_step = |i: usize| {
                let period_ok = is_steady_period(window[i] - window[i - 1], steady_period);
                let phase_ok = match (phase(window[i - 1]), phase(window[i])) {
                    (Some(a), Some(b)) => circular_distance(a, b) < PHASE_TOLERANCE,
                    // Outside a complete, steady L1 cycle (the record's last, or L1's
                    // disturbed step): the period decides.
                    _ => true,
                };
                period_ok && phase_ok
            };
            let last = window.len().checked_sub(1).filter(|&last| last > 0)?;
            if !steady_step(last) {
                return None;
            }
            let mut settled = last - 1;
            while settled > 0 && steady_step(settled) {
                settled -= 1;
            }
            Some((window[settled] - from).max(0.0))
        })
    }

    /// When the gait converged (see the module docs); `None` if it did not.
    pub fn convergence_time(&self) -> Option<f64> {
        let (first, last) = self.span?;
        let tail_start = self.tail_start()?;
        let steady_period = self.steady_period()?;

        let phase = |t| self.judged_phase(t, steady_period);
        let mut converged_at = first;
        for lift_offs in &self.lift_offs {
            let tail_phases: Vec<f64> = lift_offs.iter().filter(|&&t| t >= tail_start).filter_map(|&t| phase(t)).collect();
            let steady_phase = circular_mean(&tail_phases)?;
            let phase_ok = |t: f64| phase(t).is_none_or(|phase| circular_distance(phase, steady_phase) < PHASE_TOLERANCE);
            // Walk back from the last lift-off while periods and phases stay steady.
            let mut settled = lift_offs.len().checked_sub(1)?;
            if !phase_ok(lift_offs[settled]) {
                return None;
            }
            while settled > 0 {
                let period_ok = is_steady_period(lift_offs[settled] - lift_offs[settled - 1], steady_period);
                if !(period_ok && phase_ok(lift_offs[settled - 1])) {
                    break;
                }
                settled -= 1;
            }
            converged_at = converged_at.max(lift_offs[settled]);
        }
        (last - converged_at >= MIN_STEADY_CYCLES as f64 * steady_period).then_some(converged_at)
    }

    /// Mean step period (s) of all legs from `since` on.
    pub fn mean_period(&self, since: f64) -> Option<f64> {
        let periods: Vec<f64> = self.lift_offs.iter().flat_map(|t| t.windows(2).filter(|w| w[0] >= since).map(|w| w[1] - w[0])).collect();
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

/// When the last of the legs was steady again (as [`GaitRecorder::legs_steady_again`] gives
/// them); `None` if one was not.
pub fn last_steady_again(legs: &[Option<f64>; 6]) -> Option<f64> {
    legs.iter().try_fold(0.0_f64, |latest, leg| leg.map(|t| latest.max(t)))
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

/// Whether a step period is within [`PERIOD_TOLERANCE`] of the steady period.
fn is_steady_period(period: f64, steady_period: f64) -> bool {
    (period / steady_period - 1.0).abs() < PERIOD_TOLERANCE
}

/// Mean of phases on the unit circle; `None` for no phases or no mean direction.
fn circular_mean(phases: &[f64]) -> Option<f64> {
    let (sin, cos) = phases.iter().fold((0.0, 0.0), |(s, c), p| {
        let angle = 2.0 * std::f64::consts::PI * p;
        (s + angle.sin(), c + angle.cos())
    });
    (sin.hypot(cos) > 1e-9).then(|| (sin.atan2(cos) / (2.0 * std::f64::consts::PI)).rem_euclid(1.0))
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
    fn a_steady_gait_is_steady_again_at_each_legs_first_step_after_a_disturbance() {
        let recorder = periodic(3.0, 0.98, [2.05, 1.05, 0.05, 1.05, 0.05, 2.05], 30.0);
        let after = recorder.reconvergence_time(10.0, 30.0).unwrap();
        assert!(after < 3.0, "{after}");
        // A window too short for any leg to confirm a steady step: not known to be steady.
        assert_eq!(recorder.reconvergence_time(10.0, 12.0), None);
    }

    #[test]
    fn a_leg_that_lost_its_phase_is_steady_again_once_it_keeps_a_new_one() {
        // R2 (index 4) is knocked out of step at 10 s and resumes at 12.5 s with a phase
        // shifted by a third of a cycle; the others keep stepping.
        let mut recorder = GaitRecorder::new();
        let offsets = [2.05, 1.05, 0.05, 1.05, 0.05, 2.05];
        for k in 0..3000 {
            let t = k as f64 * 0.01;
            let swinging = std::array::from_fn(|leg| {
                let offset = if leg == 4 && t >= 10.0 { offsets[leg] + 1.0 } else { offsets[leg] };
                let knocked_out = leg == 4 && (10.0..12.5).contains(&t);
                !knocked_out && (t - offset).rem_euclid(3.0) < 0.98
            });
            recorder.record(t, swinging);
        }
        let after = recorder.reconvergence_time(10.0, 30.0).unwrap();
        assert!((3.0..6.5).contains(&after), "{after}");
        // R2 was the last leg steady again; the others never lost their step.
        let legs = recorder.legs_steady_again(10.0, 30.0);
        assert_eq!(legs[4], Some(after));
        assert!(legs.iter().enumerate().all(|(leg, t)| leg == 4 || *t == Some(0.0)), "{legs:?}");
    }

    #[test]
    fn a_leg_stepping_steadily_through_a_disturbed_cycle_of_l1_is_judged_by_its_period_there() {
        // A tripod of period 2 s. At 9.5 s the walk is disturbed (a reversal): the half of
        // L2, R1, R3 steps again at 10.5 s and on, every 2 s; L1's half, due at 10 s, only at
        // 11.5 s, so L1's cycle across the disturbance lasts 3.5 s.
        let half_swinging = |lift_offs: &[f64], t: f64| lift_offs.iter().any(|&l| (l..l + 0.9).contains(&t));
        let l1_half: Vec<f64> = (0..5).map(|k| 2.0 * k as f64).chain((0..9).map(|k| 11.5 + 2.0 * k as f64)).collect();
        let l2_half: Vec<f64> = (0..5).map(|k| 1.0 + 2.0 * k as f64).chain((0..10).map(|k| 10.5 + 2.0 * k as f64)).collect();
        let mut recorder = GaitRecorder::new();
        for k in 0..3000 {
            let t = k as f64 * 0.01;
            let swinging = LegId::ALL.map(|leg| {
                let in_l1_half = matches!(leg, LegId::L1 | LegId::L3 | LegId::R2);
                half_swinging(if in_l1_half { &l1_half } else { &l2_half }, t)
            });
            recorder.record(t, swinging);
        }
        // R1's lift-off at 10.5 s falls in L1's 3.5 s cycle, at phase 0.71 there against 0.5 in
        // every steady cycle: that phase is L1's delay, not R1's, so R1 is steady from 10.5 s.
        let legs = recorder.legs_steady_again(9.5, 30.0);
        let r1 = legs[LegId::R1.index()].unwrap();
        assert!((r1 - 1.0).abs() < 0.02, "R1 steady again after {r1} s");
        // The gait is dated by L1's half, steady from its first step after the disturbance.
        let gait = recorder.reconvergence_time(9.5, 30.0).unwrap();
        assert!((gait - 2.0).abs() < 0.02, "steady again after {gait} s");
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
    fn convergence_is_dated_at_the_start_of_the_regular_stepping() {
        // Irregular steps until 7 s, then a periodic tetrapod.
        let mut recorder = GaitRecorder::new();
        let offsets = [2.0 / 3.0, 1.0 / 3.0, 0.0, 1.0 / 3.0, 0.0, 2.0 / 3.0];
        for k in 0..4000 {
            let t = k as f64 * 0.01;
            let swinging = std::array::from_fn(|leg| {
                if t < 7.0 {
                    (t * (1.0 + 0.13 * leg as f64)).rem_euclid(2.5) < 0.5
                } else {
                    ((t - 7.0) / 3.0 - offsets[leg] + 1.0).rem_euclid(1.0) < 0.32
                }
            });
            recorder.record(t, swinging);
        }
        // L1's first regular lift-off is at 9 s: the legs that stepped regularly from 7 and
        // 8 s on are steady from there (their phases in L1's irregular cycle before 9 s are
        // not judged), and the gait from L1's first regular step. (Judging those phases dated
        // it at 11 s, two steps late.)
        let t_c = recorder.convergence_time().unwrap();
        assert!((8.9..=9.1).contains(&t_c), "{t_c}");
    }

    #[test]
    fn circular_phase_distance_wraps() {
        assert!((circular_distance(0.98, 0.02) - 0.04).abs() < 1e-12);
        assert!((circular_distance(0.2, 0.5) - 0.3).abs() < 1e-12);
        assert!(circular_distance(circular_mean(&[0.98, 0.04]).unwrap(), 0.01) < 1e-9);
    }
}

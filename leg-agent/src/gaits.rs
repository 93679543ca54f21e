//! Periodic gaits as per-leg phase offsets and a duty factor, and the paper's relations
//!
//! beta = t_stance / T, delta = n beta (mean number of legs in support, n = 6),
//! v = S / t_stance = (S / t_swing)(n / delta - 1).
//!
//! A leg's cycle phase runs 0..1; it swings for phase in [0, 1 - beta) and stands for the
//! rest, so the offset is the phase at which the leg lifts off.

use std::fmt;
use std::str::FromStr;

use schemas::LegId;

/// The free gait's stride at stance speed `speed`: the nominal S, lengthened up to S_max
/// where S would leave fewer than three legs in stance. With every swing lasting t_swing,
/// the duty factor is beta = S / (S + v t_swing), at least 1/2 while S >= v t_swing.
pub fn free_gait_stride(stride: f64, max_stride: f64, speed: f64, t_swing: f64) -> f64 {
    (speed * t_swing).max(stride).min(max_stride)
}

/// The fastest speed the free gait walks with at least three legs in stance (S_max / t_swing).
pub fn free_gait_max_speed(max_stride: f64, t_swing: f64) -> f64 {
    max_stride / t_swing
}

/// A fixed periodic gait.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum PeriodicGait {
    /// beta = 1/2: two alternating tripods (L1, R2, L3) and (R1, L2, R3).
    Tripod,
    /// beta = 2/3: three pairs of non-adjacent legs, (L3, R2), (L2, R1), (L1, R3), swinging
    /// in a rear-to-front wave on each side.
    Tetrapod,
    /// beta = 5/6: one leg at a time, rear to front on the left, then on the right
    /// (the wave gait).
    Pentapod,
}

impl PeriodicGait {
    pub const ALL: [PeriodicGait; 3] = [PeriodicGait::Tripod, PeriodicGait::Tetrapod, PeriodicGait::Pentapod];

    pub fn name(self) -> &'static str {
        match self {
            PeriodicGait::Tripod => "tripod",
            PeriodicGait::Tetrapod => "tetrapod",
            PeriodicGait::Pentapod => "pentapod",
        }
    }

    /// Duty factor beta = t_stance / T.
    pub fn duty_factor(self) -> f64 {
        match self {
            PeriodicGait::Tripod => 1.0 / 2.0,
            PeriodicGait::Tetrapod => 2.0 / 3.0,
            PeriodicGait::Pentapod => 5.0 / 6.0,
        }
    }

    /// delta = n beta: the mean number of legs in support.
    pub fn support_legs(self) -> f64 {
        LegId::COUNT as f64 * self.duty_factor()
    }

    /// Phase at which `leg` lifts off, in cycles.
    pub fn phase_offset(self, leg: LegId) -> f64 {
        use LegId::*;
        match self {
            PeriodicGait::Tripod => match leg {
                L1 | R2 | L3 => 0.0,
                R1 | L2 | R3 => 0.5,
            },
            PeriodicGait::Tetrapod => match leg {
                L3 | R2 => 0.0,
                L2 | R1 => 1.0 / 3.0,
                L1 | R3 => 2.0 / 3.0,
            },
            PeriodicGait::Pentapod => match leg {
                L3 => 0.0,
                L2 => 1.0 / 6.0,
                L1 => 2.0 / 6.0,
                R3 => 3.0 / 6.0,
                R2 => 4.0 / 6.0,
                R1 => 5.0 / 6.0,
            },
        }
    }

    /// Cycle time T = t_swing / (1 - beta).
    pub fn cycle_time(self, t_swing: f64) -> f64 {
        t_swing / (1.0 - self.duty_factor())
    }

    /// Stance time t_stance = beta T.
    pub fn stance_time(self, t_swing: f64) -> f64 {
        self.duty_factor() * self.cycle_time(t_swing)
    }

    /// Fraction of the cycle spent swinging, 1 - beta.
    pub fn swing_fraction(self) -> f64 {
        1.0 - self.duty_factor()
    }

    /// Whether a cycle phase (0..1) lies in the swing part. Phases within 1e-9 of the end of
    /// the swing count as stance, so that offsets of k/3 and k/6 do not fall on the wrong side
    /// by rounding.
    pub fn swings_at(self, phase: f64) -> bool {
        phase < self.swing_fraction() - 1e-9
    }

    /// Where `leg`'s foot is along the stride (relative to the stride's centre) when the
    /// gait's clock starts, walking with `stroke`: a leg in the stance part of its cycle is
    /// spread from AEP (+stroke/2) to PEP (-stroke/2) by its phase; a leg whose swing starts
    /// at once stands at PEP.
    pub fn initial_position(self, leg: LegId, stroke: f64) -> f64 {
        let phase = self.phase_offset(leg);
        if self.swings_at(phase) {
            return -stroke / 2.0;
        }
        let stance_progress = (phase - self.swing_fraction()) / self.duty_factor();
        stroke / 2.0 - stance_progress * stroke
    }

    /// Average body velocity v = (S / t_swing)(n / delta - 1) for stride S.
    pub fn velocity(self, stride: f64, t_swing: f64) -> f64 {
        stride / t_swing * (LegId::COUNT as f64 / self.support_legs() - 1.0)
    }
}

impl fmt::Display for PeriodicGait {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// A gait name that is none of ours.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown gait {name:?}: allowed are {allowed}")]
pub struct UnknownGait {
    pub name: String,
    pub allowed: &'static str,
}

impl FromStr for PeriodicGait {
    type Err = UnknownGait;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let unknown = || UnknownGait { name: s.to_string(), allowed: "tripod, tetrapod, pentapod" };
        PeriodicGait::ALL.into_iter().find(|g| g.name() == s).ok_or_else(unknown)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_2_of_the_paper() {
        let expected = [
            (PeriodicGait::Tripod, 0.5, 3.0, 0.100),
            (PeriodicGait::Tetrapod, 2.0 / 3.0, 4.0, 0.050),
            (PeriodicGait::Pentapod, 5.0 / 6.0, 5.0, 0.020),
        ];
        for (gait, beta, delta, velocity) in expected {
            assert!((gait.duty_factor() - beta).abs() < 1e-12);
            assert!((gait.support_legs() - delta).abs() < 1e-12);
            assert!((gait.velocity(0.1, 1.0) - velocity).abs() < 1e-12, "{gait}");
            // v = S / t_stance, the other form of the same relation.
            assert!((gait.velocity(0.1, 1.0) - 0.1 / gait.stance_time(1.0)).abs() < 1e-12);
        }
    }

    #[test]
    fn initial_positions_follow_the_phase_table() {
        let g = PeriodicGait::Tripod;
        assert_eq!(g.initial_position(LegId::L1, 0.1), -0.05);
        assert_eq!(g.initial_position(LegId::R1, 0.1), 0.05);
        let g = PeriodicGait::Tetrapod;
        assert!((g.initial_position(LegId::L1, 0.1) - 0.0).abs() < 1e-12);
        assert!((g.initial_position(LegId::L2, 0.1) - 0.05).abs() < 1e-9);
    }

    /// Adjacent legs never swing together, and exactly n(1 - beta) legs swing at any phase.
    #[test]
    fn phase_tables_keep_adjacent_legs_apart() {
        for gait in PeriodicGait::ALL {
            let swing_fraction = gait.swing_fraction();
            for step in 0..600 {
                let phase = (step as f64 + 0.5) / 600.0;
                let swinging: Vec<LegId> =
                    LegId::ALL.into_iter().filter(|&leg| gait.swings_at((phase - gait.phase_offset(leg)).rem_euclid(1.0))).collect();
                assert!((swinging.len() as f64 - 6.0 * swing_fraction).abs() < 1e-9, "{gait} at {phase}: {swinging:?}");
                for &a in &swinging {
                    for b in a.neighbours() {
                        assert!(!swinging.contains(&b), "{gait}: {a} and {b} swing together at {phase}");
                    }
                }
            }
        }
    }
}

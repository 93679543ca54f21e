//! Kinematic odometry: the body's motion estimated from its stance legs alone. A foot that
//! stands on the ground between two ticks moves in the body frame by minus the body's own
//! motion, so the mean displacement of the feet in stance (and in contact) at both ticks,
//! negated, is the body's displacement. Headings are not estimated (no yaw from the feet
//! yet): the displacement is accumulated in the body frame.

use schemas::{LegPhase, LegState};

#[derive(Debug, Clone, Default)]
pub struct Odometry {
    previous: Option<[Option<LegState>; 6]>,
    /// Accumulated body displacement, body frame (m).
    pub position: [f64; 2],
    /// Ticks on which no leg stood at both ends (the estimate did not move).
    pub blind_ticks: u64,
}

fn standing(state: &Option<LegState>) -> bool {
    state.is_some_and(|s| s.phase() == LegPhase::Stance && s.contact)
}

impl Odometry {
    pub fn new() -> Odometry {
        Odometry::default()
    }

    /// Update with the legs' states of the next tick (`None` for a leg that is down).
    pub fn update(&mut self, states: &[Option<LegState>; 6]) {
        if let Some(previous) = &self.previous {
            let moves: Vec<[f64; 2]> = previous
                .iter()
                .zip(states)
                .filter(|(before, now)| standing(before) && standing(now))
                .filter_map(|(before, now)| Some((before.as_ref()?, now.as_ref()?)))
                .map(|(before, now)| [now.foot[0] - before.foot[0], now.foot[1] - before.foot[1]])
                .collect();
            if moves.is_empty() {
                self.blind_ticks += 1;
            } else {
                let n = moves.len() as f64;
                self.position[0] -= moves.iter().map(|m| m[0]).sum::<f64>() / n;
                self.position[1] -= moves.iter().map(|m| m[1]).sum::<f64>() / n;
            }
        }
        self.previous = Some(*states);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn standing_feet_moving_back_mean_the_body_moves_forward() {
        let leg = |x: f64, phase: LegPhase| LegState { foot: [x, 0.3, -0.14], phase: phase as u8, contact: true, ..LegState::default() };
        let mut odometry = Odometry::new();
        for k in 0..100 {
            let x = 0.1 - 0.001 * k as f64;
            // One leg swings (its foot moves forward fast): it must not count.
            let states = [
                leg(x, LegPhase::Stance),
                leg(x, LegPhase::Stance),
                leg(x, LegPhase::Stance),
                leg(x, LegPhase::Stance),
                leg(-0.1 + 0.003 * k as f64, LegPhase::Swing),
                leg(x, LegPhase::Stance),
            ];
            odometry.update(&states.map(Some));
        }
        assert!((odometry.position[0] - 0.099).abs() < 1e-12, "{:?}", odometry.position);
        assert!(odometry.position[1].abs() < 1e-12);
        assert_eq!(odometry.blind_ticks, 0);
    }
}

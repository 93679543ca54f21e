//! Disturbances: what makes a leg start its gait anew, and what a stance makes up.
//!
//! - Rule 11 (ours), re-coordinate: an observed leg coming back (a new incarnation, or a
//!   state after none) or a new walk (a reversal, the stride axis turned by more than
//!   [`RECOORDINATION_TURN_DEG`], or the steady gait's slots changed by
//!   [`RECOORDINATION_SLOT_CHANGE`]) makes the next step a first step. The news spreads as a
//!   number that only rises ([`latest_disturbance`]), never as a flag that could echo.
//! - Rule 15 (ours), make up a deep slowdown: a stance that saw the governor's scale fall
//!   below [`DEEP_SLOWDOWN_SCALE`] ends as if the body had not slowed, unless it saw a fault.

use super::Observations;
use schemas::{LegState, Travel};

/// Rule 11: the stride axis turning by more than this (deg) is a new walk.
pub const RECOORDINATION_TURN_DEG: f64 = 45.0;

/// Rule 11: the observed legs that came back since the previous tick: a state with another
/// incarnation than before, or a state where there was none. `incarnations_before` holds the
/// incarnation each leg published the tick before (`None`: no state).
pub fn legs_that_came_back<'a>(seen: &'a Observations, incarnations_before: &'a [Option<u32>; 6]) -> impl Iterator<Item = &'a LegState> {
    seen.latest.iter().zip(incarnations_before).filter_map(|(now, before)| match (now, before) {
        (Some(state), Some(incarnation)) if state.incarnation != *incarnation => Some(state),
        (Some(state), None) => Some(state),
        _ => None,
    })
}

/// Rule 11: the latest disturbance I know of after this tick: the highest number I or my
/// observed legs published, raised by one if I `saw` a disturbance myself. Legs that see
/// the same disturbance see it on the same tick (a new state or command reaches them all at
/// once), so they raise it to the same number.
pub fn latest_disturbance(mine: u32, seen: &Observations, saw: bool) -> u32 {
    let heard = seen.latest.iter().flatten().map(|s| s.disturbance).fold(mine, u32::max);
    if saw { heard + 1 } else { heard }
}

/// A walk at one foot: its unit stride axis along the ground, the body's travel, and the
/// swing slots of the steady gait at the walk's speed ([`super::wave::swing_slots`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Walk {
    pub axis: nalgebra::Vector3<f64>,
    pub travel: Travel,
    pub swing_slots: f64,
}

/// Rule 11: a change of the walk's speed that changes the steady gait's swing slots by at
/// least this many is a new walk (0.1 -> 0.05 m/s: 2 -> 3, tripod to tetrapod).
pub const RECOORDINATION_SLOT_CHANGE: f64 = 0.5;

/// Rule 15: the governor's scale below which a slowdown is deep (the steady gait's dips at
/// each exchange of halves go to 0.86-0.97; a first step from a bad start to 0.1-0.3).
pub const DEEP_SLOWDOWN_SCALE: f64 = 0.5;

/// Rule 15: the ground one stance has not covered because the governor slowed the body
/// (m along the stride, at the walk's speed), and whether the slowdown was deep.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct SlowdownLoss {
    pub lost: f64,
    pub deep: bool,
    /// A fault was seen in this stance: nothing is made up.
    pub forgone: bool,
}

impl SlowdownLoss {
    /// After one control period `dt` of stance with the body at `scale` of the walk's speed
    /// `walk_speed` (m/s).
    pub fn after_tick(self, scale: f64, walk_speed: f64, dt: f64) -> SlowdownLoss {
        SlowdownLoss { lost: self.lost + (1.0 - scale).max(0.0) * walk_speed * dt, deep: self.deep || scale < DEEP_SLOWDOWN_SCALE, ..self }
    }

    /// After a tick on which a fault was seen.
    pub fn forgo(self) -> SlowdownLoss {
        SlowdownLoss { forgone: true, ..self }
    }

    /// How far the PEP moves forward: the ground lost, once the slowdown was deep.
    pub fn made_up(self) -> f64 {
        if self.deep && !self.forgone { self.lost } else { 0.0 }
    }
}

/// Rule 11: is the walk commanded `now` another walk than `before`: the travel reversed,
/// the stride axis turned by more than [`RECOORDINATION_TURN_DEG`], or the speed changed
/// the steady gait (its slots by [`RECOORDINATION_SLOT_CHANGE`])?
pub fn a_new_walk(before: Walk, now: Walk) -> bool {
    now.travel != before.travel
        || before.axis.dot(&now.axis) < RECOORDINATION_TURN_DEG.to_radians().cos()
        || (now.swing_slots - before.swing_slots).abs() >= RECOORDINATION_SLOT_CHANGE
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rules::fixtures::*;
    use schemas::LegId::*;
    use schemas::{LegPhase, LegState};

    #[test]
    fn a_leg_comes_back_with_a_new_incarnation_or_a_state_after_none() {
        let came_back = |o: &Observations, before: &[Option<u32>; 6]| legs_that_came_back(o, before).map(|s| s.leg).collect::<Vec<_>>();
        let mut o = Observations::none();
        o.latest[L2.index()] = Some(LegState { incarnation: 2, ..state(L2, LegPhase::Stance) });
        let mut before = [None; 6];
        assert_eq!(came_back(&o, &before), [L2 as u8], "a state where there was none");
        before[L2.index()] = Some(1);
        assert_eq!(came_back(&o, &before), [L2 as u8], "another incarnation");
        before[L2.index()] = Some(2);
        assert!(came_back(&o, &before).is_empty(), "the same incarnation goes on");
        o.latest[L2.index()] = None;
        assert!(came_back(&o, &before).is_empty(), "going down is no coming back");
    }

    #[test]
    fn news_of_a_disturbance_spreads_and_a_new_one_is_numbered_past_it() {
        let mut o = Observations::none();
        o.latest[L2.index()] = Some(LegState { disturbance: 4, ..state(L2, LegPhase::Stance) });
        o.latest[R1.index()] = Some(LegState { disturbance: 2, ..state(R1, LegPhase::Stance) });
        assert_eq!(latest_disturbance(2, &o, false), 4, "heard of from L2");
        assert_eq!(latest_disturbance(5, &o, false), 5, "I knew of a later one");
        assert_eq!(latest_disturbance(2, &o, true), 5, "seen myself: past every one heard of");
    }

    #[test]
    fn a_reversal_a_turn_or_another_gaits_speed_is_a_new_walk_and_a_curve_is_not() {
        let ahead = Walk { axis: nalgebra::Vector3::x(), travel: Travel::Forward, swing_slots: 2.0 };
        assert!(a_new_walk(ahead, Walk { axis: -nalgebra::Vector3::x(), travel: Travel::Backward, ..ahead }));
        assert!(a_new_walk(ahead, Walk { axis: -nalgebra::Vector3::y(), ..ahead }), "sideways now");
        let a_little_right = nalgebra::Vector3::new(30_f64.to_radians().cos(), -30_f64.to_radians().sin(), 0.0);
        assert!(!a_new_walk(ahead, Walk { axis: a_little_right, ..ahead }), "30 deg is a curve");
        assert!(a_new_walk(ahead, Walk { swing_slots: 3.0, ..ahead }), "half the speed: a tetrapod's walk");
        assert!(!a_new_walk(ahead, Walk { swing_slots: 2.25, ..ahead }), "a fifth slower: still a tripod's");
        assert!(!a_new_walk(ahead, ahead));
    }

    #[test]
    fn a_stance_makes_up_the_ground_a_deep_slowdown_cost_it_and_nothing_else() {
        let dt = 0.005;
        let shallow = (0..20).fold(SlowdownLoss::default(), |loss, _| loss.after_tick(0.9, 0.15, dt));
        assert!((shallow.lost - 20.0 * 0.1 * 0.15 * dt).abs() < 1e-12, "the ground lost is counted");
        assert_eq!(shallow.made_up(), 0.0, "but a shallow slowdown is not made up");
        let deep = shallow.after_tick(0.2, 0.15, dt);
        assert!((deep.made_up() - (shallow.lost + 0.8 * 0.15 * dt)).abs() < 1e-12, "a deep one makes up all of it");
        assert_eq!(deep.after_tick(1.0, 0.15, dt).made_up(), deep.made_up(), "full speed loses nothing");
        assert_eq!(deep.forgo().after_tick(0.2, 0.15, dt).made_up(), 0.0, "a stance that saw a fault makes up nothing");
    }
}

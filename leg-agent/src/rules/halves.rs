//! The two halves: a first step (from an unknown pose, or a new incarnation's) forms the
//! tripods L1-L3-R2 and L2-R1-R3 in one step. All four rules are ours, for the paper's
//! random start.
//!
//! - Rule 8, join my half: a neighbour held back by a swing means a leg of my half swings;
//!   seen begin within [`JOIN_WINDOW`] of a swing, I lift off with it.
//! - Rule 9, not into the other half's swing: while a leg two steps away is held back by a
//!   swing, the other half swings; I wait, even past my PEP (unless urgent).
//! - Rule 10, the front leg yields: of two diagonal first steps decided on the same tick,
//!   the front one along the travel puts its foot back down.
//! - Rule 17, land with my half: a first step that lifts off while its half is in the air
//!   (and not as that swing began) plans its swing to land when the half lands, at most
//!   twice a swing's speed ([`CATCH_UP_SHARE`]).

use schemas::{LegId, LegPhase, Travel};

use super::{Observations, began_to_be_held, seniority, two_steps_away};
use crate::trajectory::SwingTiming;

/// Rule 8 joins a swing of my half only this soon after it began, as a fraction of a swing's
/// duration (a tenth: the halves of the tripod-like gait lift off about that far apart).
pub const JOIN_WINDOW: f64 = 0.1;

/// Rule 8: did a neighbour begin to be held back by a swing at most `window` (s) ago? The
/// swinging leg is then two steps from me, in my half of the legs, and has just lifted off.
pub fn my_half_began_to_swing(me: LegId, seen: &Observations, window: f64) -> bool {
    began_to_be_held(me.neighbours(), seen, window)
}

/// Rule 11: is a neighbour held back by a swing? The swinging leg is then two steps from me,
/// in my half of the legs.
pub fn my_half_swinging(me: LegId, seen: &Observations) -> bool {
    me.neighbours().into_iter().any(|n| published_held_by_swing(n, seen))
}

/// Is `leg` in stance and held back by a swing, by its published state?
pub fn published_held_by_swing(leg: LegId, seen: &Observations) -> bool {
    seen.latest[leg.index()].is_some_and(|s| s.phase() == LegPhase::Stance && s.held_by_swing)
}

/// Rules 9 and 10: is a leg two steps away held back by a swing? The swinging leg is then in
/// the other half: not me, and not a neighbour of mine unless rule 1 holds me too.
pub fn other_half_swinging(me: LegId, seen: &Observations) -> bool {
    two_steps_away(me).into_iter().any(|leg| published_held_by_swing(leg, seen))
}

/// Rule 10: in a clash of first swings (two diagonally opposite legs lifting off on the same
/// tick) the front one of the two along the travel yields; the rear one swings on. Spinning,
/// the two stand equally far back along their own sides' travels: the right one yields (as
/// the handshake lets the left one go first).
pub fn yields_in_a_clash(me: LegId, travel: Travel) -> bool {
    match me.segment() {
        schemas::Segment::Middle => false,
        _ => seniority(me, travel) < seniority(diagonal(me), travel),
    }
}

/// The front or rear leg diagonally opposite a front or rear leg (L1 <-> R3, R1 <-> L3).
fn diagonal(corner: LegId) -> LegId {
    let segment = match corner.segment() {
        schemas::Segment::Front => schemas::Segment::Rear,
        _ => schemas::Segment::Front,
    };
    LegId::at(corner.side().opposite(), segment)
}

/// Rule 17: how long the swing of my half has left: the most that any observed leg of my
/// half (two steps away) that is in the air has left of its swing, read from its published
/// phase and progress as a swing of `timing` (every leg plans its swings alike); `None`
/// when none of them is in the air.
pub fn my_half_swing_left(me: LegId, seen: &Observations, timing: SwingTiming) -> Option<f64> {
    two_steps_away(me)
        .into_iter()
        .filter_map(|leg| seen.latest[leg.index()])
        .filter_map(|state| timing.left(state.phase(), state.progress))
        .reduce(f64::max)
}

/// Rule 17: a swing made shorter to land with its half takes at least this share of its
/// own duration (at most twice its speed; the joints stay within their limit, see the
/// module docs).
pub const CATCH_UP_SHARE: f64 = 0.5;

/// Rule 17: how long a swing that would take `natural` (s) lasts to end with my half's,
/// which has `left` (s): `left`, or as close to it as [`CATCH_UP_SHARE`] allows; `None` if
/// it lands in time as it is.
pub fn catch_up_duration(natural: f64, left: f64) -> Option<f64> {
    (left < natural).then(|| left.max(CATCH_UP_SHARE * natural))
}

/// Rule 17: does a swing that would take `natural` (s) land with my half's, which has `left`
/// (s), when it catches up? (Else it lands late, and rule 11 counts it out of turn.)
pub fn lands_with_my_half(natural: f64, left: f64) -> bool {
    left >= CATCH_UP_SHARE * natural
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rules::fixtures::*;
    use schemas::LegId::*;
    use schemas::{LegPhase, LegState};

    #[test]
    fn a_neighbour_held_by_a_swing_means_my_half_is_swinging() {
        // L1 swings: L2 and R1 are held. L3 and R2, two steps from L1, see their half swing.
        let mut o = Observations::none();
        o.latest[L2.index()] = Some(held(L2));
        o.latest[R1.index()] = Some(held(R1));
        o.held_for[L2.index()] = Some(0.01);
        o.held_for[R1.index()] = Some(0.01);
        assert!(my_half_began_to_swing(L3, &o, 0.1));
        assert!(my_half_began_to_swing(R2, &o, 0.1));
        assert!(!other_half_swinging(L3, &o) && !other_half_swinging(R2, &o));
        // R3 is in the other half: its neighbours L3 and R2 are not held.
        assert!(!my_half_began_to_swing(R3, &o, 0.1));
    }

    #[test]
    fn a_swing_of_my_half_that_began_long_ago_or_unseen_is_not_joined() {
        let mut o = Observations::none();
        o.latest[L2.index()] = Some(held(L2));
        o.held_for[L2.index()] = Some(0.3);
        assert!(!my_half_began_to_swing(L3, &o, 0.1), "too late to join");
        o.held_for[L2.index()] = None;
        assert!(!my_half_began_to_swing(L3, &o, 0.1), "not seen to begin");
    }

    #[test]
    fn a_first_step_late_for_its_half_swings_faster_to_land_with_it_but_at_most_twice_as_fast() {
        let timing = SwingTiming::new(1.0, (0.2, 0.2));
        // R3 (new) sees its half-mate L2 0.3 s into its swing: 0.7 s of it are left.
        let mut o = Observations::none();
        o.latest[L2.index()] = Some(LegState { progress: 0.1 / 0.6, ..state(L2, LegPhase::Swing) });
        let left = my_half_swing_left(R3, &o, timing).unwrap();
        assert!((left - 0.7).abs() < 1e-12, "{left}");
        assert_eq!(catch_up_duration(1.0, left), Some(left));
        assert!(lands_with_my_half(1.0, left));
        // 0.8 s into it, twice a swing's speed lands 0.3 s after it.
        assert_eq!(catch_up_duration(1.0, 0.2), Some(0.5));
        assert!(!lands_with_my_half(1.0, 0.2));
        // A swing short enough already (a newcomer near its AEP) is left as it is.
        assert_eq!(catch_up_duration(0.6, 0.7), None);
        // Legs of the other half (R3's neighbours R2 and L3) are no half of mine.
        let mut o = Observations::none();
        o.latest[R2.index()] = Some(state(R2, LegPhase::Swing));
        assert_eq!(my_half_swing_left(R3, &o, timing), None);
    }

    #[test]
    fn a_leg_two_steps_away_held_by_a_swing_means_the_other_half_is_swinging() {
        // R3 swings: R2 and L3 are held. L1 sees R2 held while its own neighbours are not:
        // its diagonal, in the other half, swings.
        let mut o = Observations::none();
        o.latest[R2.index()] = Some(held(R2));
        o.latest[L2.index()] = Some(state(L2, LegPhase::Stance));
        o.latest[R1.index()] = Some(state(R1, LegPhase::Stance));
        assert!(other_half_swinging(L1, &o));
        assert!(!my_half_began_to_swing(L1, &o, 0.1));
        // A leg held by a swing only counts while it stands.
        o.latest[R2.index()] = Some(LegState { held_by_swing: true, ..state(R2, LegPhase::Swing) });
        assert!(!other_half_swinging(L1, &o));
    }

    #[test]
    fn in_a_clash_of_diagonal_first_steps_the_front_leg_yields() {
        assert!(yields_in_a_clash(L1, Travel::Forward) && yields_in_a_clash(R1, Travel::Forward));
        assert!(!yields_in_a_clash(R3, Travel::Forward) && !yields_in_a_clash(L3, Travel::Forward));
        // Walking backwards the rear legs are in front.
        assert!(yields_in_a_clash(R3, Travel::Backward) && !yields_in_a_clash(L1, Travel::Backward));
    }
}

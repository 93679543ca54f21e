//! Support: when a leg may lift off without leaving the body unsupported.
//!
//! - Rule 1, swing inhibition: while an adjacent leg swings, or is missing, my PEP moves to
//!   my rear limit; I lift off only if I get that far. A *handshake* keeps two adjacent
//!   legs that see each other one tick late from lifting off on the same tick: a leg past
//!   its PEP requests, and lifts off next tick unless a neighbour with priority requested
//!   too (further through its stance, then rear before front, then left before right).
//! - Rule 1's stability guard: a leg does not lift off while the centre of mass would be
//!   nearer than `min_stability_margin` to the support edge its lift-off leaves. Our
//!   reading: the rest of the support lies on the side of that edge where the legs across
//!   the body stand.
//! - Rule 5 (ours): a neighbour searching for the ground carries nothing: it inhibits like
//!   a swinging one.
//! - Rule 12 (ours): a leg held back by a neighbour that gives no support without swinging
//!   publishes that it waits; the legs of its half wait with it.
//! - A missing neighbour (dead, restarting, not started) is read as a leg that gives no
//!   support: it inhibits like a swinging one and requests nothing.
//! - Rule 19 (ours), across the gap: a middle leg lost for good is no neighbour at all (it
//!   will never support again, so reading it as missing holds its neighbours at their rear
//!   limits for good); the legs beside the gap are each other's neighbours instead, the
//!   next legs on the support polygon's ring (with L2 lost, L1 and L3, as in insects whose
//!   middle legs were removed), and the stability guard's edge is the one between them. A
//!   lost front or hind leg is still read as missing: coupling across it (with L1 lost, L2
//!   to R1 diagonally) made every lost front leg's run fall, and the hind losses worse
//!   (docs/faults.md).

use schemas::{LegId, LegPhase, LegState, Travel};

use super::{Observations, seniority, two_steps_away};

/// Rule 19: which of the `lost` legs (bit mask of `AgentId::bit`) the legs beside them
/// couple across: the middle legs.
pub fn gaps_to_couple_across(lost: u8) -> u8 {
    let middle = [LegId::L2, LegId::R2].into_iter().fold(0, |mask, leg| mask | schemas::AgentId::Leg(leg).bit());
    lost & middle
}

/// Rule 1: is an adjacent leg not supporting the body: swinging, missing (dead), or (rule 5,
/// when `search_inhibits`) searching for the ground?
pub fn neighbour_not_supporting(me: LegId, seen: &Observations, search_inhibits: bool) -> bool {
    held_by_swing(me, seen) || waiting_for_support(me, seen, search_inhibits)
}

/// Does an adjacent leg swing (lift-off, swing or touch-down; a search is no swing)? Rule 1
/// then holds me back, and I publish it (`LegState::held_by_swing`) for rules 8-10.
pub fn held_by_swing(me: LegId, seen: &Observations) -> bool {
    seen.neighbours(me).into_iter().any(|n| matches!(seen.phase(n), LegPhase::LiftOff | LegPhase::Swing | LegPhase::TouchDown))
}

/// Rules 1 and 12: is a neighbour not supporting without swinging: missing, or (with rule 5)
/// searching for the ground? If I am past my PEP, I publish that I wait for it.
pub fn waiting_for_support(me: LegId, seen: &Observations, search_inhibits: bool) -> bool {
    seen.neighbours(me).into_iter().any(|n| match seen.phase(n) {
        LegPhase::Unknown => true,
        LegPhase::Search => search_inhibits,
        _ => false,
    })
}

/// Rule 12: does a neighbour wait for support (perhaps mine: I was missing or searching)?
pub fn a_neighbour_waiting(me: LegId, seen: &Observations) -> bool {
    seen.neighbours(me).into_iter().any(|n| published_waiting_for_support(n, seen))
}

/// Rule 12: does a leg two steps away, in my half, wait for a neighbour's support?
pub fn my_half_waiting(me: LegId, seen: &Observations) -> bool {
    two_steps_away(me).into_iter().any(|leg| published_waiting_for_support(leg, seen))
}

/// Is `leg` in stance and waiting for a neighbour's support, by its published state?
fn published_waiting_for_support(leg: LegId, seen: &Observations) -> bool {
    seen.latest[leg.index()].is_some_and(|s| s.phase() == LegPhase::Stance && s.waiting_for_support)
}

/// Rule 1's stability guard: the signed distance (m) from the centre of mass (body origin)
/// to the support edge left when `me` (foot at `my_foot`, body frame) lifts off: the line
/// through my two hull neighbours' feet, negative if the centre of mass would be outside.
/// `None` if a neighbour's state is missing or it is not in stance: then the rest of the
/// polygon is unknown and the guard does not apply.
///
/// The rest of the support lies on the side of that line where the legs across the body
/// stand: the side of the point opposite my foot through the body's centre. (Not "the side
/// away from my foot": walking straight my foot bulges the polygon beyond the line, but
/// turning, a middle foot can stand inside the line of its front and rear neighbours, and
/// lifting it loses no support at all. Read the other way, turning in place held the middle
/// legs back so long that they stepped once for every two steps of the others.)
///
/// The guard looks at the moment of lift-off only. Predicting the end of the swing (the
/// neighbours' feet drift back meanwhile) was tried and made legs wait until their rear
/// limit, which is worse; the body agent's speed governor covers the drift instead.
pub fn support_margin_without(me: LegId, my_foot: [f64; 3], seen: &Observations) -> Option<f64> {
    let [a, b] = if seen.gaps == 0 { hull_neighbours(me) } else { me.ring_neighbours(seen.gaps) };
    let foot_of = |leg: LegId| seen.latest[leg.index()].filter(|s| s.phase() == LegPhase::Stance).map(|s| [s.foot[0], s.foot[1]]);
    let (a, b) = (foot_of(a)?, foot_of(b)?);
    let me = [my_foot[0], my_foot[1]];
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let length = dx.hypot(dy);
    if length < 1e-9 {
        return None;
    }
    // Signed distance of a point from line a-b (positive to its left).
    let side = |p: [f64; 2]| (dx * (p[1] - a[1]) - dy * (p[0] - a[0])) / length;
    let (origin, rest_of_support) = (side([0.0, 0.0]), side([-me[0], -me[1]]));
    if origin * rest_of_support > 0.0 { Some(origin.abs()) } else { Some(-origin.abs()) }
}

/// The two legs whose feet border mine on the support polygon of a standing hexapod.
fn hull_neighbours(me: LegId) -> [LegId; 2] {
    match (me.ipsilateral_front(), me.ipsilateral_rear()) {
        (Some(front), Some(rear)) => [front, rear],
        (None, Some(rear)) | (Some(rear), None) => [me.contralateral(), rear],
        (None, None) => unreachable!("every leg has an ipsilateral neighbour"),
    }
}

/// Rule 1's handshake: does an adjacent leg that also requested to lift off have priority
/// over me? `mine` is my own state of the previous tick.
pub fn must_yield(me: LegId, mine: &LegState, seen: &Observations) -> bool {
    seen.neighbours(me).into_iter().any(|n| match seen.latest[n.index()] {
        Some(other) if other.swing_request && other.phase() == LegPhase::Stance => {
            priority_key(n, &other, seen.travel) > priority_key(me, mine, seen.travel)
        }
        _ => false,
    })
}

/// Ordering of lift-off requests: further through stance first, then by [`seniority`].
fn priority_key(leg: LegId, state: &LegState, travel: Travel) -> (f64, u8, u8) {
    let (rank_segment, rank_side) = seniority(leg, travel);
    (state.progress, rank_segment, rank_side)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rules::fixtures::*;
    use schemas::LegId::{self, *};
    use schemas::{LegPhase, LegState};

    fn bit(leg: LegId) -> u8 {
        schemas::AgentId::Leg(leg).bit()
    }

    #[test]
    fn rule_19_couples_across_a_lost_middle_leg_only() {
        assert_eq!(gaps_to_couple_across(bit(L2) | bit(R3)), bit(L2));
        assert_eq!(gaps_to_couple_across(bit(L1) | bit(R3)), 0, "a lost front or hind leg is still missing");
    }

    #[test]
    fn across_a_lost_middle_leg_the_front_and_hind_legs_hold_each_other_back() {
        let all_but_l2 =
            [(L1, LegPhase::Swing), (L3, LegPhase::Stance), (R1, LegPhase::Stance), (R2, LegPhase::Stance), (R3, LegPhase::Stance)];
        let mut seen = seen(&all_but_l2, &[]);
        assert!(!held_by_swing(L3, &seen), "intact, L1 is no neighbour of L3");
        assert!(waiting_for_support(L3, &seen, true), "and the missing L2 holds L3 back");
        seen.gaps = bit(L2);
        assert_eq!(seen.neighbours(L3), [L1, R3]);
        assert_eq!(seen.neighbours(R2), [R1, R3]);
        assert!(held_by_swing(L3, &seen), "across the gap L1's swing holds L3 back");
        assert!(!waiting_for_support(L3, &seen, true), "and the lost L2 holds nobody back");
        assert!(!waiting_for_support(R2, &seen, true));
    }

    #[test]
    fn across_a_lost_middle_leg_the_guard_watches_the_edge_between_its_neighbours() {
        let standing = |leg: LegId, x: f64| {
            let y = if leg.side() == schemas::Side::Left { 0.32 } else { -0.32 };
            (leg, LegState { phase: LegPhase::Stance as u8, foot: [x, y, -0.14], leg: leg as u8, ..LegState::default() })
        };
        let mut seen = Observations::none();
        for (leg, state) in [standing(L3, -0.15), standing(R1, 0.3), standing(R2, 0.0), standing(R3, -0.24)] {
            seen.latest[leg.index()] = Some(state);
        }
        seen.gaps = bit(L2);
        // L1 lifting leaves the edge from R1 (0.3, -0.32) to L3 (-0.15, 0.32), 0.048 / 0.782 m
        // ahead of the centre of mass; intact, its edge would be R1-L2, and L2 is not there.
        let margin = support_margin_without(L1, [0.24, 0.32, -0.14], &seen).expect("both neighbours stand");
        assert!((margin - 0.048 / 0.45f64.hypot(0.64)).abs() < 1e-9, "{margin}");
        seen.gaps = 0;
        assert_eq!(support_margin_without(L1, [0.24, 0.32, -0.14], &seen), None);
    }

    #[test]
    fn rule_1_sees_only_adjacent_swings() {
        let all_standing =
            [(L1, LegPhase::Stance), (L2, LegPhase::Stance), (L3, LegPhase::Stance), (R1, LegPhase::Stance), (R3, LegPhase::Stance)];
        let mut latest = all_standing.to_vec();
        latest.push((R2, LegPhase::Swing));
        let o = seen(&latest, &[]);
        assert!(neighbour_not_supporting(L2, &o, true));
        assert!(neighbour_not_supporting(R1, &o, true));
        assert!(!neighbour_not_supporting(L1, &o, true));
        assert!(!neighbour_not_supporting(L3, &o, true));
    }

    #[test]
    fn a_dead_neighbour_inhibits_like_a_swinging_one() {
        // R2 is dead: no state. Its neighbours R1, R3 and L2 wait; the others do not.
        let o = seen(
            &[(L1, LegPhase::Stance), (L2, LegPhase::Stance), (L3, LegPhase::Stance), (R1, LegPhase::Stance), (R3, LegPhase::Stance)],
            &[],
        );
        for leg in [R1, R3, L2] {
            assert!(neighbour_not_supporting(leg, &o, true), "{leg}");
        }
        for leg in [L1, L3] {
            assert!(!neighbour_not_supporting(leg, &o, true), "{leg}");
        }
    }

    #[test]
    fn a_searching_neighbour_inhibits_unless_rule_5_is_off() {
        let o = seen(
            &[
                (L1, LegPhase::Stance),
                (L2, LegPhase::Search),
                (L3, LegPhase::Stance),
                (R1, LegPhase::Stance),
                (R2, LegPhase::Stance),
                (R3, LegPhase::Stance),
            ],
            &[],
        );
        assert!(neighbour_not_supporting(L1, &o, true));
        assert!(!neighbour_not_supporting(L1, &o, false));
    }

    #[test]
    fn only_a_swinging_neighbour_holds_a_leg_back_by_a_swing() {
        assert!(held_by_swing(L2, &seen(&[(L1, LegPhase::Swing)], &[])));
        assert!(held_by_swing(L2, &seen(&[(L3, LegPhase::LiftOff)], &[])));
        assert!(!held_by_swing(L2, &seen(&[(L1, LegPhase::Search)], &[])), "a search is no swing");
        assert!(!held_by_swing(L2, &seen(&[], &[])), "nor is a missing neighbour");
        assert!(!held_by_swing(L2, &seen(&[(R1, LegPhase::Swing)], &[])), "R1 is not adjacent to L2");
    }

    #[test]
    fn a_leg_of_my_half_waiting_for_a_missing_neighbour_holds_me_back() {
        // R3 is down: R2 waits for it. L1, two steps from R2, sees its half wait.
        let mut o = Observations::none();
        for leg in [L1, L2, L3, R1, R2] {
            o.latest[leg.index()] = Some(state(leg, LegPhase::Stance));
        }
        assert!(waiting_for_support(R2, &o, true), "R3 is missing");
        assert!(!waiting_for_support(R1, &o, true), "R1's neighbours are all there");
        o.latest[R2.index()] = Some(LegState { waiting_for_support: true, ..state(R2, LegPhase::Stance) });
        assert!(my_half_waiting(L1, &o));
        assert!(!my_half_waiting(R1, &o), "R2 is R1's neighbour, in the other half");
    }

    fn standing(leg: LegId, x: f64, y: f64) -> LegState {
        LegState { foot: [x, y, -0.14], ..state(leg, LegPhase::Stance) }
    }

    #[test]
    fn stability_guard_measures_the_edge_left_behind() {
        let mut o = Observations::none();
        // R1 lifting: the front edge becomes L1-R2.
        o.latest[L1.index()] = Some(standing(L1, 0.14, 0.32));
        o.latest[R2.index()] = Some(standing(R2, -0.1, -0.32));
        let margin = support_margin_without(R1, [0.3, -0.32, -0.14], &o).unwrap();
        // The line through (0.14, 0.32) and (-0.1, -0.32) crosses y = 0 at x = 0.02.
        assert!(margin > 0.0 && margin < 0.02, "{margin}");
        // Both far back: the centre of mass would be in front of the edge.
        o.latest[L1.index()] = Some(standing(L1, 0.0, 0.32));
        assert!(support_margin_without(R1, [0.3, -0.32, -0.14], &o).unwrap() < 0.0);
        // A middle leg's edge is the ipsilateral line, far from the centre.
        o.latest[R1.index()] = Some(standing(R1, 0.2, -0.32));
        o.latest[R3.index()] = Some(standing(R3, -0.2, -0.32));
        let middle = support_margin_without(R2, [0.0, -0.3205, -0.14], &o).unwrap();
        assert!((middle - 0.32).abs() < 1e-9, "{middle}");
        // Turning: a middle foot inside its neighbours' line holds up nothing they do not.
        let inside = support_margin_without(R2, [0.1, -0.28, -0.14], &o).unwrap();
        assert!((inside - 0.32).abs() < 1e-9, "{inside}");
        // A swinging neighbour: unknown.
        o.latest[R3.index()] = Some(state(R3, LegPhase::Swing));
        assert_eq!(support_margin_without(R2, [0.0, -0.32, -0.14], &o), None);
    }

    #[test]
    fn handshake_gives_way_to_the_more_urgent_neighbour() {
        let mut mine = state(L2, LegPhase::Stance);
        mine.swing_request = true;
        mine.progress = 1.01;
        let mut o = Observations::none();
        let mut other = state(L3, LegPhase::Stance);
        other.swing_request = true;
        other.progress = 1.02;
        o.latest[L3.index()] = Some(other);
        assert!(must_yield(L2, &mine, &o));
        // Equal progress: the rear leg goes first; the two always agree.
        other.progress = 1.01;
        o.latest[L3.index()] = Some(other);
        assert!(must_yield(L2, &mine, &o));
        let mut o3 = Observations::none();
        o3.latest[L2.index()] = Some(mine);
        assert!(!must_yield(L3, &other, &o3));
    }
}

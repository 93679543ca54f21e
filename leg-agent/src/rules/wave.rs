//! The wave and the geometry of the travel.
//!
//! - Rule 13 (ours), the first step as a wave: a cycle of the steady gait has
//!   stride / (v t_swing) + 1 swing slots ([`swing_slots`]); from [`WAVE_SLOTS`] on, the
//!   steady gait is a wave, and a first step waits for its wave predecessor (the
//!   ipsilateral leg behind it; for the hindmost pair, each other) to touch down.
//! - Which way is rear: along the travel (`schemas::Travel`, from the body command every
//!   leg receives); turning tighter than the body is wide, each side's rear is along its own
//!   travel, where the gait is two halves ([`travel`]).
//! - Rule 16 (ours), each foot's stride in proportion to its speed: the walk's stride
//!   belongs to the fastest foot; mine is that times my foot's speed over the fastest's, so
//!   on a curve every stance lasts as long ([`stride_scale`]).
//! - Rule 18 (ours), in a wave a newcomer takes its own slot: a leg coming back is no
//!   disturbance there (rule 11), and its first step lifts off as the leg behind it lands,
//!   or, for a hindmost leg, one swing before the leg ahead of it lifts off
//!   ([`my_slot_in_the_wave`]); in the air, it lands a swing after the leg behind it landed
//!   ([`since_the_leg_behind_landed`]). The others walk on, making up the governor's halt
//!   around the fault (rule 15).

use schemas::{LegId, Travel};

use super::{Observations, began_to_be_held, two_steps_away};

/// Rule 13: a steady gait with at least this many swing slots per cycle is a wave.
pub const WAVE_SLOTS: f64 = 2.5;

/// Rule 13: up to this many slots per cycle the wave's last first step (slot 3) would come a
/// cycle after its first (slot 0): it steps in slot 0 instead.
pub const FOLDED_WAVE_SLOTS: f64 = 3.05;

/// Rule 13: the swing slots of the steady gait's cycle at this stance `speed`: its cycle is
/// t_swing + stride / speed and its swings follow each other one t_swing apart, so a cycle
/// has stride / (speed t_swing) + 1 slots (2 for the tripod, 3 for the tetrapod, 6 for the
/// pentapod-like wave of the paper's Table 2). Zero for a standing body.
pub fn swing_slots(stride: f64, speed: f64, t_swing: f64) -> f64 {
    if speed > 0.0 { stride / (speed * t_swing) + 1.0 } else { 0.0 }
}

/// Where the feet stand, for telling which way each side travels and how fast the fastest
/// foot moves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Footprint {
    /// Every leg's nominal foot (body frame, by leg index).
    pub nominal_feet: [[f64; 3]; 6],
    /// How far the feet stand either side of the body's centre line (m; a middle leg's
    /// nominal foot).
    pub side_width: f64,
    /// The nominal feet's mean distance from the body's centre (m): turning in place at a
    /// yaw rate w, the feet move at about w times this.
    pub turn_radius: f64,
}

impl Footprint {
    pub fn of(robot: &schemas::RobotDescription) -> Footprint {
        let distance = |leg: LegId| {
            let [x, y, _] = robot.nominal_foot(leg);
            x.hypot(y)
        };
        Footprint {
            nominal_feet: LegId::ALL.map(|leg| robot.nominal_foot(leg)),
            side_width: robot.nominal_foot(LegId::L2)[1].abs(),
            turn_radius: LegId::ALL.into_iter().map(distance).sum::<f64>() / LegId::ALL.len() as f64,
        }
    }
}

impl Footprint {
    /// Rule 16: the ground speed of the fastest nominal foot under `body`'s command (m/s).
    pub fn fastest_ground_speed(&self, body: &schemas::BodyCommand) -> f64 {
        let speed = |foot: &[f64; 3]| crate::trajectory::ground_stance_velocity(body, &(*foot).into()).norm();
        self.nominal_feet.iter().map(speed).fold(0.0, f64::max)
    }
}

/// Rule 16: how much of the walk's stride is mine, my foot's speed over the fastest foot's
/// (exactly 1 for the fastest foot, and for every foot walking straight). Every distance
/// along my stride scales with it: the stride, the promotions and their limit, the minimum
/// stance stroke.
pub fn stride_scale(my_speed: f64, fastest_speed: f64) -> f64 {
    if fastest_speed > 0.0 { my_speed / fastest_speed } else { 1.0 }
}

/// Which way each side travels for the rules' hierarchy (see `schemas::Travel`): along the
/// body, or each side its own way when the body turns tighter than it is wide. Each side's
/// own order is our reading for a tripod's two halves (rules 8-10): where the turn's steady
/// gait is a wave instead (feet moving at `|yaw_rate| * turn_radius`, slow enough for
/// [`WAVE_SLOTS`] slots), both sides keep the body's order, because rule 13 makes the
/// hindmost pair each other's wave predecessors, and spinning the two hindmost legs stand
/// diagonally apart (measured, turning in place at 0.1 rad/s, tetrapod-like, four random
/// starts: 4.1-6.1 cycles with each side's order, 0.8-2.9 with the body's). Every leg
/// computes this from the same body command and robot, so all agree.
pub fn travel(body: &schemas::BodyCommand, footprint: Footprint, gait: &schemas::GaitSpec) -> Travel {
    let travel = Travel::of_walk(body.forward_velocity, body.yaw_rate, footprint.side_width);
    if !matches!(travel, Travel::Spin { .. }) {
        return travel;
    }
    // The walk's speed at the feet, not the governed body's (see rule 13).
    let speed = (body.yaw_rate * footprint.turn_radius).abs() / body.governor_scale.max(MIN_WALK_SCALE);
    let stride = crate::gaits::free_gait_stride(gait.stride, gait.max_stride, speed, gait.t_swing);
    if swing_slots(stride, speed, gait.t_swing) >= WAVE_SLOTS { Travel::Forward } else { travel }
}

/// Below this governor scale the command says nothing about the walk's speed.
const MIN_WALK_SCALE: f64 = 1e-3;

/// Rule 13: did a leg two steps away begin to be held back by a swing at most `window` (s)
/// ago? For a foremost leg not held itself, the swing is its diagonal hindmost leg's.
pub fn other_half_began_to_swing(me: LegId, seen: &Observations, window: f64) -> bool {
    began_to_be_held(two_steps_away(me), seen, window)
}

/// Rule 13: the leg whose touch-down is my turn in a wave: the ipsilateral leg behind me
/// along the travel; for the hindmost pair, each other.
pub fn wave_predecessor(me: LegId, travel: Travel) -> LegId {
    me.behind(travel).unwrap_or(me.contralateral())
}

/// Rule 13: did my wave predecessor touch down on this tick?
pub fn my_wave_predecessor_touched_down(me: LegId, seen: &Observations) -> bool {
    seen.touched_down(wave_predecessor(me, seen.travel))
}

/// Rule 18: where the foot of a neighbour in stance stands along its stride by its published
/// state, as time at the walk's stance `speed` (s): how long since it landed (from its AEP),
/// and how long its stance has left (to its published PEP). `None` while `neighbour` is not
/// in stance, publishes nothing or stands still.
fn stance_times(neighbour: Option<LegId>, seen: &Observations, speed: f64) -> Option<StanceTimes> {
    let state = seen.latest[neighbour?.index()].filter(|s| s.phase() == schemas::LegPhase::Stance)?;
    let [pep, aep, foot] = [state.pep, state.aep, state.foot].map(|p| nalgebra::Vector2::new(p[0], p[1]));
    let axis = (aep - pep).try_normalize(1e-9)?;
    (speed > 0.0).then(|| StanceTimes {
        since_landing: ((aep - foot).dot(&axis) / speed).max(0.0),
        left: ((foot - pep).dot(&axis) / speed).max(0.0),
    })
}

/// A stance's times by [`stance_times`] (s).
struct StanceTimes {
    since_landing: f64,
    left: f64,
}

/// Rule 18: how long the stance of the leg ahead of a hindmost leg has left (s). In a wave
/// the leg ahead lifts off as the hindmost lands, so the hindmost's slot begins one swing
/// before this runs out.
pub fn stance_left_ahead_of(me: LegId, seen: &Observations, speed: f64) -> Option<f64> {
    stance_times(me.ahead(seen.travel), seen, speed).map(|times| times.left)
}

/// Rule 18: how long ago the leg behind me landed (s). In a wave I lifted off as it landed,
/// so this is how long my swing has been going.
pub fn since_the_leg_behind_landed(me: LegId, seen: &Observations, speed: f64) -> Option<f64> {
    stance_times(me.behind(seen.travel), seen, speed).map(|times| times.since_landing)
}

/// Rule 18: is it a newcomer's turn to lift off in the wave the others walk on? A leg with
/// one behind it on its side lifts off as that one lands (`predecessor_landed`: I saw it),
/// or at once if it landed at most a swing (`t_swing`) ago, while I was down; a hindmost
/// leg when the stance of the leg ahead of it has at most one swing left, so that it lands
/// as that one lifts off.
pub fn my_slot_in_the_wave(me: LegId, seen: &Observations, predecessor_landed: bool, speed: f64, t_swing: f64) -> bool {
    match me.behind(seen.travel) {
        Some(_) => predecessor_landed || since_the_leg_behind_landed(me, seen, speed).is_some_and(|since| since <= t_swing),
        None => stance_left_ahead_of(me, seen, speed).is_some_and(|left| left <= t_swing),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rules::fixtures::*;
    use schemas::LegId::{self, *};
    use schemas::LegPhase;

    #[test]
    fn turning_in_place_each_side_has_its_own_rear_where_the_gait_is_two_halves_but_not_in_a_wave() {
        let robot = schemas::RobotDescription::default_robot();
        let footprint = Footprint::of(&robot);
        let turning = |yaw_rate| schemas::BodyCommand { yaw_rate, governor_scale: 1.0, ..Default::default() };
        assert_eq!(travel(&turning(0.2), footprint, &robot.gait), Travel::Spin { backward: schemas::Side::Left });
        assert_eq!(travel(&turning(-0.3), footprint, &robot.gait), Travel::Spin { backward: schemas::Side::Right });
        // Slow enough for rule 13's wave: the body's order.
        assert_eq!(travel(&turning(0.1), footprint, &robot.gait), Travel::Forward);
        let walking = schemas::BodyCommand { forward_velocity: 0.1, yaw_rate: 0.1, governor_scale: 1.0, ..Default::default() };
        assert_eq!(travel(&walking, footprint, &robot.gait), Travel::Forward);
    }

    #[test]
    fn on_a_curve_each_foot_strides_in_proportion_to_its_speed_so_every_stance_lasts_as_long() {
        let robot = schemas::RobotDescription::default_robot();
        let footprint = Footprint::of(&robot);
        let speed_at = |body: &schemas::BodyCommand, leg: LegId| {
            crate::trajectory::ground_stance_velocity(body, &robot.nominal_foot(leg).into()).norm()
        };
        // Radius 0.5 m, turning left: the left feet are the inner ones.
        let curve = schemas::BodyCommand { forward_velocity: 0.05, yaw_rate: 0.1, governor_scale: 1.0, ..Default::default() };
        let fastest = footprint.fastest_ground_speed(&curve);
        let stride = |leg| 0.1 * stride_scale(speed_at(&curve, leg), fastest);
        for leg in LegId::ALL {
            assert!((stride(leg) / speed_at(&curve, leg) - 0.1 / fastest).abs() < 1e-12, "{leg}'s stance lasts as long");
        }
        assert!(stride(L2) < 0.5 * stride(R2), "{} against {}", stride(L2), stride(R2));
        // Walking straight every foot is the fastest: the walk's stride, exactly.
        let straight = schemas::BodyCommand { forward_velocity: 0.1, governor_scale: 1.0, ..Default::default() };
        let fastest = footprint.fastest_ground_speed(&straight);
        assert!(LegId::ALL.into_iter().all(|leg| stride_scale(speed_at(&straight, leg), fastest) == 1.0));
    }

    #[test]
    fn a_cycle_has_two_slots_at_the_papers_speed_three_at_half_and_six_at_a_fifth_of_it() {
        assert!((swing_slots(0.1, 0.1, 1.0) - 2.0).abs() < 1e-12);
        assert!((swing_slots(0.1, 0.05, 1.0) - 3.0).abs() < 1e-12);
        assert!((swing_slots(0.1, 0.02, 1.0) - 6.0).abs() < 1e-12);
        assert_eq!(swing_slots(0.1, 0.0, 1.0), 0.0, "a standing body has no cycle");
        assert!(swing_slots(0.1, 0.1, 1.0) < WAVE_SLOTS && swing_slots(0.1, 0.05, 1.0) >= WAVE_SLOTS);
        assert!(swing_slots(0.1, 0.05, 1.0) <= FOLDED_WAVE_SLOTS && swing_slots(0.1, 0.02, 1.0) > FOLDED_WAVE_SLOTS);
    }

    #[test]
    fn a_wave_runs_from_rear_to_front_and_the_hindmost_pair_follow_each_other() {
        assert_eq!(wave_predecessor(L1, Travel::Forward), L2);
        assert_eq!(wave_predecessor(R2, Travel::Forward), R3);
        assert_eq!(wave_predecessor(L3, Travel::Forward), R3);
        assert_eq!(wave_predecessor(R3, Travel::Forward), L3);
        // Walking backwards the front legs are the hindmost.
        assert_eq!(wave_predecessor(L2, Travel::Backward), L1);
        assert_eq!(wave_predecessor(R1, Travel::Backward), L1);
        for leg in LegId::ALL {
            for travel in [Travel::Forward, Travel::Backward] {
                assert!(leg.observed_legs().contains(&wave_predecessor(leg, travel)), "{leg} must see its predecessor");
            }
        }
    }

    #[test]
    fn a_wave_turn_comes_with_the_predecessors_touch_down() {
        let o = seen(&[(L2, LegPhase::Stance)], &[(L2, LegPhase::TouchDown)]);
        assert!(my_wave_predecessor_touched_down(L1, &o));
        assert!(!my_wave_predecessor_touched_down(R1, &o), "R1 follows R2");
        let still_swinging = seen(&[(L2, LegPhase::TouchDown)], &[(L2, LegPhase::Swing)]);
        assert!(!my_wave_predecessor_touched_down(L1, &still_swinging));
    }

    #[test]
    fn a_foremost_leg_sees_its_diagonal_begin_to_swing_through_the_leg_between() {
        // L3 lifts off: L2 is held. R1, two steps from L2, sees the diagonal's swing begin.
        let mut o = Observations::none();
        o.latest[L2.index()] = Some(held(L2));
        o.held_for[L2.index()] = Some(0.02);
        assert!(other_half_began_to_swing(R1, &o, 0.1));
        o.held_for[L2.index()] = Some(0.3);
        assert!(!other_half_began_to_swing(R1, &o, 0.1), "too long ago");
    }

    /// A stance state of `leg` with its foot `left` (m) ahead of its PEP, walking forwards.
    fn standing(leg: LegId, left: f64) -> schemas::LegState {
        schemas::LegState {
            pep: [-0.05, 0.2, -0.15],
            aep: [0.05, 0.2, -0.15],
            foot: [-0.05 + left, 0.2, -0.15],
            ..state(leg, LegPhase::Stance)
        }
    }

    #[test]
    fn a_newcomer_with_a_leg_behind_it_takes_its_slot_as_that_leg_lands() {
        let mut o = Observations::none();
        assert!(my_slot_in_the_wave(L1, &o, true, 0.05, 1.0));
        assert!(!my_slot_in_the_wave(L2, &o, false, 0.05, 1.0), "L3 has not landed");
        // L3 landed 0.4 s ago, while L2 was down: L2 missed its cue and goes at once.
        o.latest[L3.index()] = Some(standing(L3, 0.08));
        assert!(my_slot_in_the_wave(L2, &o, false, 0.05, 1.0));
        // 2 s ago: L2's slot is a cycle away.
        o.latest[L3.index()] = Some(standing(L3, 0.0));
        assert!(!my_slot_in_the_wave(L2, &o, false, 0.05, 1.0));
    }

    #[test]
    fn a_hindmost_newcomer_takes_its_slot_one_swing_before_the_leg_ahead_lifts_off() {
        let mut o = Observations::none();
        // L2 stands 6 cm before its PEP: 1.2 s at 0.05 m/s, more than a 1 s swing.
        o.latest[L2.index()] = Some(standing(L2, 0.06));
        assert!((stance_left_ahead_of(L3, &o, 0.05).unwrap() - 1.2).abs() < 1e-9);
        assert!(!my_slot_in_the_wave(L3, &o, false, 0.05, 1.0));
        // 4 cm: 0.8 s left, so L3 swings now and lands as L2 lifts off.
        o.latest[L2.index()] = Some(standing(L2, 0.04));
        assert!(my_slot_in_the_wave(L3, &o, false, 0.05, 1.0));
        // Its predecessor's landing is no cue for a hindmost leg.
        o.latest[L2.index()] = Some(standing(L2, 0.06));
        assert!(!my_slot_in_the_wave(L3, &o, true, 0.05, 1.0));
    }

    #[test]
    fn a_hindmost_newcomer_waits_while_the_leg_ahead_swings_or_is_missing() {
        let mut o = Observations::none();
        assert_eq!(stance_left_ahead_of(R3, &o, 0.05), None, "R2 is missing");
        o.latest[R2.index()] = Some(state(R2, LegPhase::Swing));
        assert_eq!(stance_left_ahead_of(R3, &o, 0.05), None, "R2 swings: its stance is yet to come");
        assert!(!my_slot_in_the_wave(R3, &o, false, 0.05, 1.0));
    }

    #[test]
    fn a_newcomer_in_the_air_reads_how_long_its_swing_has_gone_from_the_landing_behind_it() {
        let mut o = Observations::none();
        // L3 landed 2 cm ago (its foot 2 cm behind its AEP at 0.05 m/s): 0.4 s.
        o.latest[L3.index()] = Some(standing(L3, 0.08));
        assert!((since_the_leg_behind_landed(L2, &o, 0.05).unwrap() - 0.4).abs() < 1e-9);
        assert_eq!(since_the_leg_behind_landed(L3, &o, 0.05), None, "nothing behind a hindmost leg");
        o.latest[L3.index()] = Some(state(L3, LegPhase::Swing));
        assert_eq!(since_the_leg_behind_landed(L2, &o, 0.05), None, "L3 has not landed");
    }
}

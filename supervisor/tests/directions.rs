//! Walking in other directions than straight ahead, in physics (the in-process harness):
//! backwards, on a circle, turning in place, and changing direction on the way.

mod support;

use body_agent::gait_analysis::GaitPattern;
use body_agent::velocity::{BodyVelocity, VelocityProfile};
use leg_agent::rules::{Rule, RuleSwitches};
use supervisor::analyse::metrics::Metrics;
use supervisor::run::setup::{InitialPose, RunSetup};
use support::{default_setup, walk_watching};

/// What a walk did: its metrics, where the body ended (x, y), and how far it turned (rad,
/// unwrapped, counter-clockwise positive).
struct Walk {
    metrics: Metrics,
    end: [f64; 2],
    turned: f64,
    body_ground_contact: bool,
}

fn walk(profile: VelocityProfile, init: InitialPose, seconds: f64) -> Walk {
    let setup = RunSetup { profile, init, ..default_setup() };
    let (mut turned, mut last_yaw, mut end, mut contact) = (0.0, None, [0.0; 2], false);
    let metrics = walk_watching(&setup, seconds, |tick| {
        let [qx, qy, qz, qw] = tick.body_state.orientation;
        let yaw = (2.0 * (qw * qz + qx * qy)).atan2(1.0 - 2.0 * (qy * qy + qz * qz));
        if let Some(previous) = last_yaw {
            let step: f64 = yaw - previous;
            turned += (step + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
        }
        last_yaw = Some(yaw);
        end = [tick.body_state.position[0], tick.body_state.position[1]];
        contact |= tick.body_state.body_ground_contact;
    });
    Walk { metrics, end, turned, body_ground_contact: contact }
}

/// How long after a change at `from` the walk was steady again (s), and that in median step
/// periods; `None` if it was not before `until`.
fn steady_again(walk: &Walk, from: f64, until: f64) -> (Option<f64>, Option<f64>) {
    let gait = walk.metrics.gait();
    let settled = gait.reconvergence_time(from, until);
    (settled, settled.zip(gait.median_period()).map(|(s, period)| s / period))
}

#[test]
fn walking_backwards_from_a_random_start_settles_into_a_tripod() {
    let walk = walk(VelocityProfile::forward(-0.1), InitialPose::Random, 20.0);
    assert_eq!(walk.metrics.pattern(), GaitPattern::TripodLike);
    assert!(walk.metrics.convergence_time().is_some_and(|t| t < 8.0), "{:?}", walk.metrics.convergence_time());
    assert!(walk.end[0] < -1.6 && walk.end[1].abs() < 0.1, "ended at {:?}", walk.end);
    assert!(!walk.body_ground_contact);
}

#[test]
fn walking_sideways_settles_into_a_steady_gait() {
    let sideways = BodyVelocity { forward: 0.0, lateral: 0.05, yaw_rate: 0.0 };
    let walk = walk(VelocityProfile::Constant(sideways), InitialPose::Nominal, 30.0);
    assert!(walk.metrics.convergence_time().is_some(), "sideways did not converge in 30 s");
    assert_ne!(walk.metrics.pattern(), GaitPattern::Irregular);
    assert!(walk.end[1] > 1.35 && walk.end[0].abs() < 0.1, "ended at {:?}", walk.end);
    assert!(!walk.body_ground_contact);
}

#[test]
fn a_circle_of_radius_1_m_closes_within_a_tenth_of_its_circumference() {
    let circle = BodyVelocity { forward: 0.1, lateral: 0.0, yaw_rate: 0.1 };
    let period = std::f64::consts::TAU / circle.yaw_rate;
    let walk = walk(VelocityProfile::Constant(circle), InitialPose::Nominal, period);
    let circumference = std::f64::consts::TAU * 1.0;
    let miss = walk.end[0].hypot(walk.end[1]);
    assert!(miss < 0.1 * circumference, "ended {miss:.3} m from the start");
    assert!((walk.turned - std::f64::consts::TAU).abs() < 0.1 * std::f64::consts::TAU, "turned {:.1} deg", walk.turned.to_degrees());
    assert!(!walk.body_ground_contact);
}

/// Rule 16: on a curve of radius 0.5 m the inner feet move at a quarter of the outer feet's
/// speed; with every leg striding S the inner middle leg stepped once for every two steps of
/// the others (steady, but not one period: irregular by the metric). With each foot striding
/// in proportion to its speed every stance lasts as long. Measured (30 s, nominal start):
/// 1.72 cycles, tripod-like; irregular without the rule.
#[test]
fn on_a_tight_curve_all_six_legs_step_at_one_period_because_each_foot_strides_in_proportion_to_its_speed() {
    let curve = VelocityProfile::Constant(BodyVelocity { forward: 0.05, lateral: 0.0, yaw_rate: 0.1 });
    let on = walk(curve.clone(), InitialPose::Nominal, 30.0);
    let cycles = on.metrics.convergence_time().zip(on.metrics.gait().median_period()).map(|(t, period)| t / period);
    assert!(cycles.is_some_and(|c| c < 2.0), "the 0.5 m curve converged after {cycles:?} cycles");
    assert_eq!(on.metrics.pattern(), GaitPattern::TripodLike);
    let setup = RunSetup { profile: curve, switches: RuleSwitches::ALL_ON.without(Rule::StrideToSpeed), ..default_setup() };
    let off = walk_watching(&setup, 30.0, |_| {});
    assert_eq!(off.pattern(), GaitPattern::Irregular, "without rule 16 the inner middle leg steps every other time");
}

/// Measured: converged at 0.84 cycles (1.63 s), tripod-like, every leg at one period; 1.33
/// cycles before each foot strode in proportion to its speed (rule 16). At
/// 3.43 cycles while both sides kept the body's one rear-to-front order (it ran with one
/// side's travel and against the other's, and the sides drifted apart); irregular while rule
/// 1's stability guard took a middle foot standing inside its neighbours' support edge for
/// one holding the body up.
#[test]
fn turning_in_place_makes_a_full_turn_on_the_spot_in_a_steady_gait() {
    let turn = BodyVelocity { forward: 0.0, lateral: 0.0, yaw_rate: 0.2 };
    let walk = walk(VelocityProfile::Constant(turn), InitialPose::Nominal, std::f64::consts::TAU / turn.yaw_rate);
    let converged = walk.metrics.convergence_time();
    let cycles = converged.zip(walk.metrics.gait().median_period()).map(|(t, period)| t / period);
    assert!(cycles.is_some_and(|c| c < 2.0), "turning in place converged at {converged:?} s, {cycles:?} cycles");
    assert_eq!(walk.metrics.pattern(), GaitPattern::TripodLike);
    assert!((walk.turned - std::f64::consts::TAU).abs() < 0.1 * std::f64::consts::TAU, "turned {:.1} deg", walk.turned.to_degrees());
    assert!(walk.end[0].hypot(walk.end[1]) < 0.05, "drifted to {:?}", walk.end);
    assert!(!walk.body_ground_contact);
}

/// Measured: 0.93 cycles (1.86 s: L1's half lifts off 1.86 s after the reversal, the other
/// half 1.0 s before it, every period after within 3 % of P*); 1.42 cycles while the metric
/// judged R1's first lift-off by its phase in L1's 3.41 s cycle across the reversal. Without
/// rule 15 (a stance making up a deep slowdown) the governor slows the reversal's first step
/// deeply, R3 lands just too late to step with its half, waits a step and rejoins it one
/// cycle later (2.70 cycles by the metric of before). Over eight random starts (seeds 0-7)
/// 0-1.77 cycles, median 0.67.
#[test]
fn reversing_on_the_way_the_gait_is_steady_again_within_one_and_a_half_cycles() {
    let profile: VelocityProfile = "0:0.1,0,0;10:-0.1,0,0".parse().unwrap();
    let walk = walk(profile, InitialPose::Nominal, 25.0);
    let (settled, cycles) = steady_again(&walk, 10.0, 25.0);
    eprintln!("reversed at 10 s: steady again after {settled:?} s = {cycles:?} cycles; ended at {:?}", walk.end);
    assert!(cycles.is_some_and(|c| c <= 1.5), "{settled:?} s, {cycles:?} cycles");
    assert!(walk.end[0].abs() < 0.6, "ended at {:?}", walk.end);
    assert!(!walk.body_ground_contact);
}

/// A change of speed that changes the steady gait (0.05 -> 0.1 m/s: a tetrapod's wave to two
/// tripods) is a new walk for rule 11: the next steps are first steps, and the tripods form
/// in one step. Measured: 0.97 s (0.48 cycles), 2.9 s (1.45 cycles) when only a new direction
/// counted.
#[test]
fn speeding_up_from_a_tetrapods_walk_to_a_tripods_the_gait_is_steady_again_within_a_cycle() {
    let profile: VelocityProfile = "0:0.05,0,0;12:0.1,0,0".parse().unwrap();
    let walk = walk(profile, InitialPose::Random, 45.0);
    let (settled, cycles) = steady_again(&walk, 12.0, 45.0);
    eprintln!("0.05 -> 0.1 m/s at 12 s: steady again after {settled:?} s = {cycles:?} cycles");
    assert!(cycles.is_some_and(|c| c <= 1.0), "{settled:?} s, {cycles:?} cycles");
    assert_eq!(walk.metrics.pattern(), GaitPattern::TripodLike);
    assert!(!walk.body_ground_contact);
}

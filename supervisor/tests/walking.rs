//! The robot in physics, all agents in one process (the in-process harness): standing,
//! the periodic gaits of Table 2, the paper's free-gait experiment, determinism.

mod support;

use body_agent::velocity::VelocityProfile;
use leg_agent::GaitMode;
use leg_agent::gaits::PeriodicGait;
use leg_agent::rules::{Rule, RuleSwitches};
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use supervisor::run::in_process::InProcess;
use supervisor::run::setup::{InitialPose, RunSetup};
use support::{default_setup, walk};

fn setup(mode: GaitMode, speed: f64, init: InitialPose, seed: u64) -> RunSetup {
    RunSetup { mode, profile: VelocityProfile::forward(speed), init, seed, ..default_setup() }
}

fn feet_in_world(harness: &InProcess, tibia_length: f64) -> [Vector3<f64>; 6] {
    let (_, links) = harness.physics.world.link_poses();
    links.map(|leg| {
        let t = leg[2];
        let q = UnitQuaternion::from_quaternion(Quaternion::new(t[6], t[3], t[4], t[5]));
        Vector3::new(t[0], t[1], t[2]) + q * Vector3::new(tibia_length, 0.0, 0.0)
    })
}

#[test]
fn standing_with_controllers_for_10_s() {
    let setup = setup(GaitMode::Free, 0.0, InitialPose::Nominal, 0);
    let mut harness = InProcess::new(&setup);
    let tibia = setup.robot.leg.tibia.length;
    let ticks_per_second = (1.0 / setup.robot.physics.control_period) as usize;
    for _ in 0..ticks_per_second / 2 {
        harness.step().unwrap();
    }
    let height0 = harness.step().unwrap().body_state.position[2];
    let feet0 = feet_in_world(&harness, tibia);
    let (mut drift, mut slide) = (0.0f64, 0.0f64);
    for _ in 0..10 * ticks_per_second {
        let messages = harness.step().unwrap();
        drift = drift.max((messages.body_state.position[2] - height0).abs());
        for (now, start) in feet_in_world(&harness, tibia).iter().zip(&feet0) {
            slide = slide.max((now - start).xy().norm());
        }
        assert!(messages.leg_states.iter().flatten().all(|s| s.phase() == schemas::LegPhase::Stance));
    }
    eprintln!("standing 10 s with controllers: height drift {:.3} mm, foot slide {:.3} mm", drift * 1e3, slide * 1e3);
    assert!(drift < 1e-3, "body height drifted {drift} m");
    assert!(slide < 2e-3, "a foot slid {slide} m");
}

#[test]
fn periodic_gaits_walk_at_table_2_speeds_in_physics() {
    for (gait, table) in [(PeriodicGait::Tripod, 0.100), (PeriodicGait::Tetrapod, 0.050), (PeriodicGait::Pentapod, 0.020)] {
        let mut setup = setup(GaitMode::Periodic(gait), table, InitialPose::Nominal, 0);
        setup.robot.gait.stride = 0.1;
        let metrics = walk(&setup, 15.0);
        let speed = metrics.mean_speed().unwrap();
        let (lateral, yaw) = metrics.lateral_and_yaw();
        eprintln!(
            "{gait}: {speed:.4} m/s (Table 2 {table}), lateral {:.1} mm over {:.3} m, yaw {yaw:.2} deg, min body height {:.3} m",
            lateral * 1e3,
            metrics.distance(),
            metrics.min_body_height()
        );
        assert!((speed / table - 1.0).abs() < 0.10, "{gait}: {speed} m/s");
        assert!(lateral.abs() < 0.05 * metrics.distance(), "{gait}: drifted {lateral} m sideways");
        assert!(yaw.abs() < 3.0, "{gait}: turned {yaw} deg");
        assert!(!metrics.body_ground_contact(), "{gait}: body touched the ground");
    }
}

/// The headline, guarded: the paper's experiment (0.1 m/s, t_swing 1 s, random starts) locks
/// within about one step on ten fixed starts in physics: median at most 1.5 s, none beyond
/// the README's target of 4 s (over 100 starts the README gives p95 1.35 s, max 2.10 s).
/// Measured: 1.03-1.36 s, and 3.98 s for seed 107, whose L3 and R2 drift 0.04 cycles from
/// their first lift-off phase, just across the metric's 0.05-cycle tolerance for two more
/// cycles (so with 0.5 ms steps too; with the 1 ms steps of before 2026-12-21 it stayed
/// inside, 1.0 s). Deterministic: a failure here is a slower gait, not noise.
#[test]
fn the_papers_experiment_converges_within_about_one_step_from_ten_fixed_random_starts() {
    let times: Vec<(u64, Option<f64>)> =
        (100..110).map(|seed| (seed, walk(&setup(GaitMode::Free, 0.1, InitialPose::Random, seed), 20.0).convergence_time())).collect();
    let mut converged: Vec<f64> = times.iter().filter_map(|&(_, t_c)| t_c).collect();
    converged.sort_by(f64::total_cmp);
    assert_eq!(converged.len(), times.len(), "starts that did not converge: {times:?}");
    assert!(converged[converged.len() / 2] <= 1.5 && converged[converged.len() - 1] < 4.0, "convergence times: {times:?}");
}

/// Rule 15: at the fastest speed the first step slows the body deeply (the stride is 0.15 m
/// and a standing rear leg nears its rear limit); without the slowdown made up, the rear
/// legs fall behind their half-mates and the gait is steady only after about 2.7 cycles.
/// Measured (seeds 0 and 1, 20 s): 0.58 and 0.63 cycles on, 2.59 and 2.70 off.
#[test]
fn at_the_fastest_speed_the_tripods_lock_within_a_cycle_because_a_stance_makes_up_a_deep_slowdown() {
    for seed in [0, 1] {
        let cycles = |setup: RunSetup| walk(&setup, 20.0).convergence_cycles();
        let on = cycles(setup(GaitMode::Free, 0.15, InitialPose::Random, seed));
        let off = cycles(RunSetup {
            switches: RuleSwitches::ALL_ON.without(Rule::MakeUpSlowdown),
            ..setup(GaitMode::Free, 0.15, InitialPose::Random, seed)
        });
        eprintln!("0.15 m/s, seed {seed}: steady after {on:?} cycles with rule 15, {off:?} without");
        assert!(on.is_some_and(|c| c <= 1.0), "seed {seed}: {on:?} cycles");
        assert!(off.is_none_or(|c| c > 2.0), "seed {seed}: without rule 15 {off:?} cycles");
    }
}

#[test]
fn the_free_gait_from_random_phases_converges_at_constant_speed() {
    for seed in 0..3 {
        let metrics = walk(&setup(GaitMode::Free, 0.1, InitialPose::Random, seed), 30.0);
        let t_c = metrics.convergence_time();
        let (speed, cv) = (metrics.mean_speed().unwrap(), metrics.speed_cv().unwrap());
        eprintln!(
            "free gait seed {seed}: converged at {t_c:?} s, {} (duty factor {:.3}), {speed:.4} m/s, speed CV {cv:.3}, \
             max joint accel {:.0} rad/s^2, stability {:?} (stance phases), {:?} (loaded feet)",
            metrics.pattern().as_str(),
            metrics.duty_factor().unwrap(),
            metrics.max_joint_acceleration(),
            metrics.planned_stability(),
            metrics.measured_stability()
        );
        assert!(t_c.is_some_and(|t| t < 20.0), "seed {seed}: no convergence");
        assert!((speed / 0.1 - 1.0).abs() < 0.10, "seed {seed}: {speed} m/s");
        assert!(cv < 0.1, "seed {seed}: speed CV {cv}");
        assert!(!metrics.body_ground_contact());
        // The paper's parameters (the defaults) end tripod-like.
        assert_eq!(metrics.pattern(), body_agent::gait_analysis::GaitPattern::TripodLike, "seed {seed}");
        // Both stability figures are finite; by the legs' own states the centre of mass never
        // leaves the support and three legs always stand.
        let planned = metrics.planned_stability();
        let (measured, pressure) = metrics.measured_stability();
        assert!(planned.min_margin.is_some_and(|m| m > 0.0 && m.is_finite()), "seed {seed}: {planned:?}");
        assert_eq!((planned.below_zero, planned.fewer_than_three_feet), (0, 0), "seed {seed}: {planned:?}");
        assert!(measured.min_margin.is_some_and(f64::is_finite) && pressure.min_margin.is_some_and(f64::is_finite));
        // The stance legs' odometry agrees with the ground truth within 5 %: no slipping.
        let (odometry, truth) = (metrics.odometry_distance(), metrics.distance());
        assert!((odometry / truth - 1.0).abs() < 0.05, "seed {seed}: odometry {odometry} m, truth {truth} m");
    }
}

/// Rule 4 in physics: the buffered trajectory keeps the joints from jerking at lift-off and
/// touch-down; without the buffers the joint accelerations spike.
#[test]
fn buffers_keep_the_joints_smooth() {
    let mut with = setup(GaitMode::Free, 0.1, InitialPose::Random, 1);
    let mut without = with.clone();
    without.switches = without.switches.with(Rule::VelocityMatching, false);
    with.switches = with.switches.with(Rule::VelocityMatching, true);
    let (smooth, jerky) = (walk(&with, 20.0).max_joint_acceleration(), walk(&without, 20.0).max_joint_acceleration());
    eprintln!("max joint acceleration: {smooth:.0} rad/s^2 with buffers, {jerky:.0} rad/s^2 without");
    assert!(jerky > 1.5 * smooth);
}

#[test]
fn the_same_seed_gives_the_same_walk_bit_for_bit() {
    let setup = setup(GaitMode::Free, 0.1, InitialPose::Random, 7);
    let (a, b) = (walk(&setup, 5.0), walk(&setup, 5.0));
    // The digest folds in every field of every message: the same messages, bit for bit.
    assert_eq!(a.digest(), b.digest());
    assert_eq!(a.final_pose().map(f64::to_bits), b.final_pose().map(f64::to_bits));
    let other = walk(&RunSetup { seed: 8, ..setup }, 5.0);
    assert_ne!(a.digest(), other.digest(), "another seed, another walk");
}

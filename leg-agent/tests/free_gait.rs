//! The free gait on ideal ground: the paper's experiment (t_swing = 1 s, 0.1 m/s, legs
//! starting at random positions between AEP and PEP) without physics, and what each rule
//! contributes. Seeds are fixed (0..N), so every run is reproducible.

mod support;

use body_agent::gait_analysis::GaitPattern;
use leg_agent::rules::{Rule, RuleSwitches};
use leg_agent::{ControllerConfig, GaitMode};
use schemas::{LegId, RobotDescription};
use support::{IdealGround, distribution, walking};

const DT: f64 = 0.01;
const SPEED: f64 = 0.1;

fn run(seed: u64, switches: RuleSwitches, governor: bool, seconds: f64) -> IdealGround {
    run_with(RobotDescription::default_robot(), seed, switches, governor, seconds)
}

/// The same at the longest stride, S = S_max = 0.2 m: at 0.1 m/s a tetrapod-like gait
/// (beta 2/3, period 3 s) in which legs mostly lift off at their own PEP, so rules 2 and 3
/// decide the timing. At the default S = 0.1 m the tripod's legs are held by rule 1 through
/// their whole stance and promotions change nothing measurable (50 seeds: convergence
/// median/p95/max 1.21/1.39/1.60 s with rules 2 and 3 and without): their effects are
/// measured here, with rule 13 off: three slots a cycle make this a wave's speed, where rule
/// 13 forms the wave in the first step and would hide what rules 2 and 3 do over the steps
/// after it.
fn run_at_max_stride(seed: u64, switches: RuleSwitches, seconds: f64) -> IdealGround {
    let mut robot = RobotDescription::default_robot();
    robot.gait.stride = robot.gait.max_stride;
    run_with(robot, seed, switches.without(Rule::FirstStepWave), true, seconds)
}

fn run_with(robot: RobotDescription, seed: u64, switches: RuleSwitches, governor: bool, seconds: f64) -> IdealGround {
    run_at_speed(robot, SPEED, seed, switches, governor, seconds)
}

fn run_at_speed(mut robot: RobotDescription, speed: f64, seed: u64, switches: RuleSwitches, governor: bool, seconds: f64) -> IdealGround {
    robot.body_control.governor = governor;
    let mut config = ControllerConfig::new(&robot, DT, GaitMode::Free);
    config.switches = switches;
    let body = walking(speed, &robot, DT, true);
    let mut harness = IdealGround::random(robot, config, body, seed);
    harness.run(seconds);
    harness
}

/// Mean delay from `from`'s touch-downs to `to`'s next lift-off, after `since` seconds.
fn wave_lag(harness: &IdealGround, from: LegId, to: LegId, since: f64) -> f64 {
    let lift_offs = harness.recorder.lift_offs(to);
    let lags: Vec<f64> = harness
        .recorder
        .touch_downs(from)
        .iter()
        .filter(|&&t| t > since)
        .filter_map(|&t| lift_offs.iter().find(|&&l| l >= t).map(|l| l - t))
        .collect();
    lags.iter().sum::<f64>() / lags.len() as f64
}

#[test]
fn from_200_random_starts_the_free_gait_settles_safely() {
    let mut convergence = Vec::new();
    let mut margins = Vec::new();
    for seed in 0..200 {
        let h = run(seed, RuleSwitches::ALL_ON, true, 40.0);
        let r = &h.recorder;
        assert_eq!(r.adjacent_overlap_ticks(), 0, "seed {seed}: adjacent legs swung together");
        assert!(h.min_margin > 0.0, "seed {seed}: centre of mass left the support ({} m)", h.min_margin);
        assert_eq!(h.forced_lift_offs(), 0, "seed {seed}: a leg reached its rear limit");
        assert_eq!(h.ik_failures(), 0, "seed {seed}: a foot left the workspace");
        assert!(h.max_stance_slip < 1e-9, "seed {seed}: stance foot slid {} m", h.max_stance_slip);
        let t_c = r.convergence_time().unwrap_or_else(|| panic!("seed {seed}: did not converge"));
        // The paper's S = 100 mm at 0.1 m/s and 1 s swing: 1 s stance, beta 1/2, period 2 s.
        assert_eq!(r.pattern(), GaitPattern::TripodLike, "seed {seed}");
        let period = r.mean_period(t_c).unwrap();
        assert!((period - 2.0).abs() < 0.1, "seed {seed}: period {period}");
        convergence.push(t_c);
        margins.push(h.min_margin);
    }
    let (median, p95, max) = distribution(convergence);
    let (margin_median, _, _) = distribution(margins.clone());
    let margin_min = margins.iter().copied().fold(f64::INFINITY, f64::min);
    eprintln!(
        "free gait, 200 seeds: convergence time median {median:.2} s, p95 {p95:.2} s, max {max:.2} s; \
         min stability margin {margin_min:.3} m (median over seeds {margin_median:.3} m)"
    );
    // Our target for the paper's experiment (its one run: "approximately 3 s").
    assert!(p95 <= 3.0 && max <= 4.0, "p95 {p95:.2} s, max {max:.2} s");
}

/// Convergence times (s) of the paper's experiment from random starts 0..`seeds`, 20 s each
/// (60 s for a run that did not converge), and how many first swings rule 10 took back.
fn first_steps(switches: RuleSwitches, seeds: u64) -> (Vec<f64>, u64) {
    let runs: Vec<IdealGround> = (0..seeds).map(|seed| run(seed, switches, true, 20.0)).collect();
    for (seed, h) in runs.iter().enumerate() {
        assert_eq!(h.recorder.adjacent_overlap_ticks(), 0, "seed {seed}: adjacent legs swung together");
        assert!(h.min_margin > 0.0, "seed {seed}: centre of mass left the support ({} m)", h.min_margin);
    }
    let times = runs.iter().map(|h| h.recorder.convergence_time().unwrap_or(60.0)).collect();
    (times, runs.iter().map(IdealGround::yielded_first_swings).sum())
}

/// [`first_steps`] with every rule on, which each rule's test compares against: run once.
fn first_steps_all_on() -> &'static (Vec<f64>, u64) {
    static ALL_ON: std::sync::OnceLock<(Vec<f64>, u64)> = std::sync::OnceLock::new();
    ALL_ON.get_or_init(|| first_steps(RuleSwitches::ALL_ON, 100))
}

fn slower_than(times: &[f64], seconds: f64) -> usize {
    times.iter().filter(|&&t| t > seconds).count()
}

/// Rules 8-10 (the first step) form the two halves of the legs, the tripods, in the first
/// step: without rule 8 a leg's first lift-off waits for its PEP, the halves lift off
/// piecemeal and the gait locks two steps later. Measured (100 starts, median / p95 / max):
/// 1.20 / 1.42 / 1.61 s with it, 2.45 / 3.65 / 4.64 s without (2.83 / 4.04 / 5.24 s without
/// rule 17 as well, which lands a late first step with its half).
#[test]
fn without_rule_8_the_halves_form_only_in_later_steps() {
    let (on, _) = first_steps_all_on();
    let (off, _) = first_steps(RuleSwitches::ALL_ON.without(Rule::FirstStepJoin), 100);
    let ((on_median, on_p95, on_max), (off_median, off_p95, off_max)) = (distribution(on.clone()), distribution(off));
    eprintln!(
        "convergence median/p95/max: {on_median:.2}/{on_p95:.2}/{on_max:.2} s with rule 8, \
         {off_median:.2}/{off_p95:.2}/{off_max:.2} s without"
    );
    assert!(on_median < 1.5 && off_median > 2.0);
}

/// Without rule 9 a first step that comes while the other half swings lifts off anyway
/// (a front or rear leg next to nothing swinging but its diagonal), and the halves come out
/// mixed: some starts then take more than 3 s.
#[test]
fn without_rule_9_first_steps_swing_into_the_other_half() {
    let (on, _) = first_steps_all_on();
    let (off, _) = first_steps(RuleSwitches::ALL_ON.without(Rule::FirstStepWait), 100);
    let (on_late, off_late) = (slower_than(on, 3.0), slower_than(&off, 3.0));
    eprintln!("starts converging after 3 s: {on_late}/100 with rule 9, {off_late}/100 without");
    assert!(on_late == 0 && off_late >= 3);
}

/// Two diagonally opposite legs can decide on the same tick to make their first step, before
/// either can see the other; rule 10 takes back the front one's. It fires rarely, and
/// without it those starts take more than 4 s.
#[test]
fn rule_10_settles_a_same_tick_clash_of_diagonal_first_steps() {
    let (on, yielded) = first_steps_all_on();
    let (off, none) = first_steps(RuleSwitches::ALL_ON.without(Rule::FirstStepYield), 100);
    let (on_late, off_late) = (slower_than(on, 4.0), slower_than(&off, 4.0));
    eprintln!("rule 10 took back {yielded} first swings in 100 starts; starts converging after 4 s: {on_late} with it, {off_late} without");
    assert_eq!(none, 0);
    assert!((1..=10).contains(yielded));
    assert!(on_late == 0 && off_late >= 1);
}

/// Convergence in cycles of the steady period from random starts 0..`seeds` at `speed`,
/// 60 s each (99 for a run that did not converge), after checking each run is safe and
/// settles into `pattern`.
fn wave_first_steps(speed: f64, switches: RuleSwitches, seeds: u64, pattern: GaitPattern) -> Vec<f64> {
    (0..seeds)
        .map(|seed| {
            let h = run_at_speed(RobotDescription::default_robot(), speed, seed, switches, true, 60.0);
            let r = &h.recorder;
            assert_eq!(r.adjacent_overlap_ticks(), 0, "seed {seed}: adjacent legs swung together");
            assert!(h.min_margin > 0.0, "seed {seed}: centre of mass left the support ({} m)", h.min_margin);
            assert_eq!(r.pattern(), pattern, "seed {seed}");
            r.convergence_time().map_or(99.0, |t_c| t_c / r.steady_period().unwrap())
        })
        .collect()
}

/// Rule 13 (the first step as a wave): at 0.02 m/s (six slots a cycle) and 0.05 m/s (three)
/// the steady gait is a wave, not two halves; with the rule the first steps form it, every
/// start locks within 1.5 cycles; without it (rules 8-10 form halves) the legs drift into
/// the wave, some starts over two cycles or more. Measured (50 starts, cycles, median /
/// max): 0.51 / 0.52 with it, 1.64 / 1.97 without at 0.02 m/s; 0.69 / 0.69 and 1.14 / 2.79
/// at 0.05 m/s (by the metric of before 2026-12-24, which judged the first lift-offs in
/// L1's disturbed cycles too, about 2.4 and 1.7 cycles median without).
#[test]
fn at_a_waves_speed_the_first_steps_form_the_wave() {
    for (speed, pattern) in [(0.02, GaitPattern::PentapodLike), (0.05, GaitPattern::TetrapodLike)] {
        let on = wave_first_steps(speed, RuleSwitches::ALL_ON, 50, pattern);
        let off = wave_first_steps(speed, RuleSwitches::ALL_ON.without(Rule::FirstStepWave), 50, pattern);
        let ((on_median, on_p95, on_max), (off_median, _, off_max)) = (distribution(on), distribution(off));
        eprintln!(
            "{speed} m/s, 50 starts, convergence in cycles median/p95/max: {on_median:.2}/{on_p95:.2}/{on_max:.2} with rule 13, \
             {off_median:.2}/-/{off_max:.2} without"
        );
        assert!(on_max <= 1.5, "{speed} m/s: {on_max:.2} cycles");
        assert!(off_max > 1.5, "{speed} m/s without rule 13: {off_max:.2} cycles at most");
    }
}

#[test]
fn without_rule_1_adjacent_legs_swing_together_and_the_body_tips() {
    let off = RuleSwitches::ALL_ON.without(Rule::Inhibition);
    let mut overlapping = 0;
    let mut tipping = 0;
    for seed in 0..50 {
        let h = run(seed, off, true, 40.0);
        overlapping += usize::from(h.recorder.adjacent_overlap_ticks() > 0);
        tipping += usize::from(h.min_margin < 0.0);
    }
    eprintln!("rule 1 off, 50 seeds: {overlapping} with adjacent legs swinging together, {tipping} statically unstable");
    assert!(overlapping >= 45 && tipping >= 45);
}

/// Rules 2 and 3 make the wave: with them a leg lifts off right after its posterior
/// ipsilateral neighbour touches down (two ticks: the rule-1 handshake); without them it
/// waits until it reaches its own PEP, and the gait settles more slowly or not into one
/// period.
#[test]
fn rules_2_and_3_propagate_a_rear_to_front_wave() {
    let off = RuleSwitches::ALL_ON.without(Rule::LiftOffPromotion).without(Rule::TouchDownPromotion);
    let (mut lag_on, mut lag_off, mut irregular_off) = (0.0, 0.0, 0);
    for seed in 0..30 {
        let on = run_at_max_stride(seed, RuleSwitches::ALL_ON, 60.0);
        let without = run_at_max_stride(seed, off, 60.0);
        for (from, to) in [(LegId::L3, LegId::L2), (LegId::L2, LegId::L1), (LegId::R3, LegId::R2), (LegId::R2, LegId::R1)] {
            lag_on += wave_lag(&on, from, to, 30.0) / 120.0;
            lag_off += wave_lag(&without, from, to, 30.0) / 120.0;
        }
        let period = without.recorder.mean_period(30.0).unwrap();
        irregular_off += usize::from((period - 3.0).abs() > 0.05);
    }
    eprintln!(
        "posterior touch-down -> anterior lift-off: {lag_on:.3} s with rules 2+3, {lag_off:.3} s without; \
         without them {irregular_off}/30 seeds settle off the 3 s period"
    );
    assert!(lag_on < 0.05 && lag_off > 0.2);
    assert!(irregular_off >= 5);
}

/// Median and 95th percentile of the convergence time over `seeds`, at the longest stride.
fn convergence(switches: RuleSwitches, seeds: u64) -> (f64, f64) {
    let times: Vec<f64> =
        (0..seeds).map(|seed| run_at_max_stride(seed, switches, 60.0).recorder.convergence_time().unwrap_or(60.0)).collect();
    let (median, p95, _) = distribution(times);
    (median, p95)
}

#[test]
fn rule_3_speeds_up_convergence() {
    let (on, on_p95) = convergence(RuleSwitches::ALL_ON, 50);
    let (off, off_p95) = convergence(RuleSwitches::ALL_ON.without(Rule::TouchDownPromotion), 50);
    eprintln!("convergence median/p95: {on:.1}/{on_p95:.1} s with rule 3, {off:.1}/{off_p95:.1} s without");
    assert!(off > 1.5 * on && off_p95 > 1.5 * on_p95);
}

/// Rule 2's effect is small once rule 3 is on (both promote the same leg, rule 2 at the
/// promoter's lift-off, when that leg is usually still inhibited by the promoter's swing);
/// it still shortens convergence.
#[test]
fn rule_2_shortens_convergence_a_little() {
    let (on, _) = convergence(RuleSwitches::ALL_ON, 50);
    let (off, _) = convergence(RuleSwitches::ALL_ON.without(Rule::LiftOffPromotion), 50);
    eprintln!("convergence median: {on:.2} s with rule 2, {off:.2} s without");
    assert!(off > on);
}

/// Rule 4, velocity matching, is the trajectory's buffers: without them the foot hits the
/// ground moving at the swing's cruise velocity.
#[test]
fn rule_4_lands_the_foot_at_ground_speed() {
    let touch_down_speed = |velocity_matching: bool| {
        let mut robot = RobotDescription::default_robot();
        // Constant body speed: the buffers are planned for the speed at lift-off.
        robot.body_control.governor = false;
        let mut config = ControllerConfig::new(&robot, DT, GaitMode::Free);
        config.switches = config.switches.with(Rule::VelocityMatching, velocity_matching);
        let body = walking(SPEED, &robot, DT, true);
        let mut h = IdealGround::new(robot, config, body, [0.1, 0.0, -0.1, -0.1, 0.1, 0.0]);
        h.keep_history = true;
        h.run(20.0);
        // Ground-relative horizontal foot speed over the last tick before each touch-down (a
        // finite difference: the buffered foot is still decelerating, by under 3 mm/s).
        let mut worst: f64 = 0.0;
        for window in h.feet_history.windows(3) {
            let (before, landing, after) = (&window[0], &window[1], &window[2]);
            for leg in 0..6 {
                if landing.2[leg].is_swing() && !after.2[leg].is_swing() {
                    let v = (landing.1[leg] - before.1[leg]) / DT;
                    worst = worst.max((v.x + h.command.forward_velocity).hypot(v.y));
                }
            }
        }
        worst
    };
    let (with, without) = (touch_down_speed(true), touch_down_speed(false));
    eprintln!("touch-down foot speed over ground: {with:.4} m/s with buffers, {without:.3} m/s without");
    assert!(with < 0.003, "{with}");
    assert!(without > 0.2, "{without}");
}

#[test]
fn the_governor_keeps_transients_statically_stable() {
    let mut unstable_without = 0;
    for seed in 0..50 {
        unstable_without += usize::from(run(seed, RuleSwitches::ALL_ON, false, 20.0).min_margin < 0.0);
    }
    eprintln!("without the body's stability governor {unstable_without}/50 random starts tip in the transient");
    assert!(unstable_without > 5);
}

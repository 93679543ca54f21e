//! The gait heals from faults and changes of direction within about one cycle (rules 11,
//! 12 and 17, `leg_agent::rules`), in physics (the in-process harness, deterministic).

mod support;

use leg_agent::rules::{Rule, RuleSwitches};
use supervisor::analyse::metrics::Metrics;
use supervisor::analyse::restarts::{RestartEntry, restart_entries};
use supervisor::run::faults::{Fault, FaultSchedule};
use supervisor::run::in_process;
use supervisor::run::setup::RunSetup;
use supervisor::run::stop::{StopRequest, StoppedBy};

/// The paper's experiment (seed 9) with R3 killed at 6.05 s, just before its lift-off, for
/// 14 s: the one fault's entry.
fn kill_r3(switches: RuleSwitches) -> RestartEntry {
    kill(9, "kill:R3@6.05", switches)
}

/// The paper's experiment from `seed` with one `fault`, for 14 s: the fault's entry.
fn kill(seed: u64, fault: &str, switches: RuleSwitches) -> RestartEntry {
    kill_at_speed(0.1, 14.0, seed, fault, switches)
}

/// The paper's experiment at `speed` (m/s) from `seed` with one `fault`, for `duration` (s):
/// the fault's entry.
fn kill_at_speed(speed: f64, duration: f64, seed: u64, fault: &str, switches: RuleSwitches) -> RestartEntry {
    let robot = schemas::RobotDescription::default_robot();
    let kill: Fault = fault.parse().unwrap();
    let faults = FaultSchedule::new(vec![kill], duration, robot.physics.control_period, &robot.supervision).unwrap();
    let profile = body_agent::velocity::VelocityProfile::forward(speed);
    let setup = RunSetup { faults, switches, profile, ..RunSetup::paper_experiment(robot, seed) };
    let mut metrics = Metrics::new(&setup.robot, &setup.terrain);
    let ran = in_process::run(&setup, setup.ticks_for(duration), &StopRequest::never(), |tick| metrics.record(tick));
    assert!(matches!(ran.stopped_by, StoppedBy::End), "within the restart policy");
    let mut entries = restart_entries(&ran.faults, metrics.gait(), metrics.sim_time(), setup.robot.physics.control_period);
    assert_eq!(entries.len(), 1);
    entries.remove(0)
}

#[test]
fn a_leg_killed_mid_walk_is_steady_again_within_one_and_a_half_cycles() {
    let healed = kill_r3(RuleSwitches::ALL_ON);
    eprintln!(
        "R3 killed at 6.05 s: steady again after {:?} s = {:?} cycles",
        healed.healing.reconverged_after_s, healed.healing.reconverged_after_cycles
    );
    assert!(healed.healing.reconverged_after_cycles.is_some_and(|c| c <= 1.5), "{healed:?}");
}

/// Rules 11 and 12 re-form the halves around the newcomer, rule 17 lands it with its half;
/// for this kill either does it. Measured: 1.74 s with all three, the same without 11 and
/// 12, 1.97 s without 17, 2.93 s without all three.
#[test]
fn without_re_coordination_the_same_kill_heals_later() {
    let with = kill_r3(RuleSwitches::ALL_ON).healing.reconverged_after_s.expect("heals with the rules");
    let without = kill_r3(RuleSwitches::all_on_but(&[Rule::Recoordination, Rule::WaitForMyHalf, Rule::LandWithMyHalf]));
    eprintln!("steady again after {with:.2} s with rules 11, 12 and 17, {:?} s without", without.healing.reconverged_after_s);
    assert!(without.healing.reconverged_after_s.is_none_or(|s| s > with + 0.5), "{without:?}");
}

/// Rule 17: R3 killed 0.27 s into its swing (seed 70, 6.34 s). Its new incarnation, back
/// 0.25 s later, finishes the swing (rule 14); at a swing's speed it landed 0.3 s after its
/// half-mates, the other half waited for it and the whole gait slipped. Measured: steady
/// again after 0.70 cycles, 1.42 without the rule.
#[test]
fn a_newcomer_late_for_its_half_swings_faster_to_land_with_it_and_the_gait_does_not_slip() {
    let cycles = |switches| kill(70, "kill:R3@6.34", switches).healing.reconverged_after_cycles;
    let (on, off) = (cycles(RuleSwitches::ALL_ON), cycles(RuleSwitches::ALL_ON.without(Rule::LandWithMyHalf)));
    eprintln!("R3 killed mid-swing: steady again after {on:?} cycles with rule 17, {off:?} without");
    assert!(on.is_some_and(|c| c < 1.0), "{on:?}");
    assert!(off.is_none_or(|c| c > 1.2), "{off:?}");
}

/// Rule 18: in a wave a killed leg's new incarnation lifts off in its own slot and the others
/// walk on, instead of the whole wave forming anew from the hindmost legs. Measured: the
/// tetrapod-like wave at 0.05 m/s (seed 17, L1 killed at 8.94 s) steady again after 0 cycles
/// (its step across the fault was steady), 2.23 without the rule; the pentapod-like wave at
/// 0.02 m/s (seed 14, R2 killed at 12.05 s) 0 cycles, 1.59 without.
#[test]
fn in_a_wave_a_killed_leg_takes_its_own_slot_and_the_others_walk_on() {
    for (speed, duration, seed, fault) in [(0.05, 25.0, 17, "kill:L1@8.94"), (0.02, 40.0, 14, "kill:R2@12.05")] {
        let cycles = |switches| kill_at_speed(speed, duration, seed, fault, switches).healing.reconverged_after_cycles;
        let (on, off) = (cycles(RuleSwitches::ALL_ON), cycles(RuleSwitches::ALL_ON.without(Rule::WaveSlot)));
        eprintln!("{speed} m/s, {fault}: steady again after {on:?} cycles with rule 18, {off:?} without");
        assert!(on.is_some_and(|c| c <= 1.5), "{speed} m/s: {on:?}");
        assert!(off.is_none_or(|c| c > 1.5), "{speed} m/s without rule 18: {off:?}");
    }
}

//! A leg lost for good (a `lose:` fault, or one restart past its own restart intensity) is
//! never restarted: physics folds it up clear of the ground, the health says so, and the run
//! goes on (the in-process harness; the multi-process run is checked against it in
//! `tests/tests/faults.rs`).

use leg_agent::kinematics::LegKinematics;
use schemas::{AgentStatus, LegId, LegPhase, RobotDescription};
use supervisor::run::faults::{Fault, FaultSchedule};
use supervisor::run::in_process::InProcess;
use supervisor::run::setup::RunSetup;
use supervisor::tick::TickMessages;

/// The free gait at 0.1 m/s with `faults`, every tick's messages for `duration` (s).
fn walk(faults: &[&str], duration: f64) -> (RobotDescription, Vec<TickMessages>) {
    let robot = RobotDescription::default_robot();
    let faults: Vec<Fault> = faults.iter().map(|f| f.parse().unwrap()).collect();
    let faults = FaultSchedule::new(faults, duration, robot.physics.control_period, &robot.supervision).unwrap();
    let setup = RunSetup { faults, ..RunSetup::new(robot.clone()) };
    let mut harness = InProcess::new(&setup);
    let ticks = (0..setup.ticks_for(duration)).map(|_| harness.step().expect("the run walks on")).collect();
    (robot, ticks)
}

#[test]
fn a_lost_leg_folds_up_clear_of_the_ground_and_stays_there() {
    let (robot, ticks) = walk(&["lose:R3@2"], 4.0);
    let lost_at = 400;
    let r3 = LegId::R3.index();
    for tick in &ticks[lost_at..] {
        assert!(tick.leg_commands[r3].is_none() && tick.leg_states[r3].is_none(), "tick {}: R3 has no controller", tick.tick);
    }
    let health = ticks.last().unwrap().health.unwrap();
    assert_eq!((AgentStatus::from(health.status[r3]), health.incarnation[r3]), (AgentStatus::Lost, 1), "never restarted");
    // A second after the loss: its foot (forward kinematics of what it senses) against the
    // stance feet the others publish, in the body frame.
    let last = ticks.last().unwrap();
    let foot = LegKinematics::new(&robot, LegId::R3).forward(&last.sensors[r3].joint_angle);
    let stance: Vec<f64> = last.leg_states.iter().flatten().filter(|s| s.phase() == LegPhase::Stance).map(|s| s.foot[2]).collect();
    let ground = stance.iter().sum::<f64>() / stance.len() as f64;
    eprintln!("R3's foot {:.3} m above the stance feet", foot.z - ground);
    assert!(foot.z - ground >= 0.05, "the tucked foot is {:.3} m above the stance feet", foot.z - ground);
    assert!(last.sensors[r3].foot_force.iter().all(|f| f.abs() < 1e-9), "and touches nothing");
}

#[test]
fn a_leg_past_its_own_restart_intensity_is_lost_and_the_others_walk_on() {
    // supervision.agent_max_restarts = 3 within 10 s: the fourth kill is L2's loss, the
    // fifth finds nothing to kill.
    let (_, ticks) = walk(&["kill:L2@1", "kill:L2@1.5", "kill:L2@2", "kill:L2@2.5", "kill:L2@3"], 4.0);
    let l2 = LegId::L2.index();
    let at = |s: f64| ticks[(s / 0.005) as usize].health.unwrap();
    assert_eq!(AgentStatus::from(at(2.4).status[l2]), AgentStatus::Alive);
    assert_eq!(at(2.4).incarnation[l2], 4, "restarted three times");
    assert_eq!((AgentStatus::from(at(3.9).status[l2]), at(3.9).incarnation[l2]), (AgentStatus::Lost, 4));
    let walked = |s: f64| ticks[(s / 0.005) as usize].body_state.position[0];
    let after_the_loss = walked(3.99) - walked(3.0);
    eprintln!("walked {after_the_loss:.3} m in the second after L2's loss");
    assert!(after_the_loss > 0.02, "the others walk on: {after_the_loss:.3} m");
}

#[test]
fn the_walk_after_a_loss_is_measured_from_the_first_tick_the_health_says_lost() {
    let (robot, ticks) = walk(&["lose:R3@2"], 4.0);
    let mut metrics = supervisor::analyse::metrics::Metrics::new(&robot, &physics_agent::Terrain::flat());
    for tick in &ticks {
        metrics.record(tick);
    }
    let after = metrics.after_loss().expect("a leg was lost");
    assert_eq!(after.lost_legs, ["R3"]);
    assert!((after.from_s - 2.005).abs() < 1e-9, "the tick after the loss: {}", after.from_s);
    let walked = ticks.last().unwrap().body_state.position[0] - ticks[401].body_state.position[0];
    assert!((after.speed_mps - walked / (3.995 - 2.005)).abs() < 1e-3, "{} against {walked} m", after.speed_mps);
    assert!((0.0..=1.0).contains(&after.margin_at_least_1cm_fraction));
    let unfaulted = walk(&[], 4.0).1;
    let mut metrics = supervisor::analyse::metrics::Metrics::new(&robot, &physics_agent::Terrain::flat());
    unfaulted.iter().for_each(|tick| metrics.record(tick));
    assert_eq!(metrics.after_loss(), None, "nothing to measure without a loss");
}

/// The free gait at 0.1 m/s, seed 0, L2 lost at 5 s, for 30 s: the walk on the five legs
/// left, and whether the robot fell.
fn without_l2(switches: leg_agent::rules::RuleSwitches) -> (supervisor::analyse::after_loss::AfterLoss, Option<f64>) {
    let robot = RobotDescription::default_robot();
    let loss: Fault = "lose:L2@5".parse().unwrap();
    let faults = FaultSchedule::new(vec![loss], 30.0, robot.physics.control_period, &robot.supervision).unwrap();
    let setup = RunSetup { faults, switches, ..RunSetup::new(robot) };
    let mut metrics = supervisor::analyse::metrics::Metrics::new(&setup.robot, &setup.terrain);
    let stop = supervisor::run::stop::StopRequest::never();
    supervisor::run::in_process::run(&setup, setup.ticks_for(30.0), &stop, |tick| metrics.record(tick));
    (metrics.after_loss().expect("L2 was lost"), metrics.fall().map(|fall| fall.at))
}

#[test]
fn across_a_lost_middle_leg_its_front_and_hind_neighbours_couple_and_the_robot_walks_on() {
    use leg_agent::rules::{Rule, RuleSwitches};
    let (with, fell) = without_l2(RuleSwitches::ALL_ON);
    eprintln!("rule 19 on: {with:?}, fell at {fell:?}");
    assert_eq!(fell, None);
    assert!(with.speed_mps > 0.05 && with.margin_at_least_1cm_fraction > 0.8, "{with:?}");
    let (without, fell) = without_l2(RuleSwitches::all_on_but(&[Rule::AcrossTheGap]));
    eprintln!("rule 19 off: {without:?}, fell at {fell:?}");
    assert!(fell.is_some(), "read as missing, L2 holds L1, L3 and R2 back for good, and the robot falls");
}

//! The robot in physics, holding its nominal stance.

use leg_agent::kinematics::LegKinematics;
use nalgebra::{Quaternion, UnitQuaternion, Vector3};
use physics_agent::{PhysicsCore, Terrain, ground, terrain};
use schemas::{LegCommand, LegId, RobotDescription, TickSchedule};

fn nominal_angles(robot: &RobotDescription) -> [[f64; 3]; 6] {
    LegId::ALL.map(|leg| {
        let kinematics = LegKinematics::new(robot, leg);
        kinematics.inverse(&Vector3::from(robot.nominal_foot(leg))).unwrap()[0]
    })
}

fn hold(angles: &[[f64; 3]; 6]) -> [Option<LegCommand>; 6] {
    std::array::from_fn(|i| Some(LegCommand { joint_target: angles[i], leg: i as u8, ..LegCommand::default() }))
}

/// World foot centres from the physics links, and the same from the kinematics (body pose
/// composed with FK of the sensed angles): the two models of the leg must agree.
#[test]
fn physics_links_match_the_kinematics() {
    let robot = RobotDescription::default_robot();
    let angles = nominal_angles(&robot);
    let core = PhysicsCore::new(&robot, &Terrain::flat(), angles, robot.standing_body_height());
    let observation = core.observe();
    let (body_pose, links) = core.world.link_poses();
    let body_rotation = UnitQuaternion::from_quaternion(Quaternion::new(body_pose[6], body_pose[3], body_pose[4], body_pose[5]));
    for leg in LegId::ALL {
        let tibia = links[leg.index()][2];
        let tibia_rotation = UnitQuaternion::from_quaternion(Quaternion::new(tibia[6], tibia[3], tibia[4], tibia[5]));
        let foot_physics = Vector3::new(tibia[0], tibia[1], tibia[2]) + tibia_rotation * Vector3::new(robot.leg.tibia.length, 0.0, 0.0);
        let kinematics = LegKinematics::new(&robot, leg);
        let sensed = observation.legs[leg.index()].joint_angle;
        // The motors have held the pose for one control period under load: a small sag.
        for (a, b) in sensed.iter().zip(&angles[leg.index()]) {
            assert!((a - b).abs() < 2e-3, "{leg}: sensed {sensed:?} vs set {:?}", angles[leg.index()]);
        }
        let foot_kinematics = Vector3::new(body_pose[0], body_pose[1], body_pose[2]) + body_rotation * kinematics.forward(&sensed);
        assert!((foot_physics - foot_kinematics).norm() < 1e-5, "{leg}: {foot_physics} vs {foot_kinematics}");
        // Standing: every foot centre one foot radius above the ground (less contact penetration).
        assert!((foot_physics.z - robot.leg.foot_radius).abs() < 1e-3, "{leg}: {}", foot_physics.z);
    }
}

#[test]
fn standing_still_for_10_s_drifts_under_1_mm() {
    let robot = RobotDescription::default_robot();
    let angles = nominal_angles(&robot);
    let mut core = PhysicsCore::new(&robot, &Terrain::flat(), angles, robot.standing_body_height());
    let commands = hold(&angles);
    let foot_world = |core: &PhysicsCore| {
        let (_, links) = core.world.link_poses();
        links.map(|leg| {
            let q = UnitQuaternion::from_quaternion(Quaternion::new(leg[2][6], leg[2][3], leg[2][4], leg[2][5]));
            Vector3::new(leg[2][0], leg[2][1], leg[2][2]) + q * Vector3::new(robot.leg.tibia.length, 0.0, 0.0)
        })
    };
    // Let the motors take the load (the first few hundred milliseconds), then measure.
    let period = robot.physics.control_period;
    let settle = (0.5 / period) as usize;
    for _ in 0..settle {
        core.apply_and_step(&commands);
    }
    let height0 = core.observe().body.position[2];
    let feet0 = foot_world(&core);
    let (mut max_drift, mut max_slide) = (0.0f64, 0.0f64);
    for _ in 0..(10.0 / period) as usize {
        core.apply_and_step(&commands);

        let observation = core.observe();
        max_drift = max_drift.max((observation.body.position[2] - height0).abs());
        for (now, start) in foot_world(&core).iter().zip(&feet0) {
            max_slide = max_slide.max(((now - start).xy()).norm());
        }
        assert!(observation.legs.iter().all(|s| s.contact), "a foot lost contact");
    }
    let observation = core.observe();
    let total_force: f64 = observation.legs.iter().map(|s| s.foot_force[2]).sum();
    let weight = robot.total_mass() * 9.81;
    eprintln!(
        "standing 10 s: body at {:.4} m (sag {:.2} mm from spawn), drift {:.3} mm, foot slide {:.3} mm, feet carry {total_force:.1} N of {weight:.1} N",
        height0,
        (robot.standing_body_height() - height0) * 1000.0,
        max_drift * 1000.0,
        max_slide * 1000.0
    );
    assert!(max_drift < 1e-3 && max_slide < 2e-3);
    assert!((total_force / weight - 1.0).abs() < 0.05, "feet carry {total_force} N of {weight} N");
    assert!(!observation.body.body_ground_contact);
    let imu = observation.body.imu_acceleration;
    assert!((imu[2] - 9.81).abs() < 0.1 && imu[0].abs() < 0.1, "IMU at rest reads {imu:?}");
}

/// The simulated ground is the described terrain wherever the robot is: a ray cast down onto
/// the tiles finds the description's height (within the linear interpolation between lattice
/// points), on both sides of every tile border, as far from the start as
/// a step may stand (beyond an hour's fastest walk).
#[test]
fn the_ground_is_the_described_terrain_wherever_the_robot_is() {
    let robot = RobotDescription::default_robot();
    let terrain: Terrain = "rough:0.03,0.3,4+slope:5+step:0.03@2.01".parse().unwrap();
    let mut core = PhysicsCore::new(&robot, &terrain, nominal_angles(&robot), robot.standing_body_height());
    core.apply_and_step(&hold(&nominal_angles(&robot)));
    // Level where the robot starts.
    assert!(core.world.ground_below(0.1, -0.2).unwrap()[2].abs() < 1e-6);
    let far = terrain::FARTHEST_STEP;
    for centre in [[0.0, 0.0], [far, 0.0], [-far / 2.0, far / 2.0]] {
        core.world.place_ground_around(centre);
        core.world.step(); // rapier's queries see new colliders after a step
        let mut worst = 0.0f64;
        for i in 0..400 {
            let (x, y) = (centre[0] - 1.4 + i as f64 * 0.007, centre[1] + (i as f64 * 0.61).sin() * 1.4);
            if (x - 2.01).abs() < 0.03 {
                continue; // the step's riser is one cell wide
            }
            let [hx, hy, hz] = core.world.ground_below(x, y).expect("ground around the robot");
            worst = worst.max((hz - terrain.height_at(hx, hy)).abs());
        }
        assert!(worst < 2e-3, "around {centre:?}: worst difference {worst} m");
        // Across the tile borders (every 2 m): the same height on both sides, the terrain's.
        let tile = ground::TILE_CELLS as f64 * terrain::PHYSICS_CELL;
        let border = (centre[0] / tile).round() * tile;
        for y in [centre[1] - 0.5, centre[1] + 0.013, centre[1] + 0.91] {
            let [before, after] = [border - 1e-6, border + 1e-6].map(|x| core.world.ground_below(x, y).expect("ground")[2]);
            assert!((before - after).abs() < 1e-5, "a seam at x = {border}, y = {y}: {before} m then {after} m");
            let hit = core.world.ground_below(border, y).expect("ground");
            assert!((hit[2] - terrain.height_at(hit[0], hit[1])).abs() < 2e-3, "at {hit:?}");
        }
    }
}

/// The overlapped schedule steps each period with the commands queued at the tick before,
/// and before the first commands the motors hold the start pose as holding commands would:
/// the same world as the serial schedule, one period behind.
#[test]
fn overlapped_commands_act_one_period_later() {
    let robot = RobotDescription::default_robot();
    let angles = nominal_angles(&robot);
    let mut crouched = angles;
    crouched[0][1] -= 0.2;
    let mut overlapped_robot = robot.clone();
    overlapped_robot.physics.tick_schedule = TickSchedule::Overlapped;
    let new_core = |robot: &RobotDescription| PhysicsCore::new(robot, &Terrain::flat(), angles, robot.standing_body_height());
    let sensed = |core: &PhysicsCore| format!("{:?}", core.observe());
    let (mut serial, mut overlapped, mut held) = (new_core(&robot), new_core(&overlapped_robot), new_core(&robot));
    let tick = |core: &mut PhysicsCore, commands| {
        core.before_commands();
        core.take_commands(commands);
    };
    for commands in [hold(&angles), hold(&crouched)] {
        tick(&mut serial, commands);
        tick(&mut overlapped, commands);
        held.apply_and_step(&hold(&angles));
    }
    assert_eq!(sensed(&overlapped), sensed(&held), "the crouch has not acted yet");
    overlapped.before_commands();
    serial.apply_and_step(&hold(&crouched));
    held.apply_and_step(&hold(&crouched));
    assert_eq!(sensed(&overlapped), sensed(&held));
    assert_ne!(sensed(&serial), sensed(&held), "the crouch acted a period earlier serially");
}

//! The robot as URDF (`hexapod config urdf`), read by tools that are not ours (PyPI, installed
//! by `support::python`): yourdfpy's forward kinematics against `hexapod kinematics fk`,
//! MuJoCo's mass properties against our description, and the robot standing in MuJoCo
//! against the robot standing in our physics (rapier): two engines, one robot.

mod support;

use std::path::Path;

use leg_agent::kinematics::LegKinematics;
use nalgebra::Vector3;
use physics_agent::{PhysicsCore, Terrain};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use schemas::{LegCommand, LegId, RobotDescription};
use serde_json::{Value, json};
use support::{hexapod, scratch};

const JOINTS: [&str; 3] = ["body-coxa", "coxa-femur", "femur-tibia"];

/// How long both engines hold the standing pose (s).
const STANDING_S: f64 = 2.0;

fn write_urdf(dir: &Path) -> std::path::PathBuf {
    let path = dir.join("robot.urdf");
    let output = hexapod().args(["config", "urdf", "--out"]).arg(&path).output().unwrap();
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    path
}

/// `hexapod kinematics fk` for one leg.
fn fk(leg: LegId, angles: [f64; 3]) -> [f64; 3] {
    let angles = angles.map(|a| a.to_string()).join(",");
    let output = hexapod().args(["kinematics", "fk", "--json", "--leg", leg.as_str(), "--angles", &angles]).output().unwrap();
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let answer: Value = serde_json::from_slice(&output.stdout).unwrap();
    serde_json::from_value(answer["foot"].clone()).unwrap()
}

/// Random joint angles within every joint's limits, per leg.
fn random_configurations(robot: &RobotDescription, count: usize) -> Vec<[[f64; 3]; 6]> {
    let mut rng = StdRng::seed_from_u64(0x0bd1);
    let links = robot.links();
    (0..count)
        .map(|_| std::array::from_fn(|_| std::array::from_fn(|j| rng.random_range(links[j].angle_min..=links[j].angle_max))))
        .collect()
}

fn nominal_pose(robot: &RobotDescription) -> [[f64; 3]; 6] {
    LegId::ALL.map(|leg| LegKinematics::new(robot, leg).inverse(&Vector3::from(robot.nominal_foot(leg))).unwrap()[0])
}

/// Our physics holding the nominal pose for [`STANDING_S`]: body height and each foot's
/// normal force.
fn stand_in_our_physics(robot: &RobotDescription, pose: [[f64; 3]; 6]) -> (f64, [f64; 6]) {
    let mut core = PhysicsCore::new(robot, &Terrain::flat(), pose, robot.standing_body_height());
    let hold: [Option<LegCommand>; 6] =
        std::array::from_fn(|i| Some(LegCommand { joint_target: pose[i], leg: i as u8, ..LegCommand::default() }));
    for _ in 0..(STANDING_S / robot.physics.control_period).round() as usize {
        core.apply_and_step(&hold);
    }
    let observation = core.observe();
    (observation.body.position[2], observation.legs.map(|sensors| sensors.foot_force[2]))
}

fn ask_python(urdf: &Path, request: &Value, dir: &Path) -> Value {
    let request_path = dir.join("request.json");
    std::fs::write(&request_path, request.to_string()).unwrap();
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/check_urdf.py");
    let output = support::python::ROBOT_TOOLS.python3(&script).arg(urdf).arg(&request_path).output().expect("python3 runs");
    assert!(output.status.success(), "check_urdf.py failed: {}", String::from_utf8_lossy(&output.stderr));
    serde_json::from_slice(&output.stdout).unwrap()
}

#[test]
fn yourdfpy_and_mujoco_read_the_robot_we_describe_and_mujoco_stands_it_as_we_do() {
    let dir = scratch();
    let urdf = write_urdf(dir.path());
    let robot = RobotDescription::default_robot();
    let configurations = random_configurations(&robot, 8);
    let pose = nominal_pose(&robot);
    let named = |angles: &[[f64; 3]; 6]| {
        let mut joints = serde_json::Map::new();
        for leg in LegId::ALL {
            for (j, joint) in JOINTS.iter().enumerate() {
                joints.insert(format!("{leg}/{joint}"), json!(angles[leg.index()][j]));
            }
        }
        Value::Object(joints)
    };
    let physics = &robot.physics;
    let request = json!({
        "configurations": configurations.iter().map(named).collect::<Vec<_>>(),
        "pose": LegId::ALL.iter().map(|leg| (leg.as_str().to_string(), json!(pose[leg.index()]))).collect::<serde_json::Map<_, _>>(),
        "body_height": robot.standing_body_height(),
        "duration": STANDING_S,
        "dt": physics.dt,
        "friction": physics.friction,
        "armature": physics.joint_armature,
        "stiffness": physics.motor_stiffness,
        "damping": physics.motor_damping,
        "max_torque": robot.links().map(|l| l.max_torque),
    });
    let answer = ask_python(&urdf, &request, dir.path());

    // yourdfpy's forward kinematics is ours, every leg, random angles within the limits.
    let feet = answer["yourdfpy"]["feet"].as_array().unwrap();
    for (configuration, feet) in configurations.iter().zip(feet) {
        for leg in LegId::ALL {
            let ours = fk(leg, configuration[leg.index()]);
            let theirs: [f64; 3] = serde_json::from_value(feet[leg.as_str()].clone()).unwrap();
            let error = (Vector3::from(ours) - Vector3::from(theirs)).norm();
            assert!(error < 1e-9, "{leg} at {:?}: yourdfpy puts the foot {error:e} m from ours", configuration[leg.index()]);
        }
    }

    // MuJoCo compiles the same masses and inertias.
    let mujoco = &answer["mujoco"];
    let total = mujoco["total_mass"].as_f64().unwrap();
    assert!((total - robot.total_mass()).abs() < 1e-9, "MuJoCo weighs {total} kg, we {} kg", robot.total_mass());
    let links = robot.links();
    let mut expected = vec![("body".to_string(), robot.body.mass, robot.body.inertia)];
    for leg in LegId::ALL {
        for (name, link) in ["coxa", "femur", "tibia"].iter().zip(links) {
            expected.push((format!("{leg}/{name}"), link.mass, link.inertia));
        }
    }
    for (name, mass, inertia) in expected {
        let link = &mujoco["links"][&name];
        assert!((link["mass"].as_f64().unwrap() - mass).abs() < 1e-12, "{name}: mass {} vs {mass}", link["mass"]);
        let tensor: [[f64; 3]; 3] = serde_json::from_value(link["inertia"].clone()).unwrap();
        for (i, row) in tensor.iter().enumerate() {
            for (j, value) in row.iter().enumerate() {
                let want = if i == j { inertia[i] } else { 0.0 };
                assert!((value - want).abs() < 1e-12, "{name}: inertia[{i}][{j}] = {value}, we have {want}");
            }
        }
    }

    // Standing: the same body height and the same load on every foot.
    let (height, forces) = stand_in_our_physics(&robot, pose);
    let standing = &mujoco["standing"];
    let their_height = standing["body_height"].as_f64().unwrap();
    eprintln!("standing {STANDING_S} s: body height ours {height:.5} m, MuJoCo {their_height:.5} m");
    // Both hold the pose with the same PD motors under the same load, so the sag of the
    // joints is the same; what differs is the contact model: rapier's contacts are stiff (a
    // fraction of a millimetre of penetration), MuJoCo's soft by default (solref 0.02 s,
    // about a millimetre under a sixth of the weight). 3 mm is three times that.
    assert!((height - their_height).abs() < 3e-3, "body height ours {height} m, MuJoCo {their_height} m");
    let weight = robot.total_mass() * 9.81;
    for leg in LegId::ALL {
        let theirs = standing["foot_normal_force"][leg.as_str()].as_f64().unwrap();
        let ours = forces[leg.index()];
        eprintln!("  {leg}: foot normal force ours {ours:.2} N, MuJoCo {theirs:.2} N");
        // Six feet on a plane are statically indeterminate: how the weight is shared depends
        // on the legs' and contacts' compliance, which the two engines model differently.
        // Symmetry makes the outer feet equal; the middle ones may carry a little more or
        // less. 10 % of a foot's share (1.6 N) is far below what a wrong geometry, mass or
        // joint sign would make (a whole foot's share, or the body on the ground).
        assert!((ours - theirs).abs() < 0.1 * weight / 6.0, "{leg}: ours {ours} N, MuJoCo {theirs} N");
    }
}

#[test]
fn a_urdf_for_a_missing_directory_is_refused_and_nothing_is_written() {
    let dir = scratch();
    let path = dir.path().join("missing/robot.urdf");
    let output = hexapod().args(["config", "urdf", "--out"]).arg(&path).output().unwrap();
    assert_eq!(output.status.code(), Some(2), "{}", String::from_utf8_lossy(&output.stderr));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(stderr.contains("does not exist"), "{stderr}");
    assert!(!dir.path().join("missing").exists());
}

//! The ideal-ground harness: six leg controllers and a kinematic body in one process, no
//! physics. The body moves exactly at the commanded velocity; a foot's position is where its
//! commanded joint angles put it; it touches flat ground at z = 0. It is a test fixture for
//! the coordination logic, not a second simulator.

#![allow(dead_code)] // each test binary uses part of the fixture

use body_agent::command::BodyController;
use body_agent::gait_analysis::GaitRecorder;
use body_agent::stability::stability_margin;
use body_agent::velocity::VelocityProfile;
use leg_agent::kinematics::LegKinematics;
use leg_agent::{ControllerConfig, LegController, LegInputs};
use nalgebra::Vector3;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use schemas::{BodyCommand, LegId, LegPhase, LegSensors, LegState, RobotDescription};

/// A foot this close to the ground (m) counts as touching it: ideal flat ground, so barely
/// more than rounding (a looser tolerance ends every swing a few ticks early).
pub const CONTACT_TOLERANCE: f64 = 1e-5;

pub struct IdealGround {
    pub robot: RobotDescription,
    pub controllers: Vec<LegController>,
    kinematics: [LegKinematics; 6],
    pub command: BodyCommand,
    pub dt: f64,
    pub tick: u64,
    /// Body pose on the ground plane: x, y (m), yaw (rad); height fixed at the command's.
    pub body: [f64; 3],
    joint_angles: [[f64; 3]; 6],
    states: [Option<LegState>; 6],
    pub recorder: GaitRecorder,
    pub min_margin: f64,
    /// Minimum stability margin from `settled_after` seconds on.
    pub settled_after: f64,
    pub min_settled_margin: f64,
    /// Largest world-frame slide of a foot while it stayed in stance (m).
    pub max_stance_slip: f64,
    stance_anchor: [Option<Vector3<f64>>; 6],
    /// Per tick: (time, body-frame foot positions) for trajectory checks.
    pub feet_history: Vec<(f64, [Vector3<f64>; 6], [LegPhase; 6])>,
    pub keep_history: bool,
    /// The body agent's core: the command of every tick.
    pub body_controller: BodyController,
    /// Commanded forward speed of every tick (after the governor).
    pub speeds: Vec<f64>,
}

/// The body agent of the robot walking at a constant `speed`.
pub fn walking(speed: f64, robot: &RobotDescription, dt: f64, free_gait: bool) -> BodyController {
    BodyController::new(robot, VelocityProfile::forward(speed), dt, free_gait)
}

impl IdealGround {
    /// Feet on the ground at the given positions along the stride (m, relative to the
    /// nominal foot; the stride spans -S/2 .. +S/2).
    pub fn new(robot: RobotDescription, config: ControllerConfig, mut body_controller: BodyController, along: [f64; 6]) -> IdealGround {
        let command = body_controller.command(0, &[None; 6]);
        let kinematics = LegKinematics::all(&robot);
        let joint_angles: [[f64; 3]; 6] = std::array::from_fn(|i| {
            let mut foot = Vector3::from(robot.nominal_foot(LegId::ALL[i]));
            foot.x += along[i];
            foot.z = -command.height;
            kinematics[i].inverse(&foot).expect("initial foot reachable")[0]
        });
        let controllers = LegId::ALL
            .into_iter()
            .map(|leg| {
                let sensors = LegSensors { joint_angle: joint_angles[leg.index()], contact: true, leg: leg as u8, ..LegSensors::default() };
                LegController::new(leg, &robot, config.clone(), 1, &sensors)
            })
            .collect();
        IdealGround {
            dt: config.dt,
            robot,
            controllers,
            kinematics,
            command,
            tick: 0,
            body: [0.0; 3],
            joint_angles,
            states: [None; 6],
            recorder: GaitRecorder::new(),
            min_margin: f64::INFINITY,
            settled_after: 20.0,
            min_settled_margin: f64::INFINITY,
            max_stance_slip: 0.0,
            stance_anchor: [None; 6],
            feet_history: Vec::new(),
            keep_history: false,
            body_controller,
            speeds: Vec::new(),
        }
    }

    /// Feet at uniformly random positions between PEP and AEP: the paper's unstable phases.
    pub fn random(robot: RobotDescription, config: ControllerConfig, body_controller: BodyController, seed: u64) -> IdealGround {
        let mut rng = StdRng::seed_from_u64(seed);
        let half = robot.gait.stride / 2.0;
        let along = std::array::from_fn(|_| rng.random_range(-half..=half));
        IdealGround::new(robot, config, body_controller, along)
    }

    pub fn time(&self) -> f64 {
        self.tick as f64 * self.dt
    }

    fn foot_body(&self, leg: usize) -> Vector3<f64> {
        self.kinematics[leg].forward(&self.joint_angles[leg])
    }

    fn to_world(&self, p: &Vector3<f64>) -> Vector3<f64> {
        let [x, y, yaw] = self.body;
        let (s, c) = yaw.sin_cos();
        Vector3::new(x + c * p.x - s * p.y, y + s * p.x + c * p.y, self.command.height + p.z)
    }

    pub fn step(&mut self) {
        // Everyone acts on the previous tick's states: legs and body agent alike.
        self.command = self.body_controller.command(self.tick, &self.states);
        self.speeds.push(self.command.forward_velocity);
        let contact: [bool; 6] = std::array::from_fn(|i| self.to_world(&self.foot_body(i)).z <= CONTACT_TOLERANCE);
        let previous_states = self.states;
        for (i, controller) in self.controllers.iter_mut().enumerate() {
            let sensors = LegSensors { joint_angle: self.joint_angles[i], contact: contact[i], leg: i as u8, ..LegSensors::default() };
            let output =
                controller.step(&LegInputs { tick: self.tick, sensors: &sensors, body: &self.command, observed: &previous_states });
            self.joint_angles[i] = output.command.joint_target;
            self.states[i] = Some(output.state);
        }
        // The body moves exactly as commanded (midpoint in yaw).
        let c = &self.command;
        let mid_yaw = self.body[2] + c.yaw_rate * self.dt / 2.0;
        self.body[0] += (mid_yaw.cos() * c.forward_velocity - mid_yaw.sin() * c.lateral_velocity) * self.dt;
        self.body[1] += (mid_yaw.sin() * c.forward_velocity + mid_yaw.cos() * c.lateral_velocity) * self.dt;
        self.body[2] += c.yaw_rate * self.dt;

        let phases: [LegPhase; 6] = std::array::from_fn(|i| self.controllers[i].phase());
        let feet: [Vector3<f64>; 6] = std::array::from_fn(|i| self.foot_body(i));
        let world: [Vector3<f64>; 6] = std::array::from_fn(|i| self.to_world(&feet[i]));
        let support: Vec<[f64; 2]> = (0..6).filter(|&i| world[i].z <= CONTACT_TOLERANCE).map(|i| [world[i].x, world[i].y]).collect();
        let margin = stability_margin([self.body[0], self.body[1]], &support);
        self.min_margin = self.min_margin.min(margin);
        if self.time() >= self.settled_after {
            self.min_settled_margin = self.min_settled_margin.min(margin);
        }
        for i in 0..6 {
            if phases[i] == LegPhase::Stance {
                let anchor = *self.stance_anchor[i].get_or_insert(world[i]);
                self.max_stance_slip = self.max_stance_slip.max((world[i] - anchor).norm());
            } else {
                self.stance_anchor[i] = None;
            }
        }
        self.tick += 1;
        self.recorder.record(self.time(), phases.map(LegPhase::is_swing));
        if self.keep_history {
            self.feet_history.push((self.time(), feet, phases));
        }
    }

    pub fn run(&mut self, seconds: f64) {
        let ticks = (seconds / self.dt).round() as u64;
        for _ in 0..ticks {
            self.step();
        }
    }

    pub fn ik_failures(&self) -> u64 {
        self.controllers.iter().map(LegController::ik_failures).sum()
    }

    pub fn forced_lift_offs(&self) -> u64 {
        self.controllers.iter().map(LegController::forced_lift_offs).sum()
    }

    pub fn yielded_first_swings(&self) -> u64 {
        self.controllers.iter().map(LegController::yielded_first_swings).sum()
    }
}

/// Median, 95th percentile and maximum of a sample.
pub fn distribution(mut values: Vec<f64>) -> (f64, f64, f64) {
    values.sort_by(f64::total_cmp);
    let at = |q: f64| values[((values.len() - 1) as f64 * q).round() as usize];
    (at(0.5), at(0.95), values[values.len() - 1])
}

//! What the robot senses, as the paper's robot has it: per leg the angle, velocity and
//! torque of all three joints and a 3-axis foot force with a contact flag; for the body its
//! ground-truth pose and twist and an IMU-like reading.

use rapier3d::prelude::*;
use schemas::{BodyState, LegId, LegSensors, Stamp};

use crate::world::HexapodWorld;

/// Accumulates the foot contact impulses of the physics steps of one control period, so
/// that the reported force is the period's mean rather than one step's spike.
#[derive(Debug, Clone, Copy, Default)]
pub struct ForceAccumulator {
    impulse: [[f64; 3]; 6],
    time: f64,
}

impl ForceAccumulator {
    /// Add the impulses of the step just taken (world frame, acting on each foot).
    pub fn add_step(&mut self, world: &HexapodWorld) {
        for (leg, sum) in self.impulse.iter_mut().enumerate() {
            for (total, step) in sum.iter_mut().zip(foot_impulse(world, leg)) {
                *total += step;
            }
        }
        self.time += world.spec.dt;
    }

    /// Mean ground force on each foot since the last reset (N, world frame).
    pub fn mean_forces(&self) -> [[f64; 3]; 6] {
        if self.time <= 0.0 {
            return [[0.0; 3]; 6];
        }
        self.impulse.map(|i| i.map(|v| v / self.time))
    }

    pub fn reset(&mut self) {
        *self = ForceAccumulator::default();
    }
}

/// The contact impulse of the last step on leg `leg`'s foot, from the ground (world frame):
/// the sum over the ground's colliders it touches (two tiles on a seam). A foot collides with
/// nothing but the ground.
fn foot_impulse(world: &HexapodWorld, leg: usize) -> [f64; 3] {
    let foot = world.legs[leg].foot;
    let mut sum = [0.0; 3];
    for pair in world.world.narrow_phase.contact_pairs_with(foot).filter(|pair| pair.has_any_active_contact()) {
        let impulse = pair.total_impulse();
        // The pair's impulse acts on its first collider; turn it to act on the foot.
        let sign = if pair.collider1 == foot { -1.0 } else { 1.0 };
        for (total, component) in sum.iter_mut().zip([impulse.x, impulse.y, impulse.z]) {
            *total += sign * component;
        }
    }
    sum
}

impl HexapodWorld {
    /// One leg's sensors. `world_force` is its foot's mean ground force over the last period.
    pub fn leg_sensors(&self, leg: LegId, tick: u64, world_force: [f64; 3]) -> LegSensors {
        let i = leg.index();
        let mut angle = [0.0; 3];
        let mut velocity = [0.0; 3];
        let mut torque = [0.0; 3];
        for (joint, handle) in self.legs[i].joints.iter().enumerate() {
            let (multibody, link_id) = self.world.multibody_joints.get(*handle).expect("joint exists");
            let link = multibody.link(link_id).expect("link exists");
            angle[joint] = link.joint.coords()[3];
            velocity[joint] = multibody.joint_velocity(link)[0];
            torque[joint] = self.motor_torque(i, joint, angle[joint], velocity[joint]);
        }
        let body_rotation = *self.world.bodies[self.body].rotation();
        let force = body_rotation.inverse() * Vector::new(world_force[0], world_force[1], world_force[2]);
        let force = [force.x, force.y, force.z];
        let magnitude = (force[0].powi(2) + force[1].powi(2) + force[2].powi(2)).sqrt();
        LegSensors {
            stamp: Stamp { tick, publish_ns: 0 },
            joint_angle: angle,
            joint_velocity: velocity,
            joint_torque: torque,
            foot_force: force,
            contact: magnitude > self.spec.contact_threshold,
            leg: leg as u8,
            // The core fills in the legs it knows lost ([`crate::PhysicsCore::observe`]).
            lost_legs: 0,
        }
    }

    /// The body's ground truth and IMU. `previous_velocity` is the world linear velocity one
    /// control period ago (for the accelerometer), `period` that period (s).
    pub fn body_state(&self, tick: u64, previous_velocity: [f64; 3], period: f64) -> BodyState {
        let body = &self.world.bodies[self.body];
        let p = body.translation();
        let q = *body.rotation();
        let v = body.linvel();
        let w = body.angvel();
        let acceleration = Vector::new(
            (v.x - previous_velocity[0]) / period,
            (v.y - previous_velocity[1]) / period,
            (v.z - previous_velocity[2]) / period,
        );
        // An accelerometer measures specific force: acceleration minus gravity, body frame.
        let specific_force = q.inverse() * (acceleration - self.world.gravity);
        let gyro = q.inverse() * w;
        BodyState {
            stamp: Stamp { tick, publish_ns: 0 },
            position: [p.x, p.y, p.z],
            orientation: [q.x, q.y, q.z, q.w],
            linear_velocity: [v.x, v.y, v.z],
            angular_velocity: [w.x, w.y, w.z],
            imu_acceleration: [specific_force.x, specific_force.y, specific_force.z],
            imu_angular_rate: [gyro.x, gyro.y, gyro.z],
            body_ground_contact: self.body_touches_ground(),
        }
    }

    fn body_touches_ground(&self) -> bool {
        self.world.narrow_phase.contact_pairs_with(self.body_collider).any(|pair| pair.has_any_active_contact())
    }

    /// World poses of the body and of every link (for the recorder and viewers):
    /// `[x, y, z, qx, qy, qz, qw]`, links indexed `[leg][joint]`.
    pub fn link_poses(&self) -> ([f64; 7], [[[f64; 7]; 3]; 6]) {
        let pose = |handle: RigidBodyHandle| {
            let body = &self.world.bodies[handle];
            let (p, q) = (body.translation(), *body.rotation());
            [p.x, p.y, p.z, q.x, q.y, q.z, q.w]
        };
        (pose(self.body), self.legs.map(|leg| leg.links.map(pose)))
    }
}

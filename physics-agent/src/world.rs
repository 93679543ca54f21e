//! The robot in rapier3d: a floating body with six three-joint legs as one reduced-coordinate
//! multibody, position motors at every joint, the ground with friction (a half-space for flat
//! ground, heightfield tiles of the [`Terrain`] around the robot otherwise: [`crate::ground`]),
//! gravity. Everything is f64: an hour's walk goes 720 m from the origin, where an f32
//! position resolves to 61 um and a physics step moves the body by 0.25 mm.
//!
//! Why a multibody: the joint angles are the multibody's own coordinates, so joints never
//! drift apart, and with 2 velocity-solver iterations plus a small joint armature (reflected
//! rotor inertia, 0.001 kg m^2) the robot stands without jitter. Measured standing for 10 s
//! (`tests/standing.rs`): at dt = 1 ms with rapier's default single internal PGS iteration
//! the friction cones never converge and the whole robot creeps (5 mm of foot slide); 4
//! internal PGS iterations stopped that (0.03 mm) for about 10 % more time per step, where 8
//! solver iterations would cost 4x for a worse result (0.7 mm).
//!
//! The step is 2.5 ms (two per control period), with 8 internal PGS iterations: with 4 the
//! feet crept 0.59 mm in 10 s at that step, with 8 0.02 mm. Most of a step is the
//! multibody's mass matrix (once per solver iteration, whatever the step's length) and
//! contacts are below 1 %, so fewer, longer steps are what makes physics cheaper and the
//! extra PGS iterations cost little; 1 ms steps gave the same gait within noise (README,
//! Performance).
//!
//! Frames: world z up, ground surface at z = 0. Each link's rigid body frame is the D-H
//! frame of the joint that drives it (x along the link, z the joint axis), so the multibody
//! reproduces `leg_agent::kinematics` exactly: link i = link i-1 * M_i * RotZ(theta_i) with
//! M_1 the shoulder mount, M_2 = TransX(l1) RotX(-90 deg), M_3 = TransX(l2). rapier's
//! revolute joints turn about their frames' x axis; [`axis_to_z`] maps it onto the link's z.
//!
//! Only the body and the feet (spheres at the tibia tips, the D-H foot point at their
//! centre) collide, and only with the ground: legs pass through each other, which the
//! controllers avoid anyway except in rare transients.

use rapier3d::prelude::*;
use schemas::{LegId, MissingLegMode, PhysicsSpec, RobotDescription};

use crate::ground::{Ground, Material};
use crate::terrain::Terrain;

/// What drives a leg's motors.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LegMode {
    /// Following its controller's commands.
    Active,
    /// Motors off (no controller).
    Limp,
    /// Holding the last target (no controller).
    Hold,
}

impl From<MissingLegMode> for LegMode {
    fn from(mode: MissingLegMode) -> Self {
        match mode {
            MissingLegMode::Limp => LegMode::Limp,
            MissingLegMode::Hold => LegMode::Hold,
        }
    }
}

/// Passive damping of a limp joint (N m s/rad): gearbox friction, no stiffness.
const LIMP_DAMPING: f64 = 0.05;

/// A joint command: target angle and velocity.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JointTarget {
    pub angle: f64,
    pub velocity: f64,
}

/// The handles of one leg.
#[derive(Debug, Clone, Copy)]
pub(crate) struct LegHandles {
    pub(crate) links: [RigidBodyHandle; 3],
    pub(crate) joints: [MultibodyJointHandle; 3],
    pub(crate) foot: ColliderHandle,
}

/// The simulated robot and its ground.
pub struct HexapodWorld {
    pub(crate) world: PhysicsWorld,
    pub(crate) body: RigidBodyHandle,
    pub(crate) body_collider: ColliderHandle,
    pub(crate) ground: Ground,
    pub(crate) legs: [LegHandles; 6],
    pub(crate) spec: PhysicsSpec,
    terrain: Terrain,
    pub(crate) max_torque: [f64; 3],
    pub(crate) modes: [LegMode; 6],
    pub(crate) targets: [[JointTarget; 3]; 6],
}

impl std::fmt::Debug for HexapodWorld {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("HexapodWorld").field("modes", &self.modes).finish_non_exhaustive()
    }
}

const GROUND: Group = Group::GROUP_1;
const ROBOT: Group = Group::GROUP_2;

/// Rotation taking a joint frame's x axis (rapier's revolute axis) onto the link's z axis.
fn axis_to_z() -> Rotation {
    Rotation::from_axis_angle(Vector::Y, -std::f64::consts::FRAC_PI_2)
}

fn vec3(v: [f64; 3]) -> Vector {
    Vector::new(v[0], v[1], v[2])
}

impl HexapodWorld {
    /// Build the robot on `terrain` with the given joint angles, body level at `body_height`
    /// (m, body origin above the start pad), all legs active and holding those angles.
    pub fn new(robot: &RobotDescription, terrain: &Terrain, joint_angles: [[f64; 3]; 6], body_height: f64) -> HexapodWorld {
        let spec = robot.physics.clone();
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::new(0.0, 0.0, -9.81);
        world.integration_parameters.dt = spec.dt;
        world.integration_parameters.num_solver_iterations = spec.solver_iterations;
        world.integration_parameters.num_internal_pgs_iterations = spec.pgs_iterations;

        let ground_groups = InteractionGroups::new(GROUND, ROBOT, InteractionTestMode::And);
        let robot_groups = InteractionGroups::new(ROBOT, GROUND, InteractionTestMode::And);
        let ground = Ground::new(terrain, &mut world, Material { friction: spec.friction, groups: ground_groups });

        let b = &robot.body;
        let (body, body_collider) = world.insert(
            RigidBodyBuilder::dynamic()
                .translation(Vector::new(0.0, 0.0, body_height))
                .additional_mass_properties(MassProperties::new(Vector::ZERO, b.mass, vec3(b.inertia)))
                .can_sleep(false),
            ColliderBuilder::cuboid(b.length / 2.0, b.width / 2.0, b.height / 2.0)
                .density(0.0)
                .friction(spec.friction)
                .collision_groups(robot_groups),
        );

        let links_spec = robot.links();
        let legs = LegId::ALL.map(|leg| {
            let mount = robot.mount(leg);
            let shoulder = Pose::from_parts(
                vec3([mount.x0, mount.y0, mount.z0]),
                Rotation::from_axis_angle(Vector::Z, mount.beta1) * Rotation::from_axis_angle(Vector::Y, mount.beta2),
            );
            let frames = [
                shoulder,
                Pose::from_parts(
                    Vector::new(links_spec[0].length, 0.0, 0.0),
                    Rotation::from_axis_angle(Vector::X, -std::f64::consts::FRAC_PI_2),
                ),
                Pose::from_translation(Vector::new(links_spec[1].length, 0.0, 0.0)),
            ];
            let mut parent = body;
            let mut links = [body; 3];
            let mut joints = Vec::with_capacity(3);
            for (i, link) in links_spec.iter().enumerate() {
                let handle = world.insert_body(
                    RigidBodyBuilder::dynamic()
                        .additional_mass_properties(MassProperties::new(
                            Vector::new(link.length / 2.0, 0.0, 0.0),
                            link.mass,
                            vec3(link.inertia),
                        ))
                        .can_sleep(false),
                );
                let joint = GenericJointBuilder::new(JointAxesMask::LOCKED_REVOLUTE_AXES)
                    .local_frame1(frames[i] * Pose::from_rotation(axis_to_z()))
                    .local_frame2(Pose::from_rotation(axis_to_z()))
                    .contacts_enabled(false)
                    .limits(JointAxis::AngX, [link.angle_min, link.angle_max])
                    .motor_model(JointAxis::AngX, MotorModel::ForceBased)
                    .motor_max_force(JointAxis::AngX, link.max_torque)
                    .build();
                joints.push(world.insert_multibody_joint(parent, handle, joint).expect("a tree of joints"));
                links[i] = handle;
                parent = handle;
            }
            let foot = world.insert_collider(
                ColliderBuilder::ball(robot.leg.foot_radius)
                    .translation(Vector::new(links_spec[2].length, 0.0, 0.0))
                    .density(0.0)
                    .friction(spec.friction)
                    .collision_groups(robot_groups),
                Some(links[2]),
            );
            LegHandles { links, joints: [joints[0], joints[1], joints[2]], foot }
        });

        let targets = joint_angles.map(|leg| leg.map(|angle| JointTarget { angle, velocity: 0.0 }));
        let mut hexapod = HexapodWorld {
            world,
            body,
            body_collider,
            ground,
            legs,
            max_torque: links_spec.map(|l| l.max_torque),
            spec,
            terrain: terrain.clone(),
            modes: [LegMode::Active; 6],
            targets,
        };
        hexapod.place_joints(&joint_angles);
        hexapod.apply_motors();
        hexapod
    }

    /// Set the multibody's joint coordinates, add the armature, and move the links there.
    fn place_joints(&mut self, joint_angles: &[[f64; 3]; 6]) {
        let armature = self.spec.joint_armature;
        for (leg, handles) in self.legs.iter().enumerate() {
            for (joint, handle) in handles.joints.iter().enumerate() {
                let (multibody, link_id) = self.world.multibody_joints.get_mut(*handle).expect("joint exists");
                let link = multibody.link_mut(link_id).expect("link exists");
                link.joint.apply_displacement(&[joint_angles[leg][joint]]);
                let dof = link.assembly_id();
                multibody.armature_mut()[dof] = armature;
            }
        }
        let (multibody, _) = self.world.multibody_joints.get_mut(self.legs[0].joints[0]).expect("joint exists");
        multibody.forward_kinematics(&self.world.bodies, true);
        multibody.update_rigid_bodies(&mut self.world.bodies, true);
    }

    /// The simulated ground's surface point hit by a ray from 10 m above the terrain function
    /// at world `(x, y)` going (almost) straight down, against the ground only; `None` where
    /// there is no ground in the world (beyond the tiles around the robot). The ray leans by
    /// 1 mm per metre: parry's heightfield misses exactly vertical rays.
    pub fn ground_below(&self, x: f64, y: f64) -> Option<[f64; 3]> {
        const FROM: f64 = 10.0;
        let origin = Vector::new(x, y, self.terrain.height_at(x, y) + FROM);
        let direction = Vector::new(1e-3, 1e-3, -1.0).normalize();
        let ray = Ray::new(origin, direction);
        // The ground is the only thing not attached to a body.
        let filter = QueryFilter::default().predicate(&|_, collider: &Collider| collider.parent().is_none());
        let (_, distance) = self.world.cast_ray(&ray, 2.0 * FROM, true, filter)?;
        let hit = origin + direction * distance;
        Some([hit.x, hit.y, hit.z])
    }

    pub fn spec(&self) -> &PhysicsSpec {
        &self.spec
    }

    pub fn mode(&self, leg: LegId) -> LegMode {
        self.modes[leg.index()]
    }

    /// Switch what drives a leg's motors; takes effect at the next step.
    pub fn set_mode(&mut self, leg: LegId, mode: LegMode) {
        self.modes[leg.index()] = mode;
    }

    /// A leg controller's command; ignored unless the leg is active.
    pub fn set_targets(&mut self, leg: LegId, targets: [JointTarget; 3]) {
        if self.modes[leg.index()] == LegMode::Active {
            self.targets[leg.index()] = targets;
        }
    }

    /// Hold `leg` at `targets` with no controller (a lost leg folding up).
    pub fn hold_at(&mut self, leg: LegId, targets: [JointTarget; 3]) {
        self.modes[leg.index()] = LegMode::Hold;
        self.targets[leg.index()] = targets;
    }

    /// Write targets and gains into the joint motors.
    fn apply_motors(&mut self) {
        for (leg, handles) in self.legs.iter().enumerate() {
            for (joint, handle) in handles.joints.iter().enumerate() {
                let (multibody, link_id) = self.world.multibody_joints.get_mut(*handle).expect("joint exists");
                let data = &mut multibody.link_mut(link_id).expect("link exists").joint.data;
                let target = self.targets[leg][joint];
                match self.modes[leg] {
                    LegMode::Active | LegMode::Hold => {
                        data.set_motor(
                            JointAxis::AngX,
                            target.angle,
                            target.velocity,
                            self.spec.motor_stiffness[joint],
                            self.spec.motor_damping[joint],
                        );
                    }
                    LegMode::Limp => {
                        data.set_motor(JointAxis::AngX, 0.0, 0.0, 0.0, LIMP_DAMPING);
                    }
                }
            }
        }
    }

    /// Bring the ground up to date around the body; once per control period, before its steps.
    pub fn follow_robot(&mut self) {
        let position = self.world.bodies[self.body].translation();
        self.place_ground_around([position.x, position.y]);
    }

    /// Bring the ground up to date for a body at world `(x, y)` (tests place it anywhere).
    pub fn place_ground_around(&mut self, position: [f64; 2]) {
        self.ground.follow(&mut self.world, position);
    }

    /// Advance one physics step (`spec.dt`).
    pub fn step(&mut self) {
        self.apply_motors();
        self.world.step();
    }

    /// The motor torque the position motor applies for `state` (N m): the PD law of the
    /// force-based motor, clamped to the torque limit; limp joints only have damping.
    pub(crate) fn motor_torque(&self, leg: usize, joint: usize, angle: f64, velocity: f64) -> f64 {
        match self.modes[leg] {
            LegMode::Limp => -LIMP_DAMPING * velocity,
            LegMode::Active | LegMode::Hold => {
                let target = self.targets[leg][joint];
                let torque = self.spec.motor_stiffness[joint] * (target.angle - angle)
                    + self.spec.motor_damping[joint] * (target.velocity - velocity);
                torque.clamp(-self.max_torque[joint], self.max_torque[joint])
            }
        }
    }
}

//! The robot as a tree of rigid links joined by joints: what the URDF export (`urdf`), the
//! transform tree (`/tf`) and the drawn model (`/robot`) all show, so that a URDF view, our
//! frames and our drawing agree by construction.
//!
//! The tree: `body` is the root (the base link, origin at its centre of mass). Per leg, e.g.
//! L1: `L1/coxa`, `L1/femur`, `L1/tibia` each hang on the revolute joint that drives it
//! (`L1/body-coxa`, `L1/coxa-femur`, `L1/femur-tibia`), `L1/foot` on a fixed joint
//! (`L1/foot`) at the tibia's tip. A link's frame is the physics agent's: D-H frame {i-1}
//! turned by theta_i, x along the link, z the joint axis (`LegKinematics::joint_origins`), so
//! a joint's angle is the paper's theta_i with its sign, and zero is the D-H zero. The foot
//! frame sits at the foot point of our kinematics, the centre of the foot sphere.
//!
//! Geometry as the physics agent has it: only the body (a box) and the feet (spheres)
//! collide; the links are drawn as boxes along their x axes and collide with nothing.

use leg_agent::kinematics::{JOINT_NAMES, LegKinematics};
use nalgebra::{Matrix4, Vector3};
use schemas::{LegId, RobotDescription};

/// The name of the base link and of the frame our transforms hang the legs on.
pub const BASE_LINK: &str = "body";

/// Thickness of a link as drawn (m); links have no collision shape.
const LINK_THICKNESS: f64 = 0.025;

/// The three moving links of a leg, in order from the body.
const LINK_NAMES: [&str; 3] = ["coxa", "femur", "tibia"];

/// A shape in its link's frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Shape {
    /// A box of `size` (x, y, z extents) centred at `centre`.
    Box { size: [f64; 3], centre: [f64; 3] },
    /// A sphere of `radius` at the link's origin.
    Sphere { radius: f64 },
}

/// How a link looks, and what of it collides.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Part {
    pub shape: Shape,
    pub colour: Colour,
    pub collides: bool,
}

/// A named colour (URDF materials have names).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Colour {
    pub name: &'static str,
    pub rgb: [f64; 3],
}

/// Mass properties of a link: mass, centre of mass and principal moments in its frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Inertial {
    pub mass: f64,
    pub centre_of_mass: [f64; 3],
    pub inertia: [f64; 3],
}

/// A rigid link.
#[derive(Debug, Clone, PartialEq)]
pub struct Link {
    pub name: String,
    /// All zero for the foot (its mass is part of the tibia's); written out all the same,
    /// because MuJoCo gives a link without `<inertial>` the mass of its geometry.
    pub inertial: Inertial,
    pub parts: Vec<Part>,
}

/// A revolute joint's limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits {
    /// rad.
    pub lower: f64,
    pub upper: f64,
    /// N m.
    pub effort: f64,
    /// rad/s.
    pub velocity: f64,
}

/// What a joint lets move.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum JointKind {
    Fixed,
    /// About the child link's z axis, driven by joint `index` (0..3) of `leg`.
    Revolute {
        leg: LegId,
        index: usize,
        limits: Limits,
    },
}

/// A joint: where the child link's frame is in the parent's at angle zero.
#[derive(Debug, Clone, PartialEq)]
pub struct Joint {
    pub name: String,
    pub parent: String,
    pub child: String,
    pub origin: Matrix4<f64>,
    pub kind: JointKind,
}

/// The whole robot.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotModel {
    pub name: String,
    /// Parents before children.
    pub links: Vec<Link>,
    /// In the order of `links`' children.
    pub joints: Vec<Joint>,
}

const BODY_COLOUR: Colour = Colour { name: "body", rgb: [0.3, 0.4, 0.6] };
const LINK_COLOUR: Colour = Colour { name: "link", rgb: [0.8, 0.6, 0.2] };
const FOOT_COLOUR: Colour = Colour { name: "foot", rgb: [0.2, 0.2, 0.2] };

/// A leg's link or joint name, e.g. `L1/femur`, `L1/coxa-femur`.
pub fn link_name(leg: LegId, link: &str) -> String {
    format!("{leg}/{link}")
}

impl RobotModel {
    pub fn new(robot: &RobotDescription) -> RobotModel {
        let body = &robot.body;
        let mut links = vec![Link {
            name: BASE_LINK.into(),
            inertial: Inertial { mass: body.mass, centre_of_mass: [0.0; 3], inertia: body.inertia },
            parts: vec![Part {
                shape: Shape::Box { size: [body.length, body.width, body.height], centre: [0.0; 3] },
                colour: BODY_COLOUR,
                collides: true,
            }],
        }];
        let mut joints = Vec::new();
        let specs = robot.links();
        for leg in LegId::ALL {
            let origins = LegKinematics::new(robot, leg).joint_origins();
            let mut parent = BASE_LINK.to_string();
            for (index, spec) in specs.iter().enumerate() {
                let name = link_name(leg, LINK_NAMES[index]);
                links.push(Link {
                    name: name.clone(),
                    inertial: Inertial { mass: spec.mass, centre_of_mass: [spec.length / 2.0, 0.0, 0.0], inertia: spec.inertia },
                    parts: vec![Part {
                        shape: Shape::Box { size: [spec.length, LINK_THICKNESS, LINK_THICKNESS], centre: [spec.length / 2.0, 0.0, 0.0] },
                        colour: LINK_COLOUR,
                        collides: false,
                    }],
                });
                let limits = Limits { lower: spec.angle_min, upper: spec.angle_max, effort: spec.max_torque, velocity: spec.max_velocity };
                joints.push(Joint {
                    name: link_name(leg, JOINT_NAMES[index]),
                    parent: parent.clone(),
                    child: name.clone(),
                    origin: origins[index],
                    kind: JointKind::Revolute { leg, index, limits },
                });
                parent = name;
            }
            let foot = link_name(leg, "foot");
            links.push(Link {
                name: foot.clone(),
                inertial: Inertial { mass: 0.0, centre_of_mass: [0.0; 3], inertia: [0.0; 3] },
                parts: vec![Part { shape: Shape::Sphere { radius: robot.leg.foot_radius }, colour: FOOT_COLOUR, collides: true }],
            });
            joints.push(Joint { name: foot.clone(), parent, child: foot, origin: origins[3], kind: JointKind::Fixed });
        }
        RobotModel { name: "hexapod".into(), links, joints }
    }

    /// Each joint's transform, parent -> child, at the given joint angles (per leg, rad).
    pub fn joint_transforms(&self, angles: &[[f64; 3]; 6]) -> impl Iterator<Item = (&Joint, Matrix4<f64>)> {
        let angles = *angles;
        self.joints.iter().map(move |joint| {
            let transform = match joint.kind {
                JointKind::Fixed => joint.origin,
                JointKind::Revolute { leg, index, .. } => {
                    joint.origin * Matrix4::from_axis_angle(&Vector3::z_axis(), angles[leg.index()][index])
                }
            };
            (joint, transform)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every link's frame in the body frame at the given joint angles.
    fn link_frames<'a>(model: &'a RobotModel, angles: &[[f64; 3]; 6]) -> Vec<(&'a str, Matrix4<f64>)> {
        let mut frames: Vec<(&str, Matrix4<f64>)> = vec![(BASE_LINK, Matrix4::identity())];
        for (joint, transform) in model.joint_transforms(angles) {
            let parent = frames.iter().find(|(name, _)| *name == joint.parent).expect("parents come first").1;
            frames.push((&joint.child, parent * transform));
        }
        frames
    }

    #[test]
    fn every_foot_frame_is_where_the_kinematics_puts_the_foot() {
        let robot = RobotDescription::default_robot();
        let model = RobotModel::new(&robot);
        let angles = [[0.3, -0.4, 1.1], [-0.2, 0.5, 0.9], [0.0, 0.0, 0.0], [1.0, -1.2, 2.0], [-0.7, 0.1, -0.5], [0.2, 0.3, 0.4]];
        let frames = link_frames(&model, &angles);
        for leg in LegId::ALL {
            let foot = frames.iter().find(|(name, _)| *name == link_name(leg, "foot")).unwrap().1;
            let expected = LegKinematics::new(&robot, leg).forward(&angles[leg.index()]);
            let error = (foot.fixed_view::<3, 1>(0, 3) - expected).norm();
            assert!(error < 1e-12, "{leg}: foot frame off by {error} m");
        }
    }

    #[test]
    fn the_model_weighs_what_the_description_says() {
        let robot = RobotDescription::default_robot();
        let mass: f64 = RobotModel::new(&robot).links.iter().map(|link| link.inertial.mass).sum();
        assert!((mass - robot.total_mass()).abs() < 1e-12);
    }

    #[test]
    fn each_leg_has_three_revolute_joints_named_with_the_leg_first_and_a_fixed_foot() {
        let model = RobotModel::new(&RobotDescription::default_robot());
        let names: Vec<&str> = model.joints.iter().filter(|j| j.name.starts_with("R2/")).map(|j| j.name.as_str()).collect();
        assert_eq!(names, ["R2/body-coxa", "R2/coxa-femur", "R2/femur-tibia", "R2/foot"]);
        assert_eq!(model.joints.iter().filter(|j| matches!(j.kind, JointKind::Revolute { .. })).count(), 18);
        assert_eq!(model.links.len(), 1 + 6 * 4);
    }
}

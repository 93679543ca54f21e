//! The robot as URDF, the robot description format of ROS, Foxglove, RViz, MuJoCo and
//! PyBullet: the tree of `robot_model` written out (links with mass, inertia, visual and
//! collision geometry; revolute joints with axis and limits). Numbers are written with every
//! digit (Rust's shortest round-trip form), so a reader gets our floats back exactly.
//!
//! What URDF cannot say and other engines must be told: the joints' position motors (gains
//! in `physics.motor_stiffness` / `motor_damping`, torque limit = the joint's `effort`), the
//! joint armature (`physics.joint_armature`), the friction coefficient and that the body is
//! free (URDF roots are fixed to the world unless the loader adds a free joint).

use std::fmt::Write;

use nalgebra::{Matrix4, Rotation3};

use crate::observe::robot_model::{Inertial, JointKind, Part, RobotModel, Shape};

/// The model as a URDF document.
pub fn to_urdf(model: &RobotModel) -> String {
    let mut xml = String::new();
    xml.push_str("<?xml version=\"1.0\"?>\n");
    xml.push_str("<!-- The hexapod robot, written by `hexapod config urdf` from its robot description. Frames and joint angles\n");
    xml.push_str("     are those of its recordings (/tf) and its kinematics: a joint's angle is the paper's D-H theta_i. -->\n");
    let _ = writeln!(xml, "<robot name=\"{}\">", model.name);
    for link in &model.links {
        let _ = writeln!(xml, "  <link name=\"{}\">", link.name);
        write_inertial(&mut xml, &link.inertial);
        for part in &link.parts {
            write_part(&mut xml, "visual", part);
            if part.collides {
                write_part(&mut xml, "collision", part);
            }
        }
        xml.push_str("  </link>\n");
    }
    for joint in &model.joints {
        let kind = match joint.kind {
            JointKind::Fixed => "fixed",
            JointKind::Revolute { .. } => "revolute",
        };
        let _ = writeln!(xml, "  <joint name=\"{}\" type=\"{kind}\">", joint.name);
        let _ = writeln!(xml, "    <parent link=\"{}\"/>", joint.parent);
        let _ = writeln!(xml, "    <child link=\"{}\"/>", joint.child);
        let _ = writeln!(xml, "    {}", origin(&joint.origin));
        if let JointKind::Revolute { limits, .. } = joint.kind {
            xml.push_str("    <axis xyz=\"0 0 1\"/>\n");
            let _ = writeln!(
                xml,
                "    <limit lower=\"{}\" upper=\"{}\" effort=\"{}\" velocity=\"{}\"/>",
                limits.lower, limits.upper, limits.effort, limits.velocity
            );
        }
        xml.push_str("  </joint>\n");
    }
    xml.push_str("</robot>\n");
    xml
}

fn write_inertial(xml: &mut String, inertial: &Inertial) {
    let [x, y, z] = inertial.centre_of_mass;
    let [ixx, iyy, izz] = inertial.inertia;
    xml.push_str("    <inertial>\n");
    let _ = writeln!(xml, "      <origin xyz=\"{x} {y} {z}\" rpy=\"0 0 0\"/>");
    let _ = writeln!(xml, "      <mass value=\"{}\"/>", inertial.mass);
    let _ = writeln!(xml, "      <inertia ixx=\"{ixx}\" ixy=\"0\" ixz=\"0\" iyy=\"{iyy}\" iyz=\"0\" izz=\"{izz}\"/>");
    xml.push_str("    </inertial>\n");
}

fn write_part(xml: &mut String, element: &str, part: &Part) {
    let ([x, y, z], geometry) = match part.shape {
        Shape::Box { size: [sx, sy, sz], centre } => (centre, format!("<box size=\"{sx} {sy} {sz}\"/>")),
        Shape::Sphere { radius } => ([0.0; 3], format!("<sphere radius=\"{radius}\"/>")),
    };
    let _ = writeln!(xml, "    <{element}>");
    let _ = writeln!(xml, "      <origin xyz=\"{x} {y} {z}\" rpy=\"0 0 0\"/>");
    let _ = writeln!(xml, "      <geometry>{geometry}</geometry>");
    if element == "visual" {
        let [r, g, b] = part.colour.rgb;
        let _ = writeln!(xml, "      <material name=\"{}\"><color rgba=\"{r} {g} {b} 1\"/></material>", part.colour.name);
    }
    let _ = writeln!(xml, "    </{element}>");
}

/// `<origin xyz rpy>` of a rigid transform; URDF's rpy is R = Rz(yaw) Ry(pitch) Rx(roll),
/// nalgebra's `euler_angles` convention.
fn origin(transform: &Matrix4<f64>) -> String {
    let rotation = Rotation3::from_matrix_unchecked(transform.fixed_view::<3, 3>(0, 0).into_owned());
    let (roll, pitch, yaw) = rotation.euler_angles();
    // Adding zero turns -0 into 0, which reads better and means the same.
    let [x, y, z, roll, pitch, yaw] = [transform[(0, 3)], transform[(1, 3)], transform[(2, 3)], roll, pitch, yaw].map(|v| v + 0.0);
    format!("<origin xyz=\"{x} {y} {z}\" rpy=\"{roll} {pitch} {yaw}\"/>")
}

#[cfg(test)]
mod tests {
    use super::*;
    use schemas::RobotDescription;

    #[test]
    fn origins_written_as_rpy_give_back_the_transform() {
        let model = RobotModel::new(&RobotDescription::default_robot());
        for joint in &model.joints {
            let text = origin(&joint.origin);
            let numbers: Vec<f64> =
                text.split('"').skip(1).step_by(2).flat_map(|v| v.split(' ').map(|n| n.parse::<f64>().unwrap())).collect();
            let rotation = Rotation3::from_euler_angles(numbers[3], numbers[4], numbers[5]);
            let mut back = rotation.to_homogeneous();
            back.fixed_view_mut::<3, 1>(0, 3).copy_from(&nalgebra::Vector3::new(numbers[0], numbers[1], numbers[2]));
            assert!((back - joint.origin).norm() < 1e-15, "{}: {text}", joint.name);
        }
    }

    #[test]
    fn every_link_and_joint_is_written_once() {
        let model = RobotModel::new(&RobotDescription::default_robot());
        let urdf = to_urdf(&model);
        for link in &model.links {
            assert_eq!(urdf.matches(&format!("<link name=\"{}\">", link.name)).count(), 1, "{}", link.name);
        }
        assert_eq!(urdf.matches("type=\"revolute\"").count(), 18);
        assert_eq!(urdf.matches("<collision>").count(), 1 + 6, "the body and the feet collide, nothing else");
    }
}

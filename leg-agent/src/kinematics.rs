//! Leg kinematics of the paper: the D-H chain, its closed form, analytic inverse kinematics
//! and the Jacobian.
//!
//! Frames: the body frame B (x forward, y left, z up); the leg frame {0} at the body-coxa
//! joint, `B_T_0 = Trans(x0, y0, z0) Rot(Z, beta1) Rot(Y, beta2)`; D-H frames {1}, {2}, {3}
//! (foot) with the paper's Table 1:
//!
//! | i | theta_i | alpha_i | a_i | d_i |
//! |---|---------|---------|-----|-----|
//! | 1 | theta1  | -90 deg | l1  | 0   |
//! | 2 | theta2  | 0       | l2  | 0   |
//! | 3 | theta3  | 0       | l3  | 0   |
//!
//! With alpha1 = -90 deg the femur and tibia pitch about a horizontal axis and positive
//! theta2, theta3 move the foot downwards.

use std::f64::consts::PI;
use std::fmt;

use nalgebra::{Matrix3, Matrix4, Vector3};
use schemas::{LegId, RobotDescription};

/// Names of the three joints, in order.
pub const JOINT_NAMES: [&str; 3] = ["body-coxa", "coxa-femur", "femur-tibia"];

/// Joint angles (theta1, theta2, theta3) in radians.
pub type JointAngles = [f64; 3];

/// The geometry of one leg: its shoulder pose in the body and its link lengths.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegGeometry {
    pub x0: f64,
    pub y0: f64,
    pub z0: f64,
    pub beta1: f64,
    pub beta2: f64,
    pub l1: f64,
    pub l2: f64,
    pub l3: f64,
}

/// Per-joint angle limits (rad).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    pub min: JointAngles,
    pub max: JointAngles,
}

impl JointLimits {
    /// The first joint outside its range, if any.
    pub fn violation(&self, q: &JointAngles) -> Option<LimitViolation> {
        (0..3).find(|&i| !(self.min[i]..=self.max[i]).contains(&q[i])).map(|joint| LimitViolation {
            joint,
            angle: q[joint],
            min: self.min[joint],
            max: self.max[joint],
        })
    }
}

/// One joint angle outside its limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LimitViolation {
    pub joint: usize,
    pub angle: f64,
    pub min: f64,
    pub max: f64,
}

impl fmt::Display for LimitViolation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{} joint theta{} = {:.4} rad outside [{}, {}]", JOINT_NAMES[self.joint], self.joint + 1, self.angle, self.min, self.max)
    }
}

/// Why a foot position has no joint solution.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IkError {
    #[error("foot position {0:?} is not a finite point")]
    NonFinite([f64; 3]),
    #[error(
        "foot position {foot:?} is unreachable: it is {distance:.4} m from the coxa-femur joint, \
         the femur and tibia reach {min:.4} to {max:.4} m"
    )]
    Unreachable { foot: [f64; 3], distance: f64, min: f64, max: f64 },
    #[error("foot position {0:?} lies on the body-coxa axis: the coxa angle is undefined there")]
    OnCoxaAxis([f64; 3]),
    #[error("foot position {foot:?} is reachable only outside the joint limits: {}",
        violations.iter().map(ToString::to_string).collect::<Vec<_>>().join("; "))]
    JointLimits { foot: [f64; 3], violations: Vec<LimitViolation> },
}

/// Kinematics of one leg of a robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegKinematics {
    pub leg: LegId,
    pub geometry: LegGeometry,
    pub limits: JointLimits,
}

/// Below this horizontal distance from the coxa axis the coxa angle is treated as undefined.
const COXA_AXIS_TOLERANCE: f64 = 1e-9;

impl LegKinematics {
    pub fn new(robot: &RobotDescription, leg: LegId) -> LegKinematics {
        let mount = robot.mount(leg);
        let [coxa, femur, tibia] = robot.links();
        LegKinematics {
            leg,
            geometry: LegGeometry {
                x0: mount.x0,
                y0: mount.y0,
                z0: mount.z0,
                beta1: mount.beta1,
                beta2: mount.beta2,
                l1: coxa.length,
                l2: femur.length,
                l3: tibia.length,
            },
            limits: JointLimits {
                min: [coxa.angle_min, femur.angle_min, tibia.angle_min],
                max: [coxa.angle_max, femur.angle_max, tibia.angle_max],
            },
        }
    }

    /// All six legs of a robot, indexed by [`LegId::index`].
    pub fn all(robot: &RobotDescription) -> [LegKinematics; 6] {
        LegId::ALL.map(|leg| LegKinematics::new(robot, leg))
    }

    /// `B_T_0 = Trans(x0, y0, z0) Rot(Z, beta1) Rot(Y, beta2)`.
    pub fn shoulder_transform(&self) -> Matrix4<f64> {
        let g = &self.geometry;
        Matrix4::new_translation(&Vector3::new(g.x0, g.y0, g.z0))
            * Matrix4::from_axis_angle(&Vector3::z_axis(), g.beta1)
            * Matrix4::from_axis_angle(&Vector3::y_axis(), g.beta2)
    }

    /// The frames {0} (shoulder), {1}, {2} and {3} (foot) in the body frame, by composing the
    /// D-H chain. This is the reference the closed form is tested against, and what a viewer
    /// needs to draw the links.
    pub fn chain_frames(&self, q: &JointAngles) -> [Matrix4<f64>; 4] {
        let [dh1, dh2, dh3] = self.dh_table();
        let f0 = self.shoulder_transform();
        let f1 = f0 * dh_transform(q[0], dh1.alpha, dh1.a, 0.0);
        let f2 = f1 * dh_transform(q[1], dh2.alpha, dh2.a, 0.0);
        let f3 = f2 * dh_transform(q[2], dh3.alpha, dh3.a, 0.0);
        [f0, f1, f2, f3]
    }

    /// The paper's Table 1 for this leg (d_i = 0 throughout).
    fn dh_table(&self) -> [DhRow; 3] {
        let g = &self.geometry;
        [DhRow { alpha: -PI / 2.0, a: g.l1 }, DhRow { alpha: 0.0, a: g.l2 }, DhRow { alpha: 0.0, a: g.l3 }]
    }

    /// The same chain as rigid links, the way a robot description (URDF) or a transform tree
    /// joins them: link i's frame is D-H frame {i-1} turned by theta_i about its z axis (x
    /// along the link, z the joint axis: the physics agent's link frames). Returns where each
    /// joint sits in its parent's frame with its angle at zero — the shoulder `B_T_0` in the
    /// body, then `Trans(X, a_i) Rot(X, alpha_i)` in link i for the next joint — and last the
    /// foot point in the tibia's frame. Link i in the body is then the product over
    /// `origin_j Rot(Z, theta_j)`, j <= i.
    pub fn joint_origins(&self) -> [Matrix4<f64>; 4] {
        let [dh1, dh2, dh3] = self.dh_table();
        [
            self.shoulder_transform(),
            dh_transform(0.0, dh1.alpha, dh1.a, 0.0),
            dh_transform(0.0, dh2.alpha, dh2.a, 0.0),
            dh_transform(0.0, dh3.alpha, dh3.a, 0.0),
        ]
    }

    /// Foot position in the body frame from the D-H chain.
    pub fn forward_chain(&self, q: &JointAngles) -> Vector3<f64> {
        self.chain_frames(q)[3].fixed_view::<3, 1>(0, 3).into_owned()
    }

    /// Foot position in the body frame from the paper's closed form.
    ///
    /// Erratum: the paper prints `Py = y0 - C(beta1)(l1 S1 + l2 S1 C2 + l3 S1 C23) - ...`.
    /// Composing the chain gives `+ C(beta1)(...)` for that term (the lateral reach of the
    /// coxa yaw rotated by beta1); the sign is corrected here. Px and Pz are as printed.
    pub fn forward(&self, q: &JointAngles) -> Vector3<f64> {
        let g = &self.geometry;
        let (s1, c1) = q[0].sin_cos();
        let (s2, c2) = q[1].sin_cos();
        let (s23, c23) = (q[1] + q[2]).sin_cos();
        let (sb1, cb1) = g.beta1.sin_cos();
        let (sb2, cb2) = g.beta2.sin_cos();
        // Horizontal reach along the coxa direction and the drop below the shoulder.
        let reach = g.l1 + g.l2 * c2 + g.l3 * c23;
        let drop = g.l2 * s2 + g.l3 * s23;
        let along = c1 * reach; // l1 C1 + l2 C1 C2 + l3 C1 C23
        let across = s1 * reach; // l1 S1 + l2 S1 C2 + l3 S1 C23
        Vector3::new(
            g.x0 - sb1 * across - cb1 * sb2 * drop + cb1 * cb2 * along,
            g.y0 + cb1 * across - sb1 * sb2 * drop + sb1 * cb2 * along,
            g.z0 - sb2 * along - cb2 * drop,
        )
    }

    /// d(foot)/d(q), body frame (m/rad).
    pub fn jacobian(&self, q: &JointAngles) -> Matrix3<f64> {
        let g = &self.geometry;
        let (s1, c1) = q[0].sin_cos();
        let (s2, c2) = q[1].sin_cos();
        let (s23, c23) = (q[1] + q[2]).sin_cos();
        let reach = g.l1 + g.l2 * c2 + g.l3 * c23;
        // Foot in frame {0}: (c1 reach, s1 reach, -drop).
        let d_reach = [-(g.l2 * s2 + g.l3 * s23), -g.l3 * s23];
        let d_drop = [g.l2 * c2 + g.l3 * c23, g.l3 * c23];
        let in_leg_frame = Matrix3::new(
            -s1 * reach,
            c1 * d_reach[0],
            c1 * d_reach[1],
            c1 * reach,
            s1 * d_reach[0],
            s1 * d_reach[1],
            0.0,
            -d_drop[0],
            -d_drop[1],
        );
        self.shoulder_rotation() * in_leg_frame
    }

    /// Joint velocities that move the foot at `foot_velocity` (body frame, m/s).
    /// `None` at a singular configuration (leg stretched or foot on the coxa axis).
    pub fn joint_velocities(&self, q: &JointAngles, foot_velocity: &Vector3<f64>) -> Option<Vector3<f64>> {
        let jacobian = self.jacobian(q);
        // Refuse near-singular solves instead of returning huge velocities.
        let scale = self.geometry.l2 * self.geometry.l3 * (self.geometry.l1 + self.geometry.l2 + self.geometry.l3);
        if jacobian.determinant().abs() < 1e-9 * scale {
            return None;
        }
        jacobian.lu().solve(foot_velocity)
    }

    /// Every joint solution for a foot position (body frame) within the joint limits,
    /// angles wrapped to (-pi, pi]. Up to four: coxa facing the foot or away from it, each
    /// with the knee bent either way.
    pub fn inverse(&self, foot: &Vector3<f64>) -> Result<Vec<JointAngles>, IkError> {
        let shoulder = self.shoulder_frame();
        let mut candidates = Vec::with_capacity(4);
        self.each_candidate(&shoulder, foot, |q| {
            candidates.push(q);
            false
        })?;
        if candidates.is_empty() {
            return Err(self.unreachable(&shoulder, foot));
        }
        candidates.dedup_by(|a, b| a.iter().zip(b.iter()).all(|(x, y)| (x - y).abs() < 1e-12));
        let (valid, violations): (Vec<_>, Vec<_>) =
            candidates.into_iter().map(|q| (q, self.limits.violation(&q))).partition(|(_, violation)| violation.is_none());
        if valid.is_empty() {
            let foot = [foot.x, foot.y, foot.z];
            return Err(IkError::JointLimits { foot, violations: violations.into_iter().filter_map(|(_, v)| v).collect() });
        }
        Ok(valid.into_iter().map(|(q, _)| q).collect())
    }

    /// The closed form's candidate solutions for `foot`, limits not checked, in a fixed
    /// order, each passed to `visit` until it returns true (stop). The one computation
    /// behind [`Self::inverse`] and [`Self::reachability`]; the latter stops at the first
    /// candidate within the limits and allocates nothing (rule 1's room samples a stride
    /// axis every 5 mm, every time the axis turns).
    fn each_candidate(
        &self,
        shoulder: &ShoulderFrame,
        foot: &Vector3<f64>,
        mut visit: impl FnMut(JointAngles) -> bool,
    ) -> Result<(), IkError> {
        let foot_array = [foot.x, foot.y, foot.z];
        if !foot.iter().all(|v| v.is_finite()) {
            return Err(IkError::NonFinite(foot_array));
        }
        let g = &self.geometry;
        let local = shoulder.to_leg * (foot - shoulder.origin);
        let horizontal = local.x.hypot(local.y);
        if horizontal < COXA_AXIS_TOLERANCE {
            return Err(IkError::OnCoxaAxis(foot_array));
        }
        let drop = -local.z;
        let facing = local.y.atan2(local.x);
        for (theta1, reach) in [(facing, horizontal), (facing + PI, -horizontal)] {
            // Planar two-link problem: l2 C2 + l3 C23 = u, l2 S2 + l3 S23 = drop.
            let u = reach - g.l1;
            let distance = u.hypot(drop);
            let cos3 = (distance * distance - g.l2 * g.l2 - g.l3 * g.l3) / (2.0 * g.l2 * g.l3);
            // Tolerate rounding at the workspace boundary, never produce NaN.
            if cos3.abs() > 1.0 + 1e-12 {
                continue;
            }
            let magnitude3 = cos3.clamp(-1.0, 1.0).acos();
            for theta3 in [magnitude3, -magnitude3] {
                let theta2 = drop.atan2(u) - (g.l3 * theta3.sin()).atan2(g.l2 + g.l3 * theta3.cos());
                if visit([wrap(theta1), wrap(theta2), wrap(theta3)]) {
                    return Ok(());
                }
            }
        }
        Ok(())
    }

    /// Reported when nothing reaches `foot`: its distance with the coxa facing it.
    fn unreachable(&self, shoulder: &ShoulderFrame, foot: &Vector3<f64>) -> IkError {
        let g = &self.geometry;
        let local = shoulder.to_leg * (foot - shoulder.origin);
        let distance = (local.x.hypot(local.y) - g.l1).hypot(-local.z);
        IkError::Unreachable { foot: [foot.x, foot.y, foot.z], distance, min: (g.l2 - g.l3).abs(), max: g.l2 + g.l3 }
    }

    /// The solution closest (in joint space) to `reference`, e.g. the current joint angles.
    pub fn inverse_nearest(&self, foot: &Vector3<f64>, reference: &JointAngles) -> Result<JointAngles, IkError> {
        let solutions = self.inverse(foot)?;
        let distance = |q: &JointAngles| -> f64 { q.iter().zip(reference).map(|(a, b)| wrap(a - b).powi(2)).sum() };
        Ok(solutions.into_iter().min_by(|a, b| distance(a).total_cmp(&distance(b))).expect("inverse returns at least one solution"))
    }

    /// Whether a foot position (body frame) has a joint solution within the limits.
    pub fn reachable(&self, foot: &Vector3<f64>) -> bool {
        self.reachability()(foot)
    }

    /// [`Self::reachable`] for many points: the shoulder frame computed once.
    pub fn reachability(&self) -> impl Fn(&Vector3<f64>) -> bool + '_ {
        let shoulder = self.shoulder_frame();
        move |foot| {
            let mut within_limits = false;
            let solvable = self.each_candidate(&shoulder, foot, |q| {
                within_limits = self.limits.violation(&q).is_none();
                within_limits
            });
            solvable.is_ok() && within_limits
        }
    }

    fn shoulder_rotation(&self) -> Matrix3<f64> {
        self.shoulder_transform().fixed_view::<3, 3>(0, 0).into_owned()
    }

    fn shoulder_frame(&self) -> ShoulderFrame {
        let g = &self.geometry;
        ShoulderFrame { to_leg: self.shoulder_rotation().transpose(), origin: Vector3::new(g.x0, g.y0, g.z0) }
    }
}

/// Where the leg frame {0} is in the body: a body-frame point p is `to_leg * (p - origin)`
/// in it.
#[derive(Debug, Clone, Copy)]
struct ShoulderFrame {
    to_leg: Matrix3<f64>,
    origin: Vector3<f64>,
}

/// One row of a D-H table: the link twist alpha_i and length a_i.
#[derive(Debug, Clone, Copy)]
struct DhRow {
    alpha: f64,
    a: f64,
}

/// Standard D-H link transform `Rot(Z, theta) Trans(Z, d) Trans(X, a) Rot(X, alpha)`.
fn dh_transform(theta: f64, alpha: f64, a: f64, d: f64) -> Matrix4<f64> {
    let (st, ct) = theta.sin_cos();
    let (sa, ca) = alpha.sin_cos();
    Matrix4::new(
        ct,
        -st * ca,
        st * sa,
        a * ct, //
        st,
        ct * ca,
        -ct * sa,
        a * st, //
        0.0,
        sa,
        ca,
        d, //
        0.0,
        0.0,
        0.0,
        1.0,
    )
}

/// Wrap an angle to (-pi, pi].
pub fn wrap(angle: f64) -> f64 {
    let wrapped = (angle + PI).rem_euclid(2.0 * PI) - PI;
    if wrapped <= -PI { wrapped + 2.0 * PI } else { wrapped }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::rngs::StdRng;
    use rand::{Rng, SeedableRng};

    fn default_legs() -> [LegKinematics; 6] {
        LegKinematics::all(&RobotDescription::default_robot())
    }

    /// A leg with an arbitrary tilted mount, so beta2 and odd beta1 are exercised too.
    fn random_leg(rng: &mut StdRng) -> LegKinematics {
        let mut leg = default_legs()[0];
        leg.geometry = LegGeometry {
            x0: rng.random_range(-0.3..0.3),
            y0: rng.random_range(-0.3..0.3),
            z0: rng.random_range(-0.1..0.1),
            beta1: rng.random_range(-PI..PI),
            beta2: rng.random_range(-0.8..0.8),
            l1: rng.random_range(0.02..0.1),
            l2: rng.random_range(0.08..0.25),
            l3: rng.random_range(0.08..0.3),
        };
        leg
    }

    fn random_angles(rng: &mut StdRng, limits: &JointLimits) -> JointAngles {
        std::array::from_fn(|i| rng.random_range(limits.min[i]..limits.max[i]))
    }

    #[test]
    fn closed_form_matches_the_chain() {
        let mut rng = StdRng::seed_from_u64(0x5eed_0001);
        for _ in 0..20_000 {
            let leg = random_leg(&mut rng);
            let q = std::array::from_fn(|_| rng.random_range(-PI..PI));
            let error = (leg.forward(&q) - leg.forward_chain(&q)).norm();
            assert!(error < 1e-12, "closed form and chain differ by {error} at {q:?}");
        }
    }

    #[test]
    fn the_links_joined_at_their_joint_origins_are_the_chain() {
        let mut rng = StdRng::seed_from_u64(0x5eed_0007);
        for _ in 0..1_000 {
            let leg = random_leg(&mut rng);
            let q: JointAngles = std::array::from_fn(|_| rng.random_range(-PI..PI));
            let [shoulder, coxa_to_femur, femur_to_tibia, tibia_to_foot] = leg.joint_origins();
            let turn = |angle: f64| Matrix4::from_axis_angle(&Vector3::z_axis(), angle);
            let coxa = shoulder * turn(q[0]);
            let femur = coxa * coxa_to_femur * turn(q[1]);
            let tibia = femur * femur_to_tibia * turn(q[2]);
            let foot = tibia * tibia_to_foot;
            let frames = leg.chain_frames(&q);
            for (link, frame) in [(coxa * coxa_to_femur, frames[1]), (femur * femur_to_tibia, frames[2]), (foot, frames[3])] {
                assert!((link - frame).norm() < 1e-12, "{link} vs {frame}");
            }
        }
    }

    #[test]
    fn the_printed_py_sign_is_wrong() {
        // With beta1 = 0 the coxa points along +x and a positive coxa angle swings the foot
        // towards +y: the chain says so, the printed formula would say -y.
        let mut leg = default_legs()[0];
        leg.geometry.beta1 = 0.0;
        let q = [0.3, 0.0, 0.0];
        let foot = leg.forward_chain(&q);
        assert!(foot.y > leg.geometry.y0);
        assert!((leg.forward(&q) - foot).norm() < 1e-12);
    }

    #[test]
    fn inverse_round_trips_on_random_reachable_points() {
        let mut rng = StdRng::seed_from_u64(0x5eed_0002);
        for _ in 0..20_000 {
            let leg = random_leg(&mut rng);
            let q = random_angles(&mut rng, &leg.limits);
            let foot = leg.forward(&q);
            if leg.inverse(&foot).is_err() {
                // Only the coxa-axis singularity may refuse a point that FK produced.
                assert!(matches!(leg.inverse(&foot), Err(IkError::OnCoxaAxis(_))));
                continue;
            }
            let solutions = leg.inverse(&foot).unwrap();
            for solution in &solutions {
                let error = (leg.forward(solution) - foot).norm();
                assert!(error < 1e-9, "FK(IK(p)) misses p by {error} m");
                assert!(leg.limits.violation(solution).is_none());
            }
            let contains_q = solutions.iter().any(|s| s.iter().zip(&q).all(|(a, b)| wrap(a - b).abs() < 1e-6));
            assert!(contains_q, "IK(FK({q:?})) = {solutions:?} lacks q");
        }
    }

    #[test]
    fn default_legs_round_trip_too() {
        let mut rng = StdRng::seed_from_u64(0x5eed_0003);
        for leg in default_legs() {
            for _ in 0..2_000 {
                let q = random_angles(&mut rng, &leg.limits);
                let foot = leg.forward(&q);
                let nearest = leg.inverse_nearest(&foot, &q).unwrap();
                assert!(nearest.iter().zip(&q).all(|(a, b)| (a - b).abs() < 1e-6));
            }
        }
    }

    #[test]
    fn reachability_answers_what_the_inverse_kinematics_does_everywhere() {
        // Points in and far outside each leg's workspace and its joint limits, on the
        // default robot and on random mounts.
        let mut rng = StdRng::seed_from_u64(0x5eed_0004);
        let random_legs: Vec<LegKinematics> = (0..6).map(|_| random_leg(&mut rng)).collect();
        for leg in default_legs().into_iter().chain(random_legs) {
            let reachable = leg.reachability();
            let mut both = [0; 2];
            for _ in 0..5_000 {
                let g = &leg.geometry;
                let offset = Vector3::from_fn(|_, _| rng.random_range(-0.4..0.4));
                let foot = Vector3::new(g.x0, g.y0, g.z0) + offset;
                let expected = leg.inverse(&foot).is_ok();
                assert_eq!(reachable(&foot), expected, "leg {:?} at {foot:?}", leg.geometry);
                both[usize::from(expected)] += 1;
            }
            assert!(both.iter().all(|&n| n > 100), "too few points on one side: {both:?}");
        }
    }

    #[test]
    fn unreachable_points_are_errors_not_nan() {
        let leg = default_legs()[0];
        let far = Vector3::new(2.0, 2.0, -1.0);
        assert!(matches!(leg.inverse(&far), Err(IkError::Unreachable { .. })));
        let nan = Vector3::new(f64::NAN, 0.0, 0.0);
        assert!(matches!(leg.inverse(&nan), Err(IkError::NonFinite(_))));
        let on_axis = Vector3::new(leg.geometry.x0, leg.geometry.y0, -0.1);
        assert!(matches!(leg.inverse(&on_axis), Err(IkError::OnCoxaAxis(_))));
        // Behind the body: reachable in distance, only with the coxa far outside its limits.
        let behind = Vector3::new(leg.geometry.x0, leg.geometry.y0 - 0.2, -0.1);
        let error = leg.inverse(&behind).unwrap_err();
        assert!(matches!(error, IkError::JointLimits { .. }), "{error}");
        assert!(error.to_string().contains("body-coxa"), "{error}");
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let mut rng = StdRng::seed_from_u64(0x5eed_0004);
        for _ in 0..2_000 {
            let leg = random_leg(&mut rng);
            let q: JointAngles = std::array::from_fn(|_| rng.random_range(-PI..PI));
            let jacobian = leg.jacobian(&q);
            let h = 1e-6;
            for joint in 0..3 {
                let (mut plus, mut minus) = (q, q);
                plus[joint] += h;
                minus[joint] -= h;
                let numeric = (leg.forward(&plus) - leg.forward(&minus)) / (2.0 * h);
                let error = (numeric - jacobian.column(joint)).norm();
                assert!(error < 1e-7, "column {joint} off by {error}");
            }
        }
    }

    #[test]
    fn joint_velocities_reproduce_the_foot_velocity() {
        let leg = default_legs()[1];
        let q = [0.2, -0.4, 1.8];
        let v = Vector3::new(-0.1, 0.02, 0.05);
        let qdot = leg.joint_velocities(&q, &v).unwrap();
        assert!((leg.jacobian(&q) * qdot - v).norm() < 1e-12);
        // Fully stretched leg: singular.
        assert!(leg.joint_velocities(&[0.0, 0.0, 0.0], &v).is_none());
    }

    #[test]
    fn wrap_stays_in_half_open_interval() {
        for a in [-7.0, -PI, -1.0, 0.0, 1.0, PI, 7.0, 3.0 * PI] {
            let w = wrap(a);
            assert!(w > -PI && w <= PI, "{a} -> {w}");
            assert!(((a - w) / (2.0 * PI)).fract().abs() < 1e-12 || ((a - w) / (2.0 * PI)).fract().abs() > 1.0 - 1e-12);
        }
    }
}

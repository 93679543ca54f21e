//! The leg's workspace: a sampled cross-section of the reachable set parallel to the body's
//! sagittal (x-z) plane, and the stride x lift rectangle the paper plans within.
//!
//! Reachable means: inverse kinematics has a solution within the joint limits. The
//! rectangle's bottom edge is the stance plane (`height`, the foot's z in the body frame);
//! it spans `lift` upwards and as far as possible along x ("stride").

use nalgebra::Vector3;
use schemas::{ConfigError, LegId, RobotDescription};

use crate::kinematics::LegKinematics;

/// Default sampling step of the cross-section and of the rectangle search (m).
pub const DEFAULT_RESOLUTION: f64 = 0.001;

/// A sampled cross-section of the reachable set in the plane `y = plane_y` (body frame).
#[derive(Debug, Clone)]
pub struct SagittalSection {
    pub plane_y: f64,
    pub resolution: f64,
    /// Sample x coordinates (m), ascending.
    pub xs: Vec<f64>,
    /// Sample z coordinates (m), ascending.
    pub zs: Vec<f64>,
    /// `reachable[iz][ix]` for the point `(xs[ix], plane_y, zs[iz])`.
    pub reachable: Vec<Vec<bool>>,
}

impl SagittalSection {
    /// Sample a square window around the shoulder large enough to hold the whole leg.
    pub fn sample(kinematics: &LegKinematics, plane_y: f64, resolution: f64) -> SagittalSection {
        let g = &kinematics.geometry;
        let extent = g.l1 + g.l2 + g.l3 + resolution;
        let xs = grid(g.x0 - extent, g.x0 + extent, resolution);
        let zs = grid(g.z0 - extent, g.z0 + extent, resolution);
        let is_reachable = kinematics.reachability();
        let reachable = zs.iter().map(|&z| xs.iter().map(|&x| is_reachable(&Vector3::new(x, plane_y, z))).collect()).collect();
        SagittalSection { plane_y, resolution, xs, zs, reachable }
    }

    /// Fraction of the sampled window that is reachable.
    pub fn reachable_fraction(&self) -> f64 {
        let total = self.xs.len() * self.zs.len();
        let reachable: usize = self.reachable.iter().map(|row| row.iter().filter(|&&r| r).count()).sum();
        reachable as f64 / total as f64
    }
}

/// An axis-aligned rectangle in the sagittal plane: stride along x, lift along z.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StrideRectangle {
    pub plane_y: f64,
    pub x_min: f64,
    pub x_max: f64,
    pub z_min: f64,
    pub z_max: f64,
}

impl StrideRectangle {
    pub fn stride(&self) -> f64 {
        self.x_max - self.x_min
    }

    pub fn lift(&self) -> f64 {
        self.z_max - self.z_min
    }

    pub fn centre_x(&self) -> f64 {
        (self.x_min + self.x_max) / 2.0
    }

    /// The first sample point (boundary and interior, at `resolution`) outside the workspace.
    pub fn first_unreachable(&self, kinematics: &LegKinematics, resolution: f64) -> Option<[f64; 3]> {
        let reachable = kinematics.reachability();
        grid(self.z_min, self.z_max, resolution).into_iter().find_map(|z| {
            grid(self.x_min, self.x_max, resolution).into_iter().find_map(|x| {
                let point = Vector3::new(x, self.plane_y, z);
                (!reachable(&point)).then_some([x, self.plane_y, z])
            })
        })
    }
}

/// The longest stride rectangle of the given lift with its bottom edge at `height`:
/// the longest run of x samples whose whole vertical segment `[height, height + lift]` is
/// reachable. `None` if no column is.
pub fn largest_stride_rectangle(
    kinematics: &LegKinematics,
    plane_y: f64,
    height: f64,
    lift: f64,
    resolution: f64,
) -> Option<StrideRectangle> {
    let g = &kinematics.geometry;
    let extent = g.l1 + g.l2 + g.l3 + resolution;
    let xs = grid(g.x0 - extent, g.x0 + extent, resolution);
    let zs = grid(height, height + lift, resolution);
    let reachable = kinematics.reachability();
    let column_reachable = |x: f64| zs.iter().all(|&z| reachable(&Vector3::new(x, plane_y, z)));
    let mut best: Option<(usize, usize)> = None;
    let mut run_start = None;
    for (i, &x) in xs.iter().enumerate() {
        match (column_reachable(x), run_start) {
            (true, None) => run_start = Some(i),
            (false, Some(start)) => {
                best = longer(best, (start, i - 1));
                run_start = None;
            }
            _ => {}
        }
    }
    if let Some(start) = run_start {
        best = longer(best, (start, xs.len() - 1));
    }
    best.map(|(first, last)| StrideRectangle { plane_y, x_min: xs[first], x_max: xs[last], z_min: height, z_max: height + lift })
}

fn longer(best: Option<(usize, usize)>, run: (usize, usize)) -> Option<(usize, usize)> {
    match best {
        Some((a, b)) if b - a >= run.1 - run.0 => best,
        _ => Some(run),
    }
}

/// The planned stride rectangle of `leg`: the longest stride (S_max) centred on its nominal
/// foot position, extended rearwards by the rule-1 inhibition shift (how far behind its
/// PEP a leg may be held), bottom edge on the ground at the standing height.
pub fn planned_rectangle(robot: &RobotDescription, leg: LegId) -> StrideRectangle {
    let [x, y, z] = robot.nominal_foot(leg);
    let half = robot.gait.max_stride / 2.0;
    StrideRectangle { plane_y: y, x_min: x - half - robot.rules.inhibition_shift, x_max: x + half, z_min: z, z_max: z + robot.gait.lift }
}

/// Check that every leg's planned stride rectangle lies inside its workspace.
pub fn check_stride_fits(robot: &RobotDescription) -> Result<(), ConfigError> {
    for kinematics in LegKinematics::all(robot) {
        let rectangle = planned_rectangle(robot, kinematics.leg);
        if let Some(point) = rectangle.first_unreachable(&kinematics, DEFAULT_RESOLUTION) {
            let largest = largest_stride_rectangle(&kinematics, rectangle.plane_y, rectangle.z_min, rectangle.lift(), DEFAULT_RESOLUTION)
                .map_or("none".to_string(), |r| format!("{:.3} m", r.stride()));
            return Err(ConfigError::invalid(
                "gait.max_stride",
                robot.gait.max_stride,
                format!(
                    "leg {}'s planned rectangle (longest stride plus rules.inhibition_shift = {:.3} m along x, \
                     from x = {:.3} m, at y = {:.3} m; lift {:.3} m from z = {:.3} m) must lie in its workspace, \
                     but ({:.3}, {:.3}, {:.3}) is unreachable; the largest stride with this lift at this \
                     height is {largest} (change gait.max_stride, gait.lift, gait.standing_height, \
                     gait.foot_reach, rules.inhibition_shift or the leg)",
                    kinematics.leg,
                    rectangle.stride(),
                    rectangle.x_min,
                    rectangle.plane_y,
                    rectangle.lift(),
                    rectangle.z_min,
                    point[0],
                    point[1],
                    point[2],
                ),
            ));
        }
    }
    Ok(())
}

/// Sampling step along a stride axis (m).
const AXIS_STEP: f64 = 0.005;

/// How far (m) a foot can go from `start` (on the stance plane, body frame) along the
/// horizontal unit `direction`, up to `limit`, with the whole segment reachable on the stance
/// plane and `lift` above it (sampled every 5 mm). `limit` itself if all of it is.
pub fn reach_along(kinematics: &LegKinematics, start: &Vector3<f64>, direction: &Vector3<f64>, limit: f64, lift: f64) -> f64 {
    let foot_reachable = kinematics.reachability();
    let reachable = |d: f64| {
        let point = start + direction * d;
        foot_reachable(&point) && foot_reachable(&(point + Vector3::z() * lift))
    };
    let mut reached = 0.0;
    for d in grid(0.0, limit, AXIS_STEP) {
        if !reachable(d) {
            return reached;
        }
        reached = d;
    }
    limit
}

/// A stride (plus rule 1's room) that a leg cannot reach along its stride axis.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "leg {leg} would need {needed:.3} m along its stride axis ({:.2}, {:.2}) from its AEP (stride {stride:.3} m plus {room:.3} m of rule-1 room) but reaches {reached:.3} m",
    axis[0], axis[1]
)]
pub struct StrideOutOfReach {
    pub leg: LegId,
    pub axis: [f64; 2],
    pub stride: f64,
    pub room: f64,
    pub needed: f64,
    pub reached: f64,
}

/// Whether `leg` can walk a stride of `stride` (m) centred on its nominal foot along the
/// horizontal unit `axis` (its swing direction), with `room` (m) behind the PEP for rule 1
/// to hold it back; the error says how far it reaches.
pub fn stride_fits_along(
    robot: &RobotDescription,
    leg: LegId,
    axis: &Vector3<f64>,
    stride: f64,
    room: f64,
) -> Result<(), StrideOutOfReach> {
    let kinematics = LegKinematics::new(robot, leg);
    let aep = Vector3::from(robot.nominal_foot(leg)) + axis * (stride / 2.0);
    let needed = stride + room;
    let reached = reach_along(&kinematics, &aep, &-axis, needed, robot.gait.lift);
    if reached >= needed { Ok(()) } else { Err(StrideOutOfReach { leg, axis: [axis.x, axis.y], stride, room, needed, reached }) }
}

/// Load a robot description (or the built-in one) and check everything, including the
/// stride rectangle: what every command that uses a robot calls.
pub fn load_checked_robot(path: Option<&std::path::Path>) -> Result<RobotDescription, ConfigError> {
    let robot = RobotDescription::load_or_default(path)?;
    check_stride_fits(&robot)?;
    Ok(robot)
}

/// `n` evenly spaced samples from `start` to `end` inclusive, about `step` apart.
fn grid(start: f64, end: f64, step: f64) -> Vec<f64> {
    let intervals = ((end - start) / step).round().max(1.0) as usize;
    (0..=intervals).map(|i| start + (end - start) * i as f64 / intervals as f64).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_stride_rectangle_is_inside_every_workspace() {
        let robot = RobotDescription::default_robot();
        check_stride_fits(&robot).unwrap();
        for kinematics in LegKinematics::all(&robot) {
            let planned = planned_rectangle(&robot, kinematics.leg);
            assert!(planned.first_unreachable(&kinematics, 0.0005).is_none());
            let largest =
                largest_stride_rectangle(&kinematics, planned.plane_y, planned.z_min, planned.lift(), DEFAULT_RESOLUTION).unwrap();
            assert!(largest.stride() >= planned.stride(), "{largest:?}");
            assert!(planned.stride() >= 0.2 && planned.lift() >= 0.05);
            assert!(largest.x_min <= planned.x_min && largest.x_max >= planned.x_max);
        }
    }

    #[test]
    fn rule_1_has_its_whole_room_walking_forwards_and_less_walking_sideways() {
        let robot = RobotDescription::default_robot();
        let shift = robot.rules.inhibition_shift;
        for leg in LegId::ALL {
            let kinematics = LegKinematics::new(&robot, leg);
            let mut pep = Vector3::from(robot.nominal_foot(leg));
            pep.x -= robot.gait.stride / 2.0;
            assert_eq!(reach_along(&kinematics, &pep, &-Vector3::x(), shift, robot.gait.lift), shift, "{leg}");
            // Walking to the left, a left foot's PEP is inboard and the body is in the way.
            let mut inboard = Vector3::from(robot.nominal_foot(leg));
            inboard.y -= robot.gait.stride / 2.0 * leg.side().sign();
            let room = reach_along(&kinematics, &inboard, &(-Vector3::y() * leg.side().sign()), shift, robot.gait.lift);
            assert!(room < shift, "{leg}: {room}");
        }
        assert!(stride_fits_along(&robot, LegId::L1, &Vector3::x(), 0.1, 0.1).is_ok());
        let error = stride_fits_along(&robot, LegId::L1, &-Vector3::y(), 0.2, 0.2).unwrap_err().to_string();
        assert!(error.contains("leg L1 would need 0.400 m"), "{error}");
    }

    #[test]
    fn an_oversized_stride_is_rejected_with_the_largest_possible() {
        let mut robot = RobotDescription::default_robot();
        robot.gait.max_stride = 0.9;
        let error = check_stride_fits(&robot).unwrap_err().to_string();
        assert!(error.contains("gait.max_stride = 0.9"), "{error}");
        assert!(error.contains("largest stride"), "{error}");
    }

    #[test]
    fn section_is_an_annulus_like_region() {
        let robot = RobotDescription::default_robot();
        let kinematics = LegKinematics::new(&robot, LegId::L2);
        let section = SagittalSection::sample(&kinematics, robot.nominal_foot(LegId::L2)[1], 0.01);
        let fraction = section.reachable_fraction();
        assert!(fraction > 0.1 && fraction < 0.9, "{fraction}");
        // The nominal foot position is reachable, a point beyond full reach is not.
        let nominal = robot.nominal_foot(LegId::L2);
        assert!(kinematics.reachable(&Vector3::from(nominal)));
        assert!(!kinematics.reachable(&Vector3::new(0.0, nominal[1], -0.5)));
    }
}

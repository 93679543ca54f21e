//! The body's posture over the ground its feet stand on: height and attitude from the
//! stance feet alone.
//!
//! The body agent fits a plane `z = c + sx x + sy y` (body frame) through the feet of the
//! legs in stance with contact (least squares; exact for a tripod) and commands the rigid
//! motion that brings the body to `height` above that plane and parallel to it: the body
//! *follows the slope* rather than staying level. We chose this because with the body
//! parallel to the ground the body command's walking velocity is along the ground (up a
//! slope the body walks up it), each leg's stride rectangle stays where it was planned, and
//! a swing aims at the same body-frame height on any slope; a level body would need every
//! leg's stride to climb and its workspace to shift uphill.
//!
//! Every stance foot moves by the same rigid motion, so the correction never pushes feet
//! against each other; each foot keeps its own height over the plane (a foot on a bump
//! stays on it). It replaces a per-foot pull towards the commanded height, which on uneven
//! ground would press the high feet down and lift the low ones.
//!
//! A fixed ground point p moves in the body frame at `-(v + w x p)`; its height changes at
//! `-(vz + wx y - wy x)`. So the plane's coefficients change at `c' = -vz`, `sx' = wy` and
//! `sy' = -wx`, and to close each error with the time constant `tau`: `vz = (c + height) /
//! tau`, `wy = -sx / tau`, `wx = sy / tau`, all scaled down together so that no nominal foot
//! moves vertically faster than the limit.

use schemas::{LegPhase, LegState};

/// The ground under the stance feet, body frame: `z = c + sx x + sy y`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GroundPlane {
    pub c: f64,
    pub sx: f64,
    pub sy: f64,
}

/// The posture correction: the body's vertical velocity (m/s) and roll and pitch rates
/// (rad/s), body frame.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PostureTwist {
    pub vertical_velocity: f64,
    pub roll_rate: f64,
    pub pitch_rate: f64,
}

/// Least-squares plane through the feet of the legs in stance with contact; `None` with
/// fewer than three such feet or when they lie (nearly) on a line.
pub fn fit_ground_plane(states: &[Option<LegState>; 6]) -> Option<GroundPlane> {
    let feet: Vec<[f64; 3]> = states.iter().flatten().filter(|s| s.phase() == LegPhase::Stance && s.contact).map(|s| s.foot).collect();
    if feet.len() < 3 {
        return None;
    }
    // Normal equations of z = c + sx x + sy y about the feet's centroid (well conditioned).
    let n = feet.len() as f64;
    let mean = |i: usize| feet.iter().map(|f| f[i]).sum::<f64>() / n;
    let (mx, my, mz) = (mean(0), mean(1), mean(2));
    let (mut xx, mut xy, mut yy, mut xz, mut yz) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for f in &feet {
        let (x, y, z) = (f[0] - mx, f[1] - my, f[2] - mz);
        xx += x * x;
        xy += x * y;
        yy += y * y;
        xz += x * z;
        yz += y * z;
    }
    let determinant = xx * yy - xy * xy;
    // Feet on a line (|det| relative to the spread squared): the tilt across it is unknown.
    if determinant <= 1e-6 * (xx + yy).powi(2) {
        return None;
    }
    let sx = (xz * yy - yz * xy) / determinant;
    let sy = (yz * xx - xz * xy) / determinant;
    Some(GroundPlane { c: mz - sx * mx - sy * my, sx, sy })
}

/// The rigid motion that brings the body to `height` above `plane` and parallel to it with
/// time constant `tau` (s), no nominal foot (body frame) moving vertically faster than
/// `max_foot_speed` (m/s).
pub fn posture_twist(plane: &GroundPlane, height: f64, tau: f64, max_foot_speed: f64, nominal_feet: &[[f64; 3]; 6]) -> PostureTwist {
    let twist = PostureTwist { vertical_velocity: (plane.c + height) / tau, roll_rate: plane.sy / tau, pitch_rate: -plane.sx / tau };
    let fastest = nominal_feet.iter().map(|f| foot_vertical_speed(&twist, f).abs()).fold(0.0, f64::max);
    let scale = if fastest > max_foot_speed { max_foot_speed / fastest } else { 1.0 };
    PostureTwist {
        vertical_velocity: twist.vertical_velocity * scale,
        roll_rate: twist.roll_rate * scale,
        pitch_rate: twist.pitch_rate * scale,
    }
}

/// How fast a stance foot at `foot` moves vertically in the body frame under `twist`.
fn foot_vertical_speed(twist: &PostureTwist, foot: &[f64; 3]) -> f64 {
    -(twist.vertical_velocity + twist.roll_rate * foot[1] - twist.pitch_rate * foot[0])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn standing(feet: [[f64; 3]; 6]) -> [Option<LegState>; 6] {
        std::array::from_fn(|i| {
            Some(LegState { leg: i as u8, phase: LegPhase::Stance as u8, contact: true, foot: feet[i], ..LegState::default() })
        })
    }

    const NOMINAL: [[f64; 3]; 6] =
        [[0.24, 0.32, -0.14], [0.0, 0.32, -0.14], [-0.24, 0.32, -0.14], [0.24, -0.32, -0.14], [0.0, -0.32, -0.14], [-0.24, -0.32, -0.14]];

    #[test]
    fn the_plane_through_the_stance_feet_is_found_exactly() {
        let plane = |x: f64, y: f64| -0.15 + 0.1 * x - 0.05 * y;
        let feet = NOMINAL.map(|[x, y, _]| [x, y, plane(x, y)]);
        let fitted = fit_ground_plane(&standing(feet)).unwrap();
        assert!((fitted.c + 0.15).abs() < 1e-12 && (fitted.sx - 0.1).abs() < 1e-12 && (fitted.sy + 0.05).abs() < 1e-12, "{fitted:?}");
    }

    #[test]
    fn swinging_legs_and_feet_without_contact_are_no_ground() {
        let mut states = standing(NOMINAL);
        states[0].as_mut().unwrap().phase = LegPhase::Swing as u8;
        states[1].as_mut().unwrap().contact = false;
        states[5] = None;
        assert!(fit_ground_plane(&states).is_some(), "L3, R1 and R2 remain");
        states[3] = None;
        assert_eq!(fit_ground_plane(&states), None, "two feet are no plane");
    }

    #[test]
    fn feet_on_a_line_give_no_plane() {
        let mut states = standing(NOMINAL);
        for leg in 3..6 {
            states[leg] = None;
        }
        assert_eq!(fit_ground_plane(&states), None, "the three left feet lie on a line");
    }

    #[test]
    fn a_body_too_high_goes_down_and_a_body_pitched_against_the_ground_pitches_back() {
        // The ground 0.16 m below the origin, wanted 0.14: sink at 0.02 / 0.1 s.
        let twist = posture_twist(&GroundPlane { c: -0.16, sx: 0.0, sy: 0.0 }, 0.14, 0.1, 1.0, &NOMINAL);
        assert!((twist.vertical_velocity + 0.2).abs() < 1e-12 && twist.pitch_rate == 0.0, "{twist:?}");
        // The ground rises ahead (in the body frame): the stance feet in front move down
        // relative to the body and those behind up, so the nose rises parallel to the ground.
        let twist = posture_twist(&GroundPlane { c: -0.14, sx: 0.1, sy: 0.0 }, 0.14, 0.1, 1.0, &NOMINAL);
        assert!(foot_vertical_speed(&twist, &NOMINAL[0]) < 0.0 && foot_vertical_speed(&twist, &NOMINAL[2]) > 0.0, "{twist:?}");
    }

    #[test]
    fn the_correction_is_limited_at_its_fastest_foot_and_keeps_its_shape() {
        let plane = GroundPlane { c: -0.10, sx: 0.2, sy: -0.1 };
        let free = posture_twist(&plane, 0.14, 0.1, 10.0, &NOMINAL);
        let limited = posture_twist(&plane, 0.14, 0.1, 0.02, &NOMINAL);
        let fastest = NOMINAL.iter().map(|f| foot_vertical_speed(&limited, f).abs()).fold(0.0, f64::max);
        assert!((fastest - 0.02).abs() < 1e-12, "{fastest}");
        let ratio = limited.vertical_velocity / free.vertical_velocity;
        assert!((limited.pitch_rate / free.pitch_rate - ratio).abs() < 1e-12 && (limited.roll_rate / free.roll_rate - ratio).abs() < 1e-12);
    }
}

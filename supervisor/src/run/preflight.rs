//! Which commanded speeds a gait can walk, checked before anything runs.
//!
//! The free gait swings every leg for t_swing and lengthens its stride up to S_max to keep
//! at least three legs in stance (`leg_agent::gaits::free_gait_stride`): in theory it could
//! walk S_max / t_swing (duty factor exactly 1/2); it accepts up to `gait.max_speed`, the
//! fastest it is measured to walk statically stable from random starts. A periodic gait walks with stroke
//! v t_stance, which must fit in S_max. The speed that counts is that of the fastest stance
//! foot: walking sideways or backwards as fast as forwards, turning faster at the outer feet.

use body_agent::velocity::VelocityProfile;
use leg_agent::GaitMode;
use leg_agent::gaits::{free_gait_max_speed, free_gait_stride};
use leg_agent::workspace::stride_fits_along;
use nalgebra::Vector3;
use schemas::{BodyCommand, LegId, RobotDescription};

/// A command the robot cannot walk: refused before anything starts (bad input).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PreflightError {
    #[error(
        "velocity {velocity} (VX m/s, VY m/s, WZ rad/s) is too fast: the foot of {leg} would move at {speed:.4} m/s; \
         allowed are foot speeds up to {allowed:.4} m/s ({why})"
    )]
    TooFast { velocity: String, leg: LegId, speed: f64, allowed: f64, why: String },
    #[error("velocity {velocity} (VX m/s, VY m/s, WZ rad/s) does not fit the workspace: {why}")]
    OutsideWorkspace { velocity: String, why: String },
}

/// Which bound a free-gait speed is held to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FreeGaitBound {
    /// `gait.max_speed`: what a run accepts.
    Measured,
    /// S_max / t_swing: what a sweep may probe (it is how `gait.max_speed` is measured).
    Theoretical,
}

/// Every velocity of `profile` must be walkable by `mode`: each stance foot (at its nominal
/// position) moves relative to the body at v + w x r, and the fastest foot is held to the
/// gait's limit. The error names the velocity, the foot, the limit and why.
pub fn check_speeds(
    mode: GaitMode,
    profile: &VelocityProfile,
    robot: &RobotDescription,
    bound: FreeGaitBound,
) -> Result<(), PreflightError> {
    let gait = &robot.gait;
    let (fastest, why) = match mode {
        GaitMode::Free if bound == FreeGaitBound::Theoretical => (
            free_gait_max_speed(gait.max_stride, gait.t_swing),
            "gait.max_stride / gait.t_swing: above it fewer than three legs can be in stance".to_string(),
        ),
        GaitMode::Free => (
            gait.max_speed.min(free_gait_max_speed(gait.max_stride, gait.t_swing)),
            format!(
                "gait.max_speed: the fastest the free gait walks statically stable from random starts; \
                 gait.max_stride / gait.t_swing = {} m/s is its bound in theory",
                free_gait_max_speed(gait.max_stride, gait.t_swing)
            ),
        ),
        GaitMode::Periodic(periodic) => {
            let t_stance = periodic.stance_time(gait.t_swing);
            (
                gait.max_stride / t_stance,
                format!("the {periodic} gait's stroke v x {t_stance:.3} s must fit in gait.max_stride = {} m", gait.max_stride),
            )
        }
    };
    for velocity in profile.velocities() {
        let (leg, speed) = velocity.fastest_foot(robot);
        if speed > fastest + 1e-12 {
            return Err(PreflightError::TooFast { velocity: velocity.to_string(), leg, speed, allowed: fastest, why });
        }
    }
    Ok(())
}

/// Every velocity of `profile` must fit every leg's workspace: the stride the gait walks along
/// the foot's own axis (its stance velocity at the nominal foot), and behind the PEP the room
/// rule 1 needs to hold the leg back through one neighbour's swing (free gait). Walking
/// forwards the planned rectangle (checked with the robot) covers this; sideways the body is
/// in the way. The error names the velocity, the leg and how far it reaches.
pub fn check_workspace(mode: GaitMode, profile: &VelocityProfile, robot: &RobotDescription) -> Result<(), PreflightError> {
    let gait = &robot.gait;
    for velocity in profile.velocities() {
        for leg in LegId::ALL {
            let stance = Vector3::from(BodyCommand::from(velocity).stance_velocity_at(robot.nominal_foot(leg)));
            let speed = stance.norm();
            if speed < 1e-9 {
                continue;
            }
            let (stride, room) = match mode {
                GaitMode::Free => (free_gait_stride(gait.stride, gait.max_stride, speed, gait.t_swing), speed * gait.t_swing),
                GaitMode::Periodic(periodic) => (speed * periodic.stance_time(gait.t_swing), 0.0),
            };
            stride_fits_along(robot, leg, &(-stance / speed), stride, room)
                .map_err(|why| PreflightError::OutsideWorkspace { velocity: velocity.to_string(), why: why.to_string() })?;
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use body_agent::velocity::BodyVelocity;
    use leg_agent::gaits::PeriodicGait;

    fn check(mode: GaitMode, velocity: BodyVelocity, bound: FreeGaitBound) -> Result<(), PreflightError> {
        check_speeds(mode, &VelocityProfile::Constant(velocity), &RobotDescription::default_robot(), bound)
    }

    #[test]
    fn the_free_gait_walks_up_to_its_measured_limit() {
        assert!(check(GaitMode::Free, BodyVelocity::forward(0.15), FreeGaitBound::Measured).is_ok());
        let error = check(GaitMode::Free, BodyVelocity::forward(0.2), FreeGaitBound::Measured).unwrap_err().to_string();
        assert!(error.contains("0.2,0.0,0.0") && error.contains("up to 0.1500 m/s") && error.contains("gait.max_speed"), "{error}");
    }

    #[test]
    fn a_sweep_may_probe_up_to_the_theoretical_bound() {
        assert!(check(GaitMode::Free, BodyVelocity::forward(0.2), FreeGaitBound::Theoretical).is_ok());
        assert!(check(GaitMode::Free, BodyVelocity::forward(0.21), FreeGaitBound::Theoretical).is_err());
    }

    #[test]
    fn backwards_and_sideways_are_held_to_the_same_foot_speed() {
        assert!(check(GaitMode::Free, BodyVelocity::forward(-0.15), FreeGaitBound::Measured).is_ok());
        assert!(check(GaitMode::Free, BodyVelocity::forward(-0.16), FreeGaitBound::Measured).is_err());
        assert!(check(GaitMode::Free, BodyVelocity { forward: 0.0, lateral: 0.1, yaw_rate: 0.0 }, FreeGaitBound::Measured).is_ok());
    }

    #[test]
    fn turning_is_limited_by_the_outer_feet() {
        // The nominal feet stand 0.4 m from the body centre: 0.25 rad/s moves them at 0.1 m/s.
        assert!(check(GaitMode::Free, BodyVelocity { forward: 0.0, lateral: 0.0, yaw_rate: 0.25 }, FreeGaitBound::Measured).is_ok());
        let error = check(GaitMode::Free, BodyVelocity { forward: 0.1, lateral: 0.0, yaw_rate: 0.3 }, FreeGaitBound::Measured)
            .unwrap_err()
            .to_string();
        assert!(error.contains("the foot of R"), "{error}");
    }

    #[test]
    fn sideways_commands_must_leave_rule_1_its_room_inside_the_workspace() {
        let robot = RobotDescription::default_robot();
        let sideways = |v: f64| VelocityProfile::Constant(BodyVelocity { forward: 0.0, lateral: v, yaw_rate: 0.0 });
        assert!(check_workspace(GaitMode::Free, &VelocityProfile::forward(0.15), &robot).is_ok());
        assert!(check_workspace(GaitMode::Free, &sideways(0.05), &robot).is_ok());
        let error = check_workspace(GaitMode::Free, &sideways(0.15), &robot).unwrap_err().to_string();
        assert!(error.contains("does not fit the workspace") && error.contains("reaches"), "{error}");
    }

    #[test]
    fn a_periodic_gait_is_bounded_by_its_stroke() {
        // Tetrapod: t_stance = 2 t_swing = 2 s, so 0.2 m / 2 s = 0.1 m/s.
        let tetrapod = GaitMode::Periodic(PeriodicGait::Tetrapod);
        assert!(check(tetrapod, BodyVelocity::forward(0.1), FreeGaitBound::Measured).is_ok());
        assert!(check(tetrapod, BodyVelocity::forward(0.11), FreeGaitBound::Measured).is_err());
    }
}

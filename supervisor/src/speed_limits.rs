//! Which commanded speeds a gait can walk, checked before anything runs.
//!
//! The free gait swings every leg for t_swing and lengthens its stride up to S_max to keep
//! at least three legs in stance (`leg_agent::gaits::free_gait_stride`): in theory it could
//! walk S_max / t_swing (duty factor exactly 1/2); it accepts up to `gait.max_speed`, the
//! fastest it is measured to walk statically stable from random starts. A periodic gait walks with stroke
//! v t_stance, which must fit in S_max. Walking backwards or sideways does not exist yet:
//! negative speeds are refused.

use body_agent::command::SpeedProfile;
use leg_agent::GaitMode;
use leg_agent::gaits::free_gait_max_speed;
use schemas::RobotDescription;

/// Which bound a free-gait speed is held to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FreeGaitBound {
    /// `gait.max_speed`: what a run accepts.
    Measured,
    /// S_max / t_swing: what a sweep may probe (it is how `gait.max_speed` is measured).
    Theoretical,
}

/// Every speed of `profile` must be walkable by `mode`; the error names the speed, the
/// limit and why.
pub fn check_speeds(mode: GaitMode, profile: &SpeedProfile, robot: &RobotDescription, bound: FreeGaitBound) -> Result<(), String> {
    let speeds = match profile {
        SpeedProfile::Constant(v) => vec![*v],
        SpeedProfile::Schedule(steps) => steps.iter().map(|s| s.1).collect(),
    };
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
    for &v in &speeds {
        if v < 0.0 {
            return Err(format!("speed {v} m/s: walking backwards is not supported yet; allowed speeds are within [0, {fastest:.4}] m/s"));
        }
        if v > fastest + 1e-12 {
            return Err(format!("speed {v} m/s is too fast: allowed speeds are within [0, {fastest:.4}] m/s ({why})"));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use leg_agent::gaits::PeriodicGait;

    #[test]
    fn the_free_gait_walks_up_to_its_measured_limit() {
        let robot = RobotDescription::default_robot();
        assert!(check_speeds(GaitMode::Free, &SpeedProfile::Constant(0.15), &robot, FreeGaitBound::Measured).is_ok());
        let error = check_speeds(GaitMode::Free, &SpeedProfile::Constant(0.2), &robot, FreeGaitBound::Measured).unwrap_err();
        assert!(error.contains("0.2 m/s") && error.contains("[0, 0.1500]") && error.contains("gait.max_speed"), "{error}");
    }

    #[test]
    fn a_sweep_may_probe_up_to_the_theoretical_bound() {
        let robot = RobotDescription::default_robot();
        assert!(check_speeds(GaitMode::Free, &SpeedProfile::Constant(0.2), &robot, FreeGaitBound::Theoretical).is_ok());
        assert!(check_speeds(GaitMode::Free, &SpeedProfile::Constant(0.21), &robot, FreeGaitBound::Theoretical).is_err());
    }

    #[test]
    fn negative_speeds_are_refused_until_walking_backwards_exists() {
        let robot = RobotDescription::default_robot();
        let error = check_speeds(GaitMode::Free, &SpeedProfile::Constant(-0.1), &robot, FreeGaitBound::Measured).unwrap_err();
        assert!(error.contains("backwards"), "{error}");
    }

    #[test]
    fn a_periodic_gait_is_bounded_by_its_stroke() {
        let robot = RobotDescription::default_robot();
        // Tetrapod: t_stance = 2 t_swing = 2 s, so 0.2 m / 2 s = 0.1 m/s.
        assert!(
            check_speeds(GaitMode::Periodic(PeriodicGait::Tetrapod), &SpeedProfile::Constant(0.1), &robot, FreeGaitBound::Measured).is_ok()
        );
        assert!(
            check_speeds(GaitMode::Periodic(PeriodicGait::Tetrapod), &SpeedProfile::Constant(0.11), &robot, FreeGaitBound::Measured)
                .is_err()
        );
    }
}

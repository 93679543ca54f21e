//! Which commanded speeds a gait can walk, checked before anything runs.
//!
//! The free gait swings every leg for t_swing and lengthens its stride up to S_max to keep
//! at least three legs in stance (`leg_agent::gaits::free_gait_stride`): its fastest speed
//! is S_max / t_swing (duty factor 1/2, the tripod). A periodic gait walks with stroke
//! v t_stance, which must fit in S_max. Walking backwards or sideways does not exist yet:
//! negative speeds are refused.

use body_agent::command::SpeedProfile;
use leg_agent::GaitMode;
use leg_agent::gaits::free_gait_max_speed;
use schemas::RobotDescription;

/// Every speed of `profile` must be walkable by `mode`; the error names the speed, the
/// limit and why.
pub fn check_speeds(mode: GaitMode, profile: &SpeedProfile, robot: &RobotDescription) -> Result<(), String> {
    let speeds = match profile {
        SpeedProfile::Constant(v) => vec![*v],
        SpeedProfile::Schedule(steps) => steps.iter().map(|s| s.1).collect(),
    };
    let gait = &robot.gait;
    let (fastest, why) = match mode {
        GaitMode::Free => (
            free_gait_max_speed(gait.max_stride, gait.t_swing),
            format!(
                "the free gait keeps three legs in stance up to gait.max_stride / gait.t_swing = {} / {} m/s",
                gait.max_stride, gait.t_swing
            ),
        ),
        GaitMode::Periodic(periodic) => {
            let t_stance = periodic.stance_time(gait.t_swing);
            (gait.max_stride / t_stance, format!("the {periodic} gait's stroke v x {t_stance:.3} s must fit in gait.max_stride = {} m", gait.max_stride))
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
    fn the_free_gait_walks_up_to_the_longest_stride_per_swing() {
        let robot = RobotDescription::default_robot();
        assert!(check_speeds(GaitMode::Free, &SpeedProfile::Constant(0.2), &robot).is_ok());
        let error = check_speeds(GaitMode::Free, &SpeedProfile::Constant(0.5), &robot).unwrap_err();
        assert!(error.contains("0.5 m/s") && error.contains("[0, 0.2000]") && error.contains("gait.max_stride"), "{error}");
    }

    #[test]
    fn negative_speeds_are_refused_until_walking_backwards_exists() {
        let robot = RobotDescription::default_robot();
        let error = check_speeds(GaitMode::Free, &SpeedProfile::Constant(-0.1), &robot).unwrap_err();
        assert!(error.contains("backwards"), "{error}");
    }

    #[test]
    fn a_periodic_gait_is_bounded_by_its_stroke() {
        let robot = RobotDescription::default_robot();
        // Tetrapod: t_stance = 2 t_swing = 2 s, so 0.2 m / 2 s = 0.1 m/s.
        assert!(check_speeds(GaitMode::Periodic(PeriodicGait::Tetrapod), &SpeedProfile::Constant(0.1), &robot).is_ok());
        assert!(check_speeds(GaitMode::Periodic(PeriodicGait::Tetrapod), &SpeedProfile::Constant(0.11), &robot).is_err());
    }
}

//! The body command: the walking velocity from a profile, slowed by the stability governor,
//! and the posture correction over the ground the stance feet stand on ([`crate::posture`]).
//!
//! The body agent sees every leg's published state (feet in the body frame, contact) and
//! computes the static stability margin from it; when the margin gets thin it slows the
//! body so that the legs' stepping catches up, instead of letting the centre of mass leave
//! the support polygon. This matters in transients only: from random leg phases, with the
//! feet clustered at the rear, no order of 1 s swings keeps the support at full speed.

use schemas::{BodyCommand, BodyControlSpec, LegPhase, LegState, RobotDescription, Stamp};

use crate::posture::{fit_ground_plane, posture_twist};
use crate::stability::stability_margin;
use crate::velocity::VelocityProfile;

/// The static stability margin the legs' published states imply: the body origin (centre of
/// mass) against the feet of the legs in stance with contact, in the body frame. Legs without
/// a state are not standing.
pub fn support_margin(states: &[Option<LegState>; 6]) -> f64 {
    let feet: Vec<[f64; 2]> =
        states.iter().flatten().filter(|s| s.phase() == LegPhase::Stance && s.contact).map(|s| [s.foot[0], s.foot[1]]).collect();
    stability_margin([0.0, 0.0], &feet)
}

/// The least room (m) any leg has left to its published PEP while it asks to lift off but
/// an adjacent leg swings: such a leg's PEP is its rear limit (rule 1), where it would have to
/// step into its swinging neighbour. `None` if no leg is held back.
pub fn held_back_room(states: &[Option<LegState>; 6]) -> Option<f64> {
    let swinging = |leg: schemas::LegId| states[leg.index()].is_some_and(|s| s.phase().is_swing());
    states
        .iter()
        .flatten()
        .filter(|s| s.phase() == LegPhase::Stance && s.swing_request)
        .filter(|s| s.leg_id().is_some_and(|leg| leg.neighbours().into_iter().any(swinging)))
        .map(|s| (s.foot[0] - s.pep[0]).hypot(s.foot[1] - s.pep[1]))
        .min_by(f64::total_cmp)
}

/// Speed factor 0..1 for the support's stability margin and the least held-back room (m).
pub fn governor_scale(margin: f64, room: Option<f64>, spec: &BodyControlSpec) -> f64 {
    let for_margin = (margin - spec.stop_margin) / (spec.full_speed_margin - spec.stop_margin);
    let for_room = room.map_or(1.0, |room| room / spec.full_speed_room);
    for_margin.min(for_room).clamp(0.0, 1.0)
}

/// The body agent's core: the command of each tick from the profile and the legs' states.
#[derive(Debug, Clone)]
pub struct BodyController {
    pub profile: VelocityProfile,
    pub spec: BodyControlSpec,
    /// Commanded body height (m).
    pub height: f64,
    /// Control period (s).
    pub dt: f64,
    /// The governor's speed factor of the last command (0..1).
    scale: f64,
    /// Where the feet stand nominally (body frame): the acceleration limit and the posture
    /// correction's speed limit hold for the fastest of them.
    nominal_feet: [[f64; 3]; 6],
    /// The posture correction moves no stance foot vertically faster than this (m/s).
    max_posture_foot_speed: f64,
}

impl BodyController {
    /// The body agent of `robot` walking `profile`. The governor serves the free gait only:
    /// a periodic gait is the paper's fixed-timing baseline, whose stroke follows from the
    /// speed, so slowing its body would change the gait.
    pub fn new(robot: &RobotDescription, profile: VelocityProfile, dt: f64, free_gait: bool) -> BodyController {
        let mut spec = robot.body_control.clone();
        spec.governor &= free_gait;
        let nominal_feet = std::array::from_fn(|i| robot.nominal_foot(schemas::LegId::ALL[i]));
        BodyController {
            profile,
            spec,
            height: robot.gait.standing_height,
            dt,
            scale: 1.0,
            nominal_feet,
            max_posture_foot_speed: robot.gait.stance_height_rate,
        }
    }

    /// A new incarnation of this body agent: the same configuration, no memory of the
    /// commands before (as a restarted process has none).
    pub fn fresh(&self) -> BodyController {
        BodyController { scale: 1.0, ..self.clone() }
    }

    /// The command for `tick`, from the legs' states of the previous tick.
    pub fn command(&mut self, tick: u64, states: &[Option<LegState>; 6]) -> BodyCommand {
        let velocity = self.profile.at(tick as f64 * self.dt);
        // Tick 0 has no states yet: nothing to judge. Later, a leg without a state of the
        // previous tick is down (dead or restarting) and gives no support: the margin of the
        // other feet decides, so the body slows or pauses while the robot stands on five.
        let wanted =
            if tick > 0 && self.spec.governor { governor_scale(support_margin(states), held_back_room(states), &self.spec) } else { 1.0 };
        // Change speed no faster than the acceleration limit, at the fastest foot.
        let fastest = self.nominal_feet.iter().map(|&foot| velocity.foot_speed(foot)).fold(0.0, f64::max);
        let most_change = if fastest > 0.0 { self.spec.max_acceleration * self.dt / fastest } else { 1.0 };
        self.scale = wanted.clamp(self.scale - most_change, self.scale + most_change);
        let posture = fit_ground_plane(states).map_or_else(Default::default, |plane| {
            posture_twist(&plane, self.height, self.spec.posture_time_constant, self.max_posture_foot_speed, &self.nominal_feet)
        });
        BodyCommand {
            stamp: Stamp { tick, publish_ns: 0 },
            height: self.height,
            vertical_velocity: posture.vertical_velocity,
            roll_rate: posture.roll_rate,
            pitch_rate: posture.pitch_rate,
            governor_scale: self.scale,
            ..BodyCommand::from(velocity.scaled(self.scale))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn governor_slows_linearly_between_the_margins() {
        let spec = BodyControlSpec::default();
        assert_eq!(governor_scale(0.2, None, &spec), 1.0);
        assert!((governor_scale(0.03, None, &spec) - 0.5).abs() < 1e-12);
        assert_eq!(governor_scale(0.0, None, &spec), 0.0);
        assert_eq!(governor_scale(f64::NEG_INFINITY, None, &spec), 0.0);
        assert!((governor_scale(0.2, Some(0.01), &spec) - 0.2).abs() < 1e-12);
        assert_eq!(governor_scale(0.2, Some(0.0), &spec), 0.0);
    }

    #[test]
    fn the_governor_changes_the_speed_no_faster_than_its_acceleration_limit() {
        let robot = RobotDescription::default_robot();
        let mut body = BodyController::new(&robot, VelocityProfile::forward(0.1), 0.005, true);
        let no_support = [None; 6];
        // 1 m/s^2 at 0.1 m/s and 5 ms ticks: 0.005 m/s less per tick.
        let speeds: Vec<f64> = (1..=3).map(|tick| body.command(tick, &no_support).forward_velocity).collect();
        for (got, want) in speeds.iter().zip([0.095, 0.09, 0.085]) {
            assert!((got - want).abs() < 1e-12, "{speeds:?}");
        }
        // Back to full support: the speed comes back at the same rate.
        let mut standing = [None; 6];
        for leg in schemas::LegId::ALL {
            let [x, y, _] = robot.nominal_foot(leg);
            standing[leg.index()] =
                Some(LegState { leg: leg as u8, phase: LegPhase::Stance as u8, contact: true, foot: [x, y, -0.14], ..LegState::default() });
        }
        assert!((body.command(4, &standing).forward_velocity - 0.09).abs() < 1e-12);
        // A new incarnation starts from full speed, as a restarted process does.
        assert!((body.fresh().command(5, &no_support).forward_velocity - 0.095).abs() < 1e-12);
    }

    #[test]
    fn held_back_legs_are_those_asking_next_to_a_swing() {
        let mut states = [None; 6];
        let waiting = LegState {
            leg: schemas::LegId::L2 as u8,
            phase: LegPhase::Stance as u8,
            swing_request: true,
            foot: [-0.27, 0.32, -0.14],
            pep: [-0.30, 0.32, -0.14],
            ..LegState::default()
        };
        states[schemas::LegId::L2.index()] = Some(waiting);
        assert_eq!(held_back_room(&states), None, "nobody swings next to it");
        states[schemas::LegId::R2.index()] =
            Some(LegState { leg: schemas::LegId::R2 as u8, phase: LegPhase::Swing as u8, ..LegState::default() });
        assert!((held_back_room(&states).unwrap() - 0.03).abs() < 1e-12);
    }

    #[test]
    fn margin_counts_only_standing_feet() {
        let foot = |x: f64, y: f64, phase: LegPhase| {
            Some(LegState { foot: [x, y, -0.14], phase: phase as u8, contact: true, ..LegState::default() })
        };
        let states = [
            foot(0.24, 0.32, LegPhase::Stance),
            foot(0.0, 0.32, LegPhase::Swing),
            foot(-0.24, 0.32, LegPhase::Stance),
            foot(0.24, -0.32, LegPhase::Swing),
            foot(0.0, -0.32, LegPhase::Stance),
            foot(-0.24, -0.32, LegPhase::Swing),
        ];
        let margin = support_margin(&states);
        assert!(margin > 0.0 && margin < 0.16, "{margin}");
    }
}

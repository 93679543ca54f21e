//! One leg's local controller: a state machine stepped once per control tick.
//!
//! Inputs: the leg's own sensors, the states its observed legs published on the previous
//! tick, and the body command. Outputs: joint targets (through inverse kinematics) and the
//! leg's own state. No IO and no clock: time is `tick * dt`.
//!
//! Phases: `Stance` -> (lift-off at PEP) `LiftOff` (buffer B1) -> `Swing` -> `TouchDown`
//! (buffer B2) -> `Stance` at AEP. Touch-down is sensed: contact during the descending half
//! of the swing ends it early; no contact at AEP continues as `Search`, lowering the foot at
//! `search_speed` by at most `search_depth` below the expected ground.
//!
//! In free mode the lift-off decision follows the local rules (see [`crate::rules`]); in
//! periodic mode it follows a fixed gait's phase table. Both share the trajectory and the
//! IK path. A controller can start from nothing but what it senses (joint angles, contact),
//! which is how a restarted incarnation rejoins a walk.
//!
//! Modules: `api` (configuration, inputs, outputs), `lift_off` (when a stance ends: the
//! local rules in free mode, the phase table in periodic mode), `recoordination` (rule 11:
//! when a step becomes a first step again), `swing` (stance, swing, touch-down and search),
//! `outputs` (the joint command through IK, the published state); this file is the
//! controller's state and its tick.

mod api;
mod lift_off;
mod outputs;
mod recoordination;
mod swing;

use nalgebra::Vector3;
use schemas::{BodyCommand, LegId, LegPhase, LegSensors, LegState};

pub use self::api::{ControllerConfig, GaitMode, LegInputs, LegOutputs};
use self::lift_off::{LiftOff, Rule1Room};
use self::recoordination::Recoordination;
use crate::gaits::free_gait_stride;
use crate::kinematics::{JointAngles, LegKinematics};
use crate::rules::{self, Observations, Rule};
use crate::trajectory::{SwingTrajectory, ground_stance_velocity, stance_velocity};

/// Below this stance speed (m/s) a leg has no stride direction and does not step.
const STANDING_SPEED: f64 = 1e-6;

/// Below this governor scale the command says too little of the walk to recover its speed.
const MIN_GOVERNOR_SCALE: f64 = 1e-3;

/// The controller of one leg.
#[derive(Debug, Clone)]
pub struct LegController {
    leg: LegId,
    kinematics: LegKinematics,
    config: ControllerConfig,
    incarnation: u32,
    /// Foot the nominal stride is centred on (body frame).
    nominal_foot: Vector3<f64>,
    /// Where the robot's feet stand (the same for every leg): which way each side travels.
    footprint: rules::wave::Footprint,
    /// The free gait's stride at the walk's speed (m; see `gaits::free_gait_stride`).
    stride: f64,
    /// The walk's stance speed at the nominal foot (m/s): the commanded one before the body
    /// agent's governor slowed it (`BodyCommand::governor_scale`), kept while the governor
    /// holds the body still. The stride and rule 13 follow the walk, not the governor.
    walk_speed: f64,
    /// The same at the foot whose stride is the walk's: the fastest nominal foot (rule 16),
    /// or mine with the rule off.
    stride_owner_speed: f64,
    phase: LegPhase,
    /// Commanded foot position and velocity (body frame).
    foot: Vector3<f64>,
    foot_velocity: Vector3<f64>,
    swing: Option<SwingTrajectory>,
    swing_time: f64,
    /// A new incarnation that started with its foot in the air is still lowering it to the
    /// expected ground (at the swing's descent speed, then it searches as usual).
    landing: bool,
    /// A new incarnation whose foot was in the air at its first tick, until it chose how to
    /// come down (rule 14, [`Self::land_or_finish_the_swing`]).
    newcomer_in_air: bool,
    /// Where the current stance began; `None` if this incarnation has not touched down
    /// yet (it started standing): then there is no minimum stroke to complete.
    touch_down_foot: Option<Vector3<f64>>,
    /// The next lift-off is a first step: this incarnation has not touched down after a swing
    /// yet, or a disturbance made it one again (rule 11). Rules 8-10 apply, or 13 at a wave's
    /// speed.
    first_step: bool,
    recoordination: Recoordination,
    /// Rule 13: swing slots per cycle of the steady gait at the walk's speed (a wave from
    /// `rules::wave::WAVE_SLOTS` on, two halves below).
    swing_slots: f64,
    /// Rule 13: my wave predecessor touched down since my last lift-off: in a first step, my
    /// turn to lift off (the hindmost pair's turn is always; see `wave_turn`).
    wave_predecessor_landed: bool,
    /// Sum of rule 2 and 3 promotions in this stance (m).
    forward_shift: f64,
    /// Rule 15: the ground this stance lost to the governor's slowing.
    slowdown: rules::disturbance::SlowdownLoss,
    /// Periodic mode: the cycle in which this leg last lifted off.
    last_lift_off_cycle: Option<i64>,
    joint_reference: JointAngles,
    observed_before: [LegPhase; 6],
    /// The tick on which each observed leg began to be held back by a swing, if I saw it
    /// begin; and whether it was held on the tick before (`None`: no state).
    held_since: [Option<u64>; 6],
    held_before: [Option<bool>; 6],
    last_state: LegState,
    ik_failures: u64,
    forced_lift_offs: u64,
    /// This swing is a first step that lifted off while the other half of the legs stood:
    /// rule 10 may still take it back while it is in its lift-off buffer.
    may_yield: bool,
    yielded_first_swings: u64,
    rule1_room: Rule1Room,
}

impl LegController {
    /// A controller that starts from what it senses: the foot where the joint angles put it,
    /// in stance if the foot feels the ground, searching for it otherwise.
    pub fn new(
        leg: LegId,
        robot: &schemas::RobotDescription,
        config: ControllerConfig,
        incarnation: u32,
        sensors: &LegSensors,
    ) -> LegController {
        let kinematics = LegKinematics::new(robot, leg);
        let config_shift = config.rules.inhibition_shift;
        let foot = kinematics.forward(&sensors.joint_angle);
        LegController {
            leg,
            kinematics,
            stride: config.gait.stride,
            walk_speed: 0.0,
            stride_owner_speed: 0.0,
            config,
            incarnation,
            nominal_foot: Vector3::from(robot.nominal_foot(leg)),
            footprint: rules::wave::Footprint::of(robot),
            phase: if sensors.contact { LegPhase::Stance } else { LegPhase::Search },
            foot,
            foot_velocity: Vector3::zeros(),
            swing: None,
            swing_time: 0.0,
            landing: !sensors.contact,
            newcomer_in_air: !sensors.contact,
            touch_down_foot: None,
            first_step: true,
            recoordination: Recoordination::new(),
            swing_slots: 0.0,
            wave_predecessor_landed: false,
            forward_shift: 0.0,
            slowdown: rules::disturbance::SlowdownLoss::default(),
            last_lift_off_cycle: None,
            joint_reference: sensors.joint_angle,
            observed_before: [LegPhase::Unknown; 6],
            held_since: [None; 6],
            held_before: [None; 6],
            last_state: LegState::default(),
            ik_failures: 0,
            forced_lift_offs: 0,
            may_yield: false,
            yielded_first_swings: 0,
            rule1_room: Rule1Room { room: config_shift, computed_for: None },
        }
    }

    pub fn leg(&self) -> LegId {
        self.leg
    }

    pub fn phase(&self) -> LegPhase {
        self.phase
    }

    /// Ticks on which the commanded foot had no IK solution (the previous target was held).
    pub fn ik_failures(&self) -> u64 {
        self.ik_failures
    }

    /// Lift-offs forced by the rear limit while an adjacent leg was swinging.
    pub fn forced_lift_offs(&self) -> u64 {
        self.forced_lift_offs
    }

    /// First swings taken back by rule 10 (a clash with the other half's first swing).
    pub fn yielded_first_swings(&self) -> u64 {
        self.yielded_first_swings
    }

    /// Disturbances that made the next step a first step again (rule 11).
    pub fn recoordinations(&self) -> u64 {
        self.recoordination.count()
    }

    pub fn step(&mut self, input: &LegInputs<'_>) -> LegOutputs {
        let seen = self.observe(input.tick, input.observed, input.body, input.sensors.lost_legs);
        let body = input.body;
        let dt = self.config.dt;
        let axis = self.stride_axis(body);
        if body.governor_scale > MIN_GOVERNOR_SCALE {
            self.walk_speed = self.ground_stance_velocity(body).norm() / body.governor_scale;
            self.stride_owner_speed = if self.config.switches.is_on(Rule::StrideToSpeed) {
                self.footprint.fastest_ground_speed(body) / body.governor_scale
            } else {
                self.walk_speed
            };
        }
        self.stride = self.walk_stride();
        if let Some(axis) = axis {
            self.update_rule1_room(axis);
        }
        self.swing_slots = rules::wave::swing_slots(self.stride, self.walk_speed, self.config.gait.t_swing);
        let disturbed = self.notice_disturbances(&seen, body);
        let fault_seen = disturbed || self.an_observed_leg_is_missing(&seen);
        self.wave_predecessor_landed |= rules::wave::my_wave_predecessor_touched_down(self.leg, &seen);
        let ground_z = self.expected_ground_z(body);
        let mut swing_request = false;

        if self.phase == LegPhase::Stance {
            let scale = self.stride_scale();
            let promotion = rules::promotion::promotion(
                self.leg,
                &seen,
                self.config.switches,
                self.config.rules.lift_off_promotion * scale,
                self.config.rules.touch_down_promotion * scale,
            );
            self.forward_shift = (self.forward_shift + promotion).min(self.config.rules.max_forward_shift * scale);
            if self.config.switches.is_on(Rule::MakeUpSlowdown) {
                let slowdown = self.slowdown.after_tick(body.governor_scale, self.walk_speed, dt);
                // Rule 18: in a wave the others walk on through a leg's return, so they
                // make up the governor's halt around it too.
                self.slowdown = if fault_seen && !self.walks_on_in_a_wave() { slowdown.forgo() } else { slowdown };
            }
        }

        match self.phase {
            LegPhase::Stance | LegPhase::Unknown => {
                self.phase = LegPhase::Stance;
                self.stance_tick(body, dt, input.sensors.contact);
                let decision = match (self.config.mode, axis) {
                    (_, None) => LiftOff::Stay,
                    (GaitMode::Free, Some(axis)) => self.free_lift_off(&seen, axis, body),
                    (GaitMode::Periodic(gait), Some(_)) => self.periodic_lift_off(gait, input.tick),
                };
                match decision {
                    LiftOff::Stay => {}
                    LiftOff::Request => swing_request = true,
                    LiftOff::Now { duration } => {
                        self.may_yield = self.first_step() && !rules::halves::other_half_swinging(self.leg, &seen);
                        if self.out_of_turn(&seen) {
                            self.recoordination.stepped_out_of_turn();
                        }
                        self.start_swing(body, axis.unwrap_or(Vector3::x()), duration, ground_z)
                    }
                }
            }
            LegPhase::LiftOff | LegPhase::Swing | LegPhase::TouchDown if self.must_yield_first_swing(&seen) => self.put_foot_back(body),
            LegPhase::LiftOff | LegPhase::Swing | LegPhase::TouchDown => self.continue_swing(input.sensors, body, dt),
            LegPhase::Search => match axis.filter(|_| self.chooses_how_to_come_down()) {
                Some(axis) => self.land_or_finish_the_swing(input.sensors.contact, body, axis, ground_z, &seen),
                None => self.continue_search(input.sensors.contact, body, dt, ground_z),
            },
        }

        let command = self.joint_command(input.tick);
        let state = self.publish_state(input, &seen, axis, swing_request);
        self.observed_before = seen.latest.map(|s| s.map_or(LegPhase::Unknown, |s| s.phase()));
        self.last_state = state;
        LegOutputs { command, state }
    }

    /// Rule 15 makes nothing up in a stance that saw a fault: a rule-11 disturbance, or
    /// this (an observed leg publishing nothing: down, or not yet started).
    fn an_observed_leg_is_missing(&self, seen: &Observations) -> bool {
        self.leg.observed_legs().into_iter().any(|leg| seen.latest[leg.index()].is_none() && !seen.is_gap(leg))
    }

    /// Keep only what this leg may see: its observed legs' states (rule 19: with a gap to
    /// couple across, the legs across it too); and remember when each began to be held back
    /// by a swing.
    fn observe(&mut self, tick: u64, all: &[Option<LegState>; 6], body: &BodyCommand, lost: u8) -> Observations {
        let mut seen = Observations::none();
        seen.travel = rules::wave::travel(body, self.footprint, &self.config.gait);
        if self.config.switches.is_on(Rule::AcrossTheGap) {
            seen.gaps = rules::support::gaps_to_couple_across(lost);
        }
        let legs = if seen.gaps == 0 { self.leg.observed_legs() } else { self.leg.subscribed_legs() };
        for leg in legs {
            let i = leg.index();
            seen.latest[i] = all[i];
            seen.before[i] = self.observed_before[i];
            let held = seen.latest[i].map(|_| rules::halves::published_held_by_swing(leg, &seen));
            self.held_since[i] = match (self.held_before[i], held) {
                (Some(false), Some(true)) => Some(tick),
                (_, Some(true)) => self.held_since[i],
                _ => None,
            };
            self.held_before[i] = held;
            seen.held_for[i] = self.held_since[i].map(|since| tick.saturating_sub(since) as f64 * self.config.dt);
        }
        seen
    }

    /// My stride at the walk's speed: the free gait's (`gaits::free_gait_stride`) at the
    /// stride owner's speed, scaled by [`Self::stride_scale`].
    fn walk_stride(&self) -> f64 {
        let gait = &self.config.gait;
        free_gait_stride(gait.stride, gait.max_stride, self.stride_owner_speed, gait.t_swing) * self.stride_scale()
    }

    /// Rule 16: the share of the walk's distances along the stride that is mine (exactly 1
    /// with the rule off: I own my stride).
    pub(super) fn stride_scale(&self) -> f64 {
        rules::wave::stride_scale(self.walk_speed, self.stride_owner_speed)
    }

    /// Unit direction of the foot's swing (opposite to its stance motion, the posture
    /// correction's vertical part included) at the nominal foot position; `None` when the body
    /// stands still.
    fn stride_axis(&self, body: &BodyCommand) -> Option<Vector3<f64>> {
        unit_or_none(-stance_velocity(body, &self.nominal_foot))
    }

    /// The stride axis along the ground (horizontal): the walk's direction at my foot, which
    /// rule 11 compares. With the vertical part, the axis turns towards vertical while the
    /// governor slows the body to a standstill, which is no new walk.
    pub(super) fn walk_axis(&self, body: &BodyCommand) -> Option<Vector3<f64>> {
        unit_or_none(-self.ground_stance_velocity(body))
    }

    /// The nominal foot's stance velocity along the ground (horizontal).
    fn ground_stance_velocity(&self, body: &BodyCommand) -> Vector3<f64> {
        ground_stance_velocity(body, &self.nominal_foot)
    }

    /// Where a swing aims and a search starts from: the ground's z in the body frame if the
    /// body is at its commanded height and parallel to the ground (as the posture correction
    /// holds it), so the ground continues as the stance feet found it.
    /// A command without a height (none received yet) means the nominal standing height.
    fn expected_ground_z(&self, body: &BodyCommand) -> f64 {
        if body.height > 0.0 { -body.height } else { self.nominal_foot.z }
    }

    /// Position along the stride axis relative to the nominal foot (m; AEP is +stride/2).
    fn along(&self, point: &Vector3<f64>, axis: &Vector3<f64>) -> f64 {
        (point - self.nominal_foot).dot(axis)
    }

    /// The next lift-off is a first step: this incarnation has not touched down after a
    /// swing yet (its foot stands wherever the start or its previous incarnation left it), or
    /// rule 11 saw a disturbance since. Rules 8-10 apply (see [`crate::rules`]).
    fn first_step(&self) -> bool {
        self.first_step
    }
}

/// `v` as a unit vector; `None` when it is shorter than [`STANDING_SPEED`].
fn unit_or_none(v: Vector3<f64>) -> Option<Vector3<f64>> {
    let length = v.norm();
    (length > STANDING_SPEED).then(|| v / length)
}

#[cfg(test)]
mod tests {
    use schemas::{LegCommand, RobotDescription};

    use super::*;
    use crate::gaits::PeriodicGait;
    use crate::rules::{Rule, RuleSwitches};

    const L1: LegId = LegId::L1;

    /// A walk forwards at `speed` at the robot's standing height.
    fn walking(robot: &RobotDescription, speed: f64) -> BodyCommand {
        BodyCommand { forward_velocity: speed, height: robot.standing_body_height(), governor_scale: 1.0, ..BodyCommand::default() }
    }

    /// Sensors of a foot `along` (m) from the nominal foot along the stride, on the ground.
    fn foot_at(robot: &RobotDescription, leg: LegId, along: f64, contact: bool) -> LegSensors {
        let mut foot = Vector3::from(robot.nominal_foot(leg));
        foot.x += along;
        let angles = LegKinematics::new(robot, leg).inverse_nearest(&foot, &[0.0, -0.4, 1.8]).expect("a reachable foot");
        LegSensors { joint_angle: angles, contact, leg: leg as u8, ..LegSensors::default() }
    }

    fn controller(robot: &RobotDescription, mode: GaitMode, sensors: &LegSensors) -> LegController {
        LegController::new(L1, robot, ControllerConfig::new(robot, robot.physics.control_period, mode), 1, sensors)
    }

    fn step(c: &mut LegController, tick: u64, sensors: &LegSensors, body: &BodyCommand, observed: &[Option<LegState>; 6]) -> LegOutputs {
        c.step(&LegInputs { tick, sensors, body, observed })
    }

    /// L1's neighbours (R1, L2) standing in mid-stride, or one of them swinging.
    fn neighbours(robot: &RobotDescription, swinging: Option<LegId>) -> [Option<LegState>; 6] {
        std::array::from_fn(|i| {
            let leg = LegId::ALL[i];
            let phase = if Some(leg) == swinging { LegPhase::Swing } else { LegPhase::Stance };
            Some(LegState { phase: phase as u8, foot: robot.nominal_foot(leg), leg: leg as u8, incarnation: 1, ..LegState::default() })
        })
    }

    #[test]
    fn a_new_controller_stands_where_it_feels_the_ground_and_searches_where_it_does_not() {
        let robot = RobotDescription::default_robot();
        assert_eq!(controller(&robot, GaitMode::Free, &foot_at(&robot, L1, 0.0, true)).phase(), LegPhase::Stance);
        assert_eq!(controller(&robot, GaitMode::Free, &foot_at(&robot, L1, 0.0, false)).phase(), LegPhase::Search);
    }

    #[test]
    fn a_leg_of_a_standing_body_never_lifts_off() {
        let robot = RobotDescription::default_robot();
        let sensors = foot_at(&robot, L1, -0.2, true);
        let mut c = controller(&robot, GaitMode::Free, &sensors);
        for tick in 0..400 {
            let out = step(&mut c, tick, &sensors, &walking(&robot, 0.0), &neighbours(&robot, None));
            assert_eq!((out.state.phase(), out.state.swing_request), (LegPhase::Stance, false), "tick {tick}");
        }
    }

    #[test]
    fn past_its_pep_a_free_leg_requests_then_lifts_off_on_the_next_tick() {
        let robot = RobotDescription::default_robot();
        let sensors = foot_at(&robot, L1, -robot.gait.stride / 2.0 - 0.01, true);
        let mut c = controller(&robot, GaitMode::Free, &sensors);
        let body = walking(&robot, 0.1);
        let first = step(&mut c, 1, &sensors, &body, &neighbours(&robot, None));
        assert!(first.state.swing_request && first.state.phase() == LegPhase::Stance, "{:?}", first.state);
        let second = step(&mut c, 2, &sensors, &body, &neighbours(&robot, None));
        assert!(second.state.phase().is_swing(), "{:?}", second.state.phase());
    }

    #[test]
    fn a_swinging_neighbour_holds_a_leg_back_and_the_leg_says_so() {
        let robot = RobotDescription::default_robot();
        let sensors = foot_at(&robot, L1, -robot.gait.stride / 2.0 - 0.01, true);
        let mut c = controller(&robot, GaitMode::Free, &sensors);
        let body = walking(&robot, 0.1);
        for tick in 1..20 {
            let out = step(&mut c, tick, &sensors, &body, &neighbours(&robot, Some(LegId::L2)));
            assert_eq!(out.state.phase(), LegPhase::Stance, "tick {tick}: rule 1 holds L1 while L2 swings");
            assert!(out.state.held_by_swing);
            assert!(out.state.pep[0] < sensors_foot_x(&robot, &sensors), "the published PEP moved behind the foot");
        }
    }

    fn sensors_foot_x(robot: &RobotDescription, sensors: &LegSensors) -> f64 {
        LegKinematics::new(robot, L1).forward(&sensors.joint_angle).x
    }

    #[test]
    fn with_rule_1_off_a_swinging_neighbour_holds_nothing_back() {
        let robot = RobotDescription::default_robot();
        let sensors = foot_at(&robot, L1, -robot.gait.stride / 2.0 - 0.01, true);
        let mut config = ControllerConfig::new(&robot, robot.physics.control_period, GaitMode::Free);
        config.switches = RuleSwitches::ALL_ON.without(Rule::Inhibition);
        let mut c = LegController::new(L1, &robot, config, 1, &sensors);
        let out = step(&mut c, 1, &sensors, &walking(&robot, 0.1), &neighbours(&robot, Some(LegId::L2)));
        assert!(out.state.phase().is_swing() && !out.state.held_by_swing);
    }

    #[test]
    fn a_periodic_leg_lifts_off_when_its_phase_table_says() {
        let robot = RobotDescription::default_robot();
        let tripod = PeriodicGait::Tripod;
        let sensors = foot_at(&robot, L1, 0.0, true);
        let mut c = controller(&robot, GaitMode::Periodic(tripod), &sensors);
        let period = robot.physics.control_period;
        let lifted: Vec<u64> = (0..(2.0 * tripod.cycle_time(robot.gait.t_swing) / period) as u64)
            .filter(|&tick| step(&mut c, tick, &sensors, &walking(&robot, 0.1), &neighbours(&robot, None)).state.phase().is_swing())
            .collect();
        let swings: Vec<u64> = lifted.windows(2).filter(|w| w[1] != w[0] + 1).map(|w| w[1]).collect();
        assert!(!lifted.is_empty(), "L1 never swung in two tripod cycles");
        for start in swings {
            let cycles = start as f64 * period / tripod.cycle_time(robot.gait.t_swing) + tripod.phase_offset(L1);
            assert!(tripod.swings_at(cycles.fract()), "lift-off at tick {start} outside L1's swing window");
        }
    }

    #[test]
    fn a_descending_swing_that_feels_the_ground_touches_down() {
        let robot = RobotDescription::default_robot();
        let sensors = foot_at(&robot, L1, -robot.gait.stride / 2.0 - 0.01, true);
        let mut c = controller(&robot, GaitMode::Free, &sensors);
        let body = walking(&robot, 0.1);
        let none = neighbours(&robot, None);
        step(&mut c, 1, &sensors, &body, &none);
        step(&mut c, 2, &sensors, &body, &none);
        let in_air = LegSensors { contact: false, ..sensors };
        let half_swing = (robot.gait.t_swing / 2.0 / robot.physics.control_period) as u64 + 2;
        for tick in 3..3 + half_swing {
            assert!(step(&mut c, tick, &in_air, &body, &none).state.phase().is_swing());
        }
        assert_eq!(step(&mut c, 3 + half_swing, &sensors, &body, &none).state.phase(), LegPhase::Stance);
    }

    #[test]
    fn the_command_carries_the_tick_the_incarnation_and_reachable_joint_targets() {
        let robot = RobotDescription::default_robot();
        let sensors = foot_at(&robot, L1, 0.0, true);
        let mut c = controller(&robot, GaitMode::Free, &sensors);
        let LegOutputs { command, .. } = step(&mut c, 7, &sensors, &walking(&robot, 0.1), &neighbours(&robot, None));
        let LegCommand { stamp, incarnation, joint_target, .. } = command;
        assert_eq!((stamp.tick, incarnation, c.ik_failures()), (7, 1, 0));
        let foot = LegKinematics::new(&robot, L1).forward(&joint_target);
        assert!((foot - LegKinematics::new(&robot, L1).forward(&sensors.joint_angle)).norm() < 0.01, "the foot barely moved in one tick");
    }
}

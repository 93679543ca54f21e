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

use nalgebra::Vector3;
use schemas::config::{GaitSpec, RuleSpec};
use schemas::{BodyCommand, LegCommand, LegId, LegPhase, LegSensors, LegState, Stamp, Travel};

use crate::gaits::{PeriodicGait, free_gait_stride};
use crate::kinematics::{JointAngles, LegKinematics};
use crate::rules::{self, Observations, RuleSwitches};
use crate::trajectory::{SwingTrajectory, stance_step, stance_velocity};
use crate::workspace::reach_along;

/// How lift-off is decided.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum GaitMode {
    /// Free gait: the local rules decide.
    Free,
    /// A fixed periodic gait's phase table decides.
    Periodic(PeriodicGait),
}

impl std::str::FromStr for GaitMode {
    type Err = String;

    /// `free`, `tripod`, `tetrapod` or `pentapod`.
    fn from_str(text: &str) -> Result<Self, Self::Err> {
        match text {
            "free" => Ok(GaitMode::Free),
            other => other
                .parse::<PeriodicGait>()
                .map(GaitMode::Periodic)
                .map_err(|_| format!("unknown gait {other:?}: allowed are free, tripod, tetrapod, pentapod")),
        }
    }
}

impl std::fmt::Display for GaitMode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            GaitMode::Free => f.write_str("free"),
            GaitMode::Periodic(gait) => write!(f, "{gait}"),
        }
    }
}

/// Everything a controller is configured with.
#[derive(Debug, Clone, PartialEq)]
pub struct ControllerConfig {
    /// Control period (s).
    pub dt: f64,
    pub mode: GaitMode,
    pub switches: RuleSwitches,
    pub gait: GaitSpec,
    pub rules: RuleSpec,
}

impl ControllerConfig {
    pub fn new(robot: &schemas::RobotDescription, dt: f64, mode: GaitMode) -> ControllerConfig {
        ControllerConfig { dt, mode, switches: RuleSwitches::ALL_ON, gait: robot.gait.clone(), rules: robot.rules.clone() }
    }
}

/// One control tick's inputs.
#[derive(Debug, Clone, Copy)]
pub struct LegInputs<'a> {
    pub tick: u64,
    pub sensors: &'a LegSensors,
    pub body: &'a BodyCommand,
    /// The previous tick's state of each leg, by index; `None` where missing. Only the legs
    /// this leg observes ([`LegId::observed_legs`]) are read.
    pub observed: &'a [Option<LegState>; 6],
}

/// One control tick's outputs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegOutputs {
    pub command: LegCommand,
    pub state: LegState,
}

/// An inhibited leg becomes urgent when its room to the rear limit is less than this many
/// neighbour swings' worth of stance travel (a little more than one, for the handshake ticks).
const URGENCY_MARGIN: f64 = 1.2;

/// Below this stance speed (m/s) a leg has no stride direction and does not step.
const STANDING_SPEED: f64 = 1e-6;

/// The controller of one leg.
#[derive(Debug, Clone)]
pub struct LegController {
    leg: LegId,
    kinematics: LegKinematics,
    config: ControllerConfig,
    incarnation: u32,
    /// Foot the nominal stride is centred on (body frame).
    nominal_foot: Vector3<f64>,
    /// The free gait's stride at the commanded speed (m; see `gaits::free_gait_stride`).
    stride: f64,
    phase: LegPhase,
    /// Commanded foot position and velocity (body frame).
    foot: Vector3<f64>,
    foot_velocity: Vector3<f64>,
    swing: Option<SwingTrajectory>,
    swing_time: f64,
    /// Where the current stance began; `None` if this incarnation has not touched down
    /// yet (it started standing): then there is no minimum stroke to complete.
    touch_down_foot: Option<Vector3<f64>>,
    /// Sum of rule 2 and 3 promotions in this stance (m).
    forward_shift: f64,
    /// Periodic mode: the cycle in which this leg last lifted off.
    last_lift_off_cycle: Option<i64>,
    joint_reference: JointAngles,
    observed_before: [LegPhase; 6],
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
            config,
            incarnation,
            nominal_foot: Vector3::from(robot.nominal_foot(leg)),
            phase: if sensors.contact { LegPhase::Stance } else { LegPhase::Search },
            foot,
            foot_velocity: Vector3::zeros(),
            swing: None,
            swing_time: 0.0,
            touch_down_foot: None,
            forward_shift: 0.0,
            last_lift_off_cycle: None,
            joint_reference: sensors.joint_angle,
            observed_before: [LegPhase::Unknown; 6],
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

    pub fn step(&mut self, input: &LegInputs<'_>) -> LegOutputs {
        let seen = self.observe(input.observed, input.body);
        let body = input.body;
        let dt = self.config.dt;
        let axis = self.stride_axis(body);
        let gait = &self.config.gait;
        self.stride = free_gait_stride(gait.stride, gait.max_stride, stance_velocity(body, &self.nominal_foot).norm(), gait.t_swing);
        if let Some(axis) = axis {
            self.update_rule1_room(axis);
        }
        let ground_z = self.expected_ground_z(body);
        let mut swing_request = false;

        if self.phase == LegPhase::Stance {
            let promotion = rules::promotion(
                self.leg,
                &seen,
                self.config.switches,
                self.config.rules.lift_off_promotion,
                self.config.rules.touch_down_promotion,
            );
            self.forward_shift = (self.forward_shift + promotion).min(self.config.rules.max_forward_shift);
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
                        self.may_yield = self.first_step() && !rules::other_half_swinging(self.leg, &seen);
                        self.start_swing(body, axis.unwrap_or(Vector3::x()), duration, ground_z)
                    }
                }
            }
            LegPhase::LiftOff | LegPhase::Swing | LegPhase::TouchDown if self.must_yield_first_swing(&seen) => self.put_foot_back(body),
            LegPhase::LiftOff | LegPhase::Swing | LegPhase::TouchDown => self.continue_swing(input.sensors, body, dt),
            LegPhase::Search => self.continue_search(input.sensors.contact, body, dt, ground_z),
        }

        let command = self.joint_command(input.tick);
        let state = self.publish_state(input, &seen, axis, swing_request);
        self.observed_before = seen.latest.map(|s| s.map_or(LegPhase::Unknown, |s| s.phase()));
        self.last_state = state;
        LegOutputs { command, state }
    }

    /// Keep only what this leg may see: its observed legs' states.
    fn observe(&self, all: &[Option<LegState>; 6], body: &BodyCommand) -> Observations {
        let mut latest = [None; 6];
        let mut before = [LegPhase::Unknown; 6];
        for leg in self.leg.observed_legs() {
            latest[leg.index()] = all[leg.index()];
            before[leg.index()] = self.observed_before[leg.index()];
        }
        Observations { latest, before, travel: Travel::of(body.forward_velocity) }
    }

    /// Unit horizontal direction of the foot's swing (opposite to its stance motion) at the
    /// nominal foot position; `None` when the body stands still.
    fn stride_axis(&self, body: &BodyCommand) -> Option<Vector3<f64>> {
        let stance = stance_velocity(body, &self.nominal_foot);
        let speed = stance.norm();
        (speed > STANDING_SPEED).then(|| -stance / speed)
    }

    /// Stance: move with the ground as the body moves, including the body agent's posture
    /// correction, which holds the body at its height over the stance feet and parallel to
    /// their ground (`body_agent::posture`): every stance foot moves by the same rigid motion.
    /// A stance foot that does not feel the ground presses down until it does (rule 6, see
    /// [`crate::rules`]).
    fn stance_tick(&mut self, body: &BodyCommand, dt: f64, contact: bool) {
        self.foot_velocity = stance_velocity(body, &self.foot);
        self.foot = stance_step(body, &self.foot, dt);
        if !contact && self.config.switches.load_seeking {
            let press = self.config.gait.stance_height_rate;
            self.foot.z -= press * dt;
            self.foot_velocity.z -= press;
        }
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

    /// Where this stance should end along the stride axis without inhibition: the nominal
    /// PEP moved forwards by the promotions, never before the minimum stance stroke, never
    /// behind the rear limit.
    fn pep_threshold(&self, axis: &Vector3<f64>) -> f64 {
        let promoted = self.nominal_pep() + self.forward_shift;
        let threshold = match &self.touch_down_foot {
            Some(start) => promoted.min(self.along(start, axis) - self.config.rules.min_stance_stroke),
            None => promoted,
        };
        threshold.max(self.rear_limit())
    }

    fn nominal_pep(&self) -> f64 {
        -self.stride / 2.0
    }

    /// Rule 1 can hold a leg back at most this far (along the stride axis).
    fn rear_limit(&self) -> f64 {
        self.nominal_pep() - self.rule1_room.room
    }

    /// Recompute the room behind the PEP when the stride axis or the stride changed.
    fn update_rule1_room(&mut self, axis: Vector3<f64>) {
        let unchanged = self.rule1_room.computed_for.is_some_and(|(a, stride)| (a - axis).norm() < 1e-9 && stride == self.stride);
        if unchanged {
            return;
        }
        let mut pep = self.nominal_foot + axis * self.nominal_pep();
        pep.z = self.nominal_foot.z;
        let shift = self.config.rules.inhibition_shift;
        let room = reach_along(&self.kinematics, &pep, &-axis, shift, self.config.gait.lift);
        self.rule1_room = Rule1Room { room, computed_for: Some((axis, self.stride)) };
    }

    /// This incarnation has not touched down after a swing yet: its foot stands wherever the
    /// start (or its previous incarnation) left it. Rules 8-10 apply (see [`crate::rules`]).
    fn first_step(&self) -> bool {
        self.touch_down_foot.is_none()
    }

    /// Rule 8: a first step joins the swing of my half of the legs, wherever my foot is.
    fn joins_my_half(&self, seen: &Observations) -> bool {
        self.config.switches.first_step_join && self.first_step() && rules::my_half_swinging(self.leg, seen)
    }

    /// Rule 9: a first step does not lift off into the other half's swing.
    fn waits_for_the_other_half(&self, seen: &Observations) -> bool {
        self.config.switches.first_step_wait && self.first_step() && rules::other_half_swinging(self.leg, seen)
    }

    /// Rule 10: a first swing that clashes with the other half's, from the front leg of the two.
    fn must_yield_first_swing(&self, seen: &Observations) -> bool {
        self.config.switches.first_step_yield
            && self.config.mode == GaitMode::Free
            && self.may_yield
            && self.phase == LegPhase::LiftOff
            && rules::yields_in_a_clash(self.leg, seen.travel)
            && rules::other_half_swinging(self.leg, seen)
    }

    /// Rule 10's way back: the foot, barely raised (the clash is seen within a few ticks of
    /// lift-off), is set back down to the height it lifted off from and stands again. That
    /// was no step, so the stance goes on as a first step, without a minimum stroke.
    fn put_foot_back(&mut self, body: &BodyCommand) {
        if let Some(swing) = self.swing.take() {
            self.foot.z = swing.start.z;
        }
        self.may_yield = false;
        self.phase = LegPhase::Stance;
        self.foot_velocity = stance_velocity(body, &self.foot);
        self.yielded_first_swings += 1;
    }

    fn neighbour_not_supporting(&self, seen: &Observations) -> bool {
        self.config.switches.inhibition && rules::neighbour_not_supporting(self.leg, seen, self.config.switches.search_inhibition)
    }

    /// Rule 1's stability guard: lifting off now would leave the centre of mass too close
    /// to the edge of the support.
    fn would_destabilise(&self, seen: &Observations) -> bool {
        self.config.switches.inhibition
            && rules::support_margin_without(self.leg, self.foot.into(), seen)
                .is_some_and(|margin| margin < self.config.rules.min_stability_margin)
    }

    /// Free gait. Past its PEP a leg requests to lift off (the handshake of
    /// [`rules::must_yield`]) and lifts off on the next tick unless an adjacent leg swings or
    /// an adjacent leg with priority requests too. An inhibited leg requests only when it is
    /// *urgent*: so close to its rear limit that one more neighbour's swing would carry it
    /// past. Its request then makes the other neighbours wait for it, so a leg is never held
    /// back by a chain of swings. At the rear limit it lifts off even if an adjacent leg
    /// swings: the workspace ends there (counted in [`Self::forced_lift_offs`]).
    ///
    /// A first step may also lift off before its PEP to join its half (rule 8), and waits
    /// while the other half swings (rule 9).
    fn free_lift_off(&mut self, seen: &Observations, axis: Vector3<f64>, body: &BodyCommand) -> LiftOff {
        let along = self.along(&self.foot, &axis);
        if along > self.pep_threshold(&axis) && !self.joins_my_half(seen) {
            return LiftOff::Stay;
        }
        if !self.config.switches.inhibition {
            return LiftOff::Now { duration: self.planned_swing() };
        }
        let room = along - self.rear_limit();
        let one_swing = stance_velocity(body, &self.foot).norm() * self.config.gait.t_swing * URGENCY_MARGIN;
        let urgent = room <= one_swing;
        let inhibited = self.neighbour_not_supporting(seen);
        if !urgent && (inhibited || self.waits_for_the_other_half(seen) || self.would_destabilise(seen)) {
            // Wait without requesting: a neighbour will step first.
            return LiftOff::Stay;
        }
        let requested_before = self.last_state.swing_request && self.last_state.phase() == LegPhase::Stance;
        let clear = !inhibited || room <= 0.0;
        if requested_before && clear && !rules::must_yield(self.leg, &self.last_state, seen) {
            if inhibited {
                self.forced_lift_offs += 1;
            }
            LiftOff::Now { duration: self.planned_swing() }
        } else {
            LiftOff::Request
        }
    }

    /// A swing is planned one control period shorter than t_swing: contact is sensed one
    /// tick after the foot reaches the ground (sensors report the previous tick), so the leg
    /// is back in stance exactly t_swing after lift-off.
    fn planned_swing(&self) -> f64 {
        (self.config.gait.t_swing - self.config.dt).max(self.config.dt)
    }

    fn periodic_lift_off(&mut self, gait: PeriodicGait, tick: u64) -> LiftOff {
        let t_swing = self.config.gait.t_swing;
        let cycle_time = gait.cycle_time(t_swing);
        let cycles = tick as f64 * self.config.dt / cycle_time + gait.phase_offset(self.leg);
        let cycle = cycles.floor() as i64;
        let phase = cycles - cycles.floor();
        let swing_fraction = gait.swing_fraction();
        if gait.swings_at(phase) && self.last_lift_off_cycle != Some(cycle) {
            self.last_lift_off_cycle = Some(cycle);
            // Joining mid-window (at start-up or after a restart): swing for what is left.
            let remaining = (swing_fraction - phase) * cycle_time;
            LiftOff::Now { duration: (remaining - self.config.dt).max(self.config.dt) }
        } else {
            LiftOff::Stay
        }
    }

    /// The AEP this leg swings to: the stride centred on the nominal foot (free mode), or
    /// the stroke the periodic gait needs at the commanded speed.
    fn aep(&self, body: &BodyCommand, axis: &Vector3<f64>, ground_z: f64) -> Vector3<f64> {
        let half_stroke = match self.config.mode {
            GaitMode::Free => self.stride / 2.0,
            GaitMode::Periodic(gait) => stance_velocity(body, &self.nominal_foot).norm() * gait.stance_time(self.config.gait.t_swing) / 2.0,
        };
        let mut aep = self.nominal_foot + axis * half_stroke;
        aep.z = ground_z;
        aep
    }

    fn start_swing(&mut self, body: &BodyCommand, axis: Vector3<f64>, duration: f64, ground_z: f64) {
        let target = self.aep(body, &axis, ground_z);
        let buffers = if self.config.switches.velocity_matching {
            (self.config.gait.buffer_lift_off, self.config.gait.buffer_touch_down)
        } else {
            (0.0, 0.0)
        };
        let swing = SwingTrajectory::new(
            self.foot,
            target,
            stance_velocity(body, &self.foot),
            stance_velocity(body, &target),
            duration,
            buffers,
            self.config.gait.lift,
        );
        self.swing = Some(swing);
        self.swing_time = 0.0;
        self.forward_shift = 0.0;
        self.phase = swing.phase_at(0.0);
    }

    fn continue_swing(&mut self, sensors: &LegSensors, body: &BodyCommand, dt: f64) {
        let Some(swing) = self.swing.as_mut() else {
            self.phase = LegPhase::Search;
            return;
        };
        self.swing_time += dt;
        let descending = self.swing_time >= swing.duration / 2.0;
        let contact = sensors.contact;
        if contact
            && self.config.switches.elevator
            && !swing.is_raised()
            && rules::stopped_from_the_front(&sensors.foot_force, &swing.ground_direction())
        {
            // Rule 7: something in the way (a step's riser): rise over it and carry on.
            swing.raise(self.swing_time, self.config.rules.elevator_height);
        } else if contact && descending {
            // Touch-down, at AEP or early: the foot stays where it met the ground.
            self.touch_down(body);
            return;
        }
        let swing = *swing;
        if self.swing_time >= swing.duration {
            self.foot = swing.end();
            self.foot_velocity = swing.target_velocity;
            self.phase = LegPhase::Search;
        } else {
            self.foot = swing.position(self.swing_time);
            self.foot_velocity = swing.velocity(self.swing_time);
            self.phase = swing.phase_at(self.swing_time);
        }
    }

    fn continue_search(&mut self, contact: bool, body: &BodyCommand, dt: f64, ground_z: f64) {
        let deepest = ground_z - self.config.rules.search_depth;
        if contact || self.foot.z <= deepest {
            // No ground within reach: stand on what the search found rather than fall through.
            self.touch_down(body);
            return;
        }
        let speed = self.config.rules.search_speed;
        self.foot = stance_step(body, &self.foot, dt);
        self.foot.z = (self.foot.z - speed * dt).max(deepest);
        self.foot_velocity = stance_velocity(body, &self.foot) - Vector3::z() * speed;
    }

    fn touch_down(&mut self, body: &BodyCommand) {
        self.phase = LegPhase::Stance;
        // After a swing, the stance lasts at least the minimum stroke. A new incarnation that
        // searched for the ground (its foot, held or limp while it was down, carried too little
        // load to feel contact) did not swing: it may lift off as soon as it is past its PEP.
        self.touch_down_foot = self.swing.take().map(|_| self.foot);
        self.foot_velocity = stance_velocity(body, &self.foot);
    }

    fn joint_command(&mut self, tick: u64) -> LegCommand {
        match self.kinematics.inverse_nearest(&self.foot, &self.joint_reference) {
            Ok(q) => self.joint_reference = q,
            // Out of reach: hold the last target rather than command nonsense.
            Err(_) => self.ik_failures += 1,
        }
        let joint_velocity =
            self.kinematics.joint_velocities(&self.joint_reference, &self.foot_velocity).map_or([0.0; 3], |v| [v.x, v.y, v.z]);
        LegCommand {
            stamp: Stamp { tick, publish_ns: 0 },
            joint_target: self.joint_reference,
            joint_velocity,
            incarnation: self.incarnation,
            leg: self.leg as u8,
        }
    }

    fn publish_state(&self, input: &LegInputs<'_>, seen: &Observations, axis: Option<Vector3<f64>>, swing_request: bool) -> LegState {
        let axis_or_x = axis.unwrap_or(Vector3::x());
        let threshold = self.pep_threshold(&axis_or_x);
        // The effective PEP: rule 1 holds it at the rear limit while a neighbour swings (or is down).
        let effective = if self.neighbour_not_supporting(seen) { self.rear_limit() } else { threshold };
        let ground_z = self.expected_ground_z(input.body);
        let mut pep = self.nominal_foot + axis_or_x * effective;
        pep.z = ground_z;
        let aep = self.aep(input.body, &axis_or_x, ground_z);
        let progress = match (self.phase, self.swing) {
            (LegPhase::Stance, _) => {
                let start = match &self.touch_down_foot {
                    Some(foot) => self.along(foot, &axis_or_x),
                    None => self.stride / 2.0,
                };
                let span = start - threshold;
                if span > 1e-9 { (start - self.along(&self.foot, &axis_or_x)) / span } else { 1.0 }
            }
            (LegPhase::Search, _) => 0.0,
            (_, Some(swing)) => swing.phase_progress(self.swing_time),
            (_, None) => 0.0,
        };
        LegState {
            stamp: Stamp { tick: input.tick, publish_ns: 0 },
            progress,
            pep: [pep.x, pep.y, pep.z],
            aep: [aep.x, aep.y, aep.z],
            foot: [self.foot.x, self.foot.y, self.foot.z],
            incarnation: self.incarnation,
            phase: self.phase as u8,
            contact: input.sensors.contact,
            swing_request,
            leg: self.leg as u8,
            held_by_swing: self.phase == LegPhase::Stance && self.config.switches.inhibition && rules::held_by_swing(self.leg, seen),
        }
    }
}

/// How far behind its PEP rule 1 may hold a leg along its current stride axis (m):
/// `rules.inhibition_shift`, or less where the workspace ends sooner (walking sideways the
/// body is in the way); kept with the axis and stride it was computed for.
#[derive(Debug, Clone, Copy)]
struct Rule1Room {
    room: f64,
    computed_for: Option<(Vector3<f64>, f64)>,
}

/// The outcome of a stance tick's lift-off decision.
enum LiftOff {
    Stay,
    /// Past the PEP: ask the neighbours (rule 1's handshake), lift off next tick.
    Request,
    Now {
        duration: f64,
    },
}

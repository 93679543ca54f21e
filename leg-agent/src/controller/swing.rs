//! A leg's foot through its step: stance with the ground, the buffered swing to its AEP
//! (rule 4; rule 7 rises over a riser), touch-down where it meets the ground, and the search
//! for ground that was not where it was expected.

use nalgebra::Vector3;
use schemas::{BodyCommand, LegPhase, LegSensors};

use super::{GaitMode, LegController};
use crate::rules::{self, Observations, Rule};
use crate::trajectory::{SwingTrajectory, stance_step, stance_velocity};

impl LegController {
    /// Stance: move with the ground as the body moves, including the body agent's posture
    /// correction, which holds the body at its height over the stance feet and parallel to
    /// their ground (`body_agent::posture`): every stance foot moves by the same rigid motion.
    /// A stance foot that does not feel the ground presses down until it does (rule 6, see
    /// [`crate::rules`]).
    pub(super) fn stance_tick(&mut self, body: &BodyCommand, dt: f64, contact: bool) {
        self.foot_velocity = stance_velocity(body, &self.foot);
        self.foot = stance_step(body, &self.foot, dt);
        if !contact && self.config.switches.is_on(Rule::LoadSeeking) {
            let press = self.config.gait.stance_height_rate;
            self.foot.z -= press * dt;
            self.foot_velocity.z -= press;
        }
    }

    /// The AEP this leg swings to: the stride centred on the nominal foot (free mode), or
    /// the stroke the periodic gait needs at the commanded speed.
    pub(super) fn aep(&self, body: &BodyCommand, axis: &Vector3<f64>, ground_z: f64) -> Vector3<f64> {
        let half_stroke = match self.config.mode {
            GaitMode::Free => self.stride / 2.0,
            GaitMode::Periodic(gait) => stance_velocity(body, &self.nominal_foot).norm() * gait.stance_time(self.config.gait.t_swing) / 2.0,
        };
        let mut aep = self.nominal_foot + axis * half_stroke;
        aep.z = ground_z;
        aep
    }

    /// Rule 4's lift-off and touch-down buffers (s), none with the rule off.
    pub(super) fn swing_buffers(&self) -> (f64, f64) {
        if self.config.switches.is_on(Rule::VelocityMatching) {
            (self.config.gait.buffer_lift_off, self.config.gait.buffer_touch_down)
        } else {
            (0.0, 0.0)
        }
    }

    pub(super) fn start_swing(&mut self, body: &BodyCommand, axis: Vector3<f64>, duration: f64, ground_z: f64) {
        let target = self.aep(body, &axis, ground_z);
        let buffers = self.swing_buffers();
        let swing = SwingTrajectory::new(
            self.foot,
            target,
            stance_velocity(body, &self.foot),
            stance_velocity(body, &target),
            duration,
            buffers,
            self.config.gait.lift,
        );
        self.forward_shift = 0.0;
        self.slowdown = rules::disturbance::SlowdownLoss::default();
        self.wave_predecessor_landed = false;
        self.begin_swing(swing);
    }

    fn begin_swing(&mut self, swing: SwingTrajectory) {
        self.swing = Some(swing);
        self.swing_time = 0.0;
        self.phase = swing.phase_at(0.0);
    }

    /// Rule 14 applies: a new incarnation in the free gait whose foot was in the air at its
    /// first tick has not yet chosen how to come down.
    pub(super) fn chooses_how_to_come_down(&self) -> bool {
        self.newcomer_in_air && self.config.mode == GaitMode::Free && self.config.switches.is_on(Rule::FinishSwing)
    }

    /// Rule 14: a new incarnation whose foot is in the air (its predecessor died mid-swing)
    /// swings on to its AEP if the foot is more than half a stride short of it, taking the
    /// share of a swing the distance needs (less, to land with my half if it is in the air:
    /// rule 17); else it lowers the foot where it is (see
    /// [`crate::rules`]).
    pub(super) fn land_or_finish_the_swing(
        &mut self,
        contact: bool,
        body: &BodyCommand,
        axis: Vector3<f64>,
        ground_z: f64,
        seen: &Observations,
    ) {
        self.newcomer_in_air = false;
        let target = self.aep(body, &axis, ground_z);
        let mut left = target - self.foot;
        left.z = 0.0;
        let share = left.norm() / self.stride.max(1e-6);
        if share <= 0.5 {
            self.continue_search(contact, body, self.config.dt, ground_z);
            return;
        }
        let buffers = self.swing_buffers();
        // A swing's path rises by `lift` over the straight line between its ends, whose
        // middle is already half the foot's height up: the apex stays at a swing's height.
        let height = (self.foot.z - ground_z).max(0.0);
        let lift = (self.config.gait.lift - height / 2.0).max(0.0);
        let duration = self.finishing_swing_duration(seen, self.config.gait.t_swing * share.min(1.0));
        // The held foot starts from rest in the body frame.
        let landing_velocity = stance_velocity(body, &target);
        self.landing = false;
        self.begin_swing(SwingTrajectory::new(self.foot, target, Vector3::zeros(), landing_velocity, duration, buffers, lift));
    }

    pub(super) fn continue_swing(&mut self, sensors: &LegSensors, body: &BodyCommand, dt: f64) {
        let Some(swing) = self.swing.as_mut() else {
            self.phase = LegPhase::Search;
            return;
        };
        self.swing_time += dt;
        let descending = self.swing_time >= swing.duration() / 2.0;
        let contact = sensors.contact;
        if contact
            && self.config.switches.is_on(Rule::Elevator)
            && !swing.is_raised()
            && rules::elevator::stopped_from_the_front(&sensors.foot_force, &swing.ground_direction())
        {
            // Rule 7: something in the way (a step's riser): rise over it and carry on.
            swing.raise(self.swing_time, self.config.rules.elevator_height);
        } else if contact && descending {
            // Touch-down, at AEP or early: the foot stays where it met the ground.
            self.touch_down(body);
            return;
        }
        let swing = *swing;
        if self.swing_time >= swing.duration() {
            self.foot = swing.end();
            self.foot_velocity = swing.target_velocity;
            self.phase = LegPhase::Search;
        } else {
            self.foot = swing.position(self.swing_time);
            self.foot_velocity = swing.velocity(self.swing_time);
            self.phase = swing.phase_at(self.swing_time);
        }
    }

    pub(super) fn continue_search(&mut self, contact: bool, body: &BodyCommand, dt: f64, ground_z: f64) {
        let deepest = ground_z - self.config.rules.search_depth;
        if contact || self.foot.z <= deepest {
            // No ground within reach: stand on what the search found rather than fall through.
            self.touch_down(body);
            return;
        }
        // A new incarnation whose foot is in the air (its predecessor died mid-swing) lowers it
        // to the expected ground as a swing would, not at the careful search speed: 5 cm at
        // the search's 5 cm/s is a second during which its neighbours wait for it (rule 5).
        self.landing &= self.foot.z > ground_z;
        let speed = if self.landing { self.config.gait.lift / (self.config.gait.t_swing / 4.0) } else { self.config.rules.search_speed };
        self.foot = stance_step(body, &self.foot, dt);
        self.foot.z = (self.foot.z - speed * dt).max(deepest);
        self.foot_velocity = stance_velocity(body, &self.foot) - Vector3::z() * speed;
    }

    pub(super) fn touch_down(&mut self, body: &BodyCommand) {
        self.phase = LegPhase::Stance;
        // After a swing, the stance lasts at least the minimum stroke. A new incarnation that
        // searched for the ground (its foot, held or limp while it was down, carried too little
        // load to feel contact) did not swing: it may lift off as soon as it is past its PEP.
        self.touch_down_foot = self.swing.take().map(|_| self.foot);
        let after_a_swing = self.touch_down_foot.is_some();
        self.first_step = (self.first_step && !after_a_swing) || self.recoordination.take_after_touch_down();
        self.foot_velocity = stance_velocity(body, &self.foot);
    }
}

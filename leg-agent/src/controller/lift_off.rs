//! When a leg's stance ends. Free gait: past its PEP (moved by rules 1-3), through rule 1's
//! handshake, or earlier or later for a first step (rules 8-10; rule 13 at a wave's speed);
//! periodic gaits: at the phase table's tick. See [`crate::rules`] for each rule and our reading of it.

use nalgebra::Vector3;
use schemas::{BodyCommand, LegPhase};

use super::{GaitMode, LegController};
use crate::gaits::PeriodicGait;
use crate::rules::{self, Observations, Rule};
use crate::trajectory::{SwingTiming, stance_velocity};
use crate::workspace::reach_along;

/// The room behind the PEP is kept while the stride axis stays this close to the one it was
/// computed for (the norm of the unit axes' difference: 0.06 deg) and the stride within
/// [`ROOM_STRIDE_TOLERANCE`] (m). The posture correction and the governor move both a little
/// every tick, and computing the room anew costs 80 inverse kinematics (it was a fifth of an
/// in-process run); the room is sampled every 5 mm anyway.
const ROOM_AXIS_TOLERANCE: f64 = 1e-3;
const ROOM_STRIDE_TOLERANCE: f64 = 1e-4;

/// An inhibited leg becomes urgent when its room to the rear limit is less than this many
/// neighbour swings' worth of stance travel (a little more than one, for the handshake ticks).
const URGENCY_MARGIN: f64 = 1.2;

impl LegController {
    /// Where this stance should end along the stride axis without inhibition: the nominal
    /// PEP moved forwards by the promotions, never before the minimum stance stroke, never
    /// behind the rear limit.
    pub(super) fn pep_threshold(&self, axis: &Vector3<f64>) -> f64 {
        let scale = self.stride_scale();
        let promoted = self.nominal_pep() + (self.forward_shift + self.slowdown.made_up()).min(self.config.rules.max_forward_shift * scale);
        let threshold = match &self.touch_down_foot {
            Some(start) => promoted.min(self.along(start, axis) - self.config.rules.min_stance_stroke * scale),
            None => promoted,
        };
        threshold.max(self.rear_limit())
    }

    pub(super) fn nominal_pep(&self) -> f64 {
        -self.stride / 2.0
    }

    /// Rule 1 can hold a leg back at most this far (along the stride axis).
    pub(super) fn rear_limit(&self) -> f64 {
        self.nominal_pep() - self.rule1_room.room
    }

    /// Recompute the room behind the PEP when the stride axis or the stride changed.
    pub(super) fn update_rule1_room(&mut self, axis: Vector3<f64>) {
        let unchanged = self
            .rule1_room
            .computed_for
            .is_some_and(|(a, stride)| (a - axis).norm() < ROOM_AXIS_TOLERANCE && (stride - self.stride).abs() < ROOM_STRIDE_TOLERANCE);
        if unchanged {
            return;
        }
        let mut pep = self.nominal_foot + axis * self.nominal_pep();
        pep.z = self.nominal_foot.z;
        let shift = self.config.rules.inhibition_shift;
        let room = reach_along(&self.kinematics, &pep, &-axis, shift, self.config.gait.lift);
        self.rule1_room = Rule1Room { room, computed_for: Some((axis, self.stride)) };
    }

    /// Rule 8: a first step joins the swing of my half of the legs that just began, wherever
    /// my foot is.
    pub(super) fn joins_my_half(&self, seen: &Observations) -> bool {
        self.config.switches.is_on(Rule::FirstStepJoin) && self.first_step_in_halves() && self.my_half_just_lifted_off(seen)
    }

    /// Rule 8's condition: a swing of my half began at most [`rules::halves::JOIN_WINDOW`] of a
    /// swing ago.
    fn my_half_just_lifted_off(&self, seen: &Observations) -> bool {
        rules::halves::my_half_began_to_swing(self.leg, seen, rules::halves::JOIN_WINDOW * self.config.gait.t_swing)
    }

    /// Rule 9: a first step does not lift off into the other half's swing.
    pub(super) fn waits_for_the_other_half(&self, seen: &Observations) -> bool {
        self.config.switches.is_on(Rule::FirstStepWait) && self.first_step_in_halves() && rules::halves::other_half_swinging(self.leg, seen)
    }

    /// Rule 10: a first swing that clashes with the other half's, from the front leg of the two.
    pub(super) fn must_yield_first_swing(&self, seen: &Observations) -> bool {
        self.config.switches.is_on(Rule::FirstStepYield)
            && self.config.mode == GaitMode::Free
            && self.may_yield
            && !self.wave()
            && self.phase == LegPhase::LiftOff
            && rules::halves::yields_in_a_clash(self.leg, seen.travel)
            && rules::halves::other_half_swinging(self.leg, seen)
    }

    /// Rule 10's way back: the foot, barely raised (the clash is seen within a few ticks of
    /// lift-off), is set back down to the height it lifted off from and stands again. That
    /// was no step, so the stance goes on as a first step, without a minimum stroke.
    pub(super) fn put_foot_back(&mut self, body: &BodyCommand) {
        if let Some(swing) = self.swing.take() {
            self.foot.z = swing.start.z;
        }
        self.may_yield = false;
        self.phase = LegPhase::Stance;
        self.foot_velocity = stance_velocity(body, &self.foot);
        self.yielded_first_swings += 1;
    }

    /// Rule 11: a first step lifting off while legs swing and not with its half's swing that
    /// just began (it was urgent: its foot reached its rear limit while it waited).
    pub(super) fn out_of_turn(&self, seen: &Observations) -> bool {
        if !(self.config.switches.is_on(Rule::Recoordination) && self.config.mode == GaitMode::Free && self.first_step()) {
            return false;
        }
        if self.first_step_in_a_wave() {
            return self.waits_for_my_turn_in_a_wave(seen);
        }
        let joined = self.my_half_just_lifted_off(seen);
        let swinging = rules::halves::my_half_swinging(self.leg, seen) || rules::halves::other_half_swinging(self.leg, seen);
        let catches_up = self.late_for_my_half(seen).is_some_and(|left| rules::halves::lands_with_my_half(self.planned_swing(), left));
        !joined && swinging && !catches_up
    }

    /// Rule 17: the duration of a swing that would take `natural` (s): shorter, for a first
    /// step late for its half's swing, to land with it.
    pub(super) fn swing_duration(&self, seen: &Observations, natural: f64) -> f64 {
        self.late_for_my_half(seen).and_then(|left| rules::halves::catch_up_duration(natural, left)).unwrap_or(natural)
    }

    /// Rule 14's finishing swing, of `natural` (s) at a swing's speed: in a wave (rule 18) it
    /// ends a swing's duration after the leg behind me landed, as my predecessor's would
    /// have, at most twice a swing's speed (rule 17's limit); else as rule 17 says.
    pub(super) fn finishing_swing_duration(&self, seen: &Observations, natural: f64) -> f64 {
        if !self.takes_its_wave_slot() {
            return self.swing_duration(seen, natural);
        }
        let t_swing = self.config.gait.t_swing;
        rules::wave::since_the_leg_behind_landed(self.leg, seen, self.walk_speed)
            .and_then(|since| rules::halves::catch_up_duration(natural, (t_swing - since).max(0.0)))
            .unwrap_or(natural)
    }

    /// Rule 17 applies: a first step lifting off while legs of my half are in the air, not
    /// as their swing began (that is rule 8's join): how long their swing has left (s).
    fn late_for_my_half(&self, seen: &Observations) -> Option<f64> {
        let applies = self.config.switches.is_on(Rule::LandWithMyHalf) && self.config.mode == GaitMode::Free && self.first_step_in_halves();
        if !applies || self.my_half_just_lifted_off(seen) {
            return None;
        }
        rules::halves::my_half_swing_left(self.leg, seen, self.swing_timing())
    }

    /// How a lift-off's swing is planned (rule 17 reads the swings of my half by it).
    fn swing_timing(&self) -> SwingTiming {
        SwingTiming::new(self.planned_swing(), self.swing_buffers())
    }

    /// Rule 13 applies: a first step at a speed whose steady gait is a wave.
    pub(super) fn first_step_in_a_wave(&self) -> bool {
        self.config.switches.is_on(Rule::FirstStepWave) && self.first_step() && self.wave()
    }

    pub(super) fn wave(&self) -> bool {
        self.swing_slots >= rules::wave::WAVE_SLOTS
    }

    /// Rule 13: my turn in the wave: my predecessor landed, or I am of the hindmost pair, which
    /// starts the wave (the handshake picks one of the two, the other follows it).
    fn wave_turn(&self, seen: &Observations) -> bool {
        if self.takes_its_wave_slot() {
            return self.my_wave_slot(seen);
        }
        let folded_start = self.swing_slots <= rules::wave::FOLDED_WAVE_SLOTS
            && self.leg.ahead(seen.travel).is_none()
            && rules::wave::other_half_began_to_swing(self.leg, seen, rules::halves::JOIN_WINDOW * self.config.gait.t_swing);
        self.wave_predecessor_landed || self.leg.behind(seen.travel).is_none() || folded_start
    }

    /// Rule 18 applies: the first step of a new incarnation (its leg came back into a walk)
    /// at a wave's speed.
    pub(super) fn takes_its_wave_slot(&self) -> bool {
        self.incarnation > 1 && self.walks_on_in_a_wave()
    }

    /// Rule 18 shapes this walk: it is a wave, where a leg coming back takes its own slot
    /// and the others walk on.
    pub(super) fn walks_on_in_a_wave(&self) -> bool {
        self.config.switches.is_on(Rule::WaveSlot) && self.wave()
    }

    /// Rules 13 and 18: a first step in a wave waits for its turn (a lift-off while it waits
    /// is out of turn, rule 11), unless it is a hindmost newcomer, which goes by distance.
    fn waits_for_my_turn_in_a_wave(&self, seen: &Observations) -> bool {
        self.first_step_in_a_wave() && !self.wave_turn(seen) && !self.hindmost_newcomer_in_a_wave(seen)
    }

    /// Rule 18: a hindmost newcomer goes by distance too, as the hindmost legs of the steady
    /// wave do: it lifts off at its PEP if its slot's cue has not come before.
    fn hindmost_newcomer_in_a_wave(&self, seen: &Observations) -> bool {
        self.takes_its_wave_slot() && self.leg.behind(seen.travel).is_none()
    }

    /// Rule 18: my slot in the wave the others walk on (the leg ahead of me moves about as
    /// fast as my foot: rule 18 reads its stance at my walk's speed).
    fn my_wave_slot(&self, seen: &Observations) -> bool {
        rules::wave::my_slot_in_the_wave(self.leg, seen, self.wave_predecessor_landed, self.walk_speed, self.config.gait.t_swing)
    }

    /// Rules 8-10 apply: a first step at a speed whose steady gait is two halves (rule 13
    /// on) or any (off).
    fn first_step_in_halves(&self) -> bool {
        self.first_step() && !(self.wave() && self.config.switches.is_on(Rule::FirstStepWave))
    }

    /// Rule 12: a leg of my half waits for a neighbour's support, I wait with it; a first
    /// step lets a neighbour that waits for support go first.
    pub(super) fn waits_with_my_half(&self, seen: &Observations) -> bool {
        self.config.switches.is_on(Rule::WaitForMyHalf)
            && (rules::support::my_half_waiting(self.leg, seen)
                || (self.first_step() && rules::support::a_neighbour_waiting(self.leg, seen)))
    }

    /// Rule 12: past my PEP, held back by a neighbour that gives no support without swinging.
    pub(super) fn waiting_for_support(&self, seen: &Observations, axis: &Vector3<f64>) -> bool {
        self.phase == LegPhase::Stance
            && self.config.switches.is_on(Rule::Inhibition)
            && self.along(&self.foot, axis) <= self.pep_threshold(axis)
            && rules::support::waiting_for_support(self.leg, seen, self.config.switches.is_on(Rule::SearchInhibition))
    }

    pub(super) fn neighbour_not_supporting(&self, seen: &Observations) -> bool {
        self.config.switches.is_on(Rule::Inhibition)
            && rules::support::neighbour_not_supporting(self.leg, seen, self.config.switches.is_on(Rule::SearchInhibition))
    }

    /// Rule 1's stability guard: lifting off now would leave the centre of mass too close
    /// to the edge of the support.
    pub(super) fn would_destabilise(&self, seen: &Observations) -> bool {
        self.config.switches.is_on(Rule::Inhibition)
            && rules::support::support_margin_without(self.leg, self.foot.into(), seen)
                .is_some_and(|margin| margin < self.config.rules.min_stability_margin)
    }

    /// Free gait. Past its PEP a leg requests to lift off (the handshake of
    /// [`rules::support::must_yield`]) and lifts off on the next tick unless an adjacent leg swings or
    /// an adjacent leg with priority requests too. An inhibited leg requests only when it is
    /// *urgent*: so close to its rear limit that one more neighbour's swing would carry it
    /// past. Its request then makes the other neighbours wait for it, so a leg is never held
    /// back by a chain of swings. At the rear limit it lifts off even if an adjacent leg
    /// swings: the workspace ends there (counted in [`Self::forced_lift_offs`]).
    ///
    /// A first step may also lift off before its PEP to join its half (rule 8), and waits
    /// while the other half swings (rule 9); at a wave's speed it lifts off at its turn in
    /// the wave, wherever its foot is, and waits for it (rule 13). A first step lifting off
    /// after its half's swing began swings faster to land with it (rule 17).
    pub(super) fn free_lift_off(&mut self, seen: &Observations, axis: Vector3<f64>, body: &BodyCommand) -> LiftOff {
        let along = self.along(&self.foot, &axis);
        let wave_turn = self.first_step_in_a_wave() && self.wave_turn(seen);
        if along > self.pep_threshold(&axis) && !self.joins_my_half(seen) && !wave_turn {
            return LiftOff::Stay;
        }
        if !self.config.switches.is_on(Rule::Inhibition) {
            return LiftOff::Now { duration: self.planned_swing() };
        }
        let room = along - self.rear_limit();
        let one_swing = stance_velocity(body, &self.foot).norm() * self.config.gait.t_swing * URGENCY_MARGIN;
        let urgent = room <= one_swing;
        let inhibited = self.neighbour_not_supporting(seen);
        let waits = self.waits_for_my_turn_in_a_wave(seen)
            || self.waits_for_the_other_half(seen)
            || self.waits_with_my_half(seen)
            || self.would_destabilise(seen);
        if !urgent && (inhibited || waits) {
            // Wait without requesting: a neighbour will step first.
            return LiftOff::Stay;
        }
        let requested_before = self.last_state.swing_request && self.last_state.phase() == LegPhase::Stance;
        let clear = !inhibited || room <= 0.0;
        if requested_before && clear && !rules::support::must_yield(self.leg, &self.last_state, seen) {
            if inhibited {
                self.forced_lift_offs += 1;
            }
            LiftOff::Now { duration: self.swing_duration(seen, self.planned_swing()) }
        } else {
            LiftOff::Request
        }
    }

    /// A swing is planned one control period shorter than t_swing: contact is sensed one
    /// tick after the foot reaches the ground (sensors report the previous tick), so the leg
    /// is back in stance exactly t_swing after lift-off.
    pub(super) fn planned_swing(&self) -> f64 {
        (self.config.gait.t_swing - self.config.dt).max(self.config.dt)
    }

    pub(super) fn periodic_lift_off(&mut self, gait: PeriodicGait, tick: u64) -> LiftOff {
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
}

/// How far behind its PEP rule 1 may hold a leg along its current stride axis (m):
/// `rules.inhibition_shift`, or less where the workspace ends sooner (walking sideways the
/// body is in the way); kept with the axis and stride it was computed for.
#[derive(Debug, Clone, Copy)]
pub(super) struct Rule1Room {
    pub(super) room: f64,
    pub(super) computed_for: Option<(Vector3<f64>, f64)>,
}

/// The outcome of a stance tick's lift-off decision.
pub(super) enum LiftOff {
    Stay,
    /// Past the PEP: ask the neighbours (rule 1's handshake), lift off next tick.
    Request,
    Now {
        duration: f64,
    },
}

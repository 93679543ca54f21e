//! What a leg sends each tick: its joint command (the commanded foot through inverse
//! kinematics) and its state for its neighbours, the body and the recorder.

use nalgebra::Vector3;
use schemas::{LegCommand, LegPhase, LegState, Stamp};

use super::{LegController, LegInputs};
use crate::rules::{self, Observations, Rule};

impl LegController {
    pub(super) fn joint_command(&mut self, tick: u64) -> LegCommand {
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

    pub(super) fn publish_state(
        &self,
        input: &LegInputs<'_>,
        seen: &Observations,
        axis: Option<Vector3<f64>>,
        swing_request: bool,
    ) -> LegState {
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
            held_by_swing: self.phase == LegPhase::Stance
                && self.config.switches.is_on(Rule::Inhibition)
                && rules::support::held_by_swing(self.leg, seen),
            waiting_for_support: axis.is_some_and(|axis| self.waiting_for_support(seen, &axis)),
            disturbance: self.recoordination.disturbance(),
        }
    }
}

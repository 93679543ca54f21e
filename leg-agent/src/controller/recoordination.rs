//! Rule 11: when a disturbance makes a leg's next step a first step again (see
//! [`crate::rules`] for the rule and our reading of it).

use schemas::{BodyCommand, LegPhase, LegState};

use super::{GaitMode, LegController};
use crate::rules::disturbance::Walk;
use crate::rules::{self, Observations, Rule};

/// What rule 11 compares each tick with: the incarnations the observed legs published the
/// tick before, and the walk the legs last formed their gait for.
#[derive(Debug, Clone)]
pub(super) struct Recoordination {
    incarnations_before: [Option<u32>; 6],
    walk: Option<Walk>,
    /// A disturbance seen during a swing: the stance after its touch-down is a first step.
    after_touch_down: bool,
    /// This swing is a first step out of turn: at its touch-down it is a disturbance.
    out_of_turn: bool,
    /// The latest disturbance this leg knows of (published).
    disturbance: u32,
    count: u64,
    /// This incarnation has looked at the other legs before (rule 18: its first look).
    looked_before: bool,
}

impl Recoordination {
    pub(super) fn new() -> Recoordination {
        Recoordination {
            incarnations_before: [None; 6],
            walk: None,
            after_touch_down: false,
            out_of_turn: false,
            disturbance: 0,
            count: 0,
            looked_before: false,
        }
    }

    pub(super) fn count(&self) -> u64 {
        self.count
    }

    pub(super) fn disturbance(&self) -> u32 {
        self.disturbance
    }

    /// At touch-down: whether a disturbance during the swing makes the new stance a first
    /// step (and forget it). A swing out of turn is such a disturbance, announced now.
    pub(super) fn take_after_touch_down(&mut self) -> bool {
        if std::mem::take(&mut self.out_of_turn) {
            self.disturbance += 1;
            self.count += 1;
            self.after_touch_down = true;
        }
        std::mem::take(&mut self.after_touch_down)
    }

    pub(super) fn stepped_out_of_turn(&mut self) {
        self.out_of_turn = true;
    }
}

impl LegController {
    /// Rule 11: an observed leg came back, or the command is another walk, or an observed
    /// leg tells of a disturbance I did not know of: the next step is a first step (if I am
    /// swinging, the one after this swing's touch-down: the swing in the air cannot be taken
    /// back). A standing body has no walk; its first command sets the reference. Returns
    /// whether a disturbance was noticed this tick.
    pub(super) fn notice_disturbances(&mut self, seen: &Observations, body: &BodyCommand) -> bool {
        let came_back = self.a_return_disturbs_my_gait(seen);
        self.recoordination.incarnations_before = seen.latest.map(|s| s.map(|s| s.incarnation));
        let now = self.walk_axis(body).map(|axis| Walk { axis, travel: seen.travel, swing_slots: self.swing_slots });
        let new_walk = match (self.recoordination.walk, now) {
            (Some(before), Some(now)) => rules::disturbance::a_new_walk(before, now),
            _ => false,
        };
        if self.recoordination.walk.is_none() || new_walk {
            self.recoordination.walk = now;
        }
        let applies = self.config.switches.is_on(Rule::Recoordination) && self.config.mode == GaitMode::Free;
        if !applies {
            return false;
        }
        let latest = rules::disturbance::latest_disturbance(self.recoordination.disturbance, seen, came_back || new_walk);
        let noticed = latest > self.recoordination.disturbance;
        if noticed {
            self.recoordination.disturbance = latest;
            match self.phase {
                LegPhase::LiftOff | LegPhase::Swing | LegPhase::TouchDown => self.recoordination.after_touch_down = true,
                _ => self.first_step = true,
            }
            self.recoordination.count += 1;
        }
        noticed
    }

    /// Rule 11: did an observed leg come back since the previous tick, in a way that disturbs
    /// my gait? With rule 18, in a wave a new incarnation (not a leg's first, at the start)
    /// takes its own slot and the others walk on; and a new incarnation does not announce its
    /// own return (on its first tick every leg it sees is new to it) in a wave, nor while it
    /// does not know the walk yet (the body stood when it started: the governor halts it
    /// while a leg is down), for the legs that see it come back announce it if their gait
    /// needs it.
    fn a_return_disturbs_my_gait(&mut self, seen: &Observations) -> bool {
        let first_look = !std::mem::replace(&mut self.recoordination.looked_before, true);
        let in_a_wave = self.walks_on_in_a_wave();
        let rule_18 = self.config.switches.is_on(Rule::WaveSlot);
        if rule_18 && first_look && self.incarnation > 1 && (in_a_wave || self.walk_speed == 0.0) {
            return false;
        }
        let takes_its_slot = |state: &LegState| in_a_wave && state.incarnation > 1;
        rules::disturbance::legs_that_came_back(seen, &self.recoordination.incarnations_before).any(|state| !takes_its_slot(state))
    }
}

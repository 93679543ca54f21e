//! Promotion: rules 2 and 3, the paper's hierarchy of which neighbour a leg's events move
//! forwards.
//!
//! - Rule 2: a promoter starting to swing moves the PEP of its first target in stance
//!   (rear -> middle -> front, ipsilateral before contralateral) forwards by
//!   `lift_off_promotion`.
//! - Rule 3: the paper shifts the neighbour's "AEP" at touch-down; moving the AEP of a leg in
//!   stance does not change when it lifts off, so we read it as the PEP, moved forwards by
//!   `touch_down_promotion` (Cruse's "start of stance excites start of swing").
//! - "Rear" is along the travel; a missing leg is skipped as a target, since it cannot step.

use schemas::{LegId, LegPhase};

use super::{Observations, Rule, RuleSwitches};

/// Rules 2 and 3: the forward PEP shift that promoters' events on this tick give me.
pub fn promotion(me: LegId, seen: &Observations, switches: RuleSwitches, lift_off_shift: f64, touch_down_shift: f64) -> f64 {
    let mut shift = 0.0;
    for (promoter, my_priority) in me.promoters(seen.travel) {
        let chosen = || chosen_target(promoter, seen, my_priority);
        if switches.is_on(Rule::LiftOffPromotion) && seen.started_swing(promoter) && chosen() {
            shift += lift_off_shift;
        }
        if switches.is_on(Rule::TouchDownPromotion) && seen.touched_down(promoter) && chosen() {
            shift += touch_down_shift;
        }
    }
    shift
}

/// Whether `promoter`'s promotion goes to me: every target ranked above me is not in stance
/// (swinging, or missing). I count myself as in stance (only stance legs are promoted).
fn chosen_target(promoter: LegId, seen: &Observations, my_priority: usize) -> bool {
    promoter.promotion_targets(seen.travel).into_iter().take(my_priority).all(|higher| seen.phase(higher) != LegPhase::Stance)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rules::fixtures::*;
    use schemas::LegId::*;
    use schemas::LegPhase;

    #[test]
    fn a_dead_leg_is_skipped_as_a_promotion_target() {
        // L3 lifts off; its first target L2 is dead: the promotion goes to R2.
        let o = seen(&[(L3, LegPhase::LiftOff), (R2, LegPhase::Stance)], &[(L3, LegPhase::Stance)]);
        assert_eq!(promotion(R2, &o, RuleSwitches::ALL_ON, 0.03, 0.02), 0.03);
    }

    #[test]
    fn rule_2_promotes_the_first_target_in_stance() {
        // L3 lifts off; L2 (first choice) is in stance: L2 is promoted, R2 is not.
        let o = seen(&[(L3, LegPhase::LiftOff), (L2, LegPhase::Stance), (R2, LegPhase::Stance)], &[(L3, LegPhase::Stance)]);
        assert_eq!(promotion(L2, &o, RuleSwitches::ALL_ON, 0.03, 0.02), 0.03);
        assert_eq!(promotion(R2, &o, RuleSwitches::ALL_ON, 0.03, 0.02), 0.0);
        // L2 swinging: the promotion passes to R2.
        let o = seen(&[(L3, LegPhase::LiftOff), (L2, LegPhase::Swing), (R2, LegPhase::Stance)], &[(L3, LegPhase::Stance)]);
        assert_eq!(promotion(R2, &o, RuleSwitches::ALL_ON, 0.03, 0.02), 0.03);
        // Only the transition counts, not the ongoing swing.
        let o = seen(&[(L3, LegPhase::Swing), (L2, LegPhase::Stance)], &[(L3, LegPhase::Swing)]);
        assert_eq!(promotion(L2, &o, RuleSwitches::ALL_ON, 0.03, 0.02), 0.0);
    }

    #[test]
    fn rule_3_fires_on_touch_down() {
        let o = seen(&[(R2, LegPhase::Stance), (R1, LegPhase::Stance)], &[(R2, LegPhase::TouchDown)]);
        assert_eq!(promotion(R1, &o, RuleSwitches::ALL_ON, 0.03, 0.02), 0.02);
        let off = RuleSwitches::ALL_ON.without(Rule::TouchDownPromotion);
        assert_eq!(promotion(R1, &o, off, 0.03, 0.02), 0.0);
    }
}

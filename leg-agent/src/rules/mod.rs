//! The local coordination rules, as pure functions of what one leg observes: the states its
//! observed legs published on the previous tick, and the phases they had the tick before.
//! Every rule is a [`Rule`] that can be switched off by name (`--disable-rule`); what each
//! does, why, and how much it changes is measured in `docs/gait.md`.
//!
//! By topic:
//! - [`support`]: rule 1 (a swinging neighbour holds my lift-off back), its handshake and
//!   stability guard, rule 5 (a searching neighbour is no support), rule 12 (a half waits
//!   for its legs), and the reading of a missing neighbour;
//! - [`halves`]: the first step as two tripods, rules 8-10, and rule 17 (a late first
//!   step lands with its half);
//! - [`wave`]: the first step as a wave, rule 13, and the geometry of the travel: which way
//!   each side's rear is, and rule 16 (each foot's stride in proportion to its speed); rule
//!   18 (in a wave a leg coming back takes its own slot, and the others walk on);
//! - [`disturbance`]: rule 11 (a leg coming back or a new walk makes the next step a first
//!   step) and rule 15 (a stance makes up a deep slowdown);
//! - [`promotion`]: rules 2 and 3 (a neighbour lifting off or touching down moves my PEP
//!   forwards);
//! - [`elevator`]: rule 7 (a swinging foot stopped by a riser rises over it).
//!
//! Three rules act inside the controller and the trajectory rather than as predicates here:
//! rule 4 (velocity matching: the swing's buffers, `trajectory`), rule 6 (a stance foot
//! that feels no ground presses down, `controller::swing`) and rule 14 (a newcomer with its
//! foot in the air far from its AEP swings on to it, `controller::recoordination`).
//!
//! The legs fall into two *halves*, the tripods L1-L3-R2 and L2-R1-R3: every adjacent pair
//! has one leg in each (rule 1's neighbour graph is bipartite), so a leg two steps away is
//! in my half and my neighbours are in the other (`two_steps_away`).

pub mod disturbance;
pub mod elevator;
pub mod halves;
pub mod promotion;
pub mod support;
pub mod wave;

use schemas::{LegId, LegPhase, LegState, Travel};

/// A rule that can be switched off (`--disable-rule NAME`): its topic's module says what it
/// does. Its name, number and one-line description all come from here.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Rule {
    Inhibition,
    LiftOffPromotion,
    TouchDownPromotion,
    /// Rule 4 lives in the trajectory's buffers: off means swings without buffers.
    VelocityMatching,
    SearchInhibition,
    LoadSeeking,
    Elevator,
    FirstStepJoin,
    FirstStepWait,
    FirstStepYield,
    Recoordination,
    WaitForMyHalf,
    FirstStepWave,
    FinishSwing,
    MakeUpSlowdown,
    StrideToSpeed,
    LandWithMyHalf,
    WaveSlot,
    AcrossTheGap,
}

impl Rule {
    pub const ALL: [Rule; 19] = [
        Rule::Inhibition,
        Rule::LiftOffPromotion,
        Rule::TouchDownPromotion,
        Rule::VelocityMatching,
        Rule::SearchInhibition,
        Rule::LoadSeeking,
        Rule::Elevator,
        Rule::FirstStepJoin,
        Rule::FirstStepWait,
        Rule::FirstStepYield,
        Rule::Recoordination,
        Rule::WaitForMyHalf,
        Rule::FirstStepWave,
        Rule::FinishSwing,
        Rule::MakeUpSlowdown,
        Rule::StrideToSpeed,
        Rule::LandWithMyHalf,
        Rule::WaveSlot,
        Rule::AcrossTheGap,
    ];

    /// The rule's number (1-19), as the docs and the topic modules count them.
    pub fn number(self) -> usize {
        self as usize + 1
    }

    /// The name `--disable-rule` takes.
    pub fn name(self) -> &'static str {
        match self {
            Rule::Inhibition => "inhibition",
            Rule::LiftOffPromotion => "lift-off-promotion",
            Rule::TouchDownPromotion => "touch-down-promotion",
            Rule::VelocityMatching => "velocity-matching",
            Rule::SearchInhibition => "search-inhibition",
            Rule::LoadSeeking => "load-seeking",
            Rule::Elevator => "elevator",
            Rule::FirstStepJoin => "first-step-join",
            Rule::FirstStepWait => "first-step-wait",
            Rule::FirstStepYield => "first-step-yield",
            Rule::Recoordination => "recoordination",
            Rule::WaitForMyHalf => "wait-for-my-half",
            Rule::FirstStepWave => "first-step-wave",
            Rule::FinishSwing => "finish-swing",
            Rule::MakeUpSlowdown => "make-up-slowdown",
            Rule::StrideToSpeed => "stride-to-speed",
            Rule::LandWithMyHalf => "land-with-my-half",
            Rule::WaveSlot => "wave-slot",
            Rule::AcrossTheGap => "across-the-gap",
        }
    }

    /// What the rule does, in one line (for help texts).
    pub fn summary(self) -> &'static str {
        match self {
            Rule::Inhibition => "a swinging neighbour holds my lift-off back (and the stability guard)",
            Rule::LiftOffPromotion => "a neighbour lifting off moves my PEP forward",
            Rule::TouchDownPromotion => "a neighbour touching down moves my PEP forward",
            Rule::VelocityMatching => "the swing's buffers match the foot's speed to the ground's",
            Rule::SearchInhibition => "a neighbour searching for the ground is no support",
            Rule::LoadSeeking => "a stance foot that feels no ground presses down",
            Rule::Elevator => "a swinging foot stopped by a riser rises over it",
            Rule::FirstStepJoin => "a first step joins my half's swing",
            Rule::FirstStepWait => "a first step waits while the other half swings",
            Rule::FirstStepYield => "of two diagonal first steps at once, the front one yields",
            Rule::Recoordination => "a leg coming back or a new command makes the next step a first step",
            Rule::WaitForMyHalf => "a leg of my half waiting for a missing or searching neighbour holds me back",
            Rule::FirstStepWave => "at a wave's speed a first step waits for the leg behind it to land",
            Rule::FinishSwing => "a new incarnation with its foot in the air far from its AEP swings on to it",
            Rule::MakeUpSlowdown => "after a deep slowdown of the body a stance ends as if the body had not slowed",
            Rule::StrideToSpeed => "on a curve each foot's stride is in proportion to its speed, so every stance lasts as long",
            Rule::LandWithMyHalf => "a first step that misses its half's lift-off swings faster to land with it",
            Rule::WaveSlot => "in a wave a leg coming back takes its own slot, and the others walk on",
            Rule::AcrossTheGap => "beside a leg lost for good, the legs across the gap are my neighbours, the lost one none",
        }
    }

    fn bit(self) -> u32 {
        1 << self as u32
    }
}

impl std::fmt::Display for Rule {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A rule name that is none of [`Rule::ALL`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown rule {name:?}: allowed are {}", Rule::ALL.map(Rule::name).join(", "))]
pub struct UnknownRule {
    pub name: String,
}

impl std::str::FromStr for Rule {
    type Err = UnknownRule;

    fn from_str(name: &str) -> Result<Rule, UnknownRule> {
        let name = name.trim();
        Rule::ALL.into_iter().find(|rule| rule.name() == name).ok_or_else(|| UnknownRule { name: name.to_string() })
    }
}

/// Which rules are on (all, normally; switching one off is an experiment).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RuleSwitches {
    /// One bit per [`Rule`] that is off.
    off: u32,
}

impl RuleSwitches {
    pub const ALL_ON: RuleSwitches = RuleSwitches { off: 0 };

    pub fn is_on(self, rule: Rule) -> bool {
        self.off & rule.bit() == 0
    }

    /// These switches with `rule` off.
    pub fn without(self, rule: Rule) -> RuleSwitches {
        RuleSwitches { off: self.off | rule.bit() }
    }

    /// These switches with `rule` on or off.
    pub fn with(self, rule: Rule, on: bool) -> RuleSwitches {
        if on { RuleSwitches { off: self.off & !rule.bit() } } else { self.without(rule) }
    }

    /// The rules that are off, in their order.
    pub fn disabled_rules(self) -> Vec<Rule> {
        Rule::ALL.into_iter().filter(|&rule| !self.is_on(rule)).collect()
    }

    /// The names of the rules that are off.
    pub fn disabled_names(self) -> Vec<&'static str> {
        self.disabled_rules().into_iter().map(Rule::name).collect()
    }

    /// The names of the rules that are off, comma-separated (empty when all are on).
    pub fn disabled(self) -> String {
        self.disabled_names().join(",")
    }

    /// All rules on except `off`.
    pub fn all_on_but(off: &[Rule]) -> RuleSwitches {
        off.iter().fold(RuleSwitches::ALL_ON, |switches, &rule| switches.without(rule))
    }

    /// All rules on except the comma-separated names in `text` (empty: all on).
    pub fn all_on_except(text: &str) -> Result<RuleSwitches, UnknownRule> {
        let off = text.split(',').filter(|n| !n.trim().is_empty()).map(str::parse).collect::<Result<Vec<Rule>, _>>()?;
        Ok(RuleSwitches::all_on_but(&off))
    }
}

/// What one leg knows about the others on this tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observations {
    /// State of each leg (by index) of the previous tick; `None` when missing.
    pub latest: [Option<LegState>; 6],
    /// Phase of each leg one observation earlier (`Unknown` when missing).
    pub before: [LegPhase; 6],
    /// How long each leg has been held back by a swing (`LegState::held_by_swing`), since
    /// this leg saw the hold begin (s); `None` when it is not held, or this leg did not see
    /// the hold begin (the other was missing, or this leg is new).
    pub held_for: [Option<f64>; 6],
    /// Which way the body travels (from the body command): the hierarchy runs along it.
    pub travel: Travel,
    /// Rule 19: the legs lost for good that their neighbours couple across (bit mask of
    /// `AgentId::bit`; [`support::gaps_to_couple_across`]); 0 with the rule off.
    pub gaps: u8,
}

impl Observations {
    pub fn none() -> Observations {
        Observations { latest: [None; 6], before: [LegPhase::Unknown; 6], held_for: [None; 6], travel: Travel::Forward, gaps: 0 }
    }

    /// Whether `leg` is a gap rule 19 couples across.
    pub fn is_gap(&self, leg: LegId) -> bool {
        self.gaps & schemas::AgentId::Leg(leg).bit() != 0
    }

    /// Rule 1's adjacent legs of `me`: my neighbours ([`LegId::neighbours`]); with rule 19
    /// and a gap, my neighbours on the support's ring across it ([`LegId::ring_neighbours`])
    /// and my contralateral leg unless it is the gap: the gap is nobody's neighbour.
    pub fn neighbours(&self, me: LegId) -> Vec<LegId> {
        if self.gaps == 0 {
            return me.neighbours();
        }
        let mut legs: Vec<LegId> = me.ring_neighbours(self.gaps).into();
        legs.push(me.contralateral());
        legs.retain(|&leg| leg != me && !self.is_gap(leg));
        legs.sort();
        legs.dedup();
        legs
    }

    pub fn phase(&self, leg: LegId) -> LegPhase {
        self.latest[leg.index()].map_or(LegPhase::Unknown, |s| s.phase())
    }

    fn started_swing(&self, leg: LegId) -> bool {
        self.phase(leg).is_swing() && !self.before[leg.index()].is_swing()
    }

    fn touched_down(&self, leg: LegId) -> bool {
        self.phase(leg) == LegPhase::Stance && self.before[leg.index()].is_swing()
    }
}

/// Did one of `legs` begin to be held back by a swing at most `window` (s) ago?
fn began_to_be_held(legs: Vec<LegId>, seen: &Observations, window: f64) -> bool {
    legs.into_iter().any(|leg| seen.held_for[leg.index()].is_some_and(|held| held <= window))
}

/// The legs two steps from `me` (a neighbour's neighbours, neither `me` nor my neighbours):
/// my half of the legs. Only those I observe; they suffice (see the module docs).
fn two_steps_away(me: LegId) -> Vec<LegId> {
    let neighbours = me.neighbours();
    me.observed_legs()
        .into_iter()
        .filter(|leg| !neighbours.contains(leg) && leg.neighbours().iter().any(|n| neighbours.contains(n)))
        .collect()
}

/// Which of two legs goes first where nothing else decides (rule 1's handshake, rule 10's
/// clash): the one further back along its side's travel, then the left one. Higher first.
fn seniority(leg: LegId, travel: Travel) -> (u8, u8) {
    (leg.hindmost_rank(travel), u8::from(leg.side() == schemas::Side::Left))
}

/// Observed states for the rule tests of every topic.
#[cfg(test)]
mod fixtures {
    use super::Observations;
    use schemas::{LegId, LegPhase, LegState};

    pub fn state(leg: LegId, phase: LegPhase) -> LegState {
        LegState { leg: leg as u8, phase: phase as u8, ..LegState::default() }
    }

    pub fn seen(latest: &[(LegId, LegPhase)], before: &[(LegId, LegPhase)]) -> Observations {
        let mut o = Observations::none();
        for &(leg, phase) in latest {
            o.latest[leg.index()] = Some(state(leg, phase));
        }
        for &(leg, phase) in before {
            o.before[leg.index()] = phase;
        }
        o
    }

    pub fn held(leg: LegId) -> LegState {
        LegState { held_by_swing: true, ..state(leg, LegPhase::Stance) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_rule_is_known_by_its_name_and_numbered_in_order() {
        for (i, rule) in Rule::ALL.into_iter().enumerate() {
            assert_eq!(rule.number(), i + 1);
            assert_eq!(rule.name().parse::<Rule>(), Ok(rule));
            assert!(!rule.summary().is_empty());
            assert!(RuleSwitches::ALL_ON.is_on(rule) && !RuleSwitches::ALL_ON.without(rule).is_on(rule));
            assert_eq!(RuleSwitches::ALL_ON.without(rule).with(rule, true), RuleSwitches::ALL_ON);
        }
    }

    #[test]
    fn rules_are_switched_off_by_name() {
        let switches = RuleSwitches::all_on_except("search-inhibition, load-seeking").unwrap();
        assert!(!switches.is_on(Rule::SearchInhibition) && !switches.is_on(Rule::LoadSeeking) && switches.is_on(Rule::Inhibition));
        assert_eq!(switches.disabled(), "search-inhibition,load-seeking");
        assert_eq!(RuleSwitches::all_on_except("").unwrap(), RuleSwitches::ALL_ON);
        assert!(RuleSwitches::all_on_except("rule-9").unwrap_err().to_string().contains("allowed are inhibition"));
    }
}

//! The recorder's view of a multi-process run: every topic read, and the messages put
//! together tick by tick. Which agents' messages a tick must hold is physics' decision (its
//! down windows); a tick is complete once physics has moved past it (so every decision
//! about it is known) and every agent that took part has sent its state and command.

use std::collections::BTreeMap;

use runtime::bus::{self, BusError, Node, Sub};
use schemas::{AgentId, BodyCommand, BodyState, LegCommand, LegId, LegSensors, LegState, Liveness, Namespace};

use crate::tick::TickMessages;

/// The supervisor's subscriptions: every topic of the run.
pub struct Subscriptions {
    sensors: Vec<Sub<LegSensors>>,
    states: Vec<Sub<LegState>>,
    commands: Vec<Sub<LegCommand>>,
    body_state: Sub<BodyState>,
    body_command: Sub<BodyCommand>,
}

impl Subscriptions {
    pub fn new(node: &Node, ns: &Namespace) -> Result<Subscriptions, BusError> {
        Ok(Subscriptions {
            sensors: each_leg(node, |l| ns.leg_sensors(l))?,
            states: each_leg(node, |l| ns.leg_state(l))?,
            commands: each_leg(node, |l| ns.leg_command(l))?,
            body_state: bus::subscriber(node, &ns.body_state())?,
            body_command: bus::subscriber(node, &ns.body_command())?,
        })
    }

    pub fn read_into(&self, assembler: &mut Assembler) -> Result<(), BusError> {
        for leg in 0..6 {
            for m in bus::drain(&self.sensors[leg])? {
                assembler.sensors.entry(m.stamp.tick).or_default()[leg] = Some(m);
            }
            for m in bus::drain(&self.states[leg])? {
                assembler.states.entry(m.stamp.tick).or_default()[leg] = Some(m);
            }
            for m in bus::drain(&self.commands[leg])? {
                assembler.commands.entry(m.stamp.tick).or_default()[leg] = Some(m);
            }
        }
        for m in bus::drain(&self.body_state)? {
            assembler.body_states.insert(m.stamp.tick, m);
        }
        for m in bus::drain(&self.body_command)? {
            assembler.body_commands.insert(m.stamp.tick, m);
        }
        Ok(())
    }
}

fn each_leg<T: iceoryx2::prelude::ZeroCopySend + std::fmt::Debug + 'static>(
    node: &Node,
    name: impl Fn(LegId) -> String,
) -> Result<Vec<Sub<T>>, BusError> {
    LegId::ALL.iter().map(|&leg| bus::subscriber(node, &name(leg))).collect()
}

/// Whether `leg`'s message is among a tick's.
fn has<T>(legs: Option<&[Option<T>; 6]>, leg: LegId) -> bool {
    legs.is_some_and(|l| l[leg.index()].is_some())
}

/// Only the messages of legs that took part.
fn only_up<T: Copy>(legs: [Option<T>; 6], up: impl Fn(LegId) -> bool) -> [Option<T>; 6] {
    std::array::from_fn(|i| legs[i].filter(|_| up(LegId::ALL[i])))
}

/// A message a tick is waiting for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Part {
    BodyState,
    BodyCommand,
    Sensors(LegId),
    State(LegId),
    Command(LegId),
}

impl std::fmt::Display for Part {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Part::BodyState => f.write_str("the body state"),
            Part::BodyCommand => f.write_str("the body command"),
            Part::Sensors(leg) => write!(f, "{leg}'s sensors"),
            Part::State(leg) => write!(f, "{leg}'s state"),
            Part::Command(leg) => write!(f, "{leg}'s command"),
        }
    }
}

/// Messages of ticks not yet complete.
#[derive(Default)]
pub struct Assembler {
    sensors: BTreeMap<u64, [Option<LegSensors>; 6]>,
    states: BTreeMap<u64, [Option<LegState>; 6]>,
    commands: BTreeMap<u64, [Option<LegCommand>; 6]>,
    body_states: BTreeMap<u64, BodyState>,
    body_commands: BTreeMap<u64, BodyCommand>,
}

impl Assembler {
    /// Physics has published the next tick (or has finished): every note about `tick` is out.
    fn physics_moved_past(&self, tick: u64, physics_finished: bool) -> bool {
        physics_finished || self.body_states.contains_key(&(tick + 1))
    }

    /// All messages of `tick`, if they are all in. Messages of an agent that physics took
    /// down for this tick are dropped (a late answer of a hung agent).
    pub fn take(&mut self, tick: u64, liveness: &Liveness, physics_finished: bool) -> Option<TickMessages> {
        if !self.physics_moved_past(tick, physics_finished) {
            return None;
        }
        if self.lacking(tick, liveness).next().is_some() {
            return None;
        }
        let leg_up = |leg: LegId| liveness.is_up(AgentId::Leg(leg), tick);
        let body_up = liveness.is_up(AgentId::Body, tick);
        let messages = TickMessages {
            tick,
            sensors: self.sensors.remove(&tick)?.map(Option::unwrap),
            leg_states: only_up(self.states.remove(&tick).unwrap_or_default(), leg_up),
            leg_commands: only_up(self.commands.remove(&tick).unwrap_or_default(), leg_up),
            body_state: self.body_states.remove(&tick)?,
            body_command: self.body_commands.remove(&tick).filter(|_| body_up),
            // The supervisor adds its own when it publishes it.
            health: None,
        };
        self.forget_up_to(tick);
        Some(messages)
    }

    /// The messages `tick` still lacks to be complete: the body state and every leg's
    /// sensors always, a state and a command of every leg and a command of the body that
    /// took part.
    pub fn lacking<'a>(&'a self, tick: u64, liveness: &'a Liveness) -> impl Iterator<Item = Part> + 'a {
        let body = [
            (!self.body_states.contains_key(&tick)).then_some(Part::BodyState),
            (liveness.is_up(AgentId::Body, tick) && !self.body_commands.contains_key(&tick)).then_some(Part::BodyCommand),
        ];
        let legs = LegId::ALL.into_iter().flat_map(move |leg| {
            let up = liveness.is_up(AgentId::Leg(leg), tick);
            [
                (!has(self.sensors.get(&tick), leg)).then_some(Part::Sensors(leg)),
                (up && !has(self.states.get(&tick), leg)).then_some(Part::State(leg)),
                (up && !has(self.commands.get(&tick), leg)).then_some(Part::Command(leg)),
            ]
        });
        body.into_iter().chain(legs).flatten()
    }

    /// Drop what is left of ticks already taken (late messages of agents that were down).
    fn forget_up_to(&mut self, tick: u64) {
        fn keep_after<T>(map: &mut BTreeMap<u64, T>, tick: u64) {
            while map.first_key_value().is_some_and(|(&t, _)| t <= tick) {
                map.pop_first();
            }
        }
        keep_after(&mut self.states, tick);
        keep_after(&mut self.commands, tick);
        keep_after(&mut self.body_commands, tick);
    }
}

#[cfg(test)]
mod tests {
    use schemas::DownCause;

    use super::*;

    /// Tick 0 with every message but L2's state and command.
    fn all_but_l2() -> Assembler {
        let mut assembler = Assembler::default();
        assembler.sensors.insert(0, [Some(LegSensors::default()); 6]);
        let mut states = [Some(LegState::default()); 6];
        states[LegId::L2.index()] = None;
        assembler.states.insert(0, states);
        let mut commands = [Some(LegCommand::default()); 6];
        commands[LegId::L2.index()] = None;
        assembler.commands.insert(0, commands);
        assembler.body_states.insert(0, BodyState::default());
        assembler.body_states.insert(1, BodyState::default());
        assembler.body_commands.insert(0, BodyCommand::default());
        assembler
    }

    #[test]
    fn a_tick_waits_for_the_messages_of_every_leg_that_took_part_and_says_which_it_lacks() {
        let mut assembler = all_but_l2();
        let liveness = Liveness::new();
        let lacking: Vec<String> = assembler.lacking(0, &liveness).map(|p| p.to_string()).collect();
        assert_eq!(lacking, ["L2's state", "L2's command"]);
        assert!(assembler.take(0, &liveness, false).is_none());

        let mut l2_down = Liveness::new();
        l2_down.mark_down(AgentId::Leg(LegId::L2), 0, None, DownCause::Dead);
        assert_eq!(assembler.lacking(0, &l2_down).count(), 0);
        let tick = assembler.take(0, &l2_down, false).expect("complete without the leg that was down");
        assert_eq!(tick.leg_states[LegId::L2.index()], None);
    }
}

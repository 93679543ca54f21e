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

/// Whether every leg that took part sent its message.
fn all_in<T>(legs: Option<&[Option<T>; 6]>, up: impl Fn(LegId) -> bool) -> bool {
    LegId::ALL.iter().all(|&leg| !up(leg) || legs.is_some_and(|l| l[leg.index()].is_some()))
}

/// Only the messages of legs that took part.
fn only_up<T: Copy>(legs: [Option<T>; 6], up: impl Fn(LegId) -> bool) -> [Option<T>; 6] {
    std::array::from_fn(|i| legs[i].filter(|_| up(LegId::ALL[i])))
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
        let leg_up = |leg: LegId| liveness.is_up(AgentId::Leg(leg), tick);
        let body_up = liveness.is_up(AgentId::Body, tick);
        let complete = self.sensors.get(&tick)?.iter().all(Option::is_some)
            && self.body_states.contains_key(&tick)
            && all_in(self.states.get(&tick), leg_up)
            && all_in(self.commands.get(&tick), leg_up)
            && (!body_up || self.body_commands.contains_key(&tick));
        if !complete {
            return None;
        }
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

    /// What `tick` still lacks to be complete (for an error: the run ended without it).
    pub fn missing(&self, tick: u64, liveness: &Liveness) -> Vec<String> {
        let mut missing = Vec::new();
        let mut lacks = |has: bool, what: String| {
            if !has {
                missing.push(what);
            }
        };
        lacks(self.body_states.contains_key(&tick), "the body state".into());
        lacks(!liveness.is_up(AgentId::Body, tick) || self.body_commands.contains_key(&tick), "the body command".into());
        for leg in LegId::ALL {
            let i = leg.index();
            lacks(self.sensors.get(&tick).is_some_and(|s| s[i].is_some()), format!("{leg}'s sensors"));
            if liveness.is_up(AgentId::Leg(leg), tick) {
                lacks(self.states.get(&tick).is_some_and(|s| s[i].is_some()), format!("{leg}'s state"));
                lacks(self.commands.get(&tick).is_some_and(|c| c[i].is_some()), format!("{leg}'s command"));
            }
        }
        missing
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

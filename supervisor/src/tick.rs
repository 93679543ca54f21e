//! One control tick's messages, the unit every layer above works in: the runners produce
//! them, the observers record and serve them, the analysis measures them.

use schemas::{BodyCommand, BodyState, Health, LegCommand, LegSensors, LegState};

/// Messages every tick holds whoever is down: six legs' sensors and the body state.
const ALWAYS_PRESENT: u64 = 7;

/// Every message of one control tick, as the bus would carry it. An agent that is down in
/// this tick sent nothing: `None`.
#[derive(Debug, Clone, Copy)]
pub struct TickMessages {
    pub tick: u64,
    pub sensors: [LegSensors; 6],
    pub body_state: BodyState,
    pub body_command: Option<BodyCommand>,
    pub leg_states: [Option<LegState>; 6],
    pub leg_commands: [Option<LegCommand>; 6],
    /// The supervisor's health message of this tick (`None` only in a recording made
    /// without it). Not counted in [`TickMessages::message_count`]: the agents' messages.
    pub health: Option<Health>,
}

impl TickMessages {
    /// Tick `tick` of a robot at rest at the origin, upright, that nobody commands (for unit
    /// tests).
    #[cfg(test)]
    pub(crate) fn at_rest(tick: u64) -> TickMessages {
        TickMessages {
            tick,
            sensors: Default::default(),
            body_state: schemas::BodyState { orientation: [0.0, 0.0, 0.0, 1.0], ..schemas::BodyState::default() },
            body_command: None,
            leg_states: [None; 6],
            leg_commands: [None; 6],
            health: None,
        }
    }

    /// How many messages the tick holds.
    pub fn message_count(&self) -> u64 {
        let present = |n: usize| n as u64;
        ALWAYS_PRESENT
            + present(self.leg_states.iter().flatten().count())
            + present(self.leg_commands.iter().flatten().count())
            + u64::from(self.body_command.is_some())
    }
}

/// How many messages a tick must hold when `legs_up` legs (a state and a command each) and,
/// if `body_up`, the body (a command) take part.
pub fn expected_message_count(legs_up: usize, body_up: bool) -> u64 {
    ALWAYS_PRESENT + 2 * legs_up as u64 + u64::from(body_up)
}

/// A tick with every message there (all defaults), for tests.
#[cfg(test)]
pub(crate) fn every_message_of(tick: u64) -> TickMessages {
    TickMessages {
        tick,
        sensors: [LegSensors::default(); 6],
        body_state: BodyState::default(),
        body_command: Some(BodyCommand::default()),
        leg_states: [Some(LegState::default()); 6],
        leg_commands: [Some(LegCommand::default()); 6],
        health: Some(Health::default()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_full_tick_holds_what_is_expected_of_it() {
        let full = every_message_of(3);
        assert_eq!(full.message_count(), expected_message_count(6, true));
        let body_and_l1_down = TickMessages {
            body_command: None,
            leg_states: {
                let mut s = full.leg_states;
                s[0] = None;
                s
            },
            leg_commands: {
                let mut c = full.leg_commands;
                c[0] = None;
                c
            },
            ..full
        };
        assert_eq!(body_and_l1_down.message_count(), expected_message_count(5, false));
    }
}

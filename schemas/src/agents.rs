//! The agents a supervisor restarts: the six legs and the body agent. Physics is the world
//! and the clock, the supervisor is the supervisor: neither is restartable.

use std::fmt;
use std::str::FromStr;

use crate::legs::LegId;

/// A restartable agent. Its index (legs 0..5 by [`LegId::index`], the body 6) is the one
/// used in event ids, bit masks and per-agent arrays.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum AgentId {
    Leg(LegId),
    Body,
}

impl AgentId {
    pub const COUNT: usize = 7;
    pub const BODY_INDEX: usize = 6;

    pub const ALL: [AgentId; 7] = [
        AgentId::Leg(LegId::L1),
        AgentId::Leg(LegId::L2),
        AgentId::Leg(LegId::L3),
        AgentId::Leg(LegId::R1),
        AgentId::Leg(LegId::R2),
        AgentId::Leg(LegId::R3),
        AgentId::Body,
    ];

    pub fn index(self) -> usize {
        match self {
            AgentId::Leg(leg) => leg.index(),
            AgentId::Body => Self::BODY_INDEX,
        }
    }

    pub fn from_index(index: usize) -> Option<AgentId> {
        AgentId::ALL.get(index).copied()
    }

    /// This agent's bit in an agent mask.
    pub fn bit(self) -> u8 {
        1 << self.index()
    }

    /// The agents whose bits are set in `mask`.
    pub fn in_mask(mask: u8) -> impl Iterator<Item = AgentId> {
        AgentId::ALL.into_iter().filter(move |a| mask & a.bit() != 0)
    }

    /// The name of this agent's iceoryx2 node in a run (`leg-L2`, `body`): physics finds an
    /// agent's process by it.
    pub fn node_name(self) -> String {
        match self {
            AgentId::Leg(leg) => format!("leg-{leg}"),
            AgentId::Body => "body".to_string(),
        }
    }

    /// The process name the supervisor gives this agent (`leg-agent L2`, `body-agent`).
    pub fn process_name(self) -> String {
        match self {
            AgentId::Leg(leg) => format!("leg-agent {leg}"),
            AgentId::Body => "body-agent".to_string(),
        }
    }
}

impl fmt::Display for AgentId {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            AgentId::Leg(leg) => write!(f, "{leg}"),
            AgentId::Body => f.write_str("body"),
        }
    }
}

/// A name that is no restartable agent, and why.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum AgentParseError {
    #[error("physics is the world and the clock: killing it ends the run, it is not a fault to heal")]
    Physics,
    #[error("the supervisor is what heals the others: kill its process to test that its children die with it")]
    Supervisor,
    #[error("unknown agent {0:?}: allowed are L1, L2, L3, R1, R2, R3 and body")]
    Unknown(String),
}

impl FromStr for AgentId {
    type Err = AgentParseError;

    /// `L1` ... `R3` or `body`; physics and the supervisor are refused with the reason.
    fn from_str(text: &str) -> Result<Self, Self::Err> {
        match text {
            "body" => Ok(AgentId::Body),
            "physics" => Err(AgentParseError::Physics),
            "supervisor" => Err(AgentParseError::Supervisor),
            other => other.parse::<LegId>().map(AgentId::Leg).map_err(|_| AgentParseError::Unknown(other.to_string())),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn agents_round_trip_through_their_names_and_indices() {
        for (i, agent) in AgentId::ALL.into_iter().enumerate() {
            assert_eq!(agent.index(), i);
            assert_eq!(AgentId::from_index(i), Some(agent));
            assert_eq!(agent.to_string().parse::<AgentId>(), Ok(agent));
        }
        let mask = AgentId::Body.bit() | AgentId::Leg(LegId::L2).bit();
        assert_eq!(AgentId::in_mask(mask).collect::<Vec<_>>(), [AgentId::Leg(LegId::L2), AgentId::Body]);
    }

    #[test]
    fn physics_and_the_supervisor_are_no_fault_targets() {
        assert!("physics".parse::<AgentId>().unwrap_err().to_string().contains("clock"));
        assert!("supervisor".parse::<AgentId>().unwrap_err().to_string().contains("children"));
        assert!("L7".parse::<AgentId>().unwrap_err().to_string().contains("allowed are"));
    }
}

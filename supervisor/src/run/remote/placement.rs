//! Where each agent runs: `--place L1,L2,L3@tcp/HOST:PORT` (repeatable) puts those agents
//! (legs, or the body) on the host daemon listening there; every other agent, physics and
//! the supervisor stay on this machine.

use std::fmt;

use schemas::AgentId;

/// One `--place` value: agents and the endpoint of the host daemon that runs them.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct HostPlacement {
    pub agents: Vec<AgentId>,
    /// A Zenoh endpoint, `tcp/HOST:PORT`.
    pub endpoint: String,
}

/// Every agent's host: the placements given; all else is local.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Placement {
    pub hosts: Vec<HostPlacement>,
    pub on_host_loss: HostLossPolicy,
    /// Zenoh's own JSON5 configuration for the supervisor's sessions (TLS, authentication),
    /// if any.
    pub zenoh_config: Option<String>,
}

/// What a run does when a host daemon vanishes (its liveliness token is dropped: the daemon
/// died, or the link was cut) and its agents with it.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum HostLossPolicy {
    /// Restart its agents on this machine (each counts against the restart intensity).
    #[default]
    RestartHere,
    /// Stop the run with an error naming the host.
    Stop,
}

impl std::str::FromStr for HostLossPolicy {
    type Err = String;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        match text {
            "restart-here" => Ok(HostLossPolicy::RestartHere),
            "stop" => Ok(HostLossPolicy::Stop),
            other => Err(format!("unknown host-loss policy {other:?}: allowed are restart-here, stop")),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum PlacementError {
    #[error("--place {0:?}: expected AGENTS@ENDPOINT, e.g. L1,L2,L3@tcp/192.0.2.7:7447")]
    Shape(String),
    #[error(
        "--place {value:?}: {what:?} cannot be placed: allowed are L1, L2, L3, R1, R2, R3 and body (physics and the supervisor stay together here)"
    )]
    NotAnAgent { value: String, what: String },
    #[error("--place {value:?}: endpoint {endpoint:?} is not tcp/HOST:PORT (only the TCP transport is built in)")]
    Endpoint { value: String, endpoint: String },
    #[error("--place: {agent} is placed twice")]
    Twice { agent: AgentId },
}

impl Placement {
    /// Where `agent` runs: its host, or `None` for this machine.
    pub fn host_of(&self, agent: AgentId) -> Option<&HostPlacement> {
        self.hosts.iter().find(|h| h.agents.contains(&agent))
    }

    pub fn is_local(&self) -> bool {
        self.hosts.is_empty()
    }

    /// The placement of every `--place` value given.
    pub fn parse_all(values: &[String], on_host_loss: HostLossPolicy) -> Result<Placement, PlacementError> {
        let mut placement = Placement { hosts: Vec::new(), on_host_loss, zenoh_config: None };
        for value in values {
            let host = HostPlacement::parse(value)?;
            if let Some(&agent) = host.agents.iter().find(|&&agent| placement.host_of(agent).is_some()) {
                return Err(PlacementError::Twice { agent });
            }
            placement.hosts.push(host);
        }
        Ok(placement)
    }
}

impl HostPlacement {
    fn parse(value: &str) -> Result<HostPlacement, PlacementError> {
        let (agents, endpoint) = value.split_once('@').ok_or_else(|| PlacementError::Shape(value.to_string()))?;
        let agents = agents
            .split(',')
            .map(|name| name.trim().parse::<AgentId>().map_err(|_| PlacementError::NotAnAgent { value: value.into(), what: name.into() }))
            .collect::<Result<Vec<_>, _>>()?;
        if !is_tcp_endpoint(endpoint) {
            return Err(PlacementError::Endpoint { value: value.into(), endpoint: endpoint.into() });
        }
        if let Some(&agent) = agents.iter().enumerate().find(|(i, agent)| agents[..*i].contains(agent)).map(|(_, agent)| agent) {
            return Err(PlacementError::Twice { agent });
        }
        Ok(HostPlacement { agents, endpoint: endpoint.to_string() })
    }
}

/// Whether `endpoint` is a Zenoh TCP endpoint, `tcp/HOST:PORT` (the only transport built in).
pub fn is_tcp_endpoint(endpoint: &str) -> bool {
    let address = endpoint.strip_prefix("tcp/").and_then(|address| address.rsplit_once(':'));
    address.is_some_and(|(host, port)| !host.is_empty() && port.parse::<u16>().is_ok())
}

impl fmt::Display for HostPlacement {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let agents: Vec<String> = self.agents.iter().map(|a| a.to_string()).collect();
        write!(f, "{}@{}", agents.join(","), self.endpoint)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn agents_go_to_the_endpoint_named_after_the_at() {
        let placement = Placement::parse_all(&["L1,L2,body@tcp/127.0.0.1:7447".into()], HostLossPolicy::Stop).unwrap();
        assert_eq!(placement.host_of(AgentId::Leg(schemas::LegId::L2)).unwrap().endpoint, "tcp/127.0.0.1:7447");
        assert!(placement.host_of(AgentId::Body).is_some());
        assert!(placement.host_of(AgentId::Leg(schemas::LegId::R1)).is_none());
        assert_eq!(placement.hosts[0].to_string(), "L1,L2,body@tcp/127.0.0.1:7447");
    }

    #[test]
    fn bad_placements_name_what_is_wrong() {
        let error = |v: &[&str]| {
            Placement::parse_all(&v.iter().map(|s| s.to_string()).collect::<Vec<_>>(), HostLossPolicy::default()).unwrap_err().to_string()
        };
        assert!(error(&["L1"]).contains("expected AGENTS@ENDPOINT"));
        assert!(error(&["physics@tcp/h:1"]).contains("\"physics\" cannot be placed"));
        assert!(error(&["L1@udp/h:1"]).contains("not tcp/HOST:PORT"));
        assert!(error(&["L1@tcp/h:port"]).contains("not tcp/HOST:PORT"));
        assert!(error(&["L1,L1@tcp/h:1"]).contains("L1 is placed twice"));
        assert!(error(&["L1@tcp/h:1", "L2,L1@tcp/g:2"]).contains("L1 is placed twice"));
    }
}

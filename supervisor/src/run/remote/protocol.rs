//! What a supervisor and a host daemon say to each other over Zenoh (JSON payloads):
//! requests to the host's queryable, the host's reports of its agents' exits, and the two
//! liveliness tokens by which each knows the other is there.

use runtime::bus::RunPaths;
use runtime::launch::AgentLaunch;
use schemas::clock::UnknownClock;
use serde::{Deserialize, Serialize};

/// The host daemon's queryable: every [`Request`].
pub const REQUESTS: &str = "hexapod/host/request";
/// The liveliness token of a host daemon: `hexapod/host/alive/<name>`.
pub const HOST_TOKENS: &str = "hexapod/host/alive/*";

pub fn host_token(name: &str) -> String {
    format!("hexapod/host/alive/{name}")
}

/// The liveliness token a supervisor holds while its run lives.
pub fn supervisor_token(run: &str) -> String {
    format!("hexapod/{run}/supervisor")
}
pub const SUPERVISOR_TOKENS: &str = "hexapod/*/supervisor";

/// The run whose supervisor holds the token `key`.
pub fn run_of_supervisor_token(key: &str) -> Option<&str> {
    key.strip_prefix("hexapod/")?.strip_suffix("/supervisor")
}

/// Where a host reports the exits of a run's agents ([`Exited`]).
pub fn exits(run: &str) -> String {
    format!("hexapod/{run}/host/exited")
}

/// A supervisor's request to a host daemon.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "request", rename_all = "snake_case")]
pub enum Request {
    /// Prepare to run agents of `run`: its robot description, and which agents (`L2`,
    /// `body`) will run here (the bridge relays what they read and write).
    Open { run: String, robot_toml: String, agents: Vec<String> },
    /// Start an agent binary with the run's launch arguments (the host puts in its own
    /// namespace and directory) and the agent's own (`extra`).
    Spawn { run: String, agent: String, binary: String, launch: Launch, extra: Vec<String> },
    /// Send `signal` (its number) to the agent's process `pid`.
    Signal { run: String, agent: String, pid: u32, signal: i32 },
    /// Stop every agent of the run, hand back its agents' latency histograms, and remove
    /// what it left.
    Close { run: String },
}

/// An agent's launch arguments without the run's place, which differs on every host
/// (`runtime::launch::AgentLaunch` less namespace and directory).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Launch {
    pub ticks: u64,
    pub clock: String,
    pub incarnation: u32,
    pub join_tick: u64,
}

impl Launch {
    pub fn of(launch: &AgentLaunch) -> Launch {
        Launch { ticks: launch.ticks, clock: launch.clock.as_str().into(), incarnation: launch.incarnation, join_tick: launch.join_tick }
    }

    /// The full launch arguments for the run's part at `paths`.
    pub fn at(&self, paths: &RunPaths) -> Result<AgentLaunch, UnknownClock> {
        Ok(AgentLaunch {
            namespace: paths.namespace.to_string(),
            run_dir: paths.dir.clone(),
            ticks: self.ticks,
            clock: self.clock.parse()?,
            incarnation: self.incarnation,
            join_tick: self.join_tick,
        })
    }
}

/// A host daemon's answer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "reply", rename_all = "snake_case")]
pub enum Reply {
    Opened {
        host: String,
    },
    Spawned {
        pid: u32,
    },
    /// The run's agents' latency histogram files (`runtime::latency`), by file name.
    Closed {
        latency_files: std::collections::BTreeMap<String, Vec<u8>>,
    },
    Done,
    Refused {
        why: String,
    },
}

/// An agent of a run on a host has exited (and was reaped there).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Exited {
    pub agent: String,
    pub pid: u32,
    /// The raw wait status (`std::os::unix::process::ExitStatusExt::into_raw`).
    pub wait_status: i32,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn requests_and_replies_read_back_as_written() {
        let request = Request::Signal { run: "r1".into(), agent: "leg-agent L2".into(), pid: 42, signal: 9 };
        let text = serde_json::to_string(&request).unwrap();
        assert!(text.contains("\"request\":\"signal\""), "{text}");
        assert_eq!(serde_json::from_str::<Request>(&text).unwrap(), request);
        let reply = Reply::Refused { why: "no such run".into() };
        assert_eq!(serde_json::from_str::<Reply>(&serde_json::to_string(&reply).unwrap()).unwrap(), reply);
    }

    #[test]
    fn a_supervisor_token_names_its_run() {
        assert_eq!(run_of_supervisor_token(&supervisor_token("r12-345")), Some("r12-345"));
        assert_eq!(run_of_supervisor_token("hexapod/host/alive/b-1"), None);
    }
}

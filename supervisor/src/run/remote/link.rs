//! A supervisor's handle on one host daemon: its own Zenoh session connected only to that
//! host, the home side of the bridge for the legs placed there, the run's liveliness token
//! (the host stops its agents when it goes), and the requests that start and signal agents
//! there. The host's reports of exits and its own disappearance come back through the
//! callbacks given to [`HostLink::open`].

use std::time::Duration;

use runtime::bus::RunPaths;
use runtime::launch::AgentLaunch;
use zenoh::Wait;

use super::bridge::{Bridge, BridgeError, BridgeSpec, Side};
use super::placement::HostPlacement;
use super::protocol::{self, Exited, Reply, Request};
use super::{SessionError, without_location};

/// How long a request to a host may take to be answered.
const REQUEST_TIMEOUT: Duration = Duration::from_secs(10);

/// Why a request to a host daemon got no answer that could be read.
#[derive(Debug, thiserror::Error)]
pub enum RequestError {
    #[error("cannot send a request to {at}: {}", without_location(.source))]
    Send { at: String, source: zenoh::Error },
    /// The query ended without a reply.
    #[error("no host daemon answered at {at} within {seconds} s")]
    NoAnswer { at: String, seconds: u64 },
    /// Zenoh's error reply (e.g. `Timeout`), its payload as text.
    #[error("the request to {at} failed: {reason}")]
    Failed { at: String, reason: String },
    #[error("{at}: unreadable answer: {source}")]
    Decode { at: String, source: serde_json::Error },
}

/// Why a host could not be linked to the run.
#[derive(Debug, thiserror::Error)]
pub enum OpenError {
    #[error("no host daemon reachable at {endpoint} (is `hexapod host --listen {endpoint}` running there?): {source}")]
    Unreachable { endpoint: String, source: SessionError },
    /// The run's liveliness token, or a subscriber of the host's exits or of its token.
    #[error("{at}: cannot declare the {what}: {}", without_location(.source))]
    Declare { at: String, what: &'static str, source: zenoh::Error },
    #[error("bridge to {at}: {source}")]
    Bridge { at: String, source: BridgeError },
    #[error(transparent)]
    Request(#[from] RequestError),
    #[error("host at {at} refused to open the run: {reason}")]
    Refused { at: String, reason: String },
    #[error("host at {at} answered {reply:?} to opening the run")]
    Unexpected { at: String, reply: Reply },
}

/// Why a host did not start an agent.
#[derive(Debug, thiserror::Error)]
pub enum SpawnError {
    #[error("cannot ask host {host} to start {agent}: {source}")]
    Request { host: String, agent: String, source: RequestError },
    #[error("host {host} did not start {agent}: {reason}")]
    Refused { host: String, agent: String, reason: String },
    #[error("host {host} did not start {agent}: it answered {reply:?}")]
    Unexpected { host: String, agent: String, reply: Reply },
}

/// Why a host did not signal an agent.
#[derive(Debug, thiserror::Error)]
pub enum SignalError {
    #[error("cannot ask host {host} to signal {agent}: {source}")]
    Request { host: String, agent: String, source: RequestError },
    #[error("host {host} did not signal {agent}: {reason}")]
    Refused { host: String, agent: String, reason: String },
    #[error("host {host} did not signal {agent}: it answered {reply:?}")]
    Unexpected { host: String, agent: String, reply: Reply },
}

/// How the supervisor hears from a host.
pub struct HostCallbacks {
    pub exited: Box<dyn Fn(Exited) + Send + Sync>,
    /// The host's liveliness token went away (the daemon died or the link was cut).
    pub lost: Box<dyn Fn() + Send + Sync>,
}

impl std::fmt::Debug for HostCallbacks {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("HostCallbacks")
    }
}

/// One host daemon serving part of a run.
pub struct HostLink {
    pub placement: HostPlacement,
    /// The name the host gave itself (machine and daemon pid).
    pub host: String,
    run: String,
    /// Where the run keeps its processes' latency histograms (the host's are copied there).
    latency_dir: std::path::PathBuf,
    session: zenoh::Session,
    bridge: Option<Bridge>,
    _token: zenoh::liveliness::LivelinessToken,
    _exits: zenoh::pubsub::Subscriber<()>,
    _watch: zenoh::pubsub::Subscriber<()>,
}

impl std::fmt::Debug for HostLink {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "HostLink({} at {})", self.host, self.placement.endpoint)
    }
}

impl HostLink {
    /// Connect to the host, start the home side of the bridge, and ask the host to prepare
    /// the run (its side of the bridge is up when it answers).
    pub fn open(
        run: &RunPaths,
        robot_toml: String,
        placement: &HostPlacement,
        zenoh_config: Option<&str>,
        callbacks: HostCallbacks,
    ) -> Result<HostLink, OpenError> {
        let session = super::open_session(zenoh_config, &[], std::slice::from_ref(&placement.endpoint))
            .map_err(|source| OpenError::Unreachable { endpoint: placement.endpoint.clone(), source })?;
        let name = run.namespace.to_string();
        let at = &placement.endpoint;
        let declare = |what| move |source| OpenError::Declare { at: at.clone(), what, source };
        let _token =
            session.liveliness().declare_token(protocol::supervisor_token(&name)).wait().map_err(declare("run's liveliness token"))?;
        let bridge = Bridge::start(
            BridgeSpec { run: run.namespace.clone(), local: run.clone(), away: placement.agents.clone(), side: Side::Home },
            session.clone(),
        )
        .map_err(|source| OpenError::Bridge { at: at.clone(), source })?;
        let agents = placement.agents.iter().map(|a| a.to_string()).collect();
        let host = match request(&session, at, &Request::Open { run: name.clone(), robot_toml, agents })? {
            Reply::Opened { host } => host,
            Reply::Refused { why } => return Err(OpenError::Refused { at: at.clone(), reason: why }),
            reply => return Err(OpenError::Unexpected { at: at.clone(), reply }),
        };
        let exited = callbacks.exited;
        let _exits = session
            .declare_subscriber(protocol::exits(&name))
            .callback(move |sample| {
                if let Ok(exit) = serde_json::from_slice::<Exited>(&sample.payload().to_bytes()) {
                    exited(exit);
                }
            })
            .wait()
            .map_err(declare("subscriber of the host's exits"))?;
        let lost = callbacks.lost;
        let _watch = session
            .liveliness()
            .declare_subscriber(protocol::host_token(&host))
            .callback(move |sample| {
                if sample.kind() == zenoh::sample::SampleKind::Delete {
                    lost();
                }
            })
            .wait()
            .map_err(declare("subscriber of the host's liveliness token"))?;
        let latency_dir = run.latency_dir();
        Ok(HostLink { placement: placement.clone(), host, run: name, latency_dir, session, bridge: Some(bridge), _token, _exits, _watch })
    }

    /// Start `binary` (an agent) on the host; its pid there.
    pub fn spawn(&self, agent: &str, binary: &str, launch: &AgentLaunch, extra: Vec<String>) -> Result<u32, SpawnError> {
        let spawn = Request::Spawn {
            run: self.run.clone(),
            agent: agent.to_string(),
            binary: binary.to_string(),
            launch: protocol::Launch::of(launch),
            extra,
        };
        let (host, agent) = (self.host.clone(), agent.to_string());
        match request(&self.session, &self.placement.endpoint, &spawn) {
            Ok(Reply::Spawned { pid }) => Ok(pid),
            Ok(Reply::Refused { why }) => Err(SpawnError::Refused { host, agent, reason: why }),
            Ok(reply) => Err(SpawnError::Unexpected { host, agent, reply }),
            Err(source) => Err(SpawnError::Request { host, agent, source }),
        }
    }

    /// Send `signal` to the agent's process on the host.
    pub fn signal(&self, agent: &str, pid: u32, signal: nix::sys::signal::Signal) -> Result<(), SignalError> {
        let request_signal = Request::Signal { run: self.run.clone(), agent: agent.to_string(), pid, signal: signal as i32 };
        let (host, agent) = (self.host.clone(), agent.to_string());
        match request(&self.session, &self.placement.endpoint, &request_signal) {
            Ok(Reply::Done) => Ok(()),
            Ok(Reply::Refused { why }) => Err(SignalError::Refused { host, agent, reason: why }),
            Ok(reply) => Err(SignalError::Unexpected { host, agent, reply }),
            Err(source) => Err(SignalError::Request { host, agent, source }),
        }
    }

    /// The host is gone: stop the bridge (its ports in this root go with it).
    pub fn abandon(&mut self) {
        if let Some(bridge) = self.bridge.take() {
            let _ = bridge.stop();
        }
    }

    /// Ask the host to stop the run's agents and remove what they left (their latency
    /// histograms are copied into the run's), then stop the bridge. Best effort: the host
    /// also does this when the supervisor's token goes.
    pub fn close(mut self) {
        if let Ok(Reply::Closed { latency_files }) =
            request(&self.session, &self.placement.endpoint, &Request::Close { run: self.run.clone() })
        {
            let _ = std::fs::create_dir_all(&self.latency_dir);
            for (name, bytes) in latency_files {
                // File names come from the host: keep only plain names.
                if !name.contains('/') && name.ends_with(".hdr") {
                    let _ = std::fs::write(self.latency_dir.join(name), bytes);
                }
            }
        }
        if let Some(bridge) = self.bridge.take() {
            let _ = bridge.stop();
        }
        let _ = self.session.close().wait();
    }
}

/// One request, answered by the host's queryable.
fn request(session: &zenoh::Session, at: &str, request: &Request) -> Result<Reply, RequestError> {
    let at = || at.to_string();
    let payload = serde_json::to_vec(request).expect("requests serialise");
    let replies = session
        .get(protocol::REQUESTS)
        .payload(payload)
        .timeout(REQUEST_TIMEOUT)
        .wait()
        .map_err(|source| RequestError::Send { at: at(), source })?;
    let reply = replies.recv().map_err(|_| RequestError::NoAnswer { at: at(), seconds: REQUEST_TIMEOUT.as_secs() })?;
    let sample = reply
        .result()
        .map_err(|e| RequestError::Failed { at: at(), reason: String::from_utf8_lossy(&e.payload().to_bytes()).into_owned() })?;
    serde_json::from_slice(&sample.payload().to_bytes()).map_err(|source| RequestError::Decode { at: at(), source })
}

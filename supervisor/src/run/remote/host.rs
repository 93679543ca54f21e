//! `hexapod host`: the daemon on a machine that runs agents of other machines' runs. It
//! listens only on the endpoints it is given, announces itself with a liveliness token, and
//! answers a supervisor's requests (a queryable): open a run (a private directory and
//! iceoryx2 root of its own, and the away side of the bridge), start and signal its agents,
//! close it. It reaps every agent the moment it exits, removes its dead iceoryx2 node, and
//! reports the exit. When a supervisor's token disappears (it died, or the link was cut) its
//! runs here are closed.

use std::collections::BTreeMap;
use std::os::unix::process::ExitStatusExt;
use std::process::{Command, Stdio};
use std::sync::mpsc::{self, Receiver, Sender};
use std::time::{Duration, Instant};

use nix::errno::Errno;
use nix::sys::signal::{Signal, kill};
use nix::unistd::Pid;
use runtime::bus::{self, BusError, RunPaths};
use schemas::agents::AgentParseError;
use schemas::clock::UnknownClock;
use schemas::services::InvalidNamespace;
use schemas::{AgentId, Namespace};
use zenoh::Wait;

use super::bridge::{Bridge, BridgeError, BridgeSpec, Side};
use super::protocol::{self, Exited, Launch, Reply, Request};
use super::{SessionError, without_location};
use crate::run::multi_process::{self, FindBinaryError};
use crate::run::registry::{self, RegistryError};
use crate::run::stop::StopRequest;

/// What `hexapod host` is given.
#[derive(Debug, Clone)]
pub struct HostOptions {
    /// Zenoh endpoints to listen on (`tcp/0.0.0.0:7447`).
    pub listen: Vec<String>,
    /// Zenoh's own JSON5 configuration (TLS, authentication), if any.
    pub zenoh_config: Option<String>,
}

/// One run's part on this host.
struct HostedRun {
    paths: RunPaths,
    /// For removing the run's dead nodes here.
    node: bus::Node,
    bridge: Bridge,
    /// Running agents: pid -> agent name.
    agents: BTreeMap<u32, String>,
}

/// An agent reaped: its run, name, pid and wait status.
struct Reaped {
    run: String,
    exit: Exited,
}

/// Why `hexapod host` could not serve.
#[derive(Debug, thiserror::Error)]
pub enum ServeError {
    #[error(transparent)]
    Session(#[from] SessionError),
    /// The host's liveliness token, its queryable or its subscriber of supervisors' tokens.
    #[error("cannot declare the host's {what}: {}", without_location(.source))]
    Declare { what: &'static str, source: zenoh::Error },
}

/// Serve until `stop` is set; `on_ready` is told the host's name once it listens.
pub fn serve(options: &HostOptions, stop: &StopRequest, on_ready: impl FnOnce(&str)) -> Result<(), ServeError> {
    registry::clean_stale();
    let session = super::open_session(options.zenoh_config.as_deref(), &options.listen, &[])?;
    let name = format!("{}-{}", hostname(), std::process::id());
    let declare = |what| move |source| ServeError::Declare { what, source };
    let _token = session.liveliness().declare_token(protocol::host_token(&name)).wait().map_err(declare("liveliness token"))?;
    let queryable = session.declare_queryable(protocol::REQUESTS).wait().map_err(declare("queryable of requests"))?;
    let supervisors = session
        .liveliness()
        .declare_subscriber(protocol::SUPERVISOR_TOKENS)
        .wait()
        .map_err(declare("subscriber of supervisors' tokens"))?;
    let (reaped_tx, reaped_rx) = mpsc::channel();
    let mut host = Host { name: name.clone(), session: session.clone(), runs: BTreeMap::new(), reaped_tx, reaped_rx };
    on_ready(&name);
    while stop.requested().is_none() {
        if let Ok(Some(query)) = queryable.recv_timeout(Duration::from_millis(20)) {
            let reply = match query.payload().map(|p| serde_json::from_slice::<Request>(&p.to_bytes())) {
                Some(Ok(request)) => host.handle(request),
                Some(Err(e)) => Reply::Refused { why: format!("unreadable request: {e}") },
                None => Reply::Refused { why: "empty request".into() },
            };
            let payload = serde_json::to_vec(&reply).expect("replies serialise");
            let _ = query.reply(protocol::REQUESTS, payload).wait();
        }
        while let Ok(Some(token)) = supervisors.try_recv() {
            let run = protocol::run_of_supervisor_token(token.key_expr().as_str()).map(str::to_string);
            if let Some(run) = run.filter(|run| token.kind() == zenoh::sample::SampleKind::Delete && host.runs.contains_key(run)) {
                eprintln!("hexapod host: the supervisor of run {run} is gone: closing it");
                host.close(&run);
            }
        }
        host.report_exits();
    }
    let runs: Vec<String> = host.runs.keys().cloned().collect();
    for run in runs {
        host.close(&run);
    }
    Ok(())
}

/// Why this host does not open a run (the supervisor is sent the text).
#[derive(Debug, thiserror::Error)]
enum OpenRefusal {
    #[error("run {run} is already open here")]
    AlreadyOpen { run: String },
    #[error(transparent)]
    Namespace(#[from] InvalidNamespace),
    #[error(transparent)]
    Agent(#[from] AgentParseError),
    #[error(transparent)]
    Registry(#[from] RegistryError),
    #[error("cannot write the robot description: {source}")]
    RobotDescription { source: std::io::Error },
    #[error(transparent)]
    Bus(#[from] BusError),
    #[error(transparent)]
    Bridge(#[from] BridgeError),
}

/// Why this host does not start an agent (the supervisor is sent the text).
#[derive(Debug, thiserror::Error)]
enum SpawnRefusal {
    #[error("run {run} is not open here")]
    NotOpen { run: String },
    #[error("binary {binary:?} is not an agent this host runs (allowed: leg-agent, body-agent)")]
    NotAnAgent { binary: String },
    #[error("clock: {0}")]
    Clock(#[from] UnknownClock),
    #[error(transparent)]
    Binary(#[from] FindBinaryError),
    #[error("cannot start {agent}: {source}")]
    Start { agent: String, source: std::io::Error },
}

/// Why this host does not signal an agent (the supervisor is sent the text).
#[derive(Debug, thiserror::Error)]
enum SignalRefusal {
    #[error("run {run} is not open here")]
    NotOpen { run: String },
    #[error("{agent} (pid {pid}) is not running here")]
    NotRunning { agent: String, pid: u32 },
    #[error("signal {signal}: {source}")]
    NoSuchSignal { signal: i32, source: Errno },
    #[error("cannot signal {agent}: {source}")]
    Kill { agent: String, source: Errno },
}

struct Host {
    name: String,
    session: zenoh::Session,
    runs: BTreeMap<String, HostedRun>,
    reaped_tx: Sender<Reaped>,
    reaped_rx: Receiver<Reaped>,
}

impl Host {
    fn handle(&mut self, request: Request) -> Reply {
        let outcome = match request {
            Request::Open { run, robot_toml, agents } => {
                self.open(&run, &robot_toml, &agents).map(|()| Reply::Opened { host: self.name.clone() }).map_err(|e| e.to_string())
            }
            Request::Spawn { run, agent, binary, launch, extra } => {
                self.spawn(&run, &agent, &binary, &launch, &extra).map(|pid| Reply::Spawned { pid }).map_err(|e| e.to_string())
            }
            Request::Signal { run, agent, pid, signal } => {
                self.signal(&run, &agent, pid, signal).map(|()| Reply::Done).map_err(|e| e.to_string())
            }
            Request::Close { run } => Ok(Reply::Closed { latency_files: self.close(&run) }),
        };
        outcome.unwrap_or_else(|why| Reply::Refused { why })
    }

    fn open(&mut self, run: &str, robot_toml: &str, agents: &[String]) -> Result<(), OpenRefusal> {
        if self.runs.contains_key(run) {
            return Err(OpenRefusal::AlreadyOpen { run: run.to_string() });
        }
        let namespace = Namespace::new(run)?;
        // The local namespace differs from the run's, so that this root's shared memory never
        // shares a name with the run's home root (they may be on one machine).
        let local = Namespace::new(&format!("{run}-h{}", std::process::id()))?;
        let away = agents.iter().map(|a| a.parse::<AgentId>()).collect::<Result<Vec<_>, _>>()?;
        let paths = registry::create_hosted(&local)?;
        let start = || -> Result<HostedRun, OpenRefusal> {
            std::fs::write(paths.robot_config(), robot_toml).map_err(|source| OpenRefusal::RobotDescription { source })?;
            let node = bus::open_node(&paths, "host")?;
            let spec = BridgeSpec { run: namespace, local: paths.clone(), away, side: Side::Away };
            let bridge = Bridge::start(spec, self.session.clone())?;
            Ok(HostedRun { paths: paths.clone(), node, bridge, agents: BTreeMap::new() })
        };
        match start() {
            Ok(hosted) => {
                eprintln!("hexapod host: run {run} opened ({}, in {})", agents.join(", "), paths.dir.display());
                self.runs.insert(run.to_string(), hosted);
                Ok(())
            }
            Err(why) => {
                bus::remove_run_resources(&paths);
                Err(why)
            }
        }
    }

    fn spawn(&mut self, run: &str, agent: &str, binary: &str, launch: &Launch, extra: &[String]) -> Result<u32, SpawnRefusal> {
        let hosted = self.runs.get_mut(run).ok_or_else(|| SpawnRefusal::NotOpen { run: run.to_string() })?;
        if !["leg-agent", "body-agent"].contains(&binary) {
            return Err(SpawnRefusal::NotAnAgent { binary: binary.to_string() });
        }
        let launch = launch.at(&hosted.paths)?;
        let path = multi_process::sibling(binary)?;
        let mut command = Command::new(path);
        command.args(launch.to_args()).args(extra).env(bus::SUPERVISOR_PID_ENV, std::process::id().to_string());
        command.stdin(Stdio::null()).stdout(Stdio::null());
        let mut child = command.spawn().map_err(|source| SpawnRefusal::Start { agent: agent.to_string(), source })?;
        let pid = child.id();
        hosted.agents.insert(pid, agent.to_string());
        let (sender, run, agent) = (self.reaped_tx.clone(), run.to_string(), agent.to_string());
        std::thread::spawn(move || {
            let wait_status = child.wait().map_or(-1, |status| status.into_raw());
            let _ = sender.send(Reaped { run, exit: Exited { agent, pid, wait_status } });
        });
        Ok(pid)
    }

    fn signal(&self, run: &str, agent: &str, pid: u32, signal: i32) -> Result<(), SignalRefusal> {
        let hosted = self.runs.get(run).ok_or_else(|| SignalRefusal::NotOpen { run: run.to_string() })?;
        if hosted.agents.get(&pid).map(String::as_str) != Some(agent) {
            return Err(SignalRefusal::NotRunning { agent: agent.to_string(), pid });
        }
        let signal = Signal::try_from(signal).map_err(|source| SignalRefusal::NoSuchSignal { signal, source })?;
        kill(Pid::from_raw(pid as i32), signal).map_err(|source| SignalRefusal::Kill { agent: agent.to_string(), source })
    }

    /// Every agent reaped so far: its dead node removed, then its exit reported (so a
    /// restarted incarnation never meets its predecessor's ports).
    fn report_exits(&mut self) {
        while let Ok(reaped) = self.reaped_rx.try_recv() {
            self.reaped(reaped);
        }
    }

    fn reaped(&mut self, reaped: Reaped) {
        let Some(hosted) = self.runs.get_mut(&reaped.run) else { return };
        hosted.agents.remove(&reaped.exit.pid);
        bus::remove_dead_nodes(&hosted.node);
        let payload = serde_json::to_vec(&reaped.exit).expect("exits serialise");
        let _ = self.session.put(protocol::exits(&reaped.run), payload).wait();
    }

    /// Stop the run's agents (SIGTERM, SIGKILL after 3 s) and its bridge, and remove its
    /// files; the latency histograms its agents left, by file name.
    fn close(&mut self, run: &str) -> BTreeMap<String, Vec<u8>> {
        let Some(pids) = self.runs.get(run).map(|h| h.agents.keys().copied().collect::<Vec<_>>()) else { return BTreeMap::new() };
        for pid in &pids {
            let _ = kill(Pid::from_raw(*pid as i32), Signal::SIGTERM);
            let _ = kill(Pid::from_raw(*pid as i32), Signal::SIGCONT);
        }
        let started = Instant::now();
        while self.runs.get(run).is_some_and(|h| !h.agents.is_empty()) && started.elapsed() < Duration::from_secs(6) {
            if started.elapsed() > Duration::from_secs(3) {
                for pid in self.runs[run].agents.keys() {
                    let _ = kill(Pid::from_raw(*pid as i32), Signal::SIGKILL);
                }
            }
            if let Ok(reaped) = self.reaped_rx.recv_timeout(Duration::from_millis(50)) {
                self.reaped(reaped);
            }
        }
        let Some(hosted) = self.runs.remove(run) else { return BTreeMap::new() };
        let _ = hosted.bridge.stop();
        drop(hosted.node);
        let latency_files = std::fs::read_dir(hosted.paths.latency_dir())
            .into_iter()
            .flatten()
            .flatten()
            .filter_map(|e| Some((e.file_name().into_string().ok()?, std::fs::read(e.path()).ok()?)))
            .collect();
        bus::remove_run_resources(&hosted.paths);
        eprintln!("hexapod host: run {run} closed");
        latency_files
    }
}

fn hostname() -> String {
    nix::unistd::gethostname().ok().and_then(|h| h.into_string().ok()).unwrap_or_else(|| "host".into())
}

//! The child processes of a run: started with the supervisor's pid in their environment
//! (they die with it, `PR_SET_PDEATHSIG`), each reaped the moment it exits by a thread of
//! its own (iceoryx2 sees a killed process as dead only once it is reaped), and all stopped
//! on every way out. An agent placed on another machine is the child of that machine's
//! host daemon: started and signalled through its [`HostLink`], its exit reported by it,
//! and otherwise the same to the supervisor. Each local child runs in a process group of its
//! own, so that signals meant for the supervisor (a terminal's Ctrl-C) reach it alone.

use std::collections::{BTreeMap, BTreeSet, VecDeque};
use std::io::{BufRead, BufReader};
use std::os::unix::process::{CommandExt, ExitStatusExt};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::mpsc::{self, Receiver, Sender};
use std::time::{Duration, Instant};

use nix::sys::signal::{Signal, kill};
use nix::unistd::Pid;
use runtime::bus::{self, RunPaths};
use runtime::launch::AgentLaunch;

use crate::run::RunError;
use crate::run::multi_process::job_control::JobControl;
use crate::run::remote::link::{HostCallbacks, HostLink};
use crate::run::remote::placement::HostPlacement;

pub enum Event {
    /// A child was reaped, at `at_ns` (`CLOCK_MONOTONIC`).
    Exited { name: String, pid: u32, status: std::io::Result<ExitStatus>, at_ns: u64 },
    /// A line on physics' stdout.
    PhysicsSaid(String),
    /// A host daemon's liveliness token went away: all its agents are gone.
    HostLost { placement: String },
}

/// The children of a run, by name (`physics-agent`, `body-agent`, `leg-agent L2`).
pub struct Children {
    /// The newest process of each name.
    pub pids: BTreeMap<String, u32>,
    /// The processes not reaped yet.
    pub running: BTreeMap<String, u32>,
    events: Receiver<Event>,
    sender: Sender<Event>,
    /// Events taken while waiting for a particular one, to be handled in order later.
    backlog: VecDeque<Event>,
    /// The host daemons serving this run, and which of them runs each remote agent.
    hosts: Vec<HostLink>,
    remote: BTreeMap<String, usize>,
    /// Hosts whose liveliness token went away.
    lost: BTreeSet<usize>,
    /// Ctrl-Z and `fg` for the local children (`None` if the signals could not be taken).
    job_control: Option<JobControl>,
}

impl Children {
    pub fn new() -> Children {
        let (sender, events) = mpsc::channel();
        Children {
            pids: BTreeMap::new(),
            running: BTreeMap::new(),
            events,
            sender,
            backlog: VecDeque::new(),
            hosts: Vec::new(),
            remote: BTreeMap::new(),
            lost: BTreeSet::new(),
            job_control: JobControl::start().ok(),
        }
    }

    /// Connect to the host daemon of `placement` and open the run there; its index for
    /// [`Children::spawn_remote`].
    pub fn add_host(
        &mut self,
        run: &RunPaths,
        robot_toml: String,
        placement: &HostPlacement,
        zenoh_config: Option<&str>,
    ) -> Result<usize, RunError> {
        let (exits, lost) = (self.sender.clone(), self.sender.clone());
        let named = placement.to_string();
        let callbacks = HostCallbacks {
            exited: Box::new(move |exit| {
                let status = Ok(ExitStatus::from_raw(exit.wait_status));
                let _ = exits.send(Event::Exited { name: exit.agent, pid: exit.pid, status, at_ns: bus::monotonic_ns() });
            }),
            lost: Box::new(move || drop(lost.send(Event::HostLost { placement: named.clone() }))),
        };
        let link = HostLink::open(run, robot_toml, placement, zenoh_config, callbacks)?;
        self.hosts.push(link);
        Ok(self.hosts.len() - 1)
    }

    /// The index of the host serving `placement`, if it was added and is not lost.
    pub fn live_host_index(&self, placement: &HostPlacement) -> Option<usize> {
        self.hosts.iter().position(|h| h.placement == *placement).filter(|i| !self.lost.contains(i))
    }

    /// Where the agent `name` runs: `local`, or `<host name> at <endpoint>`.
    pub fn host_of(&self, name: &str) -> String {
        match self.remote.get(name) {
            Some(&host) => format!("{} at {}", self.hosts[host].host, self.hosts[host].placement.endpoint),
            None => "local".to_string(),
        }
    }

    /// Start an agent on host `host` (see [`Children::add_host`]).
    pub fn spawn_remote(
        &mut self,
        name: &str,
        host: usize,
        binary: &str,
        launch: &AgentLaunch,
        extra: Vec<String>,
    ) -> Result<u32, RunError> {
        let pid = self.hosts[host].spawn(name, binary, launch, extra)?;
        self.pids.insert(name.to_string(), pid);
        self.running.insert(name.to_string(), pid);
        self.remote.insert(name.to_string(), host);
        Ok(pid)
    }

    /// Start a child; a thread waits for it, so it is reaped the moment it exits.
    pub fn spawn(&mut self, name: &str, mut command: Command, read_stdout: bool) -> Result<u32, RunError> {
        command.env(bus::SUPERVISOR_PID_ENV, std::process::id().to_string());
        command.stdin(Stdio::null());
        command.stdout(if read_stdout { Stdio::piped() } else { Stdio::null() });
        // A group of its own: a terminal's Ctrl-C or hang-up reaches the supervisor alone,
        // which stops the agents in order (a stop is no fault of theirs).
        command.process_group(0);
        let mut child: Child = command.spawn().map_err(|source| RunError::Spawn { name: name.to_string(), source })?;
        let pid = child.id();
        if let Some(stdout) = child.stdout.take() {
            let sender = self.sender.clone();
            std::thread::spawn(move || {
                for line in BufReader::new(stdout).lines().map_while(Result::ok) {
                    let _ = sender.send(Event::PhysicsSaid(line));
                }
            });
        }
        let sender = self.sender.clone();
        let owned = name.to_string();
        let paused = self.job_control.as_ref().map(JobControl::children);
        if let Some(paused) = &paused {
            paused.lock().expect("no panic holds the lock").insert(pid);
        }
        std::thread::spawn(move || {
            let status = child.wait();
            if let Some(paused) = paused {
                paused.lock().expect("no panic holds the lock").remove(&pid);
            }
            let _ = sender.send(Event::Exited { name: owned, pid, status, at_ns: bus::monotonic_ns() });
        });
        self.pids.insert(name.to_string(), pid);
        self.running.insert(name.to_string(), pid);
        Ok(pid)
    }

    /// The next event, if one is waiting.
    pub fn try_event(&mut self) -> Option<Event> {
        let event = self.backlog.pop_front().or_else(|| self.events.try_recv().ok());
        self.seen(event)
    }

    /// The next event, waiting up to `timeout`.
    pub fn event_within(&mut self, timeout: Duration) -> Option<Event> {
        let event = self.backlog.pop_front().or_else(|| self.events.recv_timeout(timeout).ok());
        self.seen(event)
    }

    /// A lost host's agents died with it (`PR_SET_PDEATHSIG`), and no one is left there to
    /// report their exits: they are no longer running, and its bridge stops.
    fn seen(&mut self, event: Option<Event>) -> Option<Event> {
        if let Some(Event::HostLost { placement }) = &event
            && let Some(host) = self.hosts.iter().position(|h| h.placement.to_string() == *placement)
        {
            self.lost.insert(host);
            self.hosts[host].abandon();
            let gone: Vec<String> = self.remote.iter().filter(|(_, h)| **h == host).map(|(name, _)| name.clone()).collect();
            for name in gone {
                self.running.remove(&name);
                self.remote.remove(&name);
            }
        }
        event
    }

    /// Mark a reaped child as gone.
    pub fn reaped(&mut self, name: &str, pid: u32) {
        if self.running.get(name) == Some(&pid) {
            self.running.remove(name);
        }
    }

    /// Send `signal` to the running child `name`; its pid, if it runs.
    pub fn signal(&self, name: &str, signal: Signal) -> Option<u32> {
        let pid = *self.running.get(name)?;
        match self.remote.get(name) {
            Some(&host) => self.hosts[host].signal(name, pid, signal).ok()?,
            None => kill(Pid::from_raw(pid as i32), signal).ok()?,
        }
        Some(pid)
    }

    /// Wait until the child `name` with `pid` has been reaped; the time it was (ns). Other
    /// events that arrive meanwhile are kept for later.
    pub fn await_exit(&mut self, name: &str, pid: u32, timeout: Duration) -> Result<u64, RunError> {
        let waiting = self.backlog.iter().position(|e| matches!(e, Event::Exited { pid: p, .. } if *p == pid));
        if let Some(Event::Exited { at_ns, .. }) = waiting.and_then(|at| self.backlog.remove(at)) {
            self.reaped(name, pid);
            return Ok(at_ns);
        }
        let started = Instant::now();
        while started.elapsed() < timeout {
            match self.events.recv_timeout(Duration::from_millis(50)) {
                Ok(Event::Exited { pid: p, at_ns, .. }) if p == pid => {
                    self.reaped(name, pid);
                    return Ok(at_ns);
                }
                Ok(other) => self.backlog.push_back(other),
                Err(_) => {}
            }
        }
        Err(RunError::NotReaped { name: name.to_string(), pid, seconds: timeout.as_secs_f64() })
    }

    /// SIGTERM every running child, wait for them (SIGKILL after a grace period), then
    /// close the run on every host (which stops whatever of it is left there).
    pub fn stop_all(&mut self) {
        let names: Vec<String> = self.running.keys().cloned().collect();
        for name in &names {
            // A stopped child cannot act on SIGTERM until it is continued.
            self.signal(name, Signal::SIGTERM);
            self.signal(name, Signal::SIGCONT);
        }
        let grace = Instant::now();
        while !self.running.is_empty() {
            match self.event_within(Duration::from_millis(100)) {
                Some(Event::Exited { name, pid, .. }) => self.reaped(&name, pid),
                Some(Event::PhysicsSaid(_) | Event::HostLost { .. }) => {}
                None if grace.elapsed() > Duration::from_secs(6) => {
                    // What a host does not report within its own grace period is its to end.
                    self.running.retain(|name, _| !self.remote.contains_key(name));
                }
                None if grace.elapsed() > Duration::from_secs(3) => {
                    let names: Vec<String> = self.running.keys().cloned().collect();
                    for name in &names {
                        self.signal(name, Signal::SIGKILL);
                    }
                }
                None => {}
            }
        }
        for (index, host) in self.hosts.drain(..).enumerate() {
            if !self.lost.contains(&index) {
                host.close();
            }
        }
    }
}

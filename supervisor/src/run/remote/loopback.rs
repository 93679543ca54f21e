//! A host daemon on this machine for the benchmarks: `hexapod host` on a free loopback port,
//! so that a run can place legs "remotely" over Zenoh and TCP without a second machine.
//! Stopped (SIGTERM, then reaped) when dropped.

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};

use nix::sys::signal::{Signal, kill};
use nix::unistd::Pid;

use super::placement::{HostPlacement, Placement};
use crate::run::RunError;
use crate::run::setup::RunSetup;

#[derive(Debug)]
pub struct LoopbackHost {
    child: Child,
    endpoint: String,
}

impl LoopbackHost {
    /// Start the daemon; returns once it listens.
    pub fn start() -> Result<LoopbackHost, RunError> {
        let port = std::net::TcpListener::bind("127.0.0.1:0")
            .and_then(|l| l.local_addr())
            .map_err(|source| RunError::NoLoopbackPort { source })?
            .port();
        let endpoint = format!("tcp/127.0.0.1:{port}");
        let mut child = Command::new(crate::run::multi_process::sibling("hexapod")?)
            .args(["host", "--listen", &endpoint])
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|source| RunError::Spawn { name: "hexapod host".into(), source })?;
        let mut log = BufReader::new(child.stderr.take().expect("piped"));
        let mut line = String::new();
        let _ = log.read_line(&mut line);
        let host = LoopbackHost { child, endpoint };
        if !line.contains("listening on") {
            return Err(RunError::LoopbackHost { said: line.trim().to_string() });
        }
        // Drain its log so that it never blocks on a full pipe.
        std::thread::spawn(move || log.lines().for_each(drop));
        Ok(host)
    }

    /// `setup` with `legs` on this daemon (everything else local) and a hang deadline of at
    /// least 2 s: with both hosts on a loaded 2-core machine a bridged hop sometimes takes
    /// tens of milliseconds, and a benchmark that restarted a leg would measure the restart.
    pub fn placing(&self, setup: &RunSetup, legs: &[schemas::LegId]) -> RunSetup {
        let agents = legs.iter().map(|&leg| schemas::AgentId::Leg(leg)).collect();
        let placement = Placement { hosts: vec![HostPlacement { agents, endpoint: self.endpoint.clone() }], ..Placement::default() };
        let mut placed = RunSetup { placement, ..setup.clone() };
        let supervision = &mut placed.robot.supervision;
        supervision.hang_deadline = supervision.hang_deadline.max(2.0);
        placed
    }
}

impl Drop for LoopbackHost {
    fn drop(&mut self) {
        let _ = kill(Pid::from_raw(self.child.id() as i32), Signal::SIGTERM);
        let _ = self.child.wait();
    }
}

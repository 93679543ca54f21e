//! The control socket's requests to a running supervisor: its status (`hexapod ps`) and live
//! faults (`hexapod fault`).

use schemas::{AgentId, NoteKind};

use super::Supervisor;
use crate::run::control::{Pending, Request};
use crate::run::faults::FaultKind;

impl Supervisor<'_> {
    /// A request on the control socket: the run's status, or a live fault.
    pub(super) fn answer(&mut self, pending: Pending) {
        let reply = match pending.request {
            Err(ref error) => serde_json::json!({"ok": false, "error": error.to_string()}),
            Ok(Request::Status) => self.status(),
            Ok(Request::Fault { kind, target }) => {
                let name = target.process_name();
                let pid = self.children.running.get(&name).copied();
                match self.inject(kind, target) {
                    Ok((signal_ns, reaped_ns)) => {
                        self.log.injected(target, kind, None, Some(signal_ns));
                        if let Some(reaped_ns) = reaped_ns {
                            self.log.detected(target, reaped_ns);
                            // Killed by request, so not a crash: physics takes it down.
                            let lost = if kind == FaultKind::Lose { target.bit() } else { 0 };
                            if let Err(e) = self.tell_physics(NoteKind::Died, self.next, target.bit(), lost) {
                                eprintln!("warning: {e}");
                            }
                        }
                        serde_json::json!({"ok": true, "agent": target.to_string(), "pid": pid, "fault": kind.as_str(),
                                           "sim_time_s": self.sim_time()})
                    }
                    Err(error) => serde_json::json!({"ok": false, "error": error.to_string()}),
                }
            }
        };
        pending.reply(&reply);
    }

    pub(super) fn sim_time(&self) -> f64 {
        self.next as f64 * self.setup.robot.physics.control_period
    }

    pub(super) fn status(&self) -> serde_json::Value {
        let tick = self.next.saturating_sub(1);
        let agents: Vec<serde_json::Value> = AgentId::ALL
            .into_iter()
            .map(|agent| {
                serde_json::json!({
                    "agent": agent.to_string(),
                    "pid": self.children.running.get(&agent.process_name()),
                    // Where it runs: "local", or the host daemon's name and endpoint.
                    "host": self.children.host_of(&agent.process_name()),
                    "incarnation": self.liveness.newest_incarnation(agent),
                    "status": self.liveness.status(agent, tick).as_str(),
                })
            })
            .collect();
        serde_json::json!({
            "ok": true,
            "namespace": self.paths.namespace.as_str(),
            "supervisor_pid": std::process::id(),
            "physics_pid": self.children.running.get("physics-agent"),
            "clock": self.clock.as_str(),
            "sim_time_s": self.sim_time(),
            "duration_s": self.ticks as f64 * self.setup.robot.physics.control_period,
            "agents": agents,
        })
    }
}

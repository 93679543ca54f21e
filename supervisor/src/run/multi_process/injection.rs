//! Faults sent by the supervisor (scheduled while physics holds the clock, or live from the
//! control socket), and restarts: a down agent's process is made sure dead, its iceoryx2
//! node removed, and its next incarnation started for the tick physics fixed.

use std::time::{Duration, Instant};

use nix::sys::signal::Signal;
use runtime::bus;
use schemas::{AgentId, DownWindow, NoteKind};

use super::{REAP_TIMEOUT, RunError, Supervisor};
use crate::run::faults::FaultKind;

impl Supervisor<'_> {
    /// Send the faults scheduled for `tick` (physics holds the clock meanwhile), then let
    /// physics go on.
    pub(super) fn inject_scheduled(&mut self, tick: u64) -> Result<(), RunError> {
        let faults: Vec<_> = self.setup.faults.at_tick(tick).copied().collect();
        let (mut killed, mut lost) = (0u8, 0u8);
        for fault in faults {
            if self.liveness.is_lost(fault.target, tick) {
                eprintln!("warning: --fault {fault} skipped: {} is lost for good", fault.target);
                continue;
            }
            if !self.children.running.contains_key(&fault.target.process_name()) {
                // Only on the realtime clock, where a restart takes as long as it takes.
                eprintln!("warning: --fault {fault} skipped: {} is restarting", fault.target);
                continue;
            }
            let (signal_ns, reaped_ns) = self.inject(fault.kind, fault.target)?;
            self.log.injected(fault.target, fault.kind, Some(tick), Some(signal_ns));
            if let Some(reaped_ns) = reaped_ns {
                self.log.detected(fault.target, reaped_ns);
                killed |= fault.target.bit();
                if fault.kind == FaultKind::Lose {
                    lost |= fault.target.bit();
                }
            }
        }
        self.remove_dead_nodes()?;
        self.tell_physics(NoteKind::Released, tick, killed, lost)?;
        Ok(())
    }

    /// Signal `target`: a kill is waited for until the child is reaped (then the supervisor
    /// knows); a stop is continued later. Returns the signal's time and the reap's (ns).
    pub(super) fn inject(&mut self, kind: FaultKind, target: AgentId) -> Result<(u64, Option<u64>), RunError> {
        let name = target.process_name();
        let not_running = || RunError::NotRunning { name: name.clone() };
        let signal_ns = bus::monotonic_ns();
        match kind {
            FaultKind::Kill | FaultKind::Lose => {
                let pid = self.children.signal(&name, Signal::SIGKILL).ok_or_else(not_running)?;
                self.killed.insert(pid);
                let reaped_ns = self.children.await_exit(&name, pid, REAP_TIMEOUT)?;
                Ok((signal_ns, Some(reaped_ns)))
            }
            FaultKind::Stop { seconds } => {
                let pid = self.children.signal(&name, Signal::SIGSTOP).ok_or_else(not_running)?;
                await_stopped(pid);
                self.continues.push((Instant::now() + Duration::from_secs_f64(seconds), name, pid));
                Ok((signal_ns, None))
            }
        }
    }

    /// Physics took `window.agent` down: make sure its process is gone (a hung one is
    /// killed), remove its dead node, and start the next incarnation for the join tick
    /// (none for a leg lost for good).
    pub(super) fn restart(&mut self, window: DownWindow) -> Result<(), RunError> {
        let name = window.agent.process_name();
        if let Some(pid) = self.children.signal(&name, Signal::SIGKILL) {
            self.killed.insert(pid);
            self.continues.retain(|(_, _, p)| *p != pid);
            self.children.await_exit(&name, pid, REAP_TIMEOUT)?;
        }
        self.remove_dead_nodes()?;
        // Lockstep: an incarnation that would join after the last tick could take part in
        // none; started, it would wait for sensors that never come. The agent stays down.
        if window.lost || window.join.is_some_and(|join| join >= self.ticks) {
            return Ok(());
        }
        let incarnation = self.liveness.newest_incarnation(window.agent);
        self.spawn_agent(window.agent, incarnation, window.join.unwrap_or(0))?;
        Ok(())
    }

    /// Remove the iceoryx2 nodes of dead agents, after reading everything they sent: a
    /// sample lives in its publisher's shared memory and goes with its node, so a message the
    /// supervisor had not read yet would be lost and its tick never complete (seen on the
    /// realtime clock: a leg killed while the supervisor was a few ticks behind; physics had
    /// its command, so it took part, but its state never came and the run stalled).
    fn remove_dead_nodes(&mut self) -> Result<(), RunError> {
        self.subscriptions.read_into(&mut self.assembler)?;
        self.facts.dead_nodes_removed += bus::remove_dead_nodes(&self.node);
        Ok(())
    }

    /// End the stops whose time is up (a stopped process killed meanwhile is skipped).
    pub(super) fn send_due_continues(&mut self) {
        let now = Instant::now();
        let (due, later): (Vec<_>, Vec<_>) = self.continues.drain(..).partition(|(at, _, _)| *at <= now);
        self.continues = later;
        for (_, name, pid) in due {
            if self.children.running.get(&name) == Some(&pid) {
                let _ = self.children.signal(&name, Signal::SIGCONT);
            }
        }
    }
}

/// Wait (briefly, bounded) until the kernel shows `pid` stopped, so a stop acts at the tick
/// boundary it was scheduled for.
fn await_stopped(pid: u32) {
    let started = Instant::now();
    while started.elapsed() < Duration::from_millis(500) {
        let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default();
        let state = stat.rfind(')').and_then(|i| stat[i + 1..].split_whitespace().next().map(str::to_string));
        if matches!(state.as_deref(), Some("T" | "t") | None) {
            return;
        }
        std::thread::sleep(Duration::from_micros(200));
    }
}

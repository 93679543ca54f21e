//! Lockstep: how long each late agent has been starved of a core during a tick's wait, for
//! the hang deadline (`tick_policy::lockstep_next`). Read only once an answer is late (past
//! one wait slice), so an on-time tick costs nothing: the agents' processes are found by
//! their iceoryx2 node names at that first look, and their scheduling read from `/proc` at
//! every look. Starved is the run-queue waits that ended since the first look, plus a wait
//! in progress (the kernel counts a wait only once it ends): the time an agent has been
//! runnable at every look since its CPU time last grew. A wait still in progress at the
//! first look counts whole once it ends: the deadline is then at most a slice more patient.
//! An agent whose process is not on this machine (a placed leg's bridge stands in for it)
//! counts as never starved; so does one whose scheduling or node cannot be read.

use std::time::{Duration, Instant};

use physics_agent::tick_policy::WAIT_SLICE;
use runtime::bus::{self, RunPaths};
use runtime::cpu::{self, Scheduling};
use schemas::AgentId;

/// One tick's view of the agents' scheduling.
#[derive(Debug, Default)]
pub struct Starvation {
    watched: [Option<Watched>; AgentId::COUNT],
    looked: bool,
}

/// A late agent's process, as physics saw it at the first look and since.
#[derive(Debug, Clone, Copy)]
struct Watched {
    pid: u32,
    waits_at_first_look: Duration,
    run_queue_waits: Duration,
    on_cpu: Duration,
    /// Since when it has been runnable at every look without its CPU time growing.
    waiting_since: Instant,
}

impl Watched {
    fn new(pid: u32, seen: Scheduling, now: Instant) -> Watched {
        Watched {
            pid,
            waits_at_first_look: seen.run_queue_waits,
            run_queue_waits: seen.run_queue_waits,
            on_cpu: seen.on_cpu,
            waiting_since: now,
        }
    }

    /// How long it has been starved since the first look, as of `seen` at `now`.
    fn starved(&mut self, seen: Scheduling, now: Instant) -> Duration {
        // Not waiting now, or a wait just ended (its CPU time may lag a moment behind):
        // what it waited is in the ended waits, not in progress.
        if !seen.runnable || seen.on_cpu > self.on_cpu || seen.run_queue_waits > self.run_queue_waits {
            self.waiting_since = now;
        }
        self.on_cpu = seen.on_cpu;
        self.run_queue_waits = seen.run_queue_waits;
        let in_progress = if seen.runnable { now - self.waiting_since } else { Duration::ZERO };
        seen.run_queue_waits.saturating_sub(self.waits_at_first_look) + in_progress
    }
}

impl Starvation {
    /// Each agent's starvation since the first look, once physics has `waited` longer than
    /// a slice for the `missing` agents; zero before, and for agents it cannot read.
    pub fn since_first_look(&mut self, run: &RunPaths, missing: u8, waited: Duration) -> [Duration; AgentId::COUNT] {
        if waited < WAIT_SLICE || missing == 0 {
            return [Duration::ZERO; AgentId::COUNT];
        }
        let now = Instant::now();
        if !self.looked {
            self.looked = true;
            // A listing that fails (a signal during it) leaves every agent unread.
            let pids = bus::alive_node_pids(run).unwrap_or_default();
            for agent in AgentId::in_mask(missing) {
                let name = agent.node_name();
                // Two live nodes of one name (an incarnation being killed beside its
                // successor): which one is late is unknown, so neither counts as starved.
                let mut named = pids.iter().filter(|(node, _)| *node == name).map(|&(_, pid)| pid);
                let pid = named.next().filter(|_| named.next().is_none());
                self.watched[agent.index()] = pid.and_then(|pid| Some(Watched::new(pid, cpu::scheduling(pid)?, now)));
            }
        }
        std::array::from_fn(|i| match &mut self.watched[i] {
            Some(watched) => cpu::scheduling(watched.pid).map_or(Duration::ZERO, |seen| watched.starved(seen, now)),
            None => Duration::ZERO,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: Duration = Duration::from_millis(1);

    fn seen(on_cpu_ms: u32, waits_ms: u32, runnable: bool) -> Scheduling {
        Scheduling { on_cpu: MS * on_cpu_ms, run_queue_waits: MS * waits_ms, runnable }
    }

    #[test]
    fn a_runnable_agent_whose_cpu_time_stands_still_is_starved_until_it_runs() {
        let start = Instant::now();
        let mut agent = Watched::new(1, seen(5, 100, true), start);
        assert_eq!(agent.starved(seen(5, 100, true), start + 30 * MS), 30 * MS, "a wait in progress");
        // It got its core: the kernel adds the whole wait (40 ms, 10 before the first look).
        assert_eq!(agent.starved(seen(6, 140, true), start + 40 * MS), 40 * MS);
        // A wait that ended before its CPU time moved is not also in progress.
        let mut lagging = Watched::new(2, seen(5, 100, true), start);
        assert_eq!(lagging.starved(seen(5, 130, true), start + 30 * MS), 30 * MS);
        assert_eq!(agent.starved(seen(6, 140, false), start + 60 * MS), 40 * MS, "asleep: no more");
    }

    #[test]
    fn a_stopped_or_sleeping_agent_is_never_starved_and_a_spinning_one_only_while_it_waits() {
        let start = Instant::now();
        let mut stopped = Watched::new(1, seen(5, 100, false), start);
        assert_eq!(stopped.starved(seen(5, 100, false), start + 60 * MS), Duration::ZERO);
        let mut spinning = Watched::new(2, seen(5, 100, true), start);
        assert_eq!(spinning.starved(seen(15, 100, true), start + 10 * MS), Duration::ZERO);
        assert_eq!(spinning.starved(seen(20, 105, true), start + 20 * MS), 5 * MS);
    }
}

//! Lockstep: how long each late agent has been starved of a core during a tick's wait, for
//! the hang deadline (`tick_policy::lockstep_next`). Read only once an answer is late (past
//! one wait slice), so an on-time tick costs nothing: the agents' processes are found by
//! their iceoryx2 node names, and their run-queue waits read from `/proc` at that first look
//! and at every look after it. The starvation before the first look (at most a slice) is not
//! counted: the deadline is then that much less patient, never more. An agent whose process
//! is not on this machine (a placed leg's bridge stands in for it) counts as never starved.

use std::time::Duration;

use physics_agent::tick_policy::WAIT_SLICE;
use runtime::bus::{self, BusError, RunPaths};
use runtime::cpu;
use schemas::AgentId;

/// One tick's view of the agents' run-queue waits.
#[derive(Debug, Default)]
pub struct Starvation {
    /// Each agent's process and its run-queue wait at the first look (`None`: not looked at
    /// yet this tick, or not readable).
    first_look: [Option<(u32, Duration)>; AgentId::COUNT],
    looked: bool,
}

impl Starvation {
    /// Each agent's time on the run queue since the first look, once physics has `waited`
    /// longer than a slice for the `missing` agents; zero before, and for agents it cannot
    /// read.
    pub fn since_first_look(&mut self, run: &RunPaths, missing: u8, waited: Duration) -> Result<[Duration; AgentId::COUNT], BusError> {
        if waited < WAIT_SLICE || missing == 0 {
            return Ok([Duration::ZERO; AgentId::COUNT]);
        }
        if !self.looked {
            self.looked = true;
            let pids = bus::alive_node_pids(run)?;
            for agent in AgentId::in_mask(missing) {
                let name = agent.node_name();
                // Two live nodes of one name (an incarnation being killed beside its
                // successor): which one is late is unknown, so neither counts as starved.
                let mut named = pids.iter().filter(|(node, _)| *node == name).map(|&(_, pid)| pid);
                let pid = named.next().filter(|_| named.next().is_none());
                self.first_look[agent.index()] = pid.and_then(|pid| Some((pid, cpu::run_queue_wait(pid)?)));
            }
        }
        Ok(std::array::from_fn(|i| match self.first_look[i] {
            Some((pid, at_first_look)) => cpu::run_queue_wait(pid).map_or(Duration::ZERO, |now| now.saturating_sub(at_first_look)),
            None => Duration::ZERO,
        }))
    }
}

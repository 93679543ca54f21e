//! Which agents take part in which ticks: the record of every agent's down windows, kept
//! the same way by the clock (physics, which decides them), the supervisor (which restarts
//! the agents and announces [`Health`]) and the in-process harness (which simulates the
//! same faults). Health of a tick is a function of this record alone, so it is the same
//! in every run of the same seed and fault schedule.
//!
//! A down window starts at the first tick an agent missed and ends at the tick its new
//! incarnation joins: lockstep fixes that tick (`from + restart_delay`); on the realtime
//! clock it is open until the new incarnation's first command. A leg that is *lost* (a
//! `lose:` fault, or more restarts of its own than `supervision.agent_max_restarts` allows)
//! has a window that never closes: it takes no part from then on, and the others walk on.

use crate::agents::AgentId;
use crate::legs::LegId;
use crate::messages::{AgentStatus, DownCause, Health, Stamp};

/// One agent's absence.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct DownWindow {
    pub agent: AgentId,
    /// The first tick the agent took no part in.
    pub from: u64,
    /// The tick its next incarnation joins; `None` while not known (realtime) or never (lost).
    pub join: Option<u64>,
    pub cause: DownCause,
    /// Given up for good: no incarnation follows.
    pub lost: bool,
}

impl DownWindow {
    pub fn covers(&self, tick: u64) -> bool {
        self.from <= tick && self.join.is_none_or(|join| tick < join)
    }
}

/// Every down window of a run, in the order they began.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Liveness {
    windows: Vec<DownWindow>,
}

impl Liveness {
    pub fn new() -> Liveness {
        Liveness::default()
    }

    pub fn windows(&self) -> &[DownWindow] {
        &self.windows
    }

    /// `agent` takes no part from tick `from` on, until `join`.
    pub fn mark_down(&mut self, agent: AgentId, from: u64, join: Option<u64>, cause: DownCause) -> DownWindow {
        let window = DownWindow { agent, from, join, cause, lost: false };
        self.windows.push(window);
        window
    }

    /// `agent` takes no part from tick `from` on, for good.
    pub fn mark_lost(&mut self, agent: AgentId, from: u64, cause: DownCause) -> DownWindow {
        let window = DownWindow { agent, from, join: None, cause, lost: true };
        self.windows.push(window);
        window
    }

    /// Whether `agent` going down at `from` makes more restarts of its own than `max`
    /// within `window_ticks` (the ticks from `from - window_ticks + 1` to `from`): then it is
    /// not restarted but lost. The windows of an agent already lost do not count.
    pub fn exceeds_own_intensity(&self, agent: AgentId, from: u64, max: u32, window_ticks: u64) -> bool {
        let since = from.saturating_sub(window_ticks.saturating_sub(1));
        let earlier = self.windows.iter().filter(|w| w.agent == agent && !w.lost && (since..=from).contains(&w.from)).count();
        earlier as u64 + 1 > u64::from(max)
    }

    /// Whether `agent` is lost for good by `tick`.
    pub fn is_lost(&self, agent: AgentId, tick: u64) -> bool {
        self.windows.iter().any(|w| w.agent == agent && w.lost && w.from <= tick)
    }

    /// The legs lost for good by `tick`, as a bit mask of [`AgentId::bit`].
    pub fn lost_legs(&self, tick: u64) -> u8 {
        // One pass: both runners ask on every tick, and a long faulted run has many windows.
        self.windows
            .iter()
            .filter(|w| w.lost && w.from <= tick && matches!(w.agent, AgentId::Leg(_)))
            .fold(0, |mask, w| mask | w.agent.bit())
    }

    /// The open window of `agent` learns its join tick (realtime: the first command of the
    /// new incarnation).
    pub fn set_join(&mut self, agent: AgentId, join: u64) {
        if let Some(window) = self.windows.iter_mut().rev().find(|w| w.agent == agent && w.join.is_none()) {
            window.join = Some(join);
        }
    }

    /// The window of `agent` that covers `tick`, if it is down then.
    pub fn down_at(&self, agent: AgentId, tick: u64) -> Option<&DownWindow> {
        self.windows.iter().rev().find(|w| w.agent == agent && w.covers(tick))
    }

    pub fn is_up(&self, agent: AgentId, tick: u64) -> bool {
        self.down_at(agent, tick).is_none()
    }

    /// Whether `agent` is down at some tick from `tick` on, with no join tick known yet (a
    /// lost agent is down for good: never open).
    pub fn is_down_open(&self, agent: AgentId) -> bool {
        self.windows.iter().any(|w| w.agent == agent && w.join.is_none() && !w.lost)
    }

    /// Agents whose new incarnation joins exactly at `tick`, as a bit mask (not one down
    /// again from that tick: its incarnation never connected, the next joins later).
    pub fn joining_at(&self, tick: u64) -> u8 {
        let joining = self.windows.iter().filter(|w| w.join == Some(tick) && self.is_up(w.agent, tick));
        joining.fold(0, |mask, w| mask | w.agent.bit())
    }

    /// The incarnation of `agent` that acts at `tick` (the first is 1).
    pub fn incarnation(&self, agent: AgentId, tick: u64) -> u32 {
        1 + self.windows.iter().filter(|w| w.agent == agent && w.join.is_some_and(|j| j <= tick)).count() as u32
    }

    /// The incarnation of `agent` started after its latest down window (1 before any).
    pub fn newest_incarnation(&self, agent: AgentId) -> u32 {
        1 + self.windows.iter().filter(|w| w.agent == agent).count() as u32
    }

    /// How often `agent` went down up to and including `tick`.
    pub fn restarts(&self, agent: AgentId, tick: u64) -> u32 {
        self.windows.iter().filter(|w| w.agent == agent && w.from <= tick).count() as u32
    }

    pub fn status(&self, agent: AgentId, tick: u64) -> AgentStatus {
        match self.down_at(agent, tick) {
            None => AgentStatus::Alive,
            Some(window) if window.from == tick => window.cause.status(),
            Some(window) if window.lost => AgentStatus::Lost,
            Some(_) => AgentStatus::Restarting,
        }
    }

    /// The supervisor's health message of `tick` (publish time left to the sender).
    pub fn health(&self, tick: u64) -> Health {
        let legs = LegId::ALL.map(AgentId::Leg);
        Health {
            stamp: Stamp { tick, publish_ns: 0 },
            incarnation: legs.map(|leg| self.incarnation(leg, tick)),
            alive: legs.map(|leg| self.is_up(leg, tick)),
            status: legs.map(|leg| self.status(leg, tick) as u8),
            restarts: legs.map(|leg| self.restarts(leg, tick)),
            body_status: self.status(AgentId::Body, tick) as u8,
            body_incarnation: self.incarnation(AgentId::Body, tick),
            body_restarts: self.restarts(AgentId::Body, tick),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const L2: AgentId = AgentId::Leg(LegId::L2);

    #[test]
    fn a_killed_leg_is_dead_then_restarting_then_alive_in_its_next_incarnation() {
        let mut liveness = Liveness::new();
        liveness.mark_down(L2, 100, Some(150), DownCause::Dead);
        assert_eq!(liveness.status(L2, 99), AgentStatus::Alive);
        assert_eq!(liveness.status(L2, 100), AgentStatus::Dead);
        assert_eq!(liveness.status(L2, 149), AgentStatus::Restarting);
        assert_eq!(liveness.status(L2, 150), AgentStatus::Alive);
        assert_eq!((liveness.incarnation(L2, 149), liveness.incarnation(L2, 150)), (1, 2));
        assert_eq!(liveness.joining_at(150), L2.bit());
        let health = liveness.health(120);
        assert!(!health.alive[LegId::L2.index()]);
        assert_eq!(health.restarts[LegId::L2.index()], 1);
        assert_eq!(health.status[LegId::L1.index()], AgentStatus::Alive as u8);
        assert_eq!(health.body_status, AgentStatus::Alive as u8);
    }

    #[test]
    fn a_leg_past_its_own_intensity_is_lost_for_good() {
        let mut liveness = Liveness::new();
        // At most 2 restarts of its own within 1000 ticks.
        assert!(!liveness.exceeds_own_intensity(L2, 100, 2, 1000));
        liveness.mark_down(L2, 100, Some(150), DownCause::Dead);
        liveness.mark_down(L2, 200, Some(250), DownCause::Dead);
        assert!(liveness.exceeds_own_intensity(L2, 300, 2, 1000), "a third within the window");
        assert!(!liveness.exceeds_own_intensity(L2, 1100, 2, 1000), "the first fell out of the window");
        assert!(!liveness.exceeds_own_intensity(AgentId::Leg(LegId::R1), 300, 2, 1000), "each leg its own");
        liveness.mark_lost(L2, 300, DownCause::Dead);
        assert_eq!((liveness.status(L2, 300), liveness.status(L2, 9_999)), (AgentStatus::Dead, AgentStatus::Lost));
        assert!(!liveness.is_up(L2, 9_999) && !liveness.is_down_open(L2), "down for good, never waited for");
        assert_eq!((liveness.lost_legs(299), liveness.lost_legs(300)), (0, L2.bit()));
        assert_eq!(liveness.joining_at(350), 0);
    }

    #[test]
    fn a_window_without_a_join_tick_stays_open_until_it_learns_one() {
        let mut liveness = Liveness::new();
        liveness.mark_down(AgentId::Body, 10, None, DownCause::Hung);
        assert_eq!(liveness.status(AgentId::Body, 10), AgentStatus::Hung);
        assert!(!liveness.is_up(AgentId::Body, 1_000_000));
        assert!(liveness.is_down_open(AgentId::Body));
        liveness.set_join(AgentId::Body, 42);
        assert!(liveness.is_up(AgentId::Body, 42));
        assert!(!liveness.is_down_open(AgentId::Body));
    }

    #[test]
    fn an_incarnation_that_never_connected_is_down_again_from_its_join_tick_and_the_next_joins_later() {
        let mut liveness = Liveness::new();
        liveness.mark_down(L2, 100, Some(150), DownCause::Dead);
        liveness.mark_down(L2, 150, Some(200), DownCause::Hung);
        assert_eq!(liveness.joining_at(150), 0);
        assert_eq!(liveness.status(L2, 150), AgentStatus::Hung);
        assert_eq!(liveness.joining_at(200), L2.bit());
        assert_eq!((liveness.incarnation(L2, 199), liveness.incarnation(L2, 200)), (2, 3));
        assert_eq!(liveness.restarts(L2, 200), 2);
    }
}

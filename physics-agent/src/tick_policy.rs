//! The clock's policy, pure: whom physics waits for at a tick, when an agent has answered,
//! when it is late, and when it is hung. The `physics-agent` binary feeds it what it reads
//! from the bus and carries out what it decides (`clock.rs` there announces every decision).
//!
//! - **Lockstep** ([`Answers`], [`lockstep_next`]): physics steps when every agent taking
//!   part has answered the tick: its command is in *and* its wake-up of physics' inbox is.
//!   An agent notifies only after its send returned, and a send delivers the sample to one
//!   reader after another; counting the sample alone, physics could publish the next sensors
//!   while a body agent preempted mid-send had not yet delivered its command to every leg,
//!   and a leg would take the body command of the tick before. An agent that has not
//!   answered by the hang deadline is hung, down from this tick. The deadline counts only
//!   time in which physics itself was running ([`AnswerWait`]): when the whole machine
//!   stalls (a virtual machine paused, a host starved for seconds), the agents stall with
//!   it, and finding all of them hung at once would restart healthy agents.
//! - **Realtime** ([`RealtimeLedger`]): each tick lasts one control period; a command not in
//!   by the tick's end is a deadline miss and the leg's newest command (possibly an older
//!   tick's) is applied; an agent that sent nothing at all, not even a late command, for
//!   `hang_periods` ticks in a row is hung, down from the first tick it sent no command of.

use std::time::{Duration, Instant};

use schemas::{AgentId, LegCommand, LegId, Liveness};

/// Lockstep: who has answered the tick so far.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Answers {
    /// Agents whose command of this tick is in.
    sent: u8,
    /// Agents whose wake-up physics has seen.
    notified: u8,
}

impl Answers {
    /// `agent`'s command of this tick is in.
    pub fn command_in(&mut self, agent: AgentId) {
        self.sent |= agent.bit();
    }

    /// Physics' inbox delivered these event ids (an agent's index: it woke physics).
    pub fn woke(&mut self, event_ids: &[usize]) {
        self.notified |= event_ids.iter().filter_map(|&id| AgentId::from_index(id)).fold(0, |mask, agent| mask | agent.bit());
    }

    /// Agents that have answered (bit mask): command in and wake-up seen.
    pub fn answered(&self) -> u8 {
        self.sent & self.notified
    }

    /// Why each agent of `missing` has not answered, for the hang warning: `L1 (command not
    /// in, wake-up not in), body (command in, wake-up not in)`.
    pub fn describe_missing(&self, missing: u8) -> String {
        let half = |mask: u8, agent: AgentId| if mask & agent.bit() != 0 { "in" } else { "not in" };
        let each = AgentId::in_mask(missing)
            .map(|agent| format!("{agent} (command {}, wake-up {})", half(self.sent, agent), half(self.notified, agent)));
        each.collect::<Vec<_>>().join(", ")
    }
}

/// What physics does next at a lockstep tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LockstepNext {
    /// Every agent taking part has answered: apply and step.
    Step,
    /// Wait this long at most for the rest.
    Wait(Duration),
    /// These agents (bit mask) missed the hang deadline: they are hung, down from this tick.
    Hung(u8),
}

/// Lockstep: `expected` agents take part in the tick, `answered` have. Physics has waited
/// `wall` since the tick's wait began, `waited` of it while running itself; each agent (by
/// index) was `starved` of a core for part of `wall`: runnable, but waiting on the kernel's
/// run queue (zero where physics cannot read it, an agent on another machine). An agent's
/// wait is the time both it and physics could run, `min(waited, wall - starved)`, and it
/// is hung once that reaches the deadline, or once `wall` reaches [`HANG_CEILING`]
/// deadlines whatever it says (a kernel whose statistics never move would otherwise keep a
/// spinning agent "starved" for ever). A stopped or stuck agent is found as before; one
/// that a busy machine gives no core is not (12 runs at once on 2 cores once restarted
/// healthy agents).
pub fn lockstep_next(
    expected: u8,
    answered: u8,
    waited: Duration,
    wall: Duration,
    starved: &[Duration; 7],
    hang_deadline: Duration,
) -> LockstepNext {
    let missing = expected & !answered;
    let ceiling = hang_deadline * HANG_CEILING;
    let left = |agent: AgentId| {
        let ran = waited.min(wall.saturating_sub(starved[agent.index()]));
        hang_deadline.saturating_sub(ran).min(ceiling.saturating_sub(wall))
    };
    let hung = AgentId::in_mask(missing).filter(|&agent| left(agent).is_zero()).fold(0, |mask, agent| mask | agent.bit());
    match AgentId::in_mask(missing).map(left).min() {
        None => LockstepNext::Step,
        Some(_) if hung != 0 => LockstepNext::Hung(hung),
        Some(soonest) => LockstepNext::Wait(soonest),
    }
}

/// However starved it reads, an agent that has not answered within this many hang
/// deadlines of wall time is hung.
pub const HANG_CEILING: u32 = 10;

/// Lockstep: how long physics has waited for a tick's answers, without the time it was not
/// running itself. Physics waits in slices of at most [`WAIT_SLICE`] and looks at the clock
/// after each; a look later than the slice asked for (plus [`STALL_TOLERANCE`] for the work
/// between looks) means physics was not scheduled for the difference, and neither, as far
/// as physics can tell, were the agents. (Without slices a stall inside one long wait that
/// an answer ended would hide in the wait.) A stopped or busy agent does not stall physics:
/// its slices end on time and the deadline runs.
#[derive(Debug, Clone, Copy)]
pub struct AnswerWait {
    started: Instant,
    last_look: Instant,
    asked: Duration,
    stalled: Duration,
}

/// Work between two looks at the clock that is not a stall (draining the subscribers,
/// telling the supervisor).
pub const STALL_TOLERANCE: Duration = Duration::from_millis(2);

/// The longest single wait for answers: a stall is measured to within this. Answers come
/// within a millisecond, so the slices cost a wake-up only while an agent is late.
pub const WAIT_SLICE: Duration = Duration::from_millis(10);

impl AnswerWait {
    pub fn new(now: Instant) -> AnswerWait {
        AnswerWait { started: now, last_look: now, asked: Duration::ZERO, stalled: Duration::ZERO }
    }

    /// Physics may wait up to `left` of the deadline: how long to wait now (one slice).
    pub fn slice(&mut self, left: Duration) -> Duration {
        self.asked = left.min(WAIT_SLICE);
        self.asked
    }

    /// How long since the wait began, stalls included.
    pub fn wall(&self, now: Instant) -> Duration {
        now.saturating_duration_since(self.started)
    }

    /// The time physics itself was not running while it waited (see [`AnswerWait`]).
    pub fn stalled(&self) -> Duration {
        self.stalled
    }

    /// Physics looks at the clock at `now`: how long it has waited, stalls excluded.
    pub fn waited(&mut self, now: Instant) -> Duration {
        let gap = now.saturating_duration_since(self.last_look);
        self.stalled += gap.saturating_sub(self.asked + STALL_TOLERANCE);
        self.last_look = now;
        self.asked = Duration::ZERO;
        now.saturating_duration_since(self.started).saturating_sub(self.stalled)
    }
}

/// What a command read on the realtime clock means.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Heard {
    /// From an incarnation that is down already: dropped.
    Stale,
    /// Counted; the first command of a new incarnation also ends its agent's down window
    /// (physics marks it joined at this tick).
    Counted { joins: bool },
}

/// The realtime clock's memory: each leg's newest command, the newest tick each agent
/// commanded, how long each agent has been silent, and, within a tick, who was heard.
#[derive(Debug, Clone)]
pub struct RealtimeLedger {
    latest: [Option<LegCommand>; 6],
    /// Per agent: one past the newest tick it sent a command of.
    commanded_until: [u64; 7],
    /// Ticks in a row in which an agent sent no command at all (not even a late one).
    silent: [u32; 7],
    hang_periods: u32,
    /// This tick: agents whose command of the tick is in, and agents heard from at all.
    fresh: u8,
    heard: u8,
}

/// What the end of a realtime tick found.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct TickEnd {
    /// Agents (bit mask) taking part whose command of the tick was not in: deadline misses.
    pub missed: u8,
    /// Agents silent for `hang_periods` ticks: hung, down from the tick given.
    pub hung: Vec<(AgentId, u64)>,
}

impl RealtimeLedger {
    pub fn new(hang_periods: u32) -> RealtimeLedger {
        RealtimeLedger { latest: [None; 6], commanded_until: [0; 7], silent: [0; 7], hang_periods, fresh: 0, heard: 0 }
    }

    /// A leg's command arrived during `tick`.
    pub fn leg_command(&mut self, command: LegCommand, tick: u64, liveness: &Liveness) -> Heard {
        let Some(leg) = LegId::from_index(command.leg as usize) else { return Heard::Stale };
        let agent = AgentId::Leg(leg);
        // A late command of an incarnation that is down is dropped; the first of the next
        // incarnation ends the down window.
        if command.incarnation < liveness.newest_incarnation(agent) {
            return Heard::Stale;
        }
        let joins = liveness.is_down_open(agent);
        self.count(agent, command.stamp.tick, tick);
        if self.latest[leg.index()].is_none_or(|l| l.stamp.tick <= command.stamp.tick) {
            self.latest[leg.index()] = Some(command);
        }
        Heard::Counted { joins }
    }

    /// The body agent's command of `commanded` arrived during `tick`.
    pub fn body_command(&mut self, commanded: u64, tick: u64, liveness: &Liveness) -> Heard {
        // The dead incarnation sent nothing from the first tick it missed on.
        let down_since = liveness.down_at(AgentId::Body, tick).filter(|w| w.join.is_none()).map(|w| w.from);
        let joins = down_since.is_some_and(|from| commanded >= from);
        self.count(AgentId::Body, commanded, tick);
        Heard::Counted { joins }
    }

    fn count(&mut self, agent: AgentId, commanded: u64, tick: u64) {
        if commanded == tick {
            self.fresh |= agent.bit();
        }
        self.heard |= agent.bit();
        let until = &mut self.commanded_until[agent.index()];
        *until = (*until).max(commanded + 1);
    }

    /// Per agent: one past the newest tick it sent a command of (for physics' deaths).
    pub fn commanded_until(&self) -> [u64; 7] {
        self.commanded_until
    }

    /// The tick is over: who missed it, who is hung. Starts the next tick's accounting.
    pub fn end_tick(&mut self, tick: u64, liveness: &Liveness) -> TickEnd {
        let mut end = TickEnd::default();
        for agent in AgentId::ALL {
            let silent = &mut self.silent[agent.index()];
            if !liveness.is_up(agent, tick) || liveness.is_down_open(agent) {
                *silent = 0;
                continue;
            }
            if self.fresh & agent.bit() == 0 {
                end.missed |= agent.bit();
            }
            // Late is not hung: an agent that still sends (older ticks' commands) is alive.
            *silent = if self.heard & agent.bit() != 0 { 0 } else { *silent + 1 };
            if *silent >= self.hang_periods {
                *silent = 0;
                end.hung.push((agent, self.commanded_until[agent.index()]));
            }
        }
        (self.fresh, self.heard) = (0, 0);
        end
    }

    /// The commands to apply: each live leg's newest; none for a leg that is down.
    pub fn commands(&mut self, liveness: &Liveness) -> [Option<LegCommand>; 6] {
        for leg in LegId::ALL {
            if liveness.is_down_open(AgentId::Leg(leg)) {
                self.latest[leg.index()] = None;
            }
        }
        self.latest
    }
}

#[cfg(test)]
mod tests {
    use schemas::{DownCause, Stamp};

    use super::*;

    const L2: AgentId = AgentId::Leg(LegId::L2);
    const MS: Duration = Duration::from_millis(1);

    fn command(leg: LegId, tick: u64, incarnation: u32) -> LegCommand {
        LegCommand { stamp: Stamp { tick, publish_ns: 0 }, leg: leg as u8, incarnation, ..LegCommand::default() }
    }

    #[test]
    fn a_lockstep_answer_needs_the_command_and_the_wake_up() {
        let mut answers = Answers::default();
        answers.command_in(AgentId::Body);
        assert_eq!(answers.answered(), 0, "the body's sample alone: it may still be delivering to the legs");
        answers.woke(&[6, 7]);
        assert_eq!(answers.answered(), AgentId::Body.bit(), "id 7 is the supervisor's, no agent's");
        answers.woke(&[LegId::L2.index()]);
        assert_eq!(answers.answered(), AgentId::Body.bit(), "L2 woke physics but its command is not in");
    }

    #[test]
    fn lockstep_steps_when_all_have_answered_waits_while_in_time_and_finds_the_rest_hung_after() {
        let all = AgentId::ALL.iter().fold(0, |m, a| m | a.bit());
        let fed = [Duration::ZERO; 7];
        assert_eq!(lockstep_next(all, all, 10 * MS, 10 * MS, &fed, 50 * MS), LockstepNext::Step);
        assert_eq!(lockstep_next(all, all & !L2.bit(), 10 * MS, 10 * MS, &fed, 50 * MS), LockstepNext::Wait(40 * MS));
        assert_eq!(lockstep_next(all, all & !L2.bit(), 50 * MS, 50 * MS, &fed, 50 * MS), LockstepNext::Hung(L2.bit()));
        assert_eq!(
            lockstep_next(all & !L2.bit(), all & !L2.bit(), 90 * MS, 90 * MS, &fed, 50 * MS),
            LockstepNext::Step,
            "a down agent is not waited for"
        );
    }

    #[test]
    fn an_agent_waiting_for_a_core_is_not_hung_but_a_stopped_one_beside_it_is() {
        let all = AgentId::ALL.iter().fold(0, |m, a| m | a.bit());
        let r1 = AgentId::Leg(LegId::R1);
        let mut starved = [Duration::ZERO; 7];
        starved[L2.index()] = 45 * MS;
        let late = all & !L2.bit() & !r1.bit();
        // 60 ms in: R1 (stopped: never on the run queue) is hung, L2 ran only 15 ms of it.
        assert_eq!(lockstep_next(all, late, 60 * MS, 60 * MS, &starved, 50 * MS), LockstepNext::Hung(r1.bit()));
        assert_eq!(lockstep_next(all & !r1.bit(), late, 60 * MS, 60 * MS, &starved, 50 * MS), LockstepNext::Wait(35 * MS));
        // Starved or not, an agent that had its cores for the whole deadline is hung.
        assert_eq!(lockstep_next(all & !r1.bit(), late, 95 * MS, 95 * MS, &starved, 50 * MS), LockstepNext::Hung(L2.bit()));
    }

    #[test]
    fn a_stall_of_physics_and_the_agents_wait_for_a_core_are_not_taken_off_twice() {
        let all = AgentId::ALL.iter().fold(0, |m, a| m | a.bit());
        let mut starved = [Duration::ZERO; 7];
        // 100 ms: physics ran 55 of them, L2 waited 60 for a core, much of it beside physics.
        starved[L2.index()] = 60 * MS;
        assert_eq!(lockstep_next(all, all & !L2.bit(), 55 * MS, 100 * MS, &starved, 50 * MS), LockstepNext::Wait(10 * MS));
        assert_eq!(lockstep_next(all, all & !L2.bit(), 60 * MS, 110 * MS, &starved, 50 * MS), LockstepNext::Hung(L2.bit()));
    }

    #[test]
    fn however_starved_it_reads_an_agent_silent_for_ten_deadlines_is_hung() {
        let all = AgentId::ALL.iter().fold(0, |m, a| m | a.bit());
        let starved = [490 * MS; 7];
        assert_eq!(lockstep_next(all, all & !L2.bit(), 490 * MS, 490 * MS, &starved, 50 * MS), LockstepNext::Wait(10 * MS));
        assert_eq!(lockstep_next(all, all & !L2.bit(), 500 * MS, 500 * MS, &starved, 50 * MS), LockstepNext::Hung(L2.bit()));
    }

    #[test]
    fn a_lockstep_wait_counts_the_time_physics_ran_and_not_a_stall_of_the_machine() {
        let start = Instant::now();
        let mut wait = AnswerWait::new(start);
        assert_eq!(wait.slice(40 * MS), WAIT_SLICE, "a long wait is cut into slices");
        assert_eq!(wait.waited(start + 4 * MS), 4 * MS, "woken early by an answer");
        assert_eq!(wait.slice(6 * MS), 6 * MS);
        assert_eq!(wait.waited(start + 10 * MS), 10 * MS, "a slice that ends on time: the deadline runs");
        wait.slice(40 * MS);
        let back = start + 2020 * MS;
        assert_eq!(wait.waited(back), 20 * MS + STALL_TOLERANCE, "a slice of 10 ms back after 2 s: physics was not running");
        assert_eq!(wait.waited(back + MS), 21 * MS + STALL_TOLERANCE, "a millisecond of work between looks is no stall");
    }

    #[test]
    fn a_realtime_command_of_the_tick_is_fresh_and_a_late_one_is_a_miss_but_not_a_hang() {
        let liveness = Liveness::new();
        let mut ledger = RealtimeLedger::new(3);
        assert_eq!(ledger.leg_command(command(LegId::L1, 5, 1), 5, &liveness), Heard::Counted { joins: false });
        ledger.leg_command(command(LegId::L2, 4, 1), 5, &liveness);
        let end = ledger.end_tick(5, &liveness);
        assert_eq!(end.missed & (AgentId::Leg(LegId::L1).bit() | L2.bit()), L2.bit(), "L2's command was of tick 4");
        assert!(end.hung.is_empty());
        assert_eq!(ledger.commands(&liveness)[LegId::L2.index()].map(|c| c.stamp.tick), Some(4), "its newest is applied");
    }

    #[test]
    fn a_realtime_agent_silent_for_hang_periods_ticks_is_hung_from_its_first_missing_tick() {
        let liveness = Liveness::new();
        let mut ledger = RealtimeLedger::new(3);
        ledger.leg_command(command(LegId::L2, 9, 1), 9, &liveness);
        assert!(ledger.end_tick(9, &liveness).hung.is_empty());
        for tick in 10..12 {
            assert!(ledger.end_tick(tick, &liveness).hung.iter().all(|(a, _)| *a != L2), "tick {tick}");
        }
        assert!(ledger.end_tick(12, &liveness).hung.contains(&(L2, 10)), "silent at 10, 11, 12: hung from 10");
    }

    #[test]
    fn a_down_incarnations_late_command_is_dropped_and_the_next_ones_first_joins() {
        let mut liveness = Liveness::new();
        liveness.mark_down(L2, 20, None, DownCause::Dead);
        let mut ledger = RealtimeLedger::new(3);
        assert_eq!(ledger.leg_command(command(LegId::L2, 19, 1), 21, &liveness), Heard::Stale, "the dead incarnation 1");
        assert_eq!(ledger.leg_command(command(LegId::L2, 22, 2), 22, &liveness), Heard::Counted { joins: true });
        liveness.set_join(L2, 22);
        assert_eq!(ledger.commands(&liveness)[LegId::L2.index()].map(|c| c.incarnation), Some(2));
    }
}

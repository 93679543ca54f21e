//! The physics agent's side of supervision (part of the `physics-agent` binary): the clock
//! decides which agents take part in which tick, and tells the supervisor.
//!
//! - At a tick with scheduled faults it *holds* before publishing the sensors, until the
//!   supervisor has sent the signals (and reaped what it killed): the fault acts exactly at
//!   that tick boundary.
//! - An agent the supervisor reports dead is down from the first tick physics has no command
//!   of; one that misses the hang deadline (lockstep), or sends nothing for `hang_periods`
//!   ticks (realtime), is down, hung, from the first tick it missed.
//! - Lockstep: a down agent's new incarnation joins `restart_delay` later; physics waits at
//!   the tick before for it to connect, so it hears that tick's states. One that has not
//!   connected within [`RESTART_CONNECT_TIMEOUT`] (it died or is stuck while starting) is
//!   down again, hung from its join tick, and the supervisor starts another. Realtime: it
//!   joins with its first command (one that never sends any stays down; the clock goes on).
//!
//! - A leg that goes down once more than its own restart intensity allows
//!   (`supervision.agent_max_restarts`), or that the supervisor killed for good (a `lose:`
//!   fault), is lost: down for good, never waited for again.
//!
//! Every decision is announced as a [`NoteKind::Down`] (or `Joined`) note, before the
//! sensors of the next tick: the supervisor's record of down windows is physics' own.

use std::time::{Duration, Instant};

use runtime::bus::{self, BusError, EventListener, EventNotifier, Pub, Sub};
use schemas::{AgentId, DownCause, Liveness, NoteKind, SupervisionNote, SupervisionSpec};

/// How long physics waits for the supervisor before giving up.
const SUPERVISOR_TIMEOUT: Duration = Duration::from_secs(30);

/// How long a new incarnation may take to connect (lockstep; the clock waits meanwhile).
/// Process start and iceoryx2 ports take 5-50 ms on a loaded machine; one still not
/// connected after this is not going to be.
const RESTART_CONNECT_TIMEOUT: Duration = Duration::from_secs(5);

/// Why the clock could not go on.
#[derive(Debug, thiserror::Error)]
pub enum ClockError {
    /// Not every agent (bit mask of the ready event ids, `connected`) connected before tick 0.
    #[error("agents not connected after {seconds} s (mask {connected:#b})")]
    NotConnected { seconds: f64, connected: u16 },
    #[error("the supervisor did not release tick {tick} within {seconds} s")]
    NotReleased { tick: u64, seconds: u64 },
    #[error(transparent)]
    Bus(#[from] BusError),
}

pub struct SupervisedClock {
    pub liveness: Liveness,
    notes_out: Pub<SupervisionNote>,
    notes_in: Sub<SupervisionNote>,
    supervisor_wake: EventNotifier,
    ready: EventListener,
    /// Agents (bit mask) that announced their ports since they last went down.
    announced: u8,
    /// Lockstep: ticks from going down to joining; realtime: `None` (join on first command).
    restart_delay_ticks: Option<u64>,
    /// Which legs going down are lost (their own restart intensity).
    supervision: SupervisionSpec,
    control_period: f64,
    /// Released notes the supervisor sent for ticks physics has not held at yet.
    releases: Vec<SupervisionNote>,
}

impl SupervisedClock {
    pub fn new(
        notes_out: Pub<SupervisionNote>,
        notes_in: Sub<SupervisionNote>,
        supervisor_wake: EventNotifier,
        ready: EventListener,
        lockstep: bool,
        supervision: SupervisionSpec,
        control_period: f64,
    ) -> SupervisedClock {
        let restart_delay_ticks = lockstep.then(|| supervision.restart_delay_ticks(control_period));
        SupervisedClock {
            liveness: Liveness::new(),
            notes_out,
            notes_in,
            supervisor_wake,
            ready,
            announced: 0,
            restart_delay_ticks,
            supervision,
            control_period,
            releases: Vec::new(),
        }
    }

    fn tell_supervisor(&self, mut note: SupervisionNote) -> Result<(), BusError> {
        note.stamp.publish_ns = bus::monotonic_ns();
        bus::send(&self.notes_out, note)?;
        bus::notify(&self.supervisor_wake, schemas::services::SUPERVISOR_WAKE_NOTE)
    }

    /// Physics published the messages of a tick: the supervisor may read them.
    pub fn tick_published(&self) -> Result<(), BusError> {
        bus::notify(&self.supervisor_wake, schemas::services::SUPERVISOR_WAKE_TICK)
    }

    /// Start barrier: wait until every leg, the body and the supervisor have their ports.
    pub fn await_start(&mut self, timeout: Duration) -> Result<(), ClockError> {
        let everyone = (1u16 << (schemas::services::READY_SUPERVISOR + 1)) - 1;
        let started = Instant::now();
        let mut connected = 0u16;
        while connected != everyone {
            for id in bus::wait_events(&self.ready, Duration::from_millis(100))? {
                connected |= 1 << id;
            }
            if started.elapsed() > timeout {
                return Err(ClockError::NotConnected { seconds: timeout.as_secs_f64(), connected });
            }
        }
        Ok(())
    }

    /// `agents` take no part from `from` on; the legs among them past their own restart
    /// intensity never again.
    pub fn mark_down(&mut self, agents: u8, from: u64, cause: DownCause) -> Result<(), BusError> {
        self.mark_down_or_lost(agents, 0, from, cause)
    }

    /// [`SupervisedClock::mark_down`], and those in `killed_for_good` are lost too.
    fn mark_down_or_lost(&mut self, agents: u8, killed_for_good: u8, from: u64, cause: DownCause) -> Result<(), BusError> {
        let join = self.restart_delay_ticks.map(|delay| from + delay);
        let mut lost = 0;
        for agent in AgentId::in_mask(agents) {
            let for_good = killed_for_good & agent.bit() != 0;
            if self.supervision.take_down(&mut self.liveness, agent, from, join, cause, for_good, self.control_period).lost {
                lost |= agent.bit();
            }
            self.announced &= !agent.bit();
        }
        let mut note = SupervisionNote::new(NoteKind::Down, from, agents);
        note.join_tick = join.unwrap_or(0);
        note.cause = cause as u8;
        note.lost = lost;
        self.tell_supervisor(note)
    }

    /// Realtime: `agent`'s new incarnation sent its first command at `tick`.
    pub fn mark_joined(&mut self, agent: AgentId, tick: u64) -> Result<(), BusError> {
        self.liveness.set_join(agent, tick);
        self.tell_supervisor(SupervisionNote::new(NoteKind::Joined, tick, agent.bit()))
    }

    /// Read the supervisor's notes: an agent it reports dead goes down (for good if the note
    /// says lost) from the first tick physics has no command of (`first_missing`, by agent
    /// index).
    pub fn take_deaths(&mut self, tick: u64, first_missing: [u64; 7]) -> Result<(), BusError> {
        for note in bus::drain(&self.notes_in)? {
            match note.kind() {
                NoteKind::Died => {
                    let already_down = self.already_down(tick);
                    for agent in AgentId::in_mask(note.agents) {
                        if already_down & agent.bit() == 0 {
                            self.mark_down_or_lost(agent.bit(), note.lost, first_missing[agent.index()], DownCause::Dead)?;
                        } else if let Some(join) = self.died_before_joining(agent, note.incarnation) {
                            // A new incarnation that crashes at start: down again from the
                            // tick it would have joined, without waiting for it to connect.
                            self.mark_down_or_lost(agent.bit(), note.lost, join, DownCause::Dead)?;
                        }
                    }
                }
                NoteKind::Released => self.releases.push(note),
                _ => {}
            }
        }
        Ok(())
    }

    /// Lockstep: the join tick of `agent`'s pending incarnation if that is the one that died
    /// (an older incarnation's death is old news: it is down already).
    fn died_before_joining(&self, agent: AgentId, incarnation: u32) -> Option<u64> {
        self.restart_delay_ticks?;
        let pending = self.liveness.windows().iter().rev().find(|w| w.agent == agent)?;
        (incarnation == self.liveness.newest_incarnation(agent) && !pending.lost).then_some(pending.join).flatten()
    }

    fn already_down(&self, tick: u64) -> u8 {
        AgentId::ALL
            .into_iter()
            .filter(|&a| !self.liveness.is_up(a, tick) || self.liveness.is_down_open(a))
            .fold(0, |mask, a| mask | a.bit())
    }

    /// Hold the clock at `tick` until the supervisor has sent its faults; the agents it
    /// killed are down from their first tick physics has no command of (`first_missing`, by
    /// agent index, at most `tick`): a leg killed before it answered the tick before (late on
    /// the realtime clock, or stopped) sends nothing more of it, and a tick it took part in
    /// would never be complete for the recorder.
    pub fn hold(&mut self, tick: u64, first_missing: [u64; 7], inbox: &EventListener) -> Result<(), ClockError> {
        self.tell_supervisor(SupervisionNote::new(NoteKind::Holding, tick, 0))?;
        let started = Instant::now();
        loop {
            self.take_deaths(tick, first_missing)?;
            if let Some(at) = self.releases.iter().position(|n| n.stamp.tick == tick) {
                let released = self.releases.remove(at);
                let killed = released.agents & !self.already_down(tick);
                for agent in AgentId::in_mask(killed) {
                    self.mark_down_or_lost(agent.bit(), released.lost, first_missing[agent.index()], DownCause::Dead)?;
                }
                return Ok(());
            }
            if started.elapsed() > SUPERVISOR_TIMEOUT {
                return Err(ClockError::NotReleased { tick, seconds: SUPERVISOR_TIMEOUT.as_secs() });
            }
            bus::wait_events(inbox, Duration::from_millis(100))?;
        }
    }

    /// Lockstep: wait until the new incarnations that join at `tick + 1` are connected; the
    /// ones not connected within [`RESTART_CONNECT_TIMEOUT`] are down again from that tick.
    ///
    /// A stale announcement is possible: a stuck incarnation that connects after the timeout
    /// but before the supervisor has killed it counts for its successor, which then only has
    /// until the hang deadline of the join tick to answer (else it is hung and restarted).
    pub fn await_joining(&mut self, tick: u64) -> Result<(), BusError> {
        let started = Instant::now();
        loop {
            // Anew each time round: one that died meanwhile no longer joins.
            let joining = self.liveness.joining_at(tick + 1);
            if self.announced & joining == joining {
                return Ok(());
            }
            for id in bus::wait_events(&self.ready, Duration::from_millis(20))? {
                if let Some(agent) = AgentId::from_index(id) {
                    self.announced |= agent.bit();
                }
            }
            self.take_deaths(tick, [tick; 7])?;
            if started.elapsed() > RESTART_CONNECT_TIMEOUT {
                let missing = joining & !self.announced;
                let names: Vec<String> = AgentId::in_mask(missing).map(|a| a.to_string()).collect();
                eprintln!(
                    "physics-agent: warning: restarted {} not connected within {} s: down again from tick {}, the supervisor starts another",
                    names.join(", "),
                    RESTART_CONNECT_TIMEOUT.as_secs(),
                    tick + 1
                );
                return self.mark_down(missing, tick + 1, DownCause::Hung);
            }
        }
    }
}

//! Why each leg's deadline miss on the realtime clock happened, so that what remains is
//! explained. A miss is a leg taking part in a tick whose command of that tick was not in by
//! the tick's end (`tick_policy`). Each miss gets one cause, the first that applies:
//!
//! - **down**: the leg turned out hung (silent for `supervision.hang_periods` ticks); the
//!   miss is one of its silent ticks. It comes first: a silent leg misses its ticks whether
//!   physics was on time or not, so physics' stalls during the silence do not explain them.
//! - **physics late**: physics started the tick more than [`LATE_START`] later than its own
//!   step of the previous tick explains (every tick starts about one step late: commands are
//!   applied and stepped once the window closed). Physics was not run (on this VM: the
//!   hypervisor's steal time, or the legs holding both cores), so the leg had less of the
//!   period to answer in, or its own wake-up was stalled with it.
//! - **answered late**: the leg's command of the tick came after the deadline (the leg
//!   was scheduled too late, or its step took too long); how late is kept.
//! - **skipped**: no command of that tick ever came: the leg answered a newer tick's
//!   sensors instead (it woke after the next sensors were out and took the newest).
//!
//! Legs send their commands in tick order, so a miss is open until the leg's next command:
//! a command of the missed tick answers it late, a newer one means it was skipped.

use std::time::Duration;

use schemas::{AgentId, LegId};

/// A tick started later than this beyond physics' own step is physics' stall.
pub const LATE_START: Duration = Duration::from_millis(1);

/// The misses of a run by cause (also the realtime benchmark's JSON `miss_causes`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct MissCounts {
    /// Physics started the tick more than [`LATE_START`] late.
    pub physics_late: u64,
    /// Silent ticks of a leg found hung.
    pub agent_down: u64,
    /// The leg's command of the tick came after the deadline ...
    pub agent_late: u64,
    /// ... by at most this much (us).
    pub agent_late_max_us: u64,
    /// The leg never answered the tick (it answered a newer one).
    pub agent_skipped: u64,
}

impl MissCounts {
    pub fn total(&self) -> u64 {
        self.physics_late + self.agent_down + self.agent_late + self.agent_skipped
    }

    /// The line the physics agent prints for the supervisor.
    pub fn to_line(&self) -> String {
        format!(
            "leg_miss_causes physics_late={} agent_down={} agent_late={} agent_late_max_us={} agent_skipped={}",
            self.physics_late, self.agent_down, self.agent_late, self.agent_late_max_us, self.agent_skipped
        )
    }

    /// Read [`MissCounts::to_line`] back; `None` for any other line.
    pub fn from_line(line: &str) -> Option<MissCounts> {
        let fields = line.strip_prefix("leg_miss_causes ")?;
        let mut counts = MissCounts::default();
        for field in fields.split_whitespace() {
            let (name, value) = field.split_once('=')?;
            let value: u64 = value.parse().ok()?;
            match name {
                "physics_late" => counts.physics_late = value,
                "agent_down" => counts.agent_down = value,
                "agent_late" => counts.agent_late = value,
                "agent_late_max_us" => counts.agent_late_max_us = value,
                "agent_skipped" => counts.agent_skipped = value,
                _ => return None,
            }
        }
        Some(counts)
    }
}

/// A miss whose cause is not known yet: when its tick's collection window ended, and
/// whether physics started that tick late (its cause unless the leg turns out hung).
#[derive(Debug, Clone, Copy)]
struct OpenMiss {
    tick: u64,
    deadline_ns: u64,
    physics_late: bool,
}

/// Attributes the misses of a run as they happen.
#[derive(Debug, Clone, Default)]
pub struct MissCauses {
    /// Per leg, its misses still open, oldest first.
    open: [Vec<OpenMiss>; 6],
    counts: MissCounts,
}

impl MissCauses {
    /// The legs in `missed` (agent bit mask; the body's bit is ignored) missed `tick`, which
    /// physics started `stalled` later than its own step explains and whose window closed
    /// at `deadline_ns`.
    pub fn missed(&mut self, tick: u64, missed: u8, stalled: Duration, deadline_ns: u64) {
        let physics_late = stalled > LATE_START;
        for leg in LegId::ALL.into_iter().filter(|&leg| missed & AgentId::Leg(leg).bit() != 0) {
            self.open[leg.index()].push(OpenMiss { tick, deadline_ns, physics_late });
        }
    }

    /// `leg`'s command of `commanded` arrived at `now_ns`.
    pub fn command(&mut self, leg: LegId, commanded: u64, now_ns: u64) {
        let counts = &mut self.counts;
        self.open[leg.index()].retain(|miss| {
            if miss.tick > commanded {
                true
            } else if miss.physics_late {
                counts.physics_late += 1;
                false
            } else if miss.tick == commanded {
                counts.agent_late += 1;
                counts.agent_late_max_us = counts.agent_late_max_us.max(now_ns.saturating_sub(miss.deadline_ns) / 1_000);
                false
            } else {
                counts.agent_skipped += 1;
                false
            }
        });
    }

    /// `leg` was found hung: its open misses are its silence.
    pub fn hung(&mut self, leg: LegId) {
        self.counts.agent_down += self.open[leg.index()].len() as u64;
        self.open[leg.index()].clear();
    }

    /// The run is over: a miss still open was never answered.
    pub fn finish(mut self) -> MissCounts {
        for miss in self.open.iter().flatten() {
            if miss.physics_late {
                self.counts.physics_late += 1;
            } else {
                self.counts.agent_skipped += 1;
            }
        }
        self.counts
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn l2() -> u8 {
        AgentId::Leg(LegId::L2).bit()
    }

    #[test]
    fn a_command_of_the_missed_tick_answers_it_late_and_keeps_how_late() {
        let mut causes = MissCauses::default();
        causes.missed(7, l2(), Duration::from_micros(200), 40_000_000);
        causes.command(LegId::L2, 7, 40_350_000);
        let counts = causes.finish();
        assert_eq!((counts.agent_late, counts.agent_late_max_us, counts.total()), (1, 350, 1));
    }

    #[test]
    fn a_newer_command_means_the_missed_tick_was_skipped() {
        let mut causes = MissCauses::default();
        causes.missed(7, l2(), Duration::ZERO, 40_000_000);
        causes.command(LegId::L2, 8, 40_900_000);
        assert_eq!(causes.finish(), MissCounts { agent_skipped: 1, ..MissCounts::default() });
    }

    #[test]
    fn a_tick_physics_started_late_is_physics_own_miss_whether_the_leg_answers_it_or_not() {
        let mut causes = MissCauses::default();
        let r1 = AgentId::Leg(LegId::R1).bit();
        causes.missed(3, l2() | r1 | AgentId::Body.bit(), Duration::from_millis(2), 20_000_000);
        causes.command(LegId::L2, 3, 20_400_000);
        assert_eq!(causes.finish(), MissCounts { physics_late: 2, ..MissCounts::default() });
    }

    #[test]
    fn the_silent_ticks_of_a_leg_found_hung_are_down_even_those_physics_started_late() {
        let mut causes = MissCauses::default();
        for tick in 10..13 {
            let stalled = if tick == 11 { Duration::from_millis(3) } else { Duration::ZERO };
            causes.missed(tick, l2(), stalled, tick * 5_000_000);
        }
        causes.hung(LegId::L2);
        assert_eq!(causes.finish(), MissCounts { agent_down: 3, ..MissCounts::default() });
    }

    #[test]
    fn the_line_for_the_supervisor_reads_back() {
        let counts = MissCounts { physics_late: 1, agent_down: 2, agent_late: 3, agent_late_max_us: 950, agent_skipped: 4 };
        assert_eq!(MissCounts::from_line(&counts.to_line()), Some(counts));
        assert_eq!(MissCounts::from_line("leg_deadline_misses=3"), None);
    }
}

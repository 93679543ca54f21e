//! The realtime clock's schedule: tick k is due to start at `anchor + k * period`, and its
//! commands are collected until tick k+1 is due.
//!
//! When physics itself starts a tick late by more than half a period (on this VM: the
//! hypervisor did not run the vCPU for a few to tens of milliseconds, measured as steal
//! time), the schedule *slips*: the anchor moves by the lateness, so the late tick still
//! gets a full period and the ticks after it are on time again. The alternative — catching
//! up — runs a burst of ticks with no time left for anyone to answer, and would count the
//! clock's own stall as a deadline miss of every leg in every tick of the burst (one 36 ms
//! stall: 45 misses). A slip is counted and reported instead; simulated time is not
//! affected (physics steps one control period per tick either way).

use std::time::{Duration, Instant};

#[derive(Debug, Clone)]
pub struct Schedule {
    anchor: Instant,
    period: Duration,
    slips: u64,
    slipped: Duration,
}

impl Schedule {
    pub fn new(start: Instant, period: Duration) -> Schedule {
        Schedule { anchor: start, period, slips: 0, slipped: Duration::ZERO }
    }

    /// When tick `tick` is due to start.
    pub fn due(&self, tick: u64) -> Instant {
        self.anchor + self.period * u32::try_from(tick).expect("fewer than 2^32 ticks")
    }

    /// Physics starts `tick` at `now`: how late that is against the schedule (before any
    /// slip); more than half a period late, the schedule slips by that much.
    pub fn start(&mut self, tick: u64, now: Instant) -> Duration {
        let late = now.saturating_duration_since(self.due(tick));
        if late > self.period / 2 {
            self.anchor += late;
            self.slips += 1;
            self.slipped += late;
        }
        late
    }

    /// The end of `tick`'s collection window: when the next tick is due.
    pub fn end(&self, tick: u64) -> Instant {
        self.due(tick + 1)
    }

    /// How often the schedule slipped, and by how much in all.
    pub fn slips(&self) -> (u64, Duration) {
        (self.slips, self.slipped)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PERIOD: Duration = Duration::from_millis(5);

    #[test]
    fn a_tick_on_time_ends_when_the_next_is_due() {
        let t0 = Instant::now();
        let mut schedule = Schedule::new(t0, PERIOD);
        assert_eq!(schedule.start(3, t0 + PERIOD * 3 + Duration::from_millis(1)), Duration::from_millis(1));
        assert_eq!(schedule.end(3), t0 + PERIOD * 4);
        assert_eq!(schedule.slips(), (0, Duration::ZERO));
    }

    #[test]
    fn a_tick_late_by_less_than_half_a_period_keeps_the_schedule() {
        let t0 = Instant::now();
        let mut schedule = Schedule::new(t0, PERIOD);
        schedule.start(1, t0 + PERIOD + Duration::from_millis(2));
        assert_eq!(schedule.end(1), t0 + PERIOD * 2);
    }

    #[test]
    fn a_stalled_tick_slips_the_schedule_and_still_gets_a_full_period() {
        let t0 = Instant::now();
        let mut schedule = Schedule::new(t0, PERIOD);
        let stall = Duration::from_millis(36);
        let now = t0 + PERIOD * 7 + stall;
        assert_eq!(schedule.start(7, now), stall);
        assert_eq!(schedule.end(7), now + PERIOD);
        assert_eq!(schedule.due(8), now + PERIOD, "the next tick is on time again");
        assert_eq!(schedule.slips(), (1, stall));
    }
}

//! The realtime clock's figures: how many leg commands miss their tick (per 10,000
//! leg-ticks), how late physics starts its ticks against the schedule (measured by physics
//! itself, `tick_start` in [`runtime::latency`]), how often that schedule slipped because
//! physics was not run for more than half a period, and how much CPU time the hypervisor
//! took from the VM meanwhile (steal time: a stall of the VM is not a fault of ours, but it
//! is in the figures). Every leg miss is attributed to a cause (`miss_causes`).

use runtime::latency::Series;
use schemas::Clock;
use serde::Serialize;

use physics_agent::miss_causes::MissCounts;

use crate::bench::BenchError;
use crate::bench::machine::steal_ms;
use crate::run::multi_process;
use crate::run::setup::RunSetup;
use crate::run::stop::StopRequest;

#[derive(Debug, Clone, Serialize)]
pub struct Realtime {
    pub leg_ticks: u64,
    pub deadline_misses: u64,
    pub misses_per_10k: f64,
    /// 99th percentile of how late physics started a tick (us): the step of the previous
    /// tick (about 1 ms) is part of it.
    pub tick_jitter_p99_us: f64,
    pub tick_start_p50_us: f64,
    pub tick_jitter_max_us: f64,
    /// The body agent's commands not in by their tick's end (not in `deadline_misses`).
    pub body_deadline_misses: u64,
    /// Ticks physics started more than half a period late, and the time lost in all (ms).
    pub clock_slips: u64,
    pub clock_slipped_ms: f64,
    /// CPU time the hypervisor took from this VM during the run (ms, all CPUs; null where
    /// the kernel does not report it).
    pub vm_steal_ms: Option<f64>,
    /// Agents restarted because they were silent for `supervision.hang_periods`: their
    /// down time is part of the figures above.
    pub restarts: usize,
    /// Every leg miss by its cause (`physics_agent::miss_causes`): they add up to
    /// `deadline_misses`.
    pub miss_causes: MissCounts,
}

/// Run `setup` for `ticks` on the realtime clock.
pub fn measure(setup: &RunSetup, ticks: u64, stop: &StopRequest) -> Result<Realtime, BenchError> {
    let steal_before = steal_ms();
    let facts = multi_process::run(setup, Clock::Realtime, ticks, stop, |_| {})?.completed()?;
    let vm_steal_ms = steal_before.zip(steal_ms()).map(|(before, after)| after - before);
    let start = facts.latency.percentiles(Series::TickStart).ok_or(BenchError::NoData("physics recorded no tick starts"))?;
    let leg_ticks = 6 * ticks;
    Ok(Realtime {
        leg_ticks,
        deadline_misses: facts.leg_deadline_misses,
        misses_per_10k: facts.leg_deadline_misses as f64 * 1e4 / leg_ticks as f64,
        tick_jitter_p99_us: start.p99_us,
        tick_start_p50_us: start.p50_us,
        tick_jitter_max_us: start.max_us,
        body_deadline_misses: facts.deadline_misses - facts.leg_deadline_misses,
        clock_slips: facts.clock_slips,
        clock_slipped_ms: facts.clock_slipped_us as f64 / 1e3,
        vm_steal_ms,
        restarts: facts.faults.records().len(),
        miss_causes: facts.leg_miss_causes,
    })
}

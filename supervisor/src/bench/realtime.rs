//! The realtime clock's figures: how many leg commands miss their tick (per 10,000
//! leg-ticks), and how far each tick starts from its schedule. The tick start is measured
//! in-band: physics stamps the body state at the start of every tick, so tick k's error is
//! `publish(k) - publish(0) - k * period` (relative to tick 0; `CLOCK_MONOTONIC`).

use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use schemas::bus::Clock;
use serde::Serialize;

use crate::harness::RunSetup;
use crate::multi_process;

#[derive(Debug, Clone, Serialize)]
pub struct Realtime {
    pub leg_ticks: u64,
    pub deadline_misses: u64,
    pub misses_per_10k: f64,
    /// 99th percentile of the absolute tick start error (us).
    pub tick_jitter_p99_us: f64,
    pub tick_jitter_max_us: f64,
    /// The body agent's commands not in by their tick's end (not in `deadline_misses`).
    pub body_deadline_misses: u64,
    /// Agents restarted because they were silent for `supervision.hang_periods`: their
    /// down time is part of the figures above.
    pub restarts: usize,
}

/// Run `setup` for `ticks` on the realtime clock.
pub fn measure(setup: &RunSetup, ticks: u64, stop: &Arc<AtomicBool>) -> Result<Realtime, String> {
    let period_ns = setup.robot.physics.control_period * 1e9;
    let mut starts: Vec<u64> = Vec::with_capacity(ticks as usize);
    let (_, facts) = multi_process::run(setup, Clock::Realtime, ticks, stop, |tick, _| starts.push(tick.body_state.stamp.publish_ns))
        .map_err(|e| e.to_string())?;
    let first = starts.first().copied().unwrap_or(0) as f64;
    let mut errors: Vec<f64> = starts
        .iter()
        .enumerate()
        .map(|(k, &start)| (start as f64 - first - k as f64 * period_ns).abs() / 1e3)
        .collect();
    errors.sort_by(f64::total_cmp);
    let percentile = |q: f64| errors.get(((errors.len().saturating_sub(1)) as f64 * q).round() as usize).copied().unwrap_or(0.0);
    let leg_ticks = 6 * ticks;
    Ok(Realtime {
        leg_ticks,
        deadline_misses: facts.leg_deadline_misses,
        misses_per_10k: facts.leg_deadline_misses as f64 * 1e4 / leg_ticks as f64,
        tick_jitter_p99_us: percentile(0.99),
        tick_jitter_max_us: percentile(1.0),
        body_deadline_misses: facts.deadline_misses - facts.leg_deadline_misses,
        restarts: facts.faults.records().len(),
    })
}

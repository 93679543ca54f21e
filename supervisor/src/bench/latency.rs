//! `hexapod bench latency`: the robot's hops measured in-band during a lockstep run of all
//! nine processes (the standard free-gait run), then the transport baseline of the same
//! topology ([`crate::bench::baseline`]) at the rate the robot ticked, over iceoryx2 and
//! Unix datagram sockets, blocking and spin-then-block, in the same invocation; and the
//! robot once more with L1, L2, L3 on a host daemon over Zenoh on loopback TCP (`transport:
//! "zenoh"`): its rows are the hops those three legs recorded (`sensors`: physics to leg
//! across the bridge; `state`: neighbours' states, the right legs' across it; `reaction`),
//! while physics' `command` hop mixes bridged and local legs and is left out.
//!
//! Read the robot's `state` hop with care: a leg reads its neighbours' states when it needs
//! them, at its next tick (lockstep takes the previous tick's states), so that hop holds the
//! rest of the tick and physics' step; the baseline's legs wait for the same tick's states,
//! so there the hop is a wake-up.

use std::time::{Duration, Instant};

use runtime::latency::{LatencyRecorder, Percentiles, Series};
use schemas::{Clock, LegId};
use serde::Serialize;

use crate::bench::BenchError;
use crate::bench::baseline::link::{Transport, Wait};
use crate::bench::baseline::{self, BaselineSpec};
use crate::run::multi_process;
use crate::run::remote::loopback::LoopbackHost;
use crate::run::setup::RunSetup;
use crate::run::stop::StopRequest;

/// The legs the Zenoh rows place on the loopback host daemon.
const REMOTE_LEGS: [LegId; 3] = [LegId::L1, LegId::L2, LegId::L3];

/// One row of the JSON (names kept across versions).
#[derive(Debug, Clone, Serialize)]
pub struct LatencyRow {
    pub system: &'static str,
    pub transport: &'static str,
    pub wait: &'static str,
    pub pinned: bool,
    pub hop: &'static str,
    /// `count`, `p50_us`, `p90_us`, `p99_us`, `p999_us`, `max_us`.
    #[serde(flatten)]
    pub percentiles: Percentiles,
}

/// One measured configuration: its label and merged histograms.
#[derive(Debug, Clone)]
pub struct Measured {
    pub system: &'static str,
    /// `iceoryx2`, `uds` or `zenoh`.
    pub transport: &'static str,
    pub wait: Wait,
    pub pinned: bool,
    pub latency: LatencyRecorder,
}

impl Measured {
    pub fn label(&self) -> String {
        let pinned = if self.pinned { ", pinned" } else { "" };
        format!("{} {} {}{pinned}", self.system, self.transport, self.wait.name())
    }

    /// One row per hop this configuration recorded.
    pub fn rows(&self) -> Vec<LatencyRow> {
        Series::HOPS
            .into_iter()
            .filter_map(|hop| {
                let percentiles = self.latency.percentiles(hop)?;
                Some(LatencyRow {
                    system: self.system,
                    transport: self.transport,
                    wait: self.wait.name(),
                    pinned: self.pinned,
                    hop: hop.name(),
                    percentiles,
                })
            })
            .collect()
    }
}

#[derive(Debug, Clone)]
pub struct LatencyResult {
    pub measured: Vec<Measured>,
    /// Ticks per second of the robot's run: the baseline's rate.
    pub rate_hz: f64,
    pub ticks: u64,
}

impl LatencyResult {
    pub fn rows(&self) -> Vec<LatencyRow> {
        self.measured.iter().flat_map(Measured::rows).collect()
    }
}

#[derive(Debug, Clone, Copy)]
pub struct LatencyOptions {
    pub spin: Duration,
    /// Also run the baseline pinned (clock on CPU 0, legs on CPU 1).
    pub pin: bool,
}

/// Run the robot for `ticks`, then every baseline configuration for as many ticks.
pub fn measure(
    setup: &RunSetup,
    ticks: u64,
    options: LatencyOptions,
    stop: &StopRequest,
    mut progress: impl FnMut(&str),
) -> Result<LatencyResult, BenchError> {
    progress(&format!("hexapod: 9 processes, lockstep, {ticks} ticks"));
    let mut first_tick: Option<Instant> = None;
    let mut last_tick = Instant::now();
    let facts = multi_process::run(setup, Clock::Lockstep, ticks, stop, |_| {
        let now = Instant::now();
        first_tick.get_or_insert(now);
        last_tick = now;
    })?
    .completed()?;
    let ticked_for = last_tick.duration_since(first_tick.ok_or(BenchError::NoData("the robot ran no tick"))?).as_secs_f64();
    let rate_hz = ticks.saturating_sub(1).max(1) as f64 / ticked_for.max(1e-6);
    let mut measured = vec![Measured {
        system: "hexapod",
        transport: Transport::Iceoryx2.name(),
        wait: Wait::Block,
        pinned: false,
        latency: facts.latency,
    }];
    progress(&format!("hexapod: L1, L2, L3 on a loopback host daemon over Zenoh, lockstep, {ticks} ticks"));
    let host = LoopbackHost::start()?;
    let facts = multi_process::run(&host.placing(setup, &REMOTE_LEGS), Clock::Lockstep, ticks, stop, |_| {})?.completed()?;
    drop(host);
    if !facts.faults.records().is_empty() {
        return Err(BenchError::Restarted("the robot with legs over Zenoh"));
    }
    // Legs record the sensors, state and reaction hops; physics the command hop (not theirs).
    let mut bridged = LatencyRecorder::new();
    for (process, recorder) in &facts.latency_by_process {
        if REMOTE_LEGS.iter().any(|leg| process.starts_with(&format!("leg-{leg}-"))) {
            bridged.merge(recorder);
        }
    }
    measured.push(Measured { system: "hexapod", transport: "zenoh", wait: Wait::Block, pinned: false, latency: bridged });
    let placements: &[bool] = if options.pin { &[false, true] } else { &[false] };
    for &pinned in placements {
        for transport in [Transport::Iceoryx2, Transport::Uds] {
            for wait in [Wait::Block, Wait::SpinThenBlock { spin: options.spin }] {
                if stop.requested().is_some() {
                    return Err(BenchError::Interrupted);
                }
                let spec = BaselineSpec { transport, wait, pinned, ticks, rate_hz };
                let entry = Measured { system: "baseline", transport: transport.name(), wait, pinned, latency: LatencyRecorder::new() };
                progress(&format!("{}: 7 processes, {ticks} ticks at {rate_hz:.0} Hz", entry.label()));
                measured.push(Measured { latency: baseline::run(&spec)?, ..entry });
            }
        }
    }
    Ok(LatencyResult { measured, rate_hz, ticks })
}

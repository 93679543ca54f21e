//! The cost of distribution as one number: the same run (seed, robot, duration) executed as
//! nine processes in lockstep and in one process, one after the other in one invocation;
//! and once more with three legs (L1, L2, L3) on a host daemon over Zenoh on loopback TCP.
//! Real-time factor = simulated time / wall time of the whole run, start-up included; the
//! physics step and control tick costs come from the in-process run, where each is timed
//! on its own.
//!
//! What bounds the ratio, from the CPU time the kernel accounted to each run: the
//! multi-process run cannot take less wall time than physics' stepping thread spent on the
//! CPU (it steps every tick, one after the other), nor less than all its processes' CPU time
//! spread over the machine's cores. So the ratio is at most in-process wall / physics'
//! thread CPU, and at most cores x in-process wall / multi-process CPU.

use std::time::Instant;

use runtime::cpu;
use schemas::{Clock, LegId};
use serde::Serialize;

use crate::bench::BenchError;
use crate::bench::machine::Machine;
use crate::run::remote::loopback::LoopbackHost;
use crate::run::setup::RunSetup;
use crate::run::stop::StopRequest;
use crate::run::{in_process, multi_process};

#[derive(Debug, Clone, Serialize)]
pub struct Throughput {
    pub multi_process_rtf: f64,
    pub in_process_rtf: f64,
    /// multi-process RTF / in-process RTF.
    pub ratio: f64,
    /// Multi-process with L1, L2, L3 on a host daemon on this machine, bridged over Zenoh
    /// on loopback TCP (both hosts share the machine's cores).
    pub legs_remote_rtf: f64,
    /// One physics step (`physics.dt` of simulated time), in-process (us).
    pub physics_step_us: f64,
    /// Physics per 1 ms of simulated time, whatever `physics.dt` is (us).
    pub physics_us_per_simulated_ms: f64,
    /// One control tick of the six legs and the body, in-process (us).
    pub control_tick_us: f64,
    pub sim_time_s: f64,
    pub multi_process_wall_s: f64,
    pub in_process_wall_s: f64,
    /// When a tick's commands act: "serial" or "overlapped" (`physics.tick_schedule`).
    pub tick_schedule: &'static str,
    /// CPU time (user + system) of all nine processes and the supervisor in the
    /// multi-process run (s).
    pub multi_process_cpu_s: f64,
    /// Of that, physics' stepping thread (s).
    pub physics_thread_cpu_s: f64,
    /// CPU time of the in-process run (s).
    pub in_process_cpu_s: f64,
    /// The highest ratio physics' thread allows: in-process wall / physics' thread CPU.
    pub ratio_bound_physics_thread: f64,
    /// The highest ratio the machine's cores allow: cores x in-process wall / multi-process CPU.
    pub ratio_bound_cores: f64,
}

/// Run `setup` for `ticks` both ways; `progress` hears what is running.
pub fn measure(setup: &RunSetup, ticks: u64, stop: &StopRequest, mut progress: impl FnMut(&str)) -> Result<Throughput, BenchError> {
    let period = setup.robot.physics.control_period;
    let sim_time = ticks as f64 * period;
    progress("multi-process lockstep run (9 processes)");
    let started = Instant::now();
    let (own_cpu, children_cpu) = (cpu::this_process(), cpu::reaped_children());
    let facts = multi_process::run(setup, Clock::Lockstep, ticks, stop, |_| {})?.completed()?;
    let multi_wall = started.elapsed().as_secs_f64();
    let multi_cpu = ((cpu::this_process() - own_cpu) + (cpu::reaped_children() - children_cpu)).as_secs_f64();
    let physics_thread_cpu = facts.physics_thread_cpu_us as f64 * 1e-6;

    progress("multi-process lockstep run, L1, L2, L3 on a loopback host daemon over Zenoh");
    let host = LoopbackHost::start()?;
    let remote = host.placing(setup, &[LegId::L1, LegId::L2, LegId::L3]);
    let started = Instant::now();
    let facts = multi_process::run(&remote, Clock::Lockstep, ticks, stop, |_| {})?.completed()?;
    let remote_wall = started.elapsed().as_secs_f64();
    drop(host);
    if !facts.faults.records().is_empty() {
        return Err(BenchError::Restarted("the run with legs remote"));
    }

    progress("in-process run");
    let started = Instant::now();
    let own_cpu = cpu::this_process();
    let ran = in_process::run(setup, ticks, stop, |_| {});
    if let Some(stopped) = ran.stopped_by.as_error() {
        return Err(stopped.into());
    }
    let costs = ran.costs;
    let in_wall = started.elapsed().as_secs_f64();
    let in_cpu = (cpu::this_process() - own_cpu).as_secs_f64();
    let steps = costs.ticks * u64::from(setup.robot.physics.substeps());
    let physics_step_us = costs.physics.as_secs_f64() * 1e6 / steps.max(1) as f64;
    let (multi_process_rtf, in_process_rtf) = (sim_time / multi_wall, sim_time / in_wall);
    Ok(Throughput {
        multi_process_rtf,
        in_process_rtf,
        ratio: multi_process_rtf / in_process_rtf,
        legs_remote_rtf: sim_time / remote_wall,
        physics_step_us,
        physics_us_per_simulated_ms: physics_step_us / (setup.robot.physics.dt * 1e3),
        control_tick_us: costs.control.as_secs_f64() * 1e6 / costs.ticks.max(1) as f64,
        sim_time_s: sim_time,
        multi_process_wall_s: multi_wall,
        in_process_wall_s: in_wall,
        tick_schedule: setup.robot.physics.tick_schedule.as_str(),
        multi_process_cpu_s: multi_cpu,
        physics_thread_cpu_s: physics_thread_cpu,
        in_process_cpu_s: in_cpu,
        ratio_bound_physics_thread: in_wall / physics_thread_cpu.max(f64::MIN_POSITIVE),
        ratio_bound_cores: Machine::this().cores as f64 * in_wall / multi_cpu.max(f64::MIN_POSITIVE),
    })
}

//! The transport baseline of `hexapod bench latency`: the robot's topology and messages
//! without its work (see [`node`]), run as seven processes of the `latency-baseline`
//! binary over iceoryx2 or Unix datagram sockets ([`link`]), at the rate the robot ran, so
//! the robot's hops can be read against what the transport alone costs on this machine.

pub mod link;
pub mod node;

use std::path::Path;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use runtime::bus::{self, RunPaths};
use runtime::latency::LatencyRecorder;
use schemas::LegId;

use self::link::{Role, Transport, Wait};
use crate::bench::BenchError;
use crate::run::multi_process::{sibling, unique_namespace};
use crate::run::registry;

/// One baseline run.
#[derive(Debug, Clone, Copy)]
pub struct BaselineSpec {
    pub transport: Transport,
    pub wait: Wait,
    /// Clock on CPU 0, legs on CPU 1 (`sched_setaffinity`): the `sensors` and `command` hops
    /// cross cores, the `state` hop stays on one.
    pub pinned: bool,
    pub ticks: u64,
    pub rate_hz: f64,
}

/// How long a baseline run may take beyond its ticks at its rate.
const SLACK: Duration = Duration::from_secs(20);

/// Run the seven processes; their histograms merged.
pub fn run(spec: &BaselineSpec) -> Result<LatencyRecorder, BenchError> {
    registry::clean_stale();
    let paths = registry::create(&unique_namespace())?;
    let result = run_in(spec, &paths);
    bus::remove_run_resources(&paths);
    result
}

fn run_in(spec: &BaselineSpec, paths: &RunPaths) -> Result<LatencyRecorder, BenchError> {
    let binary = sibling("latency-baseline")?;
    let mut children: Vec<(String, Child)> = Vec::new();
    let roles = LegId::ALL.into_iter().map(Role::Leg).chain([Role::Clock]);
    let outcome = (|| {
        for role in roles {
            let child = spawn(&binary, spec, paths, role)?;
            if spec.pinned {
                pin(child.id(), if role == Role::Clock { 0 } else { 1 })?;
            }
            children.push((role_name(role), child));
        }
        let deadline = Instant::now() + Duration::from_secs_f64(spec.ticks as f64 / spec.rate_hz) + SLACK;
        for (name, child) in &mut children {
            let status = loop {
                if let Some(status) = child.try_wait().map_err(|e| process_failed(name, format!("could not be waited for: {e}")))? {
                    break status;
                }
                if Instant::now() > deadline {
                    return Err(process_failed(name, "did not finish in time".into()));
                }
                std::thread::sleep(Duration::from_millis(20));
            };
            if !status.success() {
                return Err(process_failed(name, format!("failed ({status})")));
            }
        }
        Ok(LatencyRecorder::load_dir(&paths.latency_dir())?)
    })();
    for (_, child) in &mut children {
        let _ = child.kill();
        let _ = child.wait();
    }
    outcome
}

pub fn role_name(role: Role) -> String {
    match role {
        Role::Clock => "clock".to_string(),
        Role::Leg(leg) => leg.to_string(),
    }
}

fn process_failed(name: &str, what: String) -> BenchError {
    BenchError::BaselineProcess { name: name.to_string(), what }
}

fn spawn(binary: &Path, spec: &BaselineSpec, paths: &RunPaths, role: Role) -> Result<Child, BenchError> {
    let spin_us = match spec.wait {
        Wait::Block => 0,
        Wait::SpinThenBlock { spin } => spin.as_micros() as u64,
    };
    Command::new(binary)
        .args(["--role", &role_name(role), "--transport", spec.transport.name(), "--wait", spec.wait.name()])
        .args(["--spin-us", &spin_us.to_string(), "--ticks", &spec.ticks.to_string(), "--rate-hz", &spec.rate_hz.to_string()])
        .args(["--namespace", paths.namespace.as_str()])
        .arg("--run-dir")
        .arg(&paths.dir)
        .env(bus::SUPERVISOR_PID_ENV, std::process::id().to_string())
        .stdin(Stdio::null())
        .spawn()
        .map_err(|source| BenchError::Spawn { binary: binary.to_path_buf(), source })
}

/// Keep process `pid` on `cpu` (or on the last CPU of a smaller machine).
fn pin(pid: u32, cpu: usize) -> Result<(), BenchError> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut set = nix::sched::CpuSet::new();
    let pin_error = |source| BenchError::Pin { pid, cpu, source };
    set.set(cpu.min(cores - 1)).map_err(pin_error)?;
    nix::sched::sched_setaffinity(nix::unistd::Pid::from_raw(pid as i32), &set).map_err(pin_error)
}

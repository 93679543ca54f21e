//! `hexapod fault kill L2` / `hexapod fault stop R1 --for 0.5` / `hexapod fault lose L2`: a
//! fault injected into a live run from another shell. The run's supervisor sends the signal,
//! then heals the agent (a lost leg is not restarted: the others walk on).

use std::time::Duration;

use clap::{Args, Subcommand};
use schemas::AgentId;
use supervisor::run::control::{self, Request};
use supervisor::run::faults::FaultKind;
use supervisor::run::registry;

use crate::cli::failure::Failure;
use crate::cli::values;

#[derive(Debug, Subcommand)]
pub enum FaultCommand {
    /// SIGKILL an agent's process.
    Kill(Target),
    /// SIGKILL a leg's process and never restart it: physics folds the leg up, the others
    /// walk on.
    Lose(Target),
    /// SIGSTOP an agent's process, SIGCONT it after --for seconds.
    Stop {
        #[command(flatten)]
        target: Target,
        /// How long the process stays stopped (s, wall time).
        #[arg(long = "for", value_name = "SECONDS", allow_negative_numbers = true, value_parser = values::positive)]
        seconds: f64,
    },
}

#[derive(Debug, Args)]
pub struct Target {
    /// L1, L2, L3, R1, R2, R3 or body.
    #[arg(value_parser = |s: &str| s.parse::<AgentId>())]
    agent: AgentId,
    /// The run's namespace (see `hexapod ps`); needed when several runs are live.
    #[arg(long, value_name = "NAMESPACE")]
    run: Option<String>,
}

pub fn run(command: FaultCommand) -> Result<(), Failure> {
    let (kind, target) = match command {
        FaultCommand::Kill(target) => (FaultKind::Kill, target),
        FaultCommand::Lose(target) => {
            if target.agent == AgentId::Body {
                return Err(Failure::BadInput("hexapod fault lose body: the body cannot be lost: allowed are the legs L1..R3".into()));
            }
            (FaultKind::Lose, target)
        }
        FaultCommand::Stop { target, seconds } => (FaultKind::Stop { seconds }, target),
    };
    let found = registry::choose_live(target.run.as_deref())?;
    let request = Request::Fault { kind, target: target.agent };
    let reply = control::ask(&found.paths.control_socket(), request, Duration::from_secs(10))?;
    if reply["ok"] != true {
        return Err(Failure::Runtime(format!("run {}: {}", found.info.namespace, reply["error"].as_str().unwrap_or("refused"))));
    }
    let (done, then) = match kind {
        FaultKind::Kill => ("killed", "its supervisor restarts it"),
        FaultKind::Stop { .. } => ("stopped", "its supervisor restarts it if it misses the hang deadline"),
        FaultKind::Lose => ("lost", "never restarted: physics folds it up, the others walk on"),
    };
    println!(
        "{done} {} (pid {}) of run {} at t = {:.2} s; {then}",
        target.agent,
        reply["pid"],
        found.info.namespace,
        reply["sim_time_s"].as_f64().unwrap_or(0.0)
    );
    Ok(())
}

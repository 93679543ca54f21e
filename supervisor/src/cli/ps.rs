//! `hexapod ps`: the runs on this machine, and `--clean` for the leftovers of dead ones.

use std::time::Duration;

use clap::Args;
use supervisor::run::control::{self, Request};
use supervisor::run::registry;

use crate::cli::failure::Failure;

#[derive(Debug, Args)]
pub struct PsArgs {
    /// Remove the directories, iceoryx2 files and shared memory of runs whose supervisor is
    /// gone.
    #[arg(long)]
    clean: bool,
    /// Print the live runs' status as JSON (one array).
    #[arg(long)]
    json: bool,
}

pub fn run(args: PsArgs) -> Result<(), Failure> {
    if args.clean {
        for namespace in registry::clean_stale() {
            eprintln!("removed the leftovers of dead run {namespace}");
        }
    }
    let found = registry::find_runs();
    let mut statuses = Vec::new();
    for run in &found {
        if !run.live {
            if !args.json {
                println!("{}  stale: supervisor {} is gone (hexapod ps --clean removes it)", run.info.namespace, run.info.supervisor_pid);
            }
            continue;
        }
        match control::ask(&run.paths.control_socket(), Request::Status, Duration::from_secs(2)) {
            Ok(status) => statuses.push(status),
            Err(error) => eprintln!("{}: {error}", run.info.namespace),
        }
    }
    if args.json {
        println!("{}", serde_json::Value::Array(statuses));
        return Ok(());
    }
    if found.iter().all(|r| !r.live) {
        println!("no live hexapod runs");
    }
    for status in &statuses {
        print!("{}", status_table(status));
    }
    Ok(())
}

fn status_table(status: &serde_json::Value) -> String {
    let mut text = format!(
        "{}  supervisor pid {}, physics pid {}, {} clock, t = {:.2} of {:.2} s\n",
        status["namespace"].as_str().unwrap_or("?"),
        status["supervisor_pid"],
        status["physics_pid"],
        status["clock"].as_str().unwrap_or("?"),
        status["sim_time_s"].as_f64().unwrap_or(0.0),
        status["duration_s"].as_f64().unwrap_or(0.0),
    );
    for agent in status["agents"].as_array().into_iter().flatten() {
        text += &format!(
            "  {:<5} pid {:<8} incarnation {:<3} {:<10} {}\n",
            agent["agent"].as_str().unwrap_or("?"),
            agent["pid"],
            agent["incarnation"],
            agent["status"].as_str().unwrap_or("?"),
            agent["host"].as_str().unwrap_or("local"),
        );
    }
    text
}

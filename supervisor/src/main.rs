//! `hexapod`: run, inspect and measure the decentralised hexapod.

mod cli_values;
mod commands;
mod failure;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

use crate::failure::Failure;

/// A six-legged robot whose legs are independent processes coordinating by local rules.
///
/// Units are SI everywhere (m, rad, s). Every command uses the built-in robot unless
/// `--config FILE` names another description (see `hexapod config show`).
/// Exit codes: 0 success, 1 runtime failure, 2 bad input.
#[derive(Debug, Parser)]
#[command(name = "hexapod", version, about, long_about = None, propagate_version = true)]
struct Cli {
    /// Robot description (TOML) replacing the built-in robot.
    #[arg(long, global = true, value_name = "FILE")]
    config: Option<PathBuf>,

    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Walk the robot in physics and print a summary.
    Run(commands::run::RunArgs),
    /// Leg kinematics: forward, inverse, workspace.
    #[command(subcommand)]
    Kinematics(commands::kinematics::KinematicsCommand),
    /// The periodic gaits: duty factor, support legs and speed (the paper's Table 2).
    Gaits(commands::gaits::GaitsArgs),
    /// Rebuild the index of an unfinished recording (e.g. after the supervisor was killed).
    Recover {
        /// The damaged MCAP file.
        input: PathBuf,
        /// Where to write the repaired copy.
        output: PathBuf,
    },
    /// Figures (PNG), summary.json and index.html from a recording.
    Report(commands::report::ReportArgs),
    /// Show or check a robot description.
    #[command(subcommand)]
    Config(commands::config::ConfigCommand),
    /// List the runs on this machine (namespace, pids, incarnations, simulation time).
    Ps(commands::ps::PsArgs),
    /// Inject a fault into a live run: kill or stop one of its agents.
    #[command(subcommand)]
    Fault(commands::fault::FaultCommand),
    /// Many in-process runs over seeds and speeds (in parallel), summarised per speed.
    Sweep(commands::sweep::SweepArgs),
    /// Benchmarks of the running system (use a release build).
    #[command(subcommand)]
    Bench(commands::bench::BenchCommand),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let config = cli.config.as_deref();
    let result = match cli.command {
        Command::Run(args) => commands::run::run(args, config),
        Command::Kinematics(command) => commands::kinematics::run(command, config),
        Command::Config(command) => commands::config::run(command, config),
        Command::Gaits(args) => commands::gaits::run(args, config),
        Command::Ps(args) => commands::ps::run(args),
        Command::Fault(command) => commands::fault::run(command),
        Command::Bench(command) => commands::bench::run(command, config),
        Command::Sweep(args) => commands::sweep::run(args, config),
        Command::Report(args) => commands::report::run(args),
        Command::Recover { input, output } => commands::kinematics::check_output_path(&output).and_then(|()| {
            let copied = supervisor::record::recover(&input, &output).map_err(Failure::BadInput)?;
            println!("recovered {copied} messages from {} into {}", input.display(), output.display());
            Ok(())
        }),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(failure) => {
            eprintln!("error: {failure}");
            ExitCode::from(failure.exit_code() as u8)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::CommandFactory;

    #[test]
    fn cli_is_well_formed() {
        Cli::command().debug_assert();
    }
}

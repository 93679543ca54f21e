//! `hexapod`: run, inspect and measure the decentralised hexapod.

mod cli;

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// A six-legged robot whose legs are independent processes coordinating by local rules.
///
/// Units are SI everywhere (m, rad, s). Every command uses the built-in robot unless
/// `--config FILE` names another description (see `hexapod config show`).
/// Exit codes: 0 success, 1 runtime failure, 2 bad input, 128 + n for a run stopped by
/// signal n (130 Ctrl-C, 143 SIGTERM, 129 hang-up; its summary and recording are written).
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
    Run(cli::run::RunArgs),
    /// Leg kinematics: forward, inverse, workspace.
    #[command(subcommand)]
    Kinematics(cli::kinematics::KinematicsCommand),
    /// The periodic gaits: duty factor, support legs and speed (the paper's Table 2).
    Gaits(cli::gaits::GaitsArgs),
    /// Rebuild the index of an unfinished recording (e.g. after the supervisor was killed).
    Recover(cli::recover::RecoverArgs),
    /// Figures (PNG), summary.json and index.html from a recording.
    Report(cli::report::ReportArgs),
    /// Show or check a robot description.
    #[command(subcommand)]
    Config(cli::config::ConfigCommand),
    /// List the runs on this machine (namespace, pids, incarnations, simulation time).
    Ps(cli::ps::PsArgs),
    /// Inject a fault into a live run: kill or stop one of its agents.
    #[command(subcommand)]
    Fault(cli::fault::FaultCommand),
    /// Many in-process runs over seeds and speeds (in parallel), summarised per speed.
    Sweep(cli::sweep::SweepArgs),
    /// Benchmarks of the running system (use a release build).
    #[command(subcommand)]
    Bench(cli::bench::BenchCommand),
    /// Run agents of other machines' runs here (`hexapod run --place LEGS@ENDPOINT`).
    Host(cli::host::HostArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let config = cli.config.as_deref();
    let result = match cli.command {
        Command::Run(args) => cli::run::run(args, config),
        Command::Kinematics(command) => cli::kinematics::run(command, config),
        Command::Config(command) => cli::config::run(command, config),
        Command::Gaits(args) => cli::gaits::run(args, config),
        Command::Ps(args) => cli::ps::run(args),
        Command::Fault(command) => cli::fault::run(command),
        Command::Bench(command) => cli::bench::run(command, config),
        Command::Sweep(args) => cli::sweep::run(args, config),
        Command::Report(args) => cli::report::run(args),
        Command::Recover(args) => cli::recover::run(args),
        Command::Host(args) => cli::host::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(failure) => {
            // The terminal may be gone (a hang-up): a failed print changes nothing.
            let _ = match &failure {
                // A run stopped early says itself how (a signal is no error).
                cli::failure::Failure::Stopped { .. } => writeln!(std::io::stderr().lock(), "{failure}"),
                _ => writeln!(std::io::stderr().lock(), "error: {failure}"),
            };
            ExitCode::from(failure.exit_code())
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

//! `hexapod config show|check`.

use std::path::{Path, PathBuf};

use clap::Subcommand;
use leg_agent::workspace::load_checked_robot;

use crate::cli::failure::Failure;

#[derive(Debug, Subcommand)]
pub enum ConfigCommand {
    /// Print the effective robot description (built-in, or --config FILE) as TOML.
    Show,
    /// Validate a robot description file; exit 2 naming the first bad field.
    Check {
        /// The TOML file to check.
        file: PathBuf,
    },
}

pub fn run(command: ConfigCommand, config: Option<&Path>) -> Result<(), Failure> {
    match command {
        ConfigCommand::Show => {
            let robot = load_checked_robot(config)?;
            print!("{}", robot.to_toml_string());
        }
        ConfigCommand::Check { file } => {
            let robot = load_checked_robot(Some(&file))?;
            println!(
                "{}: valid robot description ({} legs, {:.2} kg, stride {:.3} m x lift {:.3} m fits every leg's workspace)",
                file.display(),
                robot.legs.len(),
                robot.total_mass(),
                robot.gait.stride,
                robot.gait.lift,
            );
        }
    }
    Ok(())
}

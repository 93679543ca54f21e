//! `hexapod config show|check|urdf`.

use std::path::{Path, PathBuf};

use clap::Subcommand;
use leg_agent::workspace::load_checked_robot;
use supervisor::observe::robot_model::RobotModel;
use supervisor::observe::urdf::to_urdf;

use crate::cli::failure::Failure;
use crate::cli::output::check_output_path;

#[derive(Debug, Subcommand)]
pub enum ConfigCommand {
    /// Print the effective robot description (built-in, or --config FILE) as TOML.
    Show,
    /// Validate a robot description file; exit 2 naming the first bad field.
    Check {
        /// The TOML file to check.
        file: PathBuf,
    },
    /// The effective robot as URDF (links, inertias, geometry, joints with limits), for
    /// Foxglove, RViz, MuJoCo, PyBullet: frames and joint angles as in our recordings.
    Urdf {
        /// Write the URDF into this file instead of printing it.
        #[arg(long, value_name = "FILE")]
        out: Option<PathBuf>,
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
        ConfigCommand::Urdf { out } => {
            let robot = load_checked_robot(config)?;
            let urdf = to_urdf(&RobotModel::new(&robot));
            match out {
                None => print!("{urdf}"),
                Some(path) => {
                    check_output_path(&path)?;
                    std::fs::write(&path, urdf).map_err(|e| Failure::Runtime(format!("cannot write {}: {e}", path.display())))?;
                    eprintln!("wrote {}", path.display());
                }
            }
        }
    }
    Ok(())
}

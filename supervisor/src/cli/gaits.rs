//! `hexapod gaits`: the periodic gaits and the paper's speed relations (Table 2).

use std::path::Path;

use clap::Args;
use leg_agent::gaits::PeriodicGait;
use leg_agent::workspace::load_checked_robot;
use serde_json::json;

use crate::cli::failure::Failure;
use crate::cli::values;

#[derive(Debug, Args)]
pub struct GaitsArgs {
    /// Stride S (m) [default: gait.stride of the robot].
    #[arg(long, value_parser = values::positive)]
    stride: Option<f64>,
    /// Swing duration t_swing (s) [default: gait.t_swing of the robot].
    #[arg(long, value_parser = values::positive)]
    t_swing: Option<f64>,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    json: bool,
}

pub fn run(args: GaitsArgs, config: Option<&Path>) -> Result<(), Failure> {
    let robot = load_checked_robot(config)?;
    let stride = args.stride.unwrap_or(robot.gait.stride);
    let t_swing = args.t_swing.unwrap_or(robot.gait.t_swing);
    if args.json {
        let gaits: Vec<_> = PeriodicGait::ALL
            .iter()
            .map(|g| {
                json!({
                    "gait": g.name(),
                    "duty_factor": g.duty_factor(),
                    "support_legs": g.support_legs(),
                    "velocity_mps": g.velocity(stride, t_swing),
                    "cycle_time_s": g.cycle_time(t_swing),
                    "stance_time_s": g.stance_time(t_swing),
                })
            })
            .collect();
        println!("{}", json!({"stride_m": stride, "t_swing_s": t_swing, "gaits": gaits}));
        return Ok(());
    }
    println!("periodic gaits for S = {stride:.3} m, t_swing = {t_swing:.3} s (v = S / t_stance = S / t_swing (n / delta - 1))");
    println!("{:<10} {:>12} {:>10} {:>14} {:>12}", "gait", "beta", "delta", "velocity m/s", "cycle s");
    for g in PeriodicGait::ALL {
        println!(
            "{:<10} {:>12.3} {:>10.2} {:>14.3} {:>12.3}",
            g.name(),
            g.duty_factor(),
            g.support_legs(),
            g.velocity(stride, t_swing),
            g.cycle_time(t_swing)
        );
    }
    Ok(())
}

//! `hexapod kinematics fk|ik|workspace`.

use std::path::{Path, PathBuf};

use clap::{Args, Subcommand};
use leg_agent::kinematics::LegKinematics;
use leg_agent::workspace::{
    DEFAULT_RESOLUTION, SagittalSection, StrideRectangle, largest_stride_rectangle, load_checked_robot, planned_rectangle,
};
use nalgebra::Vector3;
use schemas::LegId;
use serde_json::{Value, json};

use crate::cli::failure::Failure;
use crate::cli::output::check_output_path;
use crate::cli::values;

#[derive(Debug, Subcommand)]
pub enum KinematicsCommand {
    /// Forward kinematics: foot position (body frame) from joint angles.
    Fk {
        #[command(flatten)]
        leg: LegArg,
        /// Joint angles theta1,theta2,theta3 (rad): body-coxa, coxa-femur, femur-tibia.
        #[arg(long, value_name = "T1,T2,T3", allow_hyphen_values = true, value_parser = values::triple)]
        angles: [f64; 3],
        /// Print one JSON object instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Inverse kinematics: every joint solution within the limits for a foot position.
    Ik {
        #[command(flatten)]
        leg: LegArg,
        /// Foot position x,y,z in the body frame (m).
        #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true, value_parser = values::triple)]
        foot: [f64; 3],
        /// Print one JSON object instead of text.
        #[arg(long)]
        json: bool,
    },
    /// The leg's sagittal workspace cross-section and its largest stride x lift rectangle.
    Workspace {
        #[command(flatten)]
        leg: LegArg,
        /// Stance plane: the foot's z in the body frame (m), e.g. -0.14 for the nominal height.
        #[arg(long, allow_negative_numbers = true, value_parser = values::finite)]
        height: f64,
        /// Lift of the rectangle (m) [default: gait.lift of the robot].
        #[arg(long, value_parser = values::positive)]
        lift: Option<f64>,
        /// Lateral position of the cross-section plane, body y (m) [default: the leg's nominal foot line].
        #[arg(long, allow_negative_numbers = true, value_parser = values::finite)]
        plane_y: Option<f64>,
        /// Draw the cross-section with the rectangles into this PNG file.
        #[arg(long, value_name = "FILE")]
        png: Option<PathBuf>,
        /// Print one JSON object instead of text.
        #[arg(long)]
        json: bool,
    },
}

#[derive(Debug, Args)]
pub struct LegArg {
    /// Leg id: L1 L2 L3 (left, front to rear), R1 R2 R3 (right).
    #[arg(long, value_parser = parse_leg)]
    leg: LegId,
}

fn parse_leg(text: &str) -> Result<LegId, String> {
    text.parse::<LegId>().map_err(|e| e.to_string())
}

pub fn run(command: KinematicsCommand, config: Option<&Path>) -> Result<(), Failure> {
    let robot = load_checked_robot(config)?;
    match command {
        KinematicsCommand::Fk { leg, angles, json } => {
            let kinematics = LegKinematics::new(&robot, leg.leg);
            let foot = kinematics.forward(&angles);
            let violation = kinematics.limits.violation(&angles);
            if json {
                let value = json!({
                    "leg": leg.leg.as_str(),
                    "geometry": geometry_json(&kinematics),
                    "angles": angles,
                    "foot": [foot.x, foot.y, foot.z],
                    "within_limits": violation.is_none(),
                });
                println!("{value}");
            } else {
                print_geometry(&kinematics);
                println!("angles   {} rad", fmt_triple(&angles, 4));
                println!("foot     {} m (body frame)", fmt_triple(&[foot.x, foot.y, foot.z], 4));
                if let Some(violation) = violation {
                    println!("warning  {violation}: the robot cannot take this pose");
                }
            }
        }
        KinematicsCommand::Ik { leg, foot, json } => {
            let kinematics = LegKinematics::new(&robot, leg.leg);
            let solutions = kinematics.inverse(&Vector3::from(foot)).map_err(|e| Failure::BadInput(format!("leg {}: {e}", leg.leg)))?;
            if json {
                println!("{}", json!({"leg": leg.leg.as_str(), "foot": foot, "solutions": solutions}));
            } else {
                print_geometry(&kinematics);
                println!("foot     {} m (body frame)", fmt_triple(&foot, 4));
                for (i, q) in solutions.iter().enumerate() {
                    println!("solution {}: {} rad", i + 1, fmt_triple(q, 6));
                }
            }
        }
        KinematicsCommand::Workspace { leg, height, lift, plane_y, png, json } => {
            let kinematics = LegKinematics::new(&robot, leg.leg);
            let lift = lift.unwrap_or(robot.gait.lift);
            let plane_y = plane_y.unwrap_or(robot.nominal_foot(leg.leg)[1]);
            let largest = largest_stride_rectangle(&kinematics, plane_y, height, lift, DEFAULT_RESOLUTION);
            let planned = StrideRectangle { plane_y, z_min: height, z_max: height + lift, ..planned_rectangle(&robot, leg.leg) };
            let planned_fits = planned.first_unreachable(&kinematics, DEFAULT_RESOLUTION).is_none();
            if let Some(path) = &png {
                check_output_path(path)?;
                let section = SagittalSection::sample(&kinematics, plane_y, 0.002);
                supervisor::analyse::workspace_figure::workspace_figure(path, leg.leg, &section, largest.as_ref(), &planned, planned_fits)
                    .map_err(|e| Failure::Runtime(format!("cannot draw {}: {e}", path.display())))?;
            }
            if json {
                let value = json!({
                    "leg": leg.leg.as_str(),
                    "height": height,
                    "lift": lift,
                    "plane_y": plane_y,
                    "resolution": DEFAULT_RESOLUTION,
                    "largest": largest.as_ref().map(rectangle_json),
                    "planned": {"rectangle": rectangle_json(&planned), "fits": planned_fits},
                    "png": png.as_ref().map(|p| p.display().to_string()),
                });
                println!("{value}");
            } else {
                println!(
                    "leg {} workspace, plane y = {:.3} m (body frame), stance plane z = {:.3} m, lift {:.3} m, sampled every {} mm",
                    leg.leg,
                    plane_y,
                    height,
                    lift,
                    DEFAULT_RESOLUTION * 1000.0
                );
                match &largest {
                    Some(r) => println!(
                        "largest rectangle  x {:.3} .. {:.3} m (stride {:.3} m), z {:.3} .. {:.3} m",
                        r.x_min,
                        r.x_max,
                        r.stride(),
                        r.z_min,
                        r.z_max
                    ),
                    None => println!("largest rectangle  none: no column of this lift is reachable at this height"),
                }
                println!(
                    "planned rectangle  x {:.3} .. {:.3} m ({:.3} m: stride plus rule-1 rear shift): {}",
                    planned.x_min,
                    planned.x_max,
                    planned.stride(),
                    if planned_fits { "inside the workspace" } else { "NOT inside the workspace" }
                );
                if let Some(path) = &png {
                    println!("figure             {}", path.display());
                }
            }
        }
    }
    Ok(())
}

fn geometry_json(kinematics: &LegKinematics) -> Value {
    let g = &kinematics.geometry;
    json!({
        "x0": g.x0, "y0": g.y0, "z0": g.z0, "beta1": g.beta1, "beta2": g.beta2,
        "l1": g.l1, "l2": g.l2, "l3": g.l3,
    })
}

fn rectangle_json(r: &StrideRectangle) -> Value {
    json!({
        "x_min": r.x_min, "x_max": r.x_max, "z_min": r.z_min, "z_max": r.z_max,
        "stride": r.stride(), "lift": r.lift(),
    })
}

fn print_geometry(kinematics: &LegKinematics) {
    let g = &kinematics.geometry;
    println!(
        "leg {}   shoulder x0 {:.3} y0 {:.3} z0 {:.3} m, beta1 {:.4} beta2 {:.4} rad; links l1 {:.3} l2 {:.3} l3 {:.3} m",
        kinematics.leg, g.x0, g.y0, g.z0, g.beta1, g.beta2, g.l1, g.l2, g.l3
    );
}

fn fmt_triple(values: &[f64; 3], decimals: usize) -> String {
    values.iter().map(|v| format!("{v:.decimals$}")).collect::<Vec<_>>().join(", ")
}

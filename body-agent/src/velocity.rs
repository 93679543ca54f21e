//! The commanded body velocity over time: forward and lateral velocity (m/s, body frame) and
//! yaw rate (rad/s, about body z), constant or piecewise constant.

use std::fmt;
use std::str::FromStr;

use schemas::{BodyCommand, LegId, RobotDescription};

/// One commanded body velocity.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BodyVelocity {
    pub forward: f64,
    pub lateral: f64,
    pub yaw_rate: f64,
}

impl BodyVelocity {
    /// Straight ahead (backwards if negative).
    pub fn forward(speed: f64) -> BodyVelocity {
        BodyVelocity { forward: speed, lateral: 0.0, yaw_rate: 0.0 }
    }

    pub fn scaled(self, factor: f64) -> BodyVelocity {
        BodyVelocity { forward: self.forward * factor, lateral: self.lateral * factor, yaw_rate: self.yaw_rate * factor }
    }

    /// How fast a foot standing at `foot` (body frame) moves relative to the body (m/s): the
    /// body's velocity at that point, v + w x r.
    pub fn foot_speed(&self, foot: [f64; 3]) -> f64 {
        let [x, y, _] = BodyCommand::from(*self).stance_velocity_at(foot);
        x.hypot(y)
    }

    /// The fastest stance foot at the robot's nominal foot positions, and which leg it is.
    pub fn fastest_foot(&self, robot: &RobotDescription) -> (LegId, f64) {
        LegId::ALL
            .into_iter()
            .map(|leg| (leg, self.foot_speed(robot.nominal_foot(leg))))
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .expect("six legs")
    }
}

/// A body command of this velocity (stamp and height left at their defaults).
impl From<BodyVelocity> for BodyCommand {
    fn from(v: BodyVelocity) -> BodyCommand {
        BodyCommand {
            forward_velocity: v.forward,
            lateral_velocity: v.lateral,
            yaw_rate: v.yaw_rate,
            governor_scale: 1.0,
            ..BodyCommand::default()
        }
    }
}

/// A velocity or schedule that does not parse, and why (bad input).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct VelocityParseError(String);

impl FromStr for BodyVelocity {
    type Err = VelocityParseError;

    /// `VX,VY,WZ` (m/s, m/s, rad/s), e.g. `0.1,0,0.2`.
    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let parts: Vec<&str> = text.split(',').collect();
        let [forward, lateral, yaw_rate] = parts[..] else {
            return Err(VelocityParseError(format!("{text:?} is not VX,VY,WZ (three numbers: m/s, m/s, rad/s, e.g. 0.1,0,0.2)")));
        };
        Ok(BodyVelocity {
            forward: number(forward, "VX", text)?,
            lateral: number(lateral, "VY", text)?,
            yaw_rate: number(yaw_rate, "WZ", text)?,
        })
    }
}

impl fmt::Display for BodyVelocity {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:?},{:?},{:?}", self.forward, self.lateral, self.yaw_rate)
    }
}

/// The commanded body velocity over time.
#[derive(Debug, Clone, PartialEq)]
pub enum VelocityProfile {
    Constant(BodyVelocity),
    /// Piecewise constant: `(from time s, velocity)`, times ascending, the first at 0.
    Schedule(Vec<(f64, BodyVelocity)>),
}

impl VelocityProfile {
    /// Straight ahead at `speed` (m/s).
    pub fn forward(speed: f64) -> VelocityProfile {
        VelocityProfile::Constant(BodyVelocity::forward(speed))
    }

    /// The velocity at `time` (s).
    pub fn at(&self, time: f64) -> BodyVelocity {
        match self {
            VelocityProfile::Constant(velocity) => *velocity,
            VelocityProfile::Schedule(steps) => {
                steps.iter().take_while(|(from, _)| *from <= time).last().map_or(BodyVelocity::default(), |(_, v)| *v)
            }
        }
    }

    /// Every velocity the profile commands.
    pub fn velocities(&self) -> Vec<BodyVelocity> {
        match self {
            VelocityProfile::Constant(velocity) => vec![*velocity],
            VelocityProfile::Schedule(steps) => steps.iter().map(|(_, v)| *v).collect(),
        }
    }

    /// A schedule of forward speeds, `0:0.05,10:0.1,20:0.15` (seconds:m/s; `--speed-profile`).
    pub fn forward_schedule(text: &str) -> Result<VelocityProfile, VelocityParseError> {
        let steps = text
            .split(',')
            .map(|part| {
                let (time, speed) =
                    part.split_once(':').ok_or_else(|| VelocityParseError(format!("{part:?} is not time:speed (e.g. 0:0.05,10:0.1)")))?;
                Ok((number(time, "time", part)?, BodyVelocity::forward(number(speed, "speed", part)?)))
            })
            .collect::<Result<Vec<_>, VelocityParseError>>()?;
        schedule(steps)
    }
}

fn number(text: &str, what: &str, part: &str) -> Result<f64, VelocityParseError> {
    let finite = text.trim().parse::<f64>().ok().filter(|v| v.is_finite());
    finite.ok_or_else(|| VelocityParseError(format!("{what} {text:?} in {part:?} is not a finite number")))
}

/// Steps must start at 0 s and their times increase.
fn schedule(steps: Vec<(f64, BodyVelocity)>) -> Result<VelocityProfile, VelocityParseError> {
    for (i, &(time, _)) in steps.iter().enumerate() {
        match i.checked_sub(1).map(|j| steps[j].0) {
            None if time != 0.0 => return Err(VelocityParseError(format!("the schedule must start at time 0, not {time} s"))),
            Some(previous) if time <= previous => {
                return Err(VelocityParseError(format!("times must increase: {time} s follows {previous} s")));
            }
            _ => {}
        }
    }
    Ok(VelocityProfile::Schedule(steps))
}

impl FromStr for VelocityProfile {
    type Err = VelocityParseError;

    /// `0:0.1,0,0;8:0.05,0,0.2` (seconds:VX,VY,WZ steps separated by `;`), or one `VX,VY,WZ`.
    fn from_str(text: &str) -> Result<Self, Self::Err> {
        if !text.contains(':') {
            return text.parse().map(VelocityProfile::Constant);
        }
        let steps = text
            .split(';')
            .map(|part| {
                let (time, velocity) = part
                    .split_once(':')
                    .ok_or_else(|| VelocityParseError(format!("{part:?} is not time:VX,VY,WZ (e.g. 0:0.1,0,0;8:0.05,0,0.2)")))?;
                Ok((number(time, "time", part)?, velocity.parse::<BodyVelocity>()?))
            })
            .collect::<Result<Vec<_>, VelocityParseError>>()?;
        schedule(steps)
    }
}

impl fmt::Display for VelocityProfile {
    /// The syntax [`VelocityProfile::from_str`] reads.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            VelocityProfile::Constant(velocity) => write!(f, "{velocity}"),
            VelocityProfile::Schedule(steps) => {
                let parts: Vec<String> = steps.iter().map(|(t, v)| format!("{t:?}:{v}")).collect();
                f.write_str(&parts.join(";"))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn forward_schedules_parse_and_step() {
        let profile = VelocityProfile::forward_schedule("0:0.05,10:0.1,20:0.15").unwrap();
        assert_eq!(profile.at(0.0).forward, 0.05);
        assert_eq!(profile.at(9.99).forward, 0.05);
        assert_eq!(profile.at(10.0).forward, 0.1);
        assert_eq!(profile.at(100.0).forward, 0.15);
        for bad in ["1:0.1", "0:0.1,0:0.2", "0:x", "0-0.1", "0:0.1,5:nan"] {
            assert!(VelocityProfile::forward_schedule(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn velocity_profiles_parse_print_and_read_back() {
        let profile: VelocityProfile = "0:0.1,0,0;8:0.05,0,0.2".parse().unwrap();
        assert_eq!(profile.at(8.5), BodyVelocity { forward: 0.05, lateral: 0.0, yaw_rate: 0.2 });
        assert_eq!(profile.to_string().parse::<VelocityProfile>().unwrap(), profile);
        let constant: VelocityProfile = "-0.05,0.02,0".parse().unwrap();
        assert_eq!(constant, VelocityProfile::Constant(BodyVelocity { forward: -0.05, lateral: 0.02, yaw_rate: 0.0 }));
        assert_eq!(constant.to_string().parse::<VelocityProfile>().unwrap(), constant);
        for bad in ["0.1,0", "0:0.1,0,0;0:0.1,0,0", "1:0.1,0,0", "0:0.1,0,x", "0.1;0.2"] {
            assert!(bad.parse::<VelocityProfile>().is_err(), "{bad}");
        }
    }

    #[test]
    fn a_turning_body_moves_its_outer_feet_fastest() {
        let robot = RobotDescription::default_robot();
        let turning = BodyVelocity { forward: 0.0, lateral: 0.0, yaw_rate: 0.25 };
        let (_, fastest) = turning.fastest_foot(&robot);
        let [x, y, _] = robot.nominal_foot(LegId::L1);
        assert!((fastest - 0.25 * x.hypot(y)).abs() < 1e-12);
        assert_eq!(BodyVelocity::forward(0.1).foot_speed([0.3, 0.2, -0.14]), 0.1);
    }
}

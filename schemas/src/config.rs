//! The robot description and gait parameters, loaded from TOML and validated.
//!
//! A built-in default robot (`config/robot.toml`, embedded at compile time) means nothing
//! needs a file. Validation here covers every value on its own (ranges, signs, leg ids);
//! whether the stride rectangle fits the leg's workspace needs kinematics and is checked by
//! `leg_agent::workspace::check_stride_fits`.

use std::collections::BTreeMap;
use std::f64::consts::PI;
use std::fmt::Display;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::legs::{LegId, Side};

/// The default robot, as shipped in `config/robot.toml`.
pub const DEFAULT_ROBOT_TOML: &str = include_str!("../../config/robot.toml");

/// A robot description that could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("cannot read robot description {path}: {source}")]
    Read {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error("cannot parse robot description {origin}: {message}")]
    Parse { origin: String, message: String },
    #[error("invalid robot description: {field} = {value}: {allowed}")]
    Invalid {
        /// Dotted path of the offending field, e.g. `leg.femur.length`.
        field: String,
        value: String,
        /// What is allowed instead.
        allowed: String,
    },
}

impl ConfigError {
    pub fn invalid(field: impl Into<String>, value: impl Display, allowed: impl Into<String>) -> Self {
        ConfigError::Invalid { field: field.into(), value: value.to_string(), allowed: allowed.into() }
    }
}

/// The whole robot: body, the (identical) leg module, where each leg is mounted, and the gait.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotDescription {
    pub body: BodySpec,
    pub leg: LegSpec,
    /// Mount pose of each leg's shoulder, keyed by leg id (`L1` ... `R3`).
    pub legs: BTreeMap<String, LegMount>,
    pub gait: GaitSpec,
    /// Gains and limits of the local coordination rules.
    #[serde(default)]
    pub rules: RuleSpec,
    /// How the body agent turns the walking command into the body command.
    #[serde(default)]
    pub body_control: BodyControlSpec,
    /// The simulation: time steps, solver, motors, ground and sensors.
    #[serde(default)]
    pub physics: PhysicsSpec,
    /// How the supervisor detects dead and hung agents and restarts them.
    #[serde(default)]
    pub supervision: SupervisionSpec,
}

/// Supervision, OTP-style and one-for-one: a dead or hung agent is restarted on its own,
/// at most `agent_max_restarts` times within any `restart_window` of simulation time. A leg
/// that goes down once more is lost (never restarted; physics tucks it, the others walk on);
/// the body stops the run. Over all agents together at most `max_restarts` restarts within
/// the window: one more stops the run (a guard against a crash storm).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SupervisionSpec {
    /// Simulation time from the first tick an agent misses to the tick its new incarnation
    /// joins (s). Lockstep waits at that tick until the new process is connected, so a
    /// faulted run is deterministic; on the realtime clock the agent is down as long as the
    /// restart really takes.
    pub restart_delay: f64,
    /// Lockstep: wall time physics waits for an agent's command before it declares the agent
    /// hung (s).
    pub hang_deadline: f64,
    /// Realtime clock: control periods without a command after which an agent is hung.
    pub hang_periods: u32,
    /// Run-wide restart intensity: at most this many restarts over all agents ...
    pub max_restarts: u32,
    /// ... within this much simulation time (s); the window of `agent_max_restarts` too.
    pub restart_window: f64,
    /// Each agent's own restart intensity: at most this many restarts of one agent within
    /// `restart_window`.
    pub agent_max_restarts: u32,
}

impl SupervisionSpec {
    /// `restart_delay` in control ticks: from the first tick an agent missed to the tick its
    /// new incarnation joins (lockstep).
    pub fn restart_delay_ticks(&self, control_period: f64) -> u64 {
        (self.restart_delay / control_period).round() as u64
    }

    /// `restart_window` in control ticks.
    pub fn restart_window_ticks(&self, control_period: f64) -> u64 {
        (self.restart_window / control_period).round() as u64
    }

    /// Record in `liveness` that `agent` goes down at tick `from` (`cause`), its next
    /// incarnation joining at `join`; or, if it is killed `for_good` (a `lose:` fault) or it
    /// is a leg past its own restart intensity (one restart more than `agent_max_restarts`
    /// within `restart_window`), that it is lost. The body is never lost: it stops the run.
    /// Physics' clock and the in-process harness both decide here.
    pub fn take_down(
        &self,
        liveness: &mut crate::Liveness,
        agent: crate::AgentId,
        from: u64,
        join: Option<u64>,
        cause: crate::DownCause,
        for_good: bool,
        control_period: f64,
    ) -> crate::DownWindow {
        let past_own_intensity = matches!(agent, crate::AgentId::Leg(_))
            && liveness.exceeds_own_intensity(agent, from, self.agent_max_restarts, self.restart_window_ticks(control_period));
        if for_good || past_own_intensity { liveness.mark_lost(agent, from, cause) } else { liveness.mark_down(agent, from, join, cause) }
    }
}

impl Default for SupervisionSpec {
    fn default() -> Self {
        SupervisionSpec {
            restart_delay: 0.25,
            hang_deadline: 0.05,
            hang_periods: 10,
            max_restarts: 10,
            restart_window: 10.0,
            agent_max_restarts: 3,
        }
    }
}

/// What physics does for a leg whose controller is missing (dead, or not started yet).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MissingLegMode {
    /// Motors off: the leg hangs and folds under load.
    Limp,
    /// Motors keep the last target.
    Hold,
}

/// When the commands of a control tick act, and so what physics and the agents do at the
/// same time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum TickSchedule {
    /// Tick k's commands act in the control period right after tick k's sensors: physics waits
    /// for every command, then steps, while the agents wait for its next sensors.
    Serial,
    /// Physics steps the period after tick k's sensors with the commands of tick k-1 while the
    /// agents compute tick k's: one control period of actuation delay (which a distributed
    /// controller on a real robot has anyway), and physics never waits for a wake-up chain.
    Overlapped,
}

impl TickSchedule {
    pub fn as_str(self) -> &'static str {
        match self {
            TickSchedule::Serial => "serial",
            TickSchedule::Overlapped => "overlapped",
        }
    }
}

impl std::str::FromStr for TickSchedule {
    type Err = String;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        match text {
            "serial" => Ok(TickSchedule::Serial),
            "overlapped" => Ok(TickSchedule::Overlapped),
            other => Err(format!("unknown tick schedule {other:?}: allowed are serial, overlapped")),
        }
    }
}

/// The physics world and the control loop's timing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PhysicsSpec {
    /// Physics time step (s).
    pub dt: f64,
    /// Control period (s): a whole multiple of `dt`; every agent runs once per period.
    pub control_period: f64,
    /// Velocity solver iterations per step.
    pub solver_iterations: usize,
    /// Internal PGS iterations per solver iteration (contact and friction convergence).
    pub pgs_iterations: usize,
    /// Reflected rotor inertia added to every joint (kg m^2): steadies the stiff position
    /// motors of light links.
    pub joint_armature: f64,
    /// Position-motor stiffness per joint, coxa/femur/tibia (N m/rad).
    pub motor_stiffness: [f64; 3],
    /// Position-motor damping per joint (N m s/rad).
    pub motor_damping: [f64; 3],
    /// Foot-ground friction coefficient.
    pub friction: f64,
    /// Foot force above which the contact flag is set (N).
    pub contact_threshold: f64,
    pub missing_leg: MissingLegMode,
    pub tick_schedule: TickSchedule,
}

impl Default for PhysicsSpec {
    fn default() -> Self {
        PhysicsSpec {
            dt: 0.0025,
            control_period: 0.005,
            solver_iterations: 2,
            pgs_iterations: 8,
            joint_armature: 0.001,
            motor_stiffness: [800.0, 800.0, 800.0],
            motor_damping: [8.0, 8.0, 8.0],
            friction: 1.0,
            contact_threshold: 3.0,
            missing_leg: MissingLegMode::Hold,
            tick_schedule: TickSchedule::Serial,
        }
    }
}

impl PhysicsSpec {
    /// Physics steps per control period.
    pub fn substeps(&self) -> u32 {
        (self.control_period / self.dt).round() as u32
    }
}

/// The body agent's governor: it slows the body when the legs cannot keep up, giving them
/// time to step. Two limits, the stricter wins: the static stability margin (full speed at
/// `full_speed_margin`, standstill at `stop_margin`), and the room left to a leg that is held
/// back by a swinging neighbour while asking to lift off (full speed at `full_speed_room`
/// from its rear limit, standstill at the limit).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BodyControlSpec {
    /// Whether the governor acts at all.
    pub governor: bool,
    pub full_speed_margin: f64,
    pub stop_margin: f64,
    pub full_speed_room: f64,
    /// The governor changes the body's speed by at most this much per second (m/s^2), both
    /// ways: a foot that bounces for one tick after touching down must not stop the body for
    /// that tick, nor the end of a transient make it lurch forward.
    pub max_acceleration: f64,
    /// Time constant (s) with which the posture correction brings the body to its height
    /// above the ground plane of its stance feet and parallel to it (`body_agent::posture`).
    pub posture_time_constant: f64,
}

impl Default for BodyControlSpec {
    fn default() -> Self {
        BodyControlSpec {
            governor: true,
            full_speed_margin: 0.05,
            stop_margin: 0.01,
            full_speed_room: 0.05,
            max_acceleration: 1.0,
            posture_time_constant: 0.1,
        }
    }
}

/// The body: a box with its mass and principal inertia about its centre of mass.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodySpec {
    /// Extent along body x (m).
    pub length: f64,
    /// Extent along body y (m).
    pub width: f64,
    /// Extent along body z (m).
    pub height: f64,
    /// kg.
    pub mass: f64,
    /// Principal moments about x, y, z through the centre of mass (kg m^2).
    pub inertia: [f64; 3],
}

/// One leg module: three links, each driven by the revolute joint at its proximal end.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LegSpec {
    /// Link 1 (l1), driven by the body-coxa (yaw) joint.
    pub coxa: LinkSpec,
    /// Link 2 (l2), driven by the coxa-femur (pitch) joint.
    pub femur: LinkSpec,
    /// Link 3 (l3), driven by the femur-tibia (pitch) joint; its end is the foot.
    pub tibia: LinkSpec,
    /// Radius of the spherical foot (m).
    pub foot_radius: f64,
    /// Joint angles (coxa, femur, tibia; rad) a lost leg's motors hold: folded up, its foot
    /// well clear of the ground (the default's is 0.12 m above the standing feet).
    #[serde(default = "LegSpec::default_tucked")]
    pub tucked: [f64; 3],
}

impl LegSpec {
    fn default_tucked() -> [f64; 3] {
        [0.0, -1.4, 2.5]
    }
}

/// A link and the joint that drives it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LinkSpec {
    /// D-H link length a_i (m).
    pub length: f64,
    /// kg.
    pub mass: f64,
    /// Principal moments about the link's centre of mass, link frame (x along the link), kg m^2.
    pub inertia: [f64; 3],
    /// Joint lower limit (rad, D-H angle theta_i).
    pub angle_min: f64,
    /// Joint upper limit (rad).
    pub angle_max: f64,
    /// Motor torque limit (N m).
    pub max_torque: f64,
    /// The actuator's rated speed (rad/s): the URDF's velocity limit. The simulation does not
    /// enforce it (rapier's motors have no speed limit); the controllers stay well below it.
    pub max_velocity: f64,
}

/// Pose of a leg's shoulder (body-coxa joint) in the body frame:
/// `Trans(x0, y0, z0) Rot(Z, beta1) Rot(Y, beta2)`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LegMount {
    pub x0: f64,
    pub y0: f64,
    pub z0: f64,
    /// Yaw of the leg frame about body z (rad); +pi/2 points a left leg straight out.
    pub beta1: f64,
    /// Pitch of the leg frame about its y axis (rad).
    pub beta2: f64,
}

/// The nominal walking geometry and timing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GaitSpec {
    /// Nominal stride S: distance from PEP to AEP along body x (m); the paper's Table 2
    /// value. The free gait lengthens it at speeds above S / t_swing (see `max_stride`).
    pub stride: f64,
    /// S_max: the longest stride (m), the planning bound of the workspace rectangle. Up to
    /// it the free gait lengthens its stride so that at least three legs stay in stance
    /// (duty factor S / (S + v t_swing) >= 1/2); speeds above S_max / t_swing are refused.
    pub max_stride: f64,
    /// The fastest commanded speed the free gait accepts (m/s), at most S_max / t_swing: the
    /// fastest it walks statically stable from random starts (measured with `hexapod sweep`).
    pub max_speed: f64,
    /// Apex height H of the swing above the stance plane (m).
    pub lift: f64,
    /// Swing duration t_swing, lift-off at PEP to touch-down at AEP (s).
    pub t_swing: f64,
    /// Nominal height of the body origin above flat ground (m).
    pub standing_height: f64,
    /// Lateral distance of the nominal foot line from the shoulder (m).
    pub foot_reach: f64,
    /// Fastest rate (m/s) at which the posture correction moves a stance foot vertically to
    /// bring the body to its commanded height over its feet and parallel to their ground.
    pub stance_height_rate: f64,
    /// Buffer B1 after lift-off: time over which the foot velocity ramps from the stance
    /// velocity into the swing (s, part of t_swing).
    pub buffer_lift_off: f64,
    /// Buffer B2 before touch-down: time over which it ramps back to the stance velocity
    /// (s, part of t_swing).
    pub buffer_touch_down: f64,
}

/// The local rules' shifts of a leg's PEP along the stride axis (m), and the bounded search
/// for ground after a swing that found none.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RuleSpec {
    /// Rule 1: while an adjacent leg swings, the PEP moves rearwards by up to this much; the
    /// leg lifts off only when it reaches that rear limit (where it must step anyway).
    pub inhibition_shift: f64,
    /// Rule 2: a promoter lifting off moves the promoted leg's PEP forwards by this much.
    pub lift_off_promotion: f64,
    /// Rule 3: a promoter touching down moves the promoted leg's PEP forwards by this much.
    pub touch_down_promotion: f64,
    /// Bound on the summed forward shift of rules 2 and 3.
    pub max_forward_shift: f64,
    /// Rule 1's stability guard: a leg does not lift off while that would leave the centre of
    /// mass closer than this to the edge of the support polygon (m).
    pub min_stability_margin: f64,
    /// A leg never lifts off before it has moved this far in stance (m).
    pub min_stance_stroke: f64,
    /// How far below the expected ground a swinging foot searches for contact (m).
    pub search_depth: f64,
    /// Downward foot speed while searching (m/s).
    pub search_speed: f64,
    /// Rule 7, the elevator reflex: a swinging foot stopped from the front rises by this much
    /// more (m) and carries on over the obstacle.
    pub elevator_height: f64,
}

impl Default for RuleSpec {
    fn default() -> Self {
        RuleSpec {
            inhibition_shift: 0.20,
            lift_off_promotion: 0.02,
            touch_down_promotion: 0.08,
            max_forward_shift: 0.10,
            min_stability_margin: 0.02,
            min_stance_stroke: 0.05,
            search_depth: 0.04,
            search_speed: 0.05,
            elevator_height: 0.05,
        }
    }
}

impl RobotDescription {
    /// The built-in robot.
    pub fn default_robot() -> RobotDescription {
        RobotDescription::from_toml_str(DEFAULT_ROBOT_TOML, "built-in config/robot.toml").expect("the built-in robot description is valid")
    }

    /// Parse and validate a description; `origin` names it in errors.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<RobotDescription, ConfigError> {
        let robot: RobotDescription =
            toml::from_str(text).map_err(|e| ConfigError::Parse { origin: origin.to_string(), message: e.to_string() })?;
        robot.validate()?;
        Ok(robot)
    }

    /// Read, parse and validate a description file.
    pub fn load(path: &Path) -> Result<RobotDescription, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read { path: path.display().to_string(), source })?;
        RobotDescription::from_toml_str(&text, &path.display().to_string())
    }

    /// The built-in robot, or the file at `path` when given.
    pub fn load_or_default(path: Option<&Path>) -> Result<RobotDescription, ConfigError> {
        match path {
            Some(path) => RobotDescription::load(path),
            None => Ok(RobotDescription::default_robot()),
        }
    }

    pub fn to_toml_string(&self) -> String {
        toml::to_string_pretty(self).expect("a robot description always serialises")
    }

    /// The mount of `leg`. Only valid descriptions exist, so every leg has one.
    pub fn mount(&self, leg: LegId) -> &LegMount {
        &self.legs[leg.as_str()]
    }

    /// The link specs in joint order (coxa, femur, tibia).
    pub fn links(&self) -> [&LinkSpec; 3] {
        [&self.leg.coxa, &self.leg.femur, &self.leg.tibia]
    }

    /// The nominal (unshifted) foot position of `leg` in the body frame: on the nominal foot
    /// line beside the shoulder, on the ground at the standing height. The stride is centred
    /// on it.
    pub fn nominal_foot(&self, leg: LegId) -> [f64; 3] {
        let mount = self.mount(leg);
        [mount.x0, mount.y0 + leg.side().sign() * self.gait.foot_reach, -self.gait.standing_height]
    }

    /// Height of the body origin above the ground when standing: the standing height is that
    /// of the foot centres (the D-H foot points), the feet are spheres on the ground.
    pub fn standing_body_height(&self) -> f64 {
        self.gait.standing_height + self.leg.foot_radius
    }

    /// Total mass of body and legs (kg).
    pub fn total_mass(&self) -> f64 {
        self.body.mass + 6.0 * self.links().iter().map(|l| l.mass).sum::<f64>()
    }

    /// Check every value; the first problem found is returned.
    pub fn validate(&self) -> Result<(), ConfigError> {
        let body = &self.body;
        positive("body.length", body.length, 10.0)?;
        positive("body.width", body.width, 10.0)?;
        positive("body.height", body.height, 10.0)?;
        positive("body.mass", body.mass, 1.0e4)?;
        inertia("body.inertia", body.inertia)?;

        for (name, link) in [("coxa", &self.leg.coxa), ("femur", &self.leg.femur), ("tibia", &self.leg.tibia)] {
            let field = |f: &str| format!("leg.{name}.{f}");
            positive(&field("length"), link.length, 10.0)?;
            positive(&field("mass"), link.mass, 1.0e3)?;
            inertia(&field("inertia"), link.inertia)?;
            angle(&field("angle_min"), link.angle_min)?;
            angle(&field("angle_max"), link.angle_max)?;
            if link.angle_max <= link.angle_min {
                return Err(ConfigError::invalid(
                    field("angle_max"),
                    link.angle_max,
                    format!("must be greater than angle_min ({})", link.angle_min),
                ));
            }
            positive(&field("max_torque"), link.max_torque, 1.0e4)?;
            positive(&field("max_velocity"), link.max_velocity, 1.0e3)?;
        }
        positive("leg.foot_radius", self.leg.foot_radius, 1.0)?;
        for (j, (link, name)) in self.links().into_iter().zip(["coxa", "femur", "tibia"]).enumerate() {
            let angle = self.leg.tucked[j];
            if !(angle.is_finite() && (link.angle_min..=link.angle_max).contains(&angle)) {
                return Err(ConfigError::invalid(
                    format!("leg.tucked[{j}]"),
                    angle,
                    format!(
                        "the {name}'s tucked angle must be within its limits [leg.{name}.angle_min, leg.{name}.angle_max] = [{}, {}] rad",
                        link.angle_min, link.angle_max
                    ),
                ));
            }
        }

        for key in self.legs.keys() {
            if LegId::ALL.iter().all(|leg| leg.as_str() != key) {
                return Err(ConfigError::invalid(format!("legs.{key}"), "(a mount)", "unknown leg id: allowed are L1, L2, L3, R1, R2, R3"));
            }
        }
        for leg in LegId::ALL {
            let Some(mount) = self.legs.get(leg.as_str()) else {
                return Err(ConfigError::invalid(
                    format!("legs.{leg}"),
                    "(missing)",
                    "every leg L1, L2, L3, R1, R2, R3 needs a [legs.<id>] mount",
                ));
            };
            let field = |f: &str| format!("legs.{leg}.{f}");
            finite(&field("x0"), mount.x0, 10.0)?;
            finite(&field("y0"), mount.y0, 10.0)?;
            finite(&field("z0"), mount.z0, 10.0)?;
            angle(&field("beta1"), mount.beta1)?;
            angle(&field("beta2"), mount.beta2)?;
            let on_its_side = match leg.side() {
                Side::Left => mount.y0 > 0.0,
                Side::Right => mount.y0 < 0.0,
            };
            if !on_its_side {
                return Err(ConfigError::invalid(field("y0"), mount.y0, "left legs (L*) are mounted at y0 > 0, right legs (R*) at y0 < 0"));
            }
        }

        let gait = &self.gait;
        positive("gait.max_stride", gait.max_stride, 2.0)?;
        positive("gait.stride", gait.stride, gait.max_stride)?;
        positive("gait.t_swing", gait.t_swing, 60.0)?;
        positive("gait.max_speed", gait.max_speed, gait.max_stride / gait.t_swing)?;
        positive("gait.lift", gait.lift, 1.0)?;
        positive("gait.standing_height", gait.standing_height, 10.0)?;
        positive("gait.foot_reach", gait.foot_reach, 10.0)?;
        non_negative("gait.stance_height_rate", gait.stance_height_rate, 10.0)?;
        non_negative("gait.buffer_lift_off", gait.buffer_lift_off, gait.t_swing / 2.0)?;
        non_negative("gait.buffer_touch_down", gait.buffer_touch_down, gait.t_swing / 2.0)?;

        let rules = &self.rules;
        non_negative("rules.inhibition_shift", rules.inhibition_shift, 1.0)?;
        non_negative("rules.lift_off_promotion", rules.lift_off_promotion, 1.0)?;
        non_negative("rules.touch_down_promotion", rules.touch_down_promotion, 1.0)?;
        non_negative("rules.max_forward_shift", rules.max_forward_shift, gait.stride)?;
        non_negative("rules.min_stability_margin", rules.min_stability_margin, 1.0)?;
        non_negative("rules.min_stance_stroke", rules.min_stance_stroke, gait.stride)?;
        positive("rules.search_depth", rules.search_depth, 1.0)?;
        positive("rules.search_speed", rules.search_speed, 10.0)?;
        positive("rules.elevator_height", rules.elevator_height, 0.5)?;

        let physics = &self.physics;
        // Bounded so that rapier stays stable (above 10 ms the stiff joint motors diverge) and
        // a run finishes (below 0.1 ms a 20 s walk is 200,000 steps and more).
        within("physics.dt", physics.dt, 1e-4, 0.01)?;
        within("physics.control_period", physics.control_period, 1e-3, 0.05)?;
        let ratio = physics.control_period / physics.dt;
        if (ratio - ratio.round()).abs() > 1e-6 || ratio.round() < 1.0 {
            return Err(ConfigError::invalid(
                "physics.control_period",
                physics.control_period,
                format!("must be a whole multiple of physics.dt ({} s)", physics.dt),
            ));
        }
        if !(1..=100).contains(&physics.solver_iterations) {
            return Err(ConfigError::invalid("physics.solver_iterations", physics.solver_iterations, "must be within [1, 100]"));
        }
        if !(1..=100).contains(&physics.pgs_iterations) {
            return Err(ConfigError::invalid("physics.pgs_iterations", physics.pgs_iterations, "must be within [1, 100]"));
        }
        non_negative("physics.joint_armature", physics.joint_armature, 1.0)?;
        for i in 0..3 {
            positive(&format!("physics.motor_stiffness[{i}]"), physics.motor_stiffness[i], 1.0e6)?;
            non_negative(&format!("physics.motor_damping[{i}]"), physics.motor_damping[i], 1.0e4)?;
        }
        non_negative("physics.friction", physics.friction, 10.0)?;
        positive("physics.contact_threshold", physics.contact_threshold, 1.0e4)?;

        let control = &self.body_control;
        positive("body_control.full_speed_room", control.full_speed_room, 1.0)?;
        positive("body_control.max_acceleration", control.max_acceleration, 100.0)?;
        let period = self.physics.control_period;
        if !(period..=10.0).contains(&control.posture_time_constant) {
            return Err(ConfigError::invalid(
                "body_control.posture_time_constant",
                control.posture_time_constant,
                format!("{period} s (one control period: a faster loop overshoots its one-tick delay) to 10 s"),
            ));
        }
        finite("body_control.stop_margin", control.stop_margin, 1.0)?;
        finite("body_control.full_speed_margin", control.full_speed_margin, 1.0)?;
        if control.full_speed_margin <= control.stop_margin {
            return Err(ConfigError::invalid(
                "body_control.full_speed_margin",
                control.full_speed_margin,
                format!("must be greater than body_control.stop_margin ({})", control.stop_margin),
            ));
        }

        let supervision = &self.supervision;
        let period = physics.control_period;
        if !(supervision.restart_delay.is_finite() && supervision.restart_delay >= 2.0 * period && supervision.restart_delay <= 60.0) {
            return Err(ConfigError::invalid(
                "supervision.restart_delay",
                supervision.restart_delay,
                format!(
                    "must be within [{}, 60] s: at least two control periods (the new incarnation connects a tick before it joins)",
                    2.0 * period
                ),
            ));
        }
        positive("supervision.hang_deadline", supervision.hang_deadline, 60.0)?;
        if !(1..=10_000).contains(&supervision.hang_periods) {
            return Err(ConfigError::invalid("supervision.hang_periods", supervision.hang_periods, "must be within [1, 10000]"));
        }
        if supervision.max_restarts > 1_000_000 {
            return Err(ConfigError::invalid("supervision.max_restarts", supervision.max_restarts, "must be within [0, 1000000]"));
        }
        if supervision.agent_max_restarts > 1_000_000 {
            return Err(ConfigError::invalid(
                "supervision.agent_max_restarts",
                supervision.agent_max_restarts,
                "must be within [0, 1000000]",
            ));
        }
        positive("supervision.restart_window", supervision.restart_window, 1.0e6)?;
        Ok(())
    }
}

fn finite(field: &str, value: f64, max_abs: f64) -> Result<(), ConfigError> {
    if value.is_finite() && value.abs() <= max_abs {
        Ok(())
    } else {
        Err(ConfigError::invalid(field, value, format!("must be a finite number in [-{max_abs}, {max_abs}]")))
    }
}

fn positive(field: &str, value: f64, max: f64) -> Result<(), ConfigError> {
    if value.is_finite() && value > 0.0 && value <= max {
        Ok(())
    } else {
        Err(ConfigError::invalid(field, value, format!("must be greater than 0 and at most {max} (SI units)")))
    }
}

fn within(field: &str, value: f64, min: f64, max: f64) -> Result<(), ConfigError> {
    if value.is_finite() && (min..=max).contains(&value) {
        Ok(())
    } else {
        Err(ConfigError::invalid(field, value, format!("must be within [{min}, {max}] s")))
    }
}

fn non_negative(field: &str, value: f64, max: f64) -> Result<(), ConfigError> {
    if value.is_finite() && (0.0..=max).contains(&value) {
        Ok(())
    } else {
        Err(ConfigError::invalid(field, value, format!("must be within [0, {max}] (SI units)")))
    }
}

fn angle(field: &str, value: f64) -> Result<(), ConfigError> {
    if value.is_finite() && (-PI..=PI).contains(&value) {
        Ok(())
    } else {
        Err(ConfigError::invalid(field, value, "must be an angle in radians within [-pi, pi]"))
    }
}

fn inertia(field: &str, moments: [f64; 3]) -> Result<(), ConfigError> {
    let shown = format!("{moments:?}");
    if moments.iter().any(|m| !m.is_finite() || *m <= 0.0) {
        return Err(ConfigError::invalid(field, shown, "principal moments must all be greater than 0 (kg m^2)"));
    }
    let [a, b, c] = moments;
    // A physical body's principal moments satisfy the triangle inequality.
    if a + b < c || b + c < a || a + c < b {
        return Err(ConfigError::invalid(
            field,
            shown,
            "principal moments must satisfy the triangle inequality (each <= sum of the other two)",
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_robot_loads_and_round_trips() {
        let robot = RobotDescription::default_robot();
        let text = robot.to_toml_string();
        let again = RobotDescription::from_toml_str(&text, "round trip").unwrap();
        assert_eq!(robot, again);
        assert_eq!(robot.legs.len(), 6);
    }

    fn with_edit(from: &str, to: &str) -> Result<RobotDescription, ConfigError> {
        assert!(DEFAULT_ROBOT_TOML.contains(from), "default robot lacks {from:?}");
        RobotDescription::from_toml_str(&DEFAULT_ROBOT_TOML.replacen(from, to, 1), "edited")
    }

    fn expect_invalid(from: &str, to: &str, field: &str, allowed_contains: &str) {
        match with_edit(from, to) {
            Err(ConfigError::Invalid { field: f, allowed, .. }) => {
                assert_eq!(f, field);
                assert!(allowed.contains(allowed_contains), "{allowed}");
            }
            other => panic!("expected an invalid {field}, got {other:?}"),
        }
    }

    #[test]
    fn bad_values_name_their_field() {
        expect_invalid("length = 0.16", "length = -0.16", "leg.femur.length", "greater than 0");
        expect_invalid("mass = 6.0", "mass = 0.0", "body.mass", "greater than 0");
        expect_invalid("beta1 = 1.5707963267948966", "beta1 = 4.0", "legs.L1.beta1", "[-pi, pi]");
        expect_invalid("t_swing = 1.0", "t_swing = nan", "gait.t_swing", "greater than 0");
        expect_invalid("[legs.L1]", "[legs.L7]", "legs.L7", "unknown leg id");
        expect_invalid("inertia = [0.0232, 0.1600, 0.1768]", "inertia = [0.01, 0.01, 0.5]", "body.inertia", "triangle");
    }

    #[test]
    fn missing_leg_is_named() {
        let mut robot = RobotDescription::default_robot();
        robot.legs.remove("R3");
        let text = robot.to_toml_string();
        let err = RobotDescription::from_toml_str(&text, "edited").unwrap_err();
        assert!(err.to_string().contains("legs.R3"), "{err}");
    }

    #[test]
    fn a_leg_on_the_wrong_side_is_rejected() {
        let mut robot = RobotDescription::default_robot();
        robot.legs.get_mut("R2").unwrap().y0 = 0.1;
        let err = robot.validate().unwrap_err();
        assert!(err.to_string().contains("legs.R2.y0"), "{err}");
    }

    #[test]
    fn unknown_fields_and_syntax_errors_are_parse_errors() {
        let err = with_edit("[gait]", "[gait]\nspeed = 3").unwrap_err();
        assert!(matches!(err, ConfigError::Parse { .. }), "{err}");
        assert!(err.to_string().contains("speed"), "{err}");
    }
}

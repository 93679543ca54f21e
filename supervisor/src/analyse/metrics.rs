//! What a run measured, from its messages: distance and speed, gait convergence and
//! pattern, stability, body height, joint smoothness. The same for in-process and
//! multi-process runs, since both produce the same messages.

use crate::analyse::after_loss::{AfterLoss, AfterLossRecorder};
use crate::analyse::digest::Digest;
use crate::analyse::moments::Moments;
use crate::tick::TickMessages;
use body_agent::gait_analysis::{GaitPattern, GaitRecorder};
use body_agent::odometry::Odometry;
use body_agent::stability::{StabilityRecord, centre_of_pressure, polygon_margin};
use leg_agent::kinematics::LegKinematics;
use physics_agent::Terrain;
use runtime::latency::{LatencyRecorder, Series};
use schemas::{LegPhase, RobotDescription};

/// Speed statistics start after this warm-up (s): the robot starts from rest.
pub const WARM_UP: f64 = 3.0;

/// The robot has fallen when its body touches the ground or leans this far from upright
/// (deg): more than the steepest accepted slope (30 deg) leans a level-walking body, and past
/// where its legs can hold it.
pub const FALL_TILT_DEG: f64 = 45.0;

/// When and how the robot fell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fall {
    /// Simulation time (s).
    pub at: f64,
    pub cause: FallCause,
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FallCause {
    BodyTouchedGround,
    /// Tilted past [`FALL_TILT_DEG`] (deg).
    Tilted(f64),
}

impl std::fmt::Display for FallCause {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FallCause::BodyTouchedGround => f.write_str("the body touched the ground"),
            FallCause::Tilted(degrees) => write!(f, "the body tilted {degrees:.0} deg, past {FALL_TILT_DEG} deg"),
        }
    }
}

/// The stability margins of one tick (m; `None` where there is no polygon of three feet).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TickStability {
    /// The centre of mass (body origin) against the feet of the legs whose controllers say
    /// they are in stance: the stability the rules control.
    pub planned: Option<f64>,
    /// The same against the feet that carry load (sensed contact, `physics.contact_threshold`)
    /// where the joints put them.
    pub measured: Option<f64>,
    /// The centre of pressure of the measured ground forces in the loaded feet's polygon.
    pub centre_of_pressure: Option<f64>,
}

impl TickStability {
    pub fn of(tick: &TickMessages, kinematics: &[LegKinematics; 6]) -> TickStability {
        const COM: [f64; 2] = [0.0, 0.0];
        let standing: Vec<[f64; 2]> =
            tick.leg_states.iter().flatten().filter(|s| s.phase() == LegPhase::Stance).map(|s| [s.foot[0], s.foot[1]]).collect();
        let loaded: Vec<([f64; 2], f64)> = tick
            .sensors
            .iter()
            .zip(kinematics)
            .filter(|(s, _)| s.contact)
            .map(|(s, k)| {
                let foot = k.forward(&s.joint_angle);
                ([foot.x, foot.y], s.foot_force[2])
            })
            .collect();
        let feet: Vec<[f64; 2]> = loaded.iter().map(|(p, _)| *p).collect();
        TickStability {
            planned: polygon_margin(COM, &standing),
            measured: polygon_margin(COM, &feet),
            centre_of_pressure: centre_of_pressure(&loaded).and_then(|cop| polygon_margin(cop, &feet)),
        }
    }
}

/// The body's velocity along its own heading (m/s).
pub fn forward_speed(body: &schemas::BodyState) -> f64 {
    let yaw = yaw_of(body.orientation);
    body.linear_velocity[0] * yaw.cos() + body.linear_velocity[1] * yaw.sin()
}

/// Accumulates per-tick measurements.
#[derive(Debug, Clone)]
pub struct Metrics {
    period: f64,
    gait: GaitRecorder,
    start: Option<[f64; 3]>,
    start_yaw: f64,
    ticks: u64,
    /// (time, forward position along the start heading) of the first tick after the warm-up
    /// and of the last tick.
    after_warm_up: Option<(f64, f64)>,
    last_position: Option<(f64, f64)>,
    /// The forward speed's running moments, and their values at each of the gait's
    /// checkpoints (for the speed's variation from convergence on).
    speed: Moments,
    speed_at_checkpoints: Vec<(f64, Moments)>,
    last_state: Option<schemas::BodyState>,
    /// Over the run, each figure of [`TickStability`].
    planned: StabilityRecord,
    measured: StabilityRecord,
    centre_of_pressure: StabilityRecord,
    kinematics: [LegKinematics; 6],
    terrain: Terrain,
    /// Least height of the body origin above the ground below it (m).
    min_body_height: f64,
    /// Largest angle between the body's z axis and the vertical (rad).
    max_tilt: f64,
    body_ground_contact: bool,
    fall: Option<Fall>,
    previous_joint_velocity: Option<[[f64; 3]; 6]>,
    max_joint_acceleration: f64,
    max_joint_speed: f64,
    pub messages: u64,
    digest: Digest,
    /// Per leg and tick: publish time of the command minus that of its sensors, where the
    /// messages carry publish times (multi-process runs): a histogram (three significant
    /// digits), the exact maximum beside it.
    reaction: LatencyRecorder,
    reaction_max_ns: u64,
    odometry: Odometry,
    after_loss: AfterLossRecorder,
}

impl Metrics {
    pub fn new(robot: &RobotDescription, terrain: &Terrain) -> Metrics {
        Metrics {
            period: robot.physics.control_period,
            gait: GaitRecorder::new(),
            start: None,
            start_yaw: 0.0,
            ticks: 0,
            after_warm_up: None,
            last_position: None,
            speed: Moments::default(),
            speed_at_checkpoints: Vec::new(),
            last_state: None,
            planned: StabilityRecord::default(),
            measured: StabilityRecord::default(),
            centre_of_pressure: StabilityRecord::default(),
            kinematics: LegKinematics::all(robot),
            terrain: terrain.clone(),
            min_body_height: f64::INFINITY,
            max_tilt: 0.0,
            body_ground_contact: false,
            fall: None,
            previous_joint_velocity: None,
            max_joint_acceleration: 0.0,
            max_joint_speed: 0.0,
            messages: 0,
            digest: Digest::default(),
            reaction: LatencyRecorder::new(),
            reaction_max_ns: 0,
            odometry: Odometry::new(),
            after_loss: AfterLossRecorder::default(),
        }
    }

    pub fn record(&mut self, tick: &TickMessages) {
        let time = tick.tick as f64 * self.period;
        let body = &tick.body_state;
        let yaw = yaw_of(body.orientation);
        let start = *self.start.get_or_insert(body.position);
        if tick.tick == 0 {
            self.start_yaw = yaw;
        }
        let heading = [self.start_yaw.cos(), self.start_yaw.sin()];
        let forward = (body.position[0] - start[0]) * heading[0] + (body.position[1] - start[1]) * heading[1];
        self.ticks += 1;
        if time >= WARM_UP && self.after_warm_up.is_none() {
            self.after_warm_up = Some((time, forward));
        }
        self.last_position = Some((time, forward));
        let [x, y, z] = body.position;
        self.min_body_height = self.min_body_height.min(z - self.terrain.height_at(x, y));
        let tilt = tilt_of(body.orientation);
        self.max_tilt = self.max_tilt.max(tilt);
        self.body_ground_contact |= body.body_ground_contact;
        if self.fall.is_none() {
            let cause = if body.body_ground_contact {
                Some(FallCause::BodyTouchedGround)
            } else {
                (tilt.to_degrees() > FALL_TILT_DEG).then_some(FallCause::Tilted(tilt.to_degrees()))
            };
            self.fall = cause.map(|cause| Fall { at: time, cause });
        }
        let margins = self.record_stability(tick);
        self.after_loss.record(tick, time, forward, margins.measured);
        // A leg that is down does not swing: it takes no steps.
        if self.gait.record(time, tick.leg_states.map(|s| s.is_some_and(|s| s.phase().is_swing()))) {
            self.speed_at_checkpoints.push((time, self.speed));
        }
        if time >= WARM_UP {
            self.speed.add(forward_speed(body));
        }
        self.odometry.update(&tick.leg_states);
        let velocities = tick.sensors.map(|s| s.joint_velocity);
        if let (true, Some(previous)) = (time >= WARM_UP, self.previous_joint_velocity) {
            for (now, before) in velocities.iter().flatten().zip(previous.iter().flatten()) {
                self.max_joint_acceleration = self.max_joint_acceleration.max((now - before).abs() / self.period);
                self.max_joint_speed = self.max_joint_speed.max(now.abs());
            }
        }
        self.previous_joint_velocity = Some(velocities);
        self.last_state = Some(*body);
        self.messages += tick.message_count();
        self.digest.add(tick);
        for (sensors, command) in tick.sensors.iter().zip(&tick.leg_commands) {
            let Some(command) = command else { continue };
            if sensors.stamp.publish_ns > 0 && command.stamp.publish_ns >= sensors.stamp.publish_ns {
                let reaction = command.stamp.publish_ns - sensors.stamp.publish_ns;
                self.reaction.record(Series::Reaction, reaction);
                self.reaction_max_ns = self.reaction_max_ns.max(reaction);
            }
        }
    }

    fn record_stability(&mut self, tick: &TickMessages) -> TickStability {
        let margins = TickStability::of(tick, &self.kinematics);
        self.planned.record(margins.planned);
        self.measured.record(margins.measured);
        self.centre_of_pressure.record(margins.centre_of_pressure);
        margins
    }

    /// How the robot walked after its first lost leg, if it lost one.
    pub fn after_loss(&self) -> Option<AfterLoss> {
        self.after_loss.figures()
    }

    /// Leg reaction time: from physics publishing a leg's sensors to that leg publishing its
    /// command, as (median, 99th percentile, maximum) in microseconds (the percentiles to
    /// three significant digits); `None` without publish times (in-process runs).
    pub fn reaction_time_us(&self) -> Option<(f64, f64, f64)> {
        let percentiles = self.reaction.percentiles(Series::Reaction)?;
        Some((percentiles.p50_us, percentiles.p99_us, self.reaction_max_ns as f64 / 1e3))
    }

    /// Digest of every message so far (see [`Digest`]).
    pub fn digest(&self) -> String {
        self.digest.hex()
    }

    pub fn gait(&self) -> &GaitRecorder {
        &self.gait
    }

    pub fn sim_time(&self) -> f64 {
        self.ticks as f64 * self.period
    }

    /// Ticks recorded.
    pub fn ticks(&self) -> u64 {
        self.ticks
    }

    /// Forward distance (m) as the stance legs' kinematic odometry estimates it.
    pub fn odometry_distance(&self) -> f64 {
        self.odometry.position[0]
    }

    pub fn distance(&self) -> f64 {
        self.last_position.map_or(0.0, |(_, forward)| forward)
    }

    /// Lateral displacement (m, across the start heading) and heading change (deg).
    pub fn lateral_and_yaw(&self) -> (f64, f64) {
        match (self.start, self.last_state) {
            (Some(start), Some(last)) => {
                let (s, c) = self.start_yaw.sin_cos();
                let lateral = -(last.position[0] - start[0]) * s + (last.position[1] - start[1]) * c;
                let mut yaw = (yaw_of(last.orientation) - self.start_yaw).to_degrees();
                yaw = (yaw + 180.0).rem_euclid(360.0) - 180.0;
                (lateral, yaw)
            }
            _ => (0.0, 0.0),
        }
    }

    /// Mean forward speed after the warm-up: displacement over time.
    pub fn mean_speed(&self) -> Option<f64> {
        match (self.after_warm_up, self.last_position) {
            (Some(a), Some(b)) if b.0 > a.0 => Some((b.1 - a.1) / (b.0 - a.0)),
            _ => None,
        }
    }

    /// Coefficient of variation of the forward speed sampled each tick, from convergence on
    /// (from the warm-up if the gait did not converge): the running moments since the gait's
    /// checkpoint at that time.
    pub fn speed_cv(&self) -> Option<f64> {
        let since = self.gait.convergence_time().unwrap_or(WARM_UP).max(WARM_UP);
        let at = self.speed_at_checkpoints.partition_point(|(time, _)| *time < since);
        let (_, before) = self.speed_at_checkpoints.get(at)?;
        self.speed.since(before).coefficient_of_variation()
    }

    pub fn convergence_time(&self) -> Option<f64> {
        self.gait.convergence_time()
    }

    /// The convergence time in steady step periods P*: how many cycles the legs took.
    pub fn convergence_cycles(&self) -> Option<f64> {
        self.convergence_time().zip(self.gait.steady_period()).map(|(t, period)| t / period)
    }

    pub fn pattern(&self) -> GaitPattern {
        self.gait.pattern()
    }

    pub fn duty_factor(&self) -> Option<f64> {
        let since = self.convergence_time().unwrap_or(WARM_UP);
        self.gait.duty_factor(since)
    }

    /// Stability by the legs' published phases (what the rules control).
    pub fn planned_stability(&self) -> StabilityRecord {
        self.planned
    }

    /// Stability by the loaded feet, and the centre of pressure's margin in their polygon.
    pub fn measured_stability(&self) -> (StabilityRecord, StabilityRecord) {
        (self.measured, self.centre_of_pressure)
    }

    pub fn min_body_height(&self) -> f64 {
        self.min_body_height
    }

    /// The most the body leaned from upright over the run (deg).
    pub fn max_tilt_deg(&self) -> f64 {
        self.max_tilt.to_degrees()
    }

    pub fn body_ground_contact(&self) -> bool {
        self.body_ground_contact
    }

    /// The first tick the robot had fallen ([`FALL_TILT_DEG`]); `None` if it never did.
    pub fn fall(&self) -> Option<Fall> {
        self.fall
    }

    pub fn final_pose(&self) -> [f64; 7] {
        self.last_state.map_or([0.0; 7], |s| {
            let [x, y, z] = s.position;
            let [qx, qy, qz, qw] = s.orientation;
            [x, y, z, qx, qy, qz, qw]
        })
    }

    /// Largest joint angular acceleration after the warm-up (rad/s^2), from the sensed
    /// velocities tick to tick: a spike here is a jerk at a phase change.
    pub fn max_joint_acceleration(&self) -> f64 {
        self.max_joint_acceleration
    }

    pub fn max_joint_speed(&self) -> f64 {
        self.max_joint_speed
    }
}

/// Angle (rad) between the z axis a quaternion `[x, y, z, w]` turns to and the vertical:
/// that axis's z component is `1 - 2 (x^2 + y^2)`.
fn tilt_of(q: [f64; 4]) -> f64 {
    let [x, y, _, _] = q;
    (1.0 - 2.0 * (x * x + y * y)).clamp(-1.0, 1.0).acos()
}

/// Yaw (rad) of a quaternion `[x, y, z, w]`.
fn yaw_of(q: [f64; 4]) -> f64 {
    let [x, y, z, w] = q;
    (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
}

#[cfg(test)]
mod tests {
    use super::*;
    use body_agent::stability::stability_margin;
    use schemas::{BodyState, LegCommand, LegSensors, LegState};

    fn tick_with_stance_feet(feet: &[[f64; 3]]) -> TickMessages {
        let mut leg_states = [None; 6];
        for (i, foot) in feet.iter().enumerate() {
            leg_states[i] = Some(LegState { phase: LegPhase::Stance as u8, foot: *foot, ..LegState::default() });
        }
        for state in leg_states.iter_mut().skip(feet.len()) {
            *state = Some(LegState { phase: LegPhase::Swing as u8, ..LegState::default() });
        }
        TickMessages {
            tick: 0,
            sensors: [LegSensors::default(); 6],
            body_state: BodyState::default(),
            body_command: None,
            leg_states,
            leg_commands: [None::<LegCommand>; 6],
            health: None,
        }
    }

    #[test]
    fn the_planned_figure_is_the_margin_of_the_legs_the_controllers_say_stand() {
        let mut metrics = Metrics::new(&RobotDescription::default_robot(), &Terrain::flat());
        let tripod = [[0.24, 0.32, -0.14], [0.0, -0.32, -0.14], [-0.24, 0.32, -0.14]];
        metrics.record(&tick_with_stance_feet(&tripod));
        let expected = stability_margin([0.0, 0.0], &tripod.map(|f| [f[0], f[1]]));
        assert_eq!(metrics.planned_stability().min_margin, Some(expected));
        metrics.record(&tick_with_stance_feet(&tripod[..2]));
        let planned = metrics.planned_stability();
        assert_eq!((planned.ticks, planned.fewer_than_three_feet, planned.below_zero), (2, 1, 1));
        assert_eq!(planned.min_margin, Some(expected), "two feet are counted, not measured");
        // No foot senses contact in these ticks: the measured figure has no polygon at all.
        assert_eq!(metrics.measured_stability().0.fewer_than_three_feet, 2);
    }

    #[test]
    fn the_fall_is_the_first_tick_the_body_touched_the_ground_or_leaned_past_the_limit() {
        let robot = RobotDescription::default_robot();
        let upright = |tick: u64| TickMessages {
            tick,
            body_state: BodyState { orientation: [0.0, 0.0, 0.0, 1.0], ..BodyState::default() },
            ..tick_with_stance_feet(&[])
        };
        let mut metrics = Metrics::new(&robot, &Terrain::flat());
        metrics.record(&upright(0));
        let mut leaning = upright(1);
        let half = (50f64.to_radians() / 2.0).sin_cos();
        leaning.body_state.orientation = [half.0, 0.0, 0.0, half.1]; // 50 deg about x
        metrics.record(&leaning);
        let mut touching = upright(2);
        touching.body_state.body_ground_contact = true;
        metrics.record(&touching);
        let fall = metrics.fall().expect("it fell");
        assert_eq!(fall.at, robot.physics.control_period);
        assert!(matches!(fall.cause, FallCause::Tilted(d) if (d - 50.0).abs() < 1e-9), "{:?}", fall.cause);

        let mut metrics = Metrics::new(&robot, &Terrain::flat());
        metrics.record(&upright(0));
        metrics.record(&touching);
        assert_eq!(metrics.fall().map(|f| f.cause), Some(FallCause::BodyTouchedGround));
        let mut steady = Metrics::new(&robot, &Terrain::flat());
        steady.record(&upright(0));
        assert_eq!(steady.fall(), None);
    }
}

//! The physics agent's core: one control tick = apply the legs' commands, run the physics
//! steps of one control period, and report the sensors. No IO, no clock.
//!
//! Which commands a period is stepped with follows the robot's tick schedule
//! (`physics.tick_schedule`); both runners, in-process and multi-process, do per tick k:
//! [`PhysicsCore::observe`] sensors(k), [`PhysicsCore::before_commands`] (overlapped: step
//! with the commands of k-1), collect the commands(k), [`PhysicsCore::take_commands`]
//! (serial: step with them; overlapped: queue them for the next tick).
//!
//! A leg lost for good ([`PhysicsCore::lose_legs`]) has no command from its loss on: its motors
//! fold it up to the robot's tucked pose (`leg.tucked`) over [`TUCK_TIME`] and hold it there.

use schemas::{BodyState, LegCommand, LegId, LegSensors, RobotDescription, TickSchedule};

use crate::sensors::ForceAccumulator;
use crate::terrain::Terrain;
use crate::world::{HexapodWorld, JointTarget, LegMode};

/// What the physics agent reports at the start of a control tick.
#[derive(Debug, Clone, Copy)]
pub struct Observation {
    pub tick: u64,
    pub legs: [LegSensors; 6],
    pub body: BodyState,
}

/// Outcome of applying one tick's commands.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Applied {
    /// Legs whose command was missing: their motors went limp or held (by config).
    pub missing: u8,
    /// Commands refused because a value was not finite: treated as missing.
    pub rejected: u8,
}

/// How long a lost leg takes to fold up (s): clear of the ground within half a swing, and
/// without the jerk of a step target that would kick the body.
pub const TUCK_TIME: f64 = 0.5;

/// A lost leg on its way to the tucked pose.
#[derive(Debug, Clone, Copy)]
struct Tuck {
    /// The joint targets it held when its last command acted.
    from: [f64; 3],
    /// The control periods it has been folding so far.
    periods: u64,
}

#[derive(Debug)]
pub struct PhysicsCore {
    pub world: HexapodWorld,
    forces: ForceAccumulator,
    previous_velocity: [f64; 3],
    tick: u64,
    /// Overlapped schedule: the commands of the previous tick, stepped with at this one;
    /// `None` before the first tick's (the motors hold the start pose).
    queued: Option<[Option<LegCommand>; 6]>,
    /// The robot's tucked pose (`leg.tucked`).
    tucked: [f64; 3],
    /// The legs lost for good (bit mask of `AgentId::bit`), as the sensors report them...
    lost: u8,
    /// ...and how far each has folded (`None` before its first period without a command).
    tucks: [Option<Tuck>; 6],
}

impl PhysicsCore {
    /// The robot placed on `terrain` with these joint angles, its feet on the ground. The
    /// motors hold that pose for one control period before tick 0, so that the first sensors
    /// report the contacts (and loads) the robot really has.
    pub fn new(robot: &RobotDescription, terrain: &Terrain, joint_angles: [[f64; 3]; 6], body_height: f64) -> PhysicsCore {
        let mut core = PhysicsCore {
            world: HexapodWorld::new(robot, terrain, joint_angles, body_height),
            forces: ForceAccumulator::default(),
            previous_velocity: [0.0; 3],
            tick: 0,
            queued: None,
            tucked: robot.leg.tucked,
            lost: 0,
            tucks: [None; 6],
        };
        core.run_period();
        core
    }

    fn run_period(&mut self) {
        self.previous_velocity = self.world.body_state(self.tick, [0.0; 3], 1.0).linear_velocity;
        self.forces.reset();
        self.world.follow_robot();
        for _ in 0..self.world.spec().substeps() {
            self.world.step();
            self.forces.add_step(&self.world);
        }
    }

    pub fn tick(&self) -> u64 {
        self.tick
    }

    /// The sensors of the current tick (the state after the last control period).
    pub fn observe(&self) -> Observation {
        let forces = self.forces.mean_forces();
        let lost = self.lost;
        Observation {
            tick: self.tick,
            legs: LegId::ALL.map(|leg| LegSensors { lost_legs: lost, ..self.world.leg_sensors(leg, self.tick, forces[leg.index()]) }),
            body: self.world.body_state(self.tick, self.previous_velocity, self.world.spec().control_period),
        }
    }

    /// Whether this core steps with the previous tick's commands (the overlapped schedule).
    pub fn overlapped(&self) -> bool {
        self.world.spec().tick_schedule == TickSchedule::Overlapped
    }

    /// Tick k, after its sensors are out and before its commands are in: the overlapped
    /// schedule advances one control period now, with the commands of tick k-1 (before the
    /// first tick's, the motors keep holding the start pose); the serial one waits.
    pub fn before_commands(&mut self) {
        if !self.overlapped() {
            return;
        }
        match self.queued.take() {
            Some(commands) => {
                self.apply_and_step(&commands);
            }
            None => self.advance(),
        }
    }

    /// Tick k's commands (`None` for a leg without a live controller): the serial schedule
    /// applies them and advances one control period; the overlapped one keeps them for the
    /// next tick's [`PhysicsCore::before_commands`].
    pub fn take_commands(&mut self, commands: [Option<LegCommand>; 6]) {
        if self.overlapped() {
            self.queued = Some(commands);
        } else {
            self.apply_and_step(&commands);
        }
    }

    /// The legs in `mask` (bit mask of `AgentId::bit`) are lost for good: from its first
    /// period without a command on (the one it is lost at), each folds up and stays folded,
    /// whatever commands come.
    pub fn lose_legs(&mut self, mask: u8) {
        self.lost |= mask;
    }

    fn is_lost(&self, leg: LegId) -> bool {
        self.lost & schemas::AgentId::Leg(leg).bit() != 0
    }

    /// A lost leg's joint targets for the next period: a smooth (cosine) blend from the pose
    /// it held to the tucked one over [`TUCK_TIME`].
    fn fold(&mut self, leg: LegId) -> [JointTarget; 3] {
        let period = self.world.spec().control_period;
        let held = self.world.targets[leg.index()].map(|t| t.angle);
        let tuck = self.tucks[leg.index()].get_or_insert(Tuck { from: held, periods: 0 });
        tuck.periods += 1;
        let s = (tuck.periods as f64 * period / TUCK_TIME).min(1.0);
        let blend = 0.5 - 0.5 * (std::f64::consts::PI * s).cos();
        let rate = if s < 1.0 { 0.5 * std::f64::consts::PI * (std::f64::consts::PI * s).sin() / TUCK_TIME } else { 0.0 };
        let (from, to) = (tuck.from, self.tucked);
        std::array::from_fn(|j| JointTarget { angle: from[j] + blend * (to[j] - from[j]), velocity: rate * (to[j] - from[j]) })
    }

    /// Apply these commands (`None` for a leg without a live controller) and advance one
    /// control period.
    pub fn apply_and_step(&mut self, commands: &[Option<LegCommand>; 6]) -> Applied {
        let mut applied = Applied::default();
        let missing_mode = LegMode::from(self.world.spec().missing_leg);
        for leg in LegId::ALL {
            let command = commands[leg.index()];
            if self.is_lost(leg) && command.is_none() {
                let targets = self.fold(leg);
                self.world.hold_at(leg, targets);
                continue;
            }
            let valid = command.filter(|c| c.joint_target.iter().chain(&c.joint_velocity).all(|v| v.is_finite()));
            if command.is_some() && valid.is_none() {
                applied.rejected += 1;
            }
            match valid {
                Some(command) => {
                    self.world.set_mode(leg, LegMode::Active);
                    self.world.set_targets(
                        leg,
                        std::array::from_fn(|j| JointTarget { angle: command.joint_target[j], velocity: command.joint_velocity[j] }),
                    );
                }
                None => {
                    applied.missing += 1;
                    self.world.set_mode(leg, missing_mode);
                }
            }
        }
        self.advance();
        applied
    }

    fn advance(&mut self) {
        self.run_period();
        self.tick += 1;
    }
}

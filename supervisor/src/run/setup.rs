//! Everything that defines a run, whichever way it is executed: the robot, the gait, the
//! command, the start, the rules, the faults and the ground.

use body_agent::command::BodyController;
use body_agent::velocity::VelocityProfile;
use leg_agent::gaits::PeriodicGait;
use leg_agent::kinematics::LegKinematics;
use leg_agent::rules::RuleSwitches;
use leg_agent::{ControllerConfig, GaitMode};
use nalgebra::Vector3;
use physics_agent::Terrain;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use schemas::{LegId, RobotDescription};

use crate::run::faults::FaultSchedule;
use crate::run::remote::Placement;
use crate::run::supervision::LegLossPolicy;

/// Where the feet start.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum InitialPose {
    /// Periodic gaits: where the phase table puts each leg; free gait: every foot at the
    /// centre of its stride.
    Nominal,
    /// Every foot at a uniformly random position between PEP and AEP (seeded): the paper's
    /// "random, unstable phases".
    Random,
}

/// Everything that defines a run, whichever way it is executed.
#[derive(Debug, Clone)]
pub struct RunSetup {
    pub robot: RobotDescription,
    pub mode: GaitMode,
    pub profile: VelocityProfile,
    pub init: InitialPose,
    pub seed: u64,
    /// Which local rules are on (all, normally; off for experiments).
    pub switches: RuleSwitches,
    /// Faults to inject (none, normally).
    pub faults: FaultSchedule,
    /// The ground (flat, normally).
    pub terrain: Terrain,
    /// Which legs run on other machines (none, normally; multi-process runs only).
    pub placement: Placement,
    /// What a leg lost for good does to the run (the others walk on, normally).
    pub on_leg_loss: LegLossPolicy,
}

impl RunSetup {
    /// The usual run of `robot`: the free gait at the commanded 0.1 m/s from the nominal
    /// pose, seed 0, every rule on, no faults, flat ground. Change what differs with
    /// `RunSetup { seed: 3, ..RunSetup::new(robot) }`.
    pub fn new(robot: RobotDescription) -> RunSetup {
        RunSetup {
            robot,
            mode: GaitMode::Free,
            profile: VelocityProfile::forward(0.1),
            init: InitialPose::Nominal,
            seed: 0,
            switches: RuleSwitches::ALL_ON,
            faults: FaultSchedule::none(),
            terrain: Terrain::flat(),
            placement: Placement::default(),
            on_leg_loss: LegLossPolicy::WalkOn,
        }
    }

    /// The paper's experiment: the free gait from random leg positions (seeded) at the
    /// commanded 0.1 m/s, no faults: what the benchmarks run.
    pub fn paper_experiment(robot: RobotDescription, seed: u64) -> RunSetup {
        RunSetup { init: InitialPose::Random, seed, ..RunSetup::new(robot) }
    }

    /// The control ticks `duration` seconds of simulation take.
    pub fn ticks_for(&self, duration: f64) -> u64 {
        (duration / self.robot.physics.control_period).round() as u64
    }

    /// The joint angles every leg starts with: feet on the ground at the standing height.
    pub fn initial_joint_angles(&self) -> [[f64; 3]; 6] {
        let stride = self.robot.gait.stride;
        let mut rng = StdRng::seed_from_u64(self.seed);
        let along: [f64; 6] = std::array::from_fn(|i| match (self.init, self.mode) {
            (InitialPose::Random, _) => rng.random_range(-stride / 2.0..=stride / 2.0),
            (InitialPose::Nominal, GaitMode::Periodic(gait)) => gait.initial_position(LegId::ALL[i], self.stroke(gait)),
            (InitialPose::Nominal, GaitMode::Free) => 0.0,
        });
        LegId::ALL.map(|leg| {
            let mut foot = Vector3::from(self.robot.nominal_foot(leg));
            foot.x += along[leg.index()];
            LegKinematics::new(&self.robot, leg)
                .inverse_nearest(&foot, &[0.0, -0.4, 1.8])
                .expect("start positions lie inside the checked stride rectangle")
        })
    }

    /// Stance stroke of a periodic gait at the profile's initial velocity (at its fastest foot).
    fn stroke(&self, gait: PeriodicGait) -> f64 {
        self.profile.at(0.0).fastest_foot(&self.robot).1 * gait.stance_time(self.robot.gait.t_swing)
    }

    pub fn controller_config(&self) -> ControllerConfig {
        let mut config = ControllerConfig::new(&self.robot, self.robot.physics.control_period, self.mode);
        config.switches = self.switches;
        config
    }

    pub fn body_controller(&self) -> BodyController {
        BodyController::new(&self.robot, self.profile.clone(), self.robot.physics.control_period, self.mode == GaitMode::Free)
    }
}

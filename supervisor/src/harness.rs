//! The in-process harness: physics, six leg controllers and the body agent stepping in
//! lockstep in one process — the same cores the separate processes run.
//!
//! The lockstep protocol of one control tick k (the multi-process run follows it too):
//! physics reports sensors(k) and body state(k); the body agent computes its command(k)
//! from the legs' states of tick k-1; every leg computes state(k) and command(k) from its own
//! sensors(k), the body command of tick k-1 and the states of tick k-1 of the legs it
//! observes; physics applies the commands(k) and steps one control period. Everything an
//! agent reads from another agent is one tick old, so the order in which agents run within
//! a tick does not matter.

use body_agent::command::{BodyController, SpeedProfile};
use leg_agent::gaits::PeriodicGait;
use leg_agent::kinematics::LegKinematics;
use leg_agent::rules::RuleSwitches;
use leg_agent::{ControllerConfig, GaitMode, LegController, LegInputs};
use nalgebra::Vector3;
use physics_agent::PhysicsCore;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use schemas::{BodyCommand, BodyState, LegCommand, LegId, LegSensors, LegState, RobotDescription};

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
    pub profile: SpeedProfile,
    pub init: InitialPose,
    pub seed: u64,
    /// Which local rules are on (all, normally; off for experiments).
    pub switches: RuleSwitches,
}

impl RunSetup {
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

    /// Stance stroke of a periodic gait at the profile's initial speed.
    fn stroke(&self, gait: PeriodicGait) -> f64 {
        self.profile.speed_at(0.0).abs() * gait.stance_time(self.robot.gait.t_swing)
    }

    pub fn controller_config(&self) -> ControllerConfig {
        let mut config = ControllerConfig::new(&self.robot, self.robot.physics.control_period, self.mode);
        config.switches = self.switches;
        config
    }

    pub fn body_controller(&self) -> BodyController {
        BodyController::new(
            &self.robot,
            self.profile.clone(),
            self.robot.physics.control_period,
            self.mode == GaitMode::Free,
        )
    }

}

/// Every message of one control tick, as the bus would carry it.
#[derive(Debug, Clone, Copy)]
pub struct TickMessages {
    pub tick: u64,
    pub sensors: [LegSensors; 6],
    pub body_state: BodyState,
    pub body_command: BodyCommand,
    pub leg_states: [LegState; 6],
    pub leg_commands: [LegCommand; 6],
}

/// The robot with all its agents in one process.
#[derive(Debug)]
pub struct InProcess {
    pub physics: PhysicsCore,
    legs: Vec<LegController>,
    body: BodyController,
    states: [Option<LegState>; 6],
    body_command: BodyCommand,
}

impl InProcess {
    pub fn new(setup: &RunSetup) -> InProcess {
        let angles = setup.initial_joint_angles();
        let physics = PhysicsCore::new(&setup.robot, angles, setup.robot.standing_body_height());
        let first = physics.observe();
        let config = setup.controller_config();
        let legs = LegId::ALL
            .iter()
            .map(|&leg| LegController::new(leg, &setup.robot, config.clone(), 1, &first.legs[leg.index()]))
            .collect();
        let body = setup.body_controller();
        // Tick 0 has no previous body command: the legs stand (zero speed, nominal height).
        let body_command = BodyCommand::default();
        InProcess {
            physics,
            legs,
            body,
            states: [None; 6],
            body_command,
        }
    }

    /// Run one control tick; returns its messages.
    pub fn step(&mut self) -> TickMessages {
        let observation = self.physics.observe();
        let tick = observation.tick;
        let body_command = self.body.command(tick, &self.states);
        let mut leg_states = [LegState::default(); 6];
        let mut leg_commands = [LegCommand::default(); 6];
        for (i, controller) in self.legs.iter_mut().enumerate() {
            let output = controller.step(&LegInputs {
                tick,
                sensors: &observation.legs[i],
                body: &self.body_command,
                observed: &self.states,
            });
            leg_states[i] = output.state;
            leg_commands[i] = output.command;
        }
        self.physics.apply_and_step(&leg_commands.map(Some));
        self.states = leg_states.map(Some);
        self.body_command = body_command;
        TickMessages {
            tick,
            sensors: observation.legs,
            body_state: observation.body,
            body_command,
            leg_states,
            leg_commands,
        }
    }

    pub fn ik_failures(&self) -> u64 {
        self.legs.iter().map(LegController::ik_failures).sum()
    }
}

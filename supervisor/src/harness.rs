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
//!
//! Faults are simulated as the multi-process run takes them: an agent that is killed (or
//! stopped for longer than the hang deadline) at tick k is dropped and takes no part from
//! tick k on; its new incarnation is created from its sensors at tick k + restart_delay.
//! The body agent's command of a tick it is down in is missing: the legs walk on as last
//! told. So a faulted lockstep run has an in-process reference too.

use body_agent::command::BodyController;
use body_agent::velocity::VelocityProfile;
use leg_agent::gaits::PeriodicGait;
use leg_agent::kinematics::LegKinematics;
use leg_agent::rules::RuleSwitches;
use leg_agent::{ControllerConfig, GaitMode, LegController, LegInputs};
use nalgebra::Vector3;
use physics_agent::PhysicsCore;
pub use physics_agent::Terrain;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};
use schemas::{AgentId, BodyCommand, BodyState, DownCause, LegCommand, LegId, LegSensors, LegState, Liveness, RobotDescription};

use crate::faults::{FaultKind, FaultSchedule};
use crate::supervision::{FaultLog, RestartPolicy};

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
}

impl RunSetup {
    /// The paper's experiment: the free gait from random leg positions (seeded) at the
    /// commanded 0.1 m/s, no faults: what the benchmarks run.
    pub fn paper_experiment(robot: RobotDescription, seed: u64) -> RunSetup {
        RunSetup {
            robot,
            mode: GaitMode::Free,
            profile: VelocityProfile::forward(0.1),
            init: InitialPose::Random,
            seed,
            switches: RuleSwitches::ALL_ON,
            faults: FaultSchedule::none(),
            terrain: Terrain::flat(),
        }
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

/// Every message of one control tick, as the bus would carry it. An agent that is down in
/// this tick sent nothing: `None`.
#[derive(Debug, Clone, Copy)]
pub struct TickMessages {
    pub tick: u64,
    pub sensors: [LegSensors; 6],
    pub body_state: BodyState,
    pub body_command: Option<BodyCommand>,
    pub leg_states: [Option<LegState>; 6],
    pub leg_commands: [Option<LegCommand>; 6],
}

impl TickMessages {
    /// How many messages the tick holds.
    pub fn message_count(&self) -> u64 {
        let present = |n: usize| n as u64;
        7 + present(self.leg_states.iter().flatten().count())
            + present(self.leg_commands.iter().flatten().count())
            + u64::from(self.body_command.is_some())
    }
}

/// Wall time an in-process run spent in physics (observing, applying, stepping) and in the
/// control agents (six legs and the body), over `ticks` ticks.
#[derive(Debug, Clone, Copy, Default)]
pub struct StepCosts {
    pub physics: std::time::Duration,
    pub control: std::time::Duration,
    pub ticks: u64,
}

/// The robot with all its agents in one process.
#[derive(Debug)]
pub struct InProcess {
    pub physics: PhysicsCore,
    robot: RobotDescription,
    config: ControllerConfig,
    /// Each leg's controller; `None` while the leg is down.
    legs: [Option<LegController>; 6],
    body: BodyController,
    states: [Option<LegState>; 6],
    body_command: BodyCommand,
    faults: FaultSchedule,
    liveness: Liveness,
    policy: RestartPolicy,
    restart_delay_ticks: u64,
    log: FaultLog,
    ik_failures_of_the_dead: u64,
    costs: StepCosts,
}

impl InProcess {
    pub fn new(setup: &RunSetup) -> InProcess {
        let angles = setup.initial_joint_angles();
        let physics = PhysicsCore::new(&setup.robot, &setup.terrain, angles, setup.robot.standing_body_height());
        let first = physics.observe();
        let config = setup.controller_config();
        let legs = LegId::ALL.map(|leg| Some(LegController::new(leg, &setup.robot, config.clone(), 1, &first.legs[leg.index()])));
        let supervision = &setup.robot.supervision;
        let period = setup.robot.physics.control_period;
        InProcess {
            physics,
            robot: setup.robot.clone(),
            config,
            legs,
            body: setup.body_controller(),
            states: [None; 6],
            // Tick 0 has no previous body command: the legs stand (zero speed, nominal height).
            body_command: BodyCommand::default(),
            faults: setup.faults.clone(),
            liveness: Liveness::new(),
            policy: RestartPolicy::new(supervision, period),
            restart_delay_ticks: supervision.restart_delay_ticks(period),
            log: FaultLog::default(),
            ik_failures_of_the_dead: 0,
            costs: StepCosts::default(),
        }
    }

    /// Apply the faults scheduled for `tick`; an error if a restart exceeds the intensity.
    fn inject_faults(&mut self, tick: u64) -> Result<(), String> {
        let faults: Vec<_> = self.faults.at_tick(tick).copied().collect();
        for fault in faults {
            self.log.injected(fault.target, fault.kind, Some(tick), None);
            if !fault.kind.takes_agent_down(&self.robot.supervision) {
                continue;
            }
            let cause = match fault.kind {
                FaultKind::Kill => DownCause::Dead,
                FaultKind::Stop { .. } => DownCause::Hung,
            };
            let window = self.liveness.mark_down(fault.target, tick, Some(tick + self.restart_delay_ticks), cause);
            self.log.went_down(window, None);
            self.policy.check(&self.liveness, &window)?;
            if let AgentId::Leg(leg) = fault.target {
                let dropped = self.legs[leg.index()].take();
                self.ik_failures_of_the_dead += dropped.map_or(0, |c| c.ik_failures());
            }
        }
        Ok(())
    }

    /// Run one control tick; returns its messages, or an error if a fault's restart
    /// exceeds the restart intensity (the run stops).
    pub fn step(&mut self) -> Result<TickMessages, String> {
        let started = std::time::Instant::now();
        let observation = self.physics.observe();
        let tick = observation.tick;
        let observed = started.elapsed();
        self.inject_faults(tick)?;
        let joining = self.liveness.joining_at(tick);
        for agent in AgentId::in_mask(joining) {
            // The new incarnation starts from what it senses, never from saved state.
            match agent {
                AgentId::Leg(leg) => {
                    let incarnation = self.liveness.incarnation(agent, tick);
                    self.legs[leg.index()] =
                        Some(LegController::new(leg, &self.robot, self.config.clone(), incarnation, &observation.legs[leg.index()]));
                }
                AgentId::Body => self.body = self.body.fresh(),
            }
        }
        let body_command = self.liveness.is_up(AgentId::Body, tick).then(|| self.body.command(tick, &self.states));
        let mut leg_states = [None; 6];
        let mut leg_commands = [None; 6];
        for (i, controller) in self.legs.iter_mut().enumerate() {
            if let Some(controller) = controller {
                let output =
                    controller.step(&LegInputs { tick, sensors: &observation.legs[i], body: &self.body_command, observed: &self.states });
                leg_states[i] = Some(output.state);
                leg_commands[i] = Some(output.command);
            }
        }
        let controlled = started.elapsed();
        self.physics.apply_and_step(&leg_commands);
        self.costs.physics += observed + (started.elapsed() - controlled);
        self.costs.control += controlled - observed;
        self.costs.ticks += 1;
        self.states = leg_states;
        if let Some(command) = body_command {
            self.body_command = command;
        }
        Ok(TickMessages { tick, sensors: observation.legs, body_state: observation.body, body_command, leg_states, leg_commands })
    }

    /// The supervisor's health message of a tick this harness ran.
    pub fn health(&self, tick: u64) -> schemas::Health {
        self.liveness.health(tick)
    }

    /// Where the wall time of the ticks so far went.
    pub fn costs(&self) -> StepCosts {
        self.costs
    }

    pub fn fault_log(&self) -> &FaultLog {
        &self.log
    }

    pub fn ik_failures(&self) -> u64 {
        self.ik_failures_of_the_dead + self.legs.iter().flatten().map(LegController::ik_failures).sum::<u64>()
    }
}

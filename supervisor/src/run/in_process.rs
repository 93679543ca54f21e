//! The in-process harness: physics, six leg controllers and the body agent stepping in
//! lockstep in one process — the same cores the separate processes run.
//!
//! The lockstep protocol of one control tick k (the multi-process run follows it too):
//! physics reports sensors(k) and body state(k); the body agent computes its command(k)
//! from the legs' states of tick k-1; every leg computes state(k) and command(k) from its own
//! sensors(k), the body command of tick k-1 and the states of tick k-1 of the legs it
//! observes; physics applies the commands(k) and steps one control period. Everything an
//! agent reads from another agent is one tick old, so the order in which agents run within
//! a tick does not matter. With the overlapped tick schedule (`physics.tick_schedule`)
//! physics steps that period with the commands(k-1) instead, before the agents run, and
//! queues the commands(k) for the next tick (see `physics_agent::core`).
//!
//! Faults are simulated as the multi-process run takes them: an agent that is killed (or
//! stopped for longer than the hang deadline) at tick k is dropped and takes no part from
//! tick k on; its new incarnation is created from its sensors at tick k + restart_delay.
//! A leg lost at tick k (a `lose:` fault, or its own restart intensity) has none: physics
//! folds it up from tick k's commands on. The body agent's command of a tick it is down in
//! is missing: the legs walk on as last told. So a faulted lockstep run has an in-process
//! reference too.

use body_agent::command::BodyController;
use leg_agent::{ControllerConfig, LegController, LegInputs};
use physics_agent::PhysicsCore;
use schemas::{AgentId, BodyCommand, DownCause, LegId, LegState, Liveness, RobotDescription};

use crate::run::faults::{FaultKind, FaultSchedule};
use crate::run::setup::RunSetup;
use crate::run::stop::{StopRequest, StoppedBy};
use crate::run::supervision::{FaultLog, LegLossPolicy, RestartPolicy, judge_loss};
use crate::tick::TickMessages;

/// What an in-process run knows beyond its messages.
#[derive(Debug, Clone)]
pub struct InProcessFacts {
    pub faults: FaultLog,
    pub ik_failures: u64,
    pub costs: StepCosts,
    pub stopped_by: StoppedBy,
}

impl InProcessFacts {
    /// A simulated hang is a missed deadline, as in the multi-process run.
    pub fn deadline_misses(&self) -> u64 {
        self.faults.hangs()
    }
}

/// Run `ticks` control ticks of `setup` in this process; `on_tick` sees every tick's
/// messages and health in order, as it does for a multi-process run. `stop` is checked
/// before each tick; a stop, a restart beyond the restart intensity, or a leg's loss the run
/// does not walk on from, ends the run there, and what it ran so far is returned with why
/// it stopped.
pub fn run(setup: &RunSetup, ticks: u64, stop: &StopRequest, mut on_tick: impl FnMut(&TickMessages)) -> InProcessFacts {
    let mut harness = InProcess::new(setup);
    let mut stopped_by = StoppedBy::End;
    for _ in 0..ticks {
        if let Some(signal) = stop.requested() {
            stopped_by = StoppedBy::Signal(signal);
            break;
        }
        match harness.step() {
            Ok(messages) => on_tick(&messages),
            Err(stop) => {
                stopped_by = stop;
                break;
            }
        }
    }
    InProcessFacts { faults: harness.fault_log().clone(), ik_failures: harness.ik_failures(), costs: harness.costs(), stopped_by }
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
    on_leg_loss: LegLossPolicy,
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
            on_leg_loss: setup.on_leg_loss,
            restart_delay_ticks: supervision.restart_delay_ticks(period),
            log: FaultLog::default(),
            ik_failures_of_the_dead: 0,
            costs: StepCosts::default(),
        }
    }

    /// Apply the faults scheduled for `tick` as the multi-process run takes them (physics'
    /// clock decides a leg's loss the same way); why the run stops if it does.
    fn inject_faults(&mut self, tick: u64) -> Result<(), StoppedBy> {
        let faults: Vec<_> = self.faults.at_tick(tick).copied().collect();
        let supervision = &self.robot.supervision;
        let period = self.robot.physics.control_period;
        for fault in faults {
            if self.liveness.is_lost(fault.target, tick) {
                // Nothing left to fault (the multi-process supervisor skips it too).
                continue;
            }
            self.log.injected(fault.target, fault.kind, Some(tick), None);
            if !fault.kind.takes_agent_down(supervision) {
                continue;
            }
            let cause = match fault.kind {
                FaultKind::Kill | FaultKind::Lose => DownCause::Dead,
                FaultKind::Stop { .. } => DownCause::Hung,
            };
            let join = Some(tick + self.restart_delay_ticks);
            let for_good = fault.kind == FaultKind::Lose;
            let window = supervision.take_down(&mut self.liveness, fault.target, tick, join, cause, for_good, period);
            self.log.went_down(window, None);
            self.policy.check(&self.liveness, &window).map_err(StoppedBy::RestartIntensity)?;
            judge_loss(self.on_leg_loss, &self.liveness, &self.log, &window, supervision, period).map_err(StoppedBy::LegLoss)?;
            if let AgentId::Leg(leg) = fault.target {
                let dropped = self.legs[leg.index()].take();
                self.ik_failures_of_the_dead += dropped.map_or(0, |c| c.ik_failures());
            }
        }
        Ok(())
    }

    /// Run one control tick; returns its messages, or why the run stops (a fault's restart
    /// beyond the restart intensity, a leg's loss the run does not walk on from).
    pub fn step(&mut self) -> Result<TickMessages, StoppedBy> {
        let started = std::time::Instant::now();
        let observation = self.physics.observe();
        let tick = observation.tick;
        self.physics.before_commands();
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
        self.physics.lose_legs(self.liveness.lost_legs(tick));
        self.physics.take_commands(leg_commands);
        self.costs.physics += observed + (started.elapsed() - controlled);
        self.costs.control += controlled - observed;
        self.costs.ticks += 1;
        self.states = leg_states;
        if let Some(command) = body_command {
            self.body_command = command;
        }
        // The supervisor's health of the tick, as the multi-process supervisor publishes it.
        let health = Some(self.liveness.health(tick));
        Ok(TickMessages { tick, sensors: observation.legs, body_state: observation.body, body_command, leg_states, leg_commands, health })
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

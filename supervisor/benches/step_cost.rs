//! What the pieces of one control tick cost, on the default robot walking the free gait:
//! the analytic IK of one leg, one leg controller step, one physics step, the physics of one
//! control period (5 ms simulated) with today's step and with the 1 ms step used before
//! 2026-12-21, one whole tick of the in-process harness (physics, six legs, the body), and
//! the recorder's encoding of one tick (every message, health and the frame transforms).

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use leg_agent::kinematics::LegKinematics;
use leg_agent::{LegController, LegInputs};
use nalgebra::Vector3;
use physics_agent::Terrain;
use schemas::{LegId, RobotDescription};
use supervisor::observe::record::Recorder;
use supervisor::run::identity::RunIdentity;
use supervisor::run::in_process::InProcess;
use supervisor::run::setup::RunSetup;

fn setup() -> RunSetup {
    RunSetup::paper_experiment(RobotDescription::default_robot(), 1)
}

/// The physics of before 2026-12-21: 1 ms steps (five per control period), 4 PGS iterations.
fn setup_with_1_ms_steps() -> RunSetup {
    let mut setup = setup();
    setup.robot.physics.dt = 0.001;
    setup.robot.physics.pgs_iterations = 4;
    setup
}

fn walking() -> InProcess {
    walking_with(&setup())
}

fn walking_with(setup: &RunSetup) -> InProcess {
    let mut harness = InProcess::new(setup);
    // Into the walk, so that the benchmark sees swings and contacts, not a start from rest.
    for _ in 0..400 {
        harness.step().unwrap();
    }
    harness
}

fn step_cost(c: &mut Criterion) {
    let robot = RobotDescription::default_robot();
    let kinematics = LegKinematics::new(&robot, LegId::L1);
    let foot = Vector3::from(robot.nominal_foot(LegId::L1));
    c.bench_function("leg IK (nearest solution)", |b| b.iter(|| kinematics.inverse_nearest(&foot, &[0.0, -0.4, 1.8])));

    let mut harness = walking();
    let tick = harness.step().unwrap();
    let setup = setup();
    let controller = LegController::new(LegId::L2, &robot, setup.controller_config(), 1, &tick.sensors[LegId::L2.index()]);
    let inputs = LegInputs {
        tick: tick.tick + 1,
        sensors: &tick.sensors[LegId::L2.index()],
        body: tick.body_command.as_ref().expect("the body is alive"),
        observed: &tick.leg_states,
    };
    c.bench_function("leg controller step", |b| {
        b.iter_batched(|| controller.clone(), |mut controller| controller.step(&inputs), BatchSize::SmallInput)
    });

    let mut harness = walking();
    c.bench_function(&format!("physics step ({} ms)", robot.physics.dt * 1e3), |b| b.iter(|| harness.physics.world.step()));
    for (stepping, before) in [(self::setup(), ""), (setup_with_1_ms_steps(), ", as before")] {
        let physics = &stepping.robot.physics;
        let steps = physics.substeps();
        let name = format!("physics, one control period: {steps} steps of {} ms{before}", physics.dt * 1e3);
        let mut harness = walking_with(&stepping);
        c.bench_function(&name, |b| {
            b.iter(|| {
                for _ in 0..steps {
                    harness.physics.world.step();
                }
            })
        });
    }
    let mut harness = walking();
    let whole_tick = format!("harness tick ({} physics steps + 6 legs + body)", robot.physics.substeps());
    c.bench_function(&whole_tick, |b| b.iter(|| harness.step().unwrap()));

    let directory = tempfile::tempdir().unwrap();
    let identity = RunIdentity::in_process("free".into(), "nominal", 0, 0.1, &robot, &Terrain::flat());
    let mut recorder = Recorder::create(&directory.path().join("bench.mcap"), &robot, &Terrain::flat(), &identity).unwrap();
    c.bench_function("recorder: encode and write one tick", |b| b.iter(|| recorder.record(&tick).unwrap()));
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(50);
    targets = step_cost
}
criterion_main!(benches);

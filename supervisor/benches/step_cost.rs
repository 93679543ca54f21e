//! What the pieces of one control tick cost, on the default robot walking the free gait:
//! the analytic IK of one leg, one leg controller step, one physics step, the physics of one
//! control period (5 ms simulated) with today's step and with the 1 ms step used before
//! 2026-12-21, one whole tick of the in-process harness (physics, six legs, the body), the
//! recorder's encoding of one tick (every message, health and the frame transforms), and
//! the ground's tiles on rough ground (a period's share of sampling ahead; four at once).

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use leg_agent::kinematics::LegKinematics;
use leg_agent::{LegController, LegInputs};
use nalgebra::Vector3;
use physics_agent::terrain::{self, Grid};
use physics_agent::{Terrain, ground};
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
    c.bench_function("recorder: encode and write one tick", |b| b.iter(|| recorder.record(&tick)));

    // The ground ahead of a robot on rough ground: what one control period spends sampling
    // the next tiles, and what the four tiles around a body cost when it outran them.
    let rough: Terrain = "rough:0.02,0.3,1".parse().unwrap();
    let tile_points = (ground::TILE_CELLS + 1) as usize;
    c.bench_function("terrain: one period's sampling ahead (8 columns of a 2 m tile, rough)", |b| {
        b.iter_batched(
            || Grid::unsampled([0, 0], tile_points, terrain::PHYSICS_CELL),
            |mut grid| grid.sample_columns(&rough, 8),
            BatchSize::SmallInput,
        )
    });
    let setup = RunSetup { terrain: rough.clone(), ..self::setup() };
    let mut harness = InProcess::new(&setup);
    let mut far = 0.0;
    c.bench_function("terrain: four tiles at once (a body 10 m on: sampled, built, inserted)", |b| {
        b.iter(|| {
            far += 10.0;
            harness.physics.world.place_ground_around([far, 0.0]);
        })
    });
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(50);
    targets = step_cost
}
criterion_main!(benches);

//! What one physics step and one whole control tick cost (physics substeps, six leg
//! controllers, the body agent), on the default robot walking the free gait.

use body_agent::command::SpeedProfile;
use criterion::{Criterion, criterion_group, criterion_main};
use leg_agent::GaitMode;
use leg_agent::rules::RuleSwitches;
use schemas::RobotDescription;
use supervisor::faults::FaultSchedule;
use supervisor::harness::{InProcess, InitialPose, RunSetup};

fn walking() -> InProcess {
    let setup = RunSetup {
        robot: RobotDescription::default_robot(),
        mode: GaitMode::Free,
        profile: SpeedProfile::Constant(0.1),
        init: InitialPose::Random,
        seed: 1,
        switches: RuleSwitches::ALL_ON,
        faults: FaultSchedule::none(),
    };
    let mut harness = InProcess::new(&setup);
    // Into the walk, so that the benchmark sees swings and contacts, not a start from rest.
    for _ in 0..400 {
        harness.step().unwrap();
    }
    harness
}

fn step_cost(c: &mut Criterion) {
    let mut harness = walking();
    c.bench_function("physics step (1 ms)", |b| b.iter(|| harness.physics.world.step()));
    let mut harness = walking();
    c.bench_function("harness tick (5 ms: 5 physics steps + 6 legs + body)", |b| b.iter(|| harness.step().unwrap()));
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(50);
    targets = step_cost
}
criterion_main!(benches);

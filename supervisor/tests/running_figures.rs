//! The summary's figures are running figures: what the supervisor keeps per tick does not
//! grow with the run. On a short run they equal the batch computation over every tick that
//! they replace (written out here as it was).

mod support;

use schemas::RobotDescription;
use supervisor::analyse::metrics::{WARM_UP, forward_speed};
use supervisor::run::setup::RunSetup;
use supervisor::tick::TickMessages;
use support::walk_watching;

fn yaw(q: [f64; 4]) -> f64 {
    let [x, y, z, w] = q;
    (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
}

#[test]
fn running_figures_equal_the_batch_computation_over_every_tick() {
    let setup = RunSetup::paper_experiment(RobotDescription::default_robot(), 3);
    let period = setup.robot.physics.control_period;
    let mut ticks: Vec<TickMessages> = Vec::new();
    let metrics = walk_watching(&setup, 15.0, |tick| ticks.push(*tick));

    // (time, forward along the start heading, forward speed) of every tick.
    let start = ticks[0].body_state.position;
    let heading = yaw(ticks[0].body_state.orientation);
    let track: Vec<(f64, f64, f64)> = ticks
        .iter()
        .map(|t| {
            let p = t.body_state.position;
            let forward = (p[0] - start[0]) * heading.cos() + (p[1] - start[1]) * heading.sin();
            (t.tick as f64 * period, forward, forward_speed(&t.body_state))
        })
        .collect();
    assert_eq!(metrics.ticks(), track.len() as u64);
    assert_eq!(metrics.distance(), track.last().unwrap().1);

    let after: Vec<_> = track.iter().filter(|t| t.0 >= WARM_UP).collect();
    let (a, b) = (after[0], after[after.len() - 1]);
    assert_eq!(metrics.mean_speed(), Some((b.1 - a.1) / (b.0 - a.0)));

    let since = metrics.convergence_time().expect("the paper's experiment converges").max(WARM_UP);
    let speeds: Vec<f64> = track.iter().filter(|t| t.0 >= since).map(|t| t.2).collect();
    let mean = speeds.iter().sum::<f64>() / speeds.len() as f64;
    let variance = speeds.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (speeds.len() - 1) as f64;
    let batch_cv = variance.sqrt() / mean.abs();
    let running_cv = metrics.speed_cv().unwrap();
    assert!((running_cv / batch_cv - 1.0).abs() < 1e-9, "speed CV {running_cv} against {batch_cv}");

    let swinging: Vec<(f64, [bool; 6])> =
        ticks.iter().map(|t| (t.tick as f64 * period, t.leg_states.map(|s| s.is_some_and(|s| s.phase().is_swing())))).collect();
    let converged = metrics.convergence_time().unwrap();
    let window: Vec<_> = swinging.iter().filter(|(t, _)| *t >= converged).collect();
    let stance: usize = window.iter().map(|(_, s)| s.iter().filter(|&&x| !x).count()).sum();
    assert_eq!(metrics.duty_factor(), Some(stance as f64 / (6 * window.len()) as f64));
    let most_swinging = swinging.iter().map(|(_, s)| s.iter().filter(|&&x| x).count()).max().unwrap();
    assert_eq!(metrics.gait().max_swinging(), most_swinging);
    let adjacent = swinging
        .iter()
        .filter(|(_, s)| schemas::LegId::ALL.into_iter().any(|a| s[a.index()] && a.neighbours().into_iter().any(|b| s[b.index()])))
        .count();
    assert_eq!(metrics.gait().adjacent_overlap_ticks(), adjacent);
}

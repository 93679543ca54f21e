//! Walking on ground that is not flat, in physics (the in-process harness): rough ground,
//! slopes up and down, a step up and down. The legs know nothing of the terrain: they feel
//! contact, and the body agent holds the body over the plane of the stance feet.

mod support;

use body_agent::velocity::VelocityProfile;
use physics_agent::Terrain;
use schemas::{BodyState, RobotDescription};
use supervisor::analyse::metrics::Metrics;
use supervisor::run::setup::RunSetup;
use support::{default_setup, walk_watching};

const SECONDS: f64 = 20.0;
const SPEED: f64 = 0.1;

struct Walk {
    metrics: Metrics,
    last: BodyState,
    terrain: Terrain,
}

impl Walk {
    /// Height of the body origin above the ground below it at the end (m).
    fn final_height(&self) -> f64 {
        let [x, y, z] = self.last.position;
        z - self.terrain.height_at(x, y)
    }

    /// Pitch of the body at the end (deg, nose up positive).
    fn final_pitch_deg(&self) -> f64 {
        let [x, y, z, w] = self.last.orientation;
        -(2.0 * (w * y - z * x)).clamp(-1.0, 1.0).asin().to_degrees()
    }
}

fn walk(terrain: &str) -> Walk {
    let terrain: Terrain = terrain.parse().unwrap();
    let setup = RunSetup { profile: VelocityProfile::forward(SPEED), terrain: terrain.clone(), ..default_setup() };
    let mut last = BodyState::default();
    let metrics = walk_watching(&setup, SECONDS, |tick| last = tick.body_state);
    Walk { metrics, last, terrain }
}

/// Walked at least 90 % of the commanded distance (horizontally), the body never touched the
/// ground, never leaned more than 20 degrees, and ends at its standing height above the ground.
fn assert_walked(walk: &Walk, what: &str) {
    let commanded = SPEED * SECONDS;
    let standing = RobotDescription::default_robot().standing_body_height();
    assert!(walk.metrics.distance() >= 0.9 * commanded, "{what}: walked {:.3} of {commanded} m", walk.metrics.distance());
    assert!(!walk.metrics.body_ground_contact(), "{what}: the body touched the ground");
    assert!(walk.metrics.max_tilt_deg() < 20.0, "{what}: leaned {:.1} deg", walk.metrics.max_tilt_deg());
    assert!((walk.final_height() - standing).abs() < 0.02, "{what}: ends {:.3} m above the ground", walk.final_height());
}

#[test]
fn on_2_cm_rough_ground_the_body_never_touches_it_in_20_s() {
    for seed in [1, 2] {
        let walk = walk(&format!("rough:0.02,0.3,{seed}"));
        assert_walked(&walk, &format!("rough ground, seed {seed}"));
        assert!(walk.metrics.min_body_height() > 0.1, "seed {seed}: down to {:.3} m", walk.metrics.min_body_height());
    }
}

#[test]
fn a_10_degree_slope_is_walked_up_with_the_body_parallel_to_it() {
    let walk = walk("slope:10");
    assert_walked(&walk, "up 10 deg");
    assert!(walk.last.position[2] > 0.35, "climbed to {:.3} m", walk.last.position[2]);
    assert!((walk.final_pitch_deg() - 10.0).abs() < 2.0, "pitch {:.1} deg", walk.final_pitch_deg());
}

#[test]
fn a_10_degree_slope_is_walked_down() {
    let walk = walk("slope:-10");
    assert_walked(&walk, "down 10 deg");
    assert!((walk.final_pitch_deg() + 10.0).abs() < 2.0, "pitch {:.1} deg", walk.final_pitch_deg());
}

#[test]
fn a_3_cm_step_is_climbed_and_stepped_down() {
    for height in [0.03, -0.03] {
        let walk = walk(&format!("step:{height}@0.6"));
        assert_walked(&walk, &format!("step {height} m"));
        // The hind feet stand 0.29 m behind the body origin: all six are past the step.
        assert!(walk.last.position[0] > 0.6 + 0.35, "{height}: ended at x = {:.3} m", walk.last.position[0]);
    }
}

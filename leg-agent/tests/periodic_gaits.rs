//! The periodic gaits on ideal ground, at the paper's Table 2 setting (S = 0.1 m, t_swing = 1 s):
//! the same controller, trajectory and IK as the free gait, lift-off from the phase table.

mod support;

use leg_agent::gaits::PeriodicGait;
use leg_agent::{ControllerConfig, GaitMode};
use schemas::{LegId, RobotDescription};
use support::{IdealGround, walking};

const DT: f64 = 0.01;

#[test]
fn periodic_gaits_walk_at_the_table_2_velocities() {
    for (gait, table_velocity) in [(PeriodicGait::Tripod, 0.100), (PeriodicGait::Tetrapod, 0.050), (PeriodicGait::Pentapod, 0.020)] {
        let mut robot = RobotDescription::default_robot();
        robot.gait.stride = 0.1;
        let speed = gait.velocity(robot.gait.stride, robot.gait.t_swing);
        assert!((speed - table_velocity).abs() < 1e-12);
        let config = ControllerConfig::new(&robot, DT, GaitMode::Periodic(gait));
        let along = LegId::ALL.map(|leg| gait.initial_position(leg, robot.gait.stride));
        let body = walking(speed, &robot, DT, false);
        let mut h = IdealGround::new(robot, config, body, along);
        h.keep_history = true;
        h.settled_after = gait.cycle_time(1.0);
        let duration = 10.0 * gait.cycle_time(1.0);
        h.run(duration);

        let measured_speed = h.body[0] / duration;
        let beta = h.recorder.duty_factor(gait.cycle_time(1.0)).unwrap();
        // Stroke: foot x at touch-down minus at the next lift-off, body frame.
        let mut strokes = Vec::new();
        for leg in 0..6 {
            let mut touch_down_x = None;
            for w in h.feet_history.windows(2) {
                let (was, is) = (w[0].2[leg].is_swing(), w[1].2[leg].is_swing());
                if was && !is {
                    touch_down_x = Some(w[1].1[leg].x);
                }
                if let (false, true, Some(x)) = (was, is, touch_down_x) {
                    strokes.push(x - w[0].1[leg].x);
                    touch_down_x = None;
                }
            }
        }
        let worst_stroke = strokes.iter().map(|s| (s - 0.1).abs()).fold(0.0, f64::max);
        eprintln!(
            "{gait}: {measured_speed:.4} m/s (Table 2: {table_velocity}), duty factor {beta:.3}, stroke error {worst_stroke:.1e} m, \
             min stability margin {:.3} m ({:.3} m after the first cycle)",
            h.min_margin, h.min_settled_margin
        );
        assert!((measured_speed / table_velocity - 1.0).abs() < 0.01, "{gait}: {measured_speed}");
        assert!((beta - gait.duty_factor()).abs() < 0.01, "{gait}: duty factor {beta}");
        assert!(strokes.len() > 30 && worst_stroke < 2e-3, "{gait}: stroke off by {worst_stroke}");
        assert_eq!(h.recorder.adjacent_overlap_ticks(), 0, "{gait}");
        assert!(h.min_margin > 0.0, "{gait}: margin {}", h.min_margin);
        assert!(h.max_stance_slip < 1e-9 && h.ik_failures() == 0);
    }
}

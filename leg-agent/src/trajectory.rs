//! The buffered foot trajectory of the paper, in the body frame.
//!
//! In stance the foot moves at the stance velocity, minus the body velocity (so it stays put
//! on the ground). A swing takes the foot from PEP (where it lifted off) to AEP in
//! `duration` (t_swing) seconds:
//!
//! - horizontally, the foot's body-frame velocity is the stance velocity plus a
//!   ground-relative velocity `u(t)` that ramps up from zero over buffer B1, cruises, and
//!   ramps back to zero over buffer B2, each ramp a half-cosine so that the acceleration
//!   stays bounded. `u` integrates to exactly what carries the foot from PEP to AEP while the
//!   body moves on. So at lift-off and at touch-down the foot moves with the ground: the
//!   velocity relative to the ground is continuous (rule 4, velocity matching);
//! - vertically, the foot rises by `lift` on a raised cosine, the apex (exactly `lift` above
//!   the stance plane) at mid-swing, with zero vertical velocity at both ends.
//!
//! Our reading of the paper: B1 and B2 are the first and last parts of the swing
//! ("short buffer segments" after lift-off and before touch-down), not extra stance time.

use std::f64::consts::PI;

use nalgebra::Vector3;
use schemas::{BodyCommand, LegPhase};

/// The foot velocity in the body frame that keeps a foot at `foot` fixed on the ground while
/// the body moves as `command` says: `-(v + omega x p)`, horizontal.
pub fn stance_velocity(command: &BodyCommand, foot: &Vector3<f64>) -> Vector3<f64> {
    Vector3::from(command.stance_velocity_at([foot.x, foot.y, foot.z]))
}

/// The stance velocity at `foot` along the ground (its horizontal part).
pub fn ground_stance_velocity(command: &BodyCommand, foot: &Vector3<f64>) -> Vector3<f64> {
    let mut stance = stance_velocity(command, foot);
    stance.z = 0.0;
    stance
}

/// Advance a stance foot by `dt` (midpoint rule: exact for pure translation).
pub fn stance_step(command: &BodyCommand, foot: &Vector3<f64>, dt: f64) -> Vector3<f64> {
    let half = foot + stance_velocity(command, foot) * (dt / 2.0);
    foot + stance_velocity(command, &half) * dt
}

/// One planned swing from PEP to AEP.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwingTrajectory {
    pub start: Vector3<f64>,
    pub target: Vector3<f64>,
    /// Body-frame stance velocity at lift-off and at touch-down.
    pub start_velocity: Vector3<f64>,
    pub target_velocity: Vector3<f64>,
    /// Its duration and buffers.
    pub timing: SwingTiming,
    pub lift: f64,
    /// Peak ground-relative horizontal velocity, reached between the buffers.
    cruise_velocity: Vector3<f64>,
    /// The elevator reflex's extra height ([`Self::raise`]): (height, from time).
    raised: Option<(f64, f64)>,
}

/// When a swing's phases begin and end: its duration and its buffers, each at most half
/// the swing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SwingTiming {
    pub duration: f64,
    pub buffer_lift_off: f64,
    pub buffer_touch_down: f64,
}

impl SwingTiming {
    pub fn new(duration: f64, buffers: (f64, f64)) -> SwingTiming {
        SwingTiming {
            duration,
            buffer_lift_off: buffers.0.clamp(0.0, duration / 2.0),
            buffer_touch_down: buffers.1.clamp(0.0, duration / 2.0),
        }
    }

    /// Which phase of the swing `t` seconds after lift-off is in.
    pub fn phase_at(&self, t: f64) -> LegPhase {
        if t < self.buffer_lift_off {
            LegPhase::LiftOff
        } else if t < self.duration - self.buffer_touch_down {
            LegPhase::Swing
        } else {
            LegPhase::TouchDown
        }
    }

    /// Progress 0..1 through the phase that `t` is in.
    pub fn progress(&self, t: f64) -> f64 {
        let (begin, end) = self.span(self.phase_at(t));
        if end > begin { ((t - begin) / (end - begin)).clamp(0.0, 1.0) } else { 1.0 }
    }

    /// When `phase` begins and ends (s after lift-off); a phase that is no part of a swing
    /// is taken as the touch-down's.
    fn span(&self, phase: LegPhase) -> (f64, f64) {
        match phase {
            LegPhase::LiftOff => (0.0, self.buffer_lift_off),
            LegPhase::Swing => (self.buffer_lift_off, self.duration - self.buffer_touch_down),
            _ => (self.duration - self.buffer_touch_down, self.duration),
        }
    }

    /// How long a swing of this timing has left when it publishes `progress` through
    /// `phase` (the inverse of [`Self::progress`]); `None` when `phase` is
    /// not one of a swing's three (a search has no end in time).
    pub fn left(&self, phase: LegPhase, progress: f64) -> Option<f64> {
        let in_the_air = matches!(phase, LegPhase::LiftOff | LegPhase::Swing | LegPhase::TouchDown);
        in_the_air.then(|| {
            let (begin, end) = self.span(phase);
            self.duration - (begin + progress.clamp(0.0, 1.0) * (end - begin))
        })
    }
}

/// How long the elevator reflex takes to raise the foot (s).
const RAISE_TIME: f64 = 0.15;

impl SwingTrajectory {
    /// Plan a swing. Buffers are clamped so that together they fit into `duration`.
    pub fn new(
        start: Vector3<f64>,
        target: Vector3<f64>,
        start_velocity: Vector3<f64>,
        target_velocity: Vector3<f64>,
        duration: f64,
        buffers: (f64, f64),
        lift: f64,
    ) -> SwingTrajectory {
        let timing = SwingTiming::new(duration, buffers);
        let mut swing = SwingTrajectory {
            start,
            target,
            start_velocity,
            target_velocity,
            timing,
            lift,
            cruise_velocity: Vector3::zeros(),
            raised: None,
        };
        let mut horizontal_gap = target - start - swing.stance_displacement(duration);
        horizontal_gap.z = 0.0;
        let shape_area = duration - (timing.buffer_lift_off + timing.buffer_touch_down) / 2.0;
        swing.cruise_velocity = horizontal_gap / shape_area;
        swing
    }

    /// Foot position (body frame) `t` seconds after lift-off, `t` clamped to the swing.
    pub fn position(&self, t: f64) -> Vector3<f64> {
        let t = t.clamp(0.0, self.timing.duration);
        let x = t / self.timing.duration;
        let mut p = self.start + self.stance_displacement(t) + self.cruise_velocity * self.shape_integral(t);
        let blend = (1.0 - (PI * x).cos()) / 2.0;
        p.z = self.start.z + (self.target.z - self.start.z) * blend + self.lift * (1.0 - (2.0 * PI * x).cos()) / 2.0 + self.raise_at(t).0;
        p
    }

    /// From `t` on, carry the foot `height` higher (reached over `RAISE_TIME`, kept to the
    /// end of the swing, which then ends that much above its target): the elevator reflex.
    pub fn raise(&mut self, t: f64, height: f64) {
        self.raised = Some((height, t));
    }

    pub fn is_raised(&self) -> bool {
        self.raised.is_some()
    }

    /// Where the swing ends: its target, raised by the elevator reflex if it was.
    pub fn end(&self) -> Vector3<f64> {
        let mut end = self.target;
        end.z += self.raise_at(self.timing.duration).0;
        end
    }

    /// The swing's horizontal direction over the ground (unit; zero for a swing in place).
    pub fn ground_direction(&self) -> Vector3<f64> {
        let mut gap = self.target - self.start - self.stance_displacement(self.timing.duration);
        gap.z = 0.0;
        gap.try_normalize(1e-12).unwrap_or_else(Vector3::zeros)
    }

    /// The extra height at `t` and its rate: a half-cosine from 0 to the height.
    fn raise_at(&self, t: f64) -> (f64, f64) {
        match self.raised {
            Some((height, from)) if t > from => {
                let s = ((t - from) / RAISE_TIME).min(1.0);
                let rate = if s < 1.0 { height * PI / (2.0 * RAISE_TIME) * (PI * s).sin() } else { 0.0 };
                (height * (1.0 - (PI * s).cos()) / 2.0, rate)
            }
            _ => (0.0, 0.0),
        }
    }

    /// Foot velocity (body frame) `t` seconds after lift-off.
    pub fn velocity(&self, t: f64) -> Vector3<f64> {
        let t = t.clamp(0.0, self.timing.duration);
        let x = t / self.timing.duration;
        let mut v = self.stance_velocity_at(t) + self.cruise_velocity * self.shape(t);
        v.z = (self.target.z - self.start.z) * PI / (2.0 * self.timing.duration) * (PI * x).sin()
            + self.lift * PI / self.timing.duration * (2.0 * PI * x).sin()
            + self.raise_at(t).1;
        v
    }

    /// Which phase of the swing `t` seconds after lift-off is in.
    pub fn phase_at(&self, t: f64) -> LegPhase {
        self.timing.phase_at(t)
    }

    /// Progress 0..1 through the phase that `t` is in.
    pub fn phase_progress(&self, t: f64) -> f64 {
        self.timing.progress(t)
    }

    /// How long the swing lasts (s).
    pub fn duration(&self) -> f64 {
        self.timing.duration
    }

    /// The stance velocity, blended linearly from lift-off to touch-down.
    fn stance_velocity_at(&self, t: f64) -> Vector3<f64> {
        self.start_velocity + (self.target_velocity - self.start_velocity) * (t / self.timing.duration)
    }

    /// Integral of [`Self::stance_velocity_at`] from 0 to `t`.
    fn stance_displacement(&self, t: f64) -> Vector3<f64> {
        self.start_velocity * t + (self.target_velocity - self.start_velocity) * (t * t / (2.0 * self.timing.duration))
    }

    /// Shape of the ground-relative velocity: 0 -> 1 over B1, 1, 1 -> 0 over B2.
    fn shape(&self, t: f64) -> f64 {
        let (b1, b2, end) = (self.timing.buffer_lift_off, self.timing.buffer_touch_down, self.timing.duration);
        if t < b1 {
            (1.0 - (PI * t / b1).cos()) / 2.0
        } else if t <= end - b2 {
            1.0
        } else {
            (1.0 + (PI * (t - (end - b2)) / b2).cos()) / 2.0
        }
    }

    /// Integral of [`Self::shape`] from 0 to `t`.
    fn shape_integral(&self, t: f64) -> f64 {
        let (b1, b2, end) = (self.timing.buffer_lift_off, self.timing.buffer_touch_down, self.timing.duration);
        let ramp_up = |t: f64| t / 2.0 - b1 / (2.0 * PI) * (PI * t / b1).sin();
        if t < b1 {
            ramp_up(t)
        } else if t <= end - b2 {
            b1 / 2.0 + (t - b1)
        } else {
            let s = t - (end - b2);
            b1 / 2.0 + (end - b2 - b1) + s / 2.0 + b2 / (2.0 * PI) * (PI * s / b2).sin()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f64 = 0.001;

    fn walking(v: f64) -> BodyCommand {
        BodyCommand { forward_velocity: v, height: 0.14, governor_scale: 1.0, ..BodyCommand::default() }
    }

    fn swing(command: &BodyCommand, buffers: (f64, f64)) -> SwingTrajectory {
        let start = Vector3::new(-0.1, 0.32, -0.14);
        let target = Vector3::new(0.1, 0.32, -0.14);
        SwingTrajectory::new(start, target, stance_velocity(command, &start), stance_velocity(command, &target), 1.0, buffers, 0.05)
    }

    #[test]
    fn hits_pep_and_aep_at_the_phase_boundaries_with_apex_h() {
        let command = walking(0.1);
        let s = swing(&command, (0.2, 0.2));
        assert!((s.position(0.0) - s.start).norm() < 1e-12);
        assert!((s.position(1.0) - s.target).norm() < 1e-12);
        let apex = (0..=1000).map(|i| s.position(i as f64 * DT).z).fold(f64::MIN, f64::max);
        assert!((apex - (s.start.z + 0.05)).abs() < 1e-12, "apex {apex}");
        assert!((s.position(0.5).z - (s.start.z + 0.05)).abs() < 1e-12);
        assert_eq!(s.phase_at(0.1), LegPhase::LiftOff);
        assert_eq!(s.phase_at(0.5), LegPhase::Swing);
        assert_eq!(s.phase_at(0.9), LegPhase::TouchDown);
    }

    #[test]
    fn a_swings_time_left_is_read_back_from_the_phase_and_progress_it_publishes() {
        let s = swing(&walking(0.1), (0.2, 0.2));
        let timing = SwingTiming::new(1.0, (0.2, 0.2));
        for t in [0.0, 0.1, 0.3, 0.5, 0.85, 0.99] {
            let left = timing.left(s.phase_at(t), s.phase_progress(t)).unwrap();
            assert!((left - (1.0 - t)).abs() < 1e-12, "at {t}: {left}");
        }
        assert_eq!(timing.left(LegPhase::Search, 0.0), None);
        assert_eq!(timing.left(LegPhase::Stance, 0.5), None);
    }

    /// Ground-relative foot velocity = body-frame velocity minus the stance velocity at the
    /// foot: zero at lift-off and touch-down, continuous throughout.
    #[test]
    fn ground_relative_velocity_is_continuous_and_zero_at_the_ends() {
        for command in [walking(0.1), BodyCommand { yaw_rate: 0.2, ..walking(0.05) }] {
            let s = swing(&command, (0.2, 0.2));
            let ground_relative = |t: f64| s.velocity(t) - stance_velocity(&command, &s.position(t));
            assert!(ground_relative(0.0).norm() < 1e-12);
            // Touch-down: horizontal velocity matched exactly, vertical velocity zero.
            assert!(ground_relative(1.0).norm() < 1e-12, "{}", ground_relative(1.0));
            // No step anywhere: the change over 1 ms stays below what an acceleration of
            // 5 m/s^2 gives (the ramps peak near 3 m/s^2 for this swing).
            let mut previous = ground_relative(0.0);
            for i in 1..=1000 {
                let now = ground_relative(i as f64 * DT);
                assert!((now - previous).norm() < 5.0 * DT, "velocity step at t = {}", i as f64 * DT);
                previous = now;
            }
        }
    }

    #[test]
    fn velocity_is_the_derivative_of_position() {
        let s = swing(&walking(0.1), (0.2, 0.3));
        for i in 1..1000 {
            let t = i as f64 * DT;
            let numeric = (s.position(t + 1e-6) - s.position(t - 1e-6)) / 2e-6;
            assert!((numeric - s.velocity(t)).norm() < 1e-6, "t = {t}");
        }
    }

    #[test]
    fn without_buffers_the_velocity_steps_at_the_boundaries() {
        let command = walking(0.1);
        let s = swing(&command, (0.0, 0.0));
        let ground_relative = |t: f64| s.velocity(t) - stance_velocity(&command, &s.position(t));
        // Stride 0.2 m plus 0.1 m of body advance, in 1 s: 0.3 m/s jump at each end.
        assert!((ground_relative(0.0).x - 0.3).abs() < 1e-9);
        assert!((ground_relative(1.0).x - 0.3).abs() < 1e-9);
        assert!((s.position(1.0) - s.target).norm() < 1e-12);
    }

    #[test]
    fn stance_keeps_the_foot_fixed_on_the_ground() {
        // Integrate the body's motion and the stance foot together; the foot's world position
        // must not move.
        let command = BodyCommand { yaw_rate: 0.3, lateral_velocity: 0.02, ..walking(0.1) };
        let mut foot = Vector3::new(0.2, 0.3, -0.14);
        let (mut x, mut y, mut yaw) = (0.0f64, 0.0f64, 0.0f64);
        let world = |x: f64, y: f64, yaw: f64, p: &Vector3<f64>| {
            Vector3::new(x + yaw.cos() * p.x - yaw.sin() * p.y, y + yaw.sin() * p.x + yaw.cos() * p.y, p.z)
        };
        let start = world(x, y, yaw, &foot);
        for _ in 0..2000 {
            // Body moves with the commanded twist (midpoint in yaw).
            let mid = yaw + command.yaw_rate * DT / 2.0;
            x += (mid.cos() * command.forward_velocity - mid.sin() * command.lateral_velocity) * DT;
            y += (mid.sin() * command.forward_velocity + mid.cos() * command.lateral_velocity) * DT;
            yaw += command.yaw_rate * DT;
            foot = stance_step(&command, &foot, DT);
        }
        let drift = (world(x, y, yaw, &foot) - start).norm();
        assert!(drift < 1e-6, "stance foot slid {drift} m");
    }
}

//! A digest of every message of a run (FNV-1a over each field's bits, publish timestamps
//! left out): two runs with the same digest exchanged the same messages, bit for bit. This
//! is how the multi-process run is checked against the in-process one.

use schemas::{BodyCommand, BodyState, LegCommand, LegSensors, LegState, Stamp};

use crate::tick::TickMessages;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Digest(u64);

impl Default for Digest {
    fn default() -> Self {
        Digest(0xcbf2_9ce4_8422_2325)
    }
}

impl Digest {
    fn bytes(&mut self, bytes: &[u8]) {
        for byte in bytes {
            self.0 ^= u64::from(*byte);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }

    fn u64(&mut self, value: u64) {
        self.bytes(&value.to_le_bytes());
    }

    fn floats(&mut self, values: &[f64]) {
        for value in values {
            self.u64(value.to_bits());
        }
    }

    fn stamp(&mut self, stamp: &Stamp) {
        self.u64(stamp.tick);
    }

    fn sensors(&mut self, m: &LegSensors) {
        self.stamp(&m.stamp);
        self.floats(&m.joint_angle);
        self.floats(&m.joint_velocity);
        self.floats(&m.joint_torque);
        self.floats(&m.foot_force);
        self.bytes(&[u8::from(m.contact), m.leg]);
    }

    fn state(&mut self, m: &LegState) {
        self.stamp(&m.stamp);
        self.floats(&[m.progress]);
        self.floats(&m.pep);
        self.floats(&m.aep);
        self.floats(&m.foot);
        self.u64(u64::from(m.incarnation));
        self.bytes(&[m.phase, u8::from(m.contact), u8::from(m.swing_request), m.leg, u8::from(m.held_by_swing)]);
    }

    fn command(&mut self, m: &LegCommand) {
        self.stamp(&m.stamp);
        self.floats(&m.joint_target);
        self.floats(&m.joint_velocity);
        self.u64(u64::from(m.incarnation));
        self.bytes(&[m.leg]);
    }

    fn body_command(&mut self, m: &BodyCommand) {
        self.stamp(&m.stamp);
        self.floats(&[m.forward_velocity, m.lateral_velocity, m.yaw_rate, m.height]);
    }

    fn body_state(&mut self, m: &BodyState) {
        self.stamp(&m.stamp);
        self.floats(&m.position);
        self.floats(&m.orientation);
        self.floats(&m.linear_velocity);
        self.floats(&m.angular_velocity);
        self.floats(&m.imu_acceleration);
        self.floats(&m.imu_angular_rate);
        self.bytes(&[u8::from(m.body_ground_contact)]);
    }

    /// Whether a message of an agent that may be down is there.
    fn present<T>(&mut self, message: &Option<T>) -> bool {
        self.bytes(&[u8::from(message.is_some())]);
        message.is_some()
    }

    /// Fold in all messages of one tick (and which agents sent none: they were down).
    pub fn add(&mut self, tick: &TickMessages) {
        self.u64(tick.tick);
        tick.sensors.iter().for_each(|m| self.sensors(m));
        self.body_state(&tick.body_state);
        if let (true, Some(m)) = (self.present(&tick.body_command), &tick.body_command) {
            self.body_command(m);
        }
        for m in &tick.leg_states {
            if let (true, Some(m)) = (self.present(m), m) {
                self.state(m);
            }
        }
        for m in &tick.leg_commands {
            if let (true, Some(m)) = (self.present(m), m) {
                self.command(m);
            }
        }
    }

    pub fn hex(&self) -> String {
        format!("{:016x}", self.0)
    }
}

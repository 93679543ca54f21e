//! A digest of every message of a run (FNV-1a over every field's bits, publish timestamps
//! left out): two runs with the same digest exchanged the same messages, bit for bit. This
//! is how the multi-process run is checked against the in-process one. Every field of every
//! message type a run exchanges counts (a test changes each in turn), the supervisor's
//! health included.

use schemas::{BodyCommand, BodyState, Health, LegCommand, LegSensors, LegState, Stamp};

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
        // Only where a leg is lost: the digests of every run without a loss stay as they were.
        if m.lost_legs != 0 {
            self.bytes(&[m.lost_legs]);
        }
    }

    fn state(&mut self, m: &LegState) {
        self.stamp(&m.stamp);
        self.floats(&[m.progress]);
        self.floats(&m.pep);
        self.floats(&m.aep);
        self.floats(&m.foot);
        self.u64(u64::from(m.incarnation));
        self.bytes(&[
            m.phase,
            u8::from(m.contact),
            u8::from(m.swing_request),
            m.leg,
            u8::from(m.held_by_swing),
            u8::from(m.waiting_for_support),
        ]);
        self.u64(u64::from(m.disturbance));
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
        self.floats(&[
            m.forward_velocity,
            m.lateral_velocity,
            m.yaw_rate,
            m.height,
            m.vertical_velocity,
            m.roll_rate,
            m.pitch_rate,
            m.governor_scale,
        ]);
    }

    fn health(&mut self, m: &Health) {
        self.stamp(&m.stamp);
        for leg in 0..6 {
            self.u64(u64::from(m.incarnation[leg]));
            self.u64(u64::from(m.restarts[leg]));
            self.bytes(&[u8::from(m.alive[leg]), m.status[leg]]);
        }
        self.u64(u64::from(m.body_incarnation));
        self.u64(u64::from(m.body_restarts));
        self.bytes(&[m.body_status]);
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
        if let (true, Some(m)) = (self.present(&tick.health), &tick.health) {
            self.health(m);
        }
    }

    pub fn hex(&self) -> String {
        format!("{:016x}", self.0)
    }
}

#[cfg(test)]
mod tests {
    use foxglove::prost_types::FileDescriptorSet;
    use prost::Message;
    use runtime::wire::WireMessage;

    use super::*;

    /// One change to one field of one message of a tick.
    type Change = fn(&mut TickMessages);

    fn full_tick() -> TickMessages {
        crate::tick::every_message_of(7)
    }

    fn digest_of(tick: &TickMessages) -> Digest {
        let mut digest = Digest::default();
        digest.add(tick);
        digest
    }

    /// The fields of a message type, by its protobuf schema (what the recording holds).
    fn field_count<T: WireMessage>() -> usize {
        let set = FileDescriptorSet::decode(T::schema().data.as_ref()).unwrap();
        let name = T::schema().name.rsplit('.').next().unwrap().to_string();
        let message = set.file.iter().flat_map(|f| &f.message_type).find(|m| m.name.as_deref() == Some(&name)).unwrap();
        message.field.len()
    }

    /// One change per field of each message type (the stamp: its tick; its publish time is
    /// left out on purpose).
    fn changes() -> Vec<(&'static str, usize, Vec<Change>)> {
        fn sensors(t: &mut TickMessages) -> &mut LegSensors {
            &mut t.sensors[2]
        }
        fn state(t: &mut TickMessages) -> &mut LegState {
            t.leg_states[3].as_mut().unwrap()
        }
        fn command(t: &mut TickMessages) -> &mut LegCommand {
            t.leg_commands[4].as_mut().unwrap()
        }
        fn body(t: &mut TickMessages) -> &mut BodyCommand {
            t.body_command.as_mut().unwrap()
        }
        fn health(t: &mut TickMessages) -> &mut Health {
            t.health.as_mut().unwrap()
        }
        vec![
            (
                "LegSensors",
                field_count::<LegSensors>(),
                vec![
                    |t| sensors(t).stamp.tick = 1,
                    |t| sensors(t).joint_angle[1] = 0.1,
                    |t| sensors(t).joint_velocity[2] = 0.1,
                    |t| sensors(t).joint_torque[0] = 0.1,
                    |t| sensors(t).foot_force[2] = 0.1,
                    |t| sensors(t).contact = true,
                    |t| sensors(t).leg = 5,
                    |t| sensors(t).lost_legs = 2,
                ],
            ),
            (
                "LegState",
                field_count::<LegState>(),
                vec![
                    |t| state(t).stamp.tick = 1,
                    |t| state(t).progress = 0.5,
                    |t| state(t).pep[0] = 0.1,
                    |t| state(t).aep[1] = 0.1,
                    |t| state(t).foot[2] = 0.1,
                    |t| state(t).incarnation = 2,
                    |t| state(t).phase = 2,
                    |t| state(t).contact = true,
                    |t| state(t).swing_request = true,
                    |t| state(t).leg = 5,
                    |t| state(t).held_by_swing = true,
                    |t| state(t).waiting_for_support = true,
                    |t| state(t).disturbance = 3,
                ],
            ),
            (
                "LegCommand",
                field_count::<LegCommand>(),
                vec![
                    |t| command(t).stamp.tick = 1,
                    |t| command(t).joint_target[0] = 0.1,
                    |t| command(t).joint_velocity[1] = 0.1,
                    |t| command(t).incarnation = 2,
                    |t| command(t).leg = 5,
                ],
            ),
            (
                "BodyCommand",
                field_count::<BodyCommand>(),
                vec![
                    |t| body(t).stamp.tick = 1,
                    |t| body(t).forward_velocity = 0.1,
                    |t| body(t).lateral_velocity = 0.1,
                    |t| body(t).yaw_rate = 0.1,
                    |t| body(t).height = 0.1,
                    |t| body(t).vertical_velocity = 0.1,
                    |t| body(t).roll_rate = 0.1,
                    |t| body(t).pitch_rate = 0.1,
                    |t| body(t).governor_scale = 0.1,
                ],
            ),
            (
                "BodyState",
                field_count::<BodyState>(),
                vec![
                    |t| t.body_state.stamp.tick = 1,
                    |t| t.body_state.position[0] = 0.1,
                    |t| t.body_state.orientation[3] = 0.1,
                    |t| t.body_state.linear_velocity[1] = 0.1,
                    |t| t.body_state.angular_velocity[2] = 0.1,
                    |t| t.body_state.imu_acceleration[0] = 0.1,
                    |t| t.body_state.imu_angular_rate[1] = 0.1,
                    |t| t.body_state.body_ground_contact = true,
                ],
            ),
            (
                "Health",
                field_count::<Health>(),
                vec![
                    |t| health(t).stamp.tick = 1,
                    |t| health(t).incarnation[1] = 2,
                    |t| health(t).alive[2] = true,
                    |t| health(t).status[3] = 2,
                    |t| health(t).restarts[4] = 1,
                    |t| health(t).body_status = 2,
                    |t| health(t).body_incarnation = 2,
                    |t| health(t).body_restarts = 1,
                ],
            ),
        ]
    }

    #[test]
    fn changing_any_single_field_of_any_message_changes_the_digest() {
        let reference = digest_of(&full_tick());
        for (message, fields, changes) in changes() {
            assert_eq!(changes.len(), fields, "{message}: one change per field of its schema");
            for (i, change) in changes.into_iter().enumerate() {
                let mut tick = full_tick();
                change(&mut tick);
                assert_ne!(digest_of(&tick), reference, "{message}: changing field {i} left the digest as it was");
            }
        }
    }

    #[test]
    fn a_missing_message_and_a_publish_time_are_told_apart_from_the_rest() {
        let reference = digest_of(&full_tick());
        let mut late = full_tick();
        late.sensors[0].stamp.publish_ns = 123;
        assert_eq!(digest_of(&late), reference, "publish times are wall clock: left out");
        for missing in [
            (|t: &mut TickMessages| t.body_command = None) as Change,
            |t| t.leg_states[1] = None,
            |t| t.leg_commands[1] = None,
            |t| t.health = None,
        ] {
            let mut tick = full_tick();
            missing(&mut tick);
            assert_ne!(digest_of(&tick), reference);
        }
    }
}

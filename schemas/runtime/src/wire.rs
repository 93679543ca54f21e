//! Our messages outside shared memory: in recordings and on the live Foxglove view.
//!
//! They are protobuf, encoded by `foxglove::Encode` (derived: every field is written, in
//! declaration order from field number 1, arrays as one record per element). This module
//! adds the two things the derive does not give:
//!
//! - **schema names in our package**: the derive names each type's package after the type
//!   (`legstate.LegState`); [`schema`] renames them to `hexapod` (`hexapod.LegState`) in the
//!   descriptor set itself, so a reader sees one package. The wire bytes do not change.
//! - **decoding** ([`WireMessage::decode`]), by field number, for `hexapod report` to read a
//!   recording back into the same types the run produced. Unknown fields are skipped, so
//!   recordings with fields appended later still read. Every type has a round-trip test.

use std::borrow::Cow;

use foxglove::Schema;
use foxglove::prost_types::FileDescriptorSet;
use prost::Message;

use schemas::{BodyCommand, BodyState, Health, LegCommand, LegSensors, LegState, Stamp};

/// The protobuf package of our message types.
pub const PACKAGE: &str = "hexapod";

/// A recorded message type of ours: protobuf on the wire, schema in package `hexapod`.
pub trait WireMessage: foxglove::Encode + Sized {
    fn decode(bytes: &[u8]) -> Result<Self, DecodeError>;

    fn schema() -> Schema {
        schema::<Self>()
    }
}

/// Any message (ours or foxglove's) as protobuf bytes.
pub fn encode<T: foxglove::Encode>(message: &T) -> Vec<u8> {
    let mut data = Vec::with_capacity(message.encoded_len().unwrap_or(256));
    message.encode(&mut data).unwrap_or_else(|_| unreachable!("a Vec grows as needed"));
    data
}

#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    #[error("truncated message")]
    Truncated,
    #[error("unsupported wire type {0}")]
    WireType(u64),
    #[error("field {field}: expected {expected}")]
    Field { field: u32, expected: &'static str },
}

/// The derive's schema of `T` with every package of ours renamed to [`PACKAGE`] (the
/// well-known `google.protobuf` and `foxglove` packages stay).
pub fn schema<T: foxglove::Encode>() -> Schema {
    let original = T::get_schema().expect("derived message types have a schema");
    let mut set = FileDescriptorSet::decode(original.data.as_ref()).expect("the derive writes a valid descriptor set");
    // The derive nests a message's dependencies (our `Stamp`) inside it, so renaming the
    // file's package renames every type in it; foxglove's and google's files keep theirs.
    for file in &mut set.file {
        if file.package.as_deref().is_some_and(|p| !(p.starts_with("google.") || p.starts_with("foxglove"))) {
            file.package = Some(PACKAGE.to_string());
        }
    }
    let message = original.name.rsplit('.').next().unwrap_or(&original.name);
    Schema::new(format!("{PACKAGE}.{message}"), original.encoding, Cow::Owned(set.encode_to_vec()))
}

/// One field's raw values as read from the wire.
#[derive(Debug, Clone, Copy)]
enum Raw<'a> {
    Varint(u64),
    Fixed64(u64),
    /// Not used by our types; read past.
    Fixed32,
    Bytes(&'a [u8]),
}

/// A message's fields by number, in wire order (repeated fields keep every value).
struct Fields<'a> {
    values: Vec<(u32, Raw<'a>)>,
}

impl<'a> Fields<'a> {
    fn parse(mut bytes: &'a [u8]) -> Result<Fields<'a>, DecodeError> {
        let mut values = Vec::new();
        while !bytes.is_empty() {
            let key = varint(&mut bytes)?;
            let field = (key >> 3) as u32;
            let raw = match key & 7 {
                0 => Raw::Varint(varint(&mut bytes)?),
                1 => Raw::Fixed64(u64::from_le_bytes(take(&mut bytes, 8)?.try_into().expect("8 bytes"))),
                2 => {
                    let length = varint(&mut bytes)? as usize;
                    Raw::Bytes(take(&mut bytes, length)?)
                }
                5 => {
                    take(&mut bytes, 4)?;
                    Raw::Fixed32
                }
                other => return Err(DecodeError::WireType(other)),
            };
            values.push((field, raw));
        }
        Ok(Fields { values })
    }

    fn all(&self, field: u32) -> impl Iterator<Item = Raw<'a>> + '_ {
        self.values.iter().filter(move |(n, _)| *n == field).map(|(_, raw)| *raw)
    }

    /// A scalar field: its last value (protobuf's rule), or the default when absent.
    fn last(&self, field: u32) -> Option<Raw<'a>> {
        self.all(field).last()
    }

    fn f64(&self, field: u32) -> Result<f64, DecodeError> {
        match self.last(field) {
            None => Ok(0.0),
            Some(Raw::Fixed64(bits)) => Ok(f64::from_bits(bits)),
            Some(_) => Err(DecodeError::Field { field, expected: "double" }),
        }
    }

    fn varint(&self, field: u32) -> Result<u64, DecodeError> {
        match self.last(field) {
            None => Ok(0),
            Some(Raw::Varint(value)) => Ok(value),
            Some(_) => Err(DecodeError::Field { field, expected: "varint" }),
        }
    }

    fn u32(&self, field: u32) -> Result<u32, DecodeError> {
        u32::try_from(self.varint(field)?).map_err(|_| DecodeError::Field { field, expected: "uint32" })
    }

    fn u8(&self, field: u32) -> Result<u8, DecodeError> {
        u8::try_from(self.varint(field)?).map_err(|_| DecodeError::Field { field, expected: "uint32 below 256" })
    }

    fn bool(&self, field: u32) -> Result<bool, DecodeError> {
        Ok(self.varint(field)? != 0)
    }

    fn message<T: WireMessage + Default>(&self, field: u32) -> Result<T, DecodeError> {
        match self.last(field) {
            None => Ok(T::default()),
            Some(Raw::Bytes(bytes)) => T::decode(bytes),
            Some(_) => Err(DecodeError::Field { field, expected: "message" }),
        }
    }

    /// A fixed-size array: one record per element (as the derive writes it).
    fn array<T: Copy + Default, const N: usize>(&self, field: u32, element: impl Fn(Raw<'a>) -> Option<T>) -> Result<[T; N], DecodeError> {
        let mut out = [T::default(); N];
        for (count, raw) in self.all(field).enumerate() {
            let slot = out.get_mut(count).ok_or(DecodeError::Field { field, expected: "at most N elements" })?;
            *slot = element(raw).ok_or(DecodeError::Field { field, expected: "array element" })?;
        }
        Ok(out)
    }

    fn f64s<const N: usize>(&self, field: u32) -> Result<[f64; N], DecodeError> {
        self.array(field, |raw| match raw {
            Raw::Fixed64(bits) => Some(f64::from_bits(bits)),
            _ => None,
        })
    }

    fn varints<const N: usize>(&self, field: u32) -> Result<[u64; N], DecodeError> {
        self.array(field, |raw| match raw {
            Raw::Varint(value) => Some(value),
            _ => None,
        })
    }
}

fn take<'a>(bytes: &mut &'a [u8], length: usize) -> Result<&'a [u8], DecodeError> {
    if bytes.len() < length {
        return Err(DecodeError::Truncated);
    }
    let (head, tail) = bytes.split_at(length);
    *bytes = tail;
    Ok(head)
}

fn varint(bytes: &mut &[u8]) -> Result<u64, DecodeError> {
    let mut value = 0u64;
    for shift in (0..64).step_by(7) {
        let (&byte, rest) = bytes.split_first().ok_or(DecodeError::Truncated)?;
        *bytes = rest;
        value |= u64::from(byte & 0x7f) << shift;
        if byte & 0x80 == 0 {
            return Ok(value);
        }
    }
    Err(DecodeError::Truncated)
}

fn narrow<T: TryFrom<u64> + Default + Copy, const N: usize>(values: [u64; N], field: u32) -> Result<[T; N], DecodeError> {
    let mut out = [T::default(); N];
    for (slot, value) in out.iter_mut().zip(values) {
        *slot = T::try_from(value).map_err(|_| DecodeError::Field { field, expected: "a smaller integer" })?;
    }
    Ok(out)
}

impl WireMessage for Stamp {
    fn decode(bytes: &[u8]) -> Result<Self, DecodeError> {
        let f = Fields::parse(bytes)?;
        Ok(Stamp { tick: f.varint(1)?, publish_ns: f.varint(2)? })
    }
}

impl WireMessage for LegSensors {
    fn decode(bytes: &[u8]) -> Result<Self, DecodeError> {
        let f = Fields::parse(bytes)?;
        Ok(LegSensors {
            stamp: f.message(1)?,
            joint_angle: f.f64s(2)?,
            joint_velocity: f.f64s(3)?,
            joint_torque: f.f64s(4)?,
            foot_force: f.f64s(5)?,
            contact: f.bool(6)?,
            leg: f.u8(7)?,
            lost_legs: f.u8(8)?,
        })
    }
}

impl WireMessage for LegCommand {
    fn decode(bytes: &[u8]) -> Result<Self, DecodeError> {
        let f = Fields::parse(bytes)?;
        Ok(LegCommand { stamp: f.message(1)?, joint_target: f.f64s(2)?, joint_velocity: f.f64s(3)?, incarnation: f.u32(4)?, leg: f.u8(5)? })
    }
}

impl WireMessage for LegState {
    fn decode(bytes: &[u8]) -> Result<Self, DecodeError> {
        let f = Fields::parse(bytes)?;
        Ok(LegState {
            stamp: f.message(1)?,
            progress: f.f64(2)?,
            pep: f.f64s(3)?,
            aep: f.f64s(4)?,
            foot: f.f64s(5)?,
            incarnation: f.u32(6)?,
            phase: f.u8(7)?,
            contact: f.bool(8)?,
            swing_request: f.bool(9)?,
            leg: f.u8(10)?,
            held_by_swing: f.bool(11)?,
            waiting_for_support: f.bool(12)?,
            disturbance: f.u32(13)?,
        })
    }
}

impl WireMessage for BodyCommand {
    fn decode(bytes: &[u8]) -> Result<Self, DecodeError> {
        let f = Fields::parse(bytes)?;
        Ok(BodyCommand {
            stamp: f.message(1)?,
            forward_velocity: f.f64(2)?,
            lateral_velocity: f.f64(3)?,
            yaw_rate: f.f64(4)?,
            height: f.f64(5)?,
            vertical_velocity: f.f64(6)?,
            roll_rate: f.f64(7)?,
            pitch_rate: f.f64(8)?,
            governor_scale: f.f64(9)?,
        })
    }
}

impl WireMessage for BodyState {
    fn decode(bytes: &[u8]) -> Result<Self, DecodeError> {
        let f = Fields::parse(bytes)?;
        Ok(BodyState {
            stamp: f.message(1)?,
            position: f.f64s(2)?,
            orientation: f.f64s(3)?,
            linear_velocity: f.f64s(4)?,
            angular_velocity: f.f64s(5)?,
            imu_acceleration: f.f64s(6)?,
            imu_angular_rate: f.f64s(7)?,
            body_ground_contact: f.bool(8)?,
        })
    }
}

impl WireMessage for Health {
    fn decode(bytes: &[u8]) -> Result<Self, DecodeError> {
        let f = Fields::parse(bytes)?;
        Ok(Health {
            stamp: f.message(1)?,
            incarnation: narrow(f.varints(2)?, 2)?,
            alive: f.varints::<6>(3)?.map(|v| v != 0),
            status: narrow(f.varints(4)?, 4)?,
            restarts: narrow(f.varints(5)?, 5)?,
            body_status: f.u8(6)?,
            body_incarnation: f.u32(7)?,
            body_restarts: f.u32(8)?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn round_trip<T: WireMessage + PartialEq + std::fmt::Debug>(message: T) {
        assert_eq!(T::decode(&encode(&message)).unwrap(), message);
    }

    fn stamp() -> Stamp {
        Stamp { tick: 123_456, publish_ns: u64::MAX - 7 }
    }

    #[test]
    fn every_message_reads_back_as_it_was_written() {
        round_trip(stamp());
        round_trip(LegSensors {
            stamp: stamp(),
            joint_angle: [0.1, -0.0, 1e-300],
            joint_velocity: [f64::MAX, -2.5, 0.0],
            joint_torque: [3.0, 4.0, -5.0],
            foot_force: [0.5, -0.25, 80.0],
            contact: true,
            leg: 5,
            lost_legs: 0b10,
        });
        round_trip(LegCommand { stamp: stamp(), joint_target: [1.0, 2.0, 3.0], joint_velocity: [-1.0, 0.0, 1.0], incarnation: 7, leg: 2 });
        round_trip(LegState {
            stamp: stamp(),
            progress: 0.75,
            pep: [0.1, 0.2, -0.14],
            aep: [0.3, 0.2, -0.14],
            foot: [0.2, 0.21, -0.13],
            incarnation: 3,
            phase: 4,
            contact: false,
            swing_request: true,
            leg: 4,
            held_by_swing: true,
            waiting_for_support: true,
            disturbance: 7,
        });
        round_trip(BodyCommand {
            stamp: stamp(),
            forward_velocity: 0.1,
            lateral_velocity: -0.02,
            yaw_rate: 0.3,
            height: 0.14,
            vertical_velocity: -0.01,
            roll_rate: 0.02,
            pitch_rate: -0.03,
            governor_scale: 0.7,
        });
        round_trip(BodyState {
            stamp: stamp(),
            position: [1.0, 2.0, 0.15],
            orientation: [0.0, 0.0, 0.38, 0.92],
            linear_velocity: [0.1, 0.0, -0.01],
            angular_velocity: [0.0, 0.01, 0.0],
            imu_acceleration: [0.0, 0.0, 9.81],
            imu_angular_rate: [0.1, 0.2, 0.3],
            body_ground_contact: true,
        });
        round_trip(Health {
            stamp: stamp(),
            incarnation: [1, 2, 3, 4, 5, 600],
            alive: [true, false, true, true, false, true],
            status: [1, 2, 3, 4, 0, 1],
            restarts: [0, 1, 2, 3, 4, 5],
            body_status: 4,
            body_incarnation: 2,
            body_restarts: 1,
        });
    }

    #[test]
    fn a_truncated_message_is_an_error_not_a_default() {
        let bytes = encode(&LegState::default());
        assert!(LegState::decode(&bytes[..bytes.len() - 3]).is_err());
    }

    #[test]
    fn schemas_are_named_in_the_hexapod_package_and_keep_their_nested_stamp() {
        let schema = LegState::schema();
        assert_eq!(schema.name, "hexapod.LegState");
        assert_eq!(schema.encoding, "protobuf");
        let set = FileDescriptorSet::decode(schema.data.as_ref()).unwrap();
        assert!(set.file.iter().all(|f| f.package.as_deref() == Some(PACKAGE)));
        let leg_state = set.file.iter().flat_map(|f| &f.message_type).find(|m| m.name.as_deref() == Some("LegState")).unwrap();
        assert!(leg_state.nested_type.iter().any(|n| n.name.as_deref() == Some("Stamp")));
        let stamp = leg_state.field.iter().find(|field| field.name.as_deref() == Some("stamp")).unwrap();
        assert_eq!(stamp.type_name.as_deref(), Some("Stamp"));
    }
}

//! MCAP recording: every message of every tick, protobuf-encoded (the schemas types derive
//! `foxglove::Encode`), with simulation time as log time and the publish time as publish
//! time; plus `foxglove.FrameTransforms` for every link and a `foxglove.SceneUpdate` robot
//! model, so Foxglove's 3D panel shows the robot walking. Our types' schemas are named in
//! the `hexapod` package (`schemas::wire`). A metadata record `hexapod` holds what the
//! recording alone cannot tell: the run's identity (`run`, JSON) and the robot description
//! (`robot`, TOML), so `hexapod report` can recompute the run's summary from the file.
//!
//! The file is written without seeking, zstd-compressed in chunks, and flushed (chunk
//! closed, buffer written) at least once a second: a killed recorder leaves a file whose
//! messages up to the last flush read back; `hexapod recover` rebuilds its index.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;
use std::time::{Duration, Instant};

use foxglove::messages::{
    Color, CubePrimitive, FrameTransform, FrameTransforms, Pose, Quaternion, SceneEntity, SceneUpdate, SpherePrimitive, Timestamp,
    Vector3 as FoxVector3,
};
use foxglove::{Encode, Schema};
use leg_agent::kinematics::LegKinematics;
use mcap::records::MessageHeader;
use mcap::write::{NoSeek, WriteOptions};
use nalgebra::{Matrix4, Rotation3, UnitQuaternion};
use schemas::wire::WireMessage;
use schemas::{Health, LegId, RobotDescription};

use crate::harness::TickMessages;
use crate::summary::RunIdentity;

/// The metadata record holding the run's identity and robot description, and its keys.
pub const METADATA_NAME: &str = "hexapod";
pub const METADATA_RUN: &str = "run";
pub const METADATA_ROBOT: &str = "robot";
pub const TF_TOPIC: &str = "/tf";
pub const ROBOT_TOPIC: &str = "/robot";
pub const BODY_STATE_TOPIC: &str = "/body/state";
pub const BODY_COMMAND_TOPIC: &str = "/body/command";
pub const HEALTH_TOPIC: &str = "/system/health";

type McapWriter = mcap::Writer<NoSeek<BufWriter<File>>>;

/// How often the recording is flushed to disk (wall time).
const FLUSH_EVERY: Duration = Duration::from_secs(1);

/// Writes a run to an MCAP file.
pub struct Recorder {
    writer: McapWriter,
    channels: BTreeMap<String, u16>,
    kinematics: [LegKinematics; 6],
    robot: RobotDescription,
    control_period: f64,
    last_flush: Instant,
    sequence: u32,
}

impl std::fmt::Debug for Recorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Recorder").field("channels", &self.channels).finish_non_exhaustive()
    }
}

/// Per-topic message counts of a finished recording.
pub type TopicCounts = BTreeMap<String, u64>;

pub fn topic_leg(leg: LegId, what: &str) -> String {
    format!("/leg/{leg}/{what}")
}

impl Recorder {
    pub fn create(path: &Path, robot: &RobotDescription, run: &RunIdentity) -> Result<Recorder, String> {
        let file = File::create(path).map_err(|e| format!("cannot create {}: {e}", path.display()))?;
        let options = WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .chunk_size(Some(1 << 20))
            .disable_seeking(true)
            .library(format!("hexapod {}", env!("CARGO_PKG_VERSION")));
        let writer =
            options.create(NoSeek::new(BufWriter::new(file))).map_err(|e| format!("cannot start the recording {}: {e}", path.display()))?;
        let mut recorder = Recorder {
            writer,
            channels: BTreeMap::new(),
            kinematics: LegKinematics::all(robot),
            robot: robot.clone(),
            control_period: robot.physics.control_period,
            last_flush: Instant::now(),
            sequence: 0,
        };
        let metadata = mcap::records::Metadata {
            name: METADATA_NAME.into(),
            metadata: BTreeMap::from([
                (METADATA_RUN.to_string(), serde_json::to_string(run).map_err(|e| e.to_string())?),
                (METADATA_ROBOT.to_string(), robot.to_toml_string()),
            ]),
        };
        recorder.writer.write_metadata(&metadata).map_err(|e| format!("write the run's metadata: {e}"))?;
        recorder.write_foxglove(0, 0, ROBOT_TOPIC, &recorder.robot_model())?;
        Ok(recorder)
    }

    fn channel<T: Encode>(&mut self, topic: &str, schema: impl FnOnce() -> Option<Schema>) -> Result<u16, String> {
        if let Some(&id) = self.channels.get(topic) {
            return Ok(id);
        }
        let schema = schema().ok_or_else(|| format!("no schema for {topic}"))?;
        let schema_id = self.writer.add_schema(&schema.name, &schema.encoding, &schema.data).map_err(|e| e.to_string())?;
        let id = self.writer.add_channel(schema_id, topic, &T::get_message_encoding(), &BTreeMap::new()).map_err(|e| e.to_string())?;
        self.channels.insert(topic.to_string(), id);
        Ok(id)
    }

    /// One of our messages (schema in the `hexapod` package).
    fn write<T: WireMessage>(&mut self, log_time: u64, publish_time: u64, topic: &str, message: &T) -> Result<(), String> {
        let channel_id = self.channel::<T>(topic, || Some(T::schema()))?;
        self.write_to(channel_id, log_time, publish_time, topic, message)
    }

    /// One of foxglove's well-known messages.
    fn write_foxglove<T: Encode>(&mut self, log_time: u64, publish_time: u64, topic: &str, message: &T) -> Result<(), String> {
        let channel_id = self.channel::<T>(topic, T::get_schema)?;
        self.write_to(channel_id, log_time, publish_time, topic, message)
    }

    fn write_to<T: Encode>(&mut self, channel_id: u16, log_time: u64, publish_time: u64, topic: &str, message: &T) -> Result<(), String> {
        let mut data = Vec::with_capacity(message.encoded_len().unwrap_or(256));
        message.encode(&mut data).map_err(|e| format!("encode {topic}: {e}"))?;
        self.sequence = self.sequence.wrapping_add(1);
        let header = MessageHeader { channel_id, sequence: self.sequence, log_time, publish_time };
        self.writer.write_to_known_channel(&header, &data).map_err(|e| format!("write {topic}: {e}"))
    }

    /// Record every message of one tick, the supervisor's health message of that tick, and
    /// the robot's link frames.
    pub fn record(&mut self, tick: &TickMessages, health: &Health) -> Result<(), String> {
        let log_time = (tick.tick as f64 * self.control_period * 1e9).round() as u64;
        for leg in LegId::ALL {
            let i = leg.index();
            self.write(log_time, tick.sensors[i].stamp.publish_ns, &topic_leg(leg, "sensors"), &tick.sensors[i])?;
            if let Some(state) = &tick.leg_states[i] {
                self.write(log_time, state.stamp.publish_ns, &topic_leg(leg, "state"), state)?;
            }
            if let Some(command) = &tick.leg_commands[i] {
                self.write(log_time, command.stamp.publish_ns, &topic_leg(leg, "command"), command)?;
            }
        }
        self.write(log_time, tick.body_state.stamp.publish_ns, BODY_STATE_TOPIC, &tick.body_state)?;
        if let Some(command) = &tick.body_command {
            self.write(log_time, command.stamp.publish_ns, BODY_COMMAND_TOPIC, command)?;
        }
        self.write(log_time, health.stamp.publish_ns, HEALTH_TOPIC, health)?;
        let transforms = self.frame_transforms(tick, log_time);
        self.write_foxglove(log_time, tick.body_state.stamp.publish_ns, TF_TOPIC, &transforms)?;
        if self.last_flush.elapsed() >= FLUSH_EVERY {
            self.writer.flush().map_err(|e| format!("flush: {e}"))?;
            self.last_flush = Instant::now();
        }
        Ok(())
    }

    /// Close the file: the summary section with statistics and indexes.
    pub fn finish(mut self) -> Result<TopicCounts, String> {
        let summary = self.writer.finish().map_err(|e| format!("finish the recording: {e}"))?;
        let mut counts = TopicCounts::new();
        if let Some(stats) = &summary.stats {
            for (topic, id) in &self.channels {
                counts.insert(topic.clone(), stats.channel_message_counts.get(id).copied().unwrap_or(0));
            }
        }
        Ok(counts)
    }

    /// world -> body from the ground truth; body -> each D-H frame of each leg from the
    /// sensed joint angles (the kinematics of the paper).
    fn frame_transforms(&self, tick: &TickMessages, log_time: u64) -> FrameTransforms {
        let timestamp = Some(Timestamp::new((log_time / 1_000_000_000) as u32, (log_time % 1_000_000_000) as u32));
        let [x, y, z] = tick.body_state.position;
        let [qx, qy, qz, qw] = tick.body_state.orientation;
        let mut transforms = vec![FrameTransform {
            timestamp,
            parent_frame_id: "world".into(),
            child_frame_id: "body".into(),
            translation: Some(FoxVector3 { x, y, z }),
            rotation: Some(Quaternion { x: qx, y: qy, z: qz, w: qw }),
        }];
        for (kinematics, sensors) in self.kinematics.iter().zip(&tick.sensors) {
            for (j, frame) in kinematics.chain_frames(&sensors.joint_angle).iter().enumerate() {
                let (translation, rotation) = split(frame);
                transforms.push(FrameTransform {
                    timestamp,
                    parent_frame_id: "body".into(),
                    child_frame_id: frame_name(kinematics.leg, j),
                    translation: Some(translation),
                    rotation: Some(rotation),
                });
            }
        }
        FrameTransforms { transforms }
    }

    /// The robot as primitives attached to its frames: the body box, each link a box ending
    /// at its D-H frame's origin, each foot a sphere.
    fn robot_model(&self) -> SceneUpdate {
        let colour = |r, g, b| Some(Color { r, g, b, a: 1.0 });
        let body = &self.robot.body;
        let mut entities = vec![SceneEntity {
            frame_id: "body".into(),
            id: "body".into(),
            // Follow the frame as it moves (the default pins the entity where the frame was).
            frame_locked: true,
            cubes: vec![CubePrimitive {
                pose: Some(identity()),
                size: Some(FoxVector3 { x: body.length, y: body.width, z: body.height }),
                color: colour(0.3, 0.4, 0.6),
            }],
            ..SceneEntity::default()
        }];
        let links = self.robot.links();
        for leg in LegId::ALL {
            for (j, link) in links.iter().enumerate() {
                let mut pose = identity();
                pose.position = Some(FoxVector3 { x: -link.length / 2.0, y: 0.0, z: 0.0 });
                let mut entity = SceneEntity {
                    frame_id: frame_name(leg, j + 1),
                    id: format!("{leg}/link{}", j + 1),
                    frame_locked: true,
                    cubes: vec![CubePrimitive {
                        pose: Some(pose),
                        size: Some(FoxVector3 { x: link.length, y: 0.025, z: 0.025 }),
                        color: colour(0.8, 0.6, 0.2),
                    }],
                    ..SceneEntity::default()
                };
                if j == 2 {
                    let diameter = 2.0 * self.robot.leg.foot_radius;
                    entity.spheres = vec![SpherePrimitive {
                        pose: Some(identity()),
                        size: Some(FoxVector3 { x: diameter, y: diameter, z: diameter }),
                        color: colour(0.2, 0.2, 0.2),
                    }];
                }
                entities.push(entity);
            }
        }
        SceneUpdate { deletions: Vec::new(), entities }
    }
}

fn frame_name(leg: LegId, frame: usize) -> String {
    format!("{leg}/frame{frame}")
}

fn identity() -> Pose {
    Pose { position: Some(FoxVector3 { x: 0.0, y: 0.0, z: 0.0 }), orientation: Some(Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 }) }
}

fn split(frame: &Matrix4<f64>) -> (FoxVector3, Quaternion) {
    let rotation = Rotation3::from_matrix_unchecked(frame.fixed_view::<3, 3>(0, 0).into_owned());
    let q = UnitQuaternion::from_rotation_matrix(&rotation);
    (FoxVector3 { x: frame[(0, 3)], y: frame[(1, 3)], z: frame[(2, 3)] }, Quaternion { x: q.i, y: q.j, z: q.k, w: q.w })
}

/// Rebuild a readable, indexed file from an unfinished recording: copy the run's metadata
/// and every message that reads back (up to where the file was cut) into a new file.
/// Returns the number of messages copied.
pub fn recover(input: &Path, output: &Path) -> Result<u64, String> {
    let bytes = std::fs::read(input).map_err(|e| format!("cannot read {}: {e}", input.display()))?;
    let file = File::create(output).map_err(|e| format!("cannot create {}: {e}", output.display()))?;
    let mut writer =
        WriteOptions::new().compression(Some(mcap::Compression::Zstd)).create(std::io::BufWriter::new(file)).map_err(|e| e.to_string())?;
    // The run's metadata record is outside the chunks, ahead of the messages.
    let records = mcap::read::LinearReader::new(&bytes).map_err(|e| format!("{}: not an MCAP file: {e}", input.display()))?;
    for record in records.map_while(Result::ok) {
        if let mcap::records::Record::Metadata(metadata) = record {
            writer.write_metadata(&metadata).map_err(|e| e.to_string())?;
        }
    }
    let mut copied = 0;
    let stream = mcap::MessageStream::new(&bytes).map_err(|e| format!("{}: not an MCAP file: {e}", input.display()))?;
    for message in stream {
        match message {
            Ok(message) => {
                writer.write(&message).map_err(|e| e.to_string())?;
                copied += 1;
            }
            // A cut-off file ends in a partial record: everything before it is kept.
            Err(_) => break,
        }
    }
    writer.finish().map_err(|e| e.to_string())?;
    writer.into_inner().flush().map_err(|e| e.to_string())?;
    Ok(copied)
}

//! MCAP recording: every channel of `channels` (every message of every tick, the robot's
//! frames, the robot model once), protobuf-encoded, with simulation time as log time and the
//! publish time as publish time, so Foxglove's 3D panel shows the robot walking. A metadata
//! record `hexapod` holds what the messages cannot tell: the run's identity (`run`, JSON)
//! and the robot description (`robot`, TOML), so `hexapod report` can recompute the run's
//! summary from the file alone. The robot's URDF is both on `/robot_description` (where
//! Foxglove's 3D panel loads it from) and an attachment `robot.urdf` (for other tools:
//! `mcap get attachment --name robot.urdf`).
//!
//! The file is written without seeking, zstd-compressed in chunks, and flushed (chunk
//! closed, buffer written) at least once a second: a killed recorder leaves a file whose
//! messages up to the last flush read back; `hexapod recover` rebuilds its index.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use mcap::records::MessageHeader;
use mcap::write::{NoSeek, WriteOptions};
use schemas::RobotDescription;

use crate::observe::channels::{Outgoing, TickEncoder, all_channels};
use crate::run::identity::RunIdentity;
use crate::tick::TickMessages;
use physics_agent::Terrain;

/// The metadata record holding the run's identity and robot description, and its keys.
pub const METADATA_NAME: &str = "hexapod";
pub const METADATA_RUN: &str = "run";
pub const METADATA_ROBOT: &str = "robot";
/// The attachment holding the robot's URDF.
pub const URDF_ATTACHMENT: &str = "robot.urdf";

type McapWriter = mcap::Writer<NoSeek<BufWriter<File>>>;

/// How often the recording is flushed to disk (wall time).
const FLUSH_EVERY: Duration = Duration::from_secs(1);

/// Writes a run to an MCAP file.
pub struct Recorder {
    writer: McapWriter,
    /// Channel id by topic.
    channels: BTreeMap<String, u16>,
    encoder: TickEncoder,
    last_flush: Instant,
    sequence: u32,
}

impl std::fmt::Debug for Recorder {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Recorder").field("channels", &self.channels).finish_non_exhaustive()
    }
}

/// Why a recording could not be written, or an unfinished one not recovered.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error("cannot create {path}: {source}")]
    Create { path: PathBuf, source: std::io::Error },
    #[error("cannot read {path}: {source}")]
    Read { path: PathBuf, source: std::io::Error },
    /// The input of a recovery does not even start as an MCAP file.
    #[error("{path}: not a readable MCAP recording")]
    NotARecording { path: PathBuf },
    #[error("{what}: {source}")]
    Mcap { what: String, source: mcap::McapError },
    #[error("{what}: {source}")]
    Io { what: String, source: std::io::Error },
}

impl RecordError {
    /// Whether the input named by the user is at fault (bad input) rather than the machine.
    pub fn is_bad_input(&self) -> bool {
        matches!(self, RecordError::Read { .. } | RecordError::NotARecording { .. })
    }

    fn mcap(what: impl Into<String>) -> impl FnOnce(mcap::McapError) -> RecordError {
        let what = what.into();
        move |source| RecordError::Mcap { what, source }
    }
}

/// Every MCAP file starts with these bytes.
const MCAP_MAGIC: &[u8] = b"\x89MCAP0\r\n";

/// Per-topic message counts of a finished recording.
pub type TopicCounts = BTreeMap<String, u64>;

impl Recorder {
    pub fn create(path: &Path, robot: &RobotDescription, terrain: &Terrain, run: &RunIdentity) -> Result<Recorder, RecordError> {
        let file = File::create(path).map_err(|source| RecordError::Create { path: path.to_path_buf(), source })?;
        let options = WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .chunk_size(Some(1 << 20))
            .disable_seeking(true)
            .library(format!("hexapod {}", env!("CARGO_PKG_VERSION")));
        let mut writer = options
            .create(NoSeek::new(BufWriter::new(file)))
            .map_err(RecordError::mcap(format!("cannot start the recording {}", path.display())))?;
        let mut channels = BTreeMap::new();
        for channel in all_channels() {
            let schema = &channel.schema;
            let schema_id = writer.add_schema(&schema.name, &schema.encoding, &schema.data).map_err(RecordError::mcap(&schema.name))?;
            let id = writer
                .add_channel(schema_id, &channel.topic, channel.message_encoding, &BTreeMap::new())
                .map_err(RecordError::mcap(&channel.topic))?;
            channels.insert(channel.topic, id);
        }
        let mut recorder =
            Recorder { writer, channels, encoder: TickEncoder::new(robot, terrain), last_flush: Instant::now(), sequence: 0 };
        let metadata = mcap::records::Metadata {
            name: METADATA_NAME.into(),
            metadata: BTreeMap::from([
                (METADATA_RUN.to_string(), serde_json::to_string(run).expect("a run identity always serialises")),
                (METADATA_ROBOT.to_string(), robot.to_toml_string()),
            ]),
        };
        recorder.writer.write_metadata(&metadata).map_err(RecordError::mcap("write the run's metadata"))?;
        let urdf = mcap::Attachment {
            log_time: 0,
            create_time: 0,
            name: URDF_ATTACHMENT.into(),
            media_type: "application/xml".into(),
            data: recorder.encoder.urdf().as_bytes().into(),
        };
        recorder.writer.attach(&urdf).map_err(RecordError::mcap("attach the robot's URDF"))?;
        for message in recorder.encoder.scene(0) {
            recorder.write(&message)?;
        }
        Ok(recorder)
    }

    fn write(&mut self, message: &Outgoing) -> Result<(), RecordError> {
        let channel_id = self.channels[&message.topic];
        self.sequence = self.sequence.wrapping_add(1);
        let header = MessageHeader { channel_id, sequence: self.sequence, log_time: message.log_time, publish_time: message.publish_time };
        self.writer.write_to_known_channel(&header, &message.data).map_err(RecordError::mcap(format!("write {}", message.topic)))
    }

    /// Record every message of one tick, the supervisor's health message of that tick, and
    /// the robot's link frames.
    pub fn record(&mut self, tick: &TickMessages) -> Result<(), RecordError> {
        for message in self.encoder.tick(tick) {
            self.write(&message)?;
        }
        if self.last_flush.elapsed() >= FLUSH_EVERY {
            self.writer.flush().map_err(RecordError::mcap("flush"))?;
            self.last_flush = Instant::now();
        }
        Ok(())
    }

    /// Close the file: the summary section with statistics and indexes.
    pub fn finish(mut self) -> Result<TopicCounts, RecordError> {
        let summary = self.writer.finish().map_err(RecordError::mcap("finish the recording"))?;
        let mut counts = TopicCounts::new();
        if let Some(stats) = &summary.stats {
            for (topic, id) in &self.channels {
                counts.insert(topic.clone(), stats.channel_message_counts.get(id).copied().unwrap_or(0));
            }
        }
        Ok(counts)
    }
}

/// Rebuild a readable, indexed file from an unfinished recording: copy the run's metadata,
/// its attachments and every message that reads back (up to where the file was cut) into a new file.
/// Returns the number of messages copied. An input that is not an MCAP file is refused
/// before the output is created.
pub fn recover(input: &Path, output: &Path) -> Result<u64, RecordError> {
    let bytes = std::fs::read(input).map_err(|source| RecordError::Read { path: input.to_path_buf(), source })?;
    let not_a_recording = || RecordError::NotARecording { path: input.to_path_buf() };
    if !bytes.starts_with(MCAP_MAGIC) {
        return Err(not_a_recording());
    }
    // The run's metadata and attachments are outside the chunks, ahead of the messages.
    let records = mcap::read::LinearReader::new(&bytes).map_err(|_| not_a_recording())?;
    let stream = mcap::MessageStream::new(&bytes).map_err(|_| not_a_recording())?;
    let file = File::create(output).map_err(|source| RecordError::Create { path: output.to_path_buf(), source })?;
    let writing = format!("write {}", output.display());
    let mut writer =
        WriteOptions::new().compression(Some(mcap::Compression::Zstd)).create(BufWriter::new(file)).map_err(RecordError::mcap(&writing))?;
    for record in records.map_while(Result::ok) {
        match record {
            mcap::records::Record::Metadata(metadata) => writer.write_metadata(&metadata).map_err(RecordError::mcap(&writing))?,
            mcap::records::Record::Attachment { header, data, .. } => {
                let attachment = mcap::Attachment {
                    log_time: header.log_time,
                    create_time: header.create_time,
                    name: header.name,
                    media_type: header.media_type,
                    data,
                };
                writer.attach(&attachment).map_err(RecordError::mcap(&writing))?;
            }
            _ => {}
        }
    }
    let mut copied = 0;
    for message in stream {
        match message {
            Ok(message) => {
                writer.write(&message).map_err(RecordError::mcap(&writing))?;
                copied += 1;
            }
            // A cut-off file ends in a partial record: everything before it is kept.
            Err(_) => break,
        }
    }
    writer.finish().map_err(RecordError::mcap(&writing))?;
    writer.into_inner().flush().map_err(|source| RecordError::Io { what: writing, source })?;
    Ok(copied)
}

//! MCAP recording: every channel of `channels` (every message of every tick, the robot's
//! frames, the robot model once), protobuf-encoded, with simulation time as log time and the
//! publish time as publish time, so Foxglove's 3D panel shows the robot walking. A metadata
//! record `hexapod` holds what the messages cannot tell: the run's identity (`run`, JSON)
//! and the robot description (`robot`, TOML), so `hexapod report` can recompute the run's
//! summary from the file alone. The robot's URDF is both on `/robot_description` (where
//! Foxglove's 3D panel loads it from) and an attachment `robot.urdf` (for other tools:
//! `mcap get attachment --name robot.urdf`).
//!
//! The file is written without seeking, zstd-compressed in chunks that the recorder closes
//! itself (at 1 MiB of messages, and at least once a second), each handed to the OS whole: a
//! killed recorder leaves a file whose messages up to the last chunk read back; `hexapod
//! recover` rebuilds its index. A write that fails (a full disk) ends the recording, not the
//! run: the file is cut back to its last complete chunk and closed there with a data end and
//! a footer without a summary section (50 bytes, in the room the cut freed), which readers
//! read from the start (`hexapod report`, the `mcap` readers) without `recover`.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::os::unix::fs::FileExt;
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
/// The messages (bytes, uncompressed) after which a chunk is closed.
const CHUNK_BYTES: u64 = 1 << 20;

/// Writes a run to an MCAP file.
pub struct Recorder {
    /// `None` once the recording stopped (a write failed).
    writer: Option<McapWriter>,
    /// The same open file, to measure and to cut it.
    file: File,
    /// Channel id by topic.
    channels: BTreeMap<String, u16>,
    encoder: TickEncoder,
    last_flush: Instant,
    sequence: u32,
    /// Message bytes in the chunk being written.
    open_chunk_bytes: u64,
    /// Simulation time (s) of the last tick recorded, and of the last one in a complete chunk.
    last_tick_s: f64,
    complete: Complete,
    stopped: Option<RecordingStopped>,
}

/// Where the last complete chunk of the file ends.
#[derive(Debug, Clone, Copy, Default)]
struct Complete {
    bytes: u64,
    /// Simulation time (s) of the last tick in it.
    up_to_s: f64,
}

/// A recording that ended before the run: when, and the error that ended it.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordingStopped {
    /// Simulation time (s) of the last tick the file holds.
    pub at_s: f64,
    pub error: String,
}

/// How a recording ended.
#[derive(Debug, Clone, PartialEq)]
pub enum RecordingOutcome {
    /// Finished with its summary section: the messages per topic.
    Finished(TopicCounts),
    /// Cut at its last complete chunk.
    Stopped(RecordingStopped),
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

    /// The operating system's error under this one (`No space left on device`), if any.
    fn os_error(&self) -> Option<String> {
        match self {
            RecordError::Mcap { what, source: mcap::McapError::Io(io) } | RecordError::Io { what, source: io } => {
                Some(format!("{what}: {io}"))
            }
            _ => None,
        }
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
        let measure = file.try_clone().map_err(|source| RecordError::Create { path: path.to_path_buf(), source })?;
        let options = WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .chunk_size(None)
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
        let mut recorder = Recorder {
            writer: Some(writer),
            file: measure,
            channels,
            encoder: TickEncoder::new(robot, terrain),
            last_flush: Instant::now(),
            sequence: 0,
            open_chunk_bytes: 0,
            last_tick_s: 0.0,
            complete: Complete::default(),
            stopped: None,
        };
        let metadata = mcap::records::Metadata {
            name: METADATA_NAME.into(),
            metadata: BTreeMap::from([
                (METADATA_RUN.to_string(), serde_json::to_string(run).expect("a run identity always serialises")),
                (METADATA_ROBOT.to_string(), robot.to_toml_string()),
            ]),
        };
        let writer = recorder.writer.as_mut().expect("a new recorder writes");
        writer.write_metadata(&metadata).map_err(RecordError::mcap("write the run's metadata"))?;
        let urdf = mcap::Attachment {
            log_time: 0,
            create_time: 0,
            name: URDF_ATTACHMENT.into(),
            media_type: "application/xml".into(),
            data: recorder.encoder.urdf().as_bytes().into(),
        };
        writer.attach(&urdf).map_err(RecordError::mcap("attach the robot's URDF"))?;
        for message in recorder.encoder.scene(0) {
            recorder.write(&message)?;
        }
        recorder.close_chunk().map_err(RecordError::mcap("write the recording's start"))?;
        Ok(recorder)
    }

    fn write(&mut self, message: &Outgoing) -> Result<(), RecordError> {
        let Some(writer) = self.writer.as_mut() else { return Ok(()) };
        let channel_id = self.channels[&message.topic];
        self.sequence = self.sequence.wrapping_add(1);
        let header = MessageHeader { channel_id, sequence: self.sequence, log_time: message.log_time, publish_time: message.publish_time };
        self.open_chunk_bytes += message.data.len() as u64;
        writer.write_to_known_channel(&header, &message.data).map_err(RecordError::mcap(format!("write {}", message.topic)))
    }

    /// Close the open chunk and hand it to the OS; then the file is complete up to here.
    fn close_chunk(&mut self) -> Result<(), mcap::McapError> {
        let Some(writer) = self.writer.as_mut() else { return Ok(()) };
        writer.flush()?;
        self.complete = Complete { bytes: self.file.metadata()?.len(), up_to_s: self.last_tick_s };
        self.open_chunk_bytes = 0;
        self.last_flush = Instant::now();
        Ok(())
    }

    /// Record every message of one tick, the supervisor's health message of that tick, and
    /// the robot's link frames. A write that fails ends the recording at its last complete
    /// chunk ([`Recorder::stopped`] says when and why); later ticks are not recorded.
    pub fn record(&mut self, tick: &TickMessages) {
        if self.writer.is_none() {
            return;
        }
        self.last_tick_s = self.encoder.log_time(tick.tick) as f64 * 1e-9;
        let messages = self.encoder.tick(tick);
        let written = messages.iter().try_for_each(|message| self.write(message));
        let closed = match written {
            Ok(()) if self.open_chunk_bytes >= CHUNK_BYTES || self.last_flush.elapsed() >= FLUSH_EVERY => {
                self.close_chunk().map_err(RecordError::mcap("close a chunk"))
            }
            other => other,
        };
        if let Err(error) = closed {
            self.stop(&error);
        }
    }

    /// Whether the recording stopped before the run, when and why.
    pub fn stopped(&self) -> Option<&RecordingStopped> {
        self.stopped.as_ref()
    }

    /// End the recording at its last complete chunk: drop what is after it, and close the
    /// file there. What cannot be written even then leaves the file cut at the chunk (readers
    /// that stream it still read every message; `hexapod recover` indexes it).
    fn stop(&mut self, error: &RecordError) {
        if let Some(writer) = self.writer.take() {
            // Whatever the writer still holds goes now, before the cut.
            drop(writer.into_inner());
        }
        let cut = self.complete.bytes;
        let closed = self.file.set_len(cut).and_then(|()| self.file.write_all_at(&footer_without_summary(), cut));
        let mut why = error.os_error().unwrap_or_else(|| error.to_string());
        if let Err(e) = closed {
            why = format!("{why}; the file is cut at its last complete chunk but has no footer ({e})");
        }
        self.stopped = Some(RecordingStopped { at_s: self.complete.up_to_s, error: why });
    }

    /// Close the file: the summary section with statistics and indexes. If that cannot be
    /// written, or a write failed before, the file ends at its last complete chunk.
    pub fn finish(mut self) -> RecordingOutcome {
        if let Some(stopped) = self.stopped.take() {
            return RecordingOutcome::Stopped(stopped);
        }
        let finished = match self.close_chunk() {
            Ok(()) => self.writer.as_mut().expect("not stopped").finish(),
            Err(error) => Err(error),
        };
        match finished {
            Ok(summary) => {
                let mut counts = TopicCounts::new();
                if let Some(stats) = &summary.stats {
                    for (topic, id) in &self.channels {
                        counts.insert(topic.clone(), stats.channel_message_counts.get(id).copied().unwrap_or(0));
                    }
                }
                RecordingOutcome::Finished(counts)
            }
            Err(source) => {
                self.stop(&RecordError::Mcap { what: "finish the recording".into(), source });
                RecordingOutcome::Stopped(self.stopped.take().expect("just stopped"))
            }
        }
    }
}

/// A data end record and a footer that points at no summary section, then the magic: how a
/// file ends that readers read from the start (MCAP: opcode, u64 length, fields; CRC 0 means
/// none was computed).
fn footer_without_summary() -> Vec<u8> {
    const DATA_END: u8 = 0x0F;
    const FOOTER: u8 = 0x02;
    let mut bytes = vec![DATA_END];
    bytes.extend_from_slice(&4u64.to_le_bytes());
    bytes.extend_from_slice(&0u32.to_le_bytes()); // data section CRC
    bytes.push(FOOTER);
    bytes.extend_from_slice(&20u64.to_le_bytes());
    bytes.extend_from_slice(&0u64.to_le_bytes()); // summary start: none
    bytes.extend_from_slice(&0u64.to_le_bytes()); // summary offset start: none
    bytes.extend_from_slice(&0u32.to_le_bytes()); // summary CRC
    bytes.extend_from_slice(MCAP_MAGIC);
    bytes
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

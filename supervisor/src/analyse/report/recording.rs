//! A recording read back into the messages of each tick, as the run produced them.
//!
//! One pass over the file's records as a stream (chunks unpacked as they come; the file is
//! never held in memory whole), so it also reads a file that was cut off (a killed
//! supervisor, a full disk) or repaired by `hexapod recover`: it keeps every tick whose
//! messages read back in full. Ticks are grouped by log time (tick x control period).

use std::collections::{BTreeMap, BTreeSet};
use std::io::Read;
use std::path::{Path, PathBuf};

use mcap::records::Record;
use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader};
use runtime::wire::{DecodeError, WireMessage};
use schemas::{BodyCommand, BodyState, Health, LegCommand, LegId, LegSensors, LegState, RobotDescription};

use crate::observe::channels::{BODY_COMMAND_TOPIC, BODY_STATE_TOPIC, HEALTH_TOPIC, topic_leg};
use crate::observe::record::{METADATA_NAME, METADATA_ROBOT, METADATA_RUN};
use crate::run::identity::RunIdentity;
use crate::tick::TickMessages;

#[derive(Debug, Clone)]
pub struct Recording {
    /// The run's identity, if the recording carries it (recordings made before it did not).
    pub run: Option<RunIdentity>,
    pub robot: RobotDescription,
    /// Whether `robot` came from the recording (otherwise it is the built-in robot).
    pub robot_recorded: bool,
    /// Its complete ticks (each handed to the reader's visitor, with the health message
    /// where the recording has it).
    pub ticks: u64,
    /// Every topic with at least one message.
    pub topics: BTreeSet<String>,
    /// Ticks dropped because a message they need (sensors of every leg, body state) was missing.
    pub incomplete_ticks: u64,
    /// Why reading stopped early, if it did (a cut-off file).
    pub cut_short: Option<String>,
}

/// Which message a topic carries.
#[derive(Debug, Clone, Copy)]
enum Topic {
    Sensors(LegId),
    State(LegId),
    Command(LegId),
    BodyState,
    BodyCommand,
    Health,
    /// Not needed to rebuild the ticks (frames, the robot model).
    Other,
}

fn classify(topic: &str) -> Topic {
    for leg in LegId::ALL {
        if topic == topic_leg(leg, "sensors") {
            return Topic::Sensors(leg);
        } else if topic == topic_leg(leg, "state") {
            return Topic::State(leg);
        } else if topic == topic_leg(leg, "command") {
            return Topic::Command(leg);
        }
    }
    match topic {
        BODY_STATE_TOPIC => Topic::BodyState,
        BODY_COMMAND_TOPIC => Topic::BodyCommand,
        HEALTH_TOPIC => Topic::Health,
        _ => Topic::Other,
    }
}

/// The messages of one tick as they arrive.
#[derive(Debug, Default)]
struct PartialTick {
    sensors: [Option<LegSensors>; 6],
    states: [Option<LegState>; 6],
    commands: [Option<LegCommand>; 6],
    body_state: Option<BodyState>,
    body_command: Option<BodyCommand>,
    health: Option<Health>,
}

impl PartialTick {
    fn finish(self, tick: u64) -> Option<TickMessages> {
        let sensors = self.sensors;
        if sensors.iter().any(Option::is_none) {
            return None;
        }
        Some(TickMessages {
            tick,
            sensors: sensors.map(|s| s.unwrap_or_default()),
            body_state: self.body_state?,
            body_command: self.body_command,
            leg_states: self.states,
            leg_commands: self.commands,
            health: self.health,
        })
    }
}

/// Why a file could not be read as one of our recordings (bad input: the file is the user's).
#[derive(Debug, thiserror::Error)]
pub enum RecordingError {
    #[error("cannot read {path}: {source}")]
    Read { path: PathBuf, source: std::io::Error },
    #[error("{path}: not a readable MCAP recording ({why})")]
    NotMcap { path: PathBuf, why: String },
    #[error("{topic}: {source}")]
    Decode { topic: String, source: DecodeError },
    #[error("{path}: the run's metadata: {source}")]
    RunMetadata { path: PathBuf, source: serde_json::Error },
    #[error(transparent)]
    Robot(#[from] schemas::ConfigError),
    #[error("{path}: no complete tick (sensors of every leg and the body state) in the recording")]
    NoCompleteTick { path: PathBuf },
}

/// How much of the file is read at a time (bytes); the reader asks for more where a record
/// is larger.
const READ_AT_ONCE: usize = 1 << 20;

fn decode<T: WireMessage>(topic: &str, data: &[u8]) -> Result<T, RecordingError> {
    T::decode(data).map_err(|source| RecordingError::Decode { topic: topic.to_string(), source })
}

impl Recording {
    /// Read `path`, handing each complete tick in order to `on_tick` with the run's identity
    /// and robot (the metadata comes before any message); `progress(bytes_read,
    /// bytes_in_file)` is called now and then. Nothing of a tick is kept after it.
    pub fn read(
        path: &Path,
        progress: &dyn Fn(u64, u64),
        on_tick: &mut dyn FnMut(&Option<RunIdentity>, &RobotDescription, &TickMessages),
    ) -> Result<Recording, RecordingError> {
        let failed_read = |source| RecordingError::Read { path: path.to_path_buf(), source };
        let mut file = std::fs::File::open(path).map_err(failed_read)?;
        let total = file.metadata().map_err(failed_read)?.len();
        let mut reader = LinearReader::new();
        let mut bytes_read = 0u64;

        let mut topics_by_channel: BTreeMap<u16, String> = BTreeMap::new();
        // The metadata record comes first (the recorder writes it before any message); without
        // one, the built-in robot is assumed.
        let (mut run, mut robot, mut robot_recorded) = (None, RobotDescription::default_robot(), false);
        let mut topics = BTreeSet::new();
        let (mut ticks, mut incomplete_ticks, mut read) = (0u64, 0u64, 0u64);
        let mut cut_short = None;
        let mut current: Option<(u64, PartialTick)> = None;
        let mut finish = |tick: u64, partial: PartialTick, run: &Option<RunIdentity>, robot: &RobotDescription| match partial.finish(tick) {
            Some(done) => {
                ticks += 1;
                on_tick(run, robot, &done);
            }
            None => incomplete_ticks += 1,
        };
        while let Some(event) = reader.next_event() {
            let record = match event.and_then(|event| match event {
                LinearReadEvent::ReadRequest(need) => Ok(Err(need)),
                LinearReadEvent::Record { opcode, data } => mcap::parse_record(opcode, data).map(Ok),
            }) {
                Ok(Ok(record)) => record,
                Ok(Err(need)) => {
                    let read = file.read(reader.insert(need.max(READ_AT_ONCE))).map_err(failed_read)?;
                    reader.notify_read(read);
                    bytes_read += read as u64;
                    continue;
                }
                Err(e) => {
                    cut_short = Some(e.to_string());
                    break;
                }
            };
            match record {
                Record::Channel(channel) => {
                    topics_by_channel.insert(channel.id, channel.topic);
                }
                Record::Metadata(m) if m.name == METADATA_NAME => {
                    (run, robot, robot_recorded) = read_metadata(&m.metadata, path)?;
                }
                Record::Message { header, data } => {
                    read += 1;
                    if read.is_multiple_of(20_000) {
                        progress(bytes_read, total);
                    }
                    let Some(topic) = topics_by_channel.get(&header.channel_id) else {
                        continue;
                    };
                    topics.insert(topic.clone());
                    let kind = classify(topic);
                    if matches!(kind, Topic::Other) {
                        continue;
                    }
                    let tick = (header.log_time as f64 / (robot.physics.control_period * 1e9)).round() as u64;
                    match &current {
                        Some((at, _)) if *at == tick => {}
                        _ => {
                            if let Some((at, partial)) = current.take() {
                                finish(at, partial, &run, &robot);
                            }
                            current = Some((tick, PartialTick::default()));
                        }
                    }
                    let partial = &mut current.as_mut().expect("set above").1;
                    match kind {
                        Topic::Sensors(leg) => partial.sensors[leg.index()] = Some(decode(topic, &data)?),
                        Topic::State(leg) => partial.states[leg.index()] = Some(decode(topic, &data)?),
                        Topic::Command(leg) => partial.commands[leg.index()] = Some(decode(topic, &data)?),
                        Topic::BodyState => partial.body_state = Some(decode(topic, &data)?),
                        Topic::BodyCommand => partial.body_command = Some(decode(topic, &data)?),
                        Topic::Health => partial.health = Some(decode(topic, &data)?),
                        Topic::Other => {}
                    }
                }
                _ => {}
            }
        }
        if let Some((at, partial)) = current.take() {
            finish(at, partial, &run, &robot);
        }
        progress(bytes_read, total);

        if ticks == 0 {
            return Err(match cut_short {
                Some(why) if read == 0 => RecordingError::NotMcap { path: path.to_path_buf(), why },
                _ => RecordingError::NoCompleteTick { path: path.to_path_buf() },
            });
        }
        Ok(Recording { run, robot, robot_recorded, ticks, topics, incomplete_ticks, cut_short })
    }

    pub fn control_period(&self) -> f64 {
        self.robot.physics.control_period
    }

    pub fn has(&self, topic: &str) -> bool {
        self.topics.contains(topic)
    }
}

/// The run's identity and robot from the recording's metadata (each may be missing).
fn read_metadata(
    metadata: &BTreeMap<String, String>,
    path: &Path,
) -> Result<(Option<RunIdentity>, RobotDescription, bool), RecordingError> {
    let run = match metadata.get(METADATA_RUN) {
        Some(json) => Some(serde_json::from_str(json).map_err(|source| RecordingError::RunMetadata { path: path.to_path_buf(), source })?),
        None => None,
    };
    let (robot, recorded) = match metadata.get(METADATA_ROBOT) {
        Some(toml) => (RobotDescription::from_toml_str(toml, &format!("{} (recorded robot)", path.display()))?, true),
        None => (RobotDescription::default_robot(), false),
    };
    Ok((run, robot, recorded))
}

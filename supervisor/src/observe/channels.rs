//! The channels a run shows outside shared memory, and the encoding of a tick into them.
//! The recording (`record`) and the live Foxglove view (`live`) carry the same channels:
//!
//! - per leg `/leg/<id>/sensors`, `/state`, `/command` and `/body/state`, `/body/command`,
//!   `/system/health`: our messages as protobuf, schemas named `hexapod.*` (`runtime::wire`);
//! - `/tf` (`foxglove.FrameTransforms`): one tree rooted at `world`: world -> body from the
//!   ground truth, then every joint of the robot model (`robot_model`: body -> L1/coxa ->
//!   L1/femur -> L1/tibia -> L1/foot, ...) from the sensed joint angles;
//! - `/robot` (`foxglove.SceneUpdate`): the robot model's shapes attached to those frames
//!   (frame-locked, so they move with them), for Foxglove's 3D panel;
//! - `/robot_description` (`std_msgs/String`, JSON `{"data": URDF}`): the same model as URDF
//!   (`urdf`), on the topic Foxglove's and Lichtblick's 3D panels load a URDF from;
//! - `/ground` (`foxglove.SceneUpdate`): the terrain around the robot in the `world` frame
//!   (`ground_view`), again whenever the robot has moved on.
//!
//! Log time is simulation time (tick x control period), publish time the publisher's stamp.

use foxglove::messages::{
    Color, CubePrimitive, FrameTransform, FrameTransforms, Pose, Quaternion, SceneEntity, SceneUpdate, SpherePrimitive, Timestamp,
    Vector3 as FoxVector3,
};
use foxglove::{Encode, Schema};
use nalgebra::{Matrix4, Rotation3, UnitQuaternion};
use runtime::wire::{self, WireMessage};
use schemas::{BodyCommand, BodyState, Health, LegCommand, LegId, LegSensors, LegState, RobotDescription};

use crate::observe::ground_view::GroundView;
use crate::observe::robot_model::{BASE_LINK, RobotModel, Shape};
use crate::observe::urdf::to_urdf;
use crate::tick::TickMessages;
use physics_agent::Terrain;

pub const TF_TOPIC: &str = "/tf";
pub const ROBOT_TOPIC: &str = "/robot";
pub const GROUND_TOPIC: &str = "/ground";
pub const ROBOT_DESCRIPTION_TOPIC: &str = "/robot_description";
pub const BODY_STATE_TOPIC: &str = "/body/state";
pub const BODY_COMMAND_TOPIC: &str = "/body/command";
pub const HEALTH_TOPIC: &str = "/system/health";

pub fn topic_leg(leg: LegId, what: &str) -> String {
    format!("/leg/{leg}/{what}")
}

/// A channel: its topic, its schema and how its messages are encoded.
#[derive(Debug, Clone)]
pub struct ChannelSpec {
    pub topic: String,
    pub schema: Schema,
    pub message_encoding: &'static str,
}

/// Every channel, in a fixed order.
pub fn all_channels() -> Vec<ChannelSpec> {
    let spec = |topic: &str, schema: Schema| ChannelSpec { topic: topic.to_string(), schema, message_encoding: PROTOBUF };
    let mut channels = Vec::new();
    for leg in LegId::ALL {
        channels.push(spec(&topic_leg(leg, "sensors"), LegSensors::schema()));
        channels.push(spec(&topic_leg(leg, "state"), LegState::schema()));
        channels.push(spec(&topic_leg(leg, "command"), LegCommand::schema()));
    }
    channels.push(spec(BODY_STATE_TOPIC, BodyState::schema()));
    channels.push(spec(BODY_COMMAND_TOPIC, BodyCommand::schema()));
    channels.push(spec(HEALTH_TOPIC, Health::schema()));
    channels.push(spec(TF_TOPIC, foxglove_schema::<FrameTransforms>()));
    channels.push(spec(ROBOT_TOPIC, foxglove_schema::<SceneUpdate>()));
    channels.push(spec(GROUND_TOPIC, foxglove_schema::<SceneUpdate>()));
    channels.push(ChannelSpec { topic: ROBOT_DESCRIPTION_TOPIC.into(), schema: robot_description_schema(), message_encoding: JSON });
    channels
}

/// ROS's `std_msgs/String` as JSON: the schema name is what the 3D panels look for, they
/// read the URDF from its `data` field whatever the encoding.
fn robot_description_schema() -> Schema {
    let schema = r#"{"type":"object","properties":{"data":{"type":"string"}},"required":["data"]}"#;
    Schema::new("std_msgs/String", "jsonschema", schema.as_bytes().to_vec())
}

fn foxglove_schema<T: Encode>() -> Schema {
    T::get_schema().expect("foxglove's well-known messages have schemas")
}

/// The encoding of our messages and Foxglove's.
const PROTOBUF: &str = "protobuf";
/// The encoding of the robot description.
const JSON: &str = "json";

/// One encoded message for one channel.
#[derive(Debug, Clone)]
pub struct Outgoing {
    pub topic: String,
    pub log_time: u64,
    pub publish_time: u64,
    pub data: Vec<u8>,
}

fn outgoing<T: Encode>(topic: String, log_time: u64, publish_time: u64, message: &T) -> Outgoing {
    Outgoing { topic, log_time, publish_time, data: wire::encode(message) }
}

/// Encodes ticks into the channels.
#[derive(Debug, Clone)]
pub struct TickEncoder {
    model: RobotModel,
    control_period: f64,
    /// The ground around the robot (sent again when the robot has moved on).
    ground: GroundView,
    urdf: String,
    /// `{"data": URDF}`.
    robot_description: Vec<u8>,
}

impl TickEncoder {
    pub fn new(robot: &RobotDescription, terrain: &Terrain) -> TickEncoder {
        let model = RobotModel::new(robot);
        let urdf = to_urdf(&model);
        let robot_description = serde_json::to_vec(&serde_json::json!({ "data": urdf })).expect("a string serialises");
        TickEncoder { model, control_period: robot.physics.control_period, ground: GroundView::new(terrain), urdf, robot_description }
    }

    /// Simulation time of a tick (ns).
    pub fn log_time(&self, tick: u64) -> u64 {
        (tick as f64 * self.control_period * 1e9).round() as u64
    }

    /// Every message of one tick, the supervisor's health message of that tick, the
    /// robot's frames, in channel order, and the ground when the robot has moved on.
    pub fn tick(&mut self, tick: &TickMessages) -> Vec<Outgoing> {
        let log_time = self.log_time(tick.tick);
        let mut out = Vec::with_capacity(23);
        for leg in LegId::ALL {
            let i = leg.index();
            out.push(outgoing(topic_leg(leg, "sensors"), log_time, tick.sensors[i].stamp.publish_ns, &tick.sensors[i]));
            if let Some(state) = &tick.leg_states[i] {
                out.push(outgoing(topic_leg(leg, "state"), log_time, state.stamp.publish_ns, state));
            }
            if let Some(command) = &tick.leg_commands[i] {
                out.push(outgoing(topic_leg(leg, "command"), log_time, command.stamp.publish_ns, command));
            }
        }
        out.push(outgoing(BODY_STATE_TOPIC.into(), log_time, tick.body_state.stamp.publish_ns, &tick.body_state));
        if let Some(command) = &tick.body_command {
            out.push(outgoing(BODY_COMMAND_TOPIC.into(), log_time, command.stamp.publish_ns, command));
        }
        if let Some(health) = &tick.health {
            out.push(outgoing(HEALTH_TOPIC.into(), log_time, health.stamp.publish_ns, health));
        }
        let transforms = self.frame_transforms(tick, log_time);
        out.push(outgoing(TF_TOPIC.into(), log_time, tick.body_state.stamp.publish_ns, &transforms));
        let [x, y, _] = tick.body_state.position;
        if self.ground.follow([x, y]) {
            out.push(Outgoing { topic: GROUND_TOPIC.into(), log_time, publish_time: 0, data: self.ground.encoded().to_vec() });
        }
        out
    }

    /// The scene that does not change with the ticks, at `log_time`: the robot model
    /// (`/robot`), the ground (`/ground`) and the robot's URDF (`/robot_description`).
    pub fn scene(&self, log_time: u64) -> [Outgoing; 3] {
        [
            outgoing(ROBOT_TOPIC.into(), log_time, 0, &self.robot_model()),
            Outgoing { topic: GROUND_TOPIC.into(), log_time, publish_time: 0, data: self.ground.encoded().to_vec() },
            Outgoing { topic: ROBOT_DESCRIPTION_TOPIC.into(), log_time, publish_time: 0, data: self.robot_description.clone() },
        ]
    }

    /// The robot's URDF (what `/robot_description` carries).
    pub fn urdf(&self) -> &str {
        &self.urdf
    }

    /// world -> body from the ground truth; every joint of the robot model from the sensed
    /// joint angles.
    fn frame_transforms(&self, tick: &TickMessages, log_time: u64) -> FrameTransforms {
        let timestamp = Some(Timestamp::new((log_time / 1_000_000_000) as u32, (log_time % 1_000_000_000) as u32));
        let frame = |parent: &str, child: &str, (translation, rotation): (FoxVector3, Quaternion)| FrameTransform {
            timestamp,
            parent_frame_id: parent.into(),
            child_frame_id: child.into(),
            translation: Some(translation),
            rotation: Some(rotation),
        };
        let [x, y, z] = tick.body_state.position;
        let [qx, qy, qz, qw] = tick.body_state.orientation;
        let mut transforms = vec![frame("world", BASE_LINK, (FoxVector3 { x, y, z }, Quaternion { x: qx, y: qy, z: qz, w: qw }))];
        let angles = tick.sensors.map(|s| s.joint_angle);
        for (joint, transform) in self.model.joint_transforms(&angles) {
            transforms.push(frame(&joint.parent, &joint.child, split(&transform)));
        }
        FrameTransforms { transforms }
    }

    /// The robot model's shapes, each attached to its link's frame.
    fn robot_model(&self) -> SceneUpdate {
        let entities = self
            .model
            .links
            .iter()
            .map(|link| {
                let mut entity = SceneEntity {
                    frame_id: link.name.clone(),
                    id: link.name.clone(),
                    // Follow the frame as it moves (the default pins the entity where the frame was).
                    frame_locked: true,
                    ..SceneEntity::default()
                };
                for part in &link.parts {
                    let [r, g, b] = part.colour.rgb;
                    let color = Some(Color { r, g, b, a: 1.0 });
                    match part.shape {
                        Shape::Box { size: [x, y, z], centre } => {
                            entity.cubes.push(CubePrimitive { pose: Some(at(centre)), size: Some(FoxVector3 { x, y, z }), color })
                        }
                        Shape::Sphere { radius } => {
                            let d = 2.0 * radius;
                            entity.spheres.push(SpherePrimitive {
                                pose: Some(at([0.0; 3])),
                                size: Some(FoxVector3 { x: d, y: d, z: d }),
                                color,
                            })
                        }
                    }
                }
                entity
            })
            .collect();
        SceneUpdate { deletions: Vec::new(), entities }
    }
}

fn at([x, y, z]: [f64; 3]) -> Pose {
    Pose { position: Some(FoxVector3 { x, y, z }), orientation: Some(Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 }) }
}

fn split(frame: &Matrix4<f64>) -> (FoxVector3, Quaternion) {
    let rotation = Rotation3::from_matrix_unchecked(frame.fixed_view::<3, 3>(0, 0).into_owned());
    let q = UnitQuaternion::from_rotation_matrix(&rotation);
    (FoxVector3 { x: frame[(0, 3)], y: frame[(1, 3)], z: frame[(2, 3)] }, Quaternion { x: q.i, y: q.j, z: q.k, w: q.w })
}

#[cfg(test)]
mod tests {
    use super::*;
    use foxglove::prost_types::FileDescriptorSet;
    use prost::Message;
    use serde_json::Value;

    const LAYOUT: &str = include_str!("../../../assets/foxglove/hexapod-layout.json");

    /// Every message path in the layout (`/topic.field[index]...`) and every topic it shows.
    fn layout_paths(value: &Value, out: &mut Vec<String>) {
        match value {
            Value::Object(map) => {
                for (key, v) in map {
                    match (key.as_str(), v) {
                        ("value" | "topicPath", Value::String(path)) => out.push(path.clone()),
                        ("topics", Value::Object(topics)) => out.extend(topics.keys().cloned()),
                        _ => layout_paths(v, out),
                    }
                }
            }
            Value::Array(items) => items.iter().for_each(|v| layout_paths(v, out)),
            _ => {}
        }
    }

    fn top_level_fields(schema: &Schema) -> Vec<String> {
        let set = FileDescriptorSet::decode(schema.data.as_ref()).unwrap();
        let message = schema.name.rsplit('.').next().unwrap();
        set.file
            .iter()
            .flat_map(|f| &f.message_type)
            .filter(|m| m.name.as_deref() == Some(message))
            .flat_map(|m| m.field.iter().filter_map(|f| f.name.clone()))
            .collect()
    }

    #[test]
    fn the_foxglove_layout_names_only_channels_and_fields_that_exist() {
        let layout: Value = serde_json::from_str(LAYOUT).expect("the layout is JSON");
        let mut paths = Vec::new();
        layout_paths(&layout["configById"], &mut paths);
        assert!(paths.len() >= 20, "{paths:?}");
        let channels = all_channels();
        for path in paths {
            let channel = channels
                .iter()
                .filter(|c| path == c.topic || path.starts_with(&format!("{}.", c.topic)))
                .max_by_key(|c| c.topic.len())
                .unwrap_or_else(|| panic!("{path}: no such channel"));
            if let Some(rest) = path.strip_prefix(&format!("{}.", channel.topic)) {
                let field = rest.split(['.', '[']).next().unwrap();
                assert!(
                    top_level_fields(&channel.schema).iter().any(|f| f == field),
                    "{path}: {} has no field {field}",
                    channel.schema.name
                );
            }
        }
    }

    #[test]
    fn frames_form_one_tree_rooted_at_world_and_the_model_hangs_on_them() {
        let robot = RobotDescription::default_robot();
        let encoder = TickEncoder::new(&robot, &Terrain::flat());
        let tick = TickMessages::at_rest(0);
        let transforms = encoder.frame_transforms(&tick, 0).transforms;
        let parents: std::collections::BTreeMap<&str, &str> =
            transforms.iter().map(|t| (t.child_frame_id.as_str(), t.parent_frame_id.as_str())).collect();
        assert_eq!(parents.len(), transforms.len(), "a frame has two parents");
        for &frame in parents.keys() {
            let mut at = frame;
            for _ in 0..=parents.len() {
                match parents.get(at) {
                    Some(parent) => at = parent,
                    None => break,
                }
            }
            assert_eq!(at, "world", "{frame} does not lead to world");
        }
        for entity in encoder.robot_model().entities {
            assert!(parents.contains_key(entity.frame_id.as_str()), "{} hangs on unknown frame {}", entity.id, entity.frame_id);
            assert!(entity.frame_locked, "{} does not follow its frame", entity.id);
        }
    }
}

//! The live view: a run served to Foxglove over the `foxglove` crate's WebSocket server,
//! with the same channels as the recording (`channels`). The server listens on a loopback
//! port behind `live_front`, which listens on the user's address and lets clients in under
//! either name of the protocol (`foxglove.sdk.v1`, `foxglove.websocket.v1`).
//!
//! It never holds the run up: with no client subscribed to any channel a tick costs one
//! check and nothing is encoded; messages for a client go into that client's bounded queue
//! (the SDK's, [`BACKLOG`] messages), which drops its oldest entries when the client is slow,
//! and the server's own threads send them.

use std::collections::BTreeMap;
use std::net::SocketAddr;
use std::sync::Arc;

use foxglove::{Context, PartialMetadata, RawChannel, WebSocketServerHandle};
use schemas::RobotDescription;

use crate::observe::channels::{Outgoing, TickEncoder, all_channels};
use crate::observe::live_front::LiveFront;
use crate::tick::TickMessages;
use physics_agent::Terrain;

/// Why the live view could not start.
#[derive(Debug, thiserror::Error)]
pub enum LiveError {
    #[error("live view channel {topic}: {source}")]
    Channel { topic: String, source: foxglove::FoxgloveError },
    /// The address is taken or not ours (bad input).
    #[error("--foxglove {address}: cannot serve the live view: {source}")]
    Listen { address: SocketAddr, source: std::io::Error },
    /// The server behind the front could not start on a loopback port.
    #[error("cannot start the live view's server: {0}")]
    Serve(foxglove::FoxgloveError),
}

impl LiveError {
    /// An address that cannot be served is the user's to change.
    pub fn is_bad_input(&self) -> bool {
        matches!(self, LiveError::Listen { .. })
    }
}

/// The address `--foxglove` serves on without one given: Foxglove's default.
pub const DEFAULT_ADDRESS: &str = "127.0.0.1:8765";

/// Messages queued per client before the oldest are dropped: a few seconds of all channels.
pub const BACKLOG: usize = 16_384;

/// A client that connects late still gets the robot model and the ground: they are sent
/// again this often (s of simulation time).
const MODEL_EVERY_S: f64 = 1.0;

pub struct LiveView {
    /// Keeps the channels' context (and so the server's sink) alive.
    _context: Arc<Context>,
    server: Option<WebSocketServerHandle>,
    /// Where clients connect (in front of the server).
    front: Option<LiveFront>,
    address: SocketAddr,
    channels: BTreeMap<String, Arc<RawChannel>>,
    encoder: TickEncoder,
    next_model_tick: u64,
    model_every_ticks: u64,
    /// Messages handed to the server for its clients.
    sent: u64,
}

impl std::fmt::Debug for LiveView {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LiveView").field("address", &self.address()).finish_non_exhaustive()
    }
}

impl LiveView {
    /// Listen on `address` (port 0: any free port, see [`LiveView::address`]).
    pub fn start(address: SocketAddr, robot: &RobotDescription, terrain: &Terrain) -> Result<LiveView, LiveError> {
        let context = Context::new();
        let mut channels = BTreeMap::new();
        for channel in all_channels() {
            let raw = context
                .channel_builder(channel.topic.clone())
                .message_encoding(channel.message_encoding)
                .schema(channel.schema)
                .build_raw()
                .map_err(|source| LiveError::Channel { topic: channel.topic.clone(), source })?;
            channels.insert(channel.topic, raw);
        }
        // The user's address first: a taken one is refused before anything else starts.
        let listener = std::net::TcpListener::bind(address).map_err(|source| LiveError::Listen { address, source })?;
        let server = context
            .websocket_server()
            .name(format!("hexapod {}", env!("CARGO_PKG_VERSION")))
            .bind("127.0.0.1", 0)
            .message_backlog_size(BACKLOG)
            .start_blocking()
            .map_err(LiveError::Serve)?;
        let front = LiveFront::start(listener, SocketAddr::from(([127, 0, 0, 1], server.port())))
            .map_err(|source| LiveError::Listen { address, source })?;
        let model_every_ticks = ((MODEL_EVERY_S / robot.physics.control_period).round() as u64).max(1);
        Ok(LiveView {
            _context: context,
            server: Some(server),
            address: front.address(),
            front: Some(front),
            channels,
            encoder: TickEncoder::new(robot, terrain),
            next_model_tick: 0,
            model_every_ticks,
            sent: 0,
        })
    }

    /// Where the server listens (with the port it got, if asked for port 0).
    pub fn address(&self) -> SocketAddr {
        self.address
    }

    /// Whether any client subscribed to any channel.
    pub fn has_subscribers(&self) -> bool {
        self.channels.values().any(|c| c.has_sinks())
    }

    /// Serve one tick to the subscribed clients.
    pub fn publish(&mut self, tick: &TickMessages) {
        if !self.has_subscribers() {
            return;
        }
        if tick.tick >= self.next_model_tick {
            self.next_model_tick = tick.tick + self.model_every_ticks;
            for message in self.encoder.scene(self.encoder.log_time(tick.tick)) {
                self.send(&message);
            }
        }
        for message in self.encoder.tick(tick) {
            self.send(&message);
        }
    }

    fn send(&mut self, message: &Outgoing) {
        let channel = &self.channels[&message.topic];
        if channel.has_sinks() {
            channel.log_with_meta(&message.data, PartialMetadata { log_time: Some(message.log_time) });
            self.sent += 1;
        }
    }

    /// Messages handed to the server so far (each once, whatever the number of clients).
    pub fn sent(&self) -> u64 {
        self.sent
    }

    /// Stop serving: clients see the server close.
    pub fn stop(&mut self) {
        self.front.take();
        if let Some(server) = self.server.take() {
            server.stop().detach_all();
        }
        for channel in self.channels.values() {
            channel.close();
        }
    }
}

impl Drop for LiveView {
    fn drop(&mut self) {
        self.stop();
    }
}

//! What the live view costs a lockstep run: the same multi-process run (seed, robot,
//! duration) three ways, repeated in turn in one invocation: without the live view, serving
//! it with no client connected, and serving one client that subscribes to every channel and
//! reads everything (a WebSocket client in this process, speaking Foxglove's protocol as
//! the app does). Wall time of the whole run, start-up included; medians over the repeats.

use std::net::{SocketAddr, TcpStream};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use schemas::Clock;
use serde::Serialize;
use serde_json::{Value, json};
use tungstenite::client::IntoClientRequest;
use tungstenite::http::HeaderValue;
use tungstenite::stream::MaybeTlsStream;
use tungstenite::{Message, WebSocket};

use crate::bench::BenchError;
use crate::observe::live::LiveView;
use crate::run::multi_process;
use crate::run::setup::RunSetup;
use crate::run::stop::StopRequest;

#[derive(Debug, Clone, Serialize)]
pub struct LiveCost {
    pub sim_time_s: f64,
    pub repeats: usize,
    /// Wall time of each run (s), per configuration, in the order they ran.
    pub without_live_view_s: Vec<f64>,
    pub no_client_s: Vec<f64>,
    pub one_client_s: Vec<f64>,
    /// Median wall time relative to the median without the live view, minus one.
    pub no_client_slowdown: f64,
    pub one_client_slowdown: f64,
    /// Messages the client received per run (median), and what the live view sent (last run).
    pub client_messages: u64,
    pub run_messages: u64,
}

#[derive(Debug, Clone, Copy, PartialEq)]
enum Serving {
    Off,
    NoClient,
    OneClient,
}

/// Run `setup` for `ticks` in each configuration, `repeats` times in turn.
pub fn measure(
    setup: &RunSetup,
    ticks: u64,
    repeats: usize,
    stop: &StopRequest,
    mut progress: impl FnMut(&str),
) -> Result<LiveCost, BenchError> {
    let mut walls: [Vec<f64>; 3] = Default::default();
    let (mut received, mut published) = (Vec::new(), 0);
    for repeat in 1..=repeats {
        for (slot, serving) in [Serving::Off, Serving::NoClient, Serving::OneClient].into_iter().enumerate() {
            progress(&format!("repeat {repeat}/{repeats}: {serving:?}"));
            let (wall, got, sent) = one_run(setup, ticks, serving, stop)?;
            walls[slot].push(wall);
            if serving == Serving::OneClient {
                received.push(got);
                published = sent;
            }
        }
    }
    let median = |values: &[f64]| {
        let mut sorted = values.to_vec();
        sorted.sort_by(f64::total_cmp);
        sorted[sorted.len() / 2]
    };
    received.sort_unstable();
    let [off, idle, client] = walls;
    Ok(LiveCost {
        sim_time_s: ticks as f64 * setup.robot.physics.control_period,
        repeats,
        no_client_slowdown: median(&idle) / median(&off) - 1.0,
        one_client_slowdown: median(&client) / median(&off) - 1.0,
        without_live_view_s: off,
        no_client_s: idle,
        one_client_s: client,
        client_messages: received[received.len() / 2],
        run_messages: published,
    })
}

/// One run: its wall time, the messages the client received and the messages published.
fn one_run(setup: &RunSetup, ticks: u64, serving: Serving, stop: &StopRequest) -> Result<(f64, u64, u64), BenchError> {
    let mut live = match serving {
        Serving::Off => None,
        _ => Some(LiveView::start(SocketAddr::from(([127, 0, 0, 1], 0)), &setup.robot, &setup.terrain)?),
    };
    let client = match (&live, serving) {
        (Some(view), Serving::OneClient) => {
            let client = spawn_client(view.address())?;
            let started = Instant::now();
            while !view.has_subscribers() {
                if started.elapsed() > Duration::from_secs(10) {
                    return Err(BenchError::Client("did not subscribe within 10 s".into()));
                }
                std::thread::sleep(Duration::from_millis(10));
            }
            Some(client)
        }
        _ => None,
    };
    let started = Instant::now();
    multi_process::run(setup, Clock::Lockstep, ticks, stop, |tick| {
        if let Some(live) = live.as_mut() {
            live.publish(tick);
        }
    })?
    .completed()?;
    let wall = started.elapsed().as_secs_f64();
    let published = live.as_ref().map_or(0, LiveView::sent);
    if let Some(view) = live.as_mut() {
        view.stop();
    }
    let received = match client {
        Some(client) => client.join().map_err(|_| BenchError::Client("panicked".into()))??,
        None => 0,
    };
    Ok((wall, received, published))
}

/// A client that subscribes to every channel and counts the messages it reads until the
/// server closes the connection.
fn spawn_client(address: SocketAddr) -> Result<JoinHandle<Result<u64, BenchError>>, BenchError> {
    let mut request = format!("ws://{address}").into_client_request().map_err(|e| BenchError::Client(e.to_string()))?;
    request.headers_mut().insert("Sec-WebSocket-Protocol", HeaderValue::from_static("foxglove.sdk.v1"));
    let (mut socket, _) = tungstenite::connect(request).map_err(|e| BenchError::Client(format!("cannot connect: {e}")))?;
    Ok(std::thread::spawn(move || {
        subscribe_to_all(&mut socket)?;
        let mut count = 0;
        loop {
            match socket.read() {
                Ok(Message::Binary(_)) => count += 1,
                Ok(_) => {}
                Err(_) => return Ok(count),
            }
        }
    }))
}

fn subscribe_to_all(socket: &mut WebSocket<MaybeTlsStream<TcpStream>>) -> Result<(), BenchError> {
    let failed = |e: &dyn std::fmt::Display| BenchError::Client(format!("cannot subscribe: {e}"));
    loop {
        let message = socket.read().map_err(|e| failed(&e))?;
        let Message::Text(text) = message else { continue };
        let message: Value = serde_json::from_str(&text).map_err(|e| failed(&e))?;
        if message["op"] == "advertise" {
            let channels = message["channels"].as_array().cloned().unwrap_or_default();
            let subscriptions: Vec<Value> = channels.iter().enumerate().map(|(id, c)| json!({"id": id, "channelId": c["id"]})).collect();
            let request = json!({"op": "subscribe", "subscriptions": subscriptions}).to_string();
            return socket.send(Message::text(request)).map_err(|e| failed(&e));
        }
    }
}

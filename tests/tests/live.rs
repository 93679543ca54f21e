//! `hexapod run --foxglove`: the run served live to a Foxglove client over WebSocket.

mod support;

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader};
use std::net::TcpStream;
use std::process::{Child, Stdio};
use std::time::{Duration, Instant};

use runtime::wire::WireMessage;
use schemas::{LegId, LegState};
use serde_json::{Value, json};
use support::{hexapod, run_summary, scratch};
use tungstenite::client::IntoClientRequest;
use tungstenite::http::HeaderValue;
use tungstenite::stream::MaybeTlsStream;
use tungstenite::{Message, WebSocket};

type Client = WebSocket<MaybeTlsStream<TcpStream>>;

/// Start a run with the live view on a free port; returns it and the address it printed.
fn start_live_run(args: &[&str]) -> (Child, String) {
    let mut child = hexapod().args(args).args(["--foxglove", "127.0.0.1:0"]).stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap();
    let mut lines = BufReader::new(child.stderr.take().unwrap()).lines();
    let address = loop {
        let line = lines.next().expect("the run prints the live view's address").unwrap();
        if let Some(rest) = line.strip_prefix("live view on ") {
            break rest.split_whitespace().next().unwrap().to_string();
        }
    };
    // Keep draining stderr so the run never blocks on a full pipe.
    std::thread::spawn(move || lines.for_each(drop));
    (child, address)
}

fn connect(address: &str) -> Client {
    let mut request = address.into_client_request().unwrap();
    request.headers_mut().insert("Sec-WebSocket-Protocol", HeaderValue::from_static("foxglove.sdk.v1"));
    let (mut client, response) = tungstenite::connect(request).expect("the live view accepts a WebSocket client");
    assert_eq!(response.headers()["Sec-WebSocket-Protocol"], "foxglove.sdk.v1");
    if let MaybeTlsStream::Plain(stream) = client.get_mut() {
        stream.set_read_timeout(Some(Duration::from_secs(30))).unwrap();
    }
    client
}

/// Read until the server has advertised `topics`; returns channel id by topic.
fn advertised(client: &mut Client, topics: &[&str]) -> BTreeMap<String, u64> {
    let mut channels = BTreeMap::new();
    while !topics.iter().all(|t| channels.contains_key(*t)) {
        if let Message::Text(text) = client.read().unwrap() {
            let message: Value = serde_json::from_str(&text).unwrap();
            if message["op"] == "advertise" {
                for channel in message["channels"].as_array().unwrap() {
                    if channel["topic"] == "/leg/L1/state" {
                        assert_eq!(channel["schemaName"], "hexapod.LegState");
                        assert_eq!(channel["encoding"], "protobuf");
                    }
                    channels.insert(channel["topic"].as_str().unwrap().to_string(), channel["id"].as_u64().unwrap());
                }
            }
        }
    }
    channels
}

/// Wait for a run to end by itself (within `limit`) and check it succeeded.
fn finishes(mut run: Child, limit: Duration) {
    let started = Instant::now();
    loop {
        if let Some(status) = run.try_wait().unwrap() {
            assert!(status.success(), "the run failed: {status}");
            return;
        }
        if started.elapsed() > limit {
            run.kill().unwrap();
            run.wait().unwrap();
            panic!("the run did not end within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

fn subscribe(client: &mut Client, channels: &[u64]) {
    let subscriptions: Vec<Value> = channels.iter().enumerate().map(|(id, channel)| json!({"id": id, "channelId": channel})).collect();
    client.send(Message::text(json!({"op": "subscribe", "subscriptions": subscriptions}).to_string())).unwrap();
}

#[test]
fn a_foxglove_client_gets_the_channels_and_messages_of_a_live_run() {
    let dir = scratch();
    let config = support::patient_config(&dir);
    let (run, address) = start_live_run(&["run", "--duration", "8", "--init", "random", "--config", config.to_str().unwrap()]);
    let mut client = connect(&address);
    let topics = ["/tf", "/leg/L1/state", "/robot", "/body/state"];
    let channels = advertised(&mut client, &topics);
    assert_eq!(channels.len(), 25, "{channels:?}");
    subscribe(&mut client, &topics.map(|t| channels[t]));

    let mut received = [0u32; 4];
    let mut last_time = [0u64; 4];
    let started = Instant::now();
    while received.iter().any(|&n| n < 3) {
        assert!(started.elapsed() < Duration::from_secs(60), "received {received:?}");
        let Message::Binary(frame) = client.read().unwrap() else { continue };
        // Message data: opcode 1, subscription id (u32), log time (u64), payload.
        assert_eq!(frame[0], 1);
        let subscription = u32::from_le_bytes(frame[1..5].try_into().unwrap()) as usize;
        let log_time = u64::from_le_bytes(frame[5..13].try_into().unwrap());
        let payload = &frame[13..];
        received[subscription] += 1;
        assert!(log_time >= last_time[subscription], "log times go back on {}", topics[subscription]);
        last_time[subscription] = log_time;
        if topics[subscription] == "/leg/L1/state" {
            let state = LegState::decode(payload).unwrap();
            assert_eq!(state.leg_id(), Some(LegId::L1));
            assert_eq!(state.stamp.tick as f64 * 5e6, log_time as f64, "log time is simulation time");
        }
    }
    drop(client);
    finishes(run, Duration::from_secs(120));
}

/// The npm `@foxglove/ws-protocol` client (what Lichtblick and Foxglove's older apps speak)
/// watching a live run under `subprotocol`: what it decoded.
fn watch_with_the_npm_client(subprotocol: &str) -> Value {
    let dir = scratch();
    let config = support::patient_config(&dir);
    let (run, address) = start_live_run(&["run", "--duration", "30", "--config", config.to_str().unwrap()]);
    let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/node/watch_live.js");
    let output = support::node::node(&script).args([address.as_str(), subprotocol, "60"]).output().expect("node runs");
    let watched: Value = serde_json::from_slice(&output.stdout)
        .unwrap_or_else(|e| panic!("{e}: {} {}", String::from_utf8_lossy(&output.stdout), String::from_utf8_lossy(&output.stderr)));
    assert!(output.status.success(), "the client did not get every channel: {watched:#}");
    let mut run = run;
    run.kill().unwrap();
    run.wait().unwrap();
    watched
}

fn assert_every_channel_decoded(watched: &Value, subprotocol: &str) {
    assert_eq!(watched["protocol"], subprotocol, "{watched:#}");
    let topics = watched["topics"].as_object().unwrap();
    assert_eq!(topics.len(), 25, "{topics:?}");
    for (topic, entry) in topics {
        assert!(entry["messages"].as_u64().unwrap() >= 2, "{topic}: {entry}");
        assert_eq!(entry["failures"], 0, "{topic}: {entry}");
    }
    assert_eq!(topics["/tf"]["schemaName"], "foxglove.FrameTransforms");
    assert_eq!(topics["/robot_description"]["schemaName"], "std_msgs/String");
    let urdf = hexapod().args(["config", "urdf"]).output().unwrap().stdout;
    assert_eq!(watched["robotDescription"].as_str(), std::str::from_utf8(&urdf).ok());
}

#[test]
fn the_npm_foxglove_client_decodes_every_channel_under_the_protocol_s_first_name() {
    let watched = watch_with_the_npm_client("foxglove.websocket.v1");
    assert_every_channel_decoded(&watched, "foxglove.websocket.v1");
}

#[test]
fn the_npm_foxglove_client_decodes_every_channel_under_the_sdk_name() {
    let watched = watch_with_the_npm_client("foxglove.sdk.v1");
    assert_every_channel_decoded(&watched, "foxglove.sdk.v1");
}

#[test]
fn a_client_that_never_reads_does_not_hold_the_run_up() {
    let dir = scratch();
    let config = support::patient_config(&dir);
    let args = ["run", "--duration", "12", "--config", config.to_str().unwrap()];
    // The same run without the live view: what the served one is compared with.
    let (_, plain) = run_summary(&args, &dir, "plain.json");
    let summary = dir.path().join("run.json");
    let (run, address) = start_live_run(&[&args[..], &["--summary", summary.to_str().unwrap()]].concat());
    let mut client = connect(&address);
    let channels = advertised(&mut client, &["/tf"]);
    subscribe(&mut client, &channels.values().copied().collect::<Vec<_>>());
    // The client reads nothing more: its queue fills and drops, the run goes on.
    finishes(run, Duration::from_secs(180));
    let summary: Value = serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    assert_eq!(summary["messages"]["dropped"], 0);
    assert_eq!(summary["deadline_misses"], 0);
    // The stalled client changed nothing of the run and did not stall it: the same messages,
    // and (a generous bound on a shared 2-core machine) not much slower than without it.
    assert_eq!(summary["message_digest"], plain["message_digest"]);
    let (served, alone) = (summary["wall_time_s"].as_f64().unwrap(), plain["wall_time_s"].as_f64().unwrap());
    assert!(served < 3.0 * alone + 5.0, "served {served} s against {alone} s without the live view");
    drop(client);
}

#[test]
fn with_no_client_connected_the_run_is_the_same_run() {
    let dir = scratch();
    let args = ["run", "--in-process", "--duration", "3", "--init", "random", "--seed", "2"];
    let (_, plain) = run_summary(&args, &dir, "plain.json");
    let live: Vec<&str> = args.iter().copied().chain(["--foxglove", "127.0.0.1:0"]).collect();
    let (output, served) = run_summary(&live, &dir, "live.json");
    assert!(String::from_utf8_lossy(&output.stderr).contains("live view on ws://127.0.0.1:"));
    assert_eq!(plain["message_digest"], served["message_digest"]);
    assert_eq!(plain["messages"], served["messages"]);
}

#[test]
fn a_bad_or_taken_address_is_refused_with_exit_2() {
    let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let taken = listener.local_addr().unwrap().to_string();
    for address in ["localhost", "127.0.0.1:99999", taken.as_str()] {
        let output = hexapod().args(["run", "--in-process", "--duration", "1", "--foxglove", address]).output().unwrap();
        assert_eq!(output.status.code(), Some(2), "{address}: {}", String::from_utf8_lossy(&output.stderr));
        assert!(String::from_utf8_lossy(&output.stderr).contains(address), "{address}");
    }
}

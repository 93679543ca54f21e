//! The baseline's processes: one clock fanning out to six legs, the robot's topology
//! without its work. Tick k: the clock sends each leg its sensors; a leg that has its
//! sensors sends its state to the legs that observe it, waits for the states of the legs it
//! observes (of tick k: unlike the robot's lockstep, which reads tick k-1, so that the
//! `state` hop here is a real wake-up), then sends its command; the clock waits for all six
//! commands, then waits for the next tick's due time (the rate of the robot's run).
//! Every receiver records its hops as the robot's processes do ([`runtime::latency`]).

use std::time::{Duration, Instant};

use runtime::latency::{LatencyRecorder, Series};
use schemas::{LegId, Stamp};

use super::link::{Link, LinkError, Message, Received, Wait};

/// The clock: `ticks` ticks at `rate_hz`; its histograms (`command`, `tick`).
pub fn run_clock(link: &mut dyn Link, wait: Wait, ticks: u64, rate_hz: f64) -> Result<LatencyRecorder, LinkError> {
    let mut latency = LatencyRecorder::new();
    let mut inbox: Vec<Received> = Vec::new();
    let period = Duration::from_secs_f64(1.0 / rate_hz);
    let start = Instant::now();
    for tick in 0..ticks {
        let due = start + period.mul_f64(tick as f64);
        std::thread::sleep(due.saturating_duration_since(Instant::now()));
        let published_ns = runtime::bus::monotonic_ns();
        for leg in LegId::ALL {
            link.send(Message::Sensors(leg, Stamp { tick, publish_ns: runtime::bus::monotonic_ns() }))?;
        }
        let mut answered = 0;
        while answered < LegId::COUNT {
            link.receive(wait, &mut inbox)?;
            for received in inbox.drain(..) {
                if let Message::Command(_, stamp) = received.message {
                    if stamp.tick != tick {
                        return Err(LinkError::Protocol(format!("a command of tick {} in tick {tick}", stamp.tick)));
                    }
                    latency.record_since(Series::Command, stamp.publish_ns, received.received_ns);
                    answered += 1;
                    if answered == LegId::COUNT {
                        latency.record_since(Series::Tick, published_ns, received.received_ns);
                    }
                }
            }
        }
    }
    Ok(latency)
}

/// One leg: `ticks` ticks; its histograms (`sensors`, `state`, `reaction`). Its sensors
/// and its neighbours' states of a tick come in any order; nothing of the next tick can
/// come before this leg's command (the clock waits for it).
pub fn run_leg(link: &mut dyn Link, leg: LegId, wait: Wait, ticks: u64) -> Result<LatencyRecorder, LinkError> {
    let mut latency = LatencyRecorder::new();
    let observed = leg.observed_legs();
    let mut inbox: Vec<Received> = Vec::new();
    for tick in 0..ticks {
        let (mut sensed_ns, mut states, mut state_sent) = (None, 0, false);
        loop {
            if sensed_ns.is_some() && !state_sent {
                link.send(Message::State(leg, Stamp { tick, publish_ns: runtime::bus::monotonic_ns() }))?;
                state_sent = true;
            }
            if state_sent && states == observed.len() {
                break;
            }
            link.receive(wait, &mut inbox)?;
            for received in inbox.drain(..) {
                match received.message {
                    Message::Sensors(_, stamp) if stamp.tick == tick => {
                        latency.record_since(Series::Sensors, stamp.publish_ns, received.received_ns);
                        sensed_ns = Some(received.received_ns);
                    }
                    Message::State(from, stamp) if stamp.tick == tick && observed.contains(&from) => {
                        latency.record_since(Series::State, stamp.publish_ns, received.received_ns);
                        states += 1;
                    }
                    other => return Err(LinkError::Protocol(format!("{leg} in tick {tick} received {other:?}"))),
                }
            }
        }
        let publish_ns = runtime::bus::monotonic_ns();
        link.send(Message::Command(leg, Stamp { tick, publish_ns }))?;
        latency.record_since(Series::Reaction, sensed_ns.expect("its state is sent only once it has sensed"), publish_ns);
    }
    Ok(latency)
}

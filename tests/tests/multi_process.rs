//! The multi-process runtime end to end: `hexapod run` launches the real agent processes on
//! a private iceoryx2 namespace. Each test checks that nothing is left behind.

mod support;

use std::process::Stdio;

use support::*;

const RUN: &[&str] = &["run", "--gait", "free", "--init", "random", "--duration", "3", "--seed", "5"];

#[test]
fn multi_process_equals_in_process_bit_for_bit() {
    let dir = scratch();
    let config = patient_config(&dir);
    let mut multi_args = RUN.to_vec();
    multi_args.extend(["--config", config.to_str().unwrap()]);
    let (_, multi) = run_summary(&multi_args, &dir, "multi.json");
    let mut in_process_args = RUN.to_vec();
    in_process_args.push("--in-process");
    let (_, single) = run_summary(&in_process_args, &dir, "single.json");
    assert_eq!(multi["mode"], "multi-process");
    assert_eq!(single["mode"], "in-process");
    assert_eq!(multi["message_digest"], single["message_digest"], "the runs exchanged different messages");
    assert_eq!(multi["final_body_pose"], single["final_body_pose"]);
    assert_eq!(multi["messages"]["dropped"], 0);
    assert_eq!(multi["messages"]["total"], 600 * 20);
    assert_eq!(multi["deadline_misses"], 0);
    // Latency is measured in-band from the publish times; the in-process run has none.
    let reaction = &multi["leg_reaction_time"];
    assert!(reaction["p50_us"].as_f64().unwrap() > 0.0 && reaction["p99_us"].as_f64() >= reaction["p50_us"].as_f64());
    assert!(single["leg_reaction_time"].is_null());
    let pids = pids_of(&multi);
    assert_eq!(pids.len(), 8, "physics, body and six legs");
    assert_nothing_left(&pids);
}

/// The overlapped tick schedule (physics steps with the previous tick's commands while the
/// agents compute) is a different walk, and multi-process is still the in-process run.
#[test]
fn with_the_overlapped_schedule_multi_process_equals_in_process_bit_for_bit() {
    let dir = scratch();
    let config = patient_config(&dir);
    let run = [RUN, &["--tick-schedule", "overlapped"]].concat();
    let (_, multi) = run_summary(&[&run[..], &["--config", config.to_str().unwrap()]].concat(), &dir, "multi.json");
    let (_, single) = run_summary(&[&run[..], &["--in-process"]].concat(), &dir, "single.json");
    let (_, serial) = run_summary(&[RUN, &["--in-process"]].concat(), &dir, "serial.json");
    assert_eq!(multi["tick_schedule"], "overlapped");
    assert_eq!(multi["message_digest"], single["message_digest"], "the runs exchanged different messages");
    assert_eq!(multi["final_body_pose"], single["final_body_pose"]);
    assert_ne!(single["message_digest"], serial["message_digest"], "the schedule changed nothing");
    assert_eq!(multi["messages"]["dropped"], 0);
    assert_eq!(multi["deadline_misses"], 0);
    assert!(multi["distance_m"].as_f64().unwrap() > 0.15, "{multi}");
    assert_nothing_left(&pids_of(&multi));
}

/// The terrain is made from its description in the physics process: the same ground as
/// in-process, so the same walk (the front feet reach the rough slope after 1-2 s).
#[test]
fn on_a_rough_slope_multi_process_equals_in_process() {
    let dir = scratch();
    let config = patient_config(&dir);
    let run = ["run", "--duration", "4", "--terrain", "rough:0.03,0.3,1+slope:5", "--config", config.to_str().unwrap()];
    let (_, multi) = run_summary(&run, &dir, "multi.json");
    let (_, single) = run_summary(&[&run[..], &["--in-process"]].concat(), &dir, "single.json");
    assert_eq!(multi["terrain"], "rough:0.03,0.3,1+slope:5");
    assert_eq!(multi["message_digest"], single["message_digest"], "the runs exchanged different messages");
    assert_eq!(multi["final_body_pose"], single["final_body_pose"]);
    // The front feet stand on the slope: the body pitches nose up to follow it.
    assert!(multi["final_body_pose"][4].as_f64().unwrap() < -0.003, "pose {}", multi["final_body_pose"]);
    assert_nothing_left(&pids_of(&multi));
}

#[test]
fn two_runs_at_once_do_not_interfere() {
    let dir = scratch();
    let config = patient_config(&dir);
    let spawn = |seed: &str, name: &str| {
        hexapod()
            .args(["run", "--gait", "free", "--init", "random", "--duration", "2", "--seed", seed, "--config"])
            .arg(&config)
            .arg("--summary")
            .arg(dir.path().join(name))
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    };
    let (a, b) = (spawn("1", "a.json"), spawn("2", "b.json"));
    let (a_id, b_id) = (a.id(), b.id());
    let (a, b) = (a.wait_with_output().unwrap(), b.wait_with_output().unwrap());
    assert!(a.status.success(), "{}", String::from_utf8_lossy(&a.stderr));
    assert!(b.status.success(), "{}", String::from_utf8_lossy(&b.stderr));
    let read =
        |name: &str| -> serde_json::Value { serde_json::from_str(&std::fs::read_to_string(dir.path().join(name)).unwrap()).unwrap() };
    let (a, b) = (read("a.json"), read("b.json"));
    // Each equals its own in-process reference: nothing crossed over.
    for (summary, seed) in [(&a, "1"), (&b, "2")] {
        let (_, reference) = run_summary(
            &["run", "--in-process", "--gait", "free", "--init", "random", "--duration", "2", "--seed", seed],
            &dir,
            &format!("ref{seed}.json"),
        );
        assert_eq!(summary["message_digest"], reference["message_digest"], "seed {seed}");
        assert_nothing_left(&pids_of(summary));
    }
    assert!(resources_of(a_id).is_empty() && resources_of(b_id).is_empty(), "{:?} {:?}", resources_of(a_id), resources_of(b_id));
}

#[test]
fn the_realtime_clock_walks_and_counts_late_commands() {
    let dir = scratch();
    let config = patient_config(&dir);
    let (_, summary) =
        run_summary(&["run", "--clock", "realtime", "--duration", "3", "--config", config.to_str().unwrap()], &dir, "rt.json");
    assert_eq!(summary["clock"], "realtime");
    // 600 ticks x 6 legs; on a busy 2-core machine some commands are late, not most, and
    // each late one has its cause.
    let leg_misses = summary["leg_deadline_misses"].as_u64().unwrap();
    assert!(leg_misses < 1800, "{leg_misses} of 3600 leg commands late");
    assert_eq!(attributed_misses(&summary["leg_deadline_miss_causes"]), leg_misses, "{summary}");
    assert!(summary["distance_m"].as_f64().unwrap() > 0.1, "{summary}");
    assert_eq!(summary["messages"]["dropped"], 0);
    assert_nothing_left(&pids_of(&summary));
}

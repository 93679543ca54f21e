//! Faults end to end, with real signals to real processes: legs and the body killed or
//! stopped mid-walk, the supervisor restarting them, the gait going on; the restart
//! intensity; a hundred kills leaking nothing; a fault injected from a second shell.

mod support;

use std::process::Stdio;
use std::time::{Duration, Instant};

use support::*;

/// The fields of a summary that must be equal between two runs of the same seed and fault
/// schedule (wall-clock measurements and pids left out).
fn deterministic(summary: &serde_json::Value) -> serde_json::Value {
    let restarts: Vec<serde_json::Value> = summary["restarts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| serde_json::json!([r["leg"], r["fault"], r["outcome"], r["at_s"], r["down_s"], r["reconverged_after_s"]]))
        .collect();
    serde_json::json!({
        "digest": summary["message_digest"],
        "pose": summary["final_body_pose"],
        "distance": summary["distance_m"],
        "messages": summary["messages"],
        "deadline_misses": summary["deadline_misses"],
        "restarts": restarts,
    })
}

fn restarts(summary: &serde_json::Value) -> Vec<serde_json::Value> {
    summary["restarts"].as_array().unwrap().clone()
}

#[test]
fn killing_each_leg_once_the_robot_walks_on_and_heals() {
    let dir = scratch();
    let config = patient_config(&dir);
    let walk = [
        "run",
        "--gait",
        "free",
        "--init",
        "random",
        "--seed",
        "3",
        "--stride",
        "0.1",
        "--duration",
        "30",
        "--config",
        config.to_str().unwrap(),
    ];
    let kills = ["kill:L1@3", "kill:R2@7.5", "kill:L3@12", "kill:R1@16.5", "kill:L2@21", "kill:R3@25.5"];
    let mut faulted_args = walk.to_vec();
    for kill in &kills {
        faulted_args.extend(["--fault", kill]);
    }
    let (output, faulted) = run_summary(&faulted_args, &dir, "faulted.json");
    let mut reference_args = walk.to_vec();
    reference_args.push("--in-process");
    let (_, reference) = run_summary(&reference_args, &dir, "reference.json");

    assert_eq!(faulted["body_ground_contact"], false, "{faulted}");
    let height = faulted["min_body_height_m"].as_f64().unwrap();
    let reference_height = reference["min_body_height_m"].as_f64().unwrap();
    assert!(height >= 0.7 * reference_height, "body down to {height} m (without faults {reference_height} m)");
    let distance = faulted["distance_m"].as_f64().unwrap();
    let reference_distance = reference["distance_m"].as_f64().unwrap();
    assert!(distance >= 0.8 * reference_distance, "walked {distance} m (without faults {reference_distance} m)");
    let restarts = restarts(&faulted);
    assert_eq!(restarts.len(), 6, "{restarts:?}");
    for (restart, kill) in restarts.iter().zip(kills) {
        assert_eq!(restart["fault"], "kill");
        assert_eq!(restart["outcome"], "restarted", "{restart}");
        assert!(kill.contains(restart["leg"].as_str().unwrap()), "{restart} for {kill}");
        assert!((restart["down_s"].as_f64().unwrap() - 0.25).abs() < 1e-9, "{restart}");
        let detected = restart["detected_after_ms"].as_f64().unwrap();
        let restarted = restart["restarted_after_ms"].as_f64().unwrap();
        assert!(0.0 <= detected && detected <= restarted, "{restart}");
    }
    // Every leg is in its second incarnation; the table shows every fault.
    let table = String::from_utf8_lossy(&output.stdout);
    assert_eq!(table.matches("kill ").count(), 6, "{table}");
    assert_nothing_left(&pids_of(&faulted));
}

#[test]
fn a_long_stop_is_a_hang_and_a_short_one_only_a_delay() {
    let dir = scratch();
    let config = robot_config(&dir, "deadline.toml", &[("hang_deadline = 0.05", "hang_deadline = 0.5")]);
    let (output, summary) = run_summary(
        &["run", "--duration", "5", "--config", config.to_str().unwrap(), "--fault", "stop:R1@1.5+1.5", "--fault", "stop:L2@3+0.05"],
        &dir,
        "stops.json",
    );
    let restarts = restarts(&summary);
    assert_eq!(restarts.len(), 2, "{restarts:?}");
    let (long, short) = (&restarts[0], &restarts[1]);
    assert_eq!((long["leg"].as_str(), long["fault"].as_str(), long["outcome"].as_str()), (Some("R1"), Some("stop"), Some("restarted")));
    let detected = long["detected_after_ms"].as_f64().unwrap();
    assert!((500.0..1500.0).contains(&detected), "a hang is found at the deadline, not before: {long}");
    assert_eq!((short["leg"].as_str(), short["outcome"].as_str()), (Some("L2"), Some("delay")));
    assert_eq!(short["down_s"], 0.0);
    assert_eq!(summary["deadline_misses"], 1, "only the long stop missed the deadline");
    assert!(String::from_utf8_lossy(&output.stdout).contains("only a delay"));
    assert_nothing_left(&pids_of(&summary));
}

/// A walk from a random start with a leg killed, the body killed and a leg stopped past the
/// hang deadline (0.5 s here, so that a loaded test machine does not add hangs).
fn faulted_walk(config: &std::path::Path) -> Vec<String> {
    let args = ["run", "--init", "random", "--seed", "7", "--duration", "4", "--config", config.to_str().unwrap()];
    let faults = ["--fault", "kill:L2@1", "--fault", "kill:body@1.8", "--fault", "stop:R3@2.5+1.5"];
    args.iter().chain(&faults).map(|a| a.to_string()).collect()
}

/// Each fault of the faulted walk healed as it should: the kills and the stop past the 0.5 s
/// deadline restarted.
const FAULTED_WALK_HEALED: [(&str, &str, &str); 3] =
    [("L2", "kill", "restarted"), ("body", "kill", "restarted"), ("R3", "stop", "restarted")];

/// Each restart's agent, fault and outcome.
fn healed(summary: &serde_json::Value) -> Vec<(&str, &str, &str)> {
    summary["restarts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| (r["leg"].as_str().unwrap(), r["fault"].as_str().unwrap(), r["outcome"].as_str().unwrap()))
        .collect()
}

#[test]
fn a_faulted_lockstep_run_is_the_same_every_time_and_in_process() {
    let dir = scratch();
    let config = robot_config(&dir, "deadline.toml", &[("hang_deadline = 0.05", "hang_deadline = 0.5")]);
    let walk = faulted_walk(&config);
    let args: Vec<&str> = walk.iter().map(String::as_str).collect();
    let (_, first) = run_summary(&args, &dir, "first.json");
    let (_, second) = run_summary(&args, &dir, "second.json");
    let mut in_process_args = args.to_vec();
    in_process_args.push("--in-process");
    let (_, reference) = run_summary(&in_process_args, &dir, "in-process.json");
    assert_eq!(healed(&first), FAULTED_WALK_HEALED, "{first}");
    // And the robot walked through them (0.1 m/s for 4 s from a random start).
    assert!(first["distance_m"].as_f64().unwrap() > 0.25, "{first}");
    assert_eq!(deterministic(&first), deterministic(&second));
    assert_eq!(deterministic(&first), deterministic(&reference));
    assert_eq!(first["messages"]["dropped"], 0);
}

/// A whole machine that stalls (a virtual machine paused for seconds) stalls physics and
/// the agents alike: nobody is hung, and the lockstep run is the run without the pause. The
/// pause catches physics waiting for L1 (L1 stops first, the rest of the run a moment
/// later), and L1 resumes last, so physics finds L1's answer still missing seconds of wall
/// time after it began to wait, more than the (patient) hang deadline: only the time
/// physics ran counts.
#[test]
fn a_run_paused_as_a_whole_restarts_nobody_and_walks_as_without_the_pause() {
    use nix::sys::signal::{Signal, kill};
    use nix::unistd::Pid;

    let dir = scratch();
    let config = patient_config(&dir);
    let args = ["run", "--init", "random", "--seed", "5", "--duration", "20", "--config", config.to_str().unwrap()];
    let summary_path = dir.path().join("paused.json");
    let child = hexapod().args(args).arg("--summary").arg(&summary_path).stderr(Stdio::piped()).spawn().unwrap();
    let children = wait_for_children(child.id(), 8);
    let l1 = Pid::from_raw(children.iter().find(|(_, cmdline)| cmdline.contains("--leg L1")).unwrap().0 as i32);
    // Walking, not starting: on a loaded machine the processes exist long before tick 0.
    support::await_sim_time(child.id(), 0.5);
    kill(l1, Signal::SIGSTOP).unwrap();
    std::thread::sleep(Duration::from_millis(20));
    // The supervisor and every agent of the run as it is now (not the children listed at the
    // start: a process missing from that list would stay stopped and be found hung). Each
    // agent has a process group of its own, so the run is stopped process by process.
    let mut stopped = vec![child.id()];
    stopped.extend(support::children_of(child.id()).into_iter().map(|(pid, _)| pid));
    for &pid in &stopped {
        kill(Pid::from_raw(pid as i32), Signal::SIGSTOP).unwrap();
    }
    std::thread::sleep(Duration::from_secs(3));
    for &pid in stopped.iter().filter(|&&pid| pid != l1.as_raw() as u32) {
        kill(Pid::from_raw(pid as i32), Signal::SIGCONT).unwrap();
    }
    std::thread::sleep(Duration::from_millis(100));
    // Had physics found L1 hung, the supervisor would have killed it (the assertions say so).
    let _ = kill(l1, Signal::SIGCONT);
    let output = child.wait_with_output().unwrap();
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let paused: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&summary_path).unwrap()).unwrap();
    assert_eq!(
        restarts(&paused),
        Vec::<serde_json::Value>::new(),
        "{paused}\nstopped and continued: {stopped:?} (L1 {l1})\nstderr: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    let (_, reference) = run_summary(&[&args[..], &["--in-process"]].concat(), &dir, "in-process.json");
    assert_eq!(deterministic(&paused), deterministic(&reference));
}

#[test]
fn a_leg_hung_too_late_to_come_back_stays_down_and_the_run_ends_cleanly() {
    // Stopped at 4.9 s past the (patient, 2 s) deadline, L2 is down from that tick; its new
    // incarnation would join 0.25 s later, after the last tick. Started anyway, it once
    // waited 30 s for sensors and failed the run.
    let dir = scratch();
    let config = patient_config(&dir);
    let args = ["run", "--duration", "5", "--fault", "stop:L2@4.9+3", "--config", config.to_str().unwrap()];
    let (_, late) = run_summary(&args, &dir, "late.json");
    let (_, reference) = run_summary(&[&args[..], &["--in-process"]].concat(), &dir, "in-process.json");
    let entries = restarts(&late);
    assert_eq!(entries.len(), 1, "{late}");
    assert_eq!((&entries[0]["leg"], &entries[0]["outcome"]), (&"L2".into(), &"down".into()), "{late}");
    assert_eq!(restarts(&reference)[0]["outcome"], "down", "{reference}");
    assert_eq!(deterministic(&late), deterministic(&reference));
    assert_nothing_left(&pids_of(&late));
}

#[test]
fn with_the_overlapped_schedule_a_faulted_run_equals_in_process() {
    let dir = scratch();
    let config = robot_config(&dir, "deadline.toml", &[("hang_deadline = 0.05", "hang_deadline = 0.5")]);
    let walk = faulted_walk(&config);
    let args: Vec<&str> = walk.iter().map(String::as_str).chain(["--tick-schedule", "overlapped"]).collect();
    let (_, multi) = run_summary(&args, &dir, "multi.json");
    let (_, reference) = run_summary(&[&args[..], &["--in-process"]].concat(), &dir, "in-process.json");
    assert_eq!(healed(&multi), FAULTED_WALK_HEALED, "{multi}");
    assert!(multi["distance_m"].as_f64().unwrap() > 0.25, "{multi}");
    assert_eq!(deterministic(&multi), deterministic(&reference));
    assert_eq!(multi["messages"]["dropped"], 0);
    assert_nothing_left(&pids_of(&multi));
}

/// The summary of a run of `duration` s on the realtime clock with these faults; an agent
/// is hung after 40 silent periods (0.2 s): a busy machine's agent is often late, not silent.
fn realtime_run(duration: &str, faults: &[&str]) -> serde_json::Value {
    let dir = scratch();
    let config = robot_config(&dir, "realtime.toml", &[("hang_periods = 10", "hang_periods = 40")]);
    let mut args = vec!["run", "--clock", "realtime", "--duration", duration, "--config", config.to_str().unwrap()];
    for fault in faults {
        args.extend(["--fault", fault]);
    }
    run_summary(&args, &dir, "realtime.json").1
}

#[test]
fn on_the_realtime_clock_an_agent_is_down_as_long_as_its_restart_takes() {
    let summary = realtime_run("4", &["kill:L2@1", "stop:R1@2+1.0"]);
    let restarts = restarts(&summary);
    assert_eq!(restarts.len(), 2, "{restarts:?}");
    for restart in &restarts {
        assert_eq!(restart["outcome"], "restarted", "{restart}");
        // Down for as long as the restart really took: more than a tick, far less than a second.
        let down = restart["down_s"].as_f64().unwrap();
        assert!(down > 0.0 && down < 1.0, "{restart}");
    }
    // A stop is found by silence (40 ticks, which can run shorter than 5 ms while physics
    // catches up), a kill by the reap at once.
    assert!(restarts[1]["detected_after_ms"].as_f64().unwrap() >= 100.0, "{}", restarts[1]);
    assert!(restarts[0]["detected_after_ms"].as_f64().unwrap() < 100.0, "{}", restarts[0]);
    // The stopped leg's silent ticks before it was found hung are its misses, down (also
    // those physics started late: the silence explains them): at least the 40 of the
    // silence that made it hung. Every leg miss has its cause.
    let causes = &summary["leg_deadline_miss_causes"];
    assert_eq!(support::attributed_misses(causes), summary["leg_deadline_misses"].as_u64().unwrap(), "{summary}");
    assert!(causes["agent_down"].as_u64().unwrap() >= 40, "{causes}");
    assert_eq!(summary["messages"]["dropped"], 0);
    assert_nothing_left(&pids_of(&summary));
}

#[test]
fn on_the_realtime_clock_a_leg_killed_before_it_answered_its_last_ticks_stalls_no_tick() {
    // L2 is stopped for 40 ms (8 ticks, too short to be hung) and killed 20 ms in, so it
    // never answered the ticks since the stop. Down from the kill's tick, those ticks would
    // wait for its messages forever and the run would stall (as it once did in CI, with a
    // leg that was only late).
    let summary = realtime_run("2", &["stop:L2@0.8+0.04", "kill:L2@0.82"]);
    let kill = &restarts(&summary)[1];
    assert_eq!((&kill["fault"], &kill["outcome"]), (&"kill".into(), &"restarted".into()), "{kill}");
    assert_eq!(summary["messages"]["dropped"], 0);
    assert_nothing_left(&pids_of(&summary));
}

#[test]
fn exceeding_the_restart_intensity_stops_the_run_cleanly() {
    let dir = scratch();
    let config =
        robot_config(&dir, "strict.toml", &[("max_restarts = 10", "max_restarts = 2"), ("hang_deadline = 0.05", "hang_deadline = 2.0")]);
    let child = hexapod()
        .args(["run", "--duration", "5", "--config"])
        .arg(&config)
        .args(["--fault", "kill:L1@1", "--fault", "kill:R2@1.5", "--fault", "kill:L3@2"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let supervisor = child.id();
    let agents = wait_for_children(supervisor, 8);
    let output = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("restart intensity exceeded") && stderr.contains("L3") && stderr.contains("at most 2"), "{stderr}");
    std::thread::sleep(Duration::from_millis(200));
    assert_nothing_left(&agents.iter().map(|(p, _)| u64::from(*p)).collect::<Vec<_>>());
    assert!(resources_of(supervisor).is_empty(), "{:?}", resources_of(supervisor));
}

/// A lost leg is never restarted and the others walk on, the multi-process run equal to the
/// in-process one bit for bit: R3 lost by a `lose:` fault, L2 by its fourth kill within
/// the window (`supervision.agent_max_restarts` = 3).
#[test]
fn lost_legs_are_not_restarted_and_both_runners_agree() {
    let dir = scratch();
    let config = patient_config(&dir);
    let mut args = vec!["run", "--duration", "5", "--config", config.to_str().unwrap()];
    for fault in ["lose:R3@2", "kill:L2@1", "kill:L2@1.5", "kill:L2@2.5", "kill:L2@3"] {
        args.extend(["--fault", fault]);
    }
    let (_, multi) = run_summary(&args, &dir, "multi.json");
    args.push("--in-process");
    let (_, single) = run_summary(&args, &dir, "single.json");
    assert_eq!(deterministic(&multi), deterministic(&single));
    let lost = serde_json::json!([{"leg": "R3", "at_s": 2.0, "why": "lose"}, {"leg": "L2", "at_s": 3.0, "why": "agent_restart_intensity"}]);
    assert_eq!(multi["lost_legs"], lost);
    assert_eq!(multi["stopped_by"], "end");
    let outcomes: Vec<_> = restarts(&multi).iter().map(|r| r["outcome"].as_str().unwrap().to_string()).collect();
    assert_eq!(outcomes, ["restarted", "restarted", "lost", "restarted", "lost"]);
    assert_nothing_left(&pids_of(&multi));
}

/// A leg whose controller crashes at every start (here a stand-in `leg-agent` that exits for
/// L2's incarnations after the first) is restarted `agent_max_restarts` times, then lost;
/// the run walks on to its end and exits 0.
#[test]
fn a_leg_that_crashes_at_every_start_is_lost_and_the_run_walks_on() {
    let dir = scratch();
    let bin = dir.path().join("bin");
    std::fs::create_dir(&bin).unwrap();
    let real = fresh_profile_dir();
    std::fs::copy(real.join("hexapod"), bin.join("hexapod")).unwrap();
    for agent in ["physics-agent", "body-agent"] {
        std::os::unix::fs::symlink(real.join(agent), bin.join(agent)).unwrap();
    }
    let leg_agent = bin.join("leg-agent");
    let script = format!(
        "#!/bin/sh\ncase \" $* \" in *\" --leg L2 \"*) case \" $* \" in *\" --incarnation 1 \"*) ;; *) exit 3;; esac;; esac\nexec {} \"$@\"\n",
        real.join("leg-agent").display()
    );
    std::fs::write(&leg_agent, script).unwrap();
    std::fs::set_permissions(&leg_agent, std::os::unix::fs::PermissionsExt::from_mode(0o755)).unwrap();
    let summary_path = dir.path().join("crash-loop.json");
    let output = std::process::Command::new(bin.join("hexapod"))
        .args(["run", "--duration", "5", "--fault", "kill:L2@2", "--summary"])
        .arg(&summary_path)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(0), "{stderr}");
    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&summary_path).unwrap()).unwrap();
    let faults: Vec<_> =
        restarts(&summary).iter().map(|r| format!("{} {}", r["fault"].as_str().unwrap(), r["outcome"].as_str().unwrap())).collect();
    assert_eq!(faults, ["kill restarted", "crash restarted", "crash restarted", "crash lost"], "{stderr}");
    assert_eq!(summary["lost_legs"][0]["why"], "agent_restart_intensity");
    assert_eq!(summary["stopped_by"], "end");
    assert_nothing_left(&pids_of(&summary));
}

/// What a run holds while it runs: the supervisor's open files, the run's shared-memory
/// entries and the files under its iceoryx2 root.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
struct Holdings {
    fds: usize,
    shm: usize,
    iceoryx_files: usize,
}

fn holdings(supervisor: u32) -> Option<Holdings> {
    let resources = resources_of(supervisor);
    let run_dir = resources.iter().find(|r| r.starts_with("/tmp/"))?;
    let iceoryx_files = walk_count(&std::path::Path::new(run_dir).join("iox2"));
    Some(Holdings { fds: open_fds(supervisor), shm: resources.len() - 1, iceoryx_files })
}

fn walk_count(dir: &std::path::Path) -> usize {
    std::fs::read_dir(dir).map_or(0, |entries| entries.flatten().map(|e| if e.path().is_dir() { walk_count(&e.path()) } else { 1 }).sum())
}

#[test]
fn a_hundred_kills_leak_no_process_descriptor_or_shared_memory() {
    let dir = scratch();
    let config = robot_config(
        &dir,
        "soak.toml",
        &[
            ("max_restarts = 10", "max_restarts = 1000"),
            ("agent_max_restarts = 3", "agent_max_restarts = 1000"),
            ("hang_deadline = 0.05", "hang_deadline = 2.0"),
        ],
    );
    // Every 0.3 s another agent (six legs and the body in turn): 100 kills in 30.5 s.
    let agents = ["L1", "L2", "L3", "R1", "R2", "R3", "body"];
    let faults: Vec<String> = (0..100).map(|i| format!("kill:{}@{:.2}", agents[i % 7], 0.5 + 0.3 * i as f64)).collect();
    let summary_path = dir.path().join("soak.json");
    let mut command = hexapod();
    command.args(["run", "--duration", "31", "--config"]).arg(&config).arg("--summary").arg(&summary_path);
    for fault in &faults {
        command.args(["--fault", fault]);
    }
    let mut child = command.stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap();
    let supervisor = child.id();
    // Read the run's stderr while it runs: a full pipe would block whichever agent writes
    // next (a warning, an iceoryx2 error) and stall the run.
    let stderr = read_in_background(child.stderr.take().unwrap());
    let mut samples = Vec::new();
    let started = Instant::now();
    while support::alive(u64::from(supervisor)) && started.elapsed() < Duration::from_secs(600) {
        if let Some(sample) = holdings(supervisor) {
            samples.push(sample);
        }
        std::thread::sleep(Duration::from_millis(100));
        if children_of(supervisor).is_empty() && !samples.is_empty() {
            break;
        }
    }
    let status = child.wait().unwrap();
    let stderr = stderr.join().unwrap();
    assert!(status.success(), "{stderr}");
    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&summary_path).unwrap()).unwrap();
    // (An incarnation that did not connect in time is a restart of its own, a hang.)
    let restarted = restarts(&summary).iter().filter(|r| r["fault"] == "kill" && r["outcome"] == "restarted").count();
    assert_eq!(restarted, 100, "{summary}\n{stderr}");
    // While it ran: what it held late in the run is no more than early on, compared by the
    // level each quarter returns to when every agent is up, the top of its distribution (its
    // 90th percentile). Below it lie the instants an agent is dead with its files gone or
    // its new incarnation still opening its ports (up to one agent's files, ~30 iceoryx2
    // files, ~20 shared-memory entries: a quarter's median or most frequent count moves with
    // how many of those instants it samples, that is with the machine's load, by +26 on
    // 2 cores with no trend); above it only rare spikes. Measured every 50 ms in one run:
    // 344 iceoryx2 files and 146 shared-memory entries in every quarter. A leak raises
    // that level itself: one item per kill would put the late level 50 to 100 above the
    // early one.
    assert!(samples.len() >= 20, "{} samples", samples.len());
    let quarter = samples.len() / 4;
    let level = |values: &[Holdings], f: fn(&Holdings) -> usize| {
        let mut sorted: Vec<usize> = values.iter().map(f).collect();
        sorted.sort_unstable();
        sorted[sorted.len() * 9 / 10]
    };
    let early = |f: fn(&Holdings) -> usize| level(&samples[..quarter], f);
    let late = |f: fn(&Holdings) -> usize| level(&samples[samples.len() - quarter..], f);
    for (what, f) in
        [("fds", (|h: &Holdings| h.fds) as fn(&Holdings) -> usize), ("shm", |h| h.shm), ("iceoryx2 files", |h| h.iceoryx_files)]
    {
        assert!(late(f) <= early(f) + 10, "{what} grew from {} to {}: {:?} .. {:?}", early(f), late(f), samples[0], samples.last());
    }
    // And after it: nothing.
    assert_nothing_left(&pids_of(&summary));
    assert!(resources_of(supervisor).is_empty(), "{:?}", resources_of(supervisor));
}

fn read_in_background(mut pipe: impl std::io::Read + Send + 'static) -> std::thread::JoinHandle<String> {
    std::thread::spawn(move || {
        let mut text = String::new();
        let _ = pipe.read_to_string(&mut text);
        text
    })
}

/// A new incarnation that never connects (stuck while it starts) does not stall the run:
/// physics gives it 5 s, takes it down again, hung, from its join tick, and the supervisor
/// kills it and starts the next, which walks on. The stuck start is a `leg-agent` beside a
/// hard-linked `hexapod` that, for L2's second incarnation only, sleeps instead.
#[test]
fn a_restarted_leg_that_never_connects_is_down_again_and_its_next_incarnation_walks_on() {
    let bin = tempfile::tempdir_in(env!("CARGO_TARGET_TMPDIR")).unwrap();
    let built = fresh_profile_dir();
    for name in ["hexapod", "physics-agent", "body-agent"] {
        std::fs::hard_link(built.join(name), bin.path().join(name)).unwrap();
    }
    let real_leg = built.join("leg-agent");
    let stuck = format!(
        "#!/bin/sh\ncase \" $* \" in *' --incarnation 2 '*' --leg L2 '*) exec sleep 60 ;; esac\nexec '{}' \"$@\"\n",
        real_leg.display()
    );
    let wrapper = bin.path().join("leg-agent");
    std::fs::write(&wrapper, stuck).unwrap();
    std::fs::set_permissions(&wrapper, std::os::unix::fs::PermissionsExt::from_mode(0o755)).unwrap();

    let dir = scratch();
    // The patient deadline: the exact restarts below must not gain a spurious hang.
    let config = patient_config(&dir);
    let summary_path = dir.path().join("stuck.json");
    let output = std::process::Command::new(bin.path().join("hexapod"))
        .args(["run", "--duration", "3", "--fault", "kill:L2@1", "--config"])
        .arg(&config)
        .arg("--summary")
        .arg(&summary_path)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{stderr}");
    assert!(stderr.contains("restarted L2 not connected within 5 s: down again"), "{stderr}");
    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&summary_path).unwrap()).unwrap();
    let restarts: Vec<_> =
        restarts(&summary).iter().map(|r| (r["leg"].clone(), r["fault"].clone(), r["outcome"].clone(), r["at_s"].clone())).collect();
    let l2 = serde_json::Value::from("L2");
    assert_eq!(
        restarts,
        [(l2.clone(), "kill".into(), "restarted".into(), 1.0.into()), (l2, "hang".into(), "restarted".into(), 1.25.into())],
        "{summary}"
    );
    assert_nothing_left(&pids_of(&summary));
}

#[test]
fn a_fault_from_a_second_shell_is_healed_and_ps_shows_the_run() {
    let dir = scratch();
    let config = patient_config(&dir);
    let summary_path = dir.path().join("live.json");
    let child = hexapod()
        .args(["run", "--duration", "20", "--config"])
        .arg(&config)
        .arg("--summary")
        .arg(&summary_path)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let supervisor = child.id();
    // `hexapod ps` lists it, with its agents, once it runs.
    let status = await_sim_time(supervisor, 1.0);
    assert_eq!(status["agents"].as_array().unwrap().len(), 7, "{status}");
    let namespace = status["namespace"].as_str().unwrap().to_string();
    let readable = hexapod().arg("ps").output().unwrap();
    assert!(String::from_utf8_lossy(&readable.stdout).contains(&namespace));

    let kill = hexapod().args(["fault", "kill", "L2", "--run", &namespace]).output().unwrap();
    assert!(kill.status.success(), "{}", String::from_utf8_lossy(&kill.stderr));
    assert!(String::from_utf8_lossy(&kill.stdout).contains("killed L2"));
    // A run that is not live, or an agent that is not one: clear errors, exit 2.
    let missing = hexapod().args(["fault", "kill", "L2", "--run", "no-such-run"]).output().unwrap();
    assert_eq!(missing.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&missing.stderr).contains("is not live"));
    let physics = hexapod().args(["fault", "kill", "physics", "--run", &namespace]).output().unwrap();
    assert_eq!(physics.status.code(), Some(2));

    let output = child.wait_with_output().unwrap();
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&summary_path).unwrap()).unwrap();
    let restarts = restarts(&summary);
    assert_eq!(restarts.len(), 1, "{restarts:?}");
    assert_eq!((restarts[0]["leg"].as_str(), restarts[0]["fault"].as_str()), (Some("L2"), Some("kill")));
    assert_eq!(restarts[0]["outcome"], "restarted", "{}", restarts[0]);
    assert_nothing_left(&pids_of(&summary));
    assert!(resources_of(supervisor).is_empty());
}

#[test]
fn bad_fault_specs_exit_2_naming_the_spec_and_start_nothing() {
    // A run that starts creates its recording first: a refused one leaves none.
    let dir = scratch();
    let recording = dir.path().join("never.mcap");
    for (spec, says) in [
        ("kill:physics@1", "clock"),
        ("kill:supervisor@1", "children"),
        ("kill:L7@1", "allowed are L1"),
        ("kill:L2@9", "outside the run"),
        ("stop:R1@1+-0.5", "must be positive"),
        ("lose:L7@1", "allowed are L1"),
        ("lose:body@1", "the body cannot be lost"),
    ] {
        let output = hexapod().args(["run", "--duration", "2", "--fault", spec, "--record"]).arg(&recording).output().unwrap();
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert_eq!(output.status.code(), Some(2), "{spec}: {stderr}");
        assert!(stderr.contains(spec) && stderr.contains(says), "{spec}: {stderr}");
        assert!(!recording.exists(), "{spec}: the run started");
    }
    let twice = hexapod().args(["run", "--duration", "2", "--fault", "kill:L2@1", "--fault", "stop:L2@1+0.1"]).output().unwrap();
    assert_eq!(twice.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&twice.stderr).contains("same agent twice"));
    // Losing a whole side, or all of it but one leg, leaves no statically stable walk.
    let mut side = vec!["run", "--duration", "5", "--record", recording.to_str().unwrap()];
    for spec in ["lose:R1@1", "lose:R2@2", "lose:R3@3"] {
        side.extend(["--fault", spec]);
    }
    let output = hexapod().args(&side).output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("--fault lose:R2@2: without R1, R2 no statically stable walk is left"), "{stderr}");
    assert!(!recording.exists(), "the run started");
}

/// Three legs of one side limp for three seconds (no restart before then): the robot falls,
/// and the summary (`fell_at_s`), its table and a warning on stderr say when.
#[test]
fn a_fall_is_reported_with_its_time() {
    let dir = scratch();
    let config = robot_config(
        &dir,
        "limp.toml",
        &[("missing_leg = \"hold\"", "missing_leg = \"limp\""), ("restart_delay = 0.25", "restart_delay = 3.0")],
    );
    let (output, summary) = run_summary(
        &[
            "run",
            "--in-process",
            "--duration",
            "3",
            "--config",
            config.to_str().unwrap(),
            "--fault",
            "kill:L1@1",
            "--fault",
            "kill:L2@1",
            "--fault",
            "kill:L3@1",
        ],
        &dir,
        "fell.json",
    );
    let stderr = String::from_utf8_lossy(&output.stderr);
    let fell_at = summary["fell_at_s"].as_f64().expect("the robot fell");
    assert!(fell_at > 1.0 && fell_at < 3.0, "{fell_at}");
    assert!(stderr.contains(&format!("warning: the robot fell at {fell_at:.2} s")), "{stderr}");
    assert!(String::from_utf8_lossy(&output.stdout).contains(&format!("(FELL at {fell_at:.2} s)")));
    assert!(output.status.success(), "a fall is an event of the walk, not a failure of the run: {stderr}");
}

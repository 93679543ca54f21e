//! Legs on another machine: on one machine, a `hexapod host` daemon and a supervisor play
//! two hosts, each with its own iceoryx2 root, joined by Zenoh over 127.0.0.1. Each test
//! starts its own daemon on a free port and checks that nothing is left on either side.

mod support;

use std::io::{BufRead, BufReader};
use std::process::{Child, Stdio};
use std::time::{Duration, Instant};

use support::*;

const RUN: &[&str] = &["run", "--gait", "free", "--init", "random", "--duration", "3", "--seed", "5"];

/// A host daemon on a free loopback port, stopped (SIGTERM) when dropped.
struct Host {
    child: Child,
    endpoint: String,
}

impl Host {
    fn start() -> Host {
        let port = std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port();
        let endpoint = format!("tcp/127.0.0.1:{port}");
        let mut child = hexapod().args(["host", "--listen", &endpoint]).stderr(Stdio::piped()).stdout(Stdio::null()).spawn().unwrap();
        // It says so once it listens.
        let mut stderr = BufReader::new(child.stderr.take().unwrap());
        let mut line = String::new();
        stderr.read_line(&mut line).unwrap();
        assert!(line.contains("listening on"), "{line}");
        // Keep reading its log, so it never blocks on a full pipe.
        std::thread::spawn(move || for _ in stderr.lines() {});
        Host { child, endpoint }
    }

    fn pid(&self) -> u32 {
        self.child.id()
    }

    /// `--place` for `legs` on this host.
    fn place(&self, legs: &str) -> String {
        format!("{legs}@{}", self.endpoint)
    }

    /// The directories of runs this daemon holds (`/tmp/hexapod-host-*` naming it).
    fn hosted_dirs(&self) -> Vec<String> {
        std::fs::read_dir("/tmp")
            .unwrap()
            .flatten()
            .filter(|e| e.file_name().to_string_lossy().starts_with("hexapod-host-"))
            .filter(|e| {
                let info = std::fs::read_to_string(e.path().join("run.json")).unwrap_or_default();
                serde_json::from_str::<serde_json::Value>(&info).is_ok_and(|v| v["supervisor_pid"] == self.pid())
            })
            .map(|e| e.path().display().to_string())
            .collect()
    }
}

impl Drop for Host {
    fn drop(&mut self) {
        let _ = nix::sys::signal::kill(nix::unistd::Pid::from_raw(self.child.id() as i32), nix::sys::signal::Signal::SIGTERM);
        let _ = self.child.wait();
    }
}

/// `hexapod run ARGS --summary`: its summary and the supervisor's pid.
fn run_with_pid(args: &[&str], dir: &tempfile::TempDir, name: &str) -> (serde_json::Value, u32) {
    let path = dir.path().join(name);
    let child = hexapod().args(args).arg("--summary").arg(&path).stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap();
    let supervisor = child.id();
    let output = child.wait_with_output().unwrap();
    assert!(output.status.success(), "{args:?}: {}", String::from_utf8_lossy(&output.stderr));
    (serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap(), supervisor)
}

/// `RUN` with `extra`, placed by `places` (on the patient config), and in-process: both
/// summaries and the placed run's supervisor pid.
fn placed_and_in_process(extra: &[&str], places: &[&str], dir: &tempfile::TempDir) -> (serde_json::Value, serde_json::Value, u32) {
    let config = patient_config(dir);
    let mut placed = [RUN, extra, &["--config", config.to_str().unwrap()]].concat();
    for place in places {
        placed.extend(["--place", place]);
    }
    let (remote, supervisor) = run_with_pid(&placed, dir, "remote.json");
    let (_, local) = run_summary(&[RUN, extra, &["--in-process"]].concat(), dir, "local.json");
    (remote, local, supervisor)
}

/// Nothing of the run is left: no process, no run directory or shared memory of the
/// supervisor (the host's local namespace starts with the run's, so its shared memory is
/// counted too), no directory on the host.
fn assert_both_sides_clean(summary: &serde_json::Value, supervisor: u32, host: &Host) {
    assert_nothing_left(&pids_of(summary));
    assert!(resources_of(supervisor).is_empty(), "{:?}", resources_of(supervisor));
    assert!(host.hosted_dirs().is_empty(), "{:?}", host.hosted_dirs());
}

#[test]
fn three_legs_on_another_host_walk_bit_for_bit_as_if_all_were_here() {
    let dir = scratch();
    let host = Host::start();
    let (remote, local, supervisor) = placed_and_in_process(&[], &[&host.place("L1,L2,L3")], &dir);
    assert_eq!(remote["message_digest"], local["message_digest"], "the runs exchanged different messages");
    assert_eq!(remote["final_body_pose"], local["final_body_pose"]);
    assert_eq!(remote["messages"]["dropped"], 0);
    assert_eq!(remote["messages"]["total"], 600 * 20);
    assert_both_sides_clean(&remote, supervisor, &host);
}

/// Every agent away, on two hosts: what one host's legs read of the other's (neighbours
/// across the body, the body's command) goes through the home root, in order.
#[test]
fn the_legs_and_the_body_on_two_hosts_walk_bit_for_bit_as_if_all_were_here() {
    let dir = scratch();
    let (left, right) = (Host::start(), Host::start());
    let places = [left.place("L1,L2,L3"), right.place("R1,R2,R3,body")];
    let (remote, local, supervisor) = placed_and_in_process(&[], &[&places[0], &places[1]], &dir);
    assert_eq!(remote["message_digest"], local["message_digest"], "the runs exchanged different messages");
    assert_eq!(remote["messages"]["dropped"], 0);
    assert_both_sides_clean(&remote, supervisor, &left);
    assert!(right.hosted_dirs().is_empty(), "{:?}", right.hosted_dirs());
}

#[test]
fn a_remote_leg_killed_mid_walk_heals_as_it_would_here() {
    let dir = scratch();
    let host = Host::start();
    let (remote, local, supervisor) = placed_and_in_process(&["--fault", "kill:L2@1.5"], &[&host.place("L1,L2,R2")], &dir);
    let restarts = remote["restarts"].as_array().unwrap();
    assert_eq!(restarts.len(), 1, "{remote}");
    assert_eq!(restarts[0]["outcome"], "restarted", "{remote}");
    assert_eq!(remote["message_digest"], local["message_digest"], "the healed run differs from the in-process one");
    assert_both_sides_clean(&remote, supervisor, &host);
}

/// Wait until `host` runs `count` agents and the run of `supervisor` walks (half a second
/// simulated); their pids.
fn await_agents(host: &Host, count: usize, supervisor: u32) -> Vec<u64> {
    let started = Instant::now();
    while children_of(host.pid()).len() < count {
        assert!(started.elapsed() < Duration::from_secs(60), "the host never ran its agents");
        std::thread::sleep(Duration::from_millis(50));
    }
    await_sim_time(supervisor, 0.5);
    children_of(host.pid()).iter().map(|(pid, _)| u64::from(*pid)).collect()
}

#[test]
fn a_host_daemon_killed_mid_walk_has_its_legs_restarted_here_and_the_robot_walks_on() {
    let dir = scratch();
    let config = patient_config(&dir);
    let mut host = Host::start();
    let place = host.place("R1,R2,R3");
    let summary_path = dir.path().join("lost.json");
    let run = hexapod()
        .args(["run", "--duration", "10", "--config", config.to_str().unwrap(), "--place", &place, "--summary"])
        .arg(&summary_path)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let supervisor = run.id();
    let remote_legs = await_agents(&host, 3, supervisor);
    host.child.kill().unwrap();
    host.child.wait().unwrap();
    let output = run.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{stderr}");
    assert!(stderr.contains(&place) && stderr.contains("restarting R1, R2, R3 here"), "{stderr}");
    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&summary_path).unwrap()).unwrap();
    let restarted: Vec<&str> = summary["restarts"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|r| r["outcome"] == "restarted")
        .map(|r| r["leg"].as_str().unwrap())
        .collect();
    assert_eq!(restarted, ["R1", "R2", "R3"], "{summary}");
    assert!(summary["restarts"].as_array().unwrap().iter().all(|r| r["fault"] == "host_lost"), "{summary}");
    assert!(summary["distance_m"].as_f64().unwrap() > 0.6, "{summary}");
    assert_eq!(summary["messages"]["dropped"], 0, "{summary}");
    assert_nothing_left(&remote_legs);
    assert_nothing_left(&pids_of(&summary));
    assert!(resources_of(supervisor).iter().all(|r| r.contains("-h")), "{:?}", resources_of(supervisor));
    assert!(hexapod().args(["ps", "--clean"]).output().unwrap().status.success());
    assert!(resources_of(supervisor).is_empty(), "{:?}", resources_of(supervisor));
}

#[test]
fn a_host_daemon_killed_mid_walk_stops_the_run_naming_it_by_that_policy() {
    let dir = scratch();
    let config = patient_config(&dir);
    let mut host = Host::start();
    let place = host.place("R1,R2,R3");
    let run = hexapod()
        .args(["run", "--duration", "600", "--config", config.to_str().unwrap(), "--place", &place, "--on-host-loss", "stop"])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let supervisor = run.id();
    // Once the remote legs walk, the daemon dies (and its legs with it).
    let remote_legs = await_agents(&host, 3, supervisor);
    host.child.kill().unwrap();
    let killed = Instant::now();
    host.child.wait().unwrap();
    let output = run.wait_with_output().unwrap();
    let detected = killed.elapsed();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains(&place) && stderr.contains("is gone"), "{stderr}");
    eprintln!("the supervisor stopped {:.0} ms after the host daemon was killed", detected.as_secs_f64() * 1000.0);
    assert!(detected < Duration::from_secs(5), "{detected:?}");
    std::thread::sleep(Duration::from_millis(300));
    assert_nothing_left(&remote_legs);
    assert!(resources_of(supervisor).iter().all(|r| r.contains("-h")), "{:?}", resources_of(supervisor));
    // What the killed daemon held is stale now: the next cleaning removes it.
    assert!(hexapod().args(["ps", "--clean"]).output().unwrap().status.success());
    assert!(resources_of(supervisor).is_empty(), "{:?}", resources_of(supervisor));
    assert!(host.hosted_dirs().is_empty(), "{:?}", host.hosted_dirs());
}

#[test]
fn bad_placements_exit_2_naming_the_value_and_start_nothing() {
    for (args, expected) in [
        (vec!["--place", "L1,L2"], "expected AGENTS@ENDPOINT"),
        (vec!["--place", "physics@tcp/127.0.0.1:7447"], "\"physics\" cannot be placed"),
        (vec!["--place", "L1@udp/127.0.0.1:7447"], "not tcp/HOST:PORT"),
        (vec!["--place", "L1@tcp/127.0.0.1:7447", "--place", "L1@tcp/127.0.0.1:7448"], "L1 is placed twice"),
        (vec!["--place", "L1@tcp/127.0.0.1:7447", "--in-process"], "--place needs separate processes"),
        (vec!["--place", "L1@tcp/127.0.0.1:7447", "--on-host-loss", "retry"], "allowed are restart-here, stop"),
    ] {
        let output = hexapod().args(["run", "--duration", "1"]).args(&args).output().unwrap();
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert_eq!(output.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(expected), "{args:?}: {stderr}");
    }
    let output = hexapod().args(["host", "--listen", "udp/0.0.0.0:1"]).output().unwrap();
    assert_eq!(output.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&output.stderr).contains("expected tcp/HOST:PORT"));
    // Zenoh's own configuration is read before anything starts, on both sides.
    let dir = scratch();
    let bad = dir.path().join("bad.json5");
    std::fs::write(&bad, "{ listen: ").unwrap();
    for args in [vec!["host"], vec!["run", "--duration", "1", "--place", "L1@tcp/127.0.0.1:7447"]] {
        let output = hexapod().args(&args).arg("--zenoh-config").arg(&bad).output().unwrap();
        let stderr = String::from_utf8_lossy(&output.stderr);
        assert_eq!(output.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains("--zenoh-config") && stderr.contains("not a Zenoh configuration"), "{args:?}: {stderr}");
    }
}

#[test]
fn a_supervisor_killed_mid_walk_has_its_remote_legs_stopped_by_their_host() {
    let dir = scratch();
    let config = patient_config(&dir);
    let host = Host::start();
    let place = host.place("L1,L2,L3");
    let mut run = hexapod()
        .args(["run", "--duration", "600", "--config", config.to_str().unwrap(), "--place", &place])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let remote_legs = await_agents(&host, 3, run.id());
    // `hexapod ps` says where each agent runs.
    let ours = await_sim_time(run.id(), 0.5);
    let host_of = |agent: &str| ours["agents"].as_array().unwrap().iter().find(|a| a["agent"] == agent).unwrap()["host"].clone();
    assert!(host_of("L2").as_str().unwrap().ends_with(&format!("at {}", host.endpoint)), "{ours}");
    assert_eq!(host_of("R2"), "local", "{ours}");
    run.kill().unwrap();
    run.wait().unwrap();
    // The host sees the supervisor's liveliness token go and closes the run.
    let killed = Instant::now();
    while !(children_of(host.pid()).is_empty() && host.hosted_dirs().is_empty()) {
        assert!(killed.elapsed() < Duration::from_secs(10), "the host still runs {:?}", children_of(host.pid()));
        std::thread::sleep(Duration::from_millis(50));
    }
    assert_nothing_left(&remote_legs);
    // The supervisor's own leftovers are stale: the next cleaning removes them.
    assert!(hexapod().args(["ps", "--clean"]).output().unwrap().status.success());
    assert!(resources_of(run.id()).is_empty(), "{:?}", resources_of(run.id()));
}

//! Recordings, read back by an independent reader: the PyPI `mcap` package with
//! `mcap-protobuf-support` (provisioned by `support::python` if the machine lacks it).

mod support;

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use support::{alive, children_of, hexapod, profile_dir, resources_of, scratch};

/// What the Python reader found in a recording.
fn read_with_python(path: &Path, use_index: bool) -> serde_json::Value {
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/python/read_recording.py");
    let mut command = support::python::MCAP_READER.python3(&script);
    command.arg(path);
    if !use_index {
        command.arg("--no-index");
    }
    let output = command.output().expect("python3 runs");
    assert!(output.status.success(), "the mcap reader refused {}: {}", path.display(), String::from_utf8_lossy(&output.stderr));
    serde_json::from_slice(&output.stdout).unwrap()
}

fn assert_complete(found: &serde_json::Value, ticks: u64) {
    let counts = found["counts"].as_object().unwrap();
    assert_eq!(counts.len(), 25, "topics: {counts:?}");
    for (topic, count) in counts {
        let expected = if ["/robot", "/ground", "/robot_description"].contains(&topic.as_str()) { 1 } else { ticks };
        assert_eq!(count.as_u64().unwrap(), expected, "{topic}");
    }
    assert_eq!(found["indexed"], found["counts"], "the index disagrees with the messages");
    assert_eq!(found["decoded"].as_u64().unwrap(), 22 * ticks + 3);
    assert_eq!(found["first_log_time"], 0);
    assert_eq!(found["last_log_time"].as_u64().unwrap(), (ticks - 1) * 5_000_000);
    assert_eq!(found["schemas"]["/tf"], "foxglove.FrameTransforms");
    assert_eq!(found["schemas"]["/robot"], "foxglove.SceneUpdate");
    assert_eq!(found["schemas"]["/ground"], "foxglove.SceneUpdate");
    // The URDF where Foxglove's 3D panel looks for one, and as an attachment for other tools.
    assert_eq!(found["schemas"]["/robot_description"], "std_msgs/String");
    let urdf = hexapod().args(["config", "urdf"]).output().unwrap().stdout;
    assert_eq!(found["urdf"].as_str(), std::str::from_utf8(&urdf).ok());
    if !found["attachments"].is_null() {
        assert_eq!(found["attachments"]["robot.urdf"].as_str(), std::str::from_utf8(&urdf).ok());
    }
    // Our own types are named in one package of ours.
    assert_eq!(found["schemas"]["/leg/L2/state"], "hexapod.LegState");
    assert_eq!(found["schemas"]["/leg/R3/sensors"], "hexapod.LegSensors");
    assert_eq!(found["schemas"]["/system/health"], "hexapod.Health");
    assert_eq!(found["schemas"]["/body/command"], "hexapod.BodyCommand");
}

#[test]
fn multi_process_recording_is_complete_and_readable() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("walk.mcap");
    // Exact counts: a patient hang deadline, so a loaded machine cannot restart a healthy agent.
    let config = support::patient_config(&dir);
    let output = hexapod()
        .args(["run", "--gait", "free", "--init", "random", "--duration", "2", "--config", config.to_str().unwrap(), "--record"])
        .arg(&path)
        .output()
        .unwrap();
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    assert!(String::from_utf8_lossy(&output.stdout).contains("0 dropped"));
    assert_complete(&read_with_python(&path, true), 400);
}

#[test]
fn in_process_recording_is_the_same_file_content() {
    let dir = tempfile::tempdir().unwrap();
    let config = support::patient_config(&dir);
    let record = |name: &str, extra: &[&str]| {
        let (path, summary) = (dir.path().join(format!("{name}.mcap")), dir.path().join(format!("{name}.json")));
        let output = hexapod()
            .args(["run", "--gait", "tripod", "--duration", "1", "--config", config.to_str().unwrap(), "--record"])
            .arg(&path)
            .arg("--summary")
            .arg(&summary)
            .args(extra)
            .output()
            .unwrap();
        assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
        let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
        (read_with_python(&path, true), summary)
    };
    let (in_process, in_process_summary) = record("in-process", &["--in-process"]);
    let (multi_process, multi_process_summary) = record("multi-process", &[]);
    assert_complete(&in_process, 200);
    // The same channels, schemas and counts as the multi-process file, and the same messages.
    for key in ["counts", "schemas", "decoded", "first_log_time", "last_log_time"] {
        assert_eq!(in_process[key], multi_process[key], "{key}");
    }
    assert_eq!(in_process_summary["message_digest"], multi_process_summary["message_digest"]);
}

#[test]
fn a_killed_supervisor_leaves_a_recoverable_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("cut.mcap");
    let mut child =
        hexapod().args(["run", "--duration", "60", "--record"]).arg(&path).stdout(Stdio::null()).stderr(Stdio::null()).spawn().unwrap();
    let supervisor = child.id();
    // Wait for a few flushes (one per second of wall time).
    let started = Instant::now();
    while std::fs::metadata(&path).map_or(0, |m| m.len()) < 600_000 {
        assert!(started.elapsed() < Duration::from_secs(60), "the recording does not grow");
        std::thread::sleep(Duration::from_millis(100));
    }
    let agents = children_of(supervisor);
    assert_eq!(agents.len(), 8, "{agents:?}");
    child.kill().unwrap();
    child.wait().unwrap();
    // Its agents die with it (PR_SET_PDEATHSIG) within a second ...
    std::thread::sleep(Duration::from_secs(1));
    for (pid, command) in &agents {
        assert!(!alive(u64::from(*pid)), "{command} (pid {pid}) outlived its supervisor");
    }
    // ... and what a killed supervisor could not remove, `hexapod ps --clean` does. Tests run
    // in parallel and every run's start cleans stale runs machine-wide, so another test may
    // have removed them first: what counts is that this run's are gone.
    let clean = hexapod().args(["ps", "--clean"]).output().unwrap();
    assert!(clean.status.success(), "{}", String::from_utf8_lossy(&clean.stderr));
    assert!(resources_of(supervisor).is_empty(), "{:?}", resources_of(supervisor));
    let fixed = dir.path().join("fixed.mcap");
    let output = hexapod().arg("recover").arg(&path).arg(&fixed).output().unwrap();
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let found = read_with_python(&fixed, true);
    let counts = found["counts"].as_object().unwrap();
    let body_states = counts["/body/state"].as_u64().unwrap();
    assert!(body_states > 100, "only {body_states} ticks recovered");
    for (topic, count) in counts {
        let count = count.as_u64().unwrap();
        let once = ["/robot", "/ground", "/robot_description"].contains(&topic.as_str());
        assert!(once || count + 1 >= body_states && count <= body_states + 1, "{topic}: {count}");
    }
    // The URDF attachment survives the repair.
    let urdf = hexapod().args(["config", "urdf"]).output().unwrap().stdout;
    assert_eq!(found["attachments"]["robot.urdf"].as_str(), std::str::from_utf8(&urdf).ok());
    // The repaired file keeps the run's identity and robot: its report names the run.
    let report = dir.path().join("report");
    let output = hexapod().arg("report").arg(&fixed).arg("--out").arg(&report).output().unwrap();
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    assert!(!String::from_utf8_lossy(&output.stderr).contains("no robot description"));
    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(report.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["gait"], "free");
    assert_eq!(summary["mode"], "multi-process");
}

/// The recording's file may not grow past 2 MB (a file size limit, as a full disk would
/// refuse it; SIGXFSZ ignored, so the write fails with EFBIG as with ENOSPC): the walk goes on
/// to its end and exits 0 with a warning, the recording ends at its last complete chunk and
/// reads back without `recover`, and the summary says when and why.
#[test]
fn a_full_disk_ends_the_recording_not_the_walk() {
    let dir = scratch();
    let (summary_path, record_path) = (dir.path().join("summary.json"), dir.path().join("run.mcap"));
    let run = format!(
        "trap '' XFSZ; ulimit -f 2048; exec {} run --in-process --duration 20 --summary {} --record {}",
        profile_dir().join("hexapod").display(),
        summary_path.display(),
        record_path.display()
    );
    let output = Command::new("bash").args(["-c", &run]).output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(output.status.success(), "{stderr}");
    assert!(stderr.contains("warning: the recording stopped at") && stderr.contains("File too large"), "{stderr}");
    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&summary_path).unwrap()).unwrap();
    assert_eq!(summary["stopped_by"], "end");
    assert!((summary["sim_time_s"].as_f64().unwrap() - 20.0).abs() < 1e-9, "the walk went on");
    let stopped_at = summary["recording_stopped_at_s"].as_f64().expect("the summary says when");
    assert!(stopped_at > 1.0 && stopped_at < 20.0, "{stopped_at}");
    assert!(summary["recording_error"].as_str().unwrap().contains("File too large"), "{summary}");
    let size = std::fs::metadata(&record_path).unwrap().len();
    assert!(size <= 2048 * 1024, "{size} bytes");
    // The independent reader reads it from the start: every tick up to where it stopped.
    let found = read_with_python(&record_path, false);
    let ticks = (stopped_at / 0.005).round() as u64 + 1;
    assert_eq!(found["counts"]["/tf"].as_u64().unwrap(), ticks, "{found}");
    assert_eq!(found["last_log_time"].as_u64().unwrap(), (ticks - 1) * 5_000_000);
    // Our report reads it as it is: every tick up to where it stopped.
    let out = dir.path().join("report");
    let report = hexapod().arg("report").arg(&record_path).arg("--out").arg(&out).output().unwrap();
    assert!(report.status.success(), "{}", String::from_utf8_lossy(&report.stderr));
    let reported: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let covered = reported["sim_time_s"].as_f64().unwrap();
    assert!((covered - (stopped_at + 0.005)).abs() < 1e-6, "the report covers {covered} s, the recording holds up to {stopped_at} s");
}

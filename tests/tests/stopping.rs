//! Every way out of a run writes its summary and a finished recording: SIGINT, SIGTERM and
//! SIGHUP to the supervisor, SIGINT to its whole process group (a terminal's Ctrl-C), in
//! both modes; Ctrl-Z and `fg` pause and resume a whole run. (A full disk: `recording.rs`.)

mod support;

use std::os::unix::process::CommandExt;
use std::path::Path;
use std::process::Stdio;
use std::time::Duration;

use nix::sys::signal::{Signal, kill, killpg};
use nix::unistd::Pid;
use support::{assert_nothing_left, hexapod, pids_of, resources_of, scratch, wait_for_children};

/// Whom the signal goes to.
#[derive(Debug, Clone, Copy)]
enum Target {
    Supervisor,
    /// The supervisor's process group, as a terminal's Ctrl-C or hang-up reaches it.
    Group,
}

/// Whether a recording ends with a footer that points at a summary section: it was
/// finished, not cut.
fn has_summary_section(path: &Path) -> bool {
    let bytes = std::fs::read(path).unwrap();
    const MAGIC: &[u8] = b"\x89MCAP0\r\n";
    // ... footer record (opcode 0x02, u64 length 20, summary_start u64, ...) then the magic.
    let footer = bytes.len() - MAGIC.len() - 29;
    bytes.ends_with(MAGIC) && bytes[footer] == 0x02 && bytes[footer + 9..footer + 17] != [0; 8]
}

/// A 120 s walk with `--record` and `--summary`, signalled once it walks: it stops in
/// order with the conventional status, says why, finishes the recording and leaves nothing.
fn stopped_by(signal: Signal, target: Target, in_process: bool) {
    let dir = scratch();
    let (summary_path, record_path) = (dir.path().join("summary.json"), dir.path().join("run.mcap"));
    let mut command = hexapod();
    command.args(["run", "--duration", "120"]).arg("--summary").arg(&summary_path).arg("--record").arg(&record_path);
    if in_process {
        command.arg("--in-process");
    }
    // A group of its own, as a shell gives each job.
    let child = command.process_group(0).stdout(Stdio::null()).stderr(Stdio::piped()).spawn().unwrap();
    let supervisor = child.id();
    if in_process {
        std::thread::sleep(Duration::from_millis(1500));
    } else {
        wait_for_children(supervisor, 8);
        support::await_sim_time(supervisor, 0.5);
    }
    match target {
        Target::Supervisor => kill(Pid::from_raw(supervisor as i32), signal).unwrap(),
        Target::Group => killpg(Pid::from_raw(supervisor as i32), signal).unwrap(),
    }
    let output = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    let case = format!("{signal:?} to the {target:?} ({})", if in_process { "in-process" } else { "multi-process" });
    assert_eq!(output.status.code(), Some(128 + signal as i32), "{case}: {stderr}");
    assert!(stderr.contains(&format!("stopped by {}", signal.as_str())) && stderr.contains("summary"), "{case}: {stderr}");
    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&summary_path).unwrap()).unwrap();
    assert_eq!(summary["stopped_by"], signal.as_str(), "{case}");
    let simulated = summary["sim_time_s"].as_f64().unwrap();
    assert!(simulated > 0.0 && simulated < 120.0, "{case}: {simulated} s");
    assert_eq!(summary["restarts"], serde_json::json!([]), "{case}: a stop is no fault");
    assert!(has_summary_section(&record_path), "{case}: the recording is not finished");
    std::thread::sleep(Duration::from_millis(200));
    if !in_process {
        assert_nothing_left(&pids_of(&summary));
    }
    assert!(resources_of(supervisor).is_empty(), "{case}: {:?}", resources_of(supervisor));
}

#[test]
fn sigint_to_the_supervisor_stops_a_multi_process_run_in_order() {
    stopped_by(Signal::SIGINT, Target::Supervisor, false);
}

#[test]
fn sigterm_to_the_supervisor_stops_a_multi_process_run_in_order() {
    stopped_by(Signal::SIGTERM, Target::Supervisor, false);
}

#[test]
fn sighup_to_the_supervisor_stops_a_multi_process_run_in_order() {
    stopped_by(Signal::SIGHUP, Target::Supervisor, false);
}

#[test]
fn ctrl_c_to_the_whole_group_stops_a_multi_process_run_in_order() {
    stopped_by(Signal::SIGINT, Target::Group, false);
}

#[test]
fn sigint_to_the_supervisor_stops_an_in_process_run_in_order() {
    stopped_by(Signal::SIGINT, Target::Supervisor, true);
}

#[test]
fn sigterm_to_the_supervisor_stops_an_in_process_run_in_order() {
    stopped_by(Signal::SIGTERM, Target::Supervisor, true);
}

#[test]
fn sighup_to_the_supervisor_stops_an_in_process_run_in_order() {
    stopped_by(Signal::SIGHUP, Target::Supervisor, true);
}

#[test]
fn ctrl_c_to_the_whole_group_stops_an_in_process_run_in_order() {
    stopped_by(Signal::SIGINT, Target::Group, true);
}

/// A terminal's Ctrl-Z (SIGTSTP to the job's group) reaches the supervisor alone, which stops
/// its agents and then itself; `fg` (SIGCONT) resumes them all: nobody is restarted and the
/// lockstep run is the run without the pause.
#[test]
fn ctrl_z_pauses_the_whole_multi_process_run_and_fg_resumes_it() {
    let dir = scratch();
    let config = support::patient_config(&dir);
    let args = ["run", "--init", "random", "--seed", "4", "--duration", "8", "--config", config.to_str().unwrap()];
    let summary_path = dir.path().join("paused.json");
    let child = hexapod()
        .args(args)
        .arg("--summary")
        .arg(&summary_path)
        .process_group(0)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let supervisor = child.id();
    let agents = wait_for_children(supervisor, 8);
    support::await_sim_time(supervisor, 0.5);
    killpg(Pid::from_raw(supervisor as i32), Signal::SIGTSTP).unwrap();
    std::thread::sleep(Duration::from_millis(500));
    let states: Vec<(u32, Option<char>)> =
        std::iter::once(supervisor).chain(agents.iter().map(|(pid, _)| *pid)).map(|p| (p, runtime::cpu::state(p))).collect();
    assert!(states.iter().all(|(_, s)| *s == Some('T')), "not every process of the run is stopped: {states:?}");
    std::thread::sleep(Duration::from_secs(2));
    killpg(Pid::from_raw(supervisor as i32), Signal::SIGCONT).unwrap();
    let output = child.wait_with_output().unwrap();
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let paused: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&summary_path).unwrap()).unwrap();
    assert_eq!(paused["restarts"], serde_json::json!([]), "{}", String::from_utf8_lossy(&output.stderr));
    let (_, reference) = support::run_summary(&[&args[..], &["--in-process"]].concat(), &dir, "in-process.json");
    assert_eq!(paused["message_digest"], reference["message_digest"]);
}

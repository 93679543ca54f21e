//! `hexapod report`: figures, summary and page from recordings of every kind.

mod support;

use std::collections::BTreeSet;
use std::path::Path;

use serde_json::Value;
use support::{hexapod, run_summary, scratch};

const FIGURES: [&str; 6] =
    ["gait_diagram.png", "joints.png", "body_motion.png", "stability.png", "relative_phases.png", "foot_trajectories.png"];

/// Decode a PNG and check it shows something: not one flat colour, a real share of ink.
fn assert_drawn(path: &Path) {
    let decoder = png::Decoder::new(std::fs::File::open(path).unwrap());
    let mut reader = decoder.read_info().unwrap_or_else(|e| panic!("{} is not a PNG: {e}", path.display()));
    let mut pixels = vec![0; reader.output_buffer_size()];
    let frame = reader.next_frame(&mut pixels).unwrap();
    assert!(frame.width >= 1000 && frame.height >= 600, "{}: {}x{}", path.display(), frame.width, frame.height);
    let channels = frame.line_size / frame.width as usize;
    let pixels = &pixels[..frame.buffer_size()];
    let colours: BTreeSet<&[u8]> = pixels.chunks(channels).collect();
    let ink = pixels.chunks(channels).filter(|p| p.iter().take(3).any(|&c| c < 200)).count();
    let share = ink as f64 / (frame.width * frame.height) as f64;
    assert!(colours.len() > 20, "{}: only {} colours", path.display(), colours.len());
    assert!(share > 0.02, "{}: {:.1} % ink", path.display(), share * 100.0);
}

/// Every field the report's summary shares with the run's own summary is equal (nested
/// objects compared on their shared keys).
fn assert_agrees(report: &Value, run: &Value, path: &str) -> usize {
    match (report, run) {
        (Value::Object(a), Value::Object(b)) => {
            a.iter().filter(|(k, _)| b.contains_key(*k)).map(|(k, v)| assert_agrees(v, &b[k], &format!("{path}.{k}"))).sum()
        }
        _ => {
            assert_eq!(report, run, "{path} differs between the report and the run");
            1
        }
    }
}

fn report(recording: &Path, out: &Path) -> std::process::Output {
    let output = hexapod().arg("report").arg(recording).arg("--out").arg(out).output().unwrap();
    assert!(output.status.success(), "report: {}", String::from_utf8_lossy(&output.stderr));
    output
}

fn check_report(out: &Path, run: &Value) {
    for figure in FIGURES {
        assert_drawn(&out.join(figure));
    }
    let page = std::fs::read_to_string(out.join("index.html")).unwrap();
    for figure in FIGURES {
        assert!(page.contains(&format!("src=\"{figure}\"")), "index.html does not show {figure}");
    }
    let summary: Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let compared = assert_agrees(&summary, run, "summary");
    assert!(compared >= 30, "only {compared} fields in common");
    for field in ["convergence_time_s", "message_digest", "stability_planned", "gait", "seed"] {
        assert!(summary.get(field).is_some(), "summary.json lacks {field}");
    }
}

#[test]
fn the_report_of_an_in_process_run_recomputes_its_summary() {
    let dir = scratch();
    let recording = dir.path().join("walk.mcap");
    let args = [
        "run",
        "--in-process",
        "--gait",
        "free",
        "--init",
        "random",
        "--seed",
        "4",
        "--duration",
        "12",
        "--record",
        recording.to_str().unwrap(),
    ];
    let (_, run) = run_summary(&args, &dir, "run.json");
    let out = dir.path().join("report");
    report(&recording, &out);
    check_report(&out, &run);
    assert_eq!(run["gait_pattern"], "tripod-like");
    let page = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert!(
        page.contains("gait_windows.png: the run (12 s) is short enough for the gait diagram to show every step"),
        "a short run needs no windows"
    );
}

/// A run too long for one diagram to show each step: the windows at full resolution show its
/// start, its fault and its end, each step of them drawn.
#[test]
fn the_report_of_a_long_run_shows_its_start_its_fault_and_its_end_tick_by_tick() {
    let dir = scratch();
    let recording = dir.path().join("walk.mcap");
    let args = ["run", "--in-process", "--duration", "60", "--fault", "kill:L2@30", "--record", recording.to_str().unwrap()];
    let (_, run) = run_summary(&args, &dir, "run.json");
    let out = dir.path().join("report");
    report(&recording, &out);
    check_report(&out, &run);
    assert_drawn(&out.join("gait_windows.png"));
    let page = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert!(page.contains("src=\"gait_windows.png\""), "index.html does not show the windows");
    for window in ["start (0.0-", "first fault and worst fault (", "end ("] {
        assert!(page.contains(window), "the windows do not show the {window:?}");
    }
}

/// On a slope the body climbs: its height in the report is above the ground below it, and
/// the report's summary (recomputed on the recorded terrain) equals the run's.
#[test]
fn the_report_of_a_walk_up_a_slope_measures_height_above_the_slope() {
    let dir = scratch();
    let recording = dir.path().join("slope.mcap");
    let args = ["run", "--in-process", "--terrain", "slope:10", "--duration", "10", "--record", recording.to_str().unwrap()];
    let (_, run) = run_summary(&args, &dir, "run.json");
    assert!(run["final_body_pose"][2].as_f64().unwrap() > 0.2, "the body climbed: {}", run["final_body_pose"]);
    assert!((run["min_body_height_m"].as_f64().unwrap() - 0.15).abs() < 0.02, "{}", run["min_body_height_m"]);
    let out = dir.path().join("report");
    report(&recording, &out);
    check_report(&out, &run);
    let summary: Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["terrain"], "slope:10");
}

#[test]
fn the_report_of_a_multi_process_run_with_a_kill_marks_the_fault() {
    let dir = scratch();
    let recording = dir.path().join("walk.mcap");
    // One down window exactly: a patient hang deadline, so a loaded machine restarts nothing else.
    let config = support::patient_config(&dir);
    let args = [
        "run",
        "--duration",
        "6",
        "--init",
        "random",
        "--config",
        config.to_str().unwrap(),
        "--fault",
        "kill:L2@2.5",
        "--record",
        recording.to_str().unwrap(),
    ];
    let (_, run) = run_summary(&args, &dir, "run.json");
    let out = dir.path().join("report");
    report(&recording, &out);
    check_report(&out, &run);
    let page = std::fs::read_to_string(out.join("index.html")).unwrap();
    assert!(page.contains("Red: agents down (1 leg windows, 0 body windows)"), "the kill is not marked");
}

#[test]
fn a_cut_off_recording_reports_its_complete_ticks() {
    let dir = scratch();
    let recording = dir.path().join("walk.mcap");
    let args = ["run", "--in-process", "--duration", "8", "--record", recording.to_str().unwrap()];
    run_summary(&args, &dir, "run.json");
    let bytes = std::fs::read(&recording).unwrap();
    let cut = dir.path().join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
    let out = dir.path().join("report");
    let output = report(&cut, &out);
    assert!(String::from_utf8_lossy(&output.stderr).contains("the recording ends early"));
    let summary: Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let simulated = summary["sim_time_s"].as_f64().unwrap();
    assert!(simulated > 1.0 && simulated < 8.0, "{simulated} s of an 8 s run");
    for figure in FIGURES {
        assert_drawn(&out.join(figure));
    }
}

#[test]
fn a_missing_or_foreign_file_is_refused_with_exit_2() {
    let dir = scratch();
    let not_mcap = dir.path().join("notes.mcap");
    std::fs::write(&not_mcap, "not a recording").unwrap();
    for input in [dir.path().join("missing.mcap"), not_mcap] {
        let output = hexapod().arg("report").arg(&input).arg("--out").arg(dir.path().join("out")).output().unwrap();
        assert_eq!(output.status.code(), Some(2), "{}", input.display());
        assert!(String::from_utf8_lossy(&output.stderr).contains(input.file_name().unwrap().to_str().unwrap()));
    }
}

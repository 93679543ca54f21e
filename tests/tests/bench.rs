//! The benchmark commands, run briefly: they run, print their table and write the JSON
//! whose names later versions are compared by.

mod support;

use support::*;

#[test]
fn bench_throughput_reports_both_runs_their_ratio_and_the_machine() {
    let dir = scratch();
    let path = dir.path().join("throughput.json");
    let output = hexapod().args(["bench", "throughput", "--duration", "1", "--json"]).arg(&path).output().unwrap();
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let table = String::from_utf8_lossy(&output.stdout);
    for row in ["machine", "multi-process", "in-process", "ratio", "physics step", "control tick"] {
        assert!(table.contains(row), "{table}");
    }
    let document: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let throughput = &document["throughput"];
    for key in ["multi_process_rtf", "in_process_rtf", "ratio", "physics_step_us", "control_tick_us"] {
        assert!(throughput[key].as_f64().is_some_and(|v| v > 0.0), "{key}: {document}");
    }
    let ratio = throughput["multi_process_rtf"].as_f64().unwrap() / throughput["in_process_rtf"].as_f64().unwrap();
    assert!((throughput["ratio"].as_f64().unwrap() - ratio).abs() < 1e-9);
    assert!(document["machine"]["cores"].as_u64().unwrap() >= 1);
    assert!(["debug", "release"].contains(&document["machine"]["build"].as_str().unwrap()));
}

#[test]
fn bench_realtime_reports_misses_per_10k_leg_ticks_and_tick_jitter() {
    let dir = scratch();
    let path = dir.path().join("realtime.json");
    // Patient hang deadlines: a busy debug build must not restart agents mid-benchmark.
    let config = patient_config(&dir);
    let output = hexapod().args(["bench", "realtime", "--duration", "1", "--config"]).arg(&config).arg("--json").arg(&path).output().unwrap();
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    assert!(String::from_utf8_lossy(&output.stdout).contains("per 10,000"));
    let document: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let realtime = &document["realtime"];
    assert_eq!(realtime["leg_ticks"], 1200, "{document}");
    let misses = realtime["deadline_misses"].as_f64().unwrap();
    assert!((realtime["misses_per_10k"].as_f64().unwrap() - misses * 1e4 / 1200.0).abs() < 1e-9);
    assert!(realtime["tick_jitter_p99_us"].as_f64().is_some_and(|j| j >= 0.0));
    assert!(realtime["tick_jitter_max_us"].as_f64() >= realtime["tick_jitter_p99_us"].as_f64());
    assert_eq!(realtime["restarts"], 0);
}

#[test]
fn bench_throughput_refuses_bad_input_before_running() {
    let output = hexapod().args(["bench", "throughput", "--duration", "-1"]).output().unwrap();
    assert_eq!(output.status.code(), Some(2));
    let output = hexapod().args(["bench", "throughput", "--json", "/nonexistent/dir/t.json"]).output().unwrap();
    assert_eq!(output.status.code(), Some(2), "{}", String::from_utf8_lossy(&output.stderr));
}

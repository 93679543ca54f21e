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
    let rows =
        ["machine", "multi-process", "in-process", "ratio", "cpu time", "ratio bound", "legs remote", "physics step", "control tick"];
    for row in rows {
        assert!(table.contains(row), "{table}");
    }
    let document: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let throughput = &document["throughput"];
    for key in [
        "multi_process_rtf",
        "in_process_rtf",
        "ratio",
        "legs_remote_rtf",
        "physics_step_us",
        "physics_us_per_simulated_ms",
        "control_tick_us",
        "multi_process_cpu_s",
        "physics_thread_cpu_s",
        "in_process_cpu_s",
        "ratio_bound_physics_thread",
        "ratio_bound_cores",
    ] {
        assert!(throughput[key].as_f64().is_some_and(|v| v > 0.0), "{key}: {document}");
    }
    // The bounds are bounds: physics' one thread cannot spend more CPU time than the run
    // lasted, nor all processes more than the cores give (1 % for the accounting's grain).
    let value = |key: &str| throughput[key].as_f64().unwrap();
    assert!(value("physics_thread_cpu_s") < value("multi_process_cpu_s"), "{document}");
    assert!(value("ratio") <= value("ratio_bound_physics_thread") * 1.01, "{document}");
    assert!(value("ratio") <= value("ratio_bound_cores") * 1.01, "{document}");
    // The built-in robot's step, in ms of simulated time.
    let dt_ms = schemas::RobotDescription::default_robot().physics.dt * 1e3;
    let per_ms = throughput["physics_step_us"].as_f64().unwrap() / dt_ms;
    assert!((throughput["physics_us_per_simulated_ms"].as_f64().unwrap() - per_ms).abs() < 1e-6, "{document}");
    let ratio = throughput["multi_process_rtf"].as_f64().unwrap() / throughput["in_process_rtf"].as_f64().unwrap();
    assert!((throughput["ratio"].as_f64().unwrap() - ratio).abs() < 1e-9);
    assert!(document["machine"]["cores"].as_u64().unwrap() >= 1);
    // The suite runs the release build (`cargo test --workspace --release`).
    assert_eq!(document["machine"]["build"], "release");
}

#[test]
fn bench_live_times_the_run_without_the_live_view_without_a_client_and_with_one() {
    let dir = scratch();
    let path = dir.path().join("live.json");
    let output = hexapod().args(["bench", "live", "--duration", "1", "--repeats", "1", "--json"]).arg(&path).output().unwrap();
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let table = String::from_utf8_lossy(&output.stdout);
    for row in ["without live view", "live, no client", "live, one client"] {
        assert!(table.contains(row), "{table}");
    }
    let document: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let live = &document["live"];
    for key in ["without_live_view_s", "no_client_s", "one_client_s"] {
        assert_eq!(live[key].as_array().unwrap().len(), 1, "{key}: {document}");
    }
    // The client read every message the view sent it: 22 per tick (every message, health, frames),
    // and the model once a second.
    assert_eq!(live["client_messages"], live["run_messages"], "{document}");
    assert!(live["run_messages"].as_u64().unwrap() >= 200 * 22, "{document}");
    assert!(live["one_client_slowdown"].as_f64().is_some());
}

#[test]
fn bench_realtime_reports_misses_per_10k_leg_ticks_and_tick_jitter() {
    let dir = scratch();
    let path = dir.path().join("realtime.json");
    // Patient hang deadlines: a benchmark sharing 2 cores with the suite must not restart
    // agents mid-benchmark.
    let config = patient_config(&dir);
    let output =
        hexapod().args(["bench", "realtime", "--duration", "1", "--config"]).arg(&config).arg("--json").arg(&path).output().unwrap();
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
    // Every miss has its cause.
    let causes = &realtime["miss_causes"];
    assert_eq!(support::attributed_misses(causes) as f64, misses, "{causes}");
}

#[test]
fn bench_throughput_refuses_bad_input_before_running() {
    let output = hexapod().args(["bench", "throughput", "--duration", "-1"]).output().unwrap();
    assert_eq!(output.status.code(), Some(2));
    let output = hexapod().args(["bench", "throughput", "--json", "/nonexistent/dir/t.json"]).output().unwrap();
    assert_eq!(output.status.code(), Some(2), "{}", String::from_utf8_lossy(&output.stderr));
}

#[test]
fn bench_latency_reports_every_hop_of_the_robot_and_of_both_baseline_transports() {
    let dir = scratch();
    let (json, plot) = (dir.path().join("latency.json"), dir.path().join("latency.png"));
    let child = hexapod()
        .args(["bench", "latency", "--duration", "0.5", "--json"])
        .arg(&json)
        .arg("--plot")
        .arg(&plot)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let supervisor = child.id();
    let output = child.wait_with_output().unwrap();
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let table = String::from_utf8_lossy(&output.stdout);
    assert!(table.contains("baseline uds spin-block") && table.contains("hexapod iceoryx2 block"), "{table}");
    let document: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let rows = document["latency"].as_array().unwrap();
    let has = |system: &str, transport: &str, wait: &str, hop: &str| {
        rows.iter()
            .any(|r| r["system"] == system && r["transport"] == transport && r["wait"] == wait && r["hop"] == hop && r["pinned"] == false)
    };
    for hop in ["sensors", "state", "command", "reaction", "tick"] {
        assert!(has("hexapod", "iceoryx2", "block", hop), "hexapod {hop}: {document}");
        for transport in ["iceoryx2", "uds"] {
            for wait in ["block", "spin-block"] {
                assert!(has("baseline", transport, wait, hop), "baseline {transport} {wait} {hop}: {document}");
            }
        }
    }
    // The hops three legs on a loopback host daemon recorded, across Zenoh.
    for hop in ["sensors", "state", "reaction"] {
        assert!(has("hexapod", "zenoh", "block", hop), "hexapod zenoh {hop}: {document}");
    }
    for row in rows {
        // 100 ticks: 600 sensors per configuration (300 of the three bridged legs), one tick
        // hop per tick.
        let expected = match (row["hop"].as_str(), row["transport"].as_str()) {
            (Some("tick"), _) => 100,
            (_, Some("zenoh")) => 300,
            _ => 600,
        };
        assert!(row["count"].as_u64().unwrap() >= expected, "{row}");
        let p = |key: &str| row[key].as_f64().unwrap();
        assert!(
            p("p50_us") > 0.0
                && p("p50_us") <= p("p90_us")
                && p("p90_us") <= p("p99_us")
                && p("p99_us") <= p("p999_us")
                && p("p999_us") <= p("max_us"),
            "{row}"
        );
    }
    let png = std::fs::read(&plot).unwrap();
    assert!(png.starts_with(b"\x89PNG") && png.len() > 50_000, "{} bytes", png.len());
    assert_eq!(resources_of(supervisor), Vec::<String>::new(), "the runs left files behind");
}

#[test]
fn bench_latency_refuses_a_spin_budget_of_zero_before_running() {
    let output = hexapod().args(["bench", "latency", "--spin-us", "0"]).output().unwrap();
    assert_eq!(output.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&output.stderr).contains("--spin-us"));
}

/// A short soak: the kills it injects, how each healed, each process sampled, nothing left
/// behind (the hour's figures are in docs/performance.md, not here: long runs are benchmarks).
#[test]
fn bench_soak_samples_every_process_and_accounts_for_every_kill() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("soak.json");
    let output =
        hexapod().args(["bench", "soak", "--duration", "13", "--every", "4", "--sample-every", "1", "--json"]).arg(&path).output().unwrap();
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let soak = &serde_json::from_str::<serde_json::Value>(&std::fs::read_to_string(&path).unwrap()).unwrap()["soak"];
    assert_eq!(soak["stopped_by"], "end");
    let each = soak["faults"]["each"].as_array().unwrap();
    let named: Vec<&str> = each.iter().map(|f| f[0].as_str().unwrap()).collect();
    assert_eq!(named, ["kill L1 at 4.000 s", "kill L2 at 8.000 s"], "a kill every 4 s, none in the last 4 s");
    let processes = soak["processes"].as_object().unwrap();
    for name in ["supervisor", "physics", "body", "L1", "L2", "L3", "R1", "R2", "R3"] {
        assert!(processes[name]["rss_max_mb"].as_f64().unwrap() > 1.0, "{name}: {}", processes[name]);
    }
    assert_eq!(processes["L1"]["incarnations"], 2, "L1 was killed once and came back");
    assert!(soak["samples"].as_array().unwrap().len() >= 13);
    assert_eq!(soak["leftovers"], serde_json::json!({"processes": [], "shared_memory": [], "files": []}));
}

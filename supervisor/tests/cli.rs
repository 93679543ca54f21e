//! The `hexapod` command as a user runs it: outputs, exit codes and error messages.

mod support;

use support::{hexapod, scratch, stderr, stdout_json};

#[test]
fn fk_then_ik_round_trips_through_the_cli() {
    let fk = stdout_json(&hexapod(&["kinematics", "fk", "--leg", "L1", "--angles", "0.1,-0.3,1.9", "--json"]));
    assert_eq!(fk["leg"], "L1");
    for key in ["x0", "y0", "z0", "beta1", "beta2", "l1", "l2", "l3"] {
        assert!(fk["geometry"][key].is_f64(), "geometry.{key} missing: {fk}");
    }
    let foot: Vec<f64> = serde_json::from_value(fk["foot"].clone()).unwrap();
    let foot_arg = format!("{},{},{}", foot[0], foot[1], foot[2]);
    let ik = stdout_json(&hexapod(&["kinematics", "ik", "--leg", "L1", "--foot", &foot_arg, "--json"]));
    let solutions: Vec<[f64; 3]> = serde_json::from_value(ik["solutions"].clone()).unwrap();
    assert!(solutions.iter().any(|q| (q[0] - 0.1).abs() < 1e-9 && (q[1] + 0.3).abs() < 1e-9 && (q[2] - 1.9).abs() < 1e-9), "{solutions:?}");
}

#[test]
fn unreachable_foot_exits_2_with_a_reason() {
    let output = hexapod(&["kinematics", "ik", "--leg", "R2", "--foot", "1.0,-1.0,-1.0"]);
    assert_eq!(output.status.code(), Some(2));
    assert!(stderr(&output).contains("unreachable"), "{}", stderr(&output));
}

#[test]
fn unknown_leg_and_malformed_values_exit_2() {
    let output = hexapod(&["kinematics", "fk", "--leg", "L4", "--angles", "0,0,0"]);
    assert_eq!(output.status.code(), Some(2));
    assert!(stderr(&output).contains("L4"), "{}", stderr(&output));
    let output = hexapod(&["kinematics", "fk", "--leg", "L1", "--angles", "0,0"]);
    assert_eq!(output.status.code(), Some(2));
    assert!(stderr(&output).contains("three comma-separated"), "{}", stderr(&output));
}

#[test]
fn workspace_reports_the_rectangle_and_draws_it() {
    let dir = scratch();
    let png = dir.path().join("workspace.png");
    let output = hexapod(&["kinematics", "workspace", "--leg", "L2", "--height", "-0.14", "--png", png.to_str().unwrap(), "--json"]);
    let value = stdout_json(&output);
    assert!(value["largest"]["stride"].as_f64().unwrap() >= 0.2);
    assert_eq!(value["planned"]["fits"], true);
    let bytes = std::fs::read(&png).unwrap();
    assert!(bytes.starts_with(b"\x89PNG"), "not a PNG");
}

#[test]
fn workspace_png_into_a_missing_directory_is_refused() {
    let output = hexapod(&["kinematics", "workspace", "--leg", "L2", "--height", "-0.14", "--png", "/nonexistent/dir/w.png"]);
    assert_eq!(output.status.code(), Some(2));
    assert!(stderr(&output).contains("does not exist"), "{}", stderr(&output));
}

#[test]
fn config_show_output_is_a_valid_config() {
    let output = hexapod(&["config", "show"]);
    assert!(output.status.success());
    let dir = scratch();
    let file = dir.path().join("shown.toml");
    std::fs::write(&file, &output.stdout).unwrap();
    let check = hexapod(&["config", "check", file.to_str().unwrap()]);
    assert!(check.status.success(), "{}", stderr(&check));
    // And --config makes every command use it.
    let fk = hexapod(&["--config", file.to_str().unwrap(), "kinematics", "fk", "--leg", "R3", "--angles", "0,0,1"]);
    assert!(fk.status.success(), "{}", stderr(&fk));
}

/// Each broken description fails with exit code 2 and names the field.
#[test]
fn bad_descriptions_name_field_value_and_rule() {
    let shown = String::from_utf8(hexapod(&["config", "show"]).stdout).unwrap();
    let dir = scratch();
    let cases: &[(&str, &str, &str)] = &[
        ("length = 0.2\n", "length = -0.2\n", "leg.tibia.length = -0.2"),
        ("mass = 0.3\n", "mass = 0.0\n", "leg.femur.mass = 0"),
        ("max_stride = 0.2\n", "max_stride = 0.95\n", "gait.max_stride = 0.95"),
        ("\nstride = 0.1\n", "\nstride = 0.3\n", "gait.stride = 0.3"),
        ("[legs.L2]", "[legs.X9]", "legs.X9"),
        ("dt = 0.0025\n", "dt = 1e-12\n", "physics.dt"),
        ("beta2 = 0.0\n", "beta2 = -3.5\n", "legs.L1.beta2 = -3.5"),
        ("angle_max = 1.6\n", "angle_max = -1.7\n", "leg.femur.angle_max"),
    ];
    for (i, (from, to, expected)) in cases.iter().enumerate() {
        assert!(shown.contains(from), "shown config lacks {from:?}");
        let file = dir.path().join(format!("bad-{i}.toml"));
        std::fs::write(&file, shown.replacen(from, to, 1)).unwrap();
        let output = hexapod(&["config", "check", file.to_str().unwrap()]);
        assert_eq!(output.status.code(), Some(2), "{to:?} accepted");
        assert!(stderr(&output).contains(expected), "{to:?}: {}", stderr(&output));
    }
    let missing = hexapod(&["config", "check", "/nonexistent/robot.toml"]);
    assert_eq!(missing.status.code(), Some(2));
    assert!(stderr(&missing).contains("cannot read"), "{}", stderr(&missing));
}

#[test]
fn gaits_reproduce_table_2() {
    let value = stdout_json(&hexapod(&["gaits", "--stride", "0.1", "--t-swing", "1.0", "--json"]));
    let velocities: Vec<(String, f64)> = value["gaits"]
        .as_array()
        .unwrap()
        .iter()
        .map(|g| (g["gait"].as_str().unwrap().to_string(), g["velocity_mps"].as_f64().unwrap()))
        .collect();
    let expected = [("tripod", 0.100), ("tetrapod", 0.050), ("pentapod", 0.020)];
    for ((name, v), (expected_name, expected_v)) in velocities.iter().zip(expected) {
        assert_eq!(name, expected_name);
        assert!((v - expected_v).abs() < 1e-9, "{name}: {v}");
    }
    let table = hexapod(&["gaits", "--stride", "0.1"]);
    assert!(String::from_utf8_lossy(&table.stdout).contains("0.050"));
    let bad = hexapod(&["gaits", "--stride", "-1"]);
    assert_eq!(bad.status.code(), Some(2));
}

#[test]
fn run_in_process_writes_a_complete_summary() {
    let dir = scratch();
    let summary = dir.path().join("summary.json");
    let output = hexapod(&[
        "run",
        "--in-process",
        "--gait",
        "free",
        "--init",
        "random",
        "--duration",
        "2",
        "--seed",
        "3",
        "--summary",
        summary.to_str().unwrap(),
    ]);
    assert!(output.status.success(), "{}", stderr(&output));
    assert!(String::from_utf8_lossy(&output.stdout).contains("mean speed"));
    let value: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&summary).unwrap()).unwrap();
    for key in [
        "mode",
        "clock",
        "gait",
        "seed",
        "commanded_speed_mps",
        "sim_time_s",
        "wall_time_s",
        "real_time_factor",
        "physics_dt_s",
        "control_period_s",
        "distance_m",
        "mean_speed_mps",
        "speed_cv",
        "convergence_time_s",
        "gait_pattern",
        "duty_factor",
        "stability_planned",
        "stability_measured",
        "min_body_height_m",
        "body_ground_contact",
        "final_body_pose",
        "restarts",
        "messages",
        "deadline_misses",
        "record",
    ] {
        assert!(value.get(key).is_some(), "summary lacks {key}: {value}");
    }
    assert_eq!(value["mode"], "in-process");
    assert_eq!(value["final_body_pose"].as_array().unwrap().len(), 7);
    assert!((value["sim_time_s"].as_f64().unwrap() - 2.0).abs() < 1e-9);
    assert_eq!(value["messages"]["dropped"], 0);
}

#[test]
fn run_refuses_bad_input_before_starting() {
    let cases: &[(&[&str], &str)] = &[
        (&["run", "--in-process", "--gait", "crawl"], "crawl"),
        (&["run", "--in-process", "--duration", "-3"], "-3"),
        (&["run", "--in-process", "--duration", "0"], "outside the allowed (0, 3600] s"),
        (&["run", "--in-process", "--config", "/nonexistent/robot.toml"], "cannot read"),
        (&["run", "--in-process", "--summary", "/nonexistent/dir/s.json"], "does not exist"),
        (&["run", "--in-process", "--gait", "tripod", "--speed", "0.5"], "stroke"),
        (&["run", "--in-process", "--speed", "0.5"], "allowed are foot speeds up to 0.1500 m/s"),
        (&["run", "--in-process", "--speed", "-0.5"], "velocity -0.5,0.0,0.0 (VX m/s, VY m/s, WZ rad/s) is too fast"),
        (&["run", "--in-process", "--speed-profile", "0:0.1,5:0.3"], "velocity 0.3,0.0,0.0"),
        (&["run", "--in-process", "--velocity", "0,0,0.5"], "the foot of"),
        (&["run", "--in-process", "--velocity", "0,0.1,0"], "does not fit the workspace: leg L1 would need 0.200 m"),
        (&["run", "--in-process", "--velocity", "0.1,0"], "VX,VY,WZ"),
        (&["run", "--in-process", "--velocity-profile", "0:0.1,0,0;0:0.05,0,0"], "times must increase"),
        (&["run", "--in-process", "--velocity", "0.1,0,0", "--speed", "0.1"], "cannot be used with"),
        (&["run", "--in-process", "--stride", "0.3"], "gait.stride = 0.3"),
        (&["run", "--in-process", "--speed-profile", "5:0.1"], "start at time 0"),
        (&["run", "--in-process", "--speed", "nan"], "finite"),
        (&["run", "--record", "/nonexistent/dir/walk.mcap"], "does not exist"),
        (&["run", "--in-process", "--clock", "realtime"], "separate processes"),
        (&["run", "--clock", "sundial"], "sundial"),
        // Outputs that cannot be written are refused before the run, not after it.
        (&["run", "--in-process", "--summary", "/proc/x.json"], "cannot write /proc/x.json"),
        (&["run", "--record", "/proc/x.mcap"], "cannot write /proc/x.mcap"),
        (&["sweep", "--seeds", "1", "--json", "/proc/x.json"], "cannot write /proc/x.json"),
        (&["bench", "throughput", "--json", "/proc/x.json"], "cannot write /proc/x.json"),
        (&["report", "/etc/passwd", "--out", "/proc/report"], "cannot write into /proc/report"),
        // Durations have one bound everywhere.
        (&["run", "--in-process", "--duration", "1e12"], "outside the allowed (0, 3600] s"),
        (&["bench", "throughput", "--duration", "1e12"], "outside the allowed (0, 3600] s"),
        (&["bench", "realtime", "--duration", "1e12"], "outside the allowed (0, 3600] s"),
        (&["bench", "latency", "--duration", "1e12"], "outside the allowed (0, 3600] s"),
        (&["bench", "live", "--duration", "1e12"], "outside the allowed (0, 3600] s"),
        (&["sweep", "--seeds", "1", "--duration", "1e12", "--json", "x.json"], "outside the allowed (0, 3600] s"),
    ];
    for (args, expected) in cases {
        let output = hexapod(args);
        assert_eq!(output.status.code(), Some(2), "{args:?} was accepted");
        assert!(stderr(&output).contains(expected), "{args:?}: {}", stderr(&output));
        assert!(output.stdout.is_empty(), "{args:?} started anyway");
    }
}

#[test]
fn recovering_a_file_that_is_not_a_recording_is_refused_and_writes_nothing() {
    let dir = scratch();
    let out = dir.path().join("out.mcap");
    let output = hexapod(&["recover", "/etc/passwd", out.to_str().unwrap()]);
    assert_eq!(output.status.code(), Some(2), "{}", stderr(&output));
    assert!(stderr(&output).contains("not a readable MCAP recording"), "{}", stderr(&output));
    assert!(!out.exists(), "it wrote {}", out.display());
}

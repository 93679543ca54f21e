//! `hexapod sweep` as a user runs it: a small sweep's JSON shape, its figures, and shards
//! that merge into the figures of the unsharded sweep.

use std::path::Path;

mod support;

use support::hexapod;

fn sweep(dir: &Path, name: &str, extra: &[&str]) -> serde_json::Value {
    sweep_with(dir, name, &[&["--speeds", "0.05,0.1", "--duration", "2"], extra].concat())
}

/// `hexapod sweep --seeds 2` with `args`, into `dir/name`: its JSON.
fn sweep_with(dir: &Path, name: &str, args: &[&str]) -> serde_json::Value {
    let json = dir.join(name);
    let args = [&["sweep", "--seeds", "2", "--json", json.to_str().unwrap()], args].concat();
    let output = hexapod(&args);
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    serde_json::from_str(&std::fs::read_to_string(json).unwrap()).unwrap()
}

#[test]
fn a_small_sweep_reports_every_speed_and_its_shards_merge_to_the_same_figures() {
    let dir = tempfile::tempdir().unwrap();
    let plots = dir.path().join("plots");
    let whole = sweep(dir.path(), "whole.json", &["--plot", plots.to_str().unwrap()]);
    for key in ["gait", "init", "duration_s", "seeds", "speeds", "runs"] {
        assert!(!whole[key].is_null(), "{key} missing: {whole}");
    }
    assert_eq!(whole["runs"].as_array().unwrap().len(), 4);
    let speeds = whole["speeds"].as_array().unwrap();
    assert_eq!(speeds.len(), 2);
    for figure in speeds {
        for key in [
            "speed_mps",
            "runs",
            "converged_fraction",
            "convergence_s",
            "duty_factor",
            "patterns",
            "stride_m",
            "body_ground_contacts",
            "speed_cv_median",
            "stability_planned",
            "stability_measured",
        ] {
            assert!(figure.get(key).is_some(), "{key} missing: {figure}");
        }
        assert_eq!(figure["runs"], 2);
        assert!(figure["stability_planned"]["min_margin_m"].as_f64().is_some_and(f64::is_finite), "{figure}");
    }
    for png in ["convergence.png", "duty_factor.png"] {
        let bytes = std::fs::read(plots.join(png)).unwrap();
        assert!(bytes.starts_with(b"\x89PNG") && bytes.len() > 20_000, "{png}: {} bytes", bytes.len());
    }

    let first = sweep(dir.path(), "shard0.json", &["--shard", "0/3"]);
    let second = sweep(dir.path(), "shard1.json", &["--shard", "1/3"]);
    let third = sweep(dir.path(), "shard2.json", &["--shard", "2/3"]);
    assert_eq!(
        first["runs"].as_array().unwrap().len() + second["runs"].as_array().unwrap().len() + third["runs"].as_array().unwrap().len(),
        4
    );
    let merged_path = dir.path().join("merged.json");
    let shard_paths: Vec<String> = (0..3).map(|i| dir.path().join(format!("shard{i}.json")).display().to_string()).collect();
    let mut args = vec!["sweep", "merge"];
    args.extend(shard_paths.iter().map(String::as_str));
    args.extend(["--json", merged_path.to_str().unwrap()]);
    let output = hexapod(&args);
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let merged: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&merged_path).unwrap()).unwrap();
    assert_eq!(merged["speeds"], whole["speeds"], "merged shards must give the unsharded figures");

    // The same shard twice is refused.
    let twice = hexapod(&["sweep", "merge", &shard_paths[0], &shard_paths[0], "--json", merged_path.to_str().unwrap()]);
    assert_eq!(twice.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&twice.stderr).contains("more than one shard"));
}

#[test]
fn a_sweep_refuses_bad_input_before_running() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("s.json");
    for (args, expected) in [
        (vec!["sweep", "--seeds", "2", "--speeds", "0.25"], "too fast"),
        (vec!["sweep", "--seeds", "2", "--speeds", "-0.25"], "too fast"),
        (vec!["sweep", "--seeds", "0"], "--seeds"),
        (vec!["sweep", "--seeds", "2", "--shard", "3/3"], "0 <= I < N"),
        (vec!["sweep", "--seeds", "2", "--terrain", "rough:0.5"], "0.5 m is outside the allowed 0 to 0.1 m"),
        (vec!["sweep", "--seeds", "2", "--disable-rule", "rule-9"], "possible values: inhibition"),
        (vec!["sweep", "--seeds", "2", "--fault", "kill:random@4..30"], "outside the run"),
        (vec!["sweep", "--seeds", "2", "--fault", "kill:random@8..4"], "runs backwards"),
        (vec!["sweep", "--seeds", "2", "--fault", "kill:L9@5"], "allowed are L1"),
        (vec!["sweep", "--seeds", "2", "--fault", "pause:random@5"], "allowed are kill, stop and lose"),
        (vec!["sweep", "--seeds", "2", "--fault", "lose:body@5"], "the body cannot be lost"),
        (
            vec!["sweep", "--seeds", "2", "--fault", "lose:random@4..8", "--fault", "lose:random@4..8", "--fault", "lose:random@4..8"],
            "no statically stable walk is left",
        ),
        (vec!["sweep", "--seeds", "2", "--fault", "stop:random@4..8"], "wall-clock duration"),
    ] {
        let mut args = args;
        args.extend(["--json", json.to_str().unwrap()]);
        let output = hexapod(&args);
        assert_eq!(output.status.code(), Some(2), "{args:?} accepted");
        assert!(String::from_utf8_lossy(&output.stderr).contains(expected), "{args:?}: {}", String::from_utf8_lossy(&output.stderr));
        assert!(!json.exists(), "{args:?} wrote its JSON");
    }
}

/// A fault sweep: each seed without and with the fault it draws, the healing figures per
/// speed, and shards that merge into the same figures.
#[test]
fn a_fault_sweep_runs_each_seed_with_and_without_its_drawn_faults() {
    let dir = tempfile::tempdir().unwrap();
    let faults = ["--fault", "kill:random@2..3", "--duration", "7", "--speeds", "0.1"];
    let whole = sweep_with(dir.path(), "faulted.json", &faults);
    assert_eq!(whole["faults"], serde_json::json!(["kill:random@2..3"]));
    let runs = whole["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 4, "two seeds, each without and with the fault");
    let faulted: Vec<&serde_json::Value> = runs.iter().filter(|r| r.get("faults").is_some()).collect();
    assert_eq!(faulted.len(), 2);
    for run in &faulted {
        let drawn = run["faults"][0].as_str().unwrap();
        let at: f64 = drawn.split('@').nth(1).unwrap().parse().unwrap();
        assert!(drawn.starts_with("kill:") && (2.0..=3.0).contains(&at), "{drawn}");
        assert_eq!(run["restarts"].as_array().unwrap().len(), 1, "{run}");
        assert!(runs.iter().any(|twin| twin["seed"] == run["seed"] && twin.get("faults").is_none()), "no twin without the fault");
    }
    let entry = &whole["speeds"][0];
    assert_eq!(entry["runs"], 2, "the entry's usual figures are of the runs without faults");
    assert_eq!(entry["faulted_runs"]["runs"], 2);
    assert_eq!(entry["faulted_runs"]["faults"], 2);
    let healed = &entry["reconverged_after_s"];
    let nulls = healed["null"].as_u64().unwrap();
    assert!(nulls <= 2 && (nulls == 2 || healed["median"].as_f64().is_some()), "{healed}");
    assert!(entry["reconverged_after_cycles"]["null"] == healed["null"], "{entry}");
    let walked = entry["walked_fraction_of_unfaulted"]["median"].as_f64().unwrap();
    assert!(walked > 0.8 && walked < 1.2, "{walked}");

    let shards: Vec<String> = (0..2)
        .map(|i| {
            sweep_with(dir.path(), &format!("f{i}.json"), &[&faults[..], &["--shard", &format!("{i}/2")]].concat());
            dir.path().join(format!("f{i}.json")).display().to_string()
        })
        .collect();
    let merged = dir.path().join("merged.json");
    let output = hexapod(&["sweep", "merge", &shards[0], &shards[1], "--json", merged.to_str().unwrap()]);
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let merged: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&merged).unwrap()).unwrap();
    assert_eq!(merged["speeds"], whole["speeds"]);
}

/// Several grounds in one sweep: one figure per terrain and speed, each rough run on its own
/// seed's ground, and the success rate drawn against the amplitude.
#[test]
fn a_sweep_over_terrains_reports_the_success_on_each() {
    let dir = tempfile::tempdir().unwrap();
    let plots = dir.path().join("plots");
    let json = dir.path().join("terrains.json");
    let args = ["sweep", "--seeds", "2", "--speeds", "0.1", "--duration", "2", "--terrain", "flat", "--terrain", "rough:0.02"];
    let output = hexapod(&[&args[..], &["--json", json.to_str().unwrap(), "--plot", plots.to_str().unwrap()]].concat());
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let document: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(json).unwrap()).unwrap();
    assert_eq!(document["terrains"], serde_json::json!(["flat", "rough:0.02,0.3"]));
    let entries = document["speeds"].as_array().unwrap();
    assert_eq!(entries.len(), 2);
    let runs = document["runs"].as_array().unwrap();
    // A run succeeds when it walked 90 % of the commanded distance, upright, body off the
    // ground; an entry's success fraction is that of its runs.
    for run in runs {
        let walked = run["walked_fraction"].as_f64().unwrap();
        let upright = run["body_ground_contact"] == false && run["max_body_tilt_deg"].as_f64().unwrap() < 45.0;
        assert_eq!(run["success"].as_bool(), Some(upright && walked >= 0.9), "{run}");
    }
    for (entry, terrain) in entries.iter().zip(["flat", "rough:0.02,0.3"]) {
        assert_eq!(entry["terrain"], terrain);
        assert_eq!(entry["runs"], 2);
        let on_it: Vec<&serde_json::Value> = runs.iter().filter(|r| r["terrain_case"] == terrain).collect();
        let succeeded = on_it.iter().filter(|r| r["success"] == true).count() as f64 / on_it.len() as f64;
        assert_eq!(entry["success_fraction"].as_f64(), Some(succeeded), "{entry}");
        assert!(entry["walked_fraction"]["median"].as_f64().is_some(), "{entry}");
    }
    let grounds: Vec<&str> = document["runs"].as_array().unwrap().iter().map(|r| r["terrain"].as_str().unwrap()).collect();
    assert_eq!(grounds, ["flat", "flat", "rough:0.02,0.3,0", "rough:0.02,0.3,1"], "each rough run walks its seed's ground");
    let bytes = std::fs::read(plots.join("success.png")).unwrap();
    assert!(bytes.starts_with(b"\x89PNG") && bytes.len() > 20_000, "success.png: {} bytes", bytes.len());
}

/// Any body velocity, not only forward speeds: one figure per velocity, named by it; a
/// turning command has no walked fraction (its displacement is no measure of it).
#[test]
fn a_sweep_over_velocities_names_each() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("velocities.json");
    let args = ["sweep", "--seeds", "1", "--duration", "2", "--velocity", "0,0.05,0", "--velocity", "0.1,0,0.1"];
    let output = hexapod(&[&args[..], &["--json", json.to_str().unwrap()]].concat());
    assert!(output.status.success(), "{}", String::from_utf8_lossy(&output.stderr));
    let document: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(json).unwrap()).unwrap();
    let entries = document["speeds"].as_array().unwrap();
    assert_eq!(entries.iter().map(|e| e["velocity"].as_str().unwrap()).collect::<Vec<_>>(), ["0.0,0.05,0.0", "0.1,0.0,0.1"]);
    assert!(entries[0]["walked_fraction"]["median"].as_f64().is_some_and(|w| w > 0.5), "{}", entries[0]);
    assert!(entries[1]["walked_fraction"].is_null(), "{}", entries[1]);
    let both = hexapod(&["sweep", "--seeds", "1", "--speeds", "0.1", "--velocity", "0,0.05,0", "--json", "/dev/null"]);
    assert_eq!(both.status.code(), Some(2));
}

/// A sweep of lost legs: each faulted run walks on after its loss, measured on the legs left;
/// with `--on-leg-loss stop` each ends at its loss and counts as not walked on.
#[test]
fn a_loss_sweep_measures_the_walk_on_the_legs_left_or_stops_each_run_at_its_loss() {
    let dir = tempfile::tempdir().unwrap();
    let args = ["--speeds", "0.1", "--duration", "8", "--fault", "lose:random@4..6"];
    let walk_on = sweep_with(dir.path(), "walk-on.json", &args);
    let entry = &walk_on["speeds"][0];
    assert_eq!(entry["after_loss"]["runs"], 2, "{entry}");
    let faulted = || walk_on["runs"].as_array().unwrap().iter().filter(|r| r["faults"].is_array());
    assert!(faulted().all(|r| r["stopped_by"] == "end" && r["after_loss"]["speed_mps"].as_f64().is_some()));
    let stop = sweep_with(dir.path(), "stop.json", &[&args[..], &["--on-leg-loss", "stop"]].concat());
    let runs = stop["runs"].as_array().unwrap();
    assert!(runs.iter().filter(|r| r["faults"].is_array()).all(|r| r["stopped_by"] == "leg_lost"), "{runs:?}");
    assert_eq!(stop["speeds"][0]["after_loss"]["walked_on_fraction"], 0.0);
}

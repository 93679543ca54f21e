//! What the end-to-end tests share: the built binaries (found from this test executable's
//! own place in the target directory), runs with summaries, and checks that a run left
//! nothing behind.

#![allow(dead_code)] // each test binary uses a part of this

pub mod node;
pub mod provision;
pub mod python;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

/// The target directory's profile folder (`target/release`): test executables live in its
/// `deps/`.
pub fn profile_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("the test knows its own path");
    exe.parent().and_then(Path::parent).expect("test executables live in target/<profile>/deps").to_path_buf()
}

/// The binaries these tests launch (`hexapod` finds the others next to itself).
const BINARIES: [&str; 5] = ["hexapod", "latency-baseline", "physics-agent", "body-agent", "leg-agent"];

/// The `hexapod` binary of this build, checked once to exist and to be newer than every
/// source it is built from (`cargo test -p tests` does not build the other packages'
/// binaries, and would otherwise test stale ones).
pub fn hexapod() -> Command {
    Command::new(fresh_profile_dir().join("hexapod"))
}

/// [`profile_dir`], its binaries checked once to exist and to be fresh.
pub fn fresh_profile_dir() -> PathBuf {
    static CHECKED: OnceLock<()> = OnceLock::new();
    CHECKED.get_or_init(assert_binaries_fresh);
    profile_dir()
}

/// Each binary against the sources cargo's dep-info file (`<binary>.d`, written with it)
/// says it was built from: a fixed list of source folders would call a binary stale after a
/// change to a module it does not contain, which no rebuild mends.
fn assert_binaries_fresh() {
    let rebuild = "rebuild the workspace first (cargo build --release --workspace, or cargo test --release --workspace)";
    for name in BINARIES {
        let path = profile_dir().join(name);
        let built = modified(&path).unwrap_or_else(|| panic!("{} is missing: {rebuild}", path.display()));
        let dep_info = std::fs::read_to_string(profile_dir().join(format!("{name}.d"))).unwrap_or_default();
        let newest = dep_info_sources(&dep_info).filter_map(|source| Some((modified(Path::new(source))?, source))).max();
        if let Some((newest, source)) = newest {
            assert!(built >= newest, "{} is older than {source}: {rebuild}", path.display());
        }
    }
}

/// The sources of a dep-info file's first rule (`binary: source source ...`).
fn dep_info_sources(dep_info: &str) -> impl Iterator<Item = &str> {
    let first_rule = dep_info.lines().next().unwrap_or_default();
    first_rule.split_once(": ").map_or("", |(_, sources)| sources).split_whitespace()
}

fn modified(path: &Path) -> Option<std::time::SystemTime> {
    std::fs::metadata(path).ok()?.modified().ok()
}

pub fn scratch() -> tempfile::TempDir {
    tempfile::tempdir().expect("a temporary directory")
}

/// A robot description with `replace` applied to the built-in one's TOML (as `hexapod
/// config show` prints it), written to `dir/name`.
pub fn robot_config(dir: &tempfile::TempDir, name: &str, replace: &[(&str, &str)]) -> PathBuf {
    let output = hexapod().args(["config", "show"]).output().unwrap();
    assert!(output.status.success());
    let mut text = String::from_utf8(output.stdout).unwrap();
    for (from, to) in replace {
        assert!(text.contains(from), "{from:?} is not in the robot description");
        text = text.replace(from, to);
    }
    let path = dir.path().join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// A config whose hang deadlines are generous (2 s in lockstep, 400 periods on the realtime
/// clock): for tests that count restarts exactly or must equal an in-process reference, so
/// that no agent of a run that shares 2 cores with the rest of the suite is restarted for
/// being late (the lockstep deadline already discounts a late agent's wait for a core).
pub fn patient_config(dir: &tempfile::TempDir) -> PathBuf {
    robot_config(dir, "patient.toml", &[("hang_deadline = 0.05", "hang_deadline = 2.0"), ("hang_periods = 10", "hang_periods = 400")])
}

pub fn run_summary(args: &[&str], dir: &tempfile::TempDir, name: &str) -> (Output, serde_json::Value) {
    let path: PathBuf = dir.path().join(name);
    let output = hexapod().args(args).arg("--summary").arg(&path).output().expect("hexapod runs");
    assert!(output.status.success(), "{args:?}: {}", String::from_utf8_lossy(&output.stderr));
    let summary = serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    (output, summary)
}

/// The live run of `supervisor` as `hexapod ps --json` shows it, once it has simulated more
/// than `seconds` (it is walking, not starting: on a loaded machine the processes exist
/// long before the first tick).
pub fn await_sim_time(supervisor: u32, seconds: f64) -> serde_json::Value {
    let started = Instant::now();
    loop {
        let ps = hexapod().args(["ps", "--json"]).output().unwrap();
        assert!(ps.status.success(), "{}", String::from_utf8_lossy(&ps.stderr));
        let runs: serde_json::Value = serde_json::from_slice(&ps.stdout).unwrap();
        let ours = runs.as_array().unwrap().iter().find(|r| r["supervisor_pid"] == supervisor).cloned();
        if let Some(run) = ours.filter(|r| r["sim_time_s"].as_f64().unwrap() > seconds) {
            return run;
        }
        assert!(started.elapsed() < Duration::from_secs(60), "run {supervisor} never reached {seconds} s in hexapod ps");
        std::thread::sleep(Duration::from_millis(100));
    }
}

pub fn alive(pid: u64) -> bool {
    Path::new(&format!("/proc/{pid}")).exists()
        && !std::fs::read_to_string(format!("/proc/{pid}/stat")).unwrap_or_default().contains(") Z ")
}

/// None of these processes is alive.
pub fn assert_nothing_left(pids: &[u64]) {
    for pid in pids {
        assert!(!alive(*pid), "process {pid} is still running");
    }
}

pub fn pids_of(summary: &serde_json::Value) -> Vec<u64> {
    summary["pids"].as_object().unwrap().values().map(|v| v.as_u64().unwrap()).collect()
}

/// Run directories (`/tmp/hexapod-run-*`) of the supervisor with this pid, and its
/// shared-memory entries (their prefix holds the namespace `r<pid>-...`).
pub fn resources_of(supervisor: u32) -> Vec<String> {
    let mut left = Vec::new();
    for entry in std::fs::read_dir("/tmp").unwrap().flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        if !name.starts_with("hexapod-run-") {
            continue;
        }
        let info = std::fs::read_to_string(entry.path().join("run.json")).unwrap_or_default();
        let owner = serde_json::from_str::<serde_json::Value>(&info).ok().and_then(|v| v["supervisor_pid"].as_u64());
        if owner == Some(u64::from(supervisor)) {
            left.push(entry.path().display().to_string());
        }
    }
    let tag = format!("hexapod_r{supervisor}-");
    left.extend(
        std::fs::read_dir("/dev/shm")
            .unwrap()
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| n.starts_with(&tag)),
    );
    left
}

/// The pids and command lines of a process's children, from /proc.
pub fn children_of(pid: u32) -> Vec<(u32, String)> {
    let list = std::fs::read_to_string(format!("/proc/{pid}/task/{pid}/children")).unwrap_or_default();
    list.split_whitespace()
        .filter_map(|p| p.parse::<u32>().ok())
        .map(|child| {
            let cmdline = std::fs::read_to_string(format!("/proc/{child}/cmdline")).unwrap_or_default();
            (child, cmdline.replace('\0', " "))
        })
        .collect()
}

/// Wait until a process has at least `count` children.
pub fn wait_for_children(pid: u32, count: usize) -> Vec<(u32, String)> {
    let started = Instant::now();
    loop {
        let children = children_of(pid);
        if children.len() >= count {
            return children;
        }
        assert!(started.elapsed() < Duration::from_secs(60), "only {} children", children.len());
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// Open file descriptors of a process.
pub fn open_fds(pid: u32) -> usize {
    std::fs::read_dir(format!("/proc/{pid}/fd")).map_or(0, |d| d.count())
}

/// The legs' deadline misses a summary (`leg_deadline_miss_causes`) or the realtime
/// benchmark (`miss_causes`) attributes to a cause.
pub fn attributed_misses(causes: &serde_json::Value) -> u64 {
    ["physics_late", "agent_down", "agent_late", "agent_skipped"]
        .iter()
        .map(|cause| causes[cause].as_u64().unwrap_or_else(|| panic!("no {cause} in {causes}")))
        .sum()
}

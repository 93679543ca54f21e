//! The runs on this machine: each multi-process run lives in a private directory
//! `/tmp/hexapod-run-XXXXXX` (created fresh, mode 0700, so no other local user can plant the
//! robot description its agents read) holding `run.json`, which names its namespace and its
//! supervisor. A run whose supervisor is gone is *stale*: its directory, iceoryx2 root and
//! shared memory are removed by `hexapod ps --clean` or by the next run's start.
//!
//! A host daemon's part of another machine's run lives the same way in
//! `/tmp/hexapod-host-XXXXXX`, owned by the daemon: not listed as a run here, and removed
//! by the same cleaning once the daemon is gone.

use std::path::{Path, PathBuf};

use runtime::bus::{self, RunPaths};
use schemas::Namespace;
use serde::{Deserialize, Serialize};

/// Where run directories are made.
pub const RUNS_DIR: &str = "/tmp";
const PREFIX: &str = "hexapod-run-";
const HOSTED_PREFIX: &str = "hexapod-host-";

/// What `run.json` holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunInfo {
    pub namespace: String,
    pub supervisor_pid: u32,
    /// The supervisor's start time in clock ticks since boot (`/proc/PID/stat` field 22):
    /// with the pid, it tells a live supervisor from a reused pid.
    pub supervisor_start: u64,
}

/// A run directory found on this machine.
#[derive(Debug, Clone)]
pub struct FoundRun {
    pub paths: RunPaths,
    pub info: RunInfo,
    pub live: bool,
}

/// Why a run's registration, or the choice of a live run, failed.
#[derive(Debug, thiserror::Error)]
pub enum RegistryError {
    #[error("cannot create a private run directory in {RUNS_DIR}: {0}")]
    CannotCreate(std::io::Error),
    #[error("cannot read this process's start time from /proc")]
    NoStartTime,
    #[error("cannot write {path}: {source}")]
    CannotWrite { path: PathBuf, source: std::io::Error },
    /// The run named is not live (`live`: the namespaces that are).
    #[error("run {wanted:?} is not live{}", if live.is_empty() { ": no hexapod run is live on this machine".to_string() } else { format!("; live runs: {}", live.join(", ")) })]
    NotLive { wanted: String, live: Vec<String> },
    #[error("no hexapod run is live on this machine (start one with `hexapod run`)")]
    NoneLive,
    #[error("{} runs are live: choose one with --run NAMESPACE ({})", live.len(), live.join(", "))]
    SeveralLive { live: Vec<String> },
}

impl RegistryError {
    /// Whether the user asked for a run that is not there (bad input), rather than the
    /// machine failing.
    pub fn is_bad_input(&self) -> bool {
        matches!(self, RegistryError::NotLive { .. } | RegistryError::NoneLive | RegistryError::SeveralLive { .. })
    }
}

/// Create a fresh private directory for a new run and write its `run.json`.
pub fn create(namespace: &Namespace) -> Result<RunPaths, RegistryError> {
    create_with_prefix(namespace, PREFIX)
}

/// The same for a host daemon's part of a run (`namespace`: its local one).
pub fn create_hosted(namespace: &Namespace) -> Result<RunPaths, RegistryError> {
    create_with_prefix(namespace, HOSTED_PREFIX)
}

fn create_with_prefix(namespace: &Namespace, prefix: &str) -> Result<RunPaths, RegistryError> {
    let dir = tempfile::Builder::new()
        .prefix(prefix)
        .permissions(std::os::unix::fs::PermissionsExt::from_mode(0o700))
        .tempdir_in(RUNS_DIR)
        .map_err(RegistryError::CannotCreate)?
        .keep();
    let paths = RunPaths::new(namespace.clone(), dir);
    let pid = std::process::id();
    let info = RunInfo {
        namespace: namespace.to_string(),
        supervisor_pid: pid,
        supervisor_start: process_start(pid).ok_or(RegistryError::NoStartTime)?,
    };
    let json = serde_json::to_string_pretty(&info).expect("run info serialises");
    std::fs::write(paths.info_file(), json).map_err(|source| RegistryError::CannotWrite { path: paths.info_file(), source })?;
    Ok(paths)
}

/// Start time of a process (clock ticks since boot), `None` if it does not exist.
pub fn process_start(pid: u32) -> Option<u64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // The command name (field 2) is in parentheses and may hold spaces: count after it.
    let after_name = &stat[stat.rfind(')')? + 2..];
    after_name.split(' ').nth(19)?.parse().ok()
}

fn read_run(dir: &Path) -> Option<FoundRun> {
    let info: RunInfo = serde_json::from_str(&std::fs::read_to_string(dir.join("run.json")).ok()?).ok()?;
    let namespace = Namespace::new(&info.namespace).ok()?;
    let live = process_start(info.supervisor_pid) == Some(info.supervisor_start);
    Some(FoundRun { paths: RunPaths::new(namespace, dir), info, live })
}

/// Every run directory on this machine (live or stale), oldest name first. Directories
/// without a readable `run.json` are left alone: they may be a run that is just starting.
pub fn find_runs() -> Vec<FoundRun> {
    find_with_prefix(PREFIX)
}

fn find_with_prefix(prefix: &str) -> Vec<FoundRun> {
    let Ok(entries) = std::fs::read_dir(RUNS_DIR) else { return Vec::new() };
    let mut dirs: Vec<PathBuf> =
        entries.flatten().filter(|e| e.file_name().to_string_lossy().starts_with(prefix)).map(|e| e.path()).collect();
    dirs.sort();
    dirs.iter().filter_map(|dir| read_run(dir)).collect()
}

/// Remove every stale run's resources (and those of hosted parts whose daemon is gone);
/// returns the namespaces removed.
pub fn clean_stale() -> Vec<String> {
    find_runs()
        .into_iter()
        .chain(find_with_prefix(HOSTED_PREFIX))
        .filter(|run| !run.live)
        .map(|run| {
            bus::remove_run_resources(&run.paths);
            run.info.namespace
        })
        .collect()
}

/// The live run a command acts on: the one named by `namespace`, or the only live one.
pub fn choose_live(namespace: Option<&str>) -> Result<FoundRun, RegistryError> {
    let live: Vec<FoundRun> = find_runs().into_iter().filter(|r| r.live).collect();
    let names = || live.iter().map(|r| r.info.namespace.clone()).collect::<Vec<_>>();
    match namespace {
        Some(wanted) => live
            .iter()
            .find(|r| r.info.namespace == wanted)
            .cloned()
            .ok_or_else(|| RegistryError::NotLive { wanted: wanted.to_string(), live: names() }),
        None => match live.len() {
            0 => Err(RegistryError::NoneLive),
            1 => Ok(live[0].clone()),
            _ => Err(RegistryError::SeveralLive { live: names() }),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_directory_is_private_and_names_its_live_supervisor() {
        use std::os::unix::fs::PermissionsExt;
        let namespace = Namespace::new("test-runs-private").unwrap();
        let paths = create(&namespace).unwrap();
        let mode = std::fs::metadata(&paths.dir).unwrap().permissions().mode();
        assert_eq!(mode & 0o777, 0o700);
        let found = read_run(&paths.dir).unwrap();
        assert!(found.live);
        assert_eq!(found.info.supervisor_pid, std::process::id());
        bus::remove_run_resources(&paths);
        assert!(!paths.dir.exists());
    }

    #[test]
    fn a_run_whose_supervisor_is_gone_is_stale() {
        let namespace = Namespace::new("test-runs-stale").unwrap();
        let paths = create(&namespace).unwrap();
        let mut info: RunInfo = serde_json::from_str(&std::fs::read_to_string(paths.info_file()).unwrap()).unwrap();
        info.supervisor_start += 1; // as if the pid had been reused by another process
        std::fs::write(paths.info_file(), serde_json::to_string(&info).unwrap()).unwrap();
        assert!(!read_run(&paths.dir).unwrap().live);
        assert!(clean_stale().contains(&"test-runs-stale".to_string()));
        assert!(!paths.dir.exists());
    }
}

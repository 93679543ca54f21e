//! Installing the independent tools the tests check our output with (PyPI and npm packages)
//! into the target directory, once, safely when test binaries run in parallel.

use std::path::{Path, PathBuf};
use std::process::Command;

/// Where a tool set lives: `target/<name>`, next to the profile folder.
pub fn tools_dir(name: &str) -> PathBuf {
    super::profile_dir().parent().expect("the profile folder is inside the target directory").join(name)
}

/// Fill a fresh staging folder next to `dir` with `fill`, then rename it into place:
/// parallel test binaries never see half an installation. If another binary was quicker
/// (the rename fails), its installation is used when `ready` accepts it.
pub fn install_atomically(dir: &Path, fill: impl Fn(&Path) -> Result<(), String>, ready: impl Fn(&Path) -> bool) -> Result<(), String> {
    let staging = dir.with_extension(format!("staging-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&staging);
    std::fs::create_dir_all(&staging).map_err(|e| format!("cannot create {}: {e}", staging.display()))?;
    fill(&staging)?;
    match std::fs::rename(&staging, dir) {
        Ok(()) => Ok(()),
        Err(_) if ready(dir) => {
            let _ = std::fs::remove_dir_all(&staging);
            Ok(())
        }
        Err(e) => Err(format!("cannot move {} into place: {e}", staging.display())),
    }
}

/// Run an installer command; its stderr is the error if it fails.
pub fn run_installer(mut command: Command, what: &str) -> Result<(), String> {
    let output = command.output().map_err(|e| format!("cannot run {what}: {e}"))?;
    if output.status.success() { Ok(()) } else { Err(format!("{what} failed: {}", String::from_utf8_lossy(&output.stderr))) }
}

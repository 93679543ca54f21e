//! The independent MCAP reader the recording tests use: the PyPI packages `mcap` and
//! `mcap-protobuf-support`. If the machine's `python3` cannot import them, they are
//! installed once into the target directory (`target/python-mcap`, with pip's `--target`),
//! so `cargo test --workspace` needs nothing but Python 3 with pip.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

const PACKAGES: [&str; 2] = ["mcap", "mcap-protobuf-support"];

fn can_import(pythonpath: Option<&Path>) -> bool {
    let mut command = Command::new("python3");
    command.args(["-c", "import mcap, mcap_protobuf"]);
    if let Some(path) = pythonpath {
        command.env("PYTHONPATH", path);
    }
    command.output().is_ok_and(|o| o.status.success())
}

/// Install into a fresh folder next to `dir`, then rename it into place: parallel test
/// binaries never see half an installation.
fn install(dir: &Path) -> Result<(), String> {
    let staging = dir.with_extension(format!("staging-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&staging);
    let output = Command::new("python3")
        .args(["-m", "pip", "install", "--quiet", "--disable-pip-version-check", "--no-warn-script-location", "--target"])
        .arg(&staging)
        .args(PACKAGES)
        .output()
        .map_err(|e| format!("cannot run python3 -m pip: {e}"))?;
    if !output.status.success() {
        return Err(format!("pip install {} failed: {}", PACKAGES.join(" "), String::from_utf8_lossy(&output.stderr)));
    }
    match std::fs::rename(&staging, dir) {
        Ok(()) => Ok(()),
        // Another test binary was quicker: use its installation.
        Err(_) if can_import(Some(dir)) => {
            let _ = std::fs::remove_dir_all(&staging);
            Ok(())
        }
        Err(e) => Err(format!("cannot move {} into place: {e}", staging.display())),
    }
}

/// The PYTHONPATH under which `python3` imports the reader (`None`: it already does).
pub fn reader_path() -> Option<PathBuf> {
    static PATH: OnceLock<Option<PathBuf>> = OnceLock::new();
    PATH.get_or_init(|| {
        if can_import(None) {
            return None;
        }
        let dir = super::profile_dir().parent().expect("the profile folder is inside the target directory").join("python-mcap");
        if !can_import(Some(&dir)) {
            install(&dir).unwrap_or_else(|e| panic!("the recording tests need the PyPI MCAP reader: {e}"));
        }
        assert!(can_import(Some(&dir)), "python3 cannot import mcap from {}", dir.display());
        Some(dir)
    })
    .clone()
}

/// `python3 SCRIPT ARGS...` with the reader importable.
pub fn python3(script: &Path) -> Command {
    let mut command = Command::new("python3");
    command.arg(script);
    if let Some(path) = reader_path() {
        command.env("PYTHONPATH", path);
    }
    command
}

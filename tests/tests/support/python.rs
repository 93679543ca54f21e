//! The independent Python tools the tests check our output with, from PyPI: the MCAP reader
//! (`mcap`, `mcap-protobuf-support`) for the recordings, and the robotics tools (`yourdfpy`,
//! `mujoco`) for the URDF. If the machine's `python3` cannot import a set, it is installed
//! once into the target directory (`target/python-<name>`, with pip's `--target`), so
//! `cargo test --workspace` needs nothing but Python 3 with pip.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::{Mutex, OnceLock};

/// A set of PyPI packages the tests import.
pub struct PythonTools {
    /// The folder name under the target directory: `python-<name>`.
    name: &'static str,
    /// The modules a script imports (`python3 -c "import ..."` decides whether to install).
    imports: &'static str,
    /// `pip install` argument lists, run in order into the same folder.
    installs: &'static [&'static [&'static str]],
}

/// The MCAP reader of the recording tests.
pub const MCAP_READER: PythonTools =
    PythonTools { name: "mcap", imports: "mcap, mcap_protobuf", installs: &[&["mcap", "mcap-protobuf-support"]] };

/// The URDF tools: yourdfpy for forward kinematics, MuJoCo as a second physics engine.
/// yourdfpy is installed without its dependencies: it asks for `trimesh[easy]` (400 MB,
/// meshes we do not have); plain trimesh, lxml and six are all it imports.
pub const ROBOT_TOOLS: PythonTools = PythonTools {
    name: "robot",
    imports: "yourdfpy, mujoco",
    installs: &[&["--no-deps", "yourdfpy==0.0.60"], &["trimesh", "lxml", "six", "mujoco==3.3.7"]],
};

impl PythonTools {
    fn can_import(&self, pythonpath: Option<&Path>) -> bool {
        let mut command = Command::new("python3");
        command.args(["-c", &format!("import {}", self.imports)]);
        if let Some(path) = pythonpath {
            command.env("PYTHONPATH", path);
        }
        command.output().is_ok_and(|o| o.status.success())
    }

    /// Install into a fresh folder next to `dir`, then rename it into place: parallel test
    /// binaries never see half an installation.
    fn install(&self, dir: &Path) -> Result<(), String> {
        let staging = dir.with_extension(format!("staging-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&staging);
        for packages in self.installs {
            let output = Command::new("python3")
                .args(["-m", "pip", "install", "--quiet", "--disable-pip-version-check", "--no-warn-script-location", "--target"])
                .arg(&staging)
                .args(*packages)
                .output()
                .map_err(|e| format!("cannot run python3 -m pip: {e}"))?;
            if !output.status.success() {
                return Err(format!("pip install {} failed: {}", packages.join(" "), String::from_utf8_lossy(&output.stderr)));
            }
        }
        match std::fs::rename(&staging, dir) {
            Ok(()) => Ok(()),
            // Another test binary was quicker: use its installation.
            Err(_) if self.can_import(Some(dir)) => {
                let _ = std::fs::remove_dir_all(&staging);
                Ok(())
            }
            Err(e) => Err(format!("cannot move {} into place: {e}", staging.display())),
        }
    }

    /// The PYTHONPATH under which `python3` imports these tools (`None`: it already does).
    fn path(&self) -> Option<PathBuf> {
        static PATHS: OnceLock<Mutex<BTreeMap<&'static str, Option<PathBuf>>>> = OnceLock::new();
        let mut paths = PATHS.get_or_init(Default::default).lock().unwrap_or_else(|e| e.into_inner());
        paths
            .entry(self.name)
            .or_insert_with(|| {
                if self.can_import(None) {
                    return None;
                }
                let target = super::profile_dir().parent().expect("the profile folder is inside the target directory").to_path_buf();
                let dir = target.join(format!("python-{}", self.name));
                if !self.can_import(Some(&dir)) {
                    self.install(&dir).unwrap_or_else(|e| panic!("the tests need the PyPI packages {}: {e}", self.imports));
                }
                assert!(self.can_import(Some(&dir)), "python3 cannot import {} from {}", self.imports, dir.display());
                Some(dir)
            })
            .clone()
    }

    /// `python3 SCRIPT` with these tools importable.
    pub fn python3(&self, script: &Path) -> Command {
        let mut command = Command::new("python3");
        command.arg(script);
        if let Some(path) = self.path() {
            command.env("PYTHONPATH", path);
        }
        command
    }
}

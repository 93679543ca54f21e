//! The independent Python tools the tests check our output with, from PyPI: the MCAP reader
//! (`mcap`, `mcap-protobuf-support`) for the recordings, and the robotics tools (`yourdfpy`,
//! `mujoco`) for the URDF. If the machine's `python3` cannot import a set, it is installed
//! once into the target directory (`target/python-<name>`, with pip's `--target`), so
//! `cargo test --workspace` needs nothing but Python 3 with pip.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::{Mutex, OnceLock};

use super::provision::{install_atomically, run_installer, tools_dir};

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

    fn install(&self, staging: &Path) -> Result<(), String> {
        for packages in self.installs {
            let mut pip = Command::new("python3");
            pip.args(["-m", "pip", "install", "--quiet", "--disable-pip-version-check", "--no-warn-script-location", "--target"])
                .arg(staging)
                .args(*packages);
            run_installer(pip, &format!("pip install {}", packages.join(" ")))?;
        }
        Ok(())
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
                let dir = tools_dir(&format!("python-{}", self.name));
                if !self.can_import(Some(&dir)) {
                    install_atomically(&dir, |staging| self.install(staging), |dir| self.can_import(Some(dir)))
                        .unwrap_or_else(|e| panic!("the tests need the PyPI packages {}: {e}", self.imports));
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

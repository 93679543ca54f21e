//! The independent Foxglove WebSocket client the live-view tests use: the npm packages
//! `@foxglove/ws-protocol` (the protocol library of Lichtblick and Foxglove's older apps),
//! `ws` (Node 20 has no WebSocket of its own) and `protobufjs` (to decode with the advertised
//! schemas). They are installed once into the target directory (`target/node-foxglove`), so
//! the tests need nothing but Node with npm.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

const PACKAGES: [&str; 3] = ["@foxglove/ws-protocol@0.8.0", "ws@8.23.3", "protobufjs@7.6.6"];

fn can_require(dir: &Path) -> bool {
    Command::new("node")
        .args(["-e", "require('@foxglove/ws-protocol'); require('ws'); require('protobufjs/ext/descriptor')"])
        .env("NODE_PATH", dir.join("node_modules"))
        .output()
        .is_ok_and(|o| o.status.success())
}

/// Install into a fresh folder next to `dir`, then rename it into place: parallel test
/// binaries never see half an installation.
fn install(dir: &Path) -> Result<(), String> {
    let staging = dir.with_extension(format!("staging-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&staging);
    std::fs::create_dir_all(&staging).map_err(|e| format!("cannot create {}: {e}", staging.display()))?;
    let output = Command::new("npm")
        .args(["install", "--silent", "--no-audit", "--no-fund", "--no-save", "--prefix"])
        .arg(&staging)
        .args(PACKAGES)
        .output()
        .map_err(|e| format!("cannot run npm: {e}"))?;
    if !output.status.success() {
        return Err(format!("npm install {} failed: {}", PACKAGES.join(" "), String::from_utf8_lossy(&output.stderr)));
    }
    match std::fs::rename(&staging, dir) {
        Ok(()) => Ok(()),
        Err(_) if can_require(dir) => {
            let _ = std::fs::remove_dir_all(&staging);
            Ok(())
        }
        Err(e) => Err(format!("cannot move {} into place: {e}", staging.display())),
    }
}

fn packages_dir() -> PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = super::profile_dir().parent().expect("the profile folder is inside the target directory").join("node-foxglove");
        if !can_require(&dir) {
            install(&dir).unwrap_or_else(|e| panic!("the live-view tests need the npm Foxglove client: {e}"));
        }
        assert!(can_require(&dir), "node cannot require the Foxglove client from {}", dir.display());
        dir
    })
    .clone()
}

/// `node SCRIPT` with the client's packages requirable.
pub fn node(script: &Path) -> Command {
    let mut command = Command::new("node");
    command.arg(script).env("NODE_PATH", packages_dir().join("node_modules"));
    command
}

//! The independent Foxglove WebSocket client the live-view tests use: the npm packages
//! `@foxglove/ws-protocol` (the protocol library of Lichtblick and Foxglove's older apps),
//! `ws` (Node 20 has no WebSocket of its own) and `protobufjs` (to decode with the advertised
//! schemas). They are installed once into the target directory (`target/node-foxglove`), so
//! the tests need nothing but Node with npm.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use super::provision::{install_atomically, run_installer, tools_dir};

const PACKAGES: [&str; 3] = ["@foxglove/ws-protocol@0.8.0", "ws@8.23.3", "protobufjs@7.6.6"];

fn can_require(dir: &Path) -> bool {
    Command::new("node")
        .args(["-e", "require('@foxglove/ws-protocol'); require('ws'); require('protobufjs/ext/descriptor')"])
        .env("NODE_PATH", dir.join("node_modules"))
        .output()
        .is_ok_and(|o| o.status.success())
}

fn install(staging: &Path) -> Result<(), String> {
    let mut npm = Command::new("npm");
    npm.args(["install", "--silent", "--no-audit", "--no-fund", "--no-save", "--prefix"]).arg(staging).args(PACKAGES);
    run_installer(npm, &format!("npm install {}", PACKAGES.join(" ")))
}

fn packages_dir() -> PathBuf {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = tools_dir("node-foxglove");
        if !can_require(&dir) {
            install_atomically(&dir, install, can_require)
                .unwrap_or_else(|e| panic!("the live-view tests need the npm Foxglove client: {e}"));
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

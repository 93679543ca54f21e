//! Legs on other machines, over Zenoh: where each agent runs (`placement`: `--place
//! L1,L2,L3@tcp/HOST:PORT`), the daemon that starts and supervises agents on its machine
//! at a supervisor's request (`host`: `hexapod host`), what the two say to each other
//! (`protocol`), the supervisor's handle on one host (`link`), the bridge that joins
//! the two machines' iceoryx2 roots (`bridge`), and a daemon on this machine's loopback for
//! the benchmarks (`loopback`).
//!
//! A Zenoh session here is a peer that talks only to the endpoints it is given: multicast
//! scouting and gossip are off, so nothing is discovered or announced on the network, and
//! a supervisor opens one session per host it places agents on.

pub mod bridge;
pub mod host;
pub mod link;
pub mod loopback;
pub mod placement;
pub mod protocol;

pub use placement::{HostLossPolicy, Placement, PlacementError};

/// Zenoh's text of an error without the source location it ends with (`... at
/// /path/of/zenoh/src/file.rs:12.`): not for a user.
fn without_location(error: &zenoh::Error) -> String {
    error.to_string().split(" at /").next().unwrap_or_default().to_string()
}

/// Text that is not Zenoh's own JSON5 configuration.
#[derive(Debug, thiserror::Error)]
#[error("not a Zenoh configuration: {}", without_location(.source))]
pub struct ZenohConfigError {
    source: zenoh::Error,
}

/// Why a Zenoh session could not be opened.
#[derive(Debug, thiserror::Error)]
pub enum SessionError {
    #[error(transparent)]
    Config(#[from] ZenohConfigError),
    /// One of the settings [`open_session`] puts into the configuration.
    #[error("zenoh configuration {key}: {}", without_location(.source))]
    Setting { key: &'static str, source: zenoh::Error },
    #[error("{}", without_location(.source))]
    Open { source: zenoh::Error },
}

/// Zenoh's own JSON5 configuration, read (the CLI checks a file with it before anything
/// starts).
pub fn zenoh_config(text: &str) -> Result<zenoh::Config, ZenohConfigError> {
    zenoh::Config::from_json5(text).map_err(|source| ZenohConfigError { source })
}

/// A Zenoh peer session: `config` (Zenoh's own JSON5, for TLS and authentication) if given,
/// else the defaults; either way listening only on `listen` and connecting only to
/// `connect` (failing after 5 s if it cannot), with multicast scouting and gossip off.
pub fn open_session(config: Option<&str>, listen: &[String], connect: &[String]) -> Result<zenoh::Session, SessionError> {
    use zenoh::Wait;
    let mut config = match config {
        Some(text) => zenoh_config(text)?,
        None => zenoh::Config::default(),
    };
    let endpoints = |list: &[String]| serde_json::to_string(list).expect("strings serialise");
    for (key, value) in [
        ("mode", "\"peer\"".to_string()),
        ("scouting/multicast/enabled", "false".to_string()),
        ("scouting/gossip/enabled", "false".to_string()),
        ("listen/endpoints", endpoints(listen)),
        ("connect/endpoints", endpoints(connect)),
        ("connect/timeout_ms", "5000".to_string()),
        ("connect/exit_on_failure", "true".to_string()),
    ] {
        config.insert_json5(key, &value).map_err(|source| SessionError::Setting { key, source })?;
    }
    zenoh::open(config).wait().map_err(|source| SessionError::Open { source })
}

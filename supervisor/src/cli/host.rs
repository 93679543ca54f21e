//! `hexapod host`: serve this machine's part of other machines' runs (see
//! `supervisor::run::remote::host`) until SIGINT, SIGTERM or SIGHUP.

use std::path::PathBuf;

use clap::Args;
use supervisor::run::remote::host::{self, HostOptions};
use supervisor::run::remote::{self, placement};

use crate::cli::failure::Failure;
use crate::cli::values;

#[derive(Debug, Args)]
pub struct HostArgs {
    /// Zenoh endpoint to listen on (repeatable), e.g. tcp/0.0.0.0:7447; the daemon listens
    /// on nothing else, and scouting is off.
    #[arg(long, value_name = "ENDPOINT", default_value = "tcp/127.0.0.1:7447")]
    listen: Vec<String>,
    /// Zenoh's own JSON5 configuration (TLS, authentication, access control); its listen
    /// endpoints and scouting are replaced by ours.
    #[arg(long, value_name = "FILE")]
    zenoh_config: Option<PathBuf>,
}

pub fn run(args: HostArgs) -> Result<(), Failure> {
    for endpoint in &args.listen {
        if !placement::is_tcp_endpoint(endpoint) {
            return Err(Failure::BadInput(format!("--listen {endpoint:?}: expected tcp/HOST:PORT (only the TCP transport is built in)")));
        }
    }
    let zenoh_config = match &args.zenoh_config {
        Some(path) => {
            let bad = |e: String| Failure::BadInput(format!("--zenoh-config {}: {e}", path.display()));
            let text = std::fs::read_to_string(path).map_err(|e| bad(e.to_string()))?;
            remote::zenoh_config(&text).map_err(|e| bad(e.to_string()))?;
            Some(text)
        }
        None => None,
    };
    let stop = values::stop_on_signals()?;
    let options = HostOptions { listen: args.listen.clone(), zenoh_config };
    host::serve(&options, &stop, |name| {
        eprintln!("hexapod host {name}: listening on {} (unauthenticated unless --zenoh-config sets it up)", args.listen.join(", "));
    })
    .map_err(Failure::from)
}

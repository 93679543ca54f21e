//! The supervisor's control socket (`run.dir/control.sock`, a Unix stream socket inside the
//! run's private directory): one request line, one JSON reply line. `hexapod ps` asks a run
//! for its `status`; `hexapod fault` asks it to `kill L2` or `stop R1 0.5` — the supervisor
//! sends the signal itself, so it can time detection and restart from the signal.

use std::io::{BufRead, BufReader, Write};
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::{Path, PathBuf};
use std::time::Duration;

use schemas::AgentId;

use crate::run::faults::FaultKind;

/// Why a control request or its reply failed.
#[derive(Debug, thiserror::Error)]
pub enum ControlError {
    /// A request the supervisor does not understand (the reason is the reply).
    #[error("{0}")]
    BadRequest(String),
    #[error("cannot read the request: {0}")]
    Unreadable(std::io::Error),
    #[error("cannot open the control socket {path}: {source}")]
    Bind { path: PathBuf, source: std::io::Error },
    #[error("the run is not answering on {path}: {source}")]
    NotAnswering { path: PathBuf, source: std::io::Error },
    #[error("no reply from the run within {seconds} s: {source}")]
    NoReply { seconds: f64, source: std::io::Error },
    #[error("bad reply {line:?}: {source}")]
    BadReply { line: String, source: serde_json::Error },
}

/// What a client asks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Request {
    Status,
    Fault { kind: FaultKind, target: AgentId },
}

impl Request {
    pub fn to_line(self) -> String {
        match self {
            Request::Status => "status".into(),
            Request::Fault { kind: FaultKind::Kill, target } => format!("kill {target}"),
            Request::Fault { kind: FaultKind::Lose, target } => format!("lose {target}"),
            Request::Fault { kind: FaultKind::Stop { seconds }, target } => format!("stop {target} {seconds}"),
        }
    }

    pub fn parse(line: &str) -> Result<Request, ControlError> {
        let agent = |text: &str| text.parse::<AgentId>().map_err(|e| ControlError::BadRequest(e.to_string()));
        let words: Vec<&str> = line.split_whitespace().collect();
        match words.as_slice() {
            ["status"] => Ok(Request::Status),
            ["kill", target] => Ok(Request::Fault { kind: FaultKind::Kill, target: agent(target)? }),
            ["lose", target] => match agent(target)? {
                AgentId::Body => Err(ControlError::BadRequest("the body cannot be lost: allowed are the legs L1..R3".into())),
                leg => Ok(Request::Fault { kind: FaultKind::Lose, target: leg }),
            },
            ["stop", target, seconds] => {
                let seconds =
                    seconds.parse::<f64>().ok().filter(|s| s.is_finite() && *s > 0.0).ok_or_else(|| {
                        ControlError::BadRequest(format!("stop duration {seconds:?} must be a positive number of seconds"))
                    })?;
                Ok(Request::Fault { kind: FaultKind::Stop { seconds }, target: agent(target)? })
            }
            _ => Err(ControlError::BadRequest(format!(
                "unknown request {line:?}: allowed are status, kill AGENT, stop AGENT SECONDS, lose LEG"
            ))),
        }
    }
}

/// The supervisor's end: accepts without blocking the run.
#[derive(Debug)]
pub struct ControlSocket {
    listener: UnixListener,
}

/// A request waiting for its reply.
#[derive(Debug)]
pub struct Pending {
    pub request: Result<Request, ControlError>,
    stream: UnixStream,
}

impl Pending {
    pub fn reply(mut self, json: &serde_json::Value) {
        // A client that went away is not the run's problem.
        let _ = writeln!(self.stream, "{json}");
    }
}

impl ControlSocket {
    pub fn bind(path: &Path) -> Result<ControlSocket, ControlError> {
        let bind_error = |source| ControlError::Bind { path: path.to_path_buf(), source };
        let listener = UnixListener::bind(path).map_err(bind_error)?;
        listener.set_nonblocking(true).map_err(bind_error)?;
        Ok(ControlSocket { listener })
    }

    /// Requests that arrived since the last call (each read with a short timeout).
    pub fn poll(&self) -> Vec<Pending> {
        let mut pending = Vec::new();
        while let Ok((stream, _)) = self.listener.accept() {
            let _ = stream.set_nonblocking(false);
            let _ = stream.set_read_timeout(Some(Duration::from_millis(200)));
            let mut line = String::new();
            let request = match BufReader::new(&stream).read_line(&mut line) {
                Ok(_) => Request::parse(line.trim()),
                Err(e) => Err(ControlError::Unreadable(e)),
            };
            pending.push(Pending { request, stream });
        }
        pending
    }
}

/// The client's end: send one request to a run, wait for its reply.
pub fn ask(socket: &Path, request: Request, timeout: Duration) -> Result<serde_json::Value, ControlError> {
    let not_answering = |source| ControlError::NotAnswering { path: socket.to_path_buf(), source };
    let mut stream = UnixStream::connect(socket).map_err(not_answering)?;
    stream.set_read_timeout(Some(timeout)).map_err(not_answering)?;
    writeln!(stream, "{}", request.to_line()).map_err(not_answering)?;
    let mut line = String::new();
    BufReader::new(&stream).read_line(&mut line).map_err(|source| ControlError::NoReply { seconds: timeout.as_secs_f64(), source })?;
    serde_json::from_str(&line).map_err(|source| ControlError::BadReply { line, source })
}

#[cfg(test)]
mod tests {
    use schemas::LegId;

    use super::*;

    #[test]
    fn requests_round_trip_through_their_lines() {
        for request in [
            Request::Status,
            Request::Fault { kind: FaultKind::Kill, target: AgentId::Leg(LegId::L2) },
            Request::Fault { kind: FaultKind::Stop { seconds: 0.5 }, target: AgentId::Body },
        ] {
            assert_eq!(Request::parse(&request.to_line()).ok(), Some(request));
        }
        assert!(Request::parse("kill physics").unwrap_err().to_string().contains("clock"));
        assert!(Request::parse("stop L1 -1").unwrap_err().to_string().contains("positive"));
        assert!(Request::parse("dance").unwrap_err().to_string().contains("allowed are"));
    }

    #[test]
    fn a_request_is_answered_over_the_socket() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("control.sock");
        let socket = ControlSocket::bind(&path).unwrap();
        let client = std::thread::spawn({
            let path = path.clone();
            move || ask(&path, Request::Status, Duration::from_secs(5))
        });
        let pending = loop {
            if let Some(p) = socket.poll().pop() {
                break p;
            }
            std::thread::sleep(Duration::from_millis(5));
        };
        assert_eq!(pending.request.as_ref().ok(), Some(&Request::Status));
        pending.reply(&serde_json::json!({"ok": true}));
        assert_eq!(client.join().unwrap().unwrap()["ok"], true);
    }
}

//! The live view's front door, so that every Foxglove-protocol client can connect.
//!
//! The `foxglove` crate's server negotiates the WebSocket subprotocol `foxglove.sdk.v1` (and
//! `.v1.1`) only. Lichtblick, Foxglove's older apps and the `@foxglove/ws-protocol` client
//! offer the same protocol under its first name, `foxglove.websocket.v1`, and get HTTP 400.
//! The front listens on the user's address; for each connection it reads the client's HTTP
//! upgrade request, renames an offered `foxglove.websocket.v1` to `foxglove.sdk.v1` when
//! the client offers no `foxglove.sdk.*` name itself, hands the request to the server on a
//! loopback port, renames the server's choice back in its answer, and from then on copies
//! bytes both ways untouched. Clients that speak `foxglove.sdk.v1` pass through unchanged.

use std::io::{self, Read, Write};
use std::net::{Shutdown, SocketAddr, TcpListener, TcpStream};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;

const SDK_V1: &str = "foxglove.sdk.v1";
const WEBSOCKET_V1: &str = "foxglove.websocket.v1";
const SDK_PREFIX: &str = "foxglove.sdk.";
const PROTOCOL_HEADER: &str = "sec-websocket-protocol";

/// An HTTP request or response head larger than this is not a WebSocket handshake.
const MAX_HEAD: usize = 64 * 1024;

/// The listening front; stops accepting when dropped.
#[derive(Debug)]
pub struct LiveFront {
    address: SocketAddr,
    stopping: Arc<AtomicBool>,
    acceptor: Option<JoinHandle<()>>,
}

impl LiveFront {
    /// Accept on `listener`, passing every connection on to the server at `server`.
    pub fn start(listener: TcpListener, server: SocketAddr) -> io::Result<LiveFront> {
        let address = listener.local_addr()?;
        let stopping = Arc::new(AtomicBool::new(false));
        let stop = Arc::clone(&stopping);
        let acceptor = std::thread::Builder::new().name("live-front".into()).spawn(move || {
            for client in listener.incoming() {
                if stop.load(Ordering::Relaxed) {
                    break;
                }
                // A client that goes away mid-handshake is its own business.
                if let Ok(client) = client {
                    let _ = std::thread::Builder::new().name("live-front-client".into()).spawn(move || {
                        let _ = pass_on(client, server);
                    });
                }
            }
        })?;
        Ok(LiveFront { address, stopping, acceptor: Some(acceptor) })
    }

    /// Where clients connect.
    pub fn address(&self) -> SocketAddr {
        self.address
    }
}

impl Drop for LiveFront {
    fn drop(&mut self) {
        self.stopping.store(true, Ordering::Relaxed);
        // Wake the acceptor from `accept` so that it sees the flag.
        let _ = TcpStream::connect(self.address);
        if let Some(acceptor) = self.acceptor.take() {
            let _ = acceptor.join();
        }
    }
}

/// One connection: the handshake with the names translated, then bytes both ways.
fn pass_on(mut client: TcpStream, server: SocketAddr) -> io::Result<()> {
    let (request, early) = read_head(&mut client)?;
    let (request, renamed) = offer_sdk_name(&request);
    let mut upstream = TcpStream::connect(server)?;
    upstream.write_all(request.as_bytes())?;
    upstream.write_all(&early)?;
    let (response, early) = read_head(&mut upstream)?;
    let response = if renamed { answer_with_websocket_name(&response) } else { response };
    client.write_all(response.as_bytes())?;
    client.write_all(&early)?;
    let (mut client_reader, mut upstream_writer) = (client.try_clone()?, upstream.try_clone()?);
    let to_server = std::thread::Builder::new().name("live-front-up".into()).spawn(move || {
        let _ = io::copy(&mut client_reader, &mut upstream_writer);
        let _ = upstream_writer.shutdown(Shutdown::Both);
    })?;
    let _ = io::copy(&mut upstream, &mut client);
    let _ = client.shutdown(Shutdown::Both);
    let _ = to_server.join();
    Ok(())
}

/// Read an HTTP head (up to and with the blank line); returns it and any bytes read past it.
fn read_head(stream: &mut TcpStream) -> io::Result<(String, Vec<u8>)> {
    let mut bytes = Vec::with_capacity(1024);
    let mut buffer = [0u8; 4096];
    loop {
        if let Some(end) = bytes.windows(4).position(|w| w == b"\r\n\r\n") {
            let rest = bytes.split_off(end + 4);
            let head = String::from_utf8(bytes).map_err(|_| io::Error::new(io::ErrorKind::InvalidData, "an HTTP head is text"))?;
            return Ok((head, rest));
        }
        if bytes.len() > MAX_HEAD {
            return Err(io::Error::new(io::ErrorKind::InvalidData, "HTTP head too large"));
        }
        let read = stream.read(&mut buffer)?;
        if read == 0 {
            return Err(io::ErrorKind::UnexpectedEof.into());
        }
        bytes.extend_from_slice(&buffer[..read]);
    }
}

/// The subprotocol header's value in an HTTP head, as (line index, value).
fn protocol_header(lines: &[&str]) -> Option<(usize, String)> {
    lines.iter().enumerate().find_map(|(i, line)| {
        let (name, value) = line.split_once(':')?;
        name.trim().eq_ignore_ascii_case(PROTOCOL_HEADER).then(|| (i, value.trim().to_string()))
    })
}

fn with_header(head: &str, index: usize, value: &str) -> String {
    let lines: Vec<&str> = head.split("\r\n").collect();
    let name = lines[index].split_once(':').map_or(PROTOCOL_HEADER, |(name, _)| name);
    let replaced = format!("{name}: {value}");
    lines.iter().enumerate().map(|(i, line)| if i == index { replaced.as_str() } else { line }).collect::<Vec<_>>().join("\r\n")
}

/// The request with `foxglove.websocket.v1` offered as `foxglove.sdk.v1` if the client
/// offers no `foxglove.sdk.*` name; whether it was renamed.
fn offer_sdk_name(request: &str) -> (String, bool) {
    let lines: Vec<&str> = request.split("\r\n").collect();
    let Some((index, value)) = protocol_header(&lines) else { return (request.to_string(), false) };
    let offered: Vec<&str> = value.split(',').map(str::trim).collect();
    if !offered.contains(&WEBSOCKET_V1) || offered.iter().any(|name| name.starts_with(SDK_PREFIX)) {
        return (request.to_string(), false);
    }
    let renamed: Vec<&str> = offered.iter().map(|&name| if name == WEBSOCKET_V1 { SDK_V1 } else { name }).collect();
    (with_header(request, index, &renamed.join(", ")), true)
}

/// The server's answer with its chosen `foxglove.sdk.v1` named as the client offered it.
fn answer_with_websocket_name(response: &str) -> String {
    let lines: Vec<&str> = response.split("\r\n").collect();
    match protocol_header(&lines) {
        Some((index, value)) if value == SDK_V1 => with_header(response, index, WEBSOCKET_V1),
        _ => response.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const REQUEST: &str = "GET / HTTP/1.1\r\nHost: x\r\nUpgrade: websocket\r\nSec-WebSocket-Protocol: foxglove.websocket.v1\r\n\r\n";

    #[test]
    fn the_first_name_is_offered_to_the_server_as_the_sdk_name_and_answered_back_in_it() {
        let (request, renamed) = offer_sdk_name(REQUEST);
        assert!(renamed);
        assert!(request.contains("Sec-WebSocket-Protocol: foxglove.sdk.v1\r\n"), "{request}");
        assert!(request.ends_with("\r\n\r\n"));
        let response = "HTTP/1.1 101 Switching Protocols\r\nsec-websocket-protocol: foxglove.sdk.v1\r\n\r\n";
        assert_eq!(
            answer_with_websocket_name(response),
            "HTTP/1.1 101 Switching Protocols\r\nsec-websocket-protocol: foxglove.websocket.v1\r\n\r\n"
        );
    }

    #[test]
    fn a_client_that_offers_an_sdk_name_passes_unchanged() {
        let both = REQUEST.replace("foxglove.websocket.v1", "foxglove.websocket.v1, foxglove.sdk.v1.1");
        assert_eq!(offer_sdk_name(&both), (both.clone(), false));
        let sdk = REQUEST.replace("foxglove.websocket.v1", "foxglove.sdk.v1");
        assert_eq!(offer_sdk_name(&sdk), (sdk.clone(), false));
    }

    #[test]
    fn a_request_without_the_header_passes_unchanged_for_the_server_to_refuse() {
        let plain = "GET / HTTP/1.1\r\nHost: x\r\n\r\n";
        assert_eq!(offer_sdk_name(plain), (plain.to_string(), false));
    }
}

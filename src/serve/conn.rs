//! Connections: the accept loop and HTTP/1.1 on each connection.
//!
//! Every connection gets a thread of its own with its own read and write timeouts, so a
//! client that stops reading (or never sends its request) holds up only itself: it is
//! dropped after [`STALL`] without progress, and no other connection ever waits behind
//! it — neither in a queue of connections nor behind a pool thread it occupies. Request
//! heads are parsed by `httparse`; only `GET` without a body is served, so a request
//! that has a body is answered and its connection closed rather than read on.

use std::io::{self, Read as _, Write as _};
use std::net::{Shutdown, SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

use super::http::{self, Response};
use super::Shared;

/// How long a connection may make no progress — no byte of a request arrives, or no
/// byte of a response is taken — before it is dropped.
const STALL: Duration = Duration::from_secs(30);

/// Connections served at once; more are told to come back (503) and closed, so that a
/// flood of connections cannot exhaust the process's threads.
const MAX_CONNECTIONS: usize = 64;

/// The longest request head read (the page sends a few hundred bytes).
const MAX_HEAD: usize = 16 * 1024;

/// Bodies up to this size go out in one write with their head.
const SMALL_BODY: usize = 64 * 1024;

/// Binds 127.0.0.1:`port` (0: any free port).
pub(super) fn bind(port: u16) -> io::Result<(TcpListener, SocketAddr)> {
    let listener = TcpListener::bind(("127.0.0.1", port))?;
    let addr = listener.local_addr()?;
    Ok((listener, addr))
}

/// The accept loop, on a thread of its own until [`wake`] after `stop` is set.
pub(super) fn spawn_acceptor(listener: TcpListener, shared: Shared, stop: Arc<AtomicBool>) -> JoinHandle<()> {
    let port = listener.local_addr().map_or(0, |a| a.port());
    let live = Arc::new(AtomicUsize::new(0));
    std::thread::spawn(move || {
        for stream in listener.incoming() {
            if stop.load(Ordering::SeqCst) {
                break;
            }
            let Ok(stream) = stream else {
                // A connection that failed before `accept` is its client's problem; out
                // of descriptors, a pause lets open connections finish.
                std::thread::sleep(Duration::from_millis(10));
                continue;
            };
            if live.fetch_add(1, Ordering::SeqCst) >= MAX_CONNECTIONS {
                live.fetch_sub(1, Ordering::SeqCst);
                refuse_busy(stream);
                continue;
            }
            let (shared, ours) = (shared.clone(), live.clone());
            let spawned = std::thread::Builder::new().name("morphmix-http".into()).spawn(move || {
                serve(stream, port, &shared);
                ours.fetch_sub(1, Ordering::SeqCst);
            });
            if spawned.is_err() {
                // The system has no thread to give: this connection closes unanswered.
                live.fetch_sub(1, Ordering::SeqCst);
            }
        }
    })
}

/// Unblocks the accept loop so that it sees its stop flag.
pub(super) fn wake(addr: SocketAddr) {
    let _ = TcpStream::connect_timeout(&addr, Duration::from_secs(1));
}

fn refuse_busy(mut stream: TcpStream) {
    let _ = stream.set_write_timeout(Some(Duration::from_secs(1)));
    let response = Response::text(503, "too many connections; try again");
    let _ = write_response(&mut stream, &response, false);
}

/// What a request head says, owned so that the read buffer can move on.
struct Head {
    method: String,
    target: String,
    keep_alive: bool,
    has_body: bool,
    host_ok: bool,
}

/// Serves requests on one connection until the client closes it, stalls, or a request
/// says `Connection: close`.
fn serve(mut stream: TcpStream, port: u16, shared: &Shared) {
    // A failure to set a timeout leaves the connection without one; refuse it instead.
    if stream.set_read_timeout(Some(STALL)).is_err() || stream.set_write_timeout(Some(STALL)).is_err() {
        return;
    }
    // Responses are whole writes already; Nagle would only delay small ones.
    let _ = stream.set_nodelay(true);
    let mut buffer = Vec::with_capacity(4096);
    loop {
        let head = match read_head(&mut stream, &mut buffer, port) {
            Ok(Some(head)) => head,
            Ok(None) => return,
            Err(response) => {
                let _ = write_response(&mut stream, &response, false);
                return;
            }
        };
        let response = if head.host_ok {
            http::answer(&head.method, &head.target, shared)
        } else {
            // A page elsewhere that resolves its own name to 127.0.0.1 cannot read us.
            Response::text(403, "the Host must be 127.0.0.1 or localhost")
        };
        let keep_alive = head.keep_alive && !head.has_body;
        if write_response(&mut stream, &response, keep_alive).is_err() || !keep_alive {
            let _ = stream.shutdown(Shutdown::Write);
            return;
        }
    }
}

/// Reads one request head from `buffer` and the stream. `Ok(None)`: the client closed
/// (or stalled) between requests; `Err`: a response that ends the connection.
fn read_head(stream: &mut TcpStream, buffer: &mut Vec<u8>, port: u16) -> Result<Option<Head>, Response> {
    loop {
        if !buffer.is_empty() {
            let mut headers = [httparse::EMPTY_HEADER; 64];
            let mut request = httparse::Request::new(&mut headers);
            match request.parse(buffer) {
                Ok(httparse::Status::Complete(length)) => {
                    let head = head_of(&request, port);
                    buffer.drain(..length);
                    return Ok(Some(head));
                }
                Ok(httparse::Status::Partial) if buffer.len() < MAX_HEAD => {}
                Ok(httparse::Status::Partial) | Err(httparse::Error::TooManyHeaders) => {
                    return Err(Response::text(431, "the request head is too large"));
                }
                Err(_) => return Err(Response::text(400, "not an HTTP/1.1 request")),
            }
        }
        let mut chunk = [0u8; 4096];
        match stream.read(&mut chunk) {
            Ok(0) => return Ok(None),
            Ok(n) => buffer.extend_from_slice(&chunk[..n]),
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(_) if buffer.is_empty() => return Ok(None),
            Err(_) => return Err(Response::text(408, "the request head did not arrive in time")),
        }
    }
}

fn head_of(request: &httparse::Request<'_, '_>, port: u16) -> Head {
    let value = |name: &str| {
        request
            .headers
            .iter()
            .find(|h| h.name.eq_ignore_ascii_case(name))
            .map(|h| String::from_utf8_lossy(h.value).trim().to_ascii_lowercase())
    };
    let connection = value("connection").unwrap_or_default();
    let tokens = || connection.split(',').map(str::trim);
    // HTTP/1.1 keeps the connection unless told otherwise; HTTP/1.0 only when asked.
    let keep_alive =
        if request.version == Some(0) { tokens().any(|t| t == "keep-alive") } else { !tokens().any(|t| t == "close") };
    let has_body = value("transfer-encoding").is_some()
        || value("content-length").is_some_and(|l| l.parse::<u64>().map_or(true, |n| n > 0));
    Head {
        method: request.method.unwrap_or_default().to_owned(),
        target: request.path.unwrap_or_default().to_owned(),
        keep_alive,
        has_body,
        host_ok: value("host").is_none_or(|h| host_is_local(&h, port)),
    }
}

/// Whether a `Host` header names this server on the loopback interface.
fn host_is_local(host: &str, port: u16) -> bool {
    let (name, host_port) = match host.rsplit_once(':') {
        Some((name, p)) => (name, p.parse::<u16>().ok()),
        None => (host, None),
    };
    matches!(name, "127.0.0.1" | "localhost") && host_port.is_none_or(|p| p == port)
}

fn write_response(stream: &mut TcpStream, response: &Response, keep_alive: bool) -> io::Result<()> {
    let head = response.head(keep_alive);
    if response.body.len() <= SMALL_BODY {
        let mut whole = Vec::with_capacity(head.len() + response.body.len());
        whole.extend_from_slice(head.as_bytes());
        whole.extend_from_slice(&response.body);
        stream.write_all(&whole)?;
    } else {
        stream.write_all(head.as_bytes())?;
        stream.write_all(&response.body)?;
    }
    stream.flush()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_loopback_hosts_of_this_port_are_served() {
        for good in ["127.0.0.1:8080", "localhost:8080", "127.0.0.1", "localhost"] {
            assert!(host_is_local(good, 8080), "{good}");
        }
        for bad in ["127.0.0.1:8081", "evil.example:8080", "evil.example", "127.0.0.2:8080", "localhost.evil:8080"] {
            assert!(!host_is_local(bad, 8080), "{bad}");
        }
    }

    fn head(text: &str) -> Head {
        let mut headers = [httparse::EMPTY_HEADER; 16];
        let mut request = httparse::Request::new(&mut headers);
        assert!(request.parse(text.as_bytes()).expect("parses").is_complete());
        head_of(&request, 80)
    }

    #[test]
    fn keep_alive_and_bodies_follow_the_request() {
        assert!(head("GET / HTTP/1.1\r\nHost: localhost\r\n\r\n").keep_alive);
        assert!(!head("GET / HTTP/1.1\r\nConnection: Close\r\n\r\n").keep_alive);
        assert!(!head("GET / HTTP/1.0\r\n\r\n").keep_alive);
        assert!(head("GET / HTTP/1.0\r\nConnection: keep-alive\r\n\r\n").keep_alive);
        assert!(!head("GET / HTTP/1.1\r\nContent-Length: 0\r\n\r\n").has_body);
        assert!(head("POST / HTTP/1.1\r\nContent-Length: 5\r\n\r\n").has_body);
        assert!(head("POST / HTTP/1.1\r\nTransfer-Encoding: chunked\r\n\r\n").has_body);
        assert!(head("GET / HTTP/1.1\r\nContent-Length: x\r\n\r\n").has_body);
        assert!(!head("GET / HTTP/1.1\r\nHost: evil.example\r\n\r\n").host_ok);
    }
}

//! Connections: the accept loop and HTTP/1.1 on each connection.
//!
//! Every connection gets a thread of its own, and there are never more than
//! [`MAX_CONNECTIONS`] of them, so that a flood of connections cannot exhaust the
//! process's threads, and no connection ever waits behind another — neither in a queue
//! of connections nor behind a pool thread another occupies.
//!
//! A connection that does not send its request cannot keep its thread: the whole
//! request head must arrive within [`HEAD_TIME`] of the accept, or of the end of the
//! previous response on a kept-alive connection. That is one deadline for the head, not
//! a timeout per read, so a client that trickles a header line at a time gains nothing
//! over one that sends nothing; it also bounds how long a kept-alive connection may sit
//! idle. A head that is late gets 408 (a connection idle between requests is just
//! closed).
//!
//! When every thread is taken, the newcomer is not turned away: the connection that has
//! waited longest for a request head — one that has not yet sent a whole head, or that
//! is idle between requests — is shut down to make room (the [`Registry`]). A
//! connection that is answering a request is never shed: a write of its response may
//! stall for [`STALL`], so a client that stops reading is dropped after that. The
//! newcomer is told to come back (503) only when all [`MAX_CONNECTIONS`] are answering.
//!
//! Request heads are parsed by `httparse`, from any [`Read`] (a socket under its
//! deadline, or bytes in the tests and the fuzz target). Only `GET` without a body is
//! served, so a request that has a body is answered and its connection closed rather
//! than read on; a head whose framing is ambiguous (two `Content-Length`s, one that is
//! not a number, one beside `Transfer-Encoding`) or whose `Host` is malformed is refused
//! with 400.

use std::io::{self, Read, Write};
use std::net::{Shutdown, SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Condvar, Mutex, MutexGuard, PoisonError};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use super::http::{self, Response};
use super::Shared;

/// How long a request head may take to arrive whole, from the accept or from the end of
/// the previous response. The page's requests are a few hundred bytes sent at once, and
/// it polls every 250 ms, so a kept-alive connection of the page is never idle this long.
const HEAD_TIME: Duration = Duration::from_secs(5);

/// How long a write of a response may make no progress (the client takes no byte)
/// before the connection is dropped.
const STALL: Duration = Duration::from_secs(30);

/// Connection threads at most.
const MAX_CONNECTIONS: usize = 64;

/// How long the acceptor waits for a shed connection's thread to end. A shut-down
/// socket wakes its thread at once; this only bounds a thread that the system is slow
/// to schedule.
const SHED_WAIT: Duration = Duration::from_secs(1);

/// The longest request head read (the page sends a few hundred bytes).
const MAX_HEAD: usize = 16 * 1024;

/// The most header fields a head may have.
const MAX_HEADERS: usize = 64;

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
    let registry = Arc::new(Registry::default());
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
            let accepted = Instant::now();
            let Some(ticket) = Registry::admit(&registry, &stream) else {
                refuse_busy(stream);
                continue;
            };
            let shared = shared.clone();
            // If the system has no thread to give, the closure is dropped with its
            // ticket, which frees the slot, and the connection closes unanswered.
            let _ = std::thread::Builder::new()
                .name("morphmix-http".into())
                .spawn(move || serve(stream, accepted, port, &shared, &ticket));
        }
    })
}

/// Unblocks the accept loop so that it sees its stop flag.
pub(super) fn wake(addr: SocketAddr) {
    let _ = TcpStream::connect_timeout(&addr, Duration::from_secs(1));
}

fn refuse_busy(stream: TcpStream) {
    let _ = stream.set_write_timeout(Some(Duration::from_secs(1)));
    let response = Response::text(503, "too many connections; try again");
    let _ = write_response(&stream, &response, false);
}

/// The live connections, one slot per connection thread, with what each is doing, so
/// that a newcomer can take the place of one that is only waiting.
#[derive(Default)]
struct Registry {
    slots: Mutex<Slots>,
    /// Signalled when a slot is freed.
    freed: Condvar,
}

#[derive(Default)]
struct Slots {
    next_id: u64,
    live: Vec<Slot>,
}

struct Slot {
    id: u64,
    /// Since when the connection has been waiting for a request head (accepted, or
    /// answered its last request); `None` while it answers one.
    waiting_since: Option<Instant>,
    /// Shut down to make room; its thread is on its way out.
    shed: bool,
    /// The socket, for shutting it down from the acceptor.
    handle: TcpStream,
}

impl Registry {
    fn lock(&self) -> MutexGuard<'_, Slots> {
        // A slot list is consistent after every statement, so a poisoned one is usable.
        self.slots.lock().unwrap_or_else(PoisonError::into_inner)
    }

    /// A slot for a new connection: a free one, or failing that the slot of the
    /// connection that has waited longest for a request head, which is shut down to make
    /// room. `None` when every connection is answering a request (or the socket cannot
    /// be shared with the registry).
    fn admit(registry: &Arc<Registry>, stream: &TcpStream) -> Option<Ticket> {
        let handle = stream.try_clone().ok()?;
        let mut slots = registry.lock();
        let leaving = slots.live.iter().filter(|s| s.shed).count();
        if slots.live.len() - leaving >= MAX_CONNECTIONS {
            let victim = slots
                .live
                .iter_mut()
                .filter(|s| !s.shed)
                .filter_map(|s| Some((s.waiting_since?, s)))
                .min_by_key(|(since, _)| *since)
                .map(|(_, s)| s)?;
            victim.shed = true;
            // Wakes its thread from the read it is blocked in; the thread then ends and
            // frees the slot.
            let _ = victim.handle.shutdown(Shutdown::Both);
        }
        let (mut slots, _) = registry
            .freed
            .wait_timeout_while(slots, SHED_WAIT, |s| s.live.len() >= MAX_CONNECTIONS)
            .unwrap_or_else(PoisonError::into_inner);
        if slots.live.len() >= MAX_CONNECTIONS {
            return None;
        }
        let id = slots.next_id;
        slots.next_id += 1;
        slots.live.push(Slot { id, waiting_since: Some(Instant::now()), shed: false, handle });
        Some(Ticket { registry: registry.clone(), id })
    }
}

/// A connection's slot in the [`Registry`], freed when dropped.
struct Ticket {
    registry: Arc<Registry>,
    id: u64,
}

impl Ticket {
    /// Marks the connection as answering a request, so that it is not shed; `false` if
    /// it has been shed already and must end.
    fn answering(&self) -> bool {
        let mut slots = self.registry.lock();
        match slots.live.iter_mut().find(|s| s.id == self.id) {
            Some(slot) if !slot.shed => {
                slot.waiting_since = None;
                true
            }
            _ => false,
        }
    }

    /// Marks the connection as waiting for its next request head, from now.
    fn waiting(&self) {
        let mut slots = self.registry.lock();
        if let Some(slot) = slots.live.iter_mut().find(|s| s.id == self.id) {
            slot.waiting_since = Some(Instant::now());
        }
    }
}

impl Drop for Ticket {
    fn drop(&mut self) {
        let mut slots = self.registry.lock();
        slots.live.retain(|s| s.id != self.id);
        drop(slots);
        self.registry.freed.notify_all();
    }
}

/// A socket read under a deadline: each read may block only for the time left, so that
/// the deadline holds however the bytes are spread out.
struct Deadline<'a> {
    stream: &'a TcpStream,
    at: Instant,
}

impl Read for Deadline<'_> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let left = self.at.saturating_duration_since(Instant::now());
        if left.is_zero() {
            return Err(io::ErrorKind::TimedOut.into());
        }
        self.stream.set_read_timeout(Some(left))?;
        let mut stream = self.stream;
        stream.read(buf)
    }
}

/// What a request head says, owned so that the read buffer can move on.
#[derive(Debug, PartialEq, Eq)]
struct Head {
    method: String,
    target: String,
    keep_alive: bool,
    has_body: bool,
    host_ok: bool,
}

impl Head {
    /// Whether the connection stays open after the response: when the client asks, and
    /// the request has no body (which is never read, so it must not be taken for the
    /// next request).
    fn stays_open(&self) -> bool {
        self.keep_alive && !self.has_body
    }
}

/// Serves requests on one connection until the client closes it, misses a deadline, is
/// shed, or a request says `Connection: close`.
fn serve(stream: TcpStream, accepted: Instant, port: u16, shared: &Shared, ticket: &Ticket) {
    // A failure to set a timeout leaves the connection without one; refuse it instead.
    if stream.set_write_timeout(Some(STALL)).is_err() {
        return;
    }
    // Responses are whole writes already; Nagle would only delay small ones.
    let _ = stream.set_nodelay(true);
    let mut buffer = Vec::with_capacity(4096);
    let mut deadline = accepted + HEAD_TIME;
    loop {
        let head = match read_head(&mut Deadline { stream: &stream, at: deadline }, &mut buffer, port) {
            Ok(Some(head)) => head,
            Ok(None) => return,
            Err(response) => {
                let _ = write_response(&stream, &response, false);
                return;
            }
        };
        if !ticket.answering() {
            return;
        }
        let response = if head.host_ok { http::answer(&head.method, &head.target, shared) } else { forbidden_host() };
        let keep_alive = head.stays_open();
        if write_response(&stream, &response, keep_alive).is_err() || !keep_alive {
            let _ = stream.shutdown(Shutdown::Write);
            return;
        }
        ticket.waiting();
        deadline = Instant::now() + HEAD_TIME;
    }
}

fn forbidden_host() -> Response {
    // A page elsewhere that resolves its own name to 127.0.0.1 cannot read us.
    Response::text(403, "the Host must be 127.0.0.1 or localhost")
}

/// Reads one request head from `buffer` and then `reader`, and leaves in `buffer` what
/// follows it. `Ok(None)`: the client closed the connection, or sent no byte of a head
/// before the deadline; `Err`: a response that ends the connection.
fn read_head(reader: &mut impl Read, buffer: &mut Vec<u8>, port: u16) -> Result<Option<Head>, Response> {
    loop {
        if !buffer.is_empty() {
            // Only the first MAX_HEAD bytes are parsed, so that whether a long head is
            // refused does not depend on how its bytes were split across reads.
            let seen = &buffer[..buffer.len().min(MAX_HEAD)];
            let mut headers = [httparse::EMPTY_HEADER; MAX_HEADERS];
            let mut request = httparse::Request::new(&mut headers);
            match request.parse(seen) {
                Ok(httparse::Status::Complete(length)) => {
                    let head = head_of(&request, port)?;
                    buffer.drain(..length);
                    return Ok(Some(head));
                }
                Ok(httparse::Status::Partial) if seen.len() < MAX_HEAD => {}
                Ok(httparse::Status::Partial) | Err(httparse::Error::TooManyHeaders) => {
                    return Err(Response::text(431, "the request head is too large"));
                }
                Err(_) => return Err(Response::text(400, "not an HTTP/1.1 request")),
            }
        }
        let mut chunk = [0u8; 4096];
        match reader.read(&mut chunk) {
            Ok(0) => return Ok(None),
            Ok(n) => buffer.extend_from_slice(&chunk[..n.min(chunk.len())]),
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(_) if buffer.is_empty() => return Ok(None),
            Err(_) => return Err(Response::text(408, "the request head did not arrive in time")),
        }
    }
}

fn bad_request(reason: &str) -> Response {
    Response::text(400, reason)
}

fn head_of(request: &httparse::Request<'_, '_>, port: u16) -> Result<Head, Response> {
    let values = |name: &'static str| {
        request
            .headers
            .iter()
            .filter(move |h| h.name.eq_ignore_ascii_case(name))
            .map(|h| String::from_utf8_lossy(h.value).trim().to_ascii_lowercase())
    };
    // A field that may appear once: two are refused rather than one of them believed,
    // since another reader of the same bytes might believe the other.
    let single = |name: &'static str, reason: &'static str| {
        let mut all = values(name);
        match (all.next(), all.next()) {
            (_, Some(_)) => Err(bad_request(reason)),
            (first, None) => Ok(first),
        }
    };
    // `Connection` is a list, which may be split across several fields.
    let connection: Vec<String> =
        values("connection").flat_map(|v| v.split(',').map(|t| t.trim().to_owned()).collect::<Vec<_>>()).collect();
    let asks = |token: &str| connection.iter().any(|t| t == token);
    // HTTP/1.1 keeps the connection unless told otherwise; HTTP/1.0 only when asked.
    let keep_alive = if request.version == Some(0) { asks("keep-alive") } else { !asks("close") };
    let chunked = values("transfer-encoding").next().is_some();
    let length = match single("content-length", "more than one Content-Length")? {
        None => None,
        Some(text) => match plain_number::<u64>(&text) {
            Some(n) => Some(n),
            None => return Err(bad_request("the Content-Length must be a decimal number")),
        },
    };
    if chunked && length.is_some() {
        return Err(bad_request("Content-Length and Transfer-Encoding together"));
    }
    let host_ok = match single("host", "more than one Host")? {
        None => true,
        Some(host) => match host_is_local(&host, port) {
            HostIs::Local => true,
            HostIs::Elsewhere => false,
            HostIs::Malformed => return Err(bad_request("the Host port must be a decimal number")),
        },
    };
    Ok(Head {
        method: request.method.unwrap_or_default().to_owned(),
        target: request.path.unwrap_or_default().to_owned(),
        keep_alive,
        has_body: chunked || length.is_some_and(|n| n > 0),
        host_ok,
    })
}

/// `text` as a number if it is only decimal digits (no sign, no spaces) that fit.
fn plain_number<T: std::str::FromStr>(text: &str) -> Option<T> {
    if text.is_empty() || !text.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    text.parse().ok()
}

/// What a `Host` header names.
#[derive(Debug, PartialEq, Eq)]
enum HostIs {
    /// This server: 127.0.0.1 or localhost, on its port or with no port.
    Local,
    /// Another name, address or port.
    Elsewhere,
    /// A port that is not a decimal number that fits, or a bracket without its end.
    Malformed,
}

/// Whether a `Host` header (lower-cased) names this server on the loopback interface.
fn host_is_local(host: &str, port: u16) -> HostIs {
    let (name, host_port) = if host.starts_with('[') {
        // An IPv6 literal, whose colons are not the port's: never this server, which
        // listens on 127.0.0.1, but its port must still be well formed.
        let Some(end) = host.find(']') else {
            return HostIs::Malformed;
        };
        let (name, rest) = host.split_at(end + 1);
        match rest {
            "" => (name, None),
            _ => match rest.strip_prefix(':') {
                Some(p) => (name, Some(p)),
                None => return HostIs::Malformed,
            },
        }
    } else {
        match host.split_once(':') {
            Some((name, p)) => (name, Some(p)),
            None => (host, None),
        }
    };
    let host_port = match host_port.map(plain_number::<u16>) {
        None => None,
        Some(Some(p)) => Some(p),
        Some(None) => return HostIs::Malformed,
    };
    if matches!(name, "127.0.0.1" | "localhost") && host_port.is_none_or(|p| p == port) {
        HostIs::Local
    } else {
        HostIs::Elsewhere
    }
}

fn write_response(mut stream: &TcpStream, response: &Response, keep_alive: bool) -> io::Result<()> {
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

/// Bytes handed out `size` at a time (at least one), as a socket might.
struct Chunks<'a> {
    bytes: &'a [u8],
    size: usize,
}

impl Read for Chunks<'_> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let n = self.size.max(1).min(buf.len()).min(self.bytes.len());
        let (now, rest) = self.bytes.split_at(n);
        buf[..n].copy_from_slice(now);
        self.bytes = rest;
        Ok(n)
    }
}

/// The port [`exchange`] takes itself to listen on.
pub(super) const EXCHANGE_PORT: u16 = 8080;

/// The status of each response a connection on port [`EXCHANGE_PORT`] that sends
/// `bytes`, read `read_size` bytes at a time, would get, in order, up to the one that
/// closes it: the request reader and the connection loop without a socket or a build.
/// A request that routes is counted as 200 (what it gets depends on the build).
pub(super) fn exchange(bytes: &[u8], read_size: usize) -> Vec<u16> {
    let mut reader = Chunks { bytes, size: read_size };
    let mut buffer = Vec::new();
    let mut statuses = Vec::new();
    loop {
        match read_head(&mut reader, &mut buffer, EXCHANGE_PORT) {
            Ok(None) => return statuses,
            Err(response) => {
                statuses.push(response.status);
                return statuses;
            }
            Ok(Some(head)) => {
                let status = if head.host_ok {
                    http::route(&head.method, &head.target).map_or_else(|(status, _)| status, |_| 200)
                } else {
                    forbidden_host().status
                };
                statuses.push(status);
                if !head.stays_open() {
                    return statuses;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn only_loopback_hosts_of_this_port_are_served() {
        for good in ["127.0.0.1:8080", "localhost:8080", "127.0.0.1", "localhost", "localhost:08080"] {
            assert_eq!(host_is_local(good, 8080), HostIs::Local, "{good}");
        }
        for bad in [
            "127.0.0.1:8081",
            "evil.example:8080",
            "evil.example",
            "127.0.0.2:8080",
            "localhost.evil:8080",
            "[::1]:8080",
            "[::1]",
            "",
        ] {
            assert_eq!(host_is_local(bad, 8080), HostIs::Elsewhere, "{bad}");
        }
    }

    #[test]
    fn a_host_port_that_is_not_a_number_is_malformed() {
        for bad in [
            "localhost:http",
            "localhost:",
            "localhost:+8080",
            "localhost: 8080",
            "localhost:8080x",
            "localhost:65536",
            "localhost:99999999999999999999",
            "localhost:8080:8080",
            "127.0.0.1:-1",
            "[::1",
            "[::1]8080",
            "[::1]:x",
        ] {
            assert_eq!(host_is_local(bad, 8080), HostIs::Malformed, "{bad}");
        }
    }

    fn parsed(text: &str) -> Result<Head, u16> {
        let mut headers = [httparse::EMPTY_HEADER; 16];
        let mut request = httparse::Request::new(&mut headers);
        assert!(request.parse(text.as_bytes()).expect("parses").is_complete());
        head_of(&request, 80).map_err(|r| r.status)
    }

    fn head(text: &str) -> Head {
        parsed(text).expect("a head that is not refused")
    }

    #[test]
    fn keep_alive_and_bodies_follow_the_request() {
        assert!(head("GET / HTTP/1.1\r\nHost: localhost\r\n\r\n").keep_alive);
        assert!(!head("GET / HTTP/1.1\r\nConnection: Close\r\n\r\n").keep_alive);
        assert!(!head("GET / HTTP/1.1\r\nConnection: keep-alive\r\nConnection: close\r\n\r\n").keep_alive);
        assert!(!head("GET / HTTP/1.0\r\n\r\n").keep_alive);
        assert!(head("GET / HTTP/1.0\r\nConnection: keep-alive\r\n\r\n").keep_alive);
        assert!(!head("GET / HTTP/1.1\r\nContent-Length: 0\r\n\r\n").has_body);
        assert!(head("POST / HTTP/1.1\r\nContent-Length: 5\r\n\r\n").has_body);
        assert!(head("POST / HTTP/1.1\r\nTransfer-Encoding: chunked\r\n\r\n").has_body);
        assert!(!head("POST / HTTP/1.1\r\nContent-Length: 5\r\n\r\n").stays_open());
        assert!(!head("GET / HTTP/1.1\r\nHost: evil.example\r\n\r\n").host_ok);
        assert!(head("GET / HTTP/1.1\r\nHost: LocalHost:80\r\n\r\n").host_ok);
    }

    #[test]
    fn ambiguous_framing_and_malformed_hosts_are_refused() {
        for bad in [
            "GET / HTTP/1.1\r\nContent-Length: 0\r\nContent-Length: 0\r\n\r\n",
            "POST / HTTP/1.1\r\nContent-Length: 5\r\ncontent-length: 7\r\n\r\n",
            "GET / HTTP/1.1\r\nContent-Length: x\r\n\r\n",
            "GET / HTTP/1.1\r\nContent-Length: +5\r\n\r\n",
            "GET / HTTP/1.1\r\nContent-Length: 5, 5\r\n\r\n",
            "GET / HTTP/1.1\r\nContent-Length: -1\r\n\r\n",
            "GET / HTTP/1.1\r\nContent-Length: 99999999999999999999999\r\n\r\n",
            "GET / HTTP/1.1\r\nContent-Length:\r\n\r\n",
            "POST / HTTP/1.1\r\nContent-Length: 5\r\nTransfer-Encoding: chunked\r\n\r\n",
            "POST / HTTP/1.1\r\nTransfer-Encoding: chunked\r\nContent-Length: 0\r\n\r\n",
            "GET / HTTP/1.1\r\nHost: localhost:http\r\n\r\n",
            "GET / HTTP/1.1\r\nHost: localhost:\r\n\r\n",
            "GET / HTTP/1.1\r\nHost: localhost\r\nHost: evil.example\r\n\r\n",
        ] {
            assert_eq!(parsed(bad), Err(400), "{bad:?}");
        }
        assert!(head("GET / HTTP/1.1\r\nContent-Length: 007\r\n\r\n").has_body);
    }

    /// Hands out `bytes` in reads of the sizes in `sizes`, in turn.
    struct Split<'a> {
        bytes: &'a [u8],
        sizes: &'a [usize],
        turn: usize,
    }

    impl Read for Split<'_> {
        fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
            let size = self.sizes.get(self.turn % self.sizes.len().max(1)).copied().unwrap_or(usize::MAX);
            self.turn += 1;
            let n = size.max(1).min(buf.len()).min(self.bytes.len());
            let (now, rest) = self.bytes.split_at(n);
            buf[..n].copy_from_slice(now);
            self.bytes = rest;
            Ok(n)
        }
    }

    /// What reading `bytes` split by `sizes` gives, head after head, as the connection
    /// loop reads them.
    fn outcomes(bytes: &[u8], sizes: &[usize]) -> Vec<Result<Head, u16>> {
        let mut reader = Split { bytes, sizes, turn: 0 };
        let mut buffer = Vec::new();
        let mut out = Vec::new();
        loop {
            match read_head(&mut reader, &mut buffer, EXCHANGE_PORT) {
                Ok(None) => return out,
                Err(response) => {
                    out.push(Err(response.status));
                    return out;
                }
                Ok(Some(head)) => {
                    let open = head.stays_open();
                    out.push(Ok(head));
                    if !open {
                        return out;
                    }
                }
            }
        }
    }

    fn check_outcomes(bytes: &[u8], sizes: &[usize]) -> Result<(), TestCaseError> {
        let split = outcomes(bytes, sizes);
        for outcome in &split {
            if let Err(status) = outcome {
                prop_assert!((400..500).contains(status), "{status}");
                prop_assert_ne!(*status, 408, "bytes that all arrive are never late");
            }
        }
        prop_assert_eq!(&split, &outcomes(bytes, &[]), "the reads' sizes change nothing");
        prop_assert_eq!(
            exchange(bytes, sizes.first().copied().unwrap_or(1)),
            exchange(bytes, 4096),
            "nor do they change the statuses"
        );
        Ok(())
    }

    /// Request lines, some refused.
    const LINES: &[&str] = &[
        "GET / HTTP/1.1\r\n",
        "GET /state.json HTTP/1.1\r\n",
        "GET /asset.glb?build=2 HTTP/1.0\r\n",
        "POST /asset.glb HTTP/1.1\r\n",
        "GET /../x HTTP/1.1\r\n",
        "GET /nothing HTTP/1.1\r\n",
        "GET / HTTP/2.0\r\n",
        "GET\r\n",
    ];

    /// Header lines, some refused, and a few bytes that are no header at all.
    const FIELDS: &[&str] = &[
        "Host: localhost:8080\r\n",
        "Host: 127.0.0.1\r\n",
        "Host: localhost:x\r\n",
        "Host: [::1]:8080\r\n",
        "Host: evil.example\r\n",
        "Content-Length: 0\r\n",
        "Content-Length: 5\r\n",
        "Content-Length: z\r\n",
        "Transfer-Encoding: chunked\r\n",
        "Connection: close\r\n",
        "Connection: keep-alive\r\n",
        "Connection: upgrade, Close\r\n",
        "X-Padding: aaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaaa\r\n",
        ": no name\r\n",
        "X-Bare: line feed\n",
        "\0",
        " ",
    ];

    /// One request: a line, fields, and (unless `cut`) the empty line that ends a head.
    fn request() -> impl Strategy<Value = Vec<u8>> {
        (0..LINES.len(), prop::collection::vec(0..FIELDS.len(), 0..5), any::<bool>(), 0u8..10).prop_map(
            |(line, fields, cut, rare)| {
                let mut bytes = LINES[line].as_bytes().to_vec();
                fields.iter().for_each(|&f| bytes.extend_from_slice(FIELDS[f].as_bytes()));
                // Now and then, past the longest head read.
                if rare == 0 {
                    bytes.extend(std::iter::repeat_n(b'a', MAX_HEAD));
                }
                if !(cut && rare < 3) {
                    bytes.extend_from_slice(b"\r\n");
                }
                bytes
            },
        )
    }

    proptest! {
        #[test]
        fn arbitrary_bytes_in_arbitrary_reads_give_heads_or_4xx(
            bytes in prop::collection::vec(any::<u8>(), 0..20_000),
            sizes in prop::collection::vec(1usize..5000, 1..40),
        ) {
            check_outcomes(&bytes, &sizes)?;
        }

        #[test]
        fn requests_in_arbitrary_reads_give_heads_or_4xx(
            requests in prop::collection::vec(request(), 0..6),
            sizes in prop::collection::vec(1usize..64, 1..20),
        ) {
            check_outcomes(&requests.concat(), &sizes)?;
        }
    }

    #[test]
    fn pipelined_heads_are_read_one_after_another() {
        let bytes = b"GET / HTTP/1.1\r\nHost: localhost:8080\r\n\r\nGET /x HTTP/1.1\r\nHost: localhost:y\r\n\r\nGET / HTTP/1.1\r\n\r\n";
        assert_eq!(exchange(bytes, 1), [200, 400]);
        assert_eq!(exchange(b"GET /state.json HTTP/1.1\r\n\r\nGET /nothing HTTP/1.1\r\n\r\n", 7), [200, 404]);
        assert_eq!(exchange(b"GET / HTTP/1.1\r\nHost: evil.example\r\n\r\n", 3), [403]);
        assert_eq!(exchange(b"POST / HTTP/1.1\r\nContent-Length: 3\r\n\r\nGET / HTTP/1.1\r\n\r\n", 4096), [405]);
        assert_eq!(exchange(b"GET / HTTP/1.1\r\nHost: local", 2), Vec::<u16>::new(), "a head cut short");
        let long = format!("GET / HTTP/1.1\r\nX-Padding: {}\r\n\r\n", "a".repeat(MAX_HEAD));
        assert_eq!(exchange(long.as_bytes(), 4096), [431]);
        assert_eq!(exchange(long.as_bytes(), 5000), [431]);
    }

    /// A connected pair of sockets on the loopback interface.
    fn pair(listener: &TcpListener) -> (TcpStream, TcpStream) {
        let client = TcpStream::connect(listener.local_addr().expect("address")).expect("connect");
        let (server, _) = listener.accept().expect("accept");
        (client, server)
    }

    #[test]
    fn a_full_registry_sheds_the_longest_waiting_connection_but_none_answering() {
        let listener = TcpListener::bind(("127.0.0.1", 0)).expect("bind");
        let registry = Arc::new(Registry::default());
        let mut held = Vec::new();
        for i in 0..MAX_CONNECTIONS {
            let (client, server) = pair(&listener);
            let ticket = Registry::admit(&registry, &server).expect("room");
            // All but the first two are answering.
            if i >= 2 {
                assert!(ticket.answering());
            }
            held.push((client, server, Some(ticket)));
        }
        // The first answered a request since, and waits for its next one from now.
        std::thread::sleep(Duration::from_millis(5));
        held[0].2.as_ref().expect("a ticket").waiting();
        let (_client, newcomer) = pair(&listener);
        // The shed connection's thread would end on its own; here the test frees it.
        let freeing = {
            let registry = registry.clone();
            let ticket = held[1].2.take();
            std::thread::spawn(move || {
                let started = Instant::now();
                while registry.lock().live.iter().all(|s| !s.shed) {
                    assert!(started.elapsed() < Duration::from_secs(5), "nothing was shed");
                    std::thread::yield_now();
                }
                let shed: Vec<u64> = registry.lock().live.iter().filter(|s| s.shed).map(|s| s.id).collect();
                drop(ticket);
                shed
            })
        };
        let admitted = Registry::admit(&registry, &newcomer).expect("the newcomer takes a place");
        assert_eq!(freeing.join().expect("freed"), [1], "the connection waiting longest is shed");
        let mut byte = [0u8; 1];
        let shut = held[1].0.read(&mut byte);
        assert!(matches!(shut, Ok(0) | Err(_)), "its socket is shut down: {shut:?}");
        assert_eq!(registry.lock().live.len(), MAX_CONNECTIONS);

        // With every connection answering, there is no room and nothing is shed.
        assert!(held[0].2.as_ref().expect("a ticket").answering());
        assert!(admitted.answering());
        let (_client, late) = pair(&listener);
        let started = Instant::now();
        assert!(Registry::admit(&registry, &late).is_none());
        assert!(started.elapsed() < SHED_WAIT, "no wait when nothing can be shed");
        assert!(registry.lock().live.iter().all(|s| !s.shed));
        // A ticket dropped frees its slot.
        drop(admitted);
        assert!(Registry::admit(&registry, &late).is_some());
    }
}

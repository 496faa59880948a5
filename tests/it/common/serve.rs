//! A running `morphmix serve` / `morphmix view` for integration tests: started with
//! `--port 0`, its URL read from the first line of stdout, plain HTTP/1.1 requests over
//! `std::net::TcpStream`, and a clean stop by SIGINT when dropped.
#![allow(dead_code)] // not every helper is used in every feature set

use std::io::{BufRead as _, BufReader, Read as _, Write as _};
use std::net::TcpStream;
use std::process::{Child, ChildStderr, ExitStatus, Stdio};
use std::time::{Duration, Instant};

use super::assets::morphmix_cmd;

/// A server process.
pub struct Served {
    child: Child,
    /// `http://127.0.0.1:PORT/`.
    pub url: String,
    /// `127.0.0.1:PORT`.
    pub addr: String,
    stderr: Option<ChildStderr>,
}

/// A response: status code, headers (lower-cased names) and body.
#[derive(Debug)]
pub struct Reply {
    pub status: u16,
    pub headers: Vec<(String, String)>,
    pub body: Vec<u8>,
}

impl Reply {
    pub fn header(&self, name: &str) -> Option<&str> {
        self.headers.iter().find(|(n, _)| n == name).map(|(_, v)| v.as_str())
    }

    pub fn json(&self) -> serde_json::Value {
        serde_json::from_slice(&self.body).expect("a JSON body")
    }
}

impl Served {
    /// Starts `morphmix ARGS… --port 0` and waits for its URL.
    pub fn start(args: &[&std::ffi::OsStr]) -> Served {
        let mut child = morphmix_cmd(args)
            .args(["--port", "0"])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start morphmix");
        let mut line = String::new();
        BufReader::new(child.stdout.take().expect("stdout")).read_line(&mut line).expect("read the URL");
        let url = line.trim().to_owned();
        let stderr = child.stderr.take();
        if url.is_empty() {
            let mut err = String::new();
            stderr.expect("stderr").read_to_string(&mut err).ok();
            panic!("morphmix printed no URL: {err}");
        }
        assert!(url.starts_with("http://127.0.0.1:") && url.ends_with('/'), "{url}");
        let addr = url.trim_start_matches("http://").trim_end_matches('/').to_owned();
        Served { child, url, addr, stderr }
    }

    /// A new connection that has sent `request`.
    fn send(&self, request: &str) -> TcpStream {
        let mut stream = TcpStream::connect(&self.addr).expect("connect");
        // A bound on a hang (a server that stopped answering, or a request queued behind
        // a stalled client), not a speed requirement; the server drops stalled clients
        // after 30 s, so a request waiting on one fails here.
        stream.set_read_timeout(Some(Duration::from_secs(10))).expect("set a read timeout");
        stream.write_all(request.as_bytes()).expect("send");
        stream
    }

    /// Sends `request` (a whole HTTP request) as raw bytes and reads the response: its
    /// head, then as many bytes as its Content-Length says (or to the end without one),
    /// as a browser does.
    pub fn raw(&self, request: &str) -> Reply {
        let mut stream = self.send(request);
        let mut bytes = Vec::new();
        let mut chunk = [0u8; 65536];
        loop {
            if let Some(end) = bytes.windows(4).position(|w| w == b"\r\n\r\n") {
                let reply = parse(&bytes);
                let length = reply.header("content-length").and_then(|l| l.parse::<usize>().ok());
                if length.is_some_and(|l| bytes.len() >= end + 4 + l) {
                    bytes.truncate(end + 4 + length.unwrap_or(0));
                    return parse(&bytes);
                }
            }
            match stream.read(&mut chunk).expect("read") {
                0 => return parse(&bytes),
                n => bytes.extend_from_slice(&chunk[..n]),
            }
        }
    }

    /// Sends `request` and reads until the server closes the connection.
    pub fn raw_to_end(&self, request: &str) -> Vec<u8> {
        let mut stream = self.send(request);
        let mut bytes = Vec::new();
        stream.read_to_end(&mut bytes).expect("read to the end");
        bytes
    }

    /// `METHOD TARGET` with `Connection: close`.
    pub fn request(&self, method: &str, target: &str) -> Reply {
        self.raw(&format!(
            "{method} {target} HTTP/1.1\r\nHost: {}\r\nConnection: close\r\nContent-Length: 0\r\n\r\n",
            self.addr
        ))
    }

    pub fn get(&self, target: &str) -> Reply {
        self.request("GET", target)
    }

    /// `GET TARGET` with `Connection: close` on a new connection, answered whole (to the
    /// server's close) within `limit` of the connect, or why not. For the tests whose
    /// point is how soon an answer comes, where [`Served::get`]'s generous bound on a
    /// hang would hide a lockout.
    pub fn get_within(&self, target: &str, limit: Duration) -> Result<Reply, String> {
        let started = Instant::now();
        let addr = self.addr.parse().map_err(|e| format!("{}: {e}", self.addr))?;
        let mut stream = TcpStream::connect_timeout(&addr, limit).map_err(|e| format!("connect: {e}"))?;
        let request = format!("GET {target} HTTP/1.1\r\nHost: {}\r\nConnection: close\r\n\r\n", self.addr);
        stream.write_all(request.as_bytes()).map_err(|e| format!("send: {e}"))?;
        let mut bytes = Vec::new();
        let mut chunk = [0u8; 65536];
        loop {
            let left = limit.saturating_sub(started.elapsed());
            if left.is_zero() {
                return Err(format!("no whole answer within {limit:?}; {} bytes", bytes.len()));
            }
            stream.set_read_timeout(Some(left)).map_err(|e| format!("set a read timeout: {e}"))?;
            match stream.read(&mut chunk) {
                Ok(0) => break,
                Ok(n) => bytes.extend_from_slice(&chunk[..n]),
                Err(e) => return Err(format!("read after {:?}, {} bytes: {e}", started.elapsed(), bytes.len())),
            }
        }
        if !bytes.windows(4).any(|w| w == b"\r\n\r\n") {
            return Err(format!("closed after {} bytes without a response head", bytes.len()));
        }
        Ok(parse(&bytes))
    }

    /// `/state.json`, parsed.
    pub fn state(&self) -> serde_json::Value {
        let reply = self.get("/state.json");
        assert_eq!(reply.status, 200);
        reply.json()
    }

    /// Polls `/state.json` until `done` holds (at most a minute: a bound on a hang, not
    /// a speed requirement).
    pub fn wait_for(&self, what: &str, done: impl Fn(&serde_json::Value) -> bool) -> serde_json::Value {
        let started = Instant::now();
        loop {
            let state = self.state();
            if done(&state) {
                return state;
            }
            assert!(started.elapsed() < Duration::from_secs(60), "waited a minute for {what}; state: {state}");
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    /// Sends SIGINT (Ctrl-C) and waits for the exit; returns the status and stderr.
    pub fn interrupt(mut self) -> (ExitStatus, String) {
        let pid = self.child.id().to_string();
        let sent = std::process::Command::new("kill").args(["-INT", &pid]).status().expect("run kill");
        assert!(sent.success());
        let status = self.child.wait().expect("wait");
        let mut err = String::new();
        if let Some(mut e) = self.stderr.take() {
            e.read_to_string(&mut err).ok();
        }
        (status, err)
    }
}

impl Drop for Served {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn parse(bytes: &[u8]) -> Reply {
    let end = bytes.windows(4).position(|w| w == b"\r\n\r\n").expect("a complete response head");
    let head = String::from_utf8_lossy(&bytes[..end]).into_owned();
    let mut lines = head.split("\r\n");
    let status_line = lines.next().unwrap_or_default();
    let status = status_line.split(' ').nth(1).and_then(|s| s.parse().ok()).expect("a status code");
    let headers = lines
        .filter_map(|l| l.split_once(':'))
        .map(|(n, v)| (n.trim().to_ascii_lowercase(), v.trim().to_owned()))
        .collect();
    let body = bytes[end + 4..].to_vec();
    Reply { status, headers, body }
}

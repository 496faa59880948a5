//! `morphmix serve` and `morphmix view` over plain HTTP (no browser): what is served,
//! what is refused, rebuilds on save, errors that keep the last good build, `--out`, and
//! a clean stop on Ctrl-C. The page itself is checked in a browser by `serve_browser`.

use std::path::Path;
use std::time::{Duration, Instant};

use crate::common::assets::{args, root};
use crate::common::serve::Served;

/// A copy of `samples/NAME` in a fresh folder, to edit.
fn recipe_copy(name: &str) -> (tempfile::TempDir, std::path::PathBuf) {
    let dir = tempfile::tempdir().expect("tempdir");
    let path = dir.path().join(name);
    std::fs::copy(root().join("samples").join(name), &path).expect("copy the recipe");
    (dir, path)
}

fn head() -> std::path::PathBuf {
    root().join("samples/head_10k.glb")
}

fn edit(path: &Path, from: &str, to: &str) {
    let text = std::fs::read_to_string(path).expect("read the recipe");
    assert!(text.contains(from), "{from:?} is not in {}", path.display());
    std::fs::write(path, text.replace(from, to)).expect("write the recipe");
}

#[test]
fn serves_the_page_the_asset_and_the_state() {
    let (_dir, recipe) = recipe_copy("scream.yaml");
    let served = Served::start(&args!["serve", recipe, "-i", head()]);
    let page = served.get("/");
    assert_eq!(page.status, 200);
    assert!(page.header("content-type").is_some_and(|t| t.starts_with("text/html")));
    assert!(String::from_utf8_lossy(&page.body).contains("viewer.js"));
    for file in ["/viewer.js", "/glb.js", "/mesh.vert", "/mesh.frag", "/style.css", "/index.html"] {
        assert_eq!(served.get(file).status, 200, "{file}");
    }
    let glb = served.get("/asset.glb");
    assert_eq!(glb.status, 200);
    assert_eq!(&glb.body[..4], b"glTF");
    let state = served.wait_for("the first build", |s| s["build"] == 1);
    assert!(state["error"].is_null(), "{state}");
    let new = &state["scene"]["new"];
    assert_eq!(new[0]["name"], "scream");
    assert_eq!(new[0]["baseLabel"], "yawn");
    assert_eq!(new[0]["regions"][0]["mask"], "_MASK_scream_mouth");
    let targets = state["scene"]["meshes"][0]["targets"].as_array().expect("targets");
    assert_eq!(targets.last().expect("a target"), "scream");
    // The served asset has the mask attribute the page's masked blend reads.
    assert!(String::from_utf8_lossy(&glb.body).contains("_MASK_scream_mouth"));
}

#[test]
fn refuses_other_methods_and_paths_outside_what_it_serves() {
    let (_dir, recipe) = recipe_copy("scream.yaml");
    let served = Served::start(&args!["serve", recipe, "-i", head()]);
    for method in ["POST", "PUT", "DELETE", "PATCH", "OPTIONS"] {
        let reply = served.request(method, "/asset.glb");
        assert_eq!(reply.status, 405, "{method}");
        assert_eq!(reply.header("allow"), Some("GET"), "{method}");
    }
    for target in [
        "/../etc/passwd",
        "/files/../../etc/passwd",
        "/./state.json",
        "//etc/passwd",
        "/%2e%2e/etc/passwd",
        "/files/%2e%2e%2fCargo.toml",
        "/files\\..\\Cargo.toml",
        "http://127.0.0.1/etc/passwd",
        "*",
    ] {
        let reply = served.get(target);
        assert_eq!(reply.status, 400, "{target}: {}", String::from_utf8_lossy(&reply.body));
        assert!(!String::from_utf8_lossy(&reply.body).contains("root:"), "{target}");
    }
    for target in ["/etc/passwd", "/Cargo.toml", "/files/scream.yaml", "/files/masks/none.png", "/web/viewer.js"] {
        assert_eq!(served.get(target).status, 404, "{target}");
    }
}

#[test]
fn rebuilds_on_save_and_keeps_the_last_good_build_on_an_error() {
    let (_dir, recipe) = recipe_copy("scream.yaml");
    let served = Served::start(&args!["serve", recipe, "-i", head()]);
    let first = served.wait_for("the first build", |s| s["build"] == 1);
    let glb_1 = served.get("/asset.glb").body;

    edit(&recipe, "radius: 0.035", "radius: 0.05");
    let second = served.wait_for("a rebuild after the edit", |s| s["build"] == 2);
    assert!(second["error"].is_null(), "{second}");
    let glb_2 = served.get("/asset.glb").body;
    assert_ne!(glb_1, glb_2, "a larger region gives another target");

    edit(&recipe, "targets:", "targets: [");
    let broken = served.wait_for("the error", |s| !s["error"].is_null());
    assert_eq!(broken["build"], 2, "the last good build stays");
    assert!(broken["error"].as_str().is_some_and(|e| e.contains("scream.yaml")), "{broken}");
    assert_eq!(served.get("/asset.glb").body, glb_2, "the last good asset is still served");
    assert_eq!(broken["scene"], second["scene"]);

    edit(&recipe, "targets: [", "targets:");
    let fixed = served.wait_for("the fixed build", |s| s["build"] == 3);
    assert!(fixed["error"].is_null(), "{fixed}");
    assert_eq!(first["scene"]["new"], fixed["scene"]["new"]);

    let (status, stderr) = served.interrupt();
    assert!(status.success(), "Ctrl-C ends with success: {status}\n{stderr}");
    assert!(stderr.contains("build 1:") && stderr.contains("build 3:"), "{stderr}");
    assert!(stderr.contains("error:"), "the error reached the terminal too: {stderr}");
}

#[test]
fn out_gets_the_users_build_and_masks_only_when_asked() {
    let (dir, recipe) = recipe_copy("blend.yaml");
    let out = dir.path().join("out/head.glb");
    let served = Served::start(&args!["serve", recipe, "-i", head(), "--out", out]);
    let state = served.wait_for("the first build", |s| s["build"] == 1);
    let served_glb = String::from_utf8_lossy(&served.get("/asset.glb").body).into_owned();
    let written = std::fs::read(&out).expect("--out is written");
    let written = String::from_utf8_lossy(&written);
    for entry in state["scene"]["new"].as_array().expect("new targets") {
        let name = entry["name"].as_str().expect("a name");
        assert!(written.contains(name), "{name} in --out");
        for region in entry["regions"].as_array().expect("regions") {
            let mask = region["mask"].as_str().expect("served with a mask");
            assert!(served_glb.contains(mask), "{mask} is served");
            assert!(!written.contains(mask), "{mask} is not written into --out unless asked");
        }
    }
    let listed: Vec<_> = std::fs::read_dir(dir.path()).expect("list").map(|e| e.expect("entry").file_name()).collect();
    assert_eq!(listed.len(), 2, "only the recipe and --out's folder: {listed:?}");
}

#[test]
fn view_serves_an_asset_without_a_recipe() {
    let served = Served::start(&args!["view", head()]);
    let state = served.wait_for("the load", |s| s["build"] == 1);
    assert_eq!(state["scene"]["new"], serde_json::json!([]));
    assert_eq!(state["scene"]["meshes"][0]["targets"][0], "jawOpen");
    assert_eq!(&served.get("/asset.glb").body[..4], b"glTF");
    let (status, _) = served.interrupt();
    assert!(status.success(), "{status}");
}

#[test]
fn a_recipe_that_fails_at_start_is_shown_not_fatal() {
    let dir = tempfile::tempdir().expect("tempdir");
    let recipe = dir.path().join("bad.yaml");
    std::fs::write(&recipe, "version: 1\nregions:\n  all: { sphere: { center: [0, 0, 0], radius: 1 } }\ntargets:\n  - { name: x, base: noSuchTarget, regions: [ { region: all, target: jawOpen } ] }\n").expect("write");
    let served = Served::start(&args!["serve", recipe, "-i", head()]);
    let state = served.wait_for("the error", |s| !s["error"].is_null());
    assert_eq!(state["build"], 0);
    assert!(state["error"].as_str().is_some_and(|e| e.contains("noSuchTarget")), "{state}");
    assert_eq!(served.get("/asset.glb").status, 404);
}

#[test]
fn a_save_of_a_painted_mask_rebuilds() {
    let dir = tempfile::tempdir().expect("tempdir");
    std::fs::create_dir(dir.path().join("masks")).expect("mkdir");
    let mask = dir.path().join("masks/painted.png");
    std::fs::copy(root().join("docs/masks/right_half_u.png"), &mask).expect("copy the mask");
    let recipe = dir.path().join("painted.yaml");
    std::fs::write(
        &recipe,
        "version: 1\nregions:\n  painted: { texture: { path: masks/painted.png, channel: 0, threshold: 0.5, uv: 0 } }\n\
         targets:\n  - { name: paintedSurprise, regions: [ { region: painted, target: surprise } ] }\n",
    )
    .expect("write the recipe");
    let served = Served::start(&args!["serve", recipe, "-i", head()]);
    served.wait_for("the first build", |s| s["build"] == 1);
    let first = served.get("/asset.glb").body;
    // Paint the other half: the complement of the mask.
    let mut image = image::open(&mask).expect("read the mask").to_luma8();
    image.pixels_mut().for_each(|p| p.0[0] = 255 - p.0[0]);
    image.save(&mask).expect("write the mask");
    let state = served.wait_for("a rebuild after the mask changed", |s| s["build"] == 2);
    assert!(state["error"].is_null(), "{state}");
    assert_ne!(served.get("/asset.glb").body, first, "the other half gives another target");
}

#[test]
fn view_reloads_the_asset_when_it_changes() {
    let dir = tempfile::tempdir().expect("tempdir");
    let asset = dir.path().join("head.glb");
    std::fs::copy(head(), &asset).expect("copy the asset");
    let served = Served::start(&args!["view", asset]);
    served.wait_for("the load", |s| s["build"] == 1);
    assert!(!String::from_utf8_lossy(&served.get("/asset.glb").body).contains("VRMC_vrm"));
    // Another asset under the same name: the procedural head as a VRM 1.0 avatar.
    std::fs::copy(root().join("samples/head_vrm1.vrm"), &asset).expect("replace the asset");
    let second = served.wait_for("the reload", |s| s["build"] == 2);
    assert!(second["error"].is_null(), "{second}");
    assert!(String::from_utf8_lossy(&served.get("/asset.glb").body).contains("VRMC_vrm"), "the new file is shown");
}

#[test]
fn clients_that_stall_hold_up_neither_builds_nor_other_clients() {
    let (_dir, recipe) = recipe_copy("scream.yaml");
    let served = Served::start(&args!["serve", recipe, "-i", root().join("samples/head_100k.glb")]);
    served.wait_for("the first build", |s| s["build"] == 1);
    let connect = || std::net::TcpStream::connect(&served.addr).expect("connect");
    // Half ask for the 3.6 MB asset and never read a byte of it; half never finish a
    // request.
    let stalled: Vec<std::net::TcpStream> = (0..16)
        .map(|i| {
            let mut s = connect();
            let request: &[u8] =
                if i % 2 == 0 { b"GET /asset.glb HTTP/1.1\r\nHost: localhost\r\n\r\n" } else { b"GET /sta" };
            std::io::Write::write_all(&mut s, request).expect("send");
            s
        })
        .collect();
    edit(&recipe, "radius: 0.035", "radius: 0.05");
    let state = served.wait_for("a rebuild while clients stall", |s| s["build"] == 2);
    assert!(state["error"].is_null(), "{state}");
    // Each of these fails on its read timeout if it waits behind a stalled client.
    for _ in 0..20 {
        assert_eq!(served.get("/").status, 200);
        assert_eq!(served.get("/asset.glb").body[..4], *b"glTF");
    }
    drop(stalled);
}

#[test]
fn a_connection_carries_several_requests_until_it_asks_to_close() {
    let (_dir, recipe) = recipe_copy("scream.yaml");
    let served = Served::start(&args!["serve", recipe, "-i", head()]);
    let host = &served.addr;
    let bytes = served.raw_to_end(&format!(
        "GET /state.json HTTP/1.1\r\nHost: {host}\r\n\r\nGET /style.css HTTP/1.1\r\nHost: {host}\r\n\r\n\
         GET /nothing HTTP/1.1\r\nHost: {host}\r\nConnection: close\r\n\r\n"
    ));
    let text = String::from_utf8_lossy(&bytes);
    let statuses: Vec<&str> = text.match_indices("HTTP/1.1 ").map(|(i, _)| &text[i + 9..i + 12]).collect();
    assert_eq!(statuses, ["200", "200", "404"], "{text}");
    assert_eq!(text.matches("Connection: keep-alive").count(), 2, "{text}");
    assert!(text.contains("Connection: close"), "{text}");
}

#[test]
fn refuses_hosts_other_than_the_loopback_and_heads_that_are_not_http() {
    let (_dir, recipe) = recipe_copy("scream.yaml");
    let served = Served::start(&args!["serve", recipe, "-i", head()]);
    // A page on another site whose name resolves to 127.0.0.1 sends its own Host.
    let rebound = served.raw("GET /asset.glb HTTP/1.1\r\nHost: evil.example\r\n\r\n");
    assert_eq!(rebound.status, 403);
    assert_ne!(&rebound.body[..4.min(rebound.body.len())], b"glTF");
    let port = served.addr.rsplit(':').next().expect("a port");
    assert_eq!(
        served.raw(&format!("GET /state.json HTTP/1.1\r\nHost: localhost:{port}\r\nConnection: close\r\n\r\n")).status,
        200
    );
    assert_eq!(served.raw("HELLO\r\n\r\n").status, 400);
    let huge = format!("GET / HTTP/1.1\r\nHost: localhost\r\nX-Padding: {}\r\n\r\n", "a".repeat(40_000));
    assert_eq!(served.raw(&huge).status, 431);
    // The body of a refused POST is not read as the next request.
    let bytes = served.raw_to_end(
        "POST / HTTP/1.1\r\nHost: localhost\r\nContent-Length: 39\r\n\r\nGET /asset.glb HTTP/1.1\r\nHost: x\r\n\r\n",
    );
    let text = String::from_utf8_lossy(&bytes);
    assert_eq!(text.matches("HTTP/1.1 ").count(), 1, "{text}");
    assert!(text.starts_with("HTTP/1.1 405"), "{text}");
}

/// Connections that trickle request heads, one header line every [`TRICKLE_EVERY`] per
/// connection, from one thread over `clients` nonblocking sockets: each sends the
/// request line and an unfinished header line, then a line at a time, never the empty
/// line that ends a head. A connection the server closes (or answers, 408 or 503) is
/// opened again a second later, as an attacker would. Ends when `stop` is set, or after
/// `limit` in any case. Returns how many connections it opened.
fn trickle(addr: std::net::SocketAddr, clients: usize, stop: &std::sync::atomic::AtomicBool, limit: Duration) -> usize {
    use std::io::{Read as _, Write as _};
    struct Client {
        stream: Option<std::net::TcpStream>,
        next: Instant,
    }
    let started = Instant::now();
    let mut clients: Vec<Client> = (0..clients)
        .map(|i| Client { stream: None, next: started + TRICKLE_EVERY.mul_f64(i as f64 / clients as f64) / 4 })
        .collect();
    let mut opened = 0;
    while !stop.load(std::sync::atomic::Ordering::SeqCst) && started.elapsed() < limit {
        let now = Instant::now();
        for client in &mut clients {
            if now < client.next {
                continue;
            }
            match client.stream.take() {
                None => {
                    let Ok(mut stream) = std::net::TcpStream::connect_timeout(&addr, Duration::from_secs(1)) else {
                        client.next = now + Duration::from_secs(1);
                        continue;
                    };
                    opened += 1;
                    let sent = stream.write_all(b"GET /state.json HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: a");
                    if sent.is_ok() && stream.set_nonblocking(true).is_ok() {
                        client.stream = Some(stream);
                    }
                    client.next = now + TRICKLE_EVERY;
                }
                Some(mut stream) => {
                    let mut byte = [0u8; 512];
                    let open = matches!(stream.read(&mut byte), Err(e) if e.kind() == std::io::ErrorKind::WouldBlock);
                    if open && stream.write_all(b"a\r\nX-Slow: a").is_ok() {
                        client.stream = Some(stream);
                        client.next = now + TRICKLE_EVERY;
                    } else {
                        client.next = now + Duration::from_secs(1);
                    }
                }
            }
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    opened
}

/// How often each trickling connection sends a header line: far inside the 30 s a read
/// may stall.
const TRICKLE_EVERY: Duration = Duration::from_secs(2);

#[test]
fn clients_that_trickle_their_request_heads_lock_no_one_out() {
    let served = Served::start(&args!["view", head()]);
    served.wait_for("the load", |s| s["build"] == 1);
    let addr: std::net::SocketAddr = served.addr.parse().expect("an address");
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let trickling = {
        let stop = stop.clone();
        std::thread::spawn(move || trickle(addr, 200, &stop, Duration::from_secs(40)))
    };
    // Time for the trickling connections to take every place the server has.
    std::thread::sleep(Duration::from_secs(2));
    let mut answers = Vec::new();
    for _ in 0..10 {
        answers.push(served.get_within("/state.json", Duration::from_secs(2)).map(|r| r.status));
        std::thread::sleep(Duration::from_millis(500));
    }
    stop.store(true, std::sync::atomic::Ordering::SeqCst);
    let opened = trickling.join().expect("the trickling thread");
    assert!(opened >= 200, "all the trickling clients connected ({opened})");
    let good = answers.iter().filter(|a| matches!(a, Ok(200))).count();
    assert_eq!(good, answers.len(), "{good} of {} answered 200 within 2 s: {answers:?}", answers.len());
}

#[test]
fn silent_connections_lock_no_one_out() {
    let served = Served::start(&args!["view", head()]);
    served.wait_for("the load", |s| s["build"] == 1);
    let mut silent: Vec<std::net::TcpStream> =
        (0..100).map(|_| std::net::TcpStream::connect(&served.addr).expect("connect")).collect();
    for _ in 0..5 {
        let reply = served.get_within("/state.json", Duration::from_secs(2));
        assert!(matches!(reply, Ok(ref r) if r.status == 200), "{reply:?}");
    }
    // The oldest were shut down to make room, and soon.
    let first = &mut silent[0];
    first.set_read_timeout(Some(Duration::from_secs(2))).expect("set a read timeout");
    let mut byte = [0u8; 1];
    let read = std::io::Read::read(first, &mut byte);
    assert!(
        matches!(read, Ok(0)) || read.as_ref().is_err_and(|e| e.kind() == std::io::ErrorKind::ConnectionReset),
        "{read:?}"
    );
}

#[test]
fn a_request_head_has_a_deadline_that_trickling_does_not_move() {
    let served = Served::start(&args!["view", head()]);
    served.wait_for("the load", |s| s["build"] == 1);
    let started = Instant::now();
    let mut stream = std::net::TcpStream::connect(&served.addr).expect("connect");
    stream.set_read_timeout(Some(Duration::from_millis(500))).expect("set a read timeout");
    std::io::Write::write_all(&mut stream, b"GET /state.json HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: a").expect("send");
    let mut answer = Vec::new();
    // A line every half second, for at most 15 s: the server's answer ends it.
    while started.elapsed() < Duration::from_secs(15) {
        let mut chunk = [0u8; 1024];
        match std::io::Read::read(&mut stream, &mut chunk) {
            Ok(0) => break,
            Ok(n) => answer.extend_from_slice(&chunk[..n]),
            Err(e) if matches!(e.kind(), std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut) => {
                if std::io::Write::write_all(&mut stream, b"a\r\nX-Slow: a").is_err() {
                    break;
                }
            }
            Err(_) => break,
        }
    }
    let elapsed = started.elapsed();
    let text = String::from_utf8_lossy(&answer);
    assert!(text.starts_with("HTTP/1.1 408"), "after {elapsed:?}: {text:?}");
    assert!(elapsed < Duration::from_secs(8), "the head's deadline is a few seconds: {elapsed:?}");
}

#[test]
fn refuses_malformed_host_ports_and_ambiguous_lengths() {
    let served = Served::start(&args!["view", head()]);
    let port = served.addr.rsplit(':').next().expect("a port");
    for (why, fields) in [
        ("a port that is not a number", "Host: localhost:http\r\n".to_owned()),
        ("a port with a tail", format!("Host: localhost:{port}x\r\n")),
        ("a port too large", format!("Host: 127.0.0.1:{port}0000\r\n")),
        ("two Hosts", format!("Host: localhost:{port}\r\nHost: evil.example\r\n")),
        ("two Content-Lengths", format!("Host: localhost:{port}\r\nContent-Length: 0\r\nContent-Length: 0\r\n")),
        ("a Content-Length that is not a number", format!("Host: localhost:{port}\r\nContent-Length: zero\r\n")),
        ("a signed Content-Length", format!("Host: localhost:{port}\r\nContent-Length: +0\r\n")),
        (
            "Content-Length and Transfer-Encoding",
            format!("Host: localhost:{port}\r\nContent-Length: 0\r\nTransfer-Encoding: chunked\r\n"),
        ),
    ] {
        let reply = served.raw(&format!("GET /state.json HTTP/1.1\r\n{fields}Connection: close\r\n\r\n"));
        assert_eq!(reply.status, 400, "{why}: {}", String::from_utf8_lossy(&reply.body));
    }
    let fine = served.raw(&format!(
        "GET /state.json HTTP/1.1\r\nHost: localhost:{port}\r\nContent-Length: 0\r\nConnection: close\r\n\r\n"
    ));
    assert_eq!(fine.status, 200);
}

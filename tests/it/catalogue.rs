//! The bad-input catalogue: every way of breaking an asset or a recipe that tests
//! elsewhere do not cover, each run through the CLI. Each must end in exit code 1 with a
//! message that names the cause — never a panic or an abort — within a memory and time
//! bound; and legal but awkward geometry must build normally.
//!
//! Every test prints its rows as a table `input → message` (run with `--nocapture`
//! to see them), so a review can quote what a user would read.
//!
//! Memory is bounded by a watchdog, not by `ulimit`: an address-space limit would turn
//! an unbounded allocation into a tidy "does not fit in memory" and hide it. The watchdog
//! samples the child's peak resident size (`VmHWM` in `/proc/PID/status`) every few
//! milliseconds and kills it past [`MAX_RSS_KIB`].

use std::ffi::{OsStr, OsString};
use std::io::Read as _;
use std::path::Path;
use std::process::Stdio;
use std::time::{Duration, Instant};

use crate::common::assets::{self, args};
use crate::common::{fixtures, validator};
use serde_json::{json, Value};

/// Peak resident memory allowed to one morphmix run on a bad input.
const MAX_RSS_KIB: u64 = 1 << 20; // 1 GiB
/// Wall time allowed to one run (debug build, two cores shared with other tests).
const MAX_TIME: Duration = Duration::from_secs(120);

// --- Running morphmix under a watchdog ----------------------------------------------

struct Run {
    code: Option<i32>,
    stdout_len: usize,
    stderr: String,
    peak_kib: u64,
    elapsed: Duration,
    /// Why the watchdog killed the run, if it did.
    killed: Option<String>,
}

fn peak_rss_kib(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

/// Runs morphmix with `args`, killing it past [`MAX_RSS_KIB`] or [`MAX_TIME`].
fn run_bounded<I, S>(args: I) -> Run
where
    I: IntoIterator<Item = S>,
    S: AsRef<OsStr>,
{
    run_bounded_with(args, MAX_RSS_KIB)
}

/// [`run_bounded`] with another memory limit, for large legal inputs.
fn run_bounded_with<I, S>(args: I, max_rss_kib: u64) -> Run
where
    I: IntoIterator<Item = S>,
    S: AsRef<OsStr>,
{
    let started = Instant::now();
    let mut child = assets::morphmix_cmd(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("morphmix starts");
    let mut stdout = child.stdout.take().unwrap();
    let mut stderr = child.stderr.take().unwrap();
    let out_reader = std::thread::spawn(move || {
        let mut buf = Vec::new();
        let _ = stdout.read_to_end(&mut buf);
        buf.len()
    });
    let err_reader = std::thread::spawn(move || {
        let mut buf = Vec::new();
        let _ = stderr.read_to_end(&mut buf);
        String::from_utf8_lossy(&buf).into_owned()
    });
    let pid = child.id();
    let mut peak = 0;
    let mut killed = None;
    let status = loop {
        if let Some(status) = child.try_wait().expect("wait for morphmix") {
            break status;
        }
        peak = peak.max(peak_rss_kib(pid).unwrap_or(0));
        if killed.is_none() {
            if peak > max_rss_kib {
                killed = Some(format!("killed: resident memory reached {} MiB", peak / 1024));
            } else if started.elapsed() > MAX_TIME {
                killed = Some(format!("killed: still running after {:?}", MAX_TIME));
            }
            if killed.is_some() {
                let _ = child.kill();
            }
        }
        std::thread::sleep(Duration::from_millis(3));
    };
    Run {
        code: status.code(),
        stdout_len: out_reader.join().unwrap(),
        stderr: err_reader.join().unwrap(),
        peak_kib: peak,
        elapsed: started.elapsed(),
        killed,
    }
}

/// The first line of an error, without `error: ` and the temporary folder's path.
fn headline(stderr: &str, dir: &Path) -> String {
    let prefix = format!("{}/", dir.display());
    let line = stderr.lines().find(|l| l.starts_with("error: ")).unwrap_or(stderr.lines().next().unwrap_or(""));
    line.trim_start_matches("error: ").replace(&prefix, "").chars().take(200).collect()
}

fn print_table(title: &str, rows: &[(String, String)]) {
    let mut table = format!("\n{title}\n| input | message |\n| --- | --- |\n");
    for (input, message) in rows {
        table += &format!("| {input} | {} |\n", message.replace('|', "\\|"));
    }
    eprintln!("{table}");
}

/// Checks a bounded run: within the limits, exit 1, no panic, every `expected` text.
fn check_failure(run: &Run, expected: &[&str]) -> Result<(), String> {
    if let Some(killed) = &run.killed {
        return Err(killed.clone());
    }
    if run.stderr.contains("panicked") || run.code != Some(1) {
        return Err(format!("exit {:?} (1 expected): {}", run.code, run.stderr.trim()));
    }
    match expected.iter().find(|e| !run.stderr.contains(*e)) {
        Some(missing) => Err(format!("the message lacks {missing:?}: {}", run.stderr.trim())),
        None => Ok(()),
    }
}

fn tmp_files(dir: &Path) -> Vec<OsString> {
    std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name())
        .filter(|n| n.to_string_lossy().ends_with(".tmp"))
        .collect()
}

// --- Building broken assets ------------------------------------------------------------

const TRIANGLE: [[f32; 3]; 3] = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];

/// The fixture triangle (accessors 0 POSITION, 1 target, 2 u16 indices; BIN 0..36
/// positions, 36..72 target deltas, 72..78 indices) after `edit`.
fn triangle_parts(edit: impl FnOnce(&mut Value, &mut Vec<u8>)) -> (Value, Vec<u8>) {
    let (mut json, mut bin) = fixtures::triangle(TRIANGLE);
    edit(&mut json, &mut bin);
    (json, bin)
}

fn triangle_glb(edit: impl FnOnce(&mut Value, &mut Vec<u8>)) -> Vec<u8> {
    let (json, bin) = triangle_parts(edit);
    morphmix::gltf::glb::write(json.to_string().as_bytes(), Some(&bin)).unwrap()
}

fn push_accessor(json: &mut Value, accessor: Value) -> usize {
    let accessors = json["accessors"].as_array_mut().unwrap();
    accessors.push(accessor);
    accessors.len() - 1
}

fn u32_bytes(values: &[u32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

fn u16_bytes(values: &[u16]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

/// Little-endian u32 at byte `at`.
fn set_u32(bytes: &mut [u8], at: usize, value: u32) {
    bytes[at..at + 4].copy_from_slice(&value.to_le_bytes());
}

fn get_u32(bytes: &[u8], at: usize) -> u32 {
    u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap())
}

/// The good triangle GLB and where its chunks are: (bytes, JSON chunk length, BIN
/// chunk header offset).
fn glb_layout() -> (Vec<u8>, usize, usize) {
    let glb = fixtures::triangle_glb();
    let json_len = get_u32(&glb, 12) as usize;
    (glb, json_len, 20 + json_len)
}

/// One asset that must be refused.
struct BadAsset {
    input: &'static str,
    file: &'static str,
    bytes: Vec<u8>,
    expected: Vec<&'static str>,
}

fn bad(input: &'static str, file: &'static str, bytes: Vec<u8>, expected: &[&'static str]) -> BadAsset {
    BadAsset { input, file, bytes, expected: expected.to_vec() }
}

/// Runs `copy` and `inspect` on each asset: bounded, exit 1, the named cause, the
/// input unchanged and nothing written. Returns the table rows; panics listing every
/// case that misbehaved.
fn reject_assets(title: &str, cases: Vec<BadAsset>) -> Vec<(String, String)> {
    let mut rows = Vec::new();
    let mut wrong = Vec::new();
    for case in cases {
        let dir = tempfile::tempdir().unwrap();
        let input = dir.path().join(case.file);
        std::fs::write(&input, &case.bytes).unwrap();
        let out = dir.path().join("out.glb");
        let mut message = String::new();
        for command in ["copy", "inspect"] {
            let args: Vec<&OsStr> =
                if command == "copy" { args![command, input, out].to_vec() } else { args![command, input].to_vec() };
            let run = run_bounded(&args);
            if let Err(e) = check_failure(&run, &case.expected) {
                wrong.push(format!("{command} {}: {e}", case.input));
                continue;
            }
            // Within bounds: the harness's own check (exit 1, no "panicked") agrees.
            let stderr = assets::morphmix_fails(&args);
            if command == "copy" {
                message = headline(&stderr, dir.path());
            }
            if !stderr.contains(case.file) {
                wrong.push(format!("{command} {}: the message does not name the file: {stderr}", case.input));
            }
        }
        if out.exists() {
            wrong.push(format!("{}: an output was written", case.input));
        }
        if std::fs::read(&input).unwrap() != case.bytes {
            wrong.push(format!("{}: the input changed", case.input));
        }
        if !tmp_files(dir.path()).is_empty() {
            wrong.push(format!("{}: temporary files left: {:?}", case.input, tmp_files(dir.path())));
        }
        rows.push((case.input.to_owned(), message));
    }
    print_table(title, &rows);
    assert!(wrong.is_empty(), "{} case(s) misbehaved:\n{}", wrong.len(), wrong.join("\n"));
    rows
}

#[test]
fn container_catalogue() {
    let (good, json_len, bin_at) = glb_layout();
    let file_len = good.len();
    let mut cases = Vec::new();

    // Truncated chunks, with the header's total patched to the cut length (a plain
    // truncation is tests/it/bad_inputs.rs's "header declares").
    let cut = |at: usize| {
        let mut g = good[..at].to_vec();
        set_u32(&mut g, 8, at as u32);
        g
    };
    cases.push(bad("JSON chunk cut halfway", "json_cut.glb", cut(20 + json_len / 2), &["byte 12", "chunk 0 declares"]));
    cases.push(bad(
        "BIN chunk cut halfway",
        "bin_cut.glb",
        cut(bin_at + 8 + 40),
        &["chunk 1 declares", "only 40 remain"],
    ));
    cases.push(bad("BIN chunk header cut", "bin_header_cut.glb", cut(bin_at + 4), &["truncated chunk header"]));

    // Lying lengths.
    let mut g = good.clone();
    set_u32(&mut g, 12, 0xFFFF_FFF0);
    cases.push(bad("JSON chunk length 4294967280 (> file)", "json_len.glb", g, &["chunk 0 declares 4294967280 bytes"]));
    let mut g = good.clone();
    set_u32(&mut g, bin_at, get_u32(&good, bin_at) + 1000);
    cases.push(bad("BIN chunk length 1000 past the file", "bin_len.glb", g, &["chunk 1 declares", "bytes but only"]));
    let mut g = good.clone();
    set_u32(&mut g, 8, (bin_at + 4) as u32);
    cases.push(bad("header length < file (cuts the BIN header)", "hdr_short.glb", g, &["truncated chunk header"]));
    let mut g = good.clone();
    set_u32(&mut g, 8, 0);
    cases.push(bad("header length 0", "hdr_zero.glb", g, &["byte 12", "no JSON chunk"]));
    let mut g = good.clone();
    set_u32(&mut g, 8, u32::MAX);
    cases.push(bad("header length 4294967295 (> file)", "hdr_huge.glb", g, &["header declares 4294967295 bytes"]));
    // Chunk order.
    let mut g = good.clone();
    g[16..20].copy_from_slice(b"BIN\0");
    cases.push(bad("first chunk is BIN, not JSON", "bin_first.glb", g, &["the first chunk is not a JSON chunk"]));
    let mut g = good.clone();
    g[bin_at + 4..bin_at + 8].copy_from_slice(b"JSON");
    cases.push(bad("two JSON chunks", "two_json.glb", g, &["a second JSON chunk"]));
    // Not JSON inside the container.
    let json = b"{\"asset\": {\"version\": \"2.0\"}, \"meshes\": [";
    let g = morphmix::gltf::glb::write(json, None).unwrap();
    cases.push(bad("JSON chunk that ends mid-array", "json_eof.glb", g, &["invalid JSON", "EOF"]));
    let g = morphmix::gltf::glb::write(b"\xff\xfe{}", None).unwrap();
    cases.push(bad("JSON chunk that is not UTF-8", "json_bytes.glb", g, &["invalid JSON"]));
    assert_eq!(file_len % 4, 0);
    reject_assets("GLB container", cases);
}

#[test]
fn document_catalogue() {
    let mut cases = Vec::new();
    // byteLength beyond the data.
    cases.push(bad(
        "buffer byteLength 100 past the BIN chunk",
        "buflen.glb",
        triangle_glb(|json, bin| json["buffers"][0]["byteLength"] = json!(bin.len() + 100)),
        &["/buffers/0", "byteLength is 196 but only 96 bytes are present"],
    ));
    cases.push(bad(
        "bufferView past the end of its buffer",
        "view_len.glb",
        triangle_glb(|json, _| json["bufferViews"][1]["byteLength"] = json!(1000)),
        &["/bufferViews/1", "bytes 36..1036 run past the end of buffer 0"],
    ));
    cases.push(bad(
        "bufferView byteOffset 2^64-1",
        "view_offset.glb",
        triangle_glb(|json, _| json["bufferViews"][0]["byteOffset"] = json!(u64::MAX)),
        &["/bufferViews/0", "run past the end of buffer 0"],
    ));
    // Accessors past their data.
    cases.push(bad(
        "accessor byteOffset 4 pushes the target past its bufferView",
        "acc_offset.glb",
        triangle_glb(|json, _| json["accessors"][1]["byteOffset"] = json!(4)),
        &["/accessors/1", "3 elements of 12 bytes (stride 12) from offset 4 run past bufferView 1"],
    ));
    cases.push(bad(
        "accessor byteOffset 2^64-1",
        "acc_offset_max.glb",
        triangle_glb(|json, _| json["accessors"][0]["byteOffset"] = json!(u64::MAX)),
        &["/accessors/0", "run past bufferView 0"],
    ));
    cases.push(bad(
        "target accessor count 1000000 past its bufferView",
        "acc_count.glb",
        triangle_glb(|json, _| json["accessors"][1]["count"] = json!(1_000_000)),
        &["/accessors/1", "1000000 elements", "run past bufferView 1"],
    ));
    cases.push(bad(
        "byteStride 4 smaller than a VEC3",
        "stride.glb",
        triangle_glb(|json, _| json["bufferViews"][0]["byteStride"] = json!(4)),
        &["/accessors/0", "byteStride 4 is smaller than one element (12 bytes)"],
    ));
    cases.push(bad(
        "target count 2 ≠ POSITION count 3",
        "target_count.glb",
        triangle_glb(|json, _| {
            json["accessors"][1]["count"] = json!(2);
            // The bounds of the two deltas left, so that the count is what is wrong.
            json["accessors"][1]["min"] = json!([0.0, 0.0, 1.0]);
        }),
        &["/meshes/0/primitives/0/targets/0/POSITION", "has 2 elements but POSITION has 3"],
    ));
    // Indices past the vertex count: u32, and through sparse substitution.
    cases.push(bad(
        "u32 index 4294967295 past the vertex count",
        "index_u32.glb",
        triangle_glb(|json, bin| {
            let view = fixtures::append_view(json, bin, &u32_bytes(&[0, 1, u32::MAX]));
            let acc =
                push_accessor(json, json!({"bufferView": view, "componentType": 5125, "count": 3, "type": "SCALAR"}));
            json["meshes"][0]["primitives"][0]["indices"] = json!(acc);
        }),
        &["/meshes/0/primitives/0/indices", "index 4294967295 at position 2 is out of range", "3 vertices"],
    ));
    cases.push(bad(
        "sparse indices accessor substituting index 7",
        "index_sparse.glb",
        triangle_glb(|json, bin| {
            let at = fixtures::append_view(json, bin, &[2]);
            let value = fixtures::append_view(json, bin, &u16_bytes(&[7]));
            json["accessors"][2]["sparse"] = json!({
                "count": 1,
                "indices": {"bufferView": at, "componentType": 5121},
                "values": {"bufferView": value}
            });
        }),
        &["/meshes/0/primitives/0/indices", "index 7 at position 2 is out of range"],
    ));
    cases.push(bad(
        "sparse.indices entry 5 past the accessor count 3",
        "sparse_range.glb",
        triangle_glb(|json, bin| {
            let at = fixtures::append_view(json, bin, &[5]);
            let value = fixtures::append_view(json, bin, &fixtures::f32_bytes(&[0.0, 0.0, 1.0]));
            json["accessors"][1]["sparse"] =
                json!({"count": 1, "indices": {"bufferView": at, "componentType": 5121}, "values": {"bufferView": value}});
        }),
        &["/accessors/1/sparse/indices", "sparse index 5 (entry 0) is out of range for count 3"],
    ));
    cases.push(bad(
        "sparse.indices not increasing (2, 1)",
        "sparse_order.glb",
        triangle_glb(|json, bin| {
            let at = fixtures::append_view(json, bin, &[2, 1]);
            let value = fixtures::append_view(json, bin, &fixtures::f32_bytes(&[0.0; 6]));
            json["accessors"][1]["sparse"] =
                json!({"count": 2, "indices": {"bufferView": at, "componentType": 5121}, "values": {"bufferView": value}});
        }),
        &["/accessors/1/sparse/indices", "sparse indices must strictly increase: entry 1 is 1 after 2"],
    ));
    cases.push(bad(
        "sparse count 4 > accessor count 3",
        "sparse_count.glb",
        triangle_glb(|json, bin| {
            let at = fixtures::append_view(json, bin, &[0, 1, 2, 3]);
            json["accessors"][1]["sparse"] =
                json!({"count": 4, "indices": {"bufferView": at, "componentType": 5121}, "values": {"bufferView": 1}});
        }),
        &["/accessors/1/sparse/count", "sparse count 4 must be between 1 and the accessor's count 3"],
    ));
    // Non-finite values in a target (tests/it/bad_inputs.rs covers the base).
    cases.push(bad(
        "+inf in a target's POSITION delta",
        "target_inf.glb",
        triangle_glb(|_, bin| bin[36 + 12..36 + 16].copy_from_slice(&f32::INFINITY.to_le_bytes())),
        &["/accessors/1", "target 0 POSITION of vertex 1 is not finite"],
    ));
    cases.push(bad(
        "NaN in a target through sparse values",
        "target_nan_sparse.glb",
        triangle_glb(|json, bin| {
            let at = fixtures::append_view(json, bin, &[2]);
            let value = fixtures::append_view(json, bin, &fixtures::f32_bytes(&[0.0, f32::NAN, 0.0]));
            json["accessors"][1]["sparse"] =
                json!({"count": 1, "indices": {"bufferView": at, "componentType": 5121}, "values": {"bufferView": value}});
        }),
        &["/accessors/1", "target 0 POSITION of vertex 2 is not finite"],
    ));
    cases.push(bad(
        "-inf in a NORMAL",
        "normal_inf.glb",
        triangle_glb(|json, bin| {
            let mut normals = fixtures::f32_bytes(&[0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0]);
            normals[20..24].copy_from_slice(&f32::NEG_INFINITY.to_le_bytes());
            let view = fixtures::append_view(json, bin, &normals);
            let acc =
                push_accessor(json, json!({"bufferView": view, "componentType": 5126, "count": 3, "type": "VEC3"}));
            json["meshes"][0]["primitives"][0]["attributes"]["NORMAL"] = json!(acc);
        }),
        &["/accessors/5", "NORMAL of vertex 1 is not finite"],
    ));
    // Structure.
    cases.push(bad(
        // A primitive may go without POSITION, but not a target that moves it.
        "target moving the POSITION of a primitive without one",
        "no_position.glb",
        triangle_glb(|json, _| json["meshes"][0]["primitives"][0]["attributes"] = json!({"NORMAL": 1})),
        // `copy` names the target (a rule of the document), `inspect` the primitive (it
        // decodes geometry, and there is none).
        &["/meshes/0/primitives/0/", "POSITION"],
    ));
    cases.push(bad(
        "targets differ between primitives (1 vs 0)",
        "target_mismatch.glb",
        triangle_glb(|json, _| {
            let second = json!({"attributes": {"POSITION": 0}, "indices": 2});
            json["meshes"][0]["primitives"].as_array_mut().unwrap().push(second);
        }),
        &["/meshes/0/primitives/1/targets", "0 morph targets, but the mesh's first primitive has 1"],
    ));
    cases.push(bad(
        "mode 7",
        "mode.glb",
        triangle_glb(|json, _| json["meshes"][0]["primitives"][0]["mode"] = json!(7)),
        &["/meshes/0/primitives/0/mode", "mode 7 is not 0–6"],
    ));
    cases.push(bad(
        "indices accessor of VEC3 floats",
        "index_float.glb",
        triangle_glb(|json, _| json["meshes"][0]["primitives"][0]["indices"] = json!(0)),
        &["/accessors/0", "indices must be SCALAR of 5121, 5123 or 5125, not VEC3 of 5126"],
    ));
    // Resource bombs that must fail fast.
    let mut depth_bomb = String::from(r#"{"asset": {"version": "2.0"}, "extras": "#);
    depth_bomb += &"[".repeat(100_000);
    depth_bomb += &"]".repeat(100_000);
    depth_bomb += "}";
    cases.push(bad(
        "100,000 nested arrays in extras",
        "deep.gltf",
        depth_bomb.into_bytes(),
        &["invalid JSON", "recursion limit exceeded"],
    ));
    cases.push(bad(
        "POSITION count 4e9 without bufferView (zero-filled, 48 GB)",
        "zeros_pos.glb",
        triangle_glb(|json, _| {
            json["accessors"][0] = json!({"componentType": 5126, "count": 4_000_000_000u64, "type": "VEC3", "min": [0, 0, 0], "max": [0, 0, 0]});
        }),
        &["/accessors/0", "count 4000000000 is implausibly large"],
    ));
    cases.push(bad(
        "target count 4e9 without bufferView",
        "zeros_target.glb",
        triangle_glb(|json, _| {
            json["accessors"][1] = json!({"componentType": 5126, "count": 4_000_000_000u64, "type": "VEC3", "min": [0, 0, 0], "max": [0, 0, 0]});
        }),
        &["/accessors/1", "count 4000000000 is implausibly large"],
    ));
    cases.push(bad(
        "POSITION count 2^64-1 without bufferView",
        "zeros_max.glb",
        triangle_glb(|json, _| {
            json["accessors"][0] =
                json!({"componentType": 5126, "count": u64::MAX, "type": "VEC3", "min": [0, 0, 0], "max": [0, 0, 0]});
        }),
        &["/accessors/0", "implausibly large"],
    ));
    reject_assets("glTF document", cases);
}

/// An accessor's `count` is one number in the JSON, and a zero-filled (or sparse, or
/// lying) accessor decodes into as many elements as it says; whatever that count, the
/// run must end in an error naming the accessor within [`MAX_RSS_KIB`]. The tests that
/// use this are the cases that did not, when they were written (regression tests).
fn reject_bomb(input: &'static str, file: &'static str, bytes: Vec<u8>, expected: &[&'static str]) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join(file);
    std::fs::write(&path, &bytes).unwrap();
    let run = run_bounded(args!["inspect", path]);
    let message = match &run.killed {
        Some(k) => k.clone(),
        None if run.code.is_none() => format!("aborted by a signal: {}", run.stderr.lines().next().unwrap_or("")),
        None => headline(&run.stderr, dir.path()),
    };
    print_table(
        "Accessor counts (memory)",
        &[(input.to_owned(), format!("{message} (peak {} MiB, {:?})", run.peak_kib / 1024, run.elapsed))],
    );
    if let Err(e) = check_failure(&run, expected) {
        panic!("{input}: {e}");
    }
}

#[test]
fn zero_filled_index_accessor_of_count_4e9_is_refused_in_bounded_memory() {
    // read_indices has no cap for accessors without a bufferView: this one asks for
    // 16 GB of zeros (and then 1.3e9 triangles).
    let bytes = triangle_glb(|json, _| {
        json["accessors"][2] = json!({"componentType": 5125, "count": 4_000_000_000u64, "type": "SCALAR"});
    });
    reject_bomb("indices count 4e9 without bufferView (16 GB)", "zeros_indices.glb", bytes, &["/accessors/2"]);
}

#[test]
fn sparse_accessor_over_zeros_of_count_1_5e9_is_refused_in_bounded_memory() {
    // The zero-filled cap is skipped when the accessor is sparse: one sparse entry over
    // 1.5e9 zero VEC3s asks for 18 GB.
    let bytes = triangle_glb(|json, bin| {
        let at = fixtures::append_view(json, bin, &[0]);
        json["accessors"][1] = json!({
            "componentType": 5126, "count": 1_500_000_000u64, "type": "VEC3", "min": [0, 0, 0], "max": [0, 0, 1],
            "sparse": {"count": 1, "indices": {"bufferView": at, "componentType": 5121}, "values": {"bufferView": 1}}
        });
    });
    reject_bomb("sparse target over zeros, count 1.5e9 (18 GB)", "zeros_sparse.glb", bytes, &["/accessors/1"]);
}

#[test]
fn zero_filled_position_accessor_at_the_cap_is_refused_in_bounded_memory() {
    // count = 2^28 passes the `count > 1 << 28` cap: 3.2 GB of positions, as much again
    // for the target, then the weld's hash map asks for 17.7 GB and the process aborts.
    let bytes = triangle_glb(|json, _| {
        json["accessors"][0] =
            json!({"componentType": 5126, "count": 1u64 << 28, "type": "VEC3", "min": [0, 0, 0], "max": [0, 0, 0]});
        json["accessors"][1] =
            json!({"componentType": 5126, "count": 1u64 << 28, "type": "VEC3", "min": [0, 0, 0], "max": [0, 0, 0]});
        json["meshes"][0]["primitives"][0].as_object_mut().unwrap().remove("indices");
    });
    reject_bomb(
        "POSITION and target count 2^28 without bufferView (3.2 GB each)",
        "zeros_cap.glb",
        bytes,
        &["/accessors/0"],
    );
}

/// Found by the `accessor` fuzz target (a count of 1.5e9 VEC2 on a bufferView that does
/// not exist: malloc of 12.5 GB): `read_f32` and `read_indices` reserve and zero
/// `count × components` values before they check the bufferView, so an accessor whose
/// count runs past its data allocates first and fails after.
#[test]
fn accessor_count_past_its_buffer_view_is_refused_before_allocating() {
    let bytes = triangle_glb(|json, _| json["accessors"][1]["count"] = json!(1_000_000_000));
    reject_bomb(
        "target count 1e9 on its 36-byte bufferView (12 GB)",
        "count_past_view.glb",
        bytes,
        &["/accessors/1", "run past bufferView 1"],
    );
}

/// The fuzz target's input itself, as the CLI reads it (tests/fixtures/bad/).
#[test]
fn fuzzed_accessor_on_a_missing_buffer_view_is_refused_before_allocating() {
    let file = "missing_view_huge_count.gltf";
    let bytes = std::fs::read(assets::root().join("tests/fixtures/bad").join(file)).unwrap();
    reject_bomb(
        "fuzz: count 1568497021 VEC2 on a bufferView that does not exist (12.5 GB)",
        file,
        bytes,
        &["/accessors/0", "does not exist"],
    );
}

#[test]
fn accessor_on_a_missing_buffer_view_is_refused_before_allocating() {
    let bytes = triangle_glb(|json, _| {
        json["accessors"][1]["count"] = json!(1_000_000_000);
        json["accessors"][1]["bufferView"] = json!(99);
    });
    reject_bomb(
        "target count 1e9 on bufferView 99, which does not exist (12 GB)",
        "missing_view.glb",
        bytes,
        &["bufferViews[99] does not exist"],
    );
}

#[test]
fn index_count_past_its_buffer_view_is_refused_before_allocating() {
    let bytes = triangle_glb(|json, _| json["accessors"][2]["count"] = json!(1_000_000_000));
    reject_bomb(
        "indices count 1e9 on their 6-byte bufferView (4 GB)",
        "indices_past_view.glb",
        bytes,
        &["/accessors/2", "run past bufferView 2"],
    );
}

#[test]
fn overlapping_buffer_views_load() {
    // Legal glTF: bufferView 1 covers the positions and the target; the target's
    // accessor reads its half through a byteOffset, and a second target aliases the
    // positions' own view.
    let glb = triangle_glb(|json, _| {
        // Views shared by two accessors need a byteStride (glTF 2.0 §3.6.2.4).
        json["bufferViews"][0]["byteStride"] = json!(12);
        json["bufferViews"][1] = json!({"buffer": 0, "byteOffset": 0, "byteLength": 72, "byteStride": 12});
        json["accessors"][1]["byteOffset"] = json!(36);
        json["accessors"].as_array_mut().unwrap().push(json!({
            "bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
            "min": [0.0, 0.0, 0.0], "max": [1.0, 1.0, 0.0]
        }));
        json["meshes"][0]["primitives"][0]["targets"] = json!([{"POSITION": 1}, {"POSITION": 5}]);
        json["meshes"][0]["extras"]["targetNames"] = json!(["up", "again"]);
        json["meshes"][0]["weights"] = json!([0.0, 0.0]);
    });
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("overlap.glb");
    std::fs::write(&input, &glb).unwrap();
    let out = dir.path().join("out.glb");
    let report = assets::morphmix_ok(args!["inspect", input]);
    assert!(report.contains("up") && report.contains("again"), "{report}");
    assets::morphmix_ok(args!["copy", input, out]);
    let copy = morphmix::gltf::Asset::load(&out, &Default::default()).unwrap();
    let original = morphmix::gltf::Asset::load(&input, &Default::default()).unwrap();
    for a in [0, 1, 5] {
        assert_eq!(
            morphmix::gltf::accessor::read_f32(&copy, a, "test").unwrap().1,
            morphmix::gltf::accessor::read_f32(&original, a, "test").unwrap().1
        );
    }
    validator::assert_valid(&[&out]);
    print_table(
        "Legal but unusual",
        &[("overlapping bufferViews".into(), "loads, inspects and copies (exit 0)".into())],
    );
}

#[test]
fn a_million_targets_finish_in_bounded_memory() {
    // One primitive whose `targets` array has 1,000,000 entries, all the same accessor:
    // 17 MB of JSON. It is legal glTF, so it may load; it must finish, within bounds.
    let (mut json, bin) = fixtures::triangle(TRIANGLE);
    let n = 1_000_000;
    json["meshes"][0]["primitives"][0]["targets"] = Value::Array(vec![json!({"POSITION": 1}); n]);
    json["meshes"][0]["weights"] = Value::Array(vec![json!(0.0); n]);
    json["meshes"][0]["extras"].as_object_mut().unwrap().remove("targetNames");
    let glb = morphmix::gltf::glb::write(json.to_string().as_bytes(), Some(&bin)).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("million.glb");
    std::fs::write(&input, &glb).unwrap();
    let out = dir.path().join("out.glb");
    let mut rows = Vec::new();
    for args in [args!["inspect", input].to_vec(), args!["copy", input, out].to_vec()] {
        // 17 MB of JSON: a serde_json Value per entry and a decoded target each, so
        // allow more than for a small file (it peaks under 1 GiB today).
        let run = run_bounded_with(&args, 4 << 20);
        assert!(run.killed.is_none(), "{:?}: {}", args[0], run.killed.unwrap());
        assert!(!run.stderr.contains("panicked"), "{}", run.stderr);
        let outcome = match run.code {
            Some(0) => format!("succeeds ({} bytes of report)", run.stdout_len),
            Some(1) => format!("fails: {}", headline(&run.stderr, dir.path())),
            other => panic!("{:?} ended with {other:?}: {}", args[0], run.stderr),
        };
        rows.push((
            format!("10⁶ targets on one accessor, {}", args[0].to_string_lossy()),
            format!("{outcome}; peak {} MiB, {:.1} s", run.peak_kib / 1024, run.elapsed.as_secs_f32()),
        ));
    }
    if out.exists() {
        let copy = morphmix::gltf::Asset::load(&out, &Default::default()).unwrap();
        assert_eq!(copy.json()["meshes"][0]["primitives"][0]["targets"].as_array().unwrap().len(), n);
    }
    print_table("A million targets", &rows);
}

/// The million-targets case above is cheap only because its accessor has 3 vertices.
/// Targets may share an accessor (legal glTF), and each one is decoded on its own: 10,000
/// targets on one 100,000-vertex accessor are 2.5 MB of GLB and 12 GB decoded. It must
/// fail fast or succeed in bounded memory (e.g. by decoding a shared accessor once).
#[test]
fn targets_sharing_one_large_accessor_decode_in_bounded_memory() {
    let n = 100_000usize;
    let targets = 10_000usize;
    let positions: Vec<f32> = (0..n).flat_map(|i| [(i % 317) as f32 * 0.01, (i / 317) as f32 * 0.01, 0.0]).collect();
    let deltas: Vec<f32> = (0..n).flat_map(|i| [0.0, 0.0, 0.001 * (i % 7) as f32]).collect();
    let mut bin = fixtures::f32_bytes(&positions);
    bin.extend(fixtures::f32_bytes(&deltas));
    let max = [316.0 * 0.01, ((n - 1) / 317) as f32 * 0.01, 0.0];
    let json = json!({
        "asset": {"version": "2.0"},
        "meshes": [{"primitives": [{
            "attributes": {"POSITION": 0},
            "targets": vec![json!({"POSITION": 1}); targets]
        }]}],
        "accessors": [
            {"bufferView": 0, "componentType": 5126, "count": n, "type": "VEC3", "min": [0.0, 0.0, 0.0], "max": max},
            {"bufferView": 1, "componentType": 5126, "count": n, "type": "VEC3"}
        ],
        "bufferViews": [
            {"buffer": 0, "byteLength": 12 * n},
            {"buffer": 0, "byteOffset": 12 * n, "byteLength": 12 * n}
        ],
        "buffers": [{"byteLength": bin.len()}]
    });
    let glb = morphmix::gltf::glb::write(json.to_string().as_bytes(), Some(&bin)).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("shared_targets.glb");
    std::fs::write(&input, &glb).unwrap();
    let run = run_bounded(args!["inspect", input]);
    let outcome = match (&run.killed, run.code) {
        (Some(k), _) => k.clone(),
        (None, Some(0)) => "succeeds".to_owned(),
        (None, Some(1)) => format!("fails: {}", headline(&run.stderr, dir.path())),
        (None, other) => format!("exit {other:?}: {}", run.stderr.lines().next().unwrap_or("")),
    };
    print_table(
        "Targets sharing one accessor",
        &[(
            format!("{targets} targets on one {n}-vertex accessor ({} KB GLB)", glb.len() / 1000),
            format!("{outcome} (peak {} MiB, {:.1} s)", run.peak_kib / 1024, run.elapsed.as_secs_f32()),
        )],
    );
    assert!(run.killed.is_none(), "{}", outcome);
    assert!(matches!(run.code, Some(0 | 1)) && !run.stderr.contains("panicked"), "{outcome}");
}

// --- Recipes ------------------------------------------------------------------------------

/// Runs `build` and `check` with a recipe file on the 10k head: bounded, exit 1, the
/// named cause, nothing written.
fn reject_recipes(cases: Vec<(&'static str, &'static str, Vec<u8>, Vec<&'static str>)>) {
    let head = assets::root().join("samples/head_10k.glb");
    let before = std::fs::read(&head).unwrap();
    let mut rows = Vec::new();
    let mut wrong = Vec::new();
    for (input, file, bytes, expected) in cases {
        let dir = tempfile::tempdir().unwrap();
        let recipe = dir.path().join(file);
        std::fs::write(&recipe, &bytes).unwrap();
        let out = dir.path().join("out.glb");
        let build = args!["build", recipe, "-i", head, "-o", out];
        let check = args!["check", recipe, "-i", head];
        let mut message = String::new();
        for args in [&build[..], &check[..]] {
            let run = run_bounded(args);
            match check_failure(&run, &expected) {
                Err(e) => wrong.push(format!("{} {input}: {e}", args[0].to_string_lossy())),
                Ok(()) => {
                    let stderr = assets::morphmix_fails(args);
                    if args[0] == "build" {
                        message = format!(
                            "{} ({:.1} s, {} MiB)",
                            headline(&stderr, dir.path()),
                            run.elapsed.as_secs_f32(),
                            run.peak_kib / 1024
                        );
                    }
                }
            }
        }
        if out.exists() || !tmp_files(dir.path()).is_empty() {
            wrong.push(format!("{input}: something was written"));
        }
        rows.push((input.to_owned(), message));
    }
    assert_eq!(std::fs::read(&head).unwrap(), before, "the input asset changed");
    print_table("Recipes", &rows);
    assert!(wrong.is_empty(), "{} case(s) misbehaved:\n{}", wrong.len(), wrong.join("\n"));
}

#[test]
fn recipe_catalogue() {
    let mut cases = Vec::new();
    // Billion laughs: 9 levels of 10 aliases each, 10⁹ spheres if expanded.
    let mut laughs = String::from("version: 1\nregions:\n  l0: &l0 { sphere: { center: [0, 0, 0], radius: 1 } }\n");
    for level in 1..10 {
        let list = vec![format!("*l{}", level - 1); 10].join(", ");
        laughs += &format!("  l{level}: &l{level} {{ any_of: [{list}] }}\n");
    }
    laughs += "targets:\n  - { name: boom, regions: [ { region: l9, target: jawOpen } ] }\n";
    cases.push((
        "YAML alias bomb (10⁹ selectors)",
        "laughs.yaml",
        laughs.into_bytes(),
        vec!["laughs.yaml:", "recipes are small"],
    ));
    // 10,000 nested `not`, in YAML flow style and in JSON.
    let depth = 10_000;
    let nested = format!("{}{{ region: a }}{}", "{ not: ".repeat(depth), " }".repeat(depth));
    let yaml = format!(
        "version: 1\nregions:\n  a: {{ sphere: {{ center: [0, 0, 0], radius: 1 }} }}\n  r: {nested}\ntargets: []\n"
    );
    cases.push((
        "10,000 nested `not:` (YAML)",
        "deep.yaml",
        yaml.into_bytes(),
        vec!["deep.yaml:4:", "recipes are small"],
    ));
    let nested = format!("{}{{\"region\": \"a\"}}{}", "{\"not\": ".repeat(depth), "}".repeat(depth));
    let json_text = format!(
        "{{\"version\": 1, \"regions\": {{\"a\": {{\"sphere\": {{\"center\": [0, 0, 0], \"radius\": 1}}}}, \"r\": {nested}}}, \"targets\": []}}"
    );
    cases.push((
        "10,000 nested `not` (JSON)",
        "deep.json",
        json_text.into_bytes(),
        vec!["deep.json:1:", "recursion limit exceeded"],
    ));
    // 20 MB: a comment line of 20 million bytes after a valid start.
    let mut big = b"version: 1\ntargets: []\n#".to_vec();
    big.resize(20_000_000, b'x');
    big.push(b'\n');
    cases.push((
        "20 MB recipe",
        "big.yaml",
        big,
        vec!["big.yaml:", "the recipe is 20000001 bytes, more than the 16777216 this reads"],
    ));
    // Not UTF-8: Latin-1 "é" in a region name.
    let latin1 =
        b"version: 1\nregions:\n  caf\xe9: { sphere: { center: [0, 0, 0], radius: 1 } }\ntargets: []\n".to_vec();
    cases.push((
        "non-UTF-8 bytes (Latin-1 é)",
        "latin1.yaml",
        latin1,
        vec!["latin1.yaml", "the recipe is not UTF-8 text (byte 25)"],
    ));
    // UTF-16 with its byte-order mark (without one, ASCII in UTF-16 is valid UTF-8 with
    // NULs, and the YAML reader names the NUL).
    let utf16 = [0xFF, 0xFE].into_iter().chain("version: 1\n".encode_utf16().flat_map(u16::to_le_bytes)).collect();
    cases.push((
        "UTF-16LE text with BOM",
        "utf16.yaml",
        utf16,
        vec!["utf16.yaml", "the recipe is not UTF-8 text (byte 0)"],
    ));
    // Unknown selector.
    let unknown = "version: 1\nregions:\n  m: { spehre: { center: [0, 0, 0], radius: 1 } }\ntargets:\n  - { name: t, regions: [ { region: m, target: jawOpen } ] }\n";
    cases.push((
        "unknown selector `spehre`",
        "selector.yaml",
        unknown.as_bytes().to_vec(),
        vec!["selector.yaml:3:", "unknown variant `spehre`", "did you mean `sphere`"],
    ));
    let unknown_json = r#"{"version": 1, "regions": {"m": {"cylinder": {"radius": 1}}}, "targets": []}"#;
    cases.push((
        "unknown selector `cylinder` (JSON)",
        "selector.json",
        unknown_json.as_bytes().to_vec(),
        vec!["selector.json:1:", "unknown variant `cylinder`"],
    ));
    reject_recipes(cases);
}

// --- Legal but awkward geometry -------------------------------------------------------

/// One primitive of a test mesh: positions, optional u16 indices, mode, and its one
/// target's POSITION deltas (default: each vertex moves up by its x).
struct Prim {
    positions: Vec<[f32; 3]>,
    indices: Option<Vec<u16>>,
    mode: Option<u32>,
}

fn prim(positions: &[[f32; 3]], indices: Option<&[u16]>) -> Prim {
    Prim { positions: positions.to_vec(), indices: indices.map(<[u16]>::to_vec), mode: None }
}

fn bounds(points: &[[f32; 3]]) -> (Value, Value) {
    let (lo, hi) = crate::common::fixtures::point_bounds(points);
    (json!(lo), json!(hi))
}

/// A valid GLB with one mesh of `prims`, one target "lift" (z += 0.1·(1 + x)).
fn mesh_glb(prims: &[Prim]) -> Vec<u8> {
    let mut json = json!({
        "asset": {"version": "2.0", "generator": "morphmix catalogue"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"mesh": 0}],
        "meshes": [{"name": "Awkward", "extras": {"targetNames": ["lift"]}, "weights": [0.0], "primitives": []}],
        "accessors": [],
        "bufferViews": [],
        "buffers": [{"byteLength": 0}]
    });
    let mut bin = Vec::new();
    for p in prims {
        let deltas: Vec<[f32; 3]> = p.positions.iter().map(|v| [0.0, 0.0, 0.1 * (1.0 + v[0])]).collect();
        let attribute = |json: &mut Value, bin: &mut Vec<u8>, points: &[[f32; 3]]| {
            let view = fixtures::append_view(json, bin, &fixtures::f32_bytes(&points.concat()));
            let (min, max) = bounds(points);
            push_accessor(
                json,
                json!({"bufferView": view, "componentType": 5126, "count": points.len(), "type": "VEC3", "min": min, "max": max}),
            )
        };
        let position = attribute(&mut json, &mut bin, &p.positions);
        let target = attribute(&mut json, &mut bin, &deltas);
        let mut primitive = json!({"attributes": {"POSITION": position}, "targets": [{"POSITION": target}]});
        if let Some(indices) = &p.indices {
            let view = fixtures::append_view(&mut json, &mut bin, &u16_bytes(indices));
            let acc = push_accessor(
                &mut json,
                json!({"bufferView": view, "componentType": 5123, "count": indices.len(), "type": "SCALAR"}),
            );
            primitive["indices"] = json!(acc);
        }
        if let Some(mode) = p.mode {
            primitive["mode"] = json!(mode);
        }
        json["meshes"][0]["primitives"].as_array_mut().unwrap().push(primitive);
    }
    bin.resize(bin.len().next_multiple_of(4), 0);
    json["buffers"][0]["byteLength"] = json!(bin.len());
    morphmix::gltf::glb::write(json.to_string().as_bytes(), Some(&bin)).unwrap()
}

/// A 3×2 grid of vertices in z = 0 (x 0..2, y 0..1), four triangles.
const GRID: [[f32; 3]; 6] =
    [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 1.0, 0.0], [1.0, 1.0, 0.0], [2.0, 1.0, 0.0]];
const GRID_TRIANGLES: [u16; 12] = [0, 1, 4, 0, 4, 3, 1, 2, 5, 1, 5, 4];

/// Selects the vertices with x ≤ 0.5 (part of every mesh here) and mixes "lift" there.
const PART_RECIPE: &str = "version: 1
regions:
  left: { box: { min: [-10, -10, -10], max: [0.5, 10, 10] } }
targets:
  - name: leftLift
    regions: [ { region: left, target: lift } ]
";

#[test]
fn awkward_geometry_builds() {
    let grid = || prim(&GRID, Some(&GRID_TRIANGLES));
    let with = |extra_positions: &[[f32; 3]], extra_triangles: &[u16]| {
        let mut positions = GRID.to_vec();
        positions.extend_from_slice(extra_positions);
        let mut triangles = GRID_TRIANGLES.to_vec();
        triangles.extend_from_slice(extra_triangles);
        prim(&positions, Some(&triangles))
    };
    let cases: Vec<(&str, Vec<Prim>, Option<&str>)> = vec![
        // [0, 1, 2] is collinear, [3, 3, 4] repeats a corner: both have zero area.
        ("zero-area triangles (collinear, repeated corner)", vec![with(&[], &[0, 1, 2, 3, 3, 4])], None),
        // Edge 0–1 shared by three triangles (eyelash cards on a lid).
        (
            "non-manifold edge (three triangles on one edge)",
            vec![with(&[[0.5, -1.0, 0.0], [0.5, 0.0, 1.0]], &[1, 0, 6, 0, 1, 7])],
            None,
        ),
        (
            "isolated vertices (referenced by no triangle)",
            vec![with(&[[5.0, 5.0, 5.0], [-1.0, -1.0, -1.0]], &[])],
            None,
        ),
        ("disconnected islands", vec![with(&[[4.0, 0.0, 0.0], [5.0, 0.0, 0.0], [4.0, 1.0, 0.0]], &[6, 7, 8])], None),
        (
            "primitive without indices",
            vec![prim(
                &[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0]],
                None,
            )],
            None,
        ),
        (
            "points primitive beside a triangle primitive",
            vec![
                grid(),
                Prim {
                    positions: vec![[0.0, 0.0, 0.5], [1.0, 0.0, 0.5], [2.0, 0.0, 0.5]],
                    indices: None,
                    mode: Some(0),
                },
            ],
            Some("points primitive (mode 0) skipped"),
        ),
    ];
    let mut rows = Vec::new();
    let mut outputs = Vec::new();
    let dir = tempfile::tempdir().unwrap();
    let recipe = dir.path().join("part.yaml");
    std::fs::write(&recipe, PART_RECIPE).unwrap();
    for (i, (input, prims, warning)) in cases.into_iter().enumerate() {
        let glb = mesh_glb(&prims);
        let path = dir.path().join(format!("awkward{i}.glb"));
        std::fs::write(&path, &glb).unwrap();
        let out = dir.path().join(format!("awkward{i}.out.glb"));
        let run = run_bounded(args!["build", recipe, "-i", path, "-o", out]);
        assert!(run.killed.is_none() && run.code == Some(0), "{input}: build failed ({:?}): {}", run.code, run.stderr);
        assert!(!run.stderr.contains("panicked"), "{}", run.stderr);
        if let Some(w) = warning {
            assert!(run.stderr.contains(w), "{input}: expected the warning {w:?}: {}", run.stderr);
        }
        assert_eq!(std::fs::read(&path).unwrap(), glb, "{input}: the input changed");
        let built = morphmix::gltf::Asset::load(&out, &Default::default()).unwrap();
        assert_eq!(built.json()["meshes"][0]["extras"]["targetNames"], json!(["lift", "leftLift"]), "{input}");
        let report = assets::morphmix_ok(args!["inspect", out]);
        let moved = report.lines().find(|l| l.contains("leftLift")).unwrap_or("").trim().to_owned();
        let warnings: Vec<&str> = run.stderr.lines().filter(|l| l.starts_with("warning:")).collect();
        let note = if warnings.is_empty() { String::new() } else { format!("; {}", warnings.join("; ")) };
        rows.push((input.to_owned(), format!("builds: {moved}{note}")));
        outputs.push((input, path, out));
    }
    print_table("Awkward but legal geometry (morphmix build)", &rows);
    // The inputs are valid glTF, and so must the outputs be.
    let files: Vec<&Path> = outputs.iter().flat_map(|(_, i, o)| [i.as_path(), o.as_path()]).collect();
    if let Some(reports) = validator::validate(&files) {
        let failed: Vec<String> = reports.iter().filter(|r| r.errors > 0).map(|r| r.to_string()).collect();
        assert!(failed.is_empty(), "glTF validator errors:\n{}", failed.concat());
    }
}

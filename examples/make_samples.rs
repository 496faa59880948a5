//! Writes the committed sample heads: `samples/head_10k.glb`, `samples/head_100k.glb` and
//! the VRM 1.0 avatar `samples/head_vrm1.vrm`.
//!
//! ```text
//! cargo run --release --example make_samples [-- [--large] OUT_DIR]
//! ```
//!
//! `--large` also writes `head_400k.glb` (not committed; the benchmarks use it).
//!
//! The files are [`morphmix::procedural::head_glb`] at 10k and 100k skin triangles and
//! [`morphmix::procedural::head_vrm1_glb`] at 10k, byte for byte; a unit test in
//! `src/procedural.rs` fails when they are stale, so run this after any change to the
//! generator. OUT_DIR defaults to `samples`.

use std::path::PathBuf;
use std::process::ExitCode;

use morphmix::procedural::{head_glb, head_vrm1_glb, skin_triangle_count, HeadParams, EYE_TRIANGLES};

/// The samples: file name, requested skin triangle count, and whether it is the VRM 1.0
/// avatar.
const SAMPLES: [(&str, usize, bool); 3] =
    [("head_10k.glb", 10_000, false), ("head_100k.glb", 100_000, false), ("head_vrm1.vrm", 10_000, true)];

fn main() -> ExitCode {
    let mut args: Vec<std::ffi::OsString> = std::env::args_os().skip(1).collect();
    let large = args.iter().any(|a| a == "--large");
    args.retain(|a| a != "--large");
    if args.len() > 1 {
        eprintln!("usage: make_samples [--large] [OUT_DIR]");
        return ExitCode::from(2);
    }
    let out_dir = PathBuf::from(args.pop().unwrap_or_else(|| "samples".into()));
    let mut samples = SAMPLES.to_vec();
    if large {
        samples.push(("head_400k.glb", 400_000, false));
    }
    if let Err(e) = std::fs::create_dir_all(&out_dir) {
        eprintln!("error: cannot create {}: {e}", out_dir.display());
        return ExitCode::FAILURE;
    }
    for (name, target_triangles, vrm1) in samples {
        let params = HeadParams { target_triangles };
        let glb = if vrm1 { head_vrm1_glb(&params) } else { head_glb(&params) };
        let path = out_dir.join(name);
        if let Err(e) = std::fs::write(&path, &glb) {
            eprintln!("error: cannot write {}: {e}", path.display());
            return ExitCode::FAILURE;
        }
        let skin = skin_triangle_count(&params);
        println!(
            "{}: {} skin triangles (+{} per eye), {} bytes ({:.2} MiB)",
            path.display(),
            skin,
            EYE_TRIANGLES,
            glb.len(),
            glb.len() as f64 / f64::from(1 << 20),
        );
    }
    ExitCode::SUCCESS
}

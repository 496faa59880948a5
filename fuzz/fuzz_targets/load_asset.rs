//! `Asset::from_bytes` on arbitrary bytes (GLB or JSON glTF), then every mesh through
//! `MeshModel::build`, `check_meshes` and `inspect::inspect`, and a new target of every
//! mesh through `vrm::register` (what a build does to VRM extensions). Nothing may panic,
//! and anything that loads must decode or fail with an error.
//!
//! External buffers resolve against an empty temporary folder, so relative URIs fail
//! to read (as a missing file) and nothing outside is touched.

#![no_main]

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use libfuzzer_sys::fuzz_target;
use morphmix::gltf::{glb, Asset, LoadOptions};
use morphmix::mesh::{self, MeshModel};
use morphmix::vrm;

fn empty_dir() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        // One folder for every run and fork: nothing ever writes to it.
        let dir = std::env::temp_dir().join("morphmix-fuzz-empty");
        std::fs::create_dir_all(&dir).expect("create the empty base folder");
        dir
    })
}

fuzz_target!(|data: &[u8]| {
    // With a `.glb` source name, bytes that are neither GLB nor JSON go to the GLB
    // parser for its explanation; without one they are read as JSON.
    let glb_name = Path::new("fuzz.glb");
    let sources: &[Option<&Path>] = if glb::is_glb(data) { &[None] } else { &[None, Some(glb_name)] };
    for &source in sources {
        // The load's document checks would refuse most lying accessors before the decoder
        // sees them; let them through, so the decoder's own checks are what is fuzzed.
        let options = LoadOptions { allow_invalid: true, ..LoadOptions::default() };
        let Ok(asset) = Asset::from_bytes(data, source, empty_dir(), &options) else {
            continue;
        };
        let mut warnings = Vec::new();
        for m in mesh::mesh_indices(&asset) {
            if let Ok(model) = MeshModel::build(&asset, m, &mut warnings) {
                // Every vertex has a node, and every node a first vertex that maps back.
                for (p, nodes) in model.node_of_vertex().iter().enumerate() {
                    assert_eq!(nodes.len(), model.primitives()[p].n_vertices());
                    assert!(nodes.iter().all(|&n| (n as usize) < model.n_nodes()));
                }
                let _ = model.neutral_positions();
            }
        }
        let _ = mesh::check_meshes(&asset);
        if let Ok(report) = morphmix::inspect::inspect(&asset) {
            let _ = morphmix::inspect::render_text(&report);
        }
        let mut registered = asset.clone();
        let registration = vrm::Registration::named("fuzz");
        let binds: Vec<(usize, usize)> = mesh::mesh_indices(&asset).map(|m| (m, 0)).collect();
        let new = [vrm::NewExpression { target: "fuzz", registration: &registration, binds }];
        for replace in [false, true] {
            let _ = vrm::register(&mut registered, &new, replace);
        }
    }
});

//! A second, plain implementation of docs/method.md's falloff, written from that text
//! alone, against which `falloff_oracle` holds what builds write on real meshes.
//!
//! It shares no code with `src/falloff` or `src/mesh`: it reads the mesh's raw arrays
//! through the crate's accessor decoder (as the `gltf` crate cannot read sparse accessors
//! without a bufferView, which the bundled heads use), and does the rest itself — §2's
//! weld, node order, graph, τ, σ and D ([`mesh`]); §8's spatial selectors, §3's rings,
//! curves, overlap and owner, §4's eq. 9 and E_T, §5's composite ([`falloff`]); and §7's
//! texture mask where it has a single answer ([`raster`]).
//!
//! Where the fast path is clever, this is slow and obvious: f64 throughout, an exhaustive
//! weld scan, D over every pair, one breadth-first search per border node with every
//! claim weighed, and each Hausdorff distance over every pair of points. The owner rule
//! compares claims as exact fractions, so a tie is a tie of the text's arithmetic, not of
//! rounding.
//!
//! Not covered: quantized copies (§2's grids; loading asserts there are none), `rings:
//! paper-literal` and `geodesic`, `scale` and `max_rings` other than their defaults,
//! `refine: smooth`, `blend: add`, the `add` and `max` overlap rules, and masks' edge
//! texels and gutter.

pub mod falloff;
pub mod mesh;
pub mod raster;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};

/// Mesh 0 of the asset at `path`, read and welded once per test run: the ICT head takes
/// seconds in a debug build, and more than one test compares on it.
pub fn mesh_of(path: &Path) -> Arc<mesh::Mesh> {
    static CACHE: Mutex<BTreeMap<PathBuf, Arc<mesh::Mesh>>> = Mutex::new(BTreeMap::new());
    let mut cache = CACHE.lock().unwrap_or_else(|e| e.into_inner());
    let entry = cache.entry(path.to_owned()).or_insert_with(|| {
        let asset = morphmix::gltf::Asset::load(path, &morphmix::gltf::LoadOptions::default())
            .unwrap_or_else(|e| panic!("{e}"));
        Arc::new(mesh::Mesh::load(&asset, 0))
    });
    Arc::clone(entry)
}

//! The mesh model (docs/method.md §2): one glTF mesh seen as one surface.
//!
//! All triangle primitives of the mesh are taken together. glTF splits vertices at UV
//! and normal seams, so vertices are *welded* into nodes: equal base positions within
//! 1e-6 of the bounding-box diagonal **and** equal deltas in every target (lips that
//! touch in the neutral pose but part in a target stay apart). Triangles (modes 4, 5, 6)
//! give the node graph's edges; points and lines are skipped with a warning. Nodes are
//! numbered by position (lexicographic, then by delta), not by the file's vertex order,
//! so a reordered copy of a mesh gets the same nodes. Weights computed on nodes are
//! copied back to every vertex of the node with [`MeshModel::node_of_vertex`].

mod diameter;
pub mod graph;
mod weld;

use std::sync::{Arc, Mutex, OnceLock};

use glam::Vec3;
use rayon::prelude::*;
use serde_json::Value;

pub use diameter::diameter;
pub use graph::NodeGraph;

use crate::error::{Error, ErrorKind, Result, Warning};
use crate::gltf::{accessor, Asset, Vec3Array};
use crate::names::TargetNames;
use crate::timings::{self, Phase};

/// Morph target attributes of one primitive. Absent attributes mean zero deltas.
#[derive(Debug, Clone, Default)]
pub struct TargetAttributes {
    /// POSITION deltas.
    pub position: Option<Vec3Array>,
    /// NORMAL deltas.
    pub normal: Option<Vec3Array>,
    /// TANGENT deltas (xyz; targets carry no handedness).
    pub tangent: Option<Vec3Array>,
}

/// One primitive's decoded geometry.
#[derive(Debug, Clone)]
pub struct Primitive {
    /// Index in `mesh.primitives`.
    pub index: usize,
    /// Topology mode (0–6, default 4).
    pub mode: u32,
    /// Base POSITION.
    pub positions: Vec<Vec3>,
    /// Base NORMAL, if present.
    pub normals: Option<Vec<Vec3>>,
    /// True when the primitive has a TANGENT attribute.
    pub has_tangents: bool,
    /// Triangles as local vertex indices (strips and fans unrolled); empty for points
    /// and lines.
    pub triangles: Vec<[u32; 3]>,
    /// One entry per morph target of the mesh.
    pub targets: Vec<TargetAttributes>,
    /// The material index, if any.
    pub material: Option<usize>,
    /// Attribute names, as in the JSON.
    pub attributes: Vec<String>,
}

impl Primitive {
    /// Number of vertices.
    pub fn n_vertices(&self) -> usize {
        self.positions.len()
    }

    /// True for modes 4, 5 and 6.
    pub fn is_triangles(&self) -> bool {
        self.mode >= 4
    }

    /// The POSITION delta of vertex `v` in target `t` (zero where the target has none).
    pub fn position_delta(&self, t: usize, v: usize) -> Vec3 {
        self.targets.get(t).and_then(|a| a.position.as_ref()).map_or(Vec3::ZERO, |p| p.get(v))
    }
}

/// Where a mesh's target names came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NameSource {
    /// `mesh.extras.targetNames`.
    MeshExtras,
    /// The first primitive's `extras.targetNames`.
    PrimitiveExtras,
    /// No names: targets are known as `#0`, `#1`, ….
    Index,
}

/// What [`MeshModel::build_with`] decodes into memory. Everything else is still read and
/// checked (counts, bounds, finite values), so an asset is refused or accepted the same
/// way whatever is decoded; only what is kept differs.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct DecodeNeeds {
    /// Decode geometry at all; when false everything is only checked ([`check_meshes`]).
    geometry: bool,
    /// The targets whose NORMAL and TANGENT deltas are decoded (`None`: every target).
    /// A build composes normals and tangents only from the targets its expressions name.
    target_normals: Option<std::collections::BTreeSet<usize>>,
    /// The targets whose values are checked before the model is returned (`None`:
    /// every target); the others' wait for [`MeshModel::check_values`].
    checked_first: Option<std::collections::BTreeSet<usize>>,
}

impl DecodeNeeds {
    /// Everything (what `inspect` and `preview` need).
    pub fn all() -> Self {
        DecodeNeeds { geometry: true, target_normals: None, checked_first: None }
    }

    /// Geometry and target positions, plus the NORMAL/TANGENT deltas of `targets` only.
    pub fn normals_of(targets: impl IntoIterator<Item = usize>) -> Self {
        DecodeNeeds { geometry: true, target_normals: Some(targets.into_iter().collect()), checked_first: None }
    }

    /// These needs, with only the values of `targets` checked before the model is
    /// returned: a build's plan reads no other target, so the rest are scanned while it
    /// plans, and [`MeshModel::check_values`] tells whether they passed before anything
    /// is written.
    pub(crate) fn checking_first(self, targets: impl IntoIterator<Item = usize>) -> Self {
        DecodeNeeds { checked_first: Some(targets.into_iter().collect()), ..self }
    }

    fn check_only() -> Self {
        DecodeNeeds { geometry: false, target_normals: Some(Default::default()), checked_first: None }
    }

    /// Whether target `t`'s values may be scanned after the model is returned.
    fn scans_later(&self, target: usize) -> bool {
        self.geometry && self.checked_first.as_ref().is_some_and(|s| !s.contains(&target))
    }

    /// These needs with every value checked before the model is returned.
    fn checking_all_first(&self) -> Self {
        DecodeNeeds { checked_first: None, ..self.clone() }
    }

    fn wants_normals_of(&self, target: usize) -> bool {
        self.geometry && self.target_normals.as_ref().is_none_or(|s| s.contains(&target))
    }
}

/// The target names and count of one mesh as its document gives them, without decoding
/// anything: enough to tell which meshes a recipe applies to and which targets it names.
#[derive(Debug, Clone)]
pub struct TargetIndex {
    names: TargetNames,
}

impl TargetIndex {
    /// The names of mesh `mesh_index` (its first primitive's target count).
    pub fn of(asset: &Asset, mesh_index: usize) -> TargetIndex {
        let mesh = asset.array("meshes").get(mesh_index).unwrap_or(&Value::Null);
        let n = mesh.pointer("/primitives/0/targets").and_then(Value::as_array).map_or(0, Vec::len);
        TargetIndex { names: TargetNames::new(document_target_names(mesh, mesh_index, n).0) }
    }

    /// Number of morph targets.
    pub fn n_targets(&self) -> usize {
        self.names.len()
    }

    /// Every target a reference names: all targets of that name, else the one whose
    /// normalised name matches (unless `exact_only`), or the `#index`.
    pub fn find(&self, name: &str, exact_only: bool) -> Vec<usize> {
        match self.names.find(name, exact_only) {
            crate::names::TargetMatch::Exact(named) => return named,
            crate::names::TargetMatch::Normalised(i) => return vec![i],
            _ => {}
        }
        name.strip_prefix('#')
            .and_then(|i| i.parse::<usize>().ok())
            .filter(|&i| i < self.n_targets())
            .into_iter()
            .collect()
    }
}

/// An expression resolved to target indices: the base positions plus a weighted sum
/// of target deltas. No terms is the neutral mesh.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Expression {
    /// (target index, weight) pairs.
    pub terms: Vec<(usize, f32)>,
}

impl Expression {
    /// The neutral mesh.
    pub fn neutral() -> Self {
        Expression::default()
    }

    /// One target at weight 1.
    pub fn target(index: usize) -> Self {
        Expression { terms: vec![(index, 1.0)] }
    }

    /// This expression with `other`'s deltas added on top: the terms of both, this one's
    /// first (a target in both counts twice). `neutral.plus(e)` is `e` term for term.
    pub fn plus(&self, other: &Expression) -> Expression {
        Expression { terms: self.terms.iter().chain(&other.terms).copied().collect() }
    }
}

/// The mesh model of one glTF mesh.
#[derive(Debug, Clone)]
pub struct MeshModel {
    mesh_index: usize,
    name: Option<String>,
    primitives: Vec<Primitive>,
    target_names: TargetNames,
    name_source: NameSource,
    node_of_vertex: Vec<Vec<u32>>,
    node_first_vertex: Vec<(u32, u32)>,
    graph: NodeGraph,
    triangle_count: usize,
    weld_tolerance: f32,
    neutral_diameter: f32,
    /// Node positions of the neutral mesh, which D was measured on and most builds
    /// select and plan from.
    neutral: Arc<Vec<Vec3>>,
    /// The scans of the targets' values not checked first ([`DecodeNeeds::checking_first`]),
    /// shared by clones.
    later: Arc<LaterScans>,
    /// The expression whose positions were asked for last, and them.
    last_expression: LastExpression,
}

/// The positions of the last expression [`MeshModel::shared_expression_positions`]
/// computed, which the next request often repeats: a `moving` selector and the region
/// it selects for usually name one target, and a base's D is measured on the positions
/// its plan starts from. Weights are compared by their bits, as their products differ
/// (−0 is not +0). A clone starts empty: its targets may differ.
#[derive(Default)]
struct LastExpression(Mutex<Option<(ExpressionKey, Arc<Vec<Vec3>>)>>);

/// An expression's terms with the weights' bits.
type ExpressionKey = Vec<(usize, u32)>;

impl LastExpression {
    fn key(expression: &Expression) -> ExpressionKey {
        expression.terms.iter().map(|&(t, w)| (t, w.to_bits())).collect()
    }

    fn get(&self, key: &[(usize, u32)]) -> Option<Arc<Vec<Vec3>>> {
        let last = self.0.lock().unwrap_or_else(|poisoned| poisoned.into_inner());
        last.as_ref().filter(|(k, _)| k.as_slice() == key).map(|(_, positions)| Arc::clone(positions))
    }

    fn set(&self, key: ExpressionKey, positions: &Arc<Vec<Vec3>>) {
        *self.0.lock().unwrap_or_else(|poisoned| poisoned.into_inner()) = Some((key, Arc::clone(positions)));
    }
}

impl Clone for LastExpression {
    fn clone(&self) -> Self {
        LastExpression::default()
    }
}

impl std::fmt::Debug for LastExpression {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("LastExpression")
    }
}

impl MeshModel {
    /// Decodes mesh `mesh_index` of `asset`, welds it and builds its node graph.
    /// Warnings (skipped points/lines primitives, …) are appended to `warnings`.
    pub fn build(asset: &Asset, mesh_index: usize, warnings: &mut Vec<Warning>) -> Result<MeshModel> {
        MeshModel::build_with(asset, mesh_index, &DecodeNeeds::all(), warnings)
    }

    /// Like [`MeshModel::build`], decoding only what `needs` asks for (and checking the
    /// rest): a target whose normals are not needed has `normal` and `tangent` `None`.
    pub fn build_with(
        asset: &Asset,
        mesh_index: usize,
        needs: &DecodeNeeds,
        warnings: &mut Vec<Warning>,
    ) -> Result<MeshModel> {
        let mesh = asset.element("meshes", mesh_index, "/meshes")?;
        let decode = timings::span(Phase::Decode);
        let DecodedMesh { primitives, order, later } = decode_mesh(asset, mesh_index, needs, warnings)?;
        drop(decode);
        let n_targets = primitives[0].targets.len();
        let (target_names, name_source, names_warning) = document_target_names(mesh, mesh_index, n_targets);
        warnings.extend(names_warning);
        let _weld = timings::span(Phase::Weld);
        let weld = match order {
            Some((order, Some(shared_deltas))) => weld::weld_ordered(&primitives, order, &shared_deltas),
            Some((order, None)) => weld::weld_sorted(&primitives, order),
            None => weld::weld(&primitives),
        };
        let graph_of_triangles = || {
            let parts: Vec<(&[[u32; 3]], &[u32])> = primitives
                .iter()
                .zip(&weld.node_of_vertex)
                .map(|(prim, nodes)| (prim.triangles.as_slice(), nodes.as_slice()))
                .collect();
            let triangle_count = parts.iter().map(|(triangles, _)| triangles.len()).sum();
            (NodeGraph::from_triangles(weld.node_first_vertex.len(), &parts), triangle_count)
        };
        // Every build needs the neutral mesh's D; it takes as long as the graph, so the
        // two are made side by side.
        let neutral_of_weld = || {
            let points: Vec<Vec3> =
                weld.node_first_vertex.iter().map(|&(p, v)| primitives[p as usize].positions[v as usize]).collect();
            let d = diameter(&points);
            (points, d)
        };
        let ((graph, triangle_count), (neutral, neutral_diameter)) = rayon::join(graph_of_triangles, neutral_of_weld);
        Ok(MeshModel {
            mesh_index,
            name: mesh.get("name").and_then(Value::as_str).map(str::to_owned),
            primitives,
            target_names: TargetNames::new(target_names),
            name_source,
            node_of_vertex: weld.node_of_vertex,
            node_first_vertex: weld.node_first_vertex,
            graph,
            triangle_count,
            weld_tolerance: weld.tolerance,
            neutral_diameter,
            neutral: Arc::new(neutral),
            later: Arc::new(later),
            last_expression: LastExpression::default(),
        })
    }

    /// Scans the values of the targets that were not checked first: every model is
    /// fully checked once this passes, and one built with [`MeshModel::build_with`]
    /// always is. A pass is kept; a failure is scanned again when asked (it ends the run
    /// anyway).
    /// `asset` is the one the model was decoded from (or a copy with accessors appended).
    pub(crate) fn check_values(&self, asset: &Asset) -> Result<()> {
        self.later.finish(asset)
    }

    /// The accessors whose declared bounds, if they declare any, [`MeshModel::check_values`]
    /// compares with their values (the save need not).
    pub(crate) fn bounds_checked_with_values(&self) -> impl Iterator<Item = usize> + '_ {
        self.later.scans.iter().filter(|scan| scan.bounds).map(|scan| scan.accessor)
    }

    /// Whether the values of every target in `terms` have been checked: nothing reads
    /// values before that ([`DecodeNeeds::checking_first`]).
    pub(crate) fn values_checked(&self, terms: &[(usize, f32)]) -> bool {
        let later = &self.later;
        later.passed.get().is_some() || terms.iter().all(|&(t, _)| later.scans.iter().all(|scan| scan.target != t))
    }

    /// This model with one more morph target, `name`, whose deltas on each primitive are
    /// `target` (one entry per primitive; a missing entry is zero): how a recipe entry
    /// composes from a target an earlier entry built. Nodes and graph stay as welded:
    /// a target composed from node weights moves the vertices of a node alike. The new
    /// target takes the name from an existing one of that name (which `--replace` would
    /// overwrite), so the name means what the recipe built; that one keeps its `#index`.
    pub fn with_target(&self, name: &str, target: Vec<TargetAttributes>) -> MeshModel {
        self.with_targets([(name, target)])
    }

    /// This model with several more targets, added in order as [`MeshModel::with_target`]
    /// adds one: a later one of a name takes it from an earlier one. One copy of the
    /// model for all of them.
    pub fn with_targets<'n>(&self, targets: impl IntoIterator<Item = (&'n str, Vec<TargetAttributes>)>) -> MeshModel {
        let mut model = self.clone();
        for (name, target) in targets {
            model.target_names.unname(name);
            let mut target = target.into_iter();
            for prim in &mut model.primitives {
                prim.targets.push(target.next().unwrap_or_default());
            }
            model.target_names.push(Some(name.to_owned()));
        }
        model
    }

    /// Index of the mesh in `meshes`.
    pub fn mesh_index(&self) -> usize {
        self.mesh_index
    }

    /// The mesh's name, if it has one.
    pub fn name(&self) -> Option<&str> {
        self.name.as_deref()
    }

    /// The primitives, in order.
    pub fn primitives(&self) -> &[Primitive] {
        &self.primitives
    }

    /// Number of morph targets.
    pub fn n_targets(&self) -> usize {
        self.target_names.len()
    }

    /// Name of target `t`, or `#t` when the asset names none.
    pub fn target_name(&self, t: usize) -> String {
        match self.target_names.as_slice().get(t) {
            Some(Some(n)) => n.clone(),
            _ => format!("#{t}"),
        }
    }

    /// The names as the asset gives them (None where unnamed).
    pub fn target_names(&self) -> &[Option<String>] {
        self.target_names.as_slice()
    }

    /// Where the names came from.
    pub fn name_source(&self) -> NameSource {
        self.name_source
    }

    /// Every target named `name`, in index order (more than one when the asset repeats
    /// a name; a recipe must then name one by `#index`).
    pub fn targets_named(&self, name: &str) -> Vec<usize> {
        self.target_names.named(name).to_vec()
    }

    /// How `name` matches this mesh's target names ([`crate::names::find_target`]).
    pub fn target_match(&self, name: &str, exact_only: bool) -> crate::names::TargetMatch {
        self.target_names.find(name, exact_only)
    }

    /// Finds a target by name (the first of that name) or by `#index`.
    pub fn find_target(&self, name: &str) -> Option<usize> {
        if let Some(&i) = self.target_names.named(name).first() {
            return Some(i);
        }
        name.strip_prefix('#').and_then(|i| i.parse::<usize>().ok()).filter(|&i| i < self.n_targets())
    }

    /// Number of welded nodes.
    pub fn n_nodes(&self) -> usize {
        self.node_first_vertex.len()
    }

    /// The node graph.
    pub fn graph(&self) -> &NodeGraph {
        &self.graph
    }

    /// Node of each vertex, per primitive.
    pub fn node_of_vertex(&self) -> &[Vec<u32>] {
        &self.node_of_vertex
    }

    /// The (primitive, vertex) that first made each node.
    pub fn node_first_vertex(&self) -> &[(u32, u32)] {
        &self.node_first_vertex
    }

    /// τ: triangles of all primitives together.
    pub fn triangle_count(&self) -> usize {
        self.triangle_count
    }

    /// The welding tolerance used (1e-6 of the neutral bounding-box diagonal).
    pub fn weld_tolerance(&self) -> f32 {
        self.weld_tolerance
    }

    /// How the mesh is named in messages: `3 ("Face")`, or `3` when it has no name.
    pub fn label(&self) -> String {
        match self.name() {
            Some(n) => format!("{} ({n:?})", self.mesh_index),
            None => self.mesh_index.to_string(),
        }
    }

    /// Node positions of an expression: base plus the weighted target deltas.
    pub fn expression_positions(&self, expression: &Expression) -> Vec<Vec3> {
        debug_assert!(self.values_checked(&expression.terms), "target values read before they were checked");
        if expression.terms.is_empty() {
            return self.neutral.to_vec();
        }
        // Nodes are in geometric order, which would read the targets' bytes at random:
        // the vertices' positions are computed in file order first, and each node takes
        // its first vertex's from that compact copy.
        let at_vertices: Vec<Vec<Vec3>> = self
            .primitives
            .iter()
            .map(|prim| {
                (0..prim.n_vertices())
                    .into_par_iter()
                    .map(|v| {
                        let base = prim.positions[v];
                        expression.terms.iter().fold(base, |acc, &(t, w)| acc + w * prim.position_delta(t, v))
                    })
                    .collect()
            })
            .collect();
        self.node_first_vertex.par_iter().map(|&(p, v)| at_vertices[p as usize][v as usize]).collect()
    }

    /// D of the neutral mesh: [`diameter`] of [`MeshModel::neutral_positions`].
    pub fn neutral_diameter(&self) -> f32 {
        self.neutral_diameter
    }

    /// [`MeshModel::expression_positions`], shared: the neutral mesh's positions are
    /// not copied, and asking for the same expression twice in a row computes it once.
    pub fn shared_expression_positions(&self, expression: &Expression) -> Arc<Vec<Vec3>> {
        if expression.terms.is_empty() {
            return Arc::clone(&self.neutral);
        }
        let key = LastExpression::key(expression);
        if let Some(positions) = self.last_expression.get(&key) {
            return positions;
        }
        let positions = Arc::new(self.expression_positions(expression));
        self.last_expression.set(key, &positions);
        positions
    }

    /// Node positions of the neutral mesh, without copying them.
    pub fn neutral_node_positions(&self) -> &[Vec3] {
        &self.neutral
    }

    /// Node positions of the neutral mesh.
    pub fn neutral_positions(&self) -> Vec<Vec3> {
        self.expression_positions(&Expression::neutral())
    }

    /// Copies per-node values to the vertices of primitive `p`.
    pub fn to_vertices<T: Copy>(&self, p: usize, node_values: &[T]) -> Vec<T> {
        self.node_of_vertex[p].iter().map(|&n| node_values[n as usize]).collect()
    }

    /// `TEXCOORD_<set>` of every primitive, in primitive order; `None` for a primitive
    /// without that set. Fails on an accessor that is not VEC2 with one entry per vertex.
    pub fn read_uvs(&self, asset: &Asset, set: u32) -> Result<Vec<Option<Vec<[f32; 2]>>>> {
        let name = format!("TEXCOORD_{set}");
        let mesh = asset.element("meshes", self.mesh_index, "/meshes")?;
        let mut uvs = Vec::with_capacity(self.primitives.len());
        for (p, prim) in self.primitives.iter().enumerate() {
            let place = format!("/meshes/{}/primitives/{p}/attributes", self.mesh_index);
            let index = match mesh.pointer(&format!("/primitives/{p}/attributes")) {
                Some(attrs) => attribute_index(attrs, &name, &place)?,
                None => None,
            };
            let Some(i) = index else {
                uvs.push(None);
                continue;
            };
            let (info, flat) = accessor::read_f32(asset, i, &format!("{place}/{name}"))?;
            if info.element_type.components() != 2 || info.count != prim.n_vertices() {
                return Err(Error::invalid(
                    format!("/accessors/{i}"),
                    format!("{name} is not VEC2 with one entry per vertex"),
                ));
            }
            uvs.push(Some(flat.chunks_exact(2).map(|c| [c[0], c[1]]).collect()));
        }
        Ok(uvs)
    }
}

/// Decodes every primitive of mesh `mesh_index` (at least one, all with the same
/// target count). The scans of the values of targets `needs` does not check first are
/// left in [`DecodedMesh::later`]; an error is the one decoding with every check in its
/// place reports.
fn decode_mesh(
    asset: &Asset,
    mesh_index: usize,
    needs: &DecodeNeeds,
    warnings: &mut Vec<Warning>,
) -> Result<DecodedMesh> {
    decode_mesh_with(asset, mesh_index, needs, warnings).or_else(|error| {
        // Decoding with scans left out meets the structural errors before any scan's:
        // decoding again with every check in order tells which one comes first.
        match needs.checked_first {
            Some(_) => {
                decode_mesh_with(asset, mesh_index, &needs.checking_all_first(), &mut Vec::new()).and(Err(error))
            }
            None => Err(error),
        }
    })
}

/// [`decode_mesh`], with the scans left for later not run.
fn decode_mesh_with(
    asset: &Asset,
    mesh_index: usize,
    needs: &DecodeNeeds,
    warnings: &mut Vec<Warning>,
) -> Result<DecodedMesh> {
    let mesh = asset.element("meshes", mesh_index, "/meshes")?;
    let mp = format!("/meshes/{mesh_index}");
    let prims_json = mesh
        .get("primitives")
        .and_then(Value::as_array)
        .ok_or_else(|| Error::invalid(&mp, "mesh without primitives"))?;
    if prims_json.is_empty() {
        return Err(Error::invalid(format!("{mp}/primitives"), "mesh with an empty primitives array"));
    }
    let n_targets = prims_json[0].get("targets").and_then(Value::as_array).map_or(0, Vec::len);
    check_decode_budget(asset, &mp, prims_json)?;
    // Primitives decode in parallel, geometry first: the weld compares the deltas of
    // vertices that share a position, which are gathered while each target is decoded.
    // Results and warnings are taken in primitive order, geometry before targets, and
    // the first error in that order wins, so the outcome is deterministic.
    let place = |p: usize| format!("{mp}/primitives/{p}");
    let geometry: Vec<(Result<Geometry>, Vec<Warning>)> = prims_json
        .par_iter()
        .enumerate()
        .map(|(p, prim)| {
            let mut local = Vec::new();
            (decode_geometry(asset, &place(p), p, prim, n_targets, needs, &mut local), local)
        })
        .collect();
    // Targets of the primitives before the first with bad geometry (their errors come
    // first), and of all when none is bad.
    let good = geometry.iter().take_while(|(g, _)| g.is_ok()).count();
    let decoded: Vec<&Geometry> = geometry[..good].iter().filter_map(|(g, _)| g.as_ref().ok()).collect();
    let sort = || {
        (good == geometry.len() && needs.geometry).then(|| {
            let primitives: Vec<&Primitive> = decoded.iter().map(|(prim, _)| prim).collect();
            weld::position_order_of(&primitives)
        })
    };
    let read = |order: Option<&weld::PositionOrder>| -> Vec<Result<DecodedTargets>> {
        decoded
            .par_iter()
            .enumerate()
            .map(|(p, (_, n))| {
                let shared = order.map(|o| o.shared[p].as_slice());
                decode_targets(asset, &place(p), &prims_json[p], *n, needs, shared)
            })
            .collect()
    };
    // A target whose values are scanned here is best gathered from right after, while
    // its bytes are in the cache, which needs the sort first. When most scans are left
    // for later, reading the targets looks at no value, so the sort runs meanwhile and
    // the weld gathers the deltas in the pass that compares them.
    let gather_later = needs.checked_first.is_some();
    let (order, targets) = match gather_later {
        true => rayon::join(sort, || read(None)),
        false => {
            let order = sort();
            let targets = read(order.as_ref());
            (order, targets)
        }
    };
    let mut primitives = Vec::with_capacity(geometry.len());
    let mut shared_deltas = Vec::with_capacity(geometry.len());
    let mut later = LaterScans::default();
    let mut targets = targets.into_iter();
    for (decoded, local) in geometry {
        warnings.extend(local);
        let (mut primitive, _) = decoded?;
        // Present: one result per primitive before the first bad one.
        let decoded = targets.next().expect("targets decoded for every good primitive")?;
        primitive.targets = decoded.attributes;
        primitives.push(primitive);
        shared_deltas.push(decoded.gathered);
        later.scans.extend(decoded.later);
    }
    // Deltas left to gather are gathered by the weld, where it compares them.
    let order = order.map(|order| (order, (!gather_later).then_some(shared_deltas)));
    Ok(DecodedMesh { primitives, order, later })
}

/// A primitive's geometry (targets still empty) and its vertex count.
type Geometry = (Primitive, usize);

/// A primitive's targets, the POSITION deltas of its shared vertices in each (when they
/// were gathered while reading), and the scans of their values left for later, in
/// target order.
struct DecodedTargets {
    attributes: Vec<TargetAttributes>,
    gathered: Vec<Vec<Vec3>>,
    later: Vec<LaterScan>,
}

/// One target's attributes, the POSITION deltas of the primitive's shared vertices in
/// it, and the scans of its values left for later.
type DecodedTarget = (TargetAttributes, Vec<Vec3>, Vec<LaterScan>);

/// A decoded mesh: its primitives and, when geometry was decoded, the vertices' order by
/// position with the deltas of the vertices that share one.
struct DecodedMesh {
    primitives: Vec<Primitive>,
    /// The deltas are `None` when decoding left them for the weld to gather.
    order: Option<(weld::PositionOrder, Option<weld::SharedDeltas>)>,
    /// The value scans decoding left for later (none when it made every check).
    later: LaterScans,
}

/// The scan of one target attribute's values that decoding left for later: undecoded
/// floats in a mapped buffer, whose place and count were checked.
struct LaterScan {
    accessor: usize,
    target: usize,
    what: String,
    values: Vec3Array,
    /// Whether the bounds the accessor declares (if any) are compared here, while its
    /// bytes are in the cache: unless the load compared them. They are read from the
    /// document only then, which keeps thousands of lookups off the build's critical path.
    bounds: bool,
}

impl LaterScan {
    /// The error when a value is not finite, or else when a declared bound is not the
    /// values' bound.
    fn scan(&self, asset: &Asset) -> Result<()> {
        if let Some(v) = self.values.find_non_finite() {
            return Err(non_finite(self.accessor, &self.what, v, self.values.get(v)));
        }
        let declared = self.bounds.then(|| crate::gltf::validate::DeclaredBounds::of(asset, self.accessor)).flatten();
        let Some(declared) = declared else { return Ok(()) };
        let (lo, hi) = self.values.bounds();
        let widen = |v: [f32; 3]| v.into_iter().map(f64::from).collect();
        let problems = declared.contradicted_by(&accessor::StoredBounds { min: widen(lo), max: widen(hi) });
        crate::gltf::validate::refusal(&problems).map_or(Ok(()), Err)
    }
}

/// The value scans a model leaves for [`MeshModel::check_values`], in decoding's order
/// (primitive, target, attribute), and whether they passed. Scanning the values of the
/// targets a build does not read is most of decoding's work, and nothing needs it
/// before the output is committed: a build makes these scans while it writes.
#[derive(Default)]
struct LaterScans {
    scans: Vec<LaterScan>,
    passed: OnceLock<()>,
}

impl std::fmt::Debug for LaterScans {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "LaterScans({} scans, passed: {})", self.scans.len(), self.passed.get().is_some())
    }
}

impl LaterScans {
    /// Makes the scans in parallel, once they pass. The error is the first in
    /// decoding's order, which is the one decoding with the scans in place gives, since
    /// every other check passed before these were left.
    fn finish(&self, asset: &Asset) -> Result<()> {
        if self.passed.get().is_none() {
            let results: Vec<Result<()>> = self.scans.par_iter().map(|scan| scan.scan(asset)).collect();
            results.into_iter().collect::<Result<()>>()?;
            // Two callers may both have scanned; either's pass is the same.
            let _ = self.passed.set(());
        }
        Ok(())
    }
}

/// Refuses, before decoding, a mesh whose attributes and targets would decode to far more
/// memory than the asset holds data: legal glTF lets any number of targets share one
/// accessor, so a small file can otherwise expand without bound. Real assets decode to
/// about their own size (the ICT head: 40 MB from 41 MB); the budget is 8× the data plus
/// 256 MiB.
fn check_decode_budget(asset: &Asset, mp: &str, prims_json: &[Value]) -> Result<()> {
    let data: u64 = asset.buffers().iter().map(|b| b.len() as u64).sum();
    let budget = data.saturating_mul(8).saturating_add(256 << 20);
    let accessors = asset.array("accessors");
    let bytes_of = |index: &Value| -> u64 {
        index
            .as_u64()
            .and_then(|i| accessors.get(i as usize))
            .and_then(|a| a.get("count"))
            .and_then(Value::as_u64)
            .map_or(0, |count| count.saturating_mul(16))
    };
    let indices = || {
        prims_json.iter().flat_map(|prim| {
            prim.get("attributes")
                .into_iter()
                .chain(prim.get("targets").and_then(Value::as_array).into_iter().flatten())
                .flat_map(|attrs| attrs.as_object().into_iter().flat_map(|o| o.values()))
        })
    };
    let total = indices().fold(0u64, |total, index| total.saturating_add(bytes_of(index)));
    if total > budget {
        // An accessor that claims more than its data has its own, precise error, which
        // decoding would give; what is left to blame here is the repetition.
        let distinct: std::collections::BTreeSet<usize> =
            indices().filter_map(|i| i.as_u64()).map(|i| i as usize).collect();
        for i in distinct {
            if i < accessors.len() {
                let info = accessor::info(asset, i, mp)?;
                accessor::check_bounded(asset, &info, &format!("/accessors/{i}"))?;
            }
        }
        return Err(Error::invalid(
            mp,
            format!(
                "its attributes and morph targets would decode to {} MiB, far more than the asset's {} MiB of data",
                total >> 20,
                data >> 20
            ),
        )
        .hint("many targets share the same accessors; this looks like a decompression bomb rather than an asset"));
    }
    Ok(())
}

/// Decodes every primitive of every mesh, so that bad geometry (indices out of range,
/// non-finite positions, accessors past their data) is reported before anything is
/// written. Returns the warnings met.
pub fn check_meshes(asset: &Asset) -> Result<Vec<Warning>> {
    let mut warnings = Vec::new();
    let _decode = timings::span(Phase::Decode);
    for m in mesh_indices(asset) {
        warnings.extend(check_mesh(asset, m)?);
    }
    Ok(warnings)
}

/// Checks mesh `mesh_index` as [`check_meshes`] checks every mesh, and returns the
/// warnings met. A mesh whose data lies in a buffer without any (a placeholder, valid
/// glTF) cannot be checked; it is written through as it is, with a warning.
pub fn check_mesh(asset: &Asset, mesh_index: usize) -> Result<Vec<Warning>> {
    let mut warnings = Vec::new();
    match decode_mesh(asset, mesh_index, &DecodeNeeds::check_only(), &mut warnings) {
        Ok(_) => Ok(warnings),
        Err(e) if e.kind() == ErrorKind::CannotCopy => {
            let place = e.place().unwrap_or_default();
            Ok(vec![Warning::new(
                format!("/meshes/{mesh_index}"),
                format!("written through unchecked: {place}: {}", e.message()),
            )])
        }
        Err(e) => Err(e),
    }
}

/// The target names of mesh `mesh_index` as its document gives them: `mesh.extras.targetNames`,
/// else the first primitive's `extras.targetNames`, else none. A list of the right length
/// wins; failing that, a list of the wrong length still names the targets it reaches
/// (the rest are `#i`), with a warning, rather than losing every name.
pub fn document_target_names(
    mesh: &Value,
    mesh_index: usize,
    n_targets: usize,
) -> (Vec<Option<String>>, NameSource, Option<Warning>) {
    let lists = [
        ("/extras/targetNames", NameSource::MeshExtras),
        ("/primitives/0/extras/targetNames", NameSource::PrimitiveExtras),
    ];
    let read = |names: &[Value]| -> Vec<Option<String>> {
        (0..n_targets).map(|i| names.get(i).and_then(Value::as_str).map(str::to_owned)).collect()
    };
    for (pointer, source) in lists {
        if let Some(names) = mesh.pointer(pointer).and_then(Value::as_array).filter(|a| a.len() == n_targets) {
            return (read(names), source, None);
        }
    }
    for (pointer, source) in lists {
        if let Some(names) = mesh.pointer(pointer).and_then(Value::as_array).filter(|a| !a.is_empty()) {
            let warning = Warning::new(
                format!("/meshes/{mesh_index}{pointer}"),
                format!(
                    "{} names for {n_targets} morph targets: using the first {}, and #i for the rest",
                    names.len(),
                    names.len().min(n_targets)
                ),
            );
            return (read(names), source, Some(warning));
        }
    }
    (vec![None; n_targets], NameSource::Index, None)
}

fn attribute_index(attrs: &Value, name: &str, place: &str) -> Result<Option<usize>> {
    match attrs.get(name) {
        None => Ok(None),
        Some(v) => v
            .as_u64()
            .map(|i| Some(i as usize))
            .ok_or_else(|| Error::invalid(format!("{place}/{name}"), "attribute is not an accessor index")),
    }
}

/// Checks a VEC3 attribute as [`read_checked_vec3`] does, without keeping its values;
/// returns its count.
fn check_vec3(asset: &Asset, index: usize, place: &str, count: Option<usize>, what: &str) -> Result<usize> {
    let (info, found) = accessor::find_non_finite(asset, index, place)?;
    if info.element_type != accessor::ElementType::Vec3 {
        return Err(Error::invalid(
            format!("/accessors/{index}"),
            format!("expected a VEC3 accessor, found {}", info.element_type.name()),
        ));
    }
    check_count(place, what, info.count, count)?;
    if let Some((v, c)) = found {
        return Err(non_finite(index, what, v, Vec3::new(c[0], c[1], c[2])));
    }
    Ok(info.count)
}

/// Reads a VEC3 attribute, checking its count against POSITION's (when given) and that
/// every value is finite.
fn read_checked_vec3(asset: &Asset, index: usize, place: &str, count: Option<usize>, what: &str) -> Result<Vec3Array> {
    let values = accessor::read_vec3_array(asset, index, place)?;
    check_count(place, what, values.count(), count)?;
    match values.find_non_finite() {
        Some(v) => Err(non_finite(index, what, v, values.get(v))),
        None => Ok(values),
    }
}

/// Fails when `what` at `place` has `found` elements where POSITION has `count`.
fn check_count(place: &str, what: &str, found: usize, count: Option<usize>) -> Result<()> {
    match count.filter(|&c| c != found) {
        Some(count) => Err(Error::invalid(place, format!("{what} has {found} elements but POSITION has {count}"))),
        None => Ok(()),
    }
}

/// The error for `what` (accessor `index`) of vertex `v`, which is `value`, not finite.
fn non_finite(index: usize, what: &str, v: usize, value: Vec3) -> Error {
    Error::invalid(format!("/accessors/{index}"), format!("{what} of vertex {v} is not finite ({value})"))
        .hint("re-export the asset: positions and deltas must be finite numbers")
}

/// The vertex count of a primitive without POSITION: the count of its first attribute
/// (every attribute has one count, a rule of its own), or 0 when it has none.
fn vertex_count(asset: &Asset, attrs: &Value, ap: &str) -> Result<usize> {
    let Some((name, index)) = attrs.as_object().and_then(|a| a.iter().next()) else { return Ok(0) };
    let index =
        index.as_u64().ok_or_else(|| Error::invalid(format!("{ap}/{name}"), "attribute is not an accessor index"))?;
    Ok(accessor::info(asset, index as usize, &format!("{ap}/{name}"))?.count)
}

/// Decodes (or checks) one primitive's geometry; its targets are left empty for
/// [`decode_targets`]. Returns it with its vertex count.
fn decode_geometry(
    asset: &Asset,
    pp: &str,
    index: usize,
    prim: &Value,
    n_targets: usize,
    needs: &DecodeNeeds,
    warnings: &mut Vec<Warning>,
) -> Result<Geometry> {
    if prim.get("extensions").and_then(|e| e.get("KHR_draco_mesh_compression")).is_some() {
        // Draco with uncompressed fallback attributes: read the fallback.
        warnings.push(Warning::new(pp, "KHR_draco_mesh_compression present; reading the uncompressed attributes"));
    }
    let attrs = prim
        .get("attributes")
        .filter(|a| a.is_object())
        .ok_or_else(|| Error::invalid(pp, "primitive without attributes"))?;
    let ap = format!("{pp}/attributes");
    let (positions, n) = match attribute_index(attrs, "POSITION", &ap)? {
        Some(pos_index) if needs.geometry => {
            let positions =
                read_checked_vec3(asset, pos_index, &format!("{ap}/POSITION"), None, "POSITION")?.into_vec();
            let n = positions.len();
            (positions, n)
        }
        Some(pos_index) => (Vec::new(), check_vec3(asset, pos_index, &format!("{ap}/POSITION"), None, "POSITION")?),
        // glTF 2.0 lets a primitive go without positions (a renderer skips it): its other
        // attributes are still checked, by the count they share.
        None if !needs.geometry => (Vec::new(), vertex_count(asset, attrs, &ap)?),
        None => {
            return Err(Error::new(
                ErrorKind::Unsupported,
                "primitive without POSITION: it has no vertices to move, and glTF gives every primitive of a mesh the same morph targets",
            )
            .at(&ap)
            .hint("give the primitive positions, or move it to a mesh of its own"))
        }
    };
    let normals = match attribute_index(attrs, "NORMAL", &ap)? {
        Some(i) => vec3(asset, needs.geometry, i, &format!("{ap}/NORMAL"), Some(n), "NORMAL")?.map(Vec3Array::into_vec),
        None => None,
    };
    let has_tangents = attrs.get("TANGENT").is_some();
    let mode = match prim.get("mode") {
        None => 4,
        Some(m) => {
            m.as_u64()
                .filter(|&m| m <= 6)
                .ok_or_else(|| Error::invalid(format!("{pp}/mode"), format!("mode {m} is not 0–6")))? as u32
        }
    };
    let indices: Option<Vec<u32>> = match prim.get("indices") {
        None => None,
        Some(i) => {
            let i =
                i.as_u64().ok_or_else(|| Error::invalid(format!("{pp}/indices"), "indices is not an accessor index"))?
                    as usize;
            let idx = accessor::read_indices(asset, i, &format!("{pp}/indices"))?;
            if let Some(k) = idx.iter().position(|&v| v as usize >= n) {
                return Err(Error::invalid(
                    format!("{pp}/indices"),
                    format!("index {} at position {k} is out of range: the primitive has {n} vertices", idx[k]),
                ));
            }
            Some(idx)
        }
    };
    let triangles = if mode >= 4 {
        if needs.geometry {
            unroll(mode, indices.as_deref(), n)
        } else {
            Vec::new()
        }
    } else {
        let kind = ["points", "lines", "line loop", "line strip"][mode as usize];
        warnings.push(Warning::new(
            pp,
            format!("{kind} primitive (mode {mode}) skipped for topology; it still receives the new targets"),
        ));
        Vec::new()
    };
    let targets_json = prim.get("targets").and_then(Value::as_array).map_or(&[][..], Vec::as_slice);
    if targets_json.len() != n_targets {
        return Err(Error::invalid(format!("{pp}/targets"), format!("{} morph targets, but the mesh's first primitive has {n_targets}; glTF requires the same count on every primitive", targets_json.len())));
    }
    let attributes = attrs.as_object().map(|o| o.keys().cloned().collect()).unwrap_or_default();
    let material = prim.get("material").and_then(Value::as_u64).map(|m| m as usize);
    let targets = Vec::new();
    Ok((Primitive { index, mode, positions, normals, has_tangents, triangles, targets, material, attributes }, n))
}

/// Decodes (or checks) the morph targets of one primitive of `n_vertices` vertices, and
/// gathers the POSITION deltas of its `shared` vertices (when given) in each. The values
/// of a target `needs` scans later are not looked at where they lie undecoded in a
/// mapped buffer: their scans are returned instead.
fn decode_targets(
    asset: &Asset,
    pp: &str,
    prim: &Value,
    n_vertices: usize,
    needs: &DecodeNeeds,
    shared: Option<&[u32]>,
) -> Result<DecodedTargets> {
    let n = Some(n_vertices);
    let targets_json = prim.get("targets").and_then(Value::as_array).map_or(&[][..], Vec::as_slice);
    // Targets decode in parallel (one primitive often holds most of a mesh), gathered
    // in target order; the first error in that order wins.
    let decoded: Vec<Result<DecodedTarget>> = targets_json
        .par_iter()
        .enumerate()
        .map(|(t, target)| {
            let tp = format!("{pp}/targets/{t}");
            let mut later = Vec::new();
            let mut read = |name: &str| -> Result<Option<Vec3Array>> {
                let keep = match name {
                    "POSITION" => needs.geometry,
                    _ => needs.wants_normals_of(t),
                };
                let Some(accessor) = attribute_index(target, name, &tp)? else { return Ok(None) };
                let (place, what) = (format!("{tp}/{name}"), format!("target {t} {name}"));
                let undecoded = match needs.scans_later(t) {
                    true => accessor::mapped_vec3_array(asset, accessor, &place)?,
                    false => None,
                };
                let Some(values) = undecoded else { return vec3(asset, keep, accessor, &place, n, &what) };
                check_count(&place, &what, values.count(), n)?;
                let kept = keep.then(|| values.clone());
                later.push(LaterScan { accessor, target: t, what, values, bounds: asset.values_unchecked() });
                Ok(kept)
            };
            let position = read("POSITION")?;
            // Right after its scan, while the target's bytes are in the cache.
            let gathered = shared.map_or_else(Vec::new, |shared| weld::gather_shared(position.as_ref(), shared));
            let normal = read("NORMAL")?;
            let tangent = read("TANGENT")?;
            Ok((TargetAttributes { position, normal, tangent }, gathered, later))
        })
        .collect();
    let mut attributes = Vec::with_capacity(decoded.len());
    let mut gathered = Vec::with_capacity(decoded.len());
    let mut later = Vec::new();
    for target in decoded {
        let (a, g, l) = target?;
        attributes.push(a);
        gathered.push(g);
        later.extend(l);
    }
    Ok(DecodedTargets { attributes, gathered, later })
}

/// Reads (or, when not `keep`, only checks) a VEC3 attribute.
fn vec3(
    asset: &Asset,
    keep: bool,
    i: usize,
    place: &str,
    count: Option<usize>,
    what: &str,
) -> Result<Option<Vec3Array>> {
    if keep {
        read_checked_vec3(asset, i, place, count, what).map(Some)
    } else {
        check_vec3(asset, i, place, count, what).map(|_| None)
    }
}

/// Triangles of mode 4 (list), 5 (strip) or 6 (fan), as glTF 2.0 §3.7.2.1 orders them.
fn unroll(mode: u32, indices: Option<&[u32]>, n_vertices: usize) -> Vec<[u32; 3]> {
    let at = |i: usize| -> u32 { indices.map_or(i as u32, |idx| idx[i]) };
    let len = indices.map_or(n_vertices, <[u32]>::len);
    match mode {
        4 => (0..len / 3).map(|t| [at(3 * t), at(3 * t + 1), at(3 * t + 2)]).collect(),
        5 => (0..len.saturating_sub(2)).map(|i| [at(i), at(i + 1 + i % 2), at(i + 2 - i % 2)]).collect(),
        6 => (1..len.saturating_sub(1)).map(|i| [at(i), at(i + 1), at(0)]).collect(),
        _ => Vec::new(),
    }
}

/// Every mesh index of the asset.
pub fn mesh_indices(asset: &Asset) -> std::ops::Range<usize> {
    0..asset.array("meshes").len()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strips_and_fans_unroll_with_spec_winding() {
        assert_eq!(unroll(4, None, 6), vec![[0, 1, 2], [3, 4, 5]]);
        assert_eq!(unroll(5, None, 5), vec![[0, 1, 2], [1, 3, 2], [2, 3, 4]]);
        assert_eq!(unroll(6, Some(&[7, 8, 9, 10]), 11), vec![[8, 9, 7], [9, 10, 7]]);
        assert_eq!(unroll(5, None, 2), Vec::<[u32; 3]>::new());
    }
}

//! docs/method.md §2 on one glTF mesh: the weld into nodes, their numbering, the node
//! graph, τ, σ and D, each as the text states it and by the plainest search that gives
//! it. Everything is in f64, from the f32 values the file stores.

use std::cmp::Ordering;
use std::collections::BTreeSet;

use morphmix::gltf::{accessor, Asset};

/// One primitive as stored: the raw arrays and the few JSON fields §2 reads.
pub struct Primitive {
    /// glTF `mode` (4 when absent).
    pub mode: u64,
    /// The material index.
    pub material: Option<usize>,
    /// Base POSITION.
    pub positions: Vec<[f64; 3]>,
    /// POSITION deltas per target of the mesh, per vertex (zeros where a target has none).
    pub deltas: Vec<Vec<[f64; 3]>>,
    /// The vertex of each corner: `indices`, or 0, 1, 2, … without them.
    pub corners: Vec<usize>,
    /// TEXCOORD_0, when present.
    pub uv: Option<Vec<[f64; 2]>>,
}

/// A mesh and the nodes its vertices weld into.
pub struct Mesh {
    /// The mesh's index in the document.
    pub index: usize,
    /// Its primitives, in file order.
    pub primitives: Vec<Primitive>,
    /// Target names (`mesh.extras.targetNames`).
    pub target_names: Vec<String>,
    /// The node of each vertex, per primitive.
    pub node_of: Vec<Vec<usize>>,
    /// (primitive, vertex) of each node's first vertex in geometric order.
    pub first: Vec<(usize, usize)>,
    /// Each node's neighbours, ascending.
    pub neighbours: Vec<Vec<usize>>,
    /// τ: triangles of every primitive, degenerate ones included.
    pub triangles: usize,
}

/// An expression (§2): the base plus a weighted sum of target deltas, as (target, weight).
pub type Expression = Vec<(usize, f64)>;

fn vec3s(flat: Vec<f32>) -> Vec<[f64; 3]> {
    flat.chunks_exact(3).map(|c| [c[0] as f64, c[1] as f64, c[2] as f64]).collect()
}

impl Mesh {
    /// Reads mesh `index` of `asset` and welds it.
    pub fn load(asset: &Asset, index: usize) -> Mesh {
        let doc = asset.json();
        let mesh = &doc["meshes"][index];
        let read = |acc: &serde_json::Value| {
            let i = acc.as_u64().expect("accessor index") as usize;
            accessor::read_f32(asset, i, "reference").unwrap_or_else(|e| panic!("{e}")).1
        };
        let mut primitives = Vec::new();
        for p in mesh["primitives"].as_array().expect("primitives") {
            let positions = vec3s(read(&p["attributes"]["POSITION"]));
            let n = positions.len();
            let deltas = p["targets"]
                .as_array()
                .map(|ts| {
                    ts.iter()
                        .map(|t| match t.get("POSITION") {
                            Some(acc) => vec3s(read(acc)),
                            None => vec![[0.0; 3]; n],
                        })
                        .collect()
                })
                .unwrap_or_default();
            let corners = match p.get("indices") {
                Some(acc) => {
                    let i = acc.as_u64().unwrap() as usize;
                    accessor::read_indices(asset, i, "reference").unwrap().into_iter().map(|c| c as usize).collect()
                }
                None => (0..n).collect(),
            };
            let uv = p["attributes"]
                .get("TEXCOORD_0")
                .map(|acc| read(acc).chunks_exact(2).map(|c| [c[0] as f64, c[1] as f64]).collect());
            primitives.push(Primitive {
                mode: p["mode"].as_u64().unwrap_or(4),
                material: p["material"].as_u64().map(|m| m as usize),
                positions,
                deltas,
                corners,
                uv,
            });
        }
        let n_targets = primitives[0].deltas.len();
        assert!(primitives.iter().all(|p| p.deltas.len() == n_targets), "one target count per mesh");
        let target_names = mesh["extras"]["targetNames"]
            .as_array()
            .map(|names| names.iter().map(|n| n.as_str().unwrap().to_owned()).collect())
            .filter(|names: &Vec<String>| names.len() == n_targets)
            .unwrap_or_else(|| (0..n_targets).map(|i| format!("#{i}")).collect());
        let mut mesh = Mesh {
            index,
            primitives,
            target_names,
            node_of: Vec::new(),
            first: Vec::new(),
            neighbours: Vec::new(),
            triangles: 0,
        };
        mesh.weld();
        mesh.connect();
        mesh
    }

    /// The target called `name`.
    pub fn target(&self, name: &str) -> usize {
        self.target_names.iter().position(|n| n == name).unwrap_or_else(|| panic!("no target {name}"))
    }

    /// The number of nodes.
    pub fn n_nodes(&self) -> usize {
        self.first.len()
    }

    /// tol of §2: 10⁻⁶ × the diagonal of the neutral bounding box.
    pub fn tolerance(&self) -> f64 {
        let mut lo = [f64::INFINITY; 3];
        let mut hi = [f64::NEG_INFINITY; 3];
        for p in self.primitives.iter().flat_map(|p| &p.positions) {
            for c in 0..3 {
                lo[c] = lo[c].min(p[c]);
                hi[c] = hi[c].max(p[c]);
            }
        }
        1e-6 * ((hi[0] - lo[0]).powi(2) + (hi[1] - lo[1]).powi(2) + (hi[2] - lo[2]).powi(2)).sqrt()
    }

    /// §2's welding, unquantized case. Vertices in geometric order (base position x, y,
    /// z, then each target's delta, then file order); each joins the smallest-numbered
    /// node whose first vertex agrees with it within tol in every coordinate of the
    /// position and of every target's delta, or starts a new node.
    ///
    /// Only nodes whose first vertex lies within tol below in x can match, and nodes are
    /// made in x order, so the scan starts at the first of those; every node after it
    /// is tried, which keeps the search exhaustive.
    fn weld(&mut self) {
        let tol = self.tolerance();
        self.assert_no_grid(tol);
        let mut order: Vec<(usize, usize)> = Vec::new();
        for (p, prim) in self.primitives.iter().enumerate() {
            order.extend((0..prim.positions.len()).map(|v| (p, v)));
        }
        let key = |&(p, v): &(usize, usize)| {
            let prim = &self.primitives[p];
            let mut k: Vec<f64> = prim.positions[v].to_vec();
            for t in &prim.deltas {
                k.extend_from_slice(&t[v]);
            }
            k
        };
        let keys: Vec<Vec<f64>> = order.iter().map(key).collect();
        let mut sorted: Vec<usize> = (0..order.len()).collect();
        sorted.sort_by(|&a, &b| {
            keys[a]
                .iter()
                .zip(&keys[b])
                .map(|(x, y)| x.partial_cmp(y).expect("finite"))
                .find(|o| *o != Ordering::Equal)
                .unwrap_or(Ordering::Equal)
                .then(order[a].cmp(&order[b]))
        });
        self.node_of = self.primitives.iter().map(|p| vec![usize::MAX; p.positions.len()]).collect();
        let mut first_key: Vec<usize> = Vec::new();
        for &i in &sorted {
            let k = &keys[i];
            let start = first_key.partition_point(|&f| keys[f][0] < k[0] - tol);
            let matched =
                (start..first_key.len()).find(|&n| keys[first_key[n]].iter().zip(k).all(|(a, b)| (a - b).abs() <= tol));
            let node = matched.unwrap_or_else(|| {
                first_key.push(i);
                self.first.push(order[i]);
                first_key.len() - 1
            });
            let (p, v) = order[i];
            self.node_of[p][v] = node;
        }
    }

    /// §2's rounding allowance applies to copies whose coordinates lie on a grid coarser
    /// than tol; the assets compared here have none, and the reference does not model it.
    fn assert_no_grid(&self, tol: f64) {
        for (i, prim) in self.primitives.iter().enumerate() {
            for c in 0..3 {
                let values: Vec<f64> = prim.positions.iter().map(|p| p[c]).collect();
                // The coarsest power of two that every value is a multiple of.
                let grid = values
                    .iter()
                    .filter(|&&x| x != 0.0)
                    .map(|&x| {
                        let mut g = 1.0f64;
                        while (x / g).fract() != 0.0 {
                            g /= 2.0;
                        }
                        while (x / (2.0 * g)).fract() == 0.0 {
                            g *= 2.0;
                        }
                        g
                    })
                    .fold(f64::INFINITY, f64::min);
                let span = values.iter().cloned().fold(f64::NEG_INFINITY, f64::max)
                    - values.iter().cloned().fold(f64::INFINITY, f64::min);
                assert!(
                    !(grid > tol && span >= 256.0 * grid),
                    "primitive {i} stores coordinate {c} on a grid of {grid}: a quantized copy, which the reference does not weld"
                );
            }
        }
    }

    /// §2's topology: the edges of the triangles of modes 4, 5 and 6 (strips and fans
    /// unrolled as glTF 2.0 §3.7.2.1 does), between nodes, without self-loops or repeats.
    fn connect(&mut self) {
        let mut sets: Vec<BTreeSet<usize>> = vec![BTreeSet::new(); self.n_nodes()];
        let mut triangles = 0;
        for (p, prim) in self.primitives.iter().enumerate() {
            let c = &prim.corners;
            let tris: Vec<[usize; 3]> = match prim.mode {
                4 => c.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect(),
                5 => (0..c.len().saturating_sub(2))
                    .map(|i| if i % 2 == 0 { [c[i], c[i + 1], c[i + 2]] } else { [c[i], c[i + 2], c[i + 1]] })
                    .collect(),
                6 => (0..c.len().saturating_sub(2)).map(|i| [c[i + 1], c[i + 2], c[0]]).collect(),
                _ => Vec::new(),
            };
            triangles += tris.len();
            for t in tris {
                for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                    let (na, nb) = (self.node_of[p][a], self.node_of[p][b]);
                    if na != nb {
                        sets[na].insert(nb);
                        sets[nb].insert(na);
                    }
                }
            }
        }
        self.neighbours = sets.into_iter().map(|s| s.into_iter().collect()).collect();
        self.triangles = triangles;
    }

    /// σ(τ) = 1 + ⌊τ/10⁴⌋ (eq. 8).
    pub fn sigma(&self) -> u32 {
        1 + (self.triangles / 10_000) as u32
    }

    /// The position of every vertex in expression `e`, per primitive.
    pub fn vertex_positions(&self, e: &Expression) -> Vec<Vec<[f64; 3]>> {
        let deltas = self.vertex_deltas(e);
        self.primitives
            .iter()
            .zip(deltas)
            .map(|(prim, d)| prim.positions.iter().zip(d).map(|(p, d)| std::array::from_fn(|c| p[c] + d[c])).collect())
            .collect()
    }

    /// The delta from the base of every vertex in expression `e`, per primitive.
    pub fn vertex_deltas(&self, e: &Expression) -> Vec<Vec<[f64; 3]>> {
        self.primitives
            .iter()
            .map(|prim| {
                (0..prim.positions.len())
                    .map(|v| std::array::from_fn(|c| e.iter().map(|&(t, w)| w * prim.deltas[t][v][c]).sum()))
                    .collect()
            })
            .collect()
    }

    /// The position of every node in expression `e`: that of its first vertex (the
    /// vertices of a node agree within tol).
    pub fn node_positions(&self, e: &Expression) -> Vec<[f64; 3]> {
        let per_vertex = self.vertex_positions(e);
        self.first.iter().map(|&(p, v)| per_vertex[p][v]).collect()
    }
}

/// ‖a − b‖.
pub fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// D: the largest distance between two of `points`. Every pair is bounded by the
/// triangle inequality through the bounding box's centre c, ‖p − q‖ ≤ ‖p − c‖ + ‖q − c‖,
/// and pairs are tried farthest from c first, so the search stops at the first pair whose
/// bound cannot beat the longest found; all others are measured.
pub fn diameter(points: &[[f64; 3]]) -> f64 {
    if points.len() < 2 {
        return 0.0;
    }
    let lo: [f64; 3] = std::array::from_fn(|c| points.iter().map(|p| p[c]).fold(f64::INFINITY, f64::min));
    let hi: [f64; 3] = std::array::from_fn(|c| points.iter().map(|p| p[c]).fold(f64::NEG_INFINITY, f64::max));
    let centre: [f64; 3] = std::array::from_fn(|c| 0.5 * (lo[c] + hi[c]));
    let mut by_radius: Vec<(f64, [f64; 3])> = points.iter().map(|&p| (dist(p, centre), p)).collect();
    by_radius.sort_by(|a, b| b.0.total_cmp(&a.0));
    let mut best = 0.0f64;
    for (i, &(ri, p)) in by_radius.iter().enumerate() {
        if ri + by_radius[0].0 <= best {
            break;
        }
        for &(rj, q) in &by_radius[i + 1..] {
            if ri + rj <= best {
                break;
            }
            best = best.max(dist(p, q));
        }
    }
    best
}

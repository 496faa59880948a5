//! What a build writes on real meshes, held vertex by vertex against `reference`, the
//! plain implementation of docs/method.md: each region's falloff weights (the float
//! `_MASK_*` attributes of `build --emit-weights`), the report's counts and E_T, the new
//! targets' POSITION deltas (§5's composite) and one texture mask (§7). On
//! `samples/head_10k.glb` here, on the ICT-FaceKit head with `--features shared-assets`.
//!
//! Tolerances, and why:
//! * Counts (|S|, |B|, Nr, σ) are compared exactly: f32 against f64 arithmetic would
//!   have to land on the other side of a floor or a comparison, and a case where it does
//!   is a case to look at, not to absorb. So are the affected and lowered counts, except
//!   for nodes where eq. 9's numbers lie within an f32 ulp of D of 0 or of each other
//!   (on ICT, tongue nodes whose ring n − 1 moves by 10⁻¹⁵: f64 leaves them a weight
//!   of 10⁻⁸, f32 rounds HD_s to 0).
//! * Weights before refinement: 1e-6, the f32 rounding of the curves of eq. 5.
//! * Weights after eq. 9: a lowered weight is HD_s / ‖δ_v‖, and the fast path forms
//!   the target's positions in f32 before it subtracts, which leaves up to half an ulp of
//!   the coordinates (|p| ≤ D on these heads, which sit about the origin) in each of them.
//!   So the weight is held to 1e-6 + (that error, times the levels it can pass through,
//!   64 at most) / ‖δ_v‖, and what the weight moves the vertex, |Δw|·‖δ_v‖, to 1e-6 D.
//!   Where a node barely moves the weight itself is poorly defined (up to 0.05 apart on
//!   ICT, where ‖δ_v‖ is 10⁻⁸), but its displacement is not.
//! * Composite deltas: 1e-6 D; E_T relative 1e-5 (sums of f32 terms) plus an f32 ulp
//!   of D per affected node; D relative 1e-6; the seam, [`SEAM_TOLERANCE`].
//! * Texels: half a 16-bit step plus the weights' own tolerance.

use std::path::Path;
use std::sync::Arc;

use morphmix::build::{build_file, BuildOptions, BuildReport};
use morphmix::gltf::{accessor, Asset, LoadOptions, SaveOptions};

use crate::common::assets;
use crate::reference::falloff::{
    composite, diameter_of, falloff, select, Falloff, Params, Refine, Rings, Selector, Shape,
};
use crate::reference::mesh::{Expression, Mesh};
use crate::reference::raster::{rasterise, Texel};

/// The seam's tolerance, relative and absolute: its terms are differences of f32
/// Laplacians, good to about 10⁻⁶ of the largest displacement each, taken through a
/// percentile whose set (nodes where the term is positive) such noise can grow.
pub const SEAM_TOLERANCE: (f64, f64) = (1e-4, 1e-6);

/// One region use: its selector as the recipe and the reference read it, the expressions
/// by target name, and its falloff both ways.
struct Case {
    name: &'static str,
    selector_yaml: &'static str,
    selector: Selector,
    base: &'static [(&'static str, f64)],
    target: &'static [(&'static str, f64)],
    falloff_yaml: &'static str,
    params: Params,
}

fn expression_yaml(e: &[(&str, f64)]) -> String {
    match e {
        [] => "neutral".to_owned(),
        [(name, w)] if *w == 1.0 => (*name).to_owned(),
        _ => format!("{{ {} }}", e.iter().map(|(n, w)| format!("{n}: {w}")).collect::<Vec<_>>().join(", ")),
    }
}

fn expression(mesh: &Mesh, e: &[(&str, f64)]) -> Expression {
    e.iter().map(|&(name, w)| (mesh.target(name), w)).collect()
}

/// The recipe: per case a region and a target both named after it, plus a target `mix`
/// whose regions are the cases `mix` names, with their strengths.
fn recipe(cases: &[Case], mix: &[(usize, f64)], mask: Option<&str>) -> String {
    let mut text = String::from("version: 1\nregions:\n");
    for c in cases {
        text.push_str(&format!("  {}: {}\n", c.name, c.selector_yaml));
    }
    text.push_str("targets:\n");
    for c in cases {
        text.push_str(&format!(
            "  - {{ name: {0}, base: {1}, regions: [ {{ region: {0}, target: {2}, falloff: {3} }} ] }}\n",
            c.name,
            expression_yaml(c.base),
            expression_yaml(c.target),
            c.falloff_yaml
        ));
    }
    let uses: Vec<String> = mix
        .iter()
        .map(|&(i, s)| {
            let c = &cases[i];
            format!(
                "{{ region: {}, target: {}, strength: {s}, falloff: {} }}",
                c.name,
                expression_yaml(c.target),
                c.falloff_yaml
            )
        })
        .collect();
    text.push_str(&format!("  - {{ name: mix, overlap: normalize, regions: [ {} ] }}\n", uses.join(", ")));
    if let Some(mask) = mask {
        text.push_str(&format!("masks:\n  - {mask}\n"));
    }
    text
}

/// Builds `recipe` on `input` with `--emit-weights` into `dir`; the report and the output.
fn build(dir: &Path, recipe: &str, input: &Path) -> (BuildReport, Asset) {
    let recipe_path = dir.join("oracle.yaml");
    std::fs::write(&recipe_path, recipe).unwrap();
    let out = dir.join("out.glb");
    let options = BuildOptions { emit_weights: true, ..BuildOptions::default() };
    let report = build_file(&recipe_path, input, &out, &options, &LoadOptions::default(), &SaveOptions::default())
        .unwrap_or_else(|e| panic!("{e}"));
    (report, Asset::load(&out, &LoadOptions::default()).unwrap())
}

/// A float attribute of every primitive of mesh `mesh`, per vertex.
fn attribute(out: &Asset, mesh: usize, name: &str) -> Vec<Vec<f32>> {
    let prims = out.json()["meshes"][mesh]["primitives"].as_array().unwrap();
    prims
        .iter()
        .map(|p| {
            let acc = p["attributes"][name].as_u64().unwrap_or_else(|| panic!("no {name}")) as usize;
            accessor::read_f32(out, acc, "oracle").unwrap().1
        })
        .collect()
}

/// The POSITION deltas of the output's target `name` on every primitive, per vertex.
fn target_deltas(out: &Asset, mesh: usize, name: &str) -> Vec<Vec<[f32; 3]>> {
    let m = &out.json()["meshes"][mesh];
    let names = m["extras"]["targetNames"].as_array().unwrap();
    let t = names.iter().position(|n| n == name).unwrap_or_else(|| panic!("no target {name}"));
    m["primitives"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| {
            let acc = p["targets"][t]["POSITION"].as_u64().unwrap() as usize;
            accessor::read_f32(out, acc, "oracle").unwrap().1.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect()
        })
        .collect()
}

/// The largest differences seen, for the summary.
#[derive(Default, Debug)]
struct Agreement {
    /// max |Δw| over vertices whose weight eq. 9 did not lower.
    weight: f64,
    /// max |Δw| over lowered vertices.
    weight_refined: f64,
    /// max |Δw|·‖δ_v‖ / D.
    displacement: f64,
    /// max |ΔE_T| / D.
    energy: f64,
    /// max |Δδ| / D of the composite, per coordinate.
    composite: f64,
    /// max |Δ seam|.
    seam: f64,
    /// Lowered nodes the reference moves by less than an f32 ulp of D.
    faint: usize,
    /// Nodes eq. 9 tested whose E_v − HD_s is within an f32 ulp of D.
    close_calls: usize,
    /// How far the affected and lowered counts differ, summed over the cases.
    count_differences: usize,
}

/// Compares one case's weights and report with the reference; folds the differences into
/// `agreement`.
fn compare_case(
    mesh: &Mesh,
    case: &Case,
    f: &Falloff,
    report: &morphmix::build::RegionReport,
    sigma: u32,
    weights: &[Vec<f32>],
    agreement: &mut Agreement,
) {
    let name = case.name;
    assert_eq!(sigma, mesh.sigma(), "{name}: σ");
    let seam_diff = (report.seam as f64 - f.seam).abs();
    assert!(seam_diff <= SEAM_TOLERANCE.0 * f.seam + SEAM_TOLERANCE.1, "{name}: seam {} vs {}", report.seam, f.seam);
    agreement.seam = agreement.seam.max(seam_diff);
    let mut sorted = f.ring_counts.clone();
    sorted.sort_unstable();
    let (min, median, max) = (sorted[0], sorted[(sorted.len() - 1) / 2], sorted[sorted.len() - 1]);
    assert_eq!(
        (report.selected, report.border, report.rings_min, report.rings_median, report.rings_max),
        (f.selected, f.border, min, median, max),
        "{name}: |S|, |B|, Nr min/median/max"
    );
    // Eq. 9 sets w = HD_s/‖δ‖. Where HD_s or E_v − HD_s is below one f32 ulp of D, f32
    // positions cannot tell it from 0, so such nodes may count either way.
    let ulp = f.diameter * f32::EPSILON as f64;
    let faint = (0..f.weights.len())
        .filter(|&v| f.weights[v] > 0.0 && f.weights[v] < f.unrefined[v] && f.weights[v] * f.moved[v] <= ulp)
        .count();
    let close_calls =
        (0..f.weights.len()).filter(|&v| f.moved[v] > 0.0 && f.margin[v].is_some_and(|m| m.abs() <= ulp)).count();
    assert!(
        report.affected <= f.affected && report.affected + faint >= f.affected,
        "{name}: {} affected nodes, the reference {} ({faint} of which move less than an f32 ulp of D)",
        report.affected,
        f.affected
    );
    assert!(
        report.lowered.abs_diff(f.lowered) <= close_calls,
        "{name}: {} lowered nodes, the reference {} ({close_calls} within an f32 ulp of D of the condition)",
        report.lowered,
        f.lowered
    );
    agreement.faint += faint;
    agreement.close_calls += close_calls;
    agreement.count_differences += report.affected.abs_diff(f.affected) + report.lowered.abs_diff(f.lowered);
    let d = f.diameter;
    // Half an ulp of a coordinate no larger than D, in each of p_in and p_t, through up
    // to 64 levels of eq. 9 (the module documentation says why).
    let position_error = 64.0 * d * f32::EPSILON as f64;
    for (what, got, want) in
        [("E_T", report.energy, f.energy), ("unrefined E_T", report.energy_unrefined, f.energy_unrefined)]
    {
        let diff = (got as f64 - want).abs();
        // Each affected node's ‖δ‖ carries the position error once.
        let allowed = 1e-5 * want + f.affected as f64 * d * f32::EPSILON as f64;
        assert!(diff <= allowed, "{name}: {what} {got} vs {want}");
        agreement.energy = agreement.energy.max(diff / d);
    }
    for (p, prim) in weights.iter().enumerate() {
        assert_eq!(prim.len(), mesh.node_of[p].len(), "{name}: primitive {p}'s vertex count");
        for (v, &got) in prim.iter().enumerate() {
            let node = mesh.node_of[p][v];
            let (want, moved) = (f.weights[node], f.moved[node]);
            let diff = (got as f64 - want).abs();
            let lowered = want < f.unrefined[node];
            let allowed = if lowered { 1e-6 + position_error / moved } else { 1e-6 };
            assert!(
                diff <= allowed && diff * moved <= 1e-6 * d,
                "{name}: primitive {p} vertex {v} (node {node}): weight {got} vs the reference's {want} \
                 (unrefined {}, ‖δ‖ {moved})",
                f.unrefined[node]
            );
            if lowered {
                agreement.weight_refined = agreement.weight_refined.max(diff);
            } else {
                agreement.weight = agreement.weight.max(diff);
            }
            agreement.displacement = agreement.displacement.max(diff * moved / d);
        }
    }
}

/// What [`run`] leaves for further checks.
struct Run {
    agreement: Agreement,
    mesh: Arc<Mesh>,
    /// The reference's weights of each case, per node.
    weights: Vec<Vec<f64>>,
    /// Holds the output and its masks.
    dir: tempfile::TempDir,
}

/// Builds the cases and the composite `mix` ((case, strength) per region) and the
/// recipe mask entry `mask`, and holds the output to the reference.
fn run(input: &Path, cases: &[Case], mix: &[(usize, f64)], mask: Option<&str>) -> Run {
    let mesh = crate::reference::mesh_of(input);
    let inspected: serde_json::Value =
        serde_json::from_str(&assets::morphmix_ok(assets::args!["inspect", input, "--json"])).unwrap();
    assert_eq!(inspected["meshes"][0]["nodes"], mesh.n_nodes(), "nodes of the weld");
    assert_eq!(inspected["meshes"][0]["triangles"], mesh.triangles, "τ");
    let dir = tempfile::tempdir().unwrap();
    let (report, out) = build(dir.path(), &recipe(cases, mix, mask), input);
    let mut agreement = Agreement::default();
    let mut reference_weights = Vec::new();
    let mut diameters: Vec<(Expression, f64)> = Vec::new();
    for (i, case) in cases.iter().enumerate() {
        let (base, target) = (expression(&mesh, case.base), expression(&mesh, case.target));
        let big_d = match diameters.iter().find(|(e, _)| *e == base) {
            Some(&(_, d)) => d,
            None => {
                let d = diameter_of(&mesh, &base);
                diameters.push((base.clone(), d));
                d
            }
        };
        let f = falloff(&mesh, &select(&mesh, &case.selector), &base, big_d, &target, &case.params);
        let t = &report.targets[i];
        assert_eq!(t.name, case.name);
        let rel_d = (t.diameter as f64 - big_d).abs() / big_d;
        assert!(rel_d <= 1e-6, "{}: D {} vs {big_d}", case.name, t.diameter);
        let weights = attribute(&out, mesh.index, &format!("_MASK_{}_{}", case.name, case.name));
        compare_case(&mesh, case, &f, &t.regions[0], t.sigma, &weights, &mut agreement);
        reference_weights.push(f.weights);
    }

    // The composite: the mix target's deltas against base + Σ s·w̃·(target − base). Its
    // weights are the ones the build wrote for it, already held to the reference above:
    // under `normalize` a region's weight also scales the others', so the f32 error that
    // the tolerance allows a weight where its own region barely moves (10⁻⁴ on ICT) would
    // come back multiplied by another region's whole displacement.
    let base: Expression = Vec::new();
    let exprs: Vec<Expression> = mix.iter().map(|&(i, _)| expression(&mesh, cases[i].target)).collect();
    let mix_weights: Vec<Vec<Vec<f64>>> = mix
        .iter()
        .map(|&(i, _)| {
            let written = attribute(&out, mesh.index, &format!("_MASK_mix_{}", cases[i].name));
            written.iter().map(|prim| prim.iter().map(|&w| w as f64).collect()).collect()
        })
        .collect();
    for (&(i, _), written) in mix.iter().zip(&mix_weights) {
        let single = attribute(&out, mesh.index, &format!("_MASK_{0}_{0}", cases[i].name));
        let same = single.iter().flatten().zip(written.iter().flatten()).all(|(a, &b)| *a as f64 == b);
        assert!(same, "mix: region {} has the weights of its own target", cases[i].name);
    }
    let regions: Vec<(&Expression, f64, &[Vec<f64>])> =
        mix.iter().zip(&exprs).zip(&mix_weights).map(|((&(_, s), e), w)| (e, s, w.as_slice())).collect();
    let want = composite(&mesh, &base, &regions);
    let got = target_deltas(&out, mesh.index, "mix");
    let d = asset_diameter(&report);
    for (p, (g, w)) in got.iter().zip(&want).enumerate() {
        for (v, (g, w)) in g.iter().zip(w).enumerate() {
            for c in 0..3 {
                let diff = (g[c] as f64 - w[c]).abs() / d;
                assert!(diff <= 1e-6, "mix: primitive {p} vertex {v} coordinate {c}: {} vs {}", g[c], w[c]);
                agreement.composite = agreement.composite.max(diff);
            }
        }
    }
    // Each case's own target: base + w·(target − base) with the reference's weights, and
    // on the selection, for a target of one stored delta, that delta to the last bit (§5).
    for (i, case) in cases.iter().enumerate() {
        let single: &[f64] = &reference_weights[i];
        let got = target_deltas(&out, mesh.index, case.name);
        let want_base = mesh.vertex_deltas(&expression(&mesh, case.base));
        let want_target = mesh.vertex_deltas(&expression(&mesh, case.target));
        let stored = matches!(case.target, [(_, w)] if *w == 1.0);
        let mut exact = 0;
        for (p, g) in got.iter().enumerate() {
            for (v, g) in g.iter().enumerate() {
                let w = single[mesh.node_of[p][v]];
                for c in 0..3 {
                    let (b, t) = (want_base[p][v][c], want_target[p][v][c]);
                    let want = b + w * (t - b);
                    let diff = (g[c] as f64 - want).abs() / d;
                    assert!(diff <= 1e-6, "{}: primitive {p} vertex {v}: {} vs {want}", case.name, g[c]);
                    agreement.composite = agreement.composite.max(diff);
                    if stored && w == 1.0 {
                        assert_eq!(g[c] as f64, t, "{}: primitive {p} vertex {v} on the selection", case.name);
                        exact += 1;
                    }
                }
            }
        }
        assert!(!stored || exact > 0, "{}: no selected vertex", case.name);
    }
    Run { agreement, mesh, weights: reference_weights, dir }
}

/// The 16-bit mask `png` (under the run's folder) of case `case`, over the primitives of
/// `material` (all when `None`), against a plain barycentric fill of the reference's
/// weights: texels whose centre lies inside a triangle within half a 16-bit step and the
/// weights' tolerance, texels beyond the gutter 0. Returns how many of each it compared.
fn compare_mask(run: &Run, case: usize, material: Option<usize>, png: &str, size: u32) -> (usize, usize) {
    let image = image::open(run.dir.path().join(png)).unwrap().into_luma16();
    assert_eq!(image.dimensions(), (size, size));
    let want = rasterise(&run.mesh, material, &run.weights[case], size as usize, 8);
    let (mut inside, mut empty, mut worst) = (0, 0, 0.0f64);
    let at = |i: usize| (i % size as usize, i / size as usize);
    for (i, texel) in want.iter().enumerate() {
        let got = image.as_raw()[i] as f64 / 65535.0;
        match *texel {
            Texel::Inside(w) => {
                let diff = (got - w).abs();
                assert!(diff <= 0.5 / 65535.0 + 1e-5, "texel {:?}: {got} vs {w}", at(i));
                worst = worst.max(diff);
                inside += 1;
            }
            Texel::Empty => {
                assert_eq!(got, 0.0, "texel {:?} lies beyond the gutter", at(i));
                empty += 1;
            }
            Texel::Unknown => {}
        }
    }
    assert!(
        want.iter().any(|t| matches!(t, Texel::Inside(w) if *w > 0.0 && *w < 1.0)),
        "the mask holds some of the falloff"
    );
    eprintln!("mask {png}: {inside} texels inside triangles, max |Δ| {worst:e}; {empty} beyond the gutter, all 0");
    (inside, empty)
}

fn asset_diameter(report: &BuildReport) -> f64 {
    report.targets.iter().find(|t| t.base == "neutral").map(|t| t.diameter as f64).unwrap()
}

fn paper(curve: &[(Shape, f64)], refine: Refine) -> Params {
    Params { rings: Rings::Paper, curve: curve.to_vec(), refine }
}

fn fixed(n: u32, curve: &[(Shape, f64)], refine: Refine) -> Params {
    Params { rings: Rings::Fixed(n), curve: curve.to_vec(), refine }
}

const SINE: &[(Shape, f64)] = &[(Shape::Sine, 1.0)];

#[test]
fn the_sample_head_matches_the_reference() {
    let head = assets::root().join("samples/head_10k.glb");
    let mouth = Selector::Sphere { center: [0.0, -0.04, 0.085], radius: 0.035 };
    let mouth_yaml = "{ sphere: { center: [0.0, -0.04, 0.085], radius: 0.035 } }";
    let cases = [
        Case {
            name: "jawSoft",
            selector_yaml: mouth_yaml,
            selector: mouth,
            base: &[],
            target: &[("jawOpen", 1.0)],
            falloff_yaml: "paper",
            params: paper(SINE, Refine::Hausdorff),
        },
        Case {
            name: "smileLinear",
            selector_yaml: mouth_yaml,
            selector: mouth,
            base: &[],
            target: &[("mouthSmileLeft", 1.0)],
            falloff_yaml: "{ rings: paper, curve: linear, refine: none }",
            params: paper(&[(Shape::Linear, 1.0)], Refine::None),
        },
        Case {
            name: "leftFixed",
            selector_yaml: "{ half_space: { point: [0, 0, 0], normal: [1, 0, 0] } }",
            selector: Selector::HalfSpace { point: [0.0; 3], normal: [1.0, 0.0, 0.0] },
            base: &[],
            target: &[("surprise", 1.0)],
            falloff_yaml: "{ rings: { fixed: 6 }, curve: cosine, refine: hausdorff }",
            params: fixed(6, &[(Shape::Cosine, 1.0)], Refine::Hausdorff),
        },
        Case {
            name: "yawnDisgust",
            selector_yaml: mouth_yaml,
            selector: mouth,
            base: &[("yawn", 1.0)],
            target: &[("disgust", 1.0)],
            falloff_yaml: "{ rings: paper, curve: { sine: 0.55, smoothstep: 0.45 }, refine: hausdorff-target }",
            params: paper(&[(Shape::Sine, 0.55), (Shape::Smoothstep, 0.45)], Refine::HausdorffTarget),
        },
        Case {
            name: "browFixed",
            selector_yaml: "{ sphere: { center: [0.0, 0.047, 0.095], radius: 0.03 } }",
            selector: Selector::Sphere { center: [0.0, 0.047, 0.095], radius: 0.03 },
            base: &[],
            target: &[("browInnerUp", 1.0), ("cheekPuff", 0.5)],
            falloff_yaml: "{ rings: { fixed: 4 }, curve: smoothstep, refine: none }",
            params: fixed(4, &[(Shape::Smoothstep, 1.0)], Refine::None),
        },
    ];
    let size = 512;
    let mask = format!("{{ of: jawSoft, per: mesh, texture: masks/jaw.png, size: {size}, bits: 16 }}");
    let run = run(&head, &cases, &[(0, 0.8), (2, 1.0)], Some(&mask));
    eprintln!("head_10k: {:?}", run.agreement);

    let (inside, empty) = compare_mask(&run, 0, None, "masks/jaw.png", size);
    // The falloff reaches the texture. The skin's UVs fill the square, so no texel lies
    // beyond the gutter.
    assert!(inside > 200_000, "{inside} texels inside triangles");
    assert_eq!(empty, 0);
}

#[cfg(feature = "shared-assets")]
#[test]
fn the_ict_head_matches_the_reference() {
    let ict = assets::shared("ict-facekit/ict_facekit.glb");
    let mouth = Selector::Sphere { center: [0.0, -0.07, 0.11], radius: 0.03 };
    let mouth_yaml = "{ sphere: { center: [0, -0.07, 0.11], radius: 0.03 } }";
    let cases = [
        Case {
            name: "jawPaper",
            selector_yaml: mouth_yaml,
            selector: mouth,
            base: &[],
            target: &[("jawOpen", 1.0)],
            falloff_yaml: "paper",
            params: paper(SINE, Refine::Hausdorff),
        },
        Case {
            name: "smileFixed",
            selector_yaml: mouth_yaml,
            selector: mouth,
            base: &[],
            target: &[("mouthSmile_L", 1.0)],
            falloff_yaml: "{ rings: { fixed: 8 }, curve: linear, refine: hausdorff }",
            params: fixed(8, &[(Shape::Linear, 1.0)], Refine::Hausdorff),
        },
        Case {
            name: "browCosine",
            selector_yaml: "{ sphere: { center: [0.03, 0.05, 0.115], radius: 0.02 } }",
            selector: Selector::Sphere { center: [0.03, 0.05, 0.115], radius: 0.02 },
            base: &[],
            target: &[("browInnerUp_L", 1.0)],
            falloff_yaml: "{ rings: paper, curve: cosine, refine: none }",
            params: paper(&[(Shape::Cosine, 1.0)], Refine::None),
        },
        Case {
            name: "leftMix",
            selector_yaml: "{ half_space: { point: [0, 0, 0], normal: [1, 0, 0] } }",
            selector: Selector::HalfSpace { point: [0.0; 3], normal: [1.0, 0.0, 0.0] },
            base: &[],
            target: &[("eyeBlink_L", 1.0), ("mouthSmile_L", 1.0)],
            falloff_yaml: "{ rings: paper, curve: { sine: 0.55, smoothstep: 0.45 }, refine: hausdorff }",
            params: paper(&[(Shape::Sine, 0.55), (Shape::Smoothstep, 0.45)], Refine::Hausdorff),
        },
        Case {
            name: "browTarget",
            selector_yaml: "{ sphere: { center: [0.03, 0.05, 0.115], radius: 0.02 } }",
            selector: Selector::Sphere { center: [0.03, 0.05, 0.115], radius: 0.02 },
            base: &[("mouthSmile_L", 1.0)],
            target: &[("browInnerUp_L", 1.0)],
            falloff_yaml: "{ rings: { fixed: 12 }, curve: smoothstep, refine: hausdorff-target }",
            params: fixed(12, &[(Shape::Smoothstep, 1.0)], Refine::HausdorffTarget),
        },
    ];
    let size = 512;
    let mask = format!("{{ of: jawPaper, texture: masks/jaw.png, size: {size}, bits: 16 }}");
    let run = run(&ict, &cases, &[(0, 1.0), (3, 0.7)], Some(&mask));
    eprintln!("ICT: {:?}", run.agreement);
    // The mouth's weights reach four materials, so the mask is one texture per material;
    // the face's has texels inside its islands and texels beyond them.
    let face = 0;
    let (inside, empty) = compare_mask(&run, 0, Some(face), "masks/jaw_M_Face.png", size);
    assert!(inside > 100_000 && empty > 0, "{inside} inside, {empty} empty");
}

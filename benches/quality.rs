//! The falloff quality table (`cargo bench --bench quality`): seam, E_T and nodes touched
//! (docs/method.md §10) of five falloffs — a hard mask, the paper without and with its
//! Hausdorff refinement, `smooth`, and `geodesic` + `smooth` — on fixed cases: four on
//! the ICT-FaceKit head when `MORPHMIX_SHARED_ASSETS` names the shared assets folder, and
//! four plus a left-only split on each bundled procedural head. Then, for each preset,
//! whether it beats paper + Hausdorff on both numbers in every row, and by how much.
//!
//! The numbers come from `build::plan`'s report, the same ones `check` prints, so the
//! table measures what users get. Output is a Markdown table, quoted in README.md and
//! docs/method.md §10. Not timed: a table, not a benchmark.

use std::path::{Path, PathBuf};

use morphmix::build::{self, RecipeSource, RegionReport};
use morphmix::gltf::{Asset, LoadOptions};
use morphmix::recipe::{parse_recipe, Format};
use morphmix::select::Textures;

/// The falloffs compared: (column title, recipe `falloff` value).
const METHODS: [(&str, &str); 5] = [
    ("hard mask", "{ rings: { fixed: 0 }, refine: none }"),
    ("paper (none)", "{ rings: paper, curve: sine, refine: none }"),
    ("paper + Hausdorff", "{ rings: paper, curve: sine, refine: hausdorff }"),
    ("smooth", "{ rings: paper, curve: { sine: 0.55, smoothstep: 0.45 }, refine: smooth, gamma: 3 }"),
    ("geodesic + smooth", "{ rings: geodesic, curve: { sine: 0.55, smoothstep: 0.45 }, refine: smooth, gamma: 3 }"),
];

/// The baseline the presets are held against, and the presets (indices into METHODS).
const BASELINE: usize = 2;
const PRESETS: [usize; 2] = [3, 4];

/// One asset's cases: (asset label, path, regions YAML, [(case label, region, base, target)]).
struct Cases {
    label: &'static str,
    path: PathBuf,
    regions: &'static str,
    cases: Vec<(&'static str, &'static str, &'static str, &'static str)>,
}

fn all_cases() -> Vec<Cases> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let head_regions = "  mouth: { sphere: { center: [0.0, -0.04, 0.085], radius: 0.035 } }
  browsMoving: { moving: { target: browInnerUp, min_relative: 0.01 } }
  left: { half_space: { point: [0, 0, 0], normal: [1, 0, 0] } }
";
    let head_cases = vec![
        ("mouth → jawOpen", "mouth", "neutral", "jawOpen"),
        ("mouth → mouthSmileLeft", "mouth", "neutral", "mouthSmileLeft"),
        ("moving ≥ 1 % D → browInnerUp", "browsMoving", "neutral", "browInnerUp"),
        ("yawn, mouth → disgust (Fig. 7)", "mouth", "yawn", "disgust"),
        ("left half → surprise", "left", "neutral", "surprise"),
    ];
    let mut out = Vec::new();
    if let Some(shared) = std::env::var_os("MORPHMIX_SHARED_ASSETS") {
        out.push(Cases {
            label: "ict",
            path: Path::new(&shared).join("ict-facekit/ict_facekit.glb"),
            regions: "  mouth: { sphere: { center: [0, -0.07, 0.11], radius: 0.03 } }
  brow: { sphere: { center: [0.03, 0.05, 0.115], radius: 0.02 } }
  left: { half_space: { point: [0, 0, 0], normal: [1, 0, 0] } }
",
            cases: vec![
                ("mouth → jawOpen", "mouth", "neutral", "jawOpen"),
                ("mouth → mouthSmile_L", "mouth", "neutral", "mouthSmile_L"),
                ("brow → browInnerUp_L", "brow", "neutral", "browInnerUp_L"),
                ("left half → eyeBlink_L + mouthSmile_L", "left", "neutral", "{ eyeBlink_L: 1, mouthSmile_L: 1 }"),
            ],
        });
    }
    for (label, file) in [("head10k", "samples/head_10k.glb"), ("head100k", "samples/head_100k.glb")] {
        out.push(Cases { label, path: root.join(file), regions: head_regions, cases: head_cases.clone() });
    }
    out
}

/// The report of every case of `cases` under one falloff, in case order.
fn measure(asset: &Asset, cases: &Cases, falloff: &str) -> Vec<RegionReport> {
    let mut text = format!("version: 1\nregions:\n{}targets:\n", cases.regions);
    for (i, (_, region, base, target)) in cases.cases.iter().enumerate() {
        text.push_str(&format!(
            "  - {{ name: case{i}, base: {base}, regions: [ {{ region: {region}, target: {target}, falloff: {falloff} }} ] }}\n"
        ));
    }
    let recipe = parse_recipe(&text, Format::Yaml, "quality.yaml").expect("recipe");
    let plan =
        build::plan(asset, RecipeSource { recipe: &recipe, name: "quality.yaml" }, &Textures::new()).expect("plan");
    plan.report.targets.into_iter().map(|mut t| t.regions.remove(0)).collect()
}

/// Four significant digits, without exponent for the sizes seen here.
fn sig4(x: f32) -> String {
    if x == 0.0 {
        return "0".to_owned();
    }
    let digits = (3 - x.abs().log10().floor() as i32).max(0) as usize;
    format!("{x:.digits$}")
}

fn main() {
    // `cargo bench` passes `--bench`; nothing else is read.
    let mut rows: Vec<(String, Vec<RegionReport>)> = Vec::new();
    for cases in all_cases() {
        let asset = Asset::load(&cases.path, &LoadOptions::default()).expect("asset");
        let per_method: Vec<Vec<RegionReport>> = METHODS.iter().map(|(_, f)| measure(&asset, &cases, f)).collect();
        for (i, (label, ..)) in cases.cases.iter().enumerate() {
            rows.push((format!("{} {label}", cases.label), per_method.iter().map(|m| m[i].clone()).collect()));
        }
    }

    println!("seam / E_T (model units) / nodes touched outside S\n");
    let titles: Vec<&str> = METHODS.iter().map(|(t, _)| *t).collect();
    println!("| case | {} |", titles.join(" | "));
    println!("|---|{}", "---|".repeat(METHODS.len()));
    for (label, reports) in &rows {
        let cells: Vec<String> =
            reports.iter().map(|r| format!("{} / {} / {}", sig4(r.seam), sig4(r.energy), r.affected)).collect();
        println!("| {label} | {} |", cells.join(" | "));
    }

    for preset in PRESETS {
        println!(
            "\n{} against {} (ratio = preset ÷ baseline; below 1 is better):\n",
            METHODS[preset].0, METHODS[BASELINE].0
        );
        println!("| case | seam ratio | E_T ratio | both lower |");
        println!("|---|---|---|---|");
        let mut failures = Vec::new();
        for (label, reports) in &rows {
            let (p, b) = (&reports[preset], &reports[BASELINE]);
            let both = p.seam < b.seam && p.energy < b.energy;
            if !both {
                failures.push(label.as_str());
            }
            let ratio = |x: f32, y: f32| if y > 0.0 { format!("{:.2}", x / y) } else { "–".to_owned() };
            println!(
                "| {label} | {} | {} | {} |",
                ratio(p.seam, b.seam),
                ratio(p.energy, b.energy),
                if both { "yes" } else { "no" }
            );
        }
        if failures.is_empty() {
            println!("\n{} beats {} on both numbers in every row.", METHODS[preset].0, METHODS[BASELINE].0);
        } else {
            println!(
                "\n{} does not beat {} on both numbers in: {}.",
                METHODS[preset].0,
                METHODS[BASELINE].0,
                failures.join("; ")
            );
        }
    }
}

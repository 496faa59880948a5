//! The falloff quality table of docs/method.md §10 and README.md: its cases, its falloffs,
//! how a row is measured and how it is written. Shared by `cargo bench --bench quality`,
//! which prints it, and `tests/it/falloff_tables.rs`, which holds the two documents'
//! copies to a fresh run, so that both say what one computation gives.
//!
//! The numbers come from `build::plan`'s report, the ones `check` prints, so the table
//! measures what users get. Not timed: a table, not a benchmark.

use std::path::{Path, PathBuf};

use morphmix::build::{self, RecipeSource, RegionReport};
use morphmix::gltf::{Asset, LoadOptions};
use morphmix::recipe::{parse_recipe, Format};
use morphmix::select::Textures;

/// The falloffs compared: (column title, recipe `falloff` value).
pub const METHODS: [(&str, &str); 5] = [
    ("hard mask", "{ rings: { fixed: 0 }, refine: none }"),
    ("paper (none)", "{ rings: paper, curve: sine, refine: none }"),
    ("paper + Hausdorff", "{ rings: paper, curve: sine, refine: hausdorff }"),
    ("smooth", "{ rings: paper, curve: { sine: 0.55, smoothstep: 0.45 }, refine: smooth, gamma: 3 }"),
    ("geodesic + smooth", "{ rings: geodesic, curve: { sine: 0.55, smoothstep: 0.45 }, refine: smooth, gamma: 3 }"),
];

/// The baseline the presets are held against (the default), and `smooth` (indices into
/// METHODS).
pub const BASELINE: usize = 2;
pub const SMOOTH: usize = 3;

/// One asset's cases: (asset label, path, regions YAML, [(case label, region, base, target)]).
pub struct Cases {
    pub label: &'static str,
    pub path: PathBuf,
    pub regions: &'static str,
    pub cases: Vec<(&'static str, &'static str, &'static str, &'static str)>,
}

impl Cases {
    /// The row labels, in table order.
    pub fn labels(&self) -> Vec<String> {
        self.cases.iter().map(|(label, ..)| format!("{} {label}", self.label)).collect()
    }
}

/// The four cases on the ICT-FaceKit head at `path`.
pub fn ict(path: PathBuf) -> Cases {
    Cases {
        label: "ict",
        path,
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
    }
}

/// Four cases and a left-only split on each bundled procedural head, under the repository
/// root `root`.
pub fn samples(root: &Path) -> Vec<Cases> {
    let regions = "  mouth: { sphere: { center: [0.0, -0.04, 0.085], radius: 0.035 } }
  browsMoving: { moving: { target: browInnerUp, min_relative: 0.01 } }
  left: { half_space: { point: [0, 0, 0], normal: [1, 0, 0] } }
";
    let cases = vec![
        ("mouth → jawOpen", "mouth", "neutral", "jawOpen"),
        ("mouth → mouthSmileLeft", "mouth", "neutral", "mouthSmileLeft"),
        ("moving ≥ 1 % D → browInnerUp", "browsMoving", "neutral", "browInnerUp"),
        ("yawn, mouth → disgust (Fig. 7)", "mouth", "yawn", "disgust"),
        ("left half → surprise", "left", "neutral", "surprise"),
    ];
    [("head10k", "samples/head_10k.glb"), ("head100k", "samples/head_100k.glb")]
        .into_iter()
        .map(|(label, file)| Cases { label, path: root.join(file), regions, cases: cases.clone() })
        .collect()
}

/// One row: its label and the report of each falloff of METHODS.
pub struct Row {
    pub label: String,
    pub reports: Vec<RegionReport>,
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

/// The rows of `cases`, every falloff measured.
pub fn rows(cases: &Cases) -> Vec<Row> {
    let asset = Asset::load(&cases.path, &LoadOptions::default()).expect("asset");
    let per_method: Vec<Vec<RegionReport>> = METHODS.iter().map(|(_, f)| measure(&asset, cases, f)).collect();
    cases
        .labels()
        .into_iter()
        .enumerate()
        .map(|(i, label)| Row { label, reports: per_method.iter().map(|m| m[i].clone()).collect() })
        .collect()
}

/// Four significant digits, without exponent for the sizes seen here.
pub fn sig4(x: f32) -> String {
    if x == 0.0 {
        return "0".to_owned();
    }
    let digits = (3 - x.abs().log10().floor() as i32).max(0) as usize;
    format!("{x:.digits$}")
}

/// docs/method.md §10's table: every falloff, seam / E_T / nodes touched outside S.
pub fn full_header() -> String {
    let titles: Vec<&str> = METHODS.iter().map(|(t, _)| *t).collect();
    format!("| case | {} |\n|---|{}\n", titles.join(" | "), "---|".repeat(METHODS.len()))
}

/// A row of [`full_header`]'s table.
pub fn full_row(row: &Row) -> String {
    let cells: Vec<String> =
        row.reports.iter().map(|r| format!("{} / {} / {}", sig4(r.seam), sig4(r.energy), r.affected)).collect();
    format!("| {} | {} |\n", row.label, cells.join(" | "))
}

/// README.md's table: the default against `smooth`, seam / E_T.
pub fn readme_header() -> String {
    "| case | paper + Hausdorff (default) | `falloff: smooth` |\n|---|---|---|\n".to_owned()
}

/// A row of [`readme_header`]'s table.
pub fn readme_row(row: &Row) -> String {
    let cell = |r: &RegionReport| format!("{} / {}", sig4(r.seam), sig4(r.energy));
    format!("| {} | {} | {} |\n", row.label, cell(&row.reports[BASELINE]), cell(&row.reports[SMOOTH]))
}

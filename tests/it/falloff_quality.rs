//! The falloff's quality numbers (seam, E_T, reach; docs/method.md §10) as `check`
//! reports them: in the text and in `--json`, on the bundled head, and (with
//! `--features shared-assets`) paper + Hausdorff's seam and E_T on the four ICT cases
//! against the plain reference implementation (`crate::reference`), and the figures
//! docs/method.md §10 quotes for them against what `check` prints.

use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::common::assets::{self, args};

fn write_recipe(dir: &Path, text: &str) -> PathBuf {
    let p = dir.join("recipe.yaml");
    std::fs::write(&p, text).unwrap();
    p
}

fn check_json(recipe: &Path, asset: &Path) -> Value {
    let out = assets::morphmix_ok(args!["check", recipe, "-i", asset, "--json"]);
    serde_json::from_str(&out).unwrap()
}

/// (seam, E_T, reach at w ≥ 0.5, reach at w > 0) of every region, in report order.
fn numbers(report: &Value) -> Vec<[f64; 4]> {
    let regions = report["targets"].as_array().unwrap().iter().flat_map(|t| t["regions"].as_array().unwrap());
    regions
        .map(|r| ["seam", "energy", "reach_half", "reach_any"].map(|k| r[k].as_f64().unwrap_or_else(|| panic!("{k}"))))
        .collect()
}

#[test]
fn check_reports_seam_energy_and_reach() {
    let dir = tempfile::tempdir().unwrap();
    let recipe = write_recipe(
        dir.path(),
        "version: 1\nregions:\n  mouth: { sphere: { center: [0.0, -0.04, 0.085], radius: 0.035 } }\ntargets:\n  - { name: hard, regions: [ { region: mouth, target: jawOpen, falloff: { rings: { fixed: 0 } } } ] }\n  - { name: soft, regions: [ { region: mouth, target: jawOpen } ] }\n",
    );
    let head = assets::root().join("samples/head_10k.glb");
    let got = numbers(&check_json(&recipe, &head));
    let [hard, soft] = [got[0], got[1]];
    // No rings: nothing outside S moves, so no energy and no reach, and the seam is the
    // hard mask's.
    assert_eq!(hard[1..], [0.0, 0.0, 0.0], "{hard:?}");
    assert!(hard[0] > 0.0, "{hard:?}");
    // The falloff spends energy to soften the seam, and reaches beyond S.
    assert!(soft[0] < hard[0], "seam {} vs hard {}", soft[0], hard[0]);
    assert!(soft[1] > 0.0 && soft[3] >= soft[2] && soft[2] > 0.0, "{soft:?}");

    let text = assets::morphmix_ok(args!["check", recipe, "-i", head]);
    let quality_lines: Vec<&str> = text.lines().filter(|l| l.trim_start().starts_with("seam ")).collect();
    assert_eq!(quality_lines.len(), 2, "{text}");
    assert!(quality_lines[1].contains("reach") && quality_lines[1].contains("% of D"), "{text}");
}

#[test]
fn build_reports_the_quality_that_check_reports() {
    // A build measures the report's figures while it writes the output; they must be
    // the ones `check` gives, on every region of every target.
    let dir = tempfile::tempdir().unwrap();
    let recipe = assets::root().join("samples/face_portable.yaml");
    let head = assets::root().join("samples/head_10k.glb");
    let checked = check_json(&recipe, &head);
    let out = dir.path().join("out.glb");
    let built: Value =
        serde_json::from_str(&assets::morphmix_ok(args!["build", recipe, "-i", head, "-o", out, "--json"])).unwrap();
    let affected = |report: &Value| -> Vec<u64> {
        let regions = report["targets"].as_array().unwrap().iter().flat_map(|t| t["regions"].as_array().unwrap());
        regions.map(|r| r["affected"].as_u64().unwrap()).collect()
    };
    let numbers_built = numbers(&built);
    assert!(numbers_built.len() > 1 && numbers_built.iter().any(|n| n[0] > 0.0 && n[3] > 0.0), "{numbers_built:?}");
    assert_eq!(numbers_built, numbers(&checked));
    assert!(affected(&built).iter().any(|&a| a > 0));
    assert_eq!(affected(&built), affected(&checked));
}

#[test]
fn a_build_that_shows_no_report_skips_its_figures_and_writes_the_same_bytes() {
    use morphmix::build::{build_file, BuildOptions};
    use morphmix::gltf::{LoadOptions, SaveOptions};
    let dir = tempfile::tempdir().unwrap();
    let recipe = assets::root().join("samples/face_portable.yaml");
    let head = assets::root().join("samples/head_10k.glb");
    let build = |skip_quality: bool, out: &Path| -> Value {
        let options = BuildOptions { skip_quality, ..BuildOptions::default() };
        let report = build_file(&recipe, &head, out, &options, &LoadOptions::default(), &SaveOptions::default())
            .unwrap_or_else(|e| panic!("{e}"));
        serde_json::to_value(&report).unwrap()
    };
    let (measured_out, skipped_out) = (dir.path().join("measured.glb"), dir.path().join("skipped.glb"));
    let (measured, skipped) = (build(false, &measured_out), build(true, &skipped_out));
    assert_eq!(std::fs::read(&measured_out).unwrap(), std::fs::read(&skipped_out).unwrap());
    assert!(numbers(&measured).iter().any(|n| n[0] > 0.0 && n[2] > 0.0), "{:?}", numbers(&measured));
    assert!(numbers(&skipped).iter().all(|n| n[0] == 0.0 && n[2] == 0.0 && n[3] == 0.0), "{:?}", numbers(&skipped));
    // The command measures them when it shows them: with -v (and --json, above).
    let shown = assets::morphmix_cmd(args!["build", "-v", recipe, "-i", head, "-o", dir.path().join("v.glb")])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&shown.stderr);
    assert!(text.contains("  seam 0.") && !text.contains("seam 0.0000 "), "{text}");
}

#[cfg(feature = "shared-assets")]
mod shared {
    use super::*;

    /// The four ICT cases, with the falloff left at its defaults.
    pub(crate) const ICT_CASES: &str = "version: 1
regions:
  mouth: { sphere: { center: [0, -0.07, 0.11], radius: 0.03 } }
  brow: { sphere: { center: [0.03, 0.05, 0.115], radius: 0.02 } }
  left: { half_space: { point: [0, 0, 0], normal: [1, 0, 0] } }
targets:
  - { name: jaw, regions: [ { region: mouth, target: jawOpen, falloff: FALLOFF } ] }
  - { name: smile, regions: [ { region: mouth, target: mouthSmile_L, falloff: FALLOFF } ] }
  - { name: brow, regions: [ { region: brow, target: browInnerUp_L, falloff: FALLOFF } ] }
  - { name: half, regions: [ { region: left, target: { eyeBlink_L: 1, mouthSmile_L: 1 }, falloff: FALLOFF } ] }
";

    #[test]
    fn paper_and_hausdorff_on_ict_match_the_reference_and_the_quoted_figures() {
        use crate::falloff_oracle::SEAM_TOLERANCE;
        use crate::reference::falloff::{diameter_of, falloff, select, Params, Refine, Rings, Selector, Shape};

        let dir = tempfile::tempdir().unwrap();
        let falloff_yaml = "{ rings: paper, curve: sine, refine: hausdorff }";
        let recipe = write_recipe(dir.path(), &ICT_CASES.replace("FALLOFF", falloff_yaml));
        let ict = assets::shared("ict-facekit/ict_facekit.glb");
        let got = numbers(&check_json(&recipe, &ict));

        // ICT_CASES as the reference reads them.
        let mesh = crate::reference::mesh_of(&ict);
        let mouth = Selector::Sphere { center: [0.0, -0.07, 0.11], radius: 0.03 };
        let cases = [
            (mouth, vec!["jawOpen"]),
            (mouth, vec!["mouthSmile_L"]),
            (Selector::Sphere { center: [0.03, 0.05, 0.115], radius: 0.02 }, vec!["browInnerUp_L"]),
            (Selector::HalfSpace { point: [0.0; 3], normal: [1.0, 0.0, 0.0] }, vec!["eyeBlink_L", "mouthSmile_L"]),
        ];
        let params = Params { rings: Rings::Paper, curve: vec![(Shape::Sine, 1.0)], refine: Refine::Hausdorff };
        let neutral = Vec::new();
        let big_d = diameter_of(&mesh, &neutral);
        for (i, (selector, targets)) in cases.iter().enumerate() {
            let target: Vec<(usize, f64)> = targets.iter().map(|t| (mesh.target(t), 1.0)).collect();
            let want = falloff(&mesh, &select(&mesh, selector), &neutral, big_d, &target, &params);
            let (seam, energy) = (got[i][0], got[i][1]);
            // The tolerances of falloff_oracle, which compares the weights themselves.
            let seam_allowed = SEAM_TOLERANCE.0 * want.seam + SEAM_TOLERANCE.1;
            assert!((seam - want.seam).abs() <= seam_allowed, "case {i}: seam {seam} vs the reference's {}", want.seam);
            let energy_allowed = 1e-5 * want.energy + want.affected as f64 * big_d * f32::EPSILON as f64;
            assert!(
                (energy - want.energy).abs() <= energy_allowed,
                "case {i}: E_T {energy} vs the reference's {}",
                want.energy
            );
        }

        // §10 quotes (seam, E_T) of each case to some decimals: they must be these
        // figures, rounded so.
        let method = std::fs::read_to_string(assets::root().join("docs/method.md")).unwrap();
        let text: String = method.split_whitespace().collect::<Vec<_>>().join(" ");
        let from = "On the ICT head, paper + Hausdorff gives seam / E_T = ";
        let sentence = text.split(from).nth(1).and_then(|t| t.split(", which a test holds").next());
        let sentence = sentence.unwrap_or_else(|| panic!("docs/method.md §10 no longer says `{from}…`"));
        let quoted: Vec<(&str, &str)> = sentence
            .match_indices(" / ")
            .map(|(at, _)| {
                let before = sentence[..at].rsplit([' ', '(']).next().unwrap();
                let after = sentence[at + 3..].split([' ', ',', ')']).next().unwrap();
                (before, after)
            })
            .collect();
        assert_eq!(quoted.len(), got.len(), "§10 quotes one seam / E_T per case: {sentence}");
        for (i, ((seam, energy), g)) in quoted.iter().zip(&got).enumerate() {
            let rounded = |x: f64, like: &str| format!("{x:.*}", like.split('.').nth(1).map_or(0, str::len));
            assert_eq!(
                (rounded(g[0], seam), rounded(g[1], energy)),
                (seam.to_string(), energy.to_string()),
                "case {i}: docs/method.md §10 quotes {seam} / {energy}, check prints {} / {}",
                g[0],
                g[1]
            );
        }
    }

    #[test]
    fn smooth_lowers_seam_and_energy_on_every_ict_case() {
        let dir = tempfile::tempdir().unwrap();
        let ict = assets::shared("ict-facekit/ict_facekit.glb");
        let run = |falloff: &str| {
            let recipe = write_recipe(dir.path(), &ICT_CASES.replace("FALLOFF", falloff));
            numbers(&check_json(&recipe, &ict))
        };
        let paper = run("{ rings: paper, curve: sine, refine: hausdorff }");
        let smooth = run("{ rings: paper, curve: { sine: 0.55, smoothstep: 0.45 }, refine: smooth, gamma: 3 }");
        for (i, (p, s)) in paper.iter().zip(&smooth).enumerate() {
            assert!(s[0] < p[0], "case {i}: seam {} vs paper {}", s[0], p[0]);
            assert!(s[1] < p[1], "case {i}: E_T {} vs paper {}", s[1], p[1]);
        }
    }
}

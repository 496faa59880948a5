//! The viewer in the system Chromium (headless, WebGL2 on SwiftShader), by
//! `tools/serve-check.mjs`: the page loads without console output, is not blank, a new
//! target's slider moves the face and not the background, a save shows, a
//! broken recipe shows its error and keeps the image, the engine-side masked blend at
//! weight 1 matches the baked target (at most 0.2 % of a panel's pixels off by more than
//! 8/255), so does the blend from the baked UV mask texture of `brows_and_mouth.yaml`
//! (at most 1 %), the heat map and hard mask change the picture, and the page draws
//! nothing while idle but plays the asset's weight animation on "play", and a target of
//! six regions blends on the GPU as baked (the 0.2 % bound again). The script's
//! figures are printed. Its screenshot (base · target · result with the heat map) is
//! checked to show the viewer; with `MORPHMIX_BLESS=1` it replaces `docs/images/serve.png`.

use std::process::Command;

use crate::common::assets::root;
use crate::common::browser;

#[test]
fn the_viewer_in_chromium() {
    if browser::missing() {
        return;
    }
    let dir = tempfile::tempdir().expect("tempdir");
    let recipe = dir.path().join("scream.yaml");
    std::fs::copy(root().join("samples/scream.yaml"), &recipe).expect("copy the recipe");
    let textured = dir.path().join("brows_and_mouth.yaml");
    std::fs::copy(root().join("samples/brows_and_mouth.yaml"), &textured).expect("copy the recipe");
    // Six overlapping regions of one target, more than the vertex attributes an engine
    // has to spare for masks and steps: the blend reads them from data textures.
    let many = dir.path().join("six.yaml");
    std::fs::write(&many, SIX_REGIONS).expect("write the recipe");
    let bless = std::env::var("MORPHMIX_BLESS").is_ok_and(|v| v == "1");
    let screenshot = if bless { root().join("docs/images/serve.png") } else { dir.path().join("serve.png") };
    let out = Command::new("node")
        .arg(root().join("tools/serve-check.mjs"))
        .arg("--morphmix")
        .arg(env!("CARGO_BIN_EXE_morphmix"))
        .arg("--recipe")
        .arg(&recipe)
        .arg("--asset")
        .arg(root().join("samples/head_10k.glb"))
        .arg("--screenshot")
        .arg(&screenshot)
        .arg("--texture-recipe")
        .arg(&textured)
        .arg("--many-recipe")
        .arg(&many)
        .arg("--chromium")
        .arg(browser::chromium())
        .current_dir(root())
        .output()
        .expect("run node");
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    println!("{stdout}");
    assert!(out.status.success(), "tools/serve-check.mjs failed ({}):\n{stdout}\n{stderr}", out.status);
    let report: serde_json::Value = serde_json::from_str(stdout.trim()).expect("one JSON line");
    assert_eq!(report["failures"], serde_json::json!([]), "{report}");
    assert_eq!(report["console"], serde_json::json!([]), "{report}");
    assert_eq!(report["figures"]["texture"]["target"], "browsUpSmile", "{report}");
    assert_eq!(report["figures"]["animation"]["offered"], 1, "{report}");
    assert_eq!(report["figures"]["manyRegions"]["regions"], 6, "{report}");
    let shown = shows_the_viewer(&screenshot);
    println!("screenshot: {shown:?}");
}

/// What [`shows_the_viewer`] measured in each of the three panels.
#[derive(Debug)]
struct Panel {
    /// Share of the panel's pixels (below the titles) that are not the background.
    head: f64,
    /// Where the head's pixels are, on average, across the panel (0 left, 1 right).
    centre: f64,
    /// Shares of the head's pixels that are heat-map blue, and grey.
    blue: f64,
    grey: f64,
    /// Mean rows of the blue and of the grey pixels.
    blue_row: f64,
    grey_row: f64,
    /// Share of the head's pixels that differ from the base panel's.
    differs_from_base: f64,
}

/// Checks that the screenshot `tools/serve-check.mjs` took in "base · target · result"
/// with the heat map shows that: the page's side panel, and three heads on the canvas,
/// each centred in its third, grey with the weights in blue below, the target's and the
/// result's unlike the base's. The bounds are set around what the page shows at
/// 1280 × 720 (measured figures in the comments), with room for another renderer's
/// rounding but not for a missing, misplaced or unshaded panel.
fn shows_the_viewer(path: &std::path::Path) -> Vec<Panel> {
    let img = image::open(path).expect("the screenshot is an image").to_rgb8();
    assert_eq!(img.dimensions(), (1280, 720), "the script's viewport");
    // `#side { width: 280px }` in web/style.css; the canvas fills the rest, and the
    // viewer splits it into thirds as `render` in web/viewer.js does. The titles sit in
    // the top 32 rows.
    let (side, title) = (280u32, 32u32);
    let rgb = |x: u32, y: u32| img.get_pixel(x, y).0.map(i32::from);
    let side_colour = (0..720).flat_map(|y| (0..side).map(move |x| (x, y))).filter(|&(x, y)| rgb(x, y) == [37, 40, 45]);
    // Measured 0.82: the rest is text and controls. A page without its stylesheet is white.
    let side_share = side_colour.count() as f64 / f64::from(side * 720);
    assert!(side_share > 0.5, "the side panel is not the page's ({side_share:.3} of it is #25282d)");
    let background = |[r, g, b]: [i32; 3]| (r - 29).abs() <= 1 && (g - 31).abs() <= 1 && (b - 35).abs() <= 1;
    let width = 1280 - side;
    let x0 = |p: u32| side + (f64::from(p * width) / 3.0).round() as u32;
    let panel_width = (0..3).map(|p| x0(p + 1) - x0(p)).min().unwrap_or(0);
    let mut panels = Vec::new();
    for p in 0..3 {
        let (mut head, mut blue, mut grey, mut differ) = (0u32, 0u32, 0u32, 0u32);
        let (mut sum_x, mut blue_rows, mut grey_rows) = (0.0, 0.0, 0.0);
        for y in title..720 {
            for x in 0..panel_width {
                let c = rgb(x0(p) + x, y);
                if background(c) {
                    continue;
                }
                head += 1;
                sum_x += f64::from(x);
                let [r, g, b] = c;
                // The heat map's blue (40, 90, 230)·light, and the unweighted grey 0.7·light.
                if b > r + 40 {
                    blue += 1;
                    blue_rows += f64::from(y);
                } else if (r - g).abs() <= 8 && (g - b).abs() <= 8 && r > 50 {
                    grey += 1;
                    grey_rows += f64::from(y);
                }
                let base = rgb(x0(0) + x, y);
                differ += u32::from((0..3).any(|k| (c[k] - base[k]).abs() > 8));
            }
        }
        let head_f = f64::from(head.max(1));
        panels.push(Panel {
            head: f64::from(head) / f64::from(panel_width * (720 - title)),
            centre: sum_x / head_f / f64::from(panel_width),
            blue: f64::from(blue) / head_f,
            grey: f64::from(grey) / head_f,
            blue_row: blue_rows / f64::from(blue.max(1)),
            grey_row: grey_rows / f64::from(grey.max(1)),
            differs_from_base: f64::from(differ) / head_f,
        });
    }
    for (p, panel) in panels.iter().enumerate() {
        let what = format!("panel {p} of the screenshot: {panel:?}");
        // Measured 0.33–0.35: the camera frames the whole head. Under 0.15 the head is
        // missing, cut off or drawn at under 2/3 of its size; over 0.6 the panel is not a
        // head on the background.
        assert!((0.15..0.6).contains(&panel.head), "{what}");
        // Measured 0.50: centred in its own third, which a wrong viewport is not.
        assert!((0.4..0.6).contains(&panel.centre), "{what}");
        // Measured 0.42–0.45 blue (the scream's mouth region and its falloff) and 0.51–
        // 0.54 grey (crown, brows, eyes): a heat map of no weight, or of weight
        // everywhere, fails; so does an unlit head (no grey above 50).
        assert!((0.15..0.75).contains(&panel.blue) && panel.grey > 0.25, "{what}");
        // The mouth region lies below the crown (rows grow downwards): measured about 160
        // rows apart.
        assert!(panel.blue_row > panel.grey_row + 40.0, "{what}");
    }
    // Measured 0.26 and 0.18 of the heads' pixels: the target and the result show the
    // scream, the base does not; a fifth of that is still far more than the few pixels
    // of a panel one column wider.
    for p in [1, 2] {
        assert!(panels[p].differs_from_base > 0.05, "panel {p} looks like the base: {:?}", panels[p]);
    }
    panels
}

// Around the jaw, where the sources move most, so that each region's share of the
// picture is large: a blend that dropped one would show.
const SIX_REGIONS: &str = "version: 1
regions:
  chin: { sphere: { center: [0, -0.075, 0.09], radius: 0.03 } }
  jawLeft: { sphere: { center: [0.04, -0.07, 0.06], radius: 0.03 } }
  jawRight: { sphere: { center: [-0.04, -0.07, 0.06], radius: 0.03 } }
  mouthLeft: { sphere: { center: [0.025, -0.045, 0.09], radius: 0.025 } }
  mouthRight: { sphere: { center: [-0.025, -0.045, 0.09], radius: 0.025 } }
  lips: { sphere: { center: [0, -0.05, 0.1], radius: 0.025 } }
targets:
  - name: sixWays
    regions:
      - { region: chin, target: yawn }
      - { region: jawLeft, target: jawOpen }
      - { region: jawRight, target: jawOpen, strength: 0.7 }
      - { region: mouthLeft, target: surprise }
      - { region: mouthRight, target: yawn, strength: 0.5 }
      - { region: lips, target: surprise, strength: 0.8 }
";

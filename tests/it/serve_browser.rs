//! The viewer in the system Chromium (headless, WebGL2 on SwiftShader), by
//! `tools/serve-check.mjs`: the page loads without console output, is not blank, a new
//! target's slider moves the face and not the background, a save shows within 2 s, a
//! broken recipe shows its error and keeps the image, the engine-side masked blend at
//! weight 1 matches the baked target (at most 0.2 % of a panel's pixels off by more than
//! 8/255), so does the blend from the baked UV mask texture of `brows_and_mouth.yaml`
//! (at most 1 %), the heat map and hard mask change the picture, and the page draws
//! nothing while idle but plays the asset's weight animation on "play", and a target of
//! six regions blends on the GPU as baked (the 0.2 % bound again). The script's
//! figures are printed. With `MORPHMIX_BLESS=1` its screenshot replaces `docs/images/serve.png`.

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
    let png = std::fs::read(&screenshot).expect("the screenshot");
    assert_eq!(&png[1..4], b"PNG");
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

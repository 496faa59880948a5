//! Mask textures per material (`per: material`): one texture per material that carries
//! the regions, named after it, embedded per material with `embed: true`, and the
//! default when the regions reach primitives of more than one material. On the ICT head
//! (12 materials whose UV layouts overlap on one square) each material's texture,
//! sampled at its own primitives' UVs, gives those primitives' vertex weights.

use std::path::Path;

use crate::common::assets::{self, args};
use crate::common::validator;

fn build(dir: &Path, asset: &Path, recipe: &str) -> std::path::PathBuf {
    let recipe_path = dir.join("recipe.yaml");
    std::fs::write(&recipe_path, recipe).unwrap();
    let out = dir.join("out/out.glb");
    assets::morphmix_ok(args!["build", recipe_path, "-i", asset, "-o", out]);
    out
}

#[test]
fn per_material_textures_are_named_after_their_materials() {
    let head = assets::root().join("samples/head_10k.glb");
    // The whole upper face: skin, and both eyes (material "eye").
    let region = "regions:\n  upper: { box: { min: [-0.1, 0.0, 0.0], max: [0.1, 0.1, 0.2] } }\ntargets:\n  - { name: up, regions: [ { region: upper, target: browInnerUp } ] }\n";
    for (per, expected) in [
        ("", vec!["face_eye.png", "face_skin.png"]),
        ("per: material, ", vec!["face_eye.png", "face_skin.png"]),
        ("per: mesh, ", vec!["face.png"]),
    ] {
        let dir = tempfile::tempdir().unwrap();
        let recipe = format!("version: 1\n{region}masks:\n  - {{ of: up, {per}texture: masks/face.png, size: 256 }}\n");
        let out = build(dir.path(), &head, &recipe);
        let mut files: Vec<String> = std::fs::read_dir(out.parent().unwrap().join("masks"))
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        files.sort();
        assert_eq!(files, expected, "per {per:?}");
        validator::assert_valid(&[&out]);
    }
    // A region on the skin alone keeps one texture under its own name, as before.
    let dir = tempfile::tempdir().unwrap();
    let recipe = "version: 1\nregions:\n  brows: { all_of: [ { box: { min: [-0.06, 0.02, 0.06], max: [0.06, 0.065, 0.12] } }, { material: skin } ] }\ntargets:\n  - { name: up, regions: [ { region: brows, target: browInnerUp } ] }\nmasks:\n  - { of: up, texture: masks/face.png, size: 256 }\n";
    let out = build(dir.path(), &head, recipe);
    assert!(out.parent().unwrap().join("masks/face.png").is_file());
}

#[test]
fn check_says_when_uv_islands_of_different_materials_overlap() {
    let head = assets::root().join("samples/head_10k.glb");
    let dir = tempfile::tempdir().unwrap();
    let recipe = dir.path().join("recipe.yaml");
    std::fs::write(&recipe, "version: 1\nregions:\n  mouth: { sphere: { center: [0.0, -0.045, 0.09], radius: 0.03 } }\ntargets:\n  - { name: m, regions: [ { region: mouth, target: jawOpen } ] }\nmasks:\n  - { of: m, texture: masks/m.png }\n").unwrap();
    let out = assets::morphmix(args!["check", recipe, "-i", head]);
    // The report (warnings included) is check's output.
    let stderr = String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("UV islands (TEXCOORD_0) of different materials overlap: skin and eye"), "{stderr}");
    eprintln!("{}", stderr.trim());
}

#[cfg(feature = "shared-assets")]
mod ict {
    use super::*;
    use morphmix::gltf::{accessor, Asset, LoadOptions};
    use serde_json::Value;

    /// Bilinear sample of a grey (8- or 16-bit) image at glTF UV (u, v), wrapping: texel
    /// (x, y) has its centre at ((x + 0.5)/W, (y + 0.5)/H), rows top first.
    fn sample(image: &image::ImageBuffer<image::Luma<u16>, Vec<u16>>, u: f32, v: f32) -> f32 {
        let (w, h) = (image.width() as i64, image.height() as i64);
        let x = u as f64 * w as f64 - 0.5;
        let y = v as f64 * h as f64 - 0.5;
        let (x0, y0) = (x.floor(), y.floor());
        let (fx, fy) = (x - x0, y - y0);
        let at =
            |xi: i64, yi: i64| image.get_pixel(xi.rem_euclid(w) as u32, yi.rem_euclid(h) as u32).0[0] as f64 / 65535.0;
        let (x0, y0) = (x0 as i64, y0 as i64);
        let top = at(x0, y0) * (1.0 - fx) + at(x0 + 1, y0) * fx;
        let bottom = at(x0, y0 + 1) * (1.0 - fx) + at(x0 + 1, y0 + 1) * fx;
        (top * (1.0 - fy) + bottom * fy) as f32
    }

    /// The image of texture `texture` embedded in `asset`, as 16-bit grey.
    fn embedded_image(asset: &Asset, texture: usize) -> image::ImageBuffer<image::Luma<u16>, Vec<u16>> {
        let json = asset.json();
        let source = json["textures"][texture]["source"].as_u64().unwrap() as usize;
        let view = &json["bufferViews"][json["images"][source]["bufferView"].as_u64().unwrap() as usize];
        let offset = view.get("byteOffset").and_then(Value::as_u64).unwrap_or(0) as usize;
        let len = view["byteLength"].as_u64().unwrap() as usize;
        let bytes = asset.buffers()[0].get(offset..offset + len).expect("the view lies in the buffer");
        image::load_from_memory(bytes).unwrap().to_luma16()
    }

    /// For every primitive whose material has a texture in `morphmixMasks[key]`, the
    /// absolute differences between the texture sampled at the vertex UVs and the vertex
    /// weights of attribute `attribute`. Returns (errors, materials with a texture).
    fn errors_per_vertex(asset: &Asset, key: &str, attribute: &str) -> (Vec<f32>, usize) {
        let json = asset.json();
        let entries =
            json["meshes"][0]["extras"]["morphmixMasks"][key].as_array().expect("a per-material list").clone();
        let mut errors = Vec::new();
        for (p, prim) in json["meshes"][0]["primitives"].as_array().unwrap().iter().enumerate() {
            let material = prim.get("material").and_then(Value::as_u64);
            let Some(entry) = entries.iter().find(|e| e["material"].as_u64() == material) else { continue };
            let image = embedded_image(asset, entry["texture"].as_u64().unwrap() as usize);
            let uv_index = prim["attributes"]["TEXCOORD_0"].as_u64().unwrap() as usize;
            let w_index = prim["attributes"][attribute].as_u64().unwrap() as usize;
            let (_, uvs) = accessor::read_f32(asset, uv_index, &format!("/meshes/0/primitives/{p}")).unwrap();
            let (_, weights) = accessor::read_f32(asset, w_index, &format!("/meshes/0/primitives/{p}")).unwrap();
            for (uv, w) in uvs.chunks_exact(2).zip(&weights) {
                errors.push((sample(&image, uv[0], uv[1]) - w).abs());
            }
        }
        (errors, entries.len())
    }

    fn percentile(mut values: Vec<f32>, q: f64) -> f32 {
        values.sort_by(f32::total_cmp);
        values[((values.len() - 1) as f64 * q).round() as usize]
    }

    #[test]
    fn ict_per_material_masks_give_each_primitive_its_own_weights() {
        let ict = assets::shared("ict-facekit/ict_facekit.glb");
        let dir = tempfile::tempdir().unwrap();
        // The interop recipe's jaw region, which reaches the face, the gums and tongue and
        // the teeth; the default must be per material.
        let recipe = "version: 1\nregions:\n  jaw: { moving: { target: jawOpen, min_relative: 0.05 } }\ntargets:\n  - { name: jawOpenMasked, regions: [ { region: jaw, target: jawOpen } ] }\nmasks:\n  - { of: jawOpenMasked, attribute: float, texture: masks/jaw.png, size: 2048, embed: true }\n";
        let out = build(dir.path(), &ict, recipe);
        let asset = Asset::load(&out, &LoadOptions::default()).unwrap();
        let (errors, materials) = errors_per_vertex(&asset, "jawOpenMasked/jaw", "_MASK_jawOpenMasked_jaw");
        assert!(materials > 1, "the jaw region should reach several materials, got {materials}");
        let p99 = percentile(errors.clone(), 0.99);
        let max = percentile(errors.clone(), 1.0);
        eprintln!(
            "ICT per-material masks: {materials} textures, {} vertices sampled, p50 {:.5}, p99 {:.5} ({:.2}/255), max {:.4}",
            errors.len(),
            percentile(errors.clone(), 0.5),
            p99,
            p99 * 255.0,
            max
        );
        assert!(p99 <= 2.0 / 255.0, "p99 error {p99} > 2/255");
        validator::assert_valid(&[&out]);
    }
}

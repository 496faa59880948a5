//! File input beside the glTF asset: recipe files and the mask textures of `texture`
//! selectors. (The asset itself is read by [`crate::gltf`].)

use std::path::{Path, PathBuf};

use crate::error::{Error, ErrorKind, Result};
use crate::recipe::{self, Format, Recipe, Selector};
use crate::select::{MaskImage, Textures};
use crate::timings::{self, Phase};

/// Reads and parses a recipe file (YAML or JSON by its extension or content).
pub fn read_recipe(path: &Path) -> Result<Recipe> {
    let read = timings::span(Phase::Read);
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, "read the recipe", e))?;
    drop(read);
    let text = String::from_utf8(bytes).map_err(|e| {
        Error::new(ErrorKind::Recipe, format!("the recipe is not UTF-8 text (byte {})", e.utf8_error().valid_up_to()))
            .in_file(path)
    })?;
    let name = path.to_string_lossy();
    Ok(recipe::parse_recipe(&text, Format::from_file_name(&name), &name)?)
}

fn collect_textures<'a>(selector: &'a Selector, out: &mut Vec<&'a str>) {
    if let Selector::Texture(t) = selector {
        out.push(&t.path.value);
    }
    for child in selector.children() {
        collect_textures(child, out);
    }
}

/// Loads every PNG that the recipe's `texture` selectors name, relative to the
/// recipe's folder.
pub fn load_textures(recipe: &Recipe, recipe_dir: &Path) -> Result<Textures> {
    let mut paths = Vec::new();
    for region in recipe.regions.iter() {
        collect_textures(&region.selector, &mut paths);
    }
    for entry in &recipe.targets.value {
        for r in &entry.regions.value {
            if let recipe::RegionSource::Inline(s) = &r.region.value {
                collect_textures(s, &mut paths);
            }
        }
    }
    let mut textures = Textures::new();
    for p in paths {
        if textures.contains_key(p) {
            continue;
        }
        let full: PathBuf = recipe_dir.join(p);
        textures.insert(p.to_owned(), read_mask_png(&full)?);
    }
    Ok(textures)
}

/// Decodes a PNG into a [`MaskImage`] (8- or 16-bit, grey or colour) with values in [0, 1].
pub fn read_mask_png(path: &Path) -> Result<MaskImage> {
    let read = timings::span(Phase::Read);
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, "read the mask texture", e))?;
    drop(read);
    let image = image::load_from_memory_with_format(&bytes, image::ImageFormat::Png)
        .map_err(|e| Error::new(ErrorKind::Recipe, format!("cannot decode the PNG: {e}")).in_file(path))?;
    let (width, height) = (image.width(), image.height());
    let channels = image.color().channel_count();
    let data: Vec<f32> = match channels {
        1 => image.to_luma32f().into_raw(),
        2 => image.to_luma_alpha32f().into_raw(),
        3 => image.to_rgb32f().into_raw(),
        _ => image.to_rgba32f().into_raw(),
    };
    Ok(MaskImage { width, height, channels: channels.clamp(1, 4), data })
}

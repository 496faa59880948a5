//! File input beside the glTF asset: recipe files and the mask textures of `texture`
//! selectors. (The asset itself is read by [`crate::gltf`].)
//!
//! Mask textures follow the asset's rules for the files it names: a path stays inside
//! the recipe's folder (by its text, and by opening it from the folder without following
//! a symlink out) unless outside paths are allowed, only regular files are read, and
//! never more than the image cap.

use std::path::{Path, PathBuf};

use crate::error::{Error, ErrorKind, Result};
use crate::gltf::{uri, LoadOptions};
use crate::recipe::{self, Format, Recipe, Selector};
use crate::select::{MaskImage, Textures};
use crate::timings::{self, Phase};

/// Reads a recipe or manifest file (`what`: "the recipe"; `kind`: its errors' kind) as
/// an asset is read: a regular file only (a FIFO, a device or a folder is refused, and
/// opening cannot block), at most [`recipe::MAX_RECIPE_BYTES`].
pub fn read_text_file(path: &Path, what: &str, kind: ErrorKind) -> Result<Vec<u8>> {
    let (file, len) = uri::open_regular(path, what)?;
    let cap = recipe::MAX_RECIPE_BYTES as u64;
    if len > cap {
        return Err(Error::new(kind, format!("{what} is {len} bytes, more than the {cap} this reads"))
            .in_file(path)
            .hint("is this the right file? Recipes and manifests are text of a few kilobytes"));
    }
    let bytes = uri::read_from(&file, path, len, what)?;
    uri::expect_end(&file, path, what)?;
    Ok(bytes)
}

/// Reads and parses a recipe file (YAML or JSON by its extension or content).
pub fn read_recipe(path: &Path) -> Result<Recipe> {
    let read = timings::span(Phase::Read);
    let bytes = read_text_file(path, "the recipe", ErrorKind::Recipe)?;
    drop(read);
    let text = String::from_utf8(bytes).map_err(|e| {
        Error::new(ErrorKind::Recipe, format!("the recipe is not UTF-8 text (byte {})", e.utf8_error().valid_up_to()))
            .in_file(path)
    })?;
    let name = path.to_string_lossy();
    Ok(recipe::parse_recipe(&text, Format::from_file_name(&name), &name)?)
}

fn collect_textures<'a>(selector: &'a Selector, out: &mut Vec<&'a recipe::Located<String>>) {
    if let Selector::Texture(t) = selector {
        out.push(&t.path);
    }
    for child in selector.children() {
        collect_textures(child, out);
    }
}

fn texture_selector_paths(recipe: &Recipe) -> Vec<&recipe::Located<String>> {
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
    paths
}

/// The painted mask files the recipe's `texture` selectors name, as written (relative to
/// the recipe's folder): what `morphmix serve` watches beside the recipe.
pub fn texture_paths(recipe: &Recipe) -> Vec<PathBuf> {
    texture_selector_paths(recipe).into_iter().map(|p| PathBuf::from(&p.value)).collect()
}

/// The files a build of `recipe` (read from `recipe_path`) reads besides the asset: the
/// recipe and the painted masks its `texture` selectors name, each with what it is.
pub fn recipe_files(recipe_path: &Path, recipe: &Recipe) -> Vec<(PathBuf, String)> {
    let dir = recipe_path.parent().unwrap_or(Path::new("."));
    let mut files = vec![(recipe_path.to_path_buf(), "the recipe".to_owned())];
    files.extend(texture_paths(recipe).into_iter().map(|p| (dir.join(p), "a painted mask of the recipe".to_owned())));
    files
}

/// Loads every PNG that the recipe's `texture` selectors name, relative to the
/// recipe's folder, with the default [`LoadOptions`].
pub fn load_textures(recipe: &Recipe, recipe_dir: &Path) -> Result<Textures> {
    load_textures_with(recipe, recipe_dir, &LoadOptions::default())
}

/// Like [`load_textures`], with the options' folder rule and image cap.
pub fn load_textures_with(recipe: &Recipe, recipe_dir: &Path, options: &LoadOptions) -> Result<Textures> {
    let paths = texture_selector_paths(recipe);
    let mut textures = Textures::new();
    let jail = uri::Jail::new(recipe_dir, options.allow_outside_uris);
    for located in paths {
        let p = located.value.as_str();
        if textures.contains_key(p) {
            continue;
        }
        // Errors point at the selector's `path:` in the recipe.
        // (Not for errors that already name the PNG as their file.)
        let at = |e: Error| match located.position {
            Some(pos) if e.file().is_none() => e.at_line_column(pos.line, pos.column),
            _ => e,
        };
        let rel = Path::new(p);
        if !options.allow_outside_uris && uri::escapes(rel) {
            return Err(at(Error::new(
                ErrorKind::Unsupported,
                format!("the mask texture {p:?} lies outside the recipe's folder"),
            )
            .hint("keep painted masks beside the recipe, or pass --allow-outside-uris if you trust this recipe")));
        }
        let read = timings::span(Phase::Read);
        let limit = uri::ReadLimit::AtMost(options.max_image_bytes, "--max-image-bytes");
        let file = jail.open(rel, "path", "the mask texture").map_err(at)?;
        let bytes = file.read(limit, "the mask texture").map_err(at)?;
        drop(read);
        textures.insert(p.to_owned(), decode_mask_png(&bytes, &file.path).map_err(at)?);
    }
    Ok(textures)
}

/// Decodes a PNG into a [`MaskImage`] (8- or 16-bit, grey or colour) with values in [0, 1].
pub fn read_mask_png(path: &Path) -> Result<MaskImage> {
    read_mask_png_with(path, LoadOptions::default().max_image_bytes)
}

/// Like [`read_mask_png`], reading at most `max_bytes` of a regular file.
pub fn read_mask_png_with(path: &Path, max_bytes: u64) -> Result<MaskImage> {
    let read = timings::span(Phase::Read);
    let limit = uri::ReadLimit::AtMost(max_bytes, "--max-image-bytes");
    let bytes = uri::read_regular(path, limit, "the mask texture")?;
    drop(read);
    decode_mask_png(&bytes, path)
}

/// Decodes the bytes of the PNG at `path` (which names it in errors).
fn decode_mask_png(bytes: &[u8], path: &Path) -> Result<MaskImage> {
    let image = image::load_from_memory_with_format(bytes, image::ImageFormat::Png)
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

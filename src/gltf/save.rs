//! Saving an [`Asset`] as `.glb` or `.gltf`, chosen by the output's extension.
//!
//! * GLB output: one BIN chunk. A GLB input with a single buffer keeps its BIN bytes
//!   as they were, with appended bytes after them. Otherwise every buffer is merged into
//!   the BIN chunk (bufferViews re-pointed) and external or data-URI images are moved
//!   into bufferViews, so the file stands alone.
//! * glTF output: a GLB's BIN chunk, and any buffer that appends changed, are written as
//!   `<output stem>.bin` files; untouched external buffers and images are copied beside
//!   the output under their own URIs; data URIs stay inside the JSON.
//!
//! Every file is written to a temporary name in the output's folder and renamed into
//! place only when all of them are complete, so a failure leaves no partial output.
//! The input is never overwritten unless the caller allows it.

use std::borrow::Cow;
use std::io::Write;
use std::path::{Path, PathBuf};

use serde_json::{json, Value};

use crate::error::{Error, ErrorKind, Result};
use crate::gltf::asset::{Buffer, BufferOrigin, Container};
use crate::gltf::{glb, uri, Asset};
use crate::identity;
use crate::timings::{self, Phase};

/// Options for [`save`].
#[derive(Debug, Clone, Default)]
pub struct SaveOptions {
    /// Allow writing over the file the asset was loaded from (`--in-place`).
    pub overwrite_input: bool,
    /// Create the output's folder (and its parents) when it does not exist, as build
    /// systems expect of a build step; otherwise a missing folder is an error.
    pub create_dirs: bool,
    /// Flush every file to disk before it is renamed into place, so that the output
    /// survives a power cut too. Off by default: the rename alone already keeps readers
    /// and failures from ever seeing a partial file, and the flush costs about as long
    /// as writing the bytes.
    pub fsync: bool,
    /// Other files the run reads (the recipe, its painted masks, a manifest), each with
    /// what it is ("the recipe"): no file of the save may replace one. The asset's own
    /// files are always protected; see [`SaveOptions::overwrite_input`].
    pub reads: Vec<(PathBuf, String)>,
}

/// One file to write: its final path and its bytes, in parts so that a large buffer can
/// be written from where it lies instead of being copied into one output array.
struct PendingFile<'a> {
    path: PathBuf,
    parts: Vec<Cow<'a, [u8]>>,
}

impl<'a> PendingFile<'a> {
    fn new(path: PathBuf, bytes: Vec<u8>) -> Self {
        PendingFile { path, parts: vec![Cow::Owned(bytes)] }
    }

    fn borrowed(path: PathBuf, bytes: &'a [u8]) -> Self {
        PendingFile { path, parts: vec![Cow::Borrowed(bytes)] }
    }

    /// A file of one buffer's bytes, written from where they lie.
    fn of_buffer(path: PathBuf, buffer: &'a Buffer) -> Self {
        PendingFile { path, parts: borrowed_parts(buffer).collect() }
    }

    fn concat(&self) -> Vec<u8> {
        self.parts.concat()
    }

    fn same_as(&self, other: &[u8]) -> bool {
        let mut rest = other;
        for part in &self.parts {
            match rest.split_at_checked(part.len()) {
                Some((head, tail)) if head == part.as_ref() => rest = tail,
                _ => return false,
            }
        }
        rest.is_empty()
    }
}

/// A buffer's non-empty parts, borrowed for writing.
fn borrowed_parts(buffer: &Buffer) -> impl Iterator<Item = Cow<'_, [u8]>> {
    buffer.parts().into_iter().filter(|p| !p.is_empty()).map(Cow::Borrowed)
}

/// Writes `asset` to `path`; the container follows the extension (`.gltf` → JSON,
/// anything else → GLB).
pub fn save(asset: &Asset, path: &Path, options: &SaveOptions) -> Result<()> {
    save_with_files(asset, path, &[], options)
}

/// Like [`save`], and writes `extra` files (paths relative to the output's folder, e.g.
/// mask textures) in the same all-or-nothing commit.
pub fn save_with_files(asset: &Asset, path: &Path, extra: &[(PathBuf, Vec<u8>)], options: &SaveOptions) -> Result<()> {
    save_with_files_when(asset, path, extra, options, || Ok(()))
}

/// Like [`save_with_files`], renaming the written files into place only once `ready`
/// passes; it runs while they are written, and its error comes before any of writing's.
/// Every save checks the asset's values meanwhile too (declared bounds and the rules of
/// their uses, [`Asset::check_values`]); that error comes after `ready`'s.
pub fn save_with_files_when(
    asset: &Asset,
    path: &Path,
    extra: &[(PathBuf, Vec<u8>)],
    options: &SaveOptions,
    ready: impl FnOnce() -> Result<()> + Send,
) -> Result<()> {
    let write = || -> Result<Vec<(tempfile_path::TempPath, PathBuf)>> {
        let mut files = render(asset, path)?;
        let out_dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        for (rel, bytes) in extra {
            identity::check_beside(&out_dir, rel, "the mask texture")?;
            files.push(PendingFile::borrowed(beside(&out_dir, rel, "mask texture")?, bytes));
        }
        guard_reads(asset, &files, extra.len(), options)?;
        write_temps(&files, options)
    };
    let checked = || {
        let (ready, values) = rayon::join(ready, || asset.check_values());
        ready.and(values)
    };
    let (written, ready) = rayon::join(write, checked);
    // Unless both pass, the temporary files are removed as they drop.
    ready?;
    persist(written?)
}

/// Writes one file through a temporary sibling and a rename, so readers never see a
/// partial file and a failure leaves nothing behind.
pub fn write_file_atomically(path: &Path, bytes: &[u8]) -> Result<()> {
    commit(&[PendingFile::borrowed(path.to_path_buf(), bytes)], &SaveOptions::default())
}

/// Refuses to write `path` (`what`: "the preview") onto any of `reads` (path, what it
/// is): a usage error naming both. For outputs that are not assets, written with
/// [`write_file_atomically`].
pub fn check_not_read(path: &Path, what: &str, reads: &[(PathBuf, String)]) -> Result<()> {
    let mut files = identity::ReadFiles::new();
    for (read, read_what) in reads {
        files.add(read, read_what.as_str());
    }
    files.check_write(path, what)
}

/// The asset as one GLB file in memory: what [`save`] writes to a `.glb` path when every
/// resource can be embedded.
pub fn glb_bytes(asset: &Asset) -> Result<Vec<u8>> {
    Ok(render_glb(asset, Path::new("asset.glb"))?.concat())
}

/// The files `save` would write, without writing them.
pub fn render_files(asset: &Asset, path: &Path) -> Result<Vec<(PathBuf, Vec<u8>)>> {
    Ok(render(asset, path)?.into_iter().map(|f| (f.path.clone(), f.concat())).collect())
}

fn render<'a>(asset: &'a Asset, path: &Path) -> Result<Vec<PendingFile<'a>>> {
    match Container::for_path(path) {
        Container::Glb => Ok(vec![render_glb(asset, path)?]),
        Container::Gltf => render_gltf(asset, path),
    }
}

/// Reads an external image of the asset by its relative path, by the load's rules.
fn read_resource(asset: &Asset, rel: &Path, place: &str) -> Result<Vec<u8>> {
    asset.read_resource(rel, place).map_err(|err| match asset.source() {
        Some(source) => err.in_file(source),
        None => err,
    })
}

fn render_glb<'a>(asset: &'a Asset, path: &Path) -> Result<PendingFile<'a>> {
    // Meshopt fallback buffers have no bytes and stay as they are, after the BIN buffer.
    let single_bin = matches!(asset.buffers().first(), Some(b) if matches!(b.origin, BufferOrigin::GlbBin | BufferOrigin::New))
        && asset.buffers()[1..].iter().all(|b| b.origin == BufferOrigin::Fallback);
    let images_by_uri = asset.array("images").iter().any(|i| i.get("uri").is_some());
    if single_bin && !images_by_uri && asset.json().pointer("/buffers/0/uri").is_none() {
        // The common case (GLB in, GLB out): the BIN chunk is written from the asset's own
        // buffer, not copied.
        let json = serialise(asset.json())?;
        let bin = &asset.buffers()[0];
        let (head, tail) = glb::write_around(&json, bin.len())?;
        let mut parts = vec![Cow::Owned(head)];
        parts.extend(borrowed_parts(bin));
        parts.push(Cow::Owned(tail));
        return Ok(PendingFile { path: path.to_path_buf(), parts });
    }
    let mut doc = asset.clone();
    if !single_bin && !doc.buffers().is_empty() {
        merge_buffers(&mut doc)?;
    }
    embed_images(&mut doc)?;
    if doc.buffers().first().is_some_and(Buffer::is_empty) {
        return Err(Error::new(
            ErrorKind::CannotCopy,
            "no buffer holds data for the GLB's BIN chunk, which its first buffer must be",
        )
        .at("/buffers/0")
        .hint("copy into a .gltf instead, which keeps buffers without data as they are"));
    }
    if let Some(b0) = doc.json_mut().get_mut("buffers").and_then(|b| b.get_mut(0)).and_then(Value::as_object_mut) {
        b0.remove("uri");
    }
    let json = serialise(doc.json())?;
    let bin = doc.buffers().first().map(Buffer::to_vec);
    Ok(PendingFile::new(path.to_path_buf(), glb::write(&json, bin.as_deref())?))
}

fn serialise(json: &Value) -> Result<Vec<u8>> {
    let _span = timings::span(Phase::WriteJson);
    serde_json::to_vec(json).map_err(|e| Error::new(ErrorKind::Json, format!("cannot serialise the document: {e}")))
}

/// Concatenates every buffer with bytes into buffer 0 and re-points the bufferViews
/// (and the compressed views' own references). Meshopt fallback buffers have no bytes
/// and follow buffer 0 in their order.
fn merge_buffers(doc: &mut Asset) -> Result<()> {
    let mut merged = Vec::new();
    // Where each old buffer goes: (new buffer index, byte offset in it).
    let mut moves = Vec::new();
    let mut kept = Vec::new();
    for (i, buffer) in doc.buffers().iter().enumerate() {
        if buffer.origin == BufferOrigin::Fallback {
            kept.push(i);
            moves.push((kept.len(), 0));
            continue;
        }
        let base = merged.len().next_multiple_of(8);
        merged.resize(base, 0);
        for part in buffer.parts() {
            merged.extend_from_slice(part);
        }
        moves.push((0, base));
    }
    let total = merged.len();
    let json = doc.json_mut();
    let repoint = |obj: &mut Value, place: &str| -> Result<()> {
        let b = obj.get("buffer").and_then(Value::as_u64).unwrap_or(0) as usize;
        let &(to, base) = moves
            .get(b)
            .ok_or_else(|| Error::invalid(format!("{place}/buffer"), format!("buffer {b} does not exist")))?;
        let offset = obj.get("byteOffset").and_then(Value::as_u64).unwrap_or(0) as usize;
        obj["buffer"] = json!(to);
        if base + offset != 0 || obj.get("byteOffset").is_some() {
            obj["byteOffset"] = json!(base + offset);
        }
        Ok(())
    };
    if let Some(views) = json.get_mut("bufferViews").and_then(Value::as_array_mut) {
        for (i, view) in views.iter_mut().enumerate() {
            let place = format!("/bufferViews/{i}");
            repoint(view, &place)?;
            if let Some(ext) = view.pointer_mut("/extensions/EXT_meshopt_compression") {
                repoint(ext, &format!("{place}/extensions/EXT_meshopt_compression"))?;
            }
        }
    }
    if let Some(buffers) = json.get_mut("buffers").and_then(Value::as_array_mut) {
        let fallbacks: Vec<Value> = kept.iter().filter_map(|&i| buffers.get(i).cloned()).collect();
        // The merged buffer keeps the fields of the first buffer with bytes (buffer 0,
        // unless that is a fallback).
        let first = (0..buffers.len()).find(|i| !kept.contains(i));
        let merged_json = first.and_then(|i| buffers.get(i).cloned()).unwrap_or_else(|| json!({}));
        buffers.truncate(1);
        if let Some(b0) = buffers.get_mut(0) {
            *b0 = merged_json;
        }
        if let Some(b0) = buffers.get_mut(0).and_then(Value::as_object_mut) {
            b0.remove("uri");
            b0.insert("byteLength".into(), json!(total));
        }
        buffers.extend(fallbacks);
    }
    let mut merged = Buffer::new(merged, BufferOrigin::GlbBin);
    merged.modified = true;
    let mut new_buffers = vec![merged];
    new_buffers.extend(kept.iter().map(|_| Buffer::new(Vec::new(), BufferOrigin::Fallback)));
    doc.set_buffers(new_buffers);
    Ok(())
}

/// Moves images referenced by URI into bufferViews, as a GLB must hold them to stand alone.
fn embed_images(doc: &mut Asset) -> Result<()> {
    let images: Vec<(usize, String, Option<String>)> = doc
        .array("images")
        .iter()
        .enumerate()
        .filter_map(|(i, img)| {
            let u = img.get("uri")?.as_str()?.to_owned();
            Some((i, u, img.get("mimeType").and_then(Value::as_str).map(str::to_owned)))
        })
        .collect();
    for (i, u, mime) in images {
        let place = format!("/images/{i}/uri");
        let bytes = match uri::parse(&u, &place, doc.allows_outside_uris())? {
            uri::Uri::Data { payload, base64, .. } => uri::decode_payload(payload, base64, &place)?,
            uri::Uri::Relative(rel) => read_resource(doc, &rel, &place)?,
        };
        let mime = match mime.or_else(|| uri::sniff_image_mime(&bytes).map(str::to_owned)) {
            Some(m) => m,
            None => {
                return Err(Error::new(ErrorKind::CannotCopy, "cannot tell the image's MIME type to embed it")
                    .at(&place)
                    .hint("add \"mimeType\" to the image, or copy into a .gltf, which keeps the image's uri"))
            }
        };
        let view = doc.append_buffer_view(&bytes, None, None);
        let image = &mut doc.json_mut()["images"][i];
        if let Some(obj) = image.as_object_mut() {
            obj.remove("uri");
            obj.insert("bufferView".into(), json!(view));
            obj.insert("mimeType".into(), json!(mime));
        }
    }
    Ok(())
}

fn render_gltf<'a>(asset: &'a Asset, path: &Path) -> Result<Vec<PendingFile<'a>>> {
    let out_dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    let stem = path.file_stem().and_then(|s| s.to_str()).unwrap_or("asset").to_owned();
    let mut doc = asset.clone();
    let mut files = Vec::new();
    let taken: Vec<String> = doc
        .array("buffers")
        .iter()
        .chain(doc.array("images"))
        .filter_map(|b| b.get("uri")?.as_str().map(str::to_owned))
        .collect();
    let mut fresh_names = FreshNames { stem, taken };
    for (i, buffer) in asset.buffers().iter().enumerate() {
        let place = format!("/buffers/{i}/uri");
        match &buffer.origin {
            BufferOrigin::DataUri => {
                if buffer.modified {
                    doc.json_mut()["buffers"][i]["uri"] =
                        json!(uri::encode_data("application/octet-stream", &buffer.to_vec()));
                }
            }
            BufferOrigin::External(rel) if !buffer.modified => {
                files.push(PendingFile::of_buffer(beside(&out_dir, rel, &place)?, buffer));
            }
            // No bytes, no file: the document keeps it as it was.
            BufferOrigin::Fallback => {}
            BufferOrigin::External(_) | BufferOrigin::GlbBin | BufferOrigin::New => {
                let name = fresh_names.next(i);
                files.push(PendingFile::of_buffer(out_dir.join(&name), buffer));
                doc.json_mut()["buffers"][i]["uri"] = json!(name);
            }
        }
    }
    for (i, image) in asset.array("images").iter().enumerate() {
        let Some(u) = image.get("uri").and_then(Value::as_str) else { continue };
        let place = format!("/images/{i}/uri");
        if let uri::Uri::Relative(rel) = uri::parse(u, &place, asset.allows_outside_uris())? {
            files.push(PendingFile::new(beside(&out_dir, &rel, &place)?, read_resource(asset, &rel, &place)?));
        }
    }
    let span = timings::span(Phase::WriteJson);
    let mut json = serde_json::to_vec_pretty(doc.json())
        .map_err(|e| Error::new(ErrorKind::Json, format!("cannot serialise the document: {e}")))?;
    json.push(b'\n');
    drop(span);
    files.insert(0, PendingFile::new(path.to_path_buf(), json));
    Ok(files)
}

/// Picks `<stem>.bin`, then `<stem>_1.bin`, … avoiding every URI the document uses.
struct FreshNames {
    stem: String,
    taken: Vec<String>,
}

impl FreshNames {
    fn next(&mut self, buffer: usize) -> String {
        let mut n = buffer;
        loop {
            let name = if n == 0 { format!("{}.bin", self.stem) } else { format!("{}_{n}.bin", self.stem) };
            if !self.taken.contains(&name) {
                self.taken.push(name.clone());
                return name;
            }
            n += 1;
        }
    }
}

/// Where a resource with relative path `rel` goes beside the output.
fn beside(out_dir: &Path, rel: &Path, place: &str) -> Result<PathBuf> {
    if uri::escapes(rel) {
        return Err(Error::new(
            ErrorKind::Unsupported,
            format!("{} lies outside the asset's folder and cannot be written beside a .gltf output", rel.display()),
        )
        .at(place)
        .hint("write a .glb instead, which embeds the resource"));
    }
    Ok(out_dir.join(rel))
}

/// Refuses any file of the save that would replace a file the run reads — the asset
/// (unless `overwrite_input`, and then only by the output itself), its external files
/// (unless the save would write them with the bytes they already hold, as a `.gltf`
/// copied into its own folder does), or `options.reads` — and any two files of the save
/// that are one file. The last `extra` files are the caller's (mask textures), the
/// others the document's own.
fn guard_reads(asset: &Asset, files: &[PendingFile<'_>], extra: usize, options: &SaveOptions) -> Result<()> {
    let mut reads = identity::ReadFiles::new();
    let asset_files = asset.input_files();
    for (path, what) in &asset_files {
        reads.add(path, *what);
    }
    for (path, what) in &options.reads {
        reads.add(path, what.as_str());
    }
    let first_extra = files.len() - extra;
    let whats: Vec<&str> = (0..files.len())
        .map(|i| match i {
            0 => "the output",
            i if i >= first_extra => "the mask texture",
            _ => "the output's resource",
        })
        .collect();
    for (i, file) in files.iter().enumerate() {
        let Some(id) = identity::FileId::of(&file.path) else { continue };
        let Some((read, read_what)) = reads.find(&id) else { continue };
        let is_source = asset.source().and_then(identity::FileId::of).is_some_and(|s| s == id);
        let allowed = if i == 0 {
            is_source && options.overwrite_input
        } else {
            // A resource copied onto itself: nothing is written.
            i < first_extra
                && !is_source
                && asset_files.iter().any(|(p, _)| identity::FileId::of(p).as_ref() == Some(&id))
                && std::fs::read(&file.path).is_ok_and(|old| file.same_as(&old))
        };
        if !allowed {
            return Err(identity::overwrite_error(&file.path, whats[i], read, read_what));
        }
    }
    identity::check_distinct(files.iter().zip(&whats).map(|(f, w)| (f.path.as_path(), *w)))
}

/// Writes every file to a temporary sibling, then renames them all into place.
fn commit(files: &[PendingFile<'_>], options: &SaveOptions) -> Result<()> {
    persist(write_temps(files, options)?)
}

/// Renames written temporary files into place.
fn persist(temps: Vec<(tempfile_path::TempPath, PathBuf)>) -> Result<()> {
    let _span = timings::span(Phase::WriteBytes);
    for (temp, target) in temps {
        temp.persist(&target)?;
    }
    Ok(())
}

/// Writes every file that differs from what is in place to a temporary sibling; each is
/// removed when dropped unless persisted.
fn write_temps(files: &[PendingFile<'_>], options: &SaveOptions) -> Result<Vec<(tempfile_path::TempPath, PathBuf)>> {
    let create_dirs = options.create_dirs;
    let _span = timings::span(Phase::WriteBytes);
    let mut temps = Vec::new();
    for file in files {
        // Identical bytes already in place (a resource copied onto itself): nothing to do.
        // Only a regular file is read for that; anything else is refused below.
        let is_file = std::fs::symlink_metadata(&file.path).is_ok_and(|m| m.file_type().is_file());
        if files[0].path != file.path && is_file && std::fs::read(&file.path).is_ok_and(|b| file.same_as(&b)) {
            continue;
        }
        let dir = file.path.parent().filter(|d| !d.as_os_str().is_empty()).unwrap_or(Path::new("."));
        if !dir.is_dir() {
            if files[0].path == file.path && !create_dirs {
                return Err(Error::io(
                    dir,
                    "write the output",
                    std::io::Error::new(std::io::ErrorKind::NotFound, "the output folder does not exist"),
                )
                .hint("create the folder first"));
            }
            let what = if files[0].path == file.path {
                "write the output (creating its folder)"
            } else {
                "create the resource folder"
            };
            std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, what, e))?;
        }
        if std::fs::symlink_metadata(&file.path).is_ok_and(|m| !m.file_type().is_file()) {
            // Renaming over a device node, socket or symlink would replace it, not write
            // to it: refuse anything at the output path that is not a regular file.
            return Err(Error::new(
                ErrorKind::Usage,
                format!("{} exists and is not a regular file", file.path.display()),
            )
            .hint("write to a file path; morphmix replaces outputs by renaming a finished temporary file"));
        }
        let temp = tempfile_path::TempPath::create(dir, &file.path)?;
        temp.write_all(&file.parts, options.fsync)?;
        temps.push((temp, file.path.clone()));
    }
    Ok(temps)
}

/// A temporary file removed on drop unless persisted.
///
/// Where the file system has them (Linux's `O_TMPFILE`), the bytes are written to a file
/// with no name, which the kernel removes however the process ends — even by `SIGKILL`;
/// it gets a name (`.NAME.PID.N.tmp` beside the output) only to be renamed into place a
/// moment later. Elsewhere it is written under that name from the start. A process
/// killed in between leaves the name behind; every later save of the same output
/// removes such names whose process is gone.
mod tempfile_path {
    use super::*;

    pub struct TempPath {
        file: std::fs::File,
        /// The temporary file's name, once it has one.
        path: Option<PathBuf>,
        dir: PathBuf,
        target: PathBuf,
        armed: bool,
    }

    impl TempPath {
        pub fn create(dir: &Path, target: &Path) -> Result<TempPath> {
            remove_stale(dir, target);
            let temp =
                |file, path| TempPath { file, path, dir: dir.to_path_buf(), target: target.to_path_buf(), armed: true };
            if let Some(file) = unnamed(dir) {
                return Ok(temp(file, None));
            }
            let (file, path) = create_named(dir, target)?;
            Ok(temp(file, Some(path)))
        }

        pub fn write_all(&self, parts: &[Cow<'_, [u8]>], fsync: bool) -> Result<()> {
            let write = || -> std::io::Result<()> {
                // The file is new and empty. Not truncated: on ext4, truncating a file to
                // zero makes closing it start writing its data to disk (`auto_da_alloc`),
                // which costs about as much as the write and makes replacing the output
                // later wait for that I/O.
                let mut w = std::io::BufWriter::with_capacity(1 << 20, &self.file);
                for part in parts {
                    w.write_all(part)?;
                }
                w.flush()?;
                drop(w);
                if fsync {
                    self.file.sync_all()?;
                }
                Ok(())
            };
            // Name the output, not the temporary file that is about to be removed.
            write().map_err(|e| Error::io(&self.target, "write the output", e))
        }

        pub fn persist(mut self, target: &Path) -> Result<()> {
            let path = match self.path.clone() {
                Some(path) => path,
                None => {
                    let path = link_unnamed(&self.file, &self.dir, target)?;
                    self.path = Some(path.clone());
                    path
                }
            };
            if exchange(&path, target) {
                // The temporary name now holds the replaced output.
                self.armed = false;
                return std::fs::remove_file(&path).map_err(|e| Error::io(&path, "remove the replaced output", e));
            }
            std::fs::rename(&path, target).map_err(|e| Error::io(target, "move the finished output into place", e))?;
            self.armed = false;
            Ok(())
        }
    }

    /// `.NAME.PID.` — the start of this process's temporary names for `target`.
    fn prefix(target: &Path) -> String {
        let name = target.file_name().and_then(|n| n.to_str()).unwrap_or("output");
        format!(".{name}.")
    }

    fn create_named(dir: &Path, target: &Path) -> Result<(std::fs::File, PathBuf)> {
        let prefix = prefix(target);
        for attempt in 0..1000u32 {
            let path = dir.join(format!("{prefix}{}.{attempt}.tmp", std::process::id()));
            match std::fs::OpenOptions::new().write(true).create_new(true).open(&path) {
                Ok(file) => return Ok((file, path)),
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
                Err(e) => return Err(Error::io(target, "write the output", e)),
            }
        }
        Err(Error::new(ErrorKind::Io, "cannot find a free temporary file name").in_file(target))
    }

    /// Removes temporary files of `target` left in `dir` by processes that no longer
    /// run (killed between naming a temporary file and renaming it). A file whose
    /// process runs, or whose name does not parse, is left alone.
    fn remove_stale(dir: &Path, target: &Path) {
        let prefix = prefix(target);
        let Ok(entries) = std::fs::read_dir(dir) else { return };
        for entry in entries.flatten() {
            let name = entry.file_name();
            let Some(rest) = name.to_str().and_then(|n| n.strip_prefix(&prefix)) else { continue };
            let Some(pid) = rest.strip_suffix(".tmp").and_then(|r| r.split_once('.')).map(|(pid, _)| pid) else {
                continue;
            };
            let Ok(pid) = pid.parse::<u32>() else { continue };
            if pid != std::process::id() && process_is_gone(pid) {
                let _ = std::fs::remove_file(entry.path());
            }
        }
    }

    #[cfg(unix)]
    fn process_is_gone(pid: u32) -> bool {
        let Ok(pid) = libc::pid_t::try_from(pid) else { return false };
        // SAFETY: signal 0 only asks whether the process exists; nothing is sent.
        let rc = unsafe { libc::kill(pid, 0) };
        rc != 0 && std::io::Error::last_os_error().raw_os_error() == Some(libc::ESRCH)
    }

    #[cfg(not(unix))]
    fn process_is_gone(_: u32) -> bool {
        false
    }

    /// A new file in `dir` with no name (`O_TMPFILE`), or `None` where the file system
    /// or kernel cannot make one, or where it could not be named later (no `/proc`).
    #[cfg(target_os = "linux")]
    fn unnamed(dir: &Path) -> Option<std::fs::File> {
        use std::os::unix::fs::OpenOptionsExt as _;
        if !Path::new("/proc/self/fd").is_dir() {
            return None;
        }
        std::fs::OpenOptions::new().write(true).mode(0o666).custom_flags(libc::O_TMPFILE).open(dir).ok()
    }

    #[cfg(not(target_os = "linux"))]
    fn unnamed(_: &Path) -> Option<std::fs::File> {
        None
    }

    /// Gives the unnamed `file` a temporary name in `dir`, to be renamed onto `target`.
    #[cfg(target_os = "linux")]
    fn link_unnamed(file: &std::fs::File, dir: &Path, target: &Path) -> Result<PathBuf> {
        use std::ffi::CString;
        use std::os::unix::ffi::OsStrExt as _;
        use std::os::unix::io::AsRawFd as _;
        let proc_path = CString::new(format!("/proc/self/fd/{}", file.as_raw_fd()))
            .map_err(|_| Error::new(ErrorKind::Io, "a descriptor path with a NUL byte"))?;
        let prefix = prefix(target);
        for attempt in 0..1000u32 {
            let path = dir.join(format!("{prefix}{}.{attempt}.tmp", std::process::id()));
            let to = CString::new(path.as_os_str().as_bytes())
                .map_err(|_| Error::new(ErrorKind::Io, "the output path has a NUL byte").in_file(target))?;
            // SAFETY: both paths are NUL-terminated strings that outlive the call.
            let rc = unsafe {
                libc::linkat(libc::AT_FDCWD, proc_path.as_ptr(), libc::AT_FDCWD, to.as_ptr(), libc::AT_SYMLINK_FOLLOW)
            };
            if rc == 0 {
                return Ok(path);
            }
            let err = std::io::Error::last_os_error();
            if err.kind() != std::io::ErrorKind::AlreadyExists {
                return Err(Error::io(target, "move the finished output into place", err));
            }
        }
        Err(Error::new(ErrorKind::Io, "cannot find a free temporary file name").in_file(target))
    }

    #[cfg(not(target_os = "linux"))]
    fn link_unnamed(_: &std::fs::File, _: &Path, target: &Path) -> Result<PathBuf> {
        Err(Error::new(ErrorKind::Io, "unnamed temporary files are Linux's").in_file(target))
    }

    /// Atomically swaps `temp` with an existing `target`; false when there is nothing to
    /// swap with or the file system cannot (then a plain rename follows).
    ///
    /// Why not rename: renaming over an existing file makes ext4 start writing the new
    /// file's data to disk first (its `auto_da_alloc` guard against empty files after a
    /// crash), which costs about as much as writing the file in the first place; swapping
    /// is just as atomic for readers and leaves the data to the page cache, as `cp` does.
    /// Outputs that must survive a power cut are flushed before this (`--fsync`).
    #[cfg(target_os = "linux")]
    fn exchange(temp: &Path, target: &Path) -> bool {
        use std::ffi::CString;
        use std::os::unix::ffi::OsStrExt;
        if !std::fs::symlink_metadata(target).is_ok_and(|m| m.file_type().is_file()) {
            return false;
        }
        let (Ok(from), Ok(to)) =
            (CString::new(temp.as_os_str().as_bytes()), CString::new(target.as_os_str().as_bytes()))
        else {
            return false;
        };
        // SAFETY: both paths are NUL-terminated strings that outlive the call.
        let rc = unsafe {
            libc::renameat2(libc::AT_FDCWD, from.as_ptr(), libc::AT_FDCWD, to.as_ptr(), libc::RENAME_EXCHANGE)
        };
        rc == 0
    }

    #[cfg(not(target_os = "linux"))]
    fn exchange(_temp: &Path, _target: &Path) -> bool {
        false
    }

    impl Drop for TempPath {
        fn drop(&mut self) {
            // An unnamed file goes with its descriptor.
            if let (true, Some(path)) = (self.armed, &self.path) {
                let _ = std::fs::remove_file(path);
            }
        }
    }
}

//! The lossless in-memory asset: the glTF JSON as read, plus the bytes of its buffers.
//!
//! The document stays a `serde_json::Value` (key order and number text preserved by
//! serde_json's `preserve_order` and `float_roundtrip`), so anything morphmix does not
//! understand — unknown extensions, extras, `KHR_animation_pointer` channels, misspelt
//! root properties — is written back untouched. Edits only append: new bytes go at the
//! end of one buffer, new bufferViews and accessors at the end of their arrays, so no
//! existing index changes.

use std::path::{Path, PathBuf};

use serde_json::{json, Map, Value};

use crate::error::{Error, ErrorKind, Result, Warning};
use crate::gltf::bytes::{self, Bytes};
use crate::gltf::{glb, link_rules, meshopt, uri, validate, value_rules};
use crate::timings::{self, Phase};

/// How a file is packaged.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Container {
    /// Binary glTF (`.glb`, `.vrm`).
    Glb,
    /// JSON glTF (`.gltf`) with external or data-URI resources.
    Gltf,
}

impl Container {
    /// The container a path's extension asks for: `.gltf` is JSON, everything else GLB.
    pub fn for_path(path: &Path) -> Container {
        match path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref() {
            Some("gltf") => Container::Gltf,
            _ => Container::Glb,
        }
    }
}

/// Where a buffer's bytes came from; saving decides from this where they go.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum BufferOrigin {
    /// The GLB file's BIN chunk (buffer 0 without `uri`).
    GlbBin,
    /// A file beside the asset, by its relative path.
    External(PathBuf),
    /// A data URI inside the JSON.
    DataUri,
    /// Created by morphmix for appended data.
    New,
    /// A buffer without a `uri` and without data: an `EXT_meshopt_compression`
    /// fallback buffer (every view into it is compressed elsewhere), or, outside a GLB's
    /// first buffer, a placeholder whose bytes an application provides. It has a
    /// `byteLength` but no bytes; reading them is an [`ErrorKind::CannotCopy`] error,
    /// nothing is ever written into it, and saving keeps it as it is.
    Fallback,
}

/// One buffer's bytes.
#[derive(Debug, Clone)]
pub struct Buffer {
    /// The bytes as loaded, exactly `byteLength` long: never changed, so they can be a
    /// map of the file and be written out from where they lie.
    loaded: Bytes,
    /// What edits appended after them (alignment padding included).
    appended: Vec<u8>,
    /// Where the bytes came from.
    pub origin: BufferOrigin,
    /// True when appends changed the bytes.
    pub modified: bool,
}

impl Buffer {
    /// A buffer holding `bytes`, unmodified.
    pub fn new(bytes: impl Into<Bytes>, origin: BufferOrigin) -> Buffer {
        Buffer { loaded: bytes.into(), appended: Vec::new(), origin, modified: false }
    }

    /// The length in bytes, appends included.
    pub fn len(&self) -> usize {
        self.loaded.len() + self.appended.len()
    }

    /// True when the buffer has no bytes.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The bytes in `range`, or `None` when it runs past the end. (A range never spans
    /// loaded and appended bytes: appends start new bufferViews.)
    pub fn get(&self, range: std::ops::Range<usize>) -> Option<&[u8]> {
        let split = self.loaded.len();
        if range.end <= split {
            self.loaded.get(range)
        } else if range.start >= split {
            self.appended.get(range.start - split..range.end - split)
        } else {
            None
        }
    }

    /// The bytes in order, as the loaded part and the appended part.
    pub fn parts(&self) -> [&[u8]; 2] {
        [&self.loaded, &self.appended]
    }

    /// The loaded bytes in `range`, sharing the file's map instead of copying; `None`
    /// when they are not mapped or the range is not inside them.
    pub fn shared(&self, range: std::ops::Range<usize>) -> Option<Bytes> {
        if self.loaded.is_mapped() {
            self.loaded.slice(range)
        } else {
            None
        }
    }

    /// True when the loaded bytes are a map of the file (see [`LoadOptions::map_files`]).
    pub fn is_mapped(&self) -> bool {
        self.loaded.is_mapped()
    }

    /// All the bytes in one vector.
    pub fn to_vec(&self) -> Vec<u8> {
        [&self.loaded[..], &self.appended[..]].concat()
    }

    /// Appends `bytes` at the next multiple of 4 and returns their offset.
    fn append(&mut self, bytes: &[u8]) -> usize {
        let offset = self.len().next_multiple_of(4);
        self.appended.resize(offset - self.loaded.len(), 0);
        self.appended.extend_from_slice(bytes);
        self.modified = true;
        offset
    }
}

/// Options for [`Asset::load`] (and for the painted mask textures a recipe names).
#[derive(Debug, Clone)]
pub struct LoadOptions {
    /// Allow URIs that point outside the asset's folder (absolute, climbing `..`, or
    /// through a symlink that leads out). Files must still be regular files.
    pub allow_outside_uris: bool,
    /// Accept a document that breaks glTF's rules that morphmix checks at load (a
    /// bufferView past its buffer, an accessor past its bufferView, an index to nothing,
    /// a declared `min` or `max` that its values contradict, …), with a warning for each,
    /// instead of refusing it. The output then inherits the same errors; geometry that
    /// morphmix decodes is still checked.
    pub allow_invalid: bool,
    /// Accept `extensionsRequired` entries that morphmix does not know, with a warning,
    /// instead of refusing the asset (such an extension may encode geometry in a way
    /// morphmix would misread).
    pub allow_unknown_extensions: bool,
    /// The largest image file read from beside the asset, and the largest painted mask
    /// texture, in bytes ([`uri::DEFAULT_MAX_IMAGE_BYTES`] by default).
    pub max_image_bytes: u64,
    /// Map the asset and its external buffers into memory instead of reading them, when
    /// they are at least [`bytes::MAP_THRESHOLD`] long: much faster for large files, but a
    /// file that another process shrinks while it is mapped stops this process with
    /// `SIGBUS` on the next read of a lost page. Off by default; the `morphmix` binary
    /// turns it on (except for `serve`) and reports that signal as an error.
    pub map_files: bool,
}

impl Default for LoadOptions {
    fn default() -> Self {
        LoadOptions {
            allow_outside_uris: false,
            allow_invalid: false,
            allow_unknown_extensions: false,
            max_image_bytes: uri::DEFAULT_MAX_IMAGE_BYTES,
            map_files: false,
        }
    }
}

/// A loaded glTF asset.
#[derive(Debug, Clone)]
pub struct Asset {
    json: Value,
    buffers: Vec<Buffer>,
    source: Option<PathBuf>,
    container: Container,
    jail: uri::Jail,
    options: LoadOptions,
    warnings: Vec<Warning>,
    /// The decoded bytes of each `EXT_meshopt_compression` bufferView (by index; `None`
    /// for a plain view): what accessors over it read. Never written.
    decoded: Vec<Option<Vec<u8>>>,
    /// The accessors' declared bounds and the rules of their values are still to be
    /// checked ([`Asset::check_values`]): saving does it while it writes.
    values_unchecked: bool,
    /// Accessors (sorted) whose bounds a caller compares itself, where it reads their
    /// values anyway ([`Asset::bounds_checked_elsewhere`]).
    bounds_elsewhere: Vec<usize>,
}

impl Asset {
    /// Reads a `.gltf`, `.glb` or `.vrm` file and every buffer it references.
    pub fn load(path: &Path, options: &LoadOptions) -> Result<Asset> {
        let base_dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        let read = timings::span(Phase::Read);
        let (file, len) = uri::open_regular(path, "the asset")?;
        if options.map_files && len >= bytes::MAP_THRESHOLD {
            let whole = Bytes::map(&file, len, path, "the asset")?;
            drop(read);
            return Asset::from_mapped(whole, path, &base_dir, options).map_err(|e| e.in_file(path));
        }
        let mut head = uri::read_from(&file, path, 20.min(len), "the asset")?;
        if !glb::is_glb(&head) || head.len() < 20 {
            head.extend(uri::read_from(&file, path, len - head.len() as u64, "the asset")?);
            uri::expect_end(&file, path, "the asset")?;
            drop(read);
            return Asset::from_vec(head, Some(path), &base_dir, options).map_err(|e| e.in_file(path));
        }
        // A GLB is read in two parts: everything before the BIN chunk's data, and the
        // BIN data into a buffer of its own, which becomes buffer 0 without a copy.
        let json_len = u32::from_le_bytes([head[12], head[13], head[14], head[15]]);
        let split = (glb::bin_data_offset(json_len) as u64).min(len);
        head.extend(uri::read_from(&file, path, split - head.len() as u64, "the asset")?);
        let mut tail = uri::read_from(&file, path, len - split, "the asset")?;
        uri::expect_end(&file, path, "the asset")?;
        drop(read);
        let at = |at: usize| -> Option<u32> {
            let byte = |i: usize| if i < head.len() { head.get(i) } else { tail.get(i - head.len()) }.copied();
            Some(u32::from_le_bytes([byte(at)?, byte(at + 1)?, byte(at + 2)?, byte(at + 3)?]))
        };
        let layout = glb::layout(len as usize, at).map_err(|e| e.in_file(path))?;
        let bin = match layout.bin.clone() {
            Some(r) if r.start == head.len() => {
                tail.truncate(r.len());
                Some(tail)
            }
            // The BIN chunk is always the second chunk, so it starts where `tail` does;
            // anything else was refused by the layout.
            Some(r) => Some([head.as_slice(), tail.as_slice()].concat()[r].to_vec()),
            None => None,
        };
        let json = head.get(layout.json.clone()).unwrap_or_default();
        Asset::from_parts(json, bin.map(Bytes::from), Container::Glb, &layout, Some(path), &base_dir, options)
            .map_err(|e| e.in_file(path))
    }

    /// The asset from a map of its whole file: a GLB's BIN chunk stays in the map.
    fn from_mapped(whole: Bytes, path: &Path, base_dir: &Path, options: &LoadOptions) -> Result<Asset> {
        if !glb::is_glb(&whole) {
            return Asset::from_vec(whole.to_vec(), Some(path), base_dir, options);
        }
        let layout = glb::layout_of(&whole)?;
        let bin = layout.bin.clone().and_then(|r| whole.slice(r));
        Asset::from_parts(&whole[layout.json.clone()], bin, Container::Glb, &layout, Some(path), base_dir, options)
    }

    /// Parses an asset from bytes (GLB when they start with the GLB magic, else JSON).
    /// External buffers are read relative to `base_dir`; `source` names the asset in
    /// errors and guards it against being overwritten on save.
    pub fn from_bytes(bytes: &[u8], source: Option<&Path>, base_dir: &Path, options: &LoadOptions) -> Result<Asset> {
        Asset::from_vec(bytes.to_vec(), source, base_dir, options)
    }

    /// Like [`Asset::from_bytes`], taking the bytes by value: a GLB's BIN chunk then
    /// becomes buffer 0 in place, without a second copy of the file in memory.
    pub fn from_vec(bytes: Vec<u8>, source: Option<&Path>, base_dir: &Path, options: &LoadOptions) -> Result<Asset> {
        let (layout, container) = if glb::is_glb(&bytes) {
            (glb::layout_of(&bytes)?, Container::Glb)
        } else if !bytes.trim_ascii_start().starts_with(b"{")
            && source.is_some_and(|s| Container::for_path(s) == Container::Glb)
        {
            // A .glb/.vrm that is not GLB: the GLB parser explains what is wrong.
            return Err(glb::parse(&bytes).err().unwrap_or_else(|| Error::new(ErrorKind::Container, "not a GLB file")));
        } else {
            (glb::GlbLayout { json: 0..bytes.len(), bin: None, unaligned: None }, Container::Gltf)
        };
        let Some(r) = layout.bin.clone() else {
            return Asset::from_parts(&bytes[layout.json.clone()], None, container, &layout, source, base_dir, options);
        };
        // The JSON is copied (it is small) so that the file's bytes can become the BIN
        // buffer in place.
        let json = bytes[layout.json.clone()].to_vec();
        let mut bin = bytes;
        bin.truncate(r.end);
        bin.drain(..r.start);
        Asset::from_parts(&json, Some(bin.into()), container, &layout, source, base_dir, options)
    }

    /// The asset from its JSON text and, for a GLB, its BIN chunk's data (which becomes
    /// buffer 0 as it is); `layout` tells of a GLB chunk that breaks the container's
    /// alignment, a problem the load refuses with the document's own.
    fn from_parts(
        json_bytes: &[u8],
        bin: Option<Bytes>,
        container: Container,
        layout: &glb::GlbLayout,
        source: Option<&Path>,
        base_dir: &Path,
        options: &LoadOptions,
    ) -> Result<Asset> {
        let parse = timings::span(Phase::ParseJson);
        let json: Value = serde_json::from_slice(json_bytes).map_err(|e| {
            Error::new(ErrorKind::Json, format!("invalid JSON: {e}")).at(format!(
                "line {} column {}",
                e.line(),
                e.column()
            ))
        })?;
        if !json.is_object() {
            return Err(Error::invalid("/", "the glTF JSON root is not an object"));
        }
        let mut asset = Asset {
            json,
            buffers: Vec::new(),
            source: source.map(Path::to_path_buf),
            container,
            jail: uri::Jail::new(base_dir, options.allow_outside_uris),
            options: options.clone(),
            warnings: Vec::new(),
            decoded: Vec::new(),
            values_unchecked: false,
            bounds_elsewhere: Vec::new(),
        };
        asset.check_version()?;
        asset.check_compression()?;
        asset.warnings = validate::check_extensions(&asset.json, options)?;
        drop(parse);
        asset.buffers = asset.read_buffers(bin)?;
        // Decoded before the structural checks, which read accessors through them.
        if asset
            .json
            .get("extensionsUsed")
            .and_then(Value::as_array)
            .is_some_and(|u| u.iter().any(|e| e == meshopt::EXTENSION))
        {
            let _decode = timings::span(Phase::Decode);
            asset.decoded = meshopt::decode_views(&asset.json, &asset.buffers)?;
        }
        let check = timings::span(Phase::ParseJson);
        let mut problems = validate::check_document(&asset);
        if let Some((at, chunk)) = layout.unaligned {
            // A GLB written from the document pads every chunk again, but the validator
            // refuses the input, and so does morphmix (as it refuses other inputs the
            // validator does), unless invalid input is allowed.
            problems.insert(
                0,
                validate::Problem {
                    place: format!("byte {at}"),
                    message: format!(
                        "the {chunk} chunk's length is not a multiple of 4, as GLB requires of every chunk"
                    ),
                },
            );
        }
        // Comparing declared bounds with values reads every POSITION and target delta,
        // which saving does while it writes, with the rules of the values' uses; a
        // document let through is told in full now.
        match options.allow_invalid {
            true => problems.extend(asset.value_problems(&[])),
            false => asset.values_unchecked = true,
        }
        if !options.allow_invalid {
            if let Some(refusal) = validate::refusal(&problems) {
                return Err(refusal);
            }
        }
        asset.warnings.extend(problems.into_iter().map(|p| {
            Warning::new(p.place, format!("{} (let through by --allow-invalid; the output keeps it)", p.message))
        }));
        drop(check);
        asset.check_image_files()?;
        Ok(asset)
    }

    /// A new asset from a document built in code, with no buffers yet (appends create
    /// buffer 0). Fails when the document is not a JSON object of glTF version 2.x.
    pub fn new(document: Value) -> Result<Asset> {
        if !document.is_object() {
            return Err(Error::invalid("/", "the glTF JSON root is not an object"));
        }
        let asset = Asset {
            json: document,
            buffers: Vec::new(),
            source: None,
            container: Container::Glb,
            jail: uri::Jail::new(Path::new("."), false),
            options: LoadOptions::default(),
            warnings: Vec::new(),
            decoded: Vec::new(),
            values_unchecked: false,
            bounds_elsewhere: Vec::new(),
        };
        asset.check_version()?;
        Ok(asset)
    }

    fn check_version(&self) -> Result<()> {
        let version = self.json.pointer("/asset/version").and_then(Value::as_str);
        match version {
            Some(v) if v.starts_with("2.") => Ok(()),
            Some(v) => Err(Error::new(ErrorKind::Unsupported, format!("glTF version {v:?}; only 2.x is supported"))
                .at("/asset/version")),
            None => Err(Error::invalid("/asset/version", "missing asset.version")
                .hint("a glTF 2.0 file has \"asset\": {\"version\": \"2.0\"}")),
        }
    }

    /// Draco-compressed geometry cannot be read; when Draco is required there are no
    /// uncompressed attributes to fall back on.
    fn check_compression(&self) -> Result<()> {
        const DRACO: &str = "KHR_draco_mesh_compression";
        let required = self.json.get("extensionsRequired").and_then(Value::as_array);
        if required.is_some_and(|r| r.iter().any(|e| e == DRACO)) {
            return Err(Error::new(ErrorKind::Unsupported, format!("the asset requires {DRACO}, whose compressed geometry morphmix cannot decode"))
                .at("/extensionsRequired")
                .hint("decompress it first: `npx @gltf-transform/cli copy IN OUT` decodes Draco (gltfpack cannot read it); recompress the output afterwards, e.g. with gltfpack -cc"));
        }
        Ok(())
    }

    fn read_buffers(&self, mut bin: Option<Bytes>) -> Result<Vec<Buffer>> {
        let mut buffers = Vec::new();
        for (i, buffer) in self.array("buffers").iter().enumerate() {
            let place = format!("/buffers/{i}");
            let byte_length = buffer
                .get("byteLength")
                .and_then(Value::as_u64)
                .ok_or_else(|| Error::invalid(&place, "buffer without a valid byteLength"))?
                as usize;
            let (mut data, origin) = match buffer.get("uri") {
                None if i == 0 && self.container == Container::Glb => {
                    let bin = bin
                        .take()
                        .ok_or_else(|| Error::invalid(&place, "buffer 0 has no uri but the GLB has no BIN chunk"))?;
                    (bin, BufferOrigin::GlbBin)
                }
                // A buffer without data (a meshopt fallback, or a placeholder that an
                // application fills): valid glTF, kept as it is; reading its bytes is
                // what cannot be done.
                None => (Bytes::default(), BufferOrigin::Fallback),
                Some(Value::String(u)) => {
                    let uri_place = format!("{place}/uri");
                    match uri::parse(u, &uri_place, self.jail.allows_outside())? {
                        uri::Uri::Data { payload, base64, .. } => {
                            (uri::decode_payload(payload, base64, &uri_place)?.into(), BufferOrigin::DataUri)
                        }
                        uri::Uri::Relative(rel) => {
                            let _read = timings::span(Phase::Read);
                            let what = "the external buffer";
                            let file = self.jail.open(&rel, &uri_place, what)?;
                            // Never more than the declared length: a longer file is read
                            // only that far, a shorter one is an error.
                            let limit = uri::ReadLimit::Exact(byte_length as u64);
                            let bytes =
                                file.load(limit, self.options.map_files, what).map_err(|e| e.at(uri_place.clone()))?;
                            (bytes, BufferOrigin::External(rel))
                        }
                    }
                }
                Some(_) => return Err(Error::invalid(format!("{place}/uri"), "uri is not a string")),
            };
            if data.len() < byte_length && origin != BufferOrigin::Fallback {
                return Err(Error::invalid(
                    &place,
                    format!("byteLength is {byte_length} but only {} bytes are present", data.len()),
                ));
            }
            // A GLB BIN chunk may carry up to 3 padding bytes; the buffer is byteLength long.
            data.truncate(byte_length);
            buffers.push(Buffer::new(data, origin));
        }
        Ok(buffers)
    }

    /// Checks, before any work, that every image a relative URI names is a regular file
    /// inside the folder and within the image cap; saving reads them with the same rules.
    fn check_image_files(&self) -> Result<()> {
        for (i, image) in self.array("images").iter().enumerate() {
            let Some(u) = image.get("uri").and_then(Value::as_str) else { continue };
            let place = format!("/images/{i}/uri");
            if let uri::Uri::Relative(rel) = uri::parse(u, &place, self.jail.allows_outside())? {
                let len = self.jail.open(&rel, &place, "the image")?.len;
                if len > self.options.max_image_bytes {
                    return Err(Error::new(
                        ErrorKind::Unsupported,
                        format!(
                            "the image {} is {len} bytes, more than the cap of {} bytes",
                            rel.display(),
                            self.options.max_image_bytes
                        ),
                    )
                    .at(place)
                    .hint("raise the cap with --max-image-bytes if the file is what you expect"));
                }
            }
        }
        Ok(())
    }

    /// Reads a file that the document names by the relative path `rel` (an image), by
    /// the load's rules: inside the asset's folder unless allowed, a regular file, at
    /// most the image cap.
    pub fn read_resource(&self, rel: &Path, place: &str) -> Result<Vec<u8>> {
        let _read = timings::span(Phase::Read);
        let file = self.jail.open(rel, place, "the image")?;
        let limit = uri::ReadLimit::AtMost(self.options.max_image_bytes, "--max-image-bytes");
        file.read(limit, "the image").map_err(|e| e.at(place))
    }

    /// The first `n` bytes (or fewer, in a shorter file) of a file the document names by
    /// the relative path `rel` (an image), found by the rules of [`Asset::read_resource`].
    pub(crate) fn read_resource_head(&self, rel: &Path, place: &str, n: usize) -> Result<Vec<u8>> {
        let file = self.jail.open(rel, place, "the image")?;
        uri::read_from(&file.file, &file.path, file.len.min(n as u64), "the image").map_err(|e| e.at(place))
    }

    /// Warnings met while loading (what `--allow-invalid` or `--allow-unknown-extensions`
    /// let through).
    pub fn load_warnings(&self) -> &[Warning] {
        &self.warnings
    }

    /// The folder that relative URIs are resolved against.
    pub fn base_dir(&self) -> &Path {
        self.jail.dir()
    }

    /// The glTF JSON document.
    pub fn json(&self) -> &Value {
        &self.json
    }

    /// The document for editing. Callers keep it valid; [`Asset::append_buffer_view`] and
    /// [`Asset::push`] are the usual way to add to it.
    pub fn json_mut(&mut self) -> &mut Value {
        &mut self.json
    }

    /// The bytes accessors read for bufferView `index` when it is compressed
    /// (`EXT_meshopt_compression`, decoded at load); `None` for a plain view.
    pub fn decoded_view(&self, index: usize) -> Option<&[u8]> {
        self.decoded.get(index)?.as_deref()
    }

    /// Refuses the document when it breaks a rule that only matters to what is written
    /// ([`validate::written_rules`]: attribute names and formats, animation counts, …),
    /// when an accessor's declared `min` or `max` is not the bound of its values (as the
    /// Khronos validator compares them), or when values break a rule of their use that
    /// the validator reports as an error (unit normals, weights that sum to 1, increasing
    /// key times, …: [`value_rules`]), unless the load already let such problems through
    /// as warnings (`--allow-invalid`). Saving calls this while it writes, so that no
    /// output inherits them.
    pub fn check_values(&self) -> Result<()> {
        if !self.values_unchecked {
            return Ok(());
        }
        match validate::refusal(&self.value_problems(&self.bounds_elsewhere)) {
            None => Ok(()),
            Some(refusal) => Err(match &self.source {
                Some(source) => refusal.in_file(source),
                None => refusal,
            }),
        }
    }

    /// The problems [`Asset::check_values`] refuses (the document's rules for what is
    /// written, then bounds, then values), the bounds of the accessors in
    /// `bounds_elsewhere` (sorted) left out.
    fn value_problems(&self, bounds_elsewhere: &[usize]) -> Vec<validate::Problem> {
        let values =
            || rayon::join(|| validate::declared_bounds(self, bounds_elsewhere), || value_rules::problems(self));
        let written = || (validate::written_rules(&self.json), link_rules::image_problems(self));
        let ((mut problems, images), (bounds, rules)) = rayon::join(written, values);
        problems.extend(images);
        problems.extend(bounds);
        problems.extend(rules);
        problems
    }

    /// Whether [`Asset::check_values`] is still to compare the declared bounds and check
    /// the values' rules: false when the load did (letting problems through with
    /// `--allow-invalid`).
    pub fn values_unchecked(&self) -> bool {
        self.values_unchecked
    }

    /// Leaves the bounds of `accessors` out of [`Asset::check_values`]: the
    /// caller compares them where it reads their values anyway (a build, in the value
    /// scans it makes while it writes), and refuses the output itself on a mismatch.
    pub fn bounds_checked_elsewhere(&mut self, accessors: impl IntoIterator<Item = usize>) {
        self.bounds_elsewhere.extend(accessors);
        self.bounds_elsewhere.sort_unstable();
        self.bounds_elsewhere.dedup();
    }

    /// The buffers, aligned with the document's `buffers` array.
    pub fn buffers(&self) -> &[Buffer] {
        &self.buffers
    }

    /// The file the asset was loaded from, if any.
    pub fn source(&self) -> Option<&Path> {
        self.source.as_deref()
    }

    /// Every file the asset was read from: its own file, then the external buffers and
    /// images its URIs name (data URIs and `http:` references name none), each with what
    /// it is, for the rule that no output replaces a file the run reads.
    pub fn input_files(&self) -> Vec<(PathBuf, &'static str)> {
        let mut files: Vec<(PathBuf, &'static str)> = Vec::new();
        if let Some(source) = &self.source {
            files.push((source.clone(), "the input asset"));
        }
        for buffer in &self.buffers {
            if let BufferOrigin::External(rel) = &buffer.origin {
                files.push((self.base_dir().join(rel), "a buffer of the input asset"));
            }
        }
        for (i, image) in self.array("images").iter().enumerate() {
            let Some(text) = image.get("uri").and_then(Value::as_str) else { continue };
            if let Ok(uri::Uri::Relative(rel)) = uri::parse(text, &format!("/images/{i}/uri"), true) {
                files.push((self.base_dir().join(rel), "an image of the input asset"));
            }
        }
        files
    }

    /// How the asset was packaged when loaded.
    pub fn container(&self) -> Container {
        self.container
    }

    /// Whether URIs outside the asset's folder were allowed at load.
    pub fn allows_outside_uris(&self) -> bool {
        self.jail.allows_outside()
    }

    /// A root array such as `"accessors"`, empty when absent.
    pub fn array(&self, key: &str) -> &[Value] {
        validate::items(&self.json, key)
    }

    /// Element `index` of a root array, or an error naming the place that referenced it.
    pub fn element(&self, key: &str, index: usize, referenced_from: &str) -> Result<&Value> {
        self.array(key).get(index).ok_or_else(|| {
            Error::invalid(
                referenced_from,
                format!("{key}[{index}] does not exist (the asset has {} {key})", self.array(key).len()),
            )
        })
    }

    /// Appends a value to a root array (creating it) and returns its index.
    pub fn push(&mut self, key: &str, value: Value) -> usize {
        let root = self.json.as_object_mut().expect("checked at load: the root is an object");
        let array = root.entry(key).or_insert_with(|| Value::Array(Vec::new()));
        if !array.is_array() {
            *array = Value::Array(Vec::new());
        }
        let array = array.as_array_mut().expect("made an array just above");
        array.push(value);
        array.len() - 1
    }

    /// Appends bytes as a new bufferView and returns its index. Bytes go to the end of
    /// buffer 0 (created when the asset has none), aligned to 4 bytes so any accessor
    /// component type fits. `byte_stride` and `target` are written when given.
    pub fn append_buffer_view(&mut self, bytes: &[u8], byte_stride: Option<usize>, target: Option<u32>) -> usize {
        let index = self.append_target();
        let buffer = &mut self.buffers[index];
        let offset = buffer.append(bytes);
        let new_len = buffer.len();
        if let Some(b) = self.json.get_mut("buffers").and_then(|b| b.get_mut(index)) {
            b["byteLength"] = json!(new_len);
        }
        let mut view = Map::new();
        view.insert("buffer".into(), json!(index));
        view.insert("byteOffset".into(), json!(offset));
        view.insert("byteLength".into(), json!(bytes.len()));
        if let Some(stride) = byte_stride {
            view.insert("byteStride".into(), json!(stride));
        }
        if let Some(target) = target {
            view.insert("target".into(), json!(target));
        }
        self.push("bufferViews", Value::Object(view))
    }

    /// The buffer appends go to: buffer 0, unless it is a meshopt fallback buffer
    /// (never written into), then the first buffer morphmix created, made when needed.
    fn append_target(&mut self) -> usize {
        let fallback = |asset: &Asset, i: usize| {
            asset.array("buffers").get(i).is_some_and(meshopt::is_fallback)
                || asset.buffers.get(i).is_some_and(|b| b.origin == BufferOrigin::Fallback)
        };
        if !self.buffers.is_empty() && !fallback(self, 0) {
            return 0;
        }
        if let Some(i) = self.buffers.iter().position(|b| b.origin == BufferOrigin::New) {
            return i;
        }
        self.buffers.push(Buffer { modified: true, ..Buffer::new(Vec::new(), BufferOrigin::New) });
        self.push("buffers", json!({ "byteLength": 0 }))
    }

    /// Replaces buffer data wholesale; used by saving when buffers are merged.
    pub(crate) fn set_buffers(&mut self, buffers: Vec<Buffer>) {
        self.buffers = buffers;
    }

    /// Adds `name` to `extensionsUsed` unless it is there.
    pub fn mark_extension_used(&mut self, name: &str) {
        let used = self.array("extensionsUsed");
        if used.iter().any(|e| e.as_str() == Some(name)) {
            return;
        }
        self.push("extensionsUsed", json!(name));
    }
}

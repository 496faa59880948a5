//! The library's one error type.
//!
//! Every failure says where it happened (the file, and inside it a JSON pointer such as
//! `/accessors/3`, a byte offset, or a recipe line and column) and, where there is one,
//! what would fix it. The CLI prints errors through `Display`; library callers can match
//! on [`ErrorKind`]. Nothing in the library panics on bad input: it returns one of these.

use std::fmt;
use std::path::{Path, PathBuf};

/// What went wrong, broadly. New kinds may be added.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum ErrorKind {
    /// Reading or writing a file failed.
    Io,
    /// The GLB container (header, chunks) is malformed.
    Container,
    /// The glTF JSON does not parse.
    Json,
    /// The glTF document parses but breaks a rule of the spec (an index out of range, an
    /// accessor past its bufferView, NaN positions, …).
    InvalidAsset,
    /// The asset uses something morphmix cannot read (mesh compression, a URI outside the
    /// asset's folder, …).
    Unsupported,
    /// The asset is valid glTF, but morphmix cannot carry it into the output it was asked
    /// for: bytes it must read are not there (a buffer without data), or an image it must
    /// embed is of a format it cannot name. Shown as "cannot copy: …", apart from the
    /// "invalid: …" of [`ErrorKind::InvalidAsset`] and [`ErrorKind::Container`].
    CannotCopy,
    /// The recipe is malformed or does not fit the asset.
    Recipe,
    /// A batch manifest is malformed or names no file.
    Manifest,
    /// The request itself is wrong (an output that would overwrite the input, an option
    /// out of range, …): the command line exits 2 for these.
    Usage,
    /// Some of the work failed and each failure was reported on its own (a batch whose
    /// jobs did not all succeed).
    Failed,
}

/// An error with its place and, where known, a fix. Boxed, so `Result`s stay small on
/// the happy path.
#[derive(Debug)]
pub struct Error(Box<Inner>);

#[derive(Debug)]
struct Inner {
    kind: ErrorKind,
    file: Option<PathBuf>,
    line_column: Option<(u32, u32)>,
    place: Option<String>,
    message: String,
    hint: Option<String>,
    source: Option<Box<dyn std::error::Error + Send + Sync + 'static>>,
}

/// Result with the library's error.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// A new error of `kind` with a message.
    pub fn new(kind: ErrorKind, message: impl Into<String>) -> Self {
        Error(Box::new(Inner {
            kind,
            file: None,
            line_column: None,
            place: None,
            message: message.into(),
            hint: None,
            source: None,
        }))
    }

    /// An [`ErrorKind::InvalidAsset`] error at a JSON pointer such as `/accessors/3`.
    pub fn invalid(place: impl Into<String>, message: impl Into<String>) -> Self {
        Error::new(ErrorKind::InvalidAsset, message).at(place)
    }

    /// An [`ErrorKind::Io`] error on `path`.
    pub fn io(path: &Path, action: &str, source: std::io::Error) -> Self {
        let mut e = Error::new(ErrorKind::Io, format!("cannot {action}: {source}"));
        e.0.file = Some(path.to_path_buf());
        e.0.source = Some(Box::new(source));
        e
    }

    /// Sets the place inside the file (JSON pointer, byte offset, line:column).
    pub fn at(mut self, place: impl Into<String>) -> Self {
        self.0.place = Some(place.into());
        self
    }

    /// Sets the line and column inside the file (1-based), as recipes report them.
    pub fn at_line_column(mut self, line: u32, column: u32) -> Self {
        self.0.line_column = Some((line, column));
        self
    }

    /// The line and column inside the file, if known.
    pub fn line_column(&self) -> Option<(u32, u32)> {
        self.0.line_column
    }

    /// Sets the file, unless one is already set (the innermost file wins).
    pub fn in_file(mut self, path: &Path) -> Self {
        if self.0.file.is_none() {
            self.0.file = Some(path.to_path_buf());
        }
        self
    }

    /// Keeps the typed error this one was made from, for [`std::error::Error::source`].
    pub fn caused_by(mut self, source: impl std::error::Error + Send + Sync + 'static) -> Self {
        self.0.source = Some(Box::new(source));
        self
    }

    /// Adds what would fix it.
    pub fn hint(mut self, hint: impl Into<String>) -> Self {
        self.0.hint = Some(hint.into());
        self
    }

    /// The broad kind of failure.
    pub fn kind(&self) -> ErrorKind {
        self.0.kind
    }

    /// The file the error is about, if any.
    pub fn file(&self) -> Option<&Path> {
        self.0.file.as_deref()
    }

    /// The place inside the file, if known.
    pub fn place(&self) -> Option<&str> {
        self.0.place.as_deref()
    }

    /// The message without file, place or hint.
    pub fn message(&self) -> &str {
        &self.0.message
    }

    /// What would fix it, if known.
    pub fn fix(&self) -> Option<&str> {
        self.0.hint.as_deref()
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // A refused input either breaks glTF's rules or is valid glTF that morphmix
        // cannot carry over; the first word tells a user which, before any detail.
        match self.0.kind {
            ErrorKind::InvalidAsset | ErrorKind::Container => f.write_str("invalid: ")?,
            ErrorKind::CannotCopy => f.write_str("cannot copy: ")?,
            _ => {}
        }
        match (&self.0.file, self.0.line_column) {
            (Some(file), Some((l, c))) => write!(f, "{}:{l}:{c}: ", file.display())?,
            (Some(file), None) => write!(f, "{}: ", file.display())?,
            (None, Some((l, c))) => write!(f, "{l}:{c}: ")?,
            (None, None) => {}
        }
        if let Some(place) = &self.0.place {
            write!(f, "{place}: ")?;
        }
        f.write_str(&self.0.message)?;
        if let Some(hint) = &self.0.hint {
            write!(f, "\n  hint: {hint}")?;
        }
        Ok(())
    }
}

impl std::error::Error for Error {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        self.0.source.as_deref().map(|e| e as &(dyn std::error::Error + 'static))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn display_names_file_place_and_fix() {
        let e = Error::invalid("/accessors/2", "count 9 runs past bufferView 1")
            .hint("re-export the asset")
            .in_file(Path::new("a.gltf"))
            .in_file(Path::new("outer.gltf"));
        assert_eq!(
            e.to_string(),
            "invalid: a.gltf: /accessors/2: count 9 runs past bufferView 1\n  hint: re-export the asset"
        );
        assert_eq!(e.kind(), ErrorKind::InvalidAsset);
        let e = Error::new(ErrorKind::CannotCopy, "buffer 0 has no data").at("/buffers/0");
        assert_eq!(e.to_string(), "cannot copy: /buffers/0: buffer 0 has no data");
        assert_eq!(Error::new(ErrorKind::Io, "x").to_string(), "x");
    }
}

/// Something worth telling the user that does not stop the work (a skipped primitive,
/// a capped ring count, a region that covers the whole mesh, …).
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize)]
pub struct Warning {
    /// Where: a JSON pointer, a recipe line:column, or a target/region name.
    pub place: String,
    /// What happened.
    pub message: String,
    /// A warning, or only a note (in JSON only when it is a note: `"severity": "note"`).
    #[serde(skip_serializing_if = "Severity::is_warning")]
    pub severity: Severity,
}

/// How much a [`Warning`] asks of the user.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Severity {
    /// Probably not what the user meant: worth a look.
    #[default]
    Warning,
    /// What the input implies, said so that nothing happens silently (a region of a
    /// character that selects nothing on its eyes, say). The command line prints notes
    /// only with `-v`; `check` lists them in its report.
    Note,
}

impl Severity {
    fn is_warning(&self) -> bool {
        *self == Severity::Warning
    }
}

impl Warning {
    /// A new warning.
    pub fn new(place: impl Into<String>, message: impl Into<String>) -> Self {
        Warning { place: place.into(), message: message.into(), severity: Severity::Warning }
    }

    /// A new note.
    pub fn note(place: impl Into<String>, message: impl Into<String>) -> Self {
        Warning { severity: Severity::Note, ..Warning::new(place, message) }
    }

    /// Whether this is only a note.
    pub fn is_note(&self) -> bool {
        self.severity == Severity::Note
    }

    /// `warning` or `note`: the word reports print before it.
    pub fn label(&self) -> &'static str {
        match self.severity {
            Severity::Warning => "warning",
            Severity::Note => "note",
        }
    }
}

impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.place, self.message)
    }
}

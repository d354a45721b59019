//! Errors of scene loading, each naming the file and the glTF object at fault.

use std::fmt;

/// What went wrong. New kinds may be added, so match with a wildcard arm.
#[derive(Clone, Debug, PartialEq, Eq)]
#[non_exhaustive]
pub enum ErrorKind {
    /// The file, or a buffer or image it references, could not be read.
    Io,
    /// The file is not well-formed glTF or GLB (bad JSON, truncated container, ...).
    Parse,
    /// The glTF is well-formed but breaks a rule of glTF or of ../shared/SCENES.md.
    Invalid,
    /// The file needs something radray does not support (an extension, a primitive mode).
    Unsupported,
    /// The scene would need more memory than radray will allocate for it.
    TooLarge,
}

/// A scene-loading error: its kind, where it happened and what was wrong.
#[derive(Clone, Debug)]
pub struct Error {
    pub kind: ErrorKind,
    /// The file, and within it the glTF path (`meshes[3].primitives[0]`) or name, if known.
    pub location: String,
    pub message: String,
}

impl Error {
    pub(crate) fn new(kind: ErrorKind, location: impl Into<String>, message: impl Into<String>) -> Self {
        Error { kind, location: location.into(), message: message.into() }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.location, self.message)
    }
}

impl std::error::Error for Error {}

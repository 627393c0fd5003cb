//! The one error type of the library. Every variant names what was wrong and,
//! where there is one, where (file, mesh, primitive, vertex).

use std::path::PathBuf;

/// Result with the library's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Everything that can go wrong in oit. Bad user data returns one of these;
/// the library never panics on it.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What the operating system said.
        source: std::io::Error,
    },
    /// A glTF file is malformed or uses something oit cannot load.
    #[error("glTF {file}: {location}: {message}")]
    Gltf {
        /// The file (or `<memory>` for bytes).
        file: String,
        /// Mesh and primitive (or other element) it came from.
        location: String,
        /// What was wrong.
        message: String,
    },
    /// A scene is invalid (NaN positions, indices out of range, zero-area triangles...).
    #[error("invalid scene: {location}: {message}")]
    InvalidScene {
        /// Mesh, primitive, triangle or vertex concerned.
        location: String,
        /// What was wrong.
        message: String,
    },
    /// A render option is out of range (zero or huge size, NaN alpha...).
    #[error("invalid option {option}: {message}")]
    InvalidOption {
        /// The option's name.
        option: &'static str,
        /// What was wrong.
        message: String,
    },
    /// A frame would need more memory than the budget allows.
    #[error("{what} would need {needed} bytes, more than the budget of {budget} bytes")]
    OutOfMemory {
        /// What asked for the memory.
        what: String,
        /// Bytes it would need.
        needed: u64,
        /// Bytes allowed.
        budget: u64,
    },
    /// The back end does not implement this strategy or feature. Never a silent fallback.
    #[error("the {backend} back end does not support {what}")]
    Unsupported {
        /// Back end name.
        backend: &'static str,
        /// What is missing.
        what: String,
    },
    /// No GPU adapter or device could be had.
    #[error("GPU unavailable: {0}")]
    GpuUnavailable(String),
    /// A GPU operation failed (shader compilation, device loss, mapping).
    #[error("GPU error: {0}")]
    Gpu(String),
    /// An unknown scene or strategy name.
    #[error("unknown {kind} '{name}' (known: {known})")]
    UnknownName {
        /// "scene", "strategy"...
        kind: &'static str,
        /// What the user wrote.
        name: String,
        /// The names that exist.
        known: String,
    },
    /// A suite file (or its shards' records) is malformed or inconsistent.
    #[error("suite {source_name}: {message}")]
    Suite {
        /// The suite file, shard folder or `built-in default`.
        source_name: String,
        /// What was wrong.
        message: String,
    },
    /// Drawing a plot failed (the message says what plotters reported).
    #[error("plot: {0}")]
    Plot(String),
    /// Writing or decoding an image failed.
    #[error("image {path}: {message}")]
    Image {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
}

impl Error {
    pub(crate) fn scene(location: impl Into<String>, message: impl Into<String>) -> Self {
        Error::InvalidScene {
            location: location.into(),
            message: message.into(),
        }
    }
    pub(crate) fn option(option: &'static str, message: impl Into<String>) -> Self {
        Error::InvalidOption {
            option,
            message: message.into(),
        }
    }
}

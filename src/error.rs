//! One error type for the library. Each variant knows its exit code so the CLI can
//! map failures to the documented codes (0 ok, 1 render/diff failure, 2 bad input, 3 GPU).

use std::path::PathBuf;

/// Every way the library can fail. Scene errors carry `file:line:column` so a user can jump
/// straight to the offending field.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A scene or asset file is malformed or holds a value out of range.
    #[error("{path}:{line}:{column}: {message}")]
    Scene {
        path: PathBuf,
        line: usize,
        column: usize,
        message: String,
    },
    /// An asset (mesh, texture) could not be read or makes no sense.
    #[error("{path}: {message}")]
    Asset { path: PathBuf, message: String },
    /// A file could not be read or written.
    #[error("{path}: {source}")]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// A command-line value or an API argument is invalid.
    #[error("{0}")]
    Usage(String),
    /// No adapter matched, or the device could not be created.
    #[error("{0}")]
    NoGpu(String),
    /// The GPU reported a validation error, ran out of memory, or was lost.
    #[error("GPU error: {0}")]
    Gpu(String),
    /// The assembled WGSL failed to validate: a bug in prism, reported with the source dumped.
    #[error("shader error: {0}")]
    Shader(String),
    /// Writing or encoding an image failed.
    #[error("{path}: {message}")]
    Output { path: PathBuf, message: String },
}

impl Error {
    /// The process exit code documented in the README for this class of failure.
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Scene { .. } | Error::Asset { .. } | Error::Usage(_) => 2,
            Error::Io { .. } => 2,
            Error::NoGpu(_) | Error::Gpu(_) => 3,
            Error::Shader(_) | Error::Output { .. } => 1,
        }
    }

    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }
}

/// Library result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;

//! The typed error of every reader and writer in this crate.

use std::path::{Path, PathBuf};
use thiserror::Error;

/// Result alias of this crate.
pub type IoResult<T> = Result<T, IoError>;

/// What went wrong while writing or reading an output file; every variant names the file.
#[derive(Debug, Error)]
pub enum IoError {
    /// The operating system refused an operation (open, write, rename, create directory, …).
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or directory concerned.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The file's content is malformed at a given line (CSV data, XML structure, a number).
    #[error("{}:{line}: {message}", path.display())]
    Parse {
        /// The file (or `<string>` for text that was not read from a file).
        path: PathBuf,
        /// One-based line number.
        line: usize,
        /// What is wrong there.
        message: String,
    },
    /// The file's content is malformed or unsupported as a whole (e.g. a missing array).
    #[error("{}: {message}", path.display())]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A CSV row does not have one value per header column.
    #[error("{}: row {row} has {found} values, header has {expected} columns", path.display())]
    RowLength {
        /// The CSV file.
        path: PathBuf,
        /// The number of the data row (one-based, not counting the header).
        row: usize,
        /// Columns in the header.
        expected: usize,
        /// Values given.
        found: usize,
    },
    /// A field added to a frame does not have one value per point.
    #[error("field `{field}` has {found} values, the frame has {expected} points")]
    FieldLength {
        /// The field name.
        field: String,
        /// Number of points.
        expected: usize,
        /// Number of values given.
        found: usize,
    },
    /// An argument was rejected before anything was written (e.g. a CSV header with a comma).
    #[error("{}: invalid {what}: {reason}", path.display())]
    Invalid {
        /// The file that would have been written.
        path: PathBuf,
        /// Which argument.
        what: String,
        /// Why it is rejected.
        reason: String,
    },
    /// A JSON file could not be encoded or decoded.
    #[error("{}: {source}", path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// The underlying error (with line and column for decoding errors).
        #[source]
        source: serde_json::Error,
    },
}

impl IoError {
    /// Wrap an OS error with the path it concerns.
    pub fn io(path: impl AsRef<Path>, source: std::io::Error) -> Self {
        Self::Io {
            path: path.as_ref().to_path_buf(),
            source,
        }
    }

    /// The file this error concerns, if any.
    pub fn path(&self) -> Option<&Path> {
        match self {
            Self::Io { path, .. }
            | Self::Parse { path, .. }
            | Self::Format { path, .. }
            | Self::RowLength { path, .. }
            | Self::Invalid { path, .. }
            | Self::Json { path, .. } => Some(path),
            Self::FieldLength { .. } => None,
        }
    }

    pub(crate) fn parse(path: &Path, line: usize, message: impl Into<String>) -> Self {
        Self::Parse {
            path: path.to_path_buf(),
            line,
            message: message.into(),
        }
    }

    pub(crate) fn format(path: &Path, message: impl Into<String>) -> Self {
        Self::Format {
            path: path.to_path_buf(),
            message: message.into(),
        }
    }
}

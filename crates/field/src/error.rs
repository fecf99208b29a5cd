//! The one error type of the field crate.

use std::path::PathBuf;

/// Everything that can go wrong while building, loading or saving a field.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FieldError {
    /// A file could not be read or written.
    #[error("{path}: {cause}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What the operating system said (in the message, so not repeated as a source).
        cause: std::io::Error,
    },
    /// A file was read but its contents are not what was expected.
    #[error("{path}: {message}")]
    BadFile {
        /// The file.
        path: PathBuf,
        /// What was wrong, and what was expected.
        message: String,
    },
    /// A parameter is out of its range.
    #[error("{what}: {message}")]
    BadParameter {
        /// The parameter's name.
        what: &'static str,
        /// What was wrong, and what was expected.
        message: String,
    },
    /// The request would need more memory than is sensible to allocate.
    #[error("{what} would need {}, more than the limit of {}", crate::memory::human(*needed), crate::memory::human(*limit))]
    TooLarge {
        /// What would be allocated.
        what: String,
        /// Bytes needed.
        needed: u64,
        /// Bytes allowed.
        limit: u64,
    },
}

impl FieldError {
    /// An I/O error on `path`.
    pub fn io(path: impl Into<PathBuf>, cause: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            cause,
        }
    }

    /// A file whose contents are wrong.
    pub fn bad_file(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        Self::BadFile {
            path: path.into(),
            message: message.into(),
        }
    }

    /// A parameter out of range.
    pub fn bad_parameter(what: &'static str, message: impl Into<String>) -> Self {
        Self::BadParameter {
            what,
            message: message.into(),
        }
    }
}

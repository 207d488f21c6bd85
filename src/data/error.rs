//! Errors raised by the dataset readers and writers.

use thiserror::Error;

/// Why a dataset, scan or scan file cannot be used. Every variant names the file.
#[derive(Debug, Error)]
pub enum DataError {
    /// The file could not be read or written.
    #[error("{path}: {action}: {source}")]
    Io {
        /// The file.
        path: String,
        /// "cannot read" or "cannot write".
        action: &'static str,
        /// The OS error.
        source: std::io::Error,
    },
    /// The file is not in the expected format; `message` says where and why.
    #[error("{path}: {message}")]
    Format {
        /// The file.
        path: String,
        /// What is wrong.
        message: String,
    },
    /// The file is larger than the reader accepts.
    #[error("{path}: too large ({bytes} bytes; the limit is {limit} bytes)")]
    TooLarge {
        /// The file.
        path: String,
        /// Its size.
        bytes: u64,
        /// The limit.
        limit: u64,
    },
    /// No scan has that id.
    #[error("{dataset}: no scan {scan:?}")]
    NoSuchScan {
        /// The dataset folder.
        dataset: String,
        /// The requested id.
        scan: String,
    },
}

impl DataError {
    /// A format error for `path`.
    pub fn format(path: impl std::fmt::Display, message: impl Into<String>) -> DataError {
        DataError::Format {
            path: path.to_string(),
            message: message.into(),
        }
    }

    /// A read error for `path`.
    pub fn read(path: impl std::fmt::Display, source: std::io::Error) -> DataError {
        DataError::Io {
            path: path.to_string(),
            action: "cannot read",
            source,
        }
    }

    /// A write error for `path`.
    pub fn write(path: impl std::fmt::Display, source: std::io::Error) -> DataError {
        DataError::Io {
            path: path.to_string(),
            action: "cannot write",
            source,
        }
    }
}

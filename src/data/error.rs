//! Errors raised by the dataset readers and writers.

use thiserror::Error;

use crate::files::FileError;

/// Why a dataset, scan or scan file cannot be used. Every variant names the file.
#[derive(Debug, Error)]
pub enum DataError {
    /// The file could not be read or written, or is not in the expected format (the
    /// problem says where and why).
    #[error(transparent)]
    File(#[from] FileError),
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
        DataError::File(FileError::invalid(path, message))
    }

    /// A read error for `path`.
    pub fn read(path: impl std::fmt::Display, source: std::io::Error) -> DataError {
        DataError::File(FileError::io(path, source))
    }

    /// A write error for `path`.
    pub fn write(path: impl std::fmt::Display, source: std::io::Error) -> DataError {
        DataError::File(FileError::write(path, source))
    }
}

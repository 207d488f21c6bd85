//! Files on disk, the lowest floor: atomic writes (a temporary file renamed over the
//! destination) and [`FileError`], the error of a file that could not be read or holds
//! something unusable, which the loaders above share; photos read upright and size-checked,
//! and videos frame by frame through ffmpeg.

mod atomic;
mod image;
mod video;

pub use atomic::{AtomicFile, write_all_atomic, write_atomic};
pub use image::{MAX_IMAGE_BYTES, MAX_IMAGE_SIDE, decode_image, read_image};
pub use video::{VIDEO_EXTENSIONS, VideoReader, is_video};

/// A file that could not be read or written, or whose content is unusable; always names the
/// file.
#[derive(Debug, thiserror::Error)]
pub enum FileError {
    /// The file could not be read.
    #[error("{path}: cannot read: {source}")]
    Io {
        /// The file.
        path: String,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The file could not be written.
    #[error("{path}: cannot write: {source}")]
    Write {
        /// The file.
        path: String,
        /// The I/O error.
        #[source]
        source: std::io::Error,
    },
    /// The content is malformed or its values are impossible.
    #[error("{path}: {problem}")]
    Invalid {
        /// The file.
        path: String,
        /// What is wrong.
        problem: String,
    },
}

impl FileError {
    /// An I/O error of the file at `path`.
    pub fn io(path: impl std::fmt::Display, source: std::io::Error) -> FileError {
        FileError::Io {
            path: path.to_string(),
            source,
        }
    }

    /// A write error of the file at `path`.
    pub fn write(path: impl std::fmt::Display, source: std::io::Error) -> FileError {
        FileError::Write {
            path: path.to_string(),
            source,
        }
    }

    /// Unusable content of the file at `path`.
    pub fn invalid(path: impl std::fmt::Display, problem: impl Into<String>) -> FileError {
        FileError::Invalid {
            path: path.to_string(),
            problem: problem.into(),
        }
    }

    /// The file's name as the error gives it.
    pub fn path(&self) -> &str {
        match self {
            FileError::Io { path, .. }
            | FileError::Write { path, .. }
            | FileError::Invalid { path, .. } => path,
        }
    }

    /// The kind of the I/O error, if the file could not be read or written.
    pub fn io_kind(&self) -> Option<std::io::ErrorKind> {
        match self {
            FileError::Io { source, .. } | FileError::Write { source, .. } => Some(source.kind()),
            FileError::Invalid { .. } => None,
        }
    }
}

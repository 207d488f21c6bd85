//! Errors raised while importing a hand template.

use thiserror::Error;

use crate::skeleton::SkeletonError;

/// Why a glTF file cannot be used as a hand template. Every variant names the file.
#[derive(Debug, Error)]
pub enum TemplateError {
    /// The file could not be read, or it parsed but its content is unusable.
    #[error(transparent)]
    File(#[from] crate::files::FileError),
    /// The file is larger than the importer accepts.
    #[error("{path}: too large ({bytes} bytes; the limit is {limit} bytes)")]
    TooLarge {
        /// The file.
        path: String,
        /// Its size.
        bytes: u64,
        /// The limit.
        limit: u64,
    },
    /// The glTF parser rejected the file.
    #[error("{path}: not a valid glTF/GLB file: {message}")]
    Gltf {
        /// The file.
        path: String,
        /// The parser's message.
        message: String,
    },
    /// Required hand joints are missing from the skin.
    #[error(
        "{path}: not a hand: the skin lacks joints for {missing} (see docs/formats.md for the accepted WebXR and MANO-style names)"
    )]
    MissingJoints {
        /// The file.
        path: String,
        /// The missing keypoints, comma-separated.
        missing: String,
    },
    /// The joints do not form a valid hand skeleton.
    #[error("{path}: not a hand: its rest skeleton is invalid: {source}")]
    BadSkeleton {
        /// The file.
        path: String,
        /// The skeleton error.
        source: SkeletonError,
    },
}

//! The one error type of the keypoint importers and exporters: every variant names the file,
//! and where it matters the frame and the joint.

use thiserror::Error;

use crate::files::FileError;

/// A keypoint file that could not be read or written.
#[derive(Debug, Error)]
pub enum FormatError {
    /// The file or folder could not be opened, read or written, or its content is malformed
    /// or holds no usable keypoints.
    #[error(transparent)]
    File(#[from] FileError),
    /// The file (or a folder's contents) is over the size limit.
    #[error("{path}: too large ({len} bytes; limit {limit})")]
    TooLarge {
        /// The file.
        path: String,
        /// Its size, or the folder's file count.
        len: u64,
        /// The limit.
        limit: u64,
    },
    /// No known format matches the content.
    #[error(
        "{path}: not a keypoint file phrit recognises (formats: {known}); name one with --format"
    )]
    Unrecognised {
        /// The file.
        path: String,
        /// The format names, comma-separated.
        known: String,
    },
    /// A joint is missing (flagged invalid, zero confidence or NaN) and no other frame can
    /// fill it in.
    #[error(
        "{path}: frame {frame}, joint {joint} ({name}) is missing and cannot be filled in from other frames{hint}"
    )]
    Unfillable {
        /// The file.
        path: String,
        /// The frame (0-based).
        frame: usize,
        /// The joint, in mediapipe order.
        joint: usize,
        /// The joint's name.
        name: &'static str,
        /// Extra advice (may be empty).
        hint: String,
    },
    /// A hand's skeleton does not look like a hand (with `--strict`).
    #[error(
        "{path}: the {hand} hand does not look like a hand: {problems} (a wrong joint order or units? --format, --units)"
    )]
    Implausible {
        /// The file.
        path: String,
        /// The hand.
        hand: crate::hand::Hand,
        /// What is wrong, joints named, `; `-separated.
        problems: String,
    },
    /// The recording cannot be written in the requested format.
    #[error("{path}: cannot write {format}: {problem}")]
    Unwritable {
        /// The destination.
        path: String,
        /// The format's name.
        format: &'static str,
        /// Why not.
        problem: String,
    },
}

/// Shorthand for a [`FileError::Invalid`] of file `path`.
pub(crate) fn invalid(path: &str, problem: impl Into<String>) -> FormatError {
    FormatError::File(FileError::invalid(path, problem))
}

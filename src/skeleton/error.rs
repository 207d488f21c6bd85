//! Errors raised while building a skeleton from keypoints.

use thiserror::Error;

/// Why a set of keypoints cannot be turned into a skeleton.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SkeletonError {
    /// Not exactly 21 keypoints.
    #[error("expected 21 keypoints, found {found}")]
    WrongCount {
        /// How many points were given.
        found: usize,
    },
    /// A coordinate is NaN or infinite.
    #[error("keypoint {index} ({name}) has a non-finite coordinate")]
    NonFinite {
        /// Keypoint index (mediapipe order).
        index: usize,
        /// Keypoint name.
        name: &'static str,
    },
    /// The wrist→middle-MCP distance is outside the accepted range.
    #[error(
        "absurd scale: wrist to middle MCP is {palm_length_m} m (accepted {min_m}..{max_m} m; are the units right?)"
    )]
    AbsurdScale {
        /// The measured wrist→middle-MCP distance, in metres.
        palm_length_m: f32,
        /// Smallest accepted value.
        min_m: f32,
        /// Largest accepted value.
        max_m: f32,
    },
    /// A bone is (nearly) zero length: its two keypoints coincide.
    #[error("bone {bone} has zero length ({length_m} m): its keypoints coincide")]
    ZeroLengthBone {
        /// Bone name.
        bone: String,
        /// Its length in metres.
        length_m: f32,
    },
    /// Two adjacent palmar bones are (nearly) collinear, so the palm plane is undefined.
    #[error("palmar bones {a} and {b} are collinear: the palm plane between them is undefined")]
    CollinearPalmarBones {
        /// First bone name.
        a: String,
        /// Second bone name.
        b: String,
    },
    /// The palm folds back on itself so that a finger's plane normal cancels out.
    #[error(
        "the palm is folded flat on itself around the {finger} finger: its plane normal is undefined"
    )]
    FoldedPalm {
        /// Finger name.
        finger: &'static str,
    },
}

//! The errors of fitting, one module for every family: a fit that cannot run
//! ([`FitError`]), a photo's or depth image's files ([`InputError`]), 2D keypoint files
//! ([`Keypoints2dError`]) and the 2D fit ([`ImageFitError`]). Each names its input.

use crate::camera::{CameraError, DepthError};
use crate::data::DataError;
use crate::engine::EngineError;
use crate::formats::FormatError;
use crate::skeleton::SkeletonError;

/// Errors of fitting.
#[derive(Debug, thiserror::Error)]
pub enum FitError {
    /// The scan (or other input) cannot be fitted.
    #[error("{name}: {problem}")]
    Input {
        /// The file or input.
        name: String,
        /// What is wrong with it.
        problem: String,
    },
    /// A file could not be read.
    #[error(transparent)]
    Data(#[from] DataError),
    /// Initial keypoints are not a valid hand.
    #[error("initial keypoints: {0}")]
    Skeleton(#[from] SkeletonError),
    /// The model could not be used.
    #[error(transparent)]
    Engine(#[from] EngineError),
    /// The depth image (or its mask) cannot be used.
    #[error(transparent)]
    Depth(#[from] DepthError),
    /// The caller cancelled the fit.
    #[error("the fit was cancelled")]
    Cancelled,
}
/// Errors of reading a photo's or a depth image's files; each names the file.
#[derive(Debug, thiserror::Error)]
pub enum InputError {
    /// The photo cannot be read, or is not a PNG or JPEG that decodes.
    #[error(transparent)]
    Image(#[from] crate::files::FileError),
    /// There is no camera file and nothing gives the image size for the default camera.
    #[error(
        "{path}: no camera: give a camera file (K.json), or the photo (or \"image_size\" in the keypoint file) for the default camera"
    )]
    NoCamera {
        /// The keypoint file.
        path: String,
    },
    /// The camera file, or the camera against the photo or keypoints.
    #[error(transparent)]
    Camera(#[from] CameraError),
    /// The 2D keypoint file.
    #[error(transparent)]
    Keypoints(#[from] Keypoints2dError),
    /// The depth image or its mask.
    #[error(transparent)]
    Depth(#[from] DepthError),
    /// The depth image's hand as a cloud.
    #[error(transparent)]
    Cloud(#[from] FitError),
}
/// Errors of a 2D fit.
#[derive(Debug, thiserror::Error)]
pub enum ImageFitError {
    /// The 2D keypoints cannot be fitted.
    #[error("{name}: {problem}")]
    Input {
        /// The input.
        name: String,
        /// What is wrong.
        problem: String,
    },
    /// The given 3D keypoints are not a valid hand.
    #[error("3D keypoints: {0}")]
    World(SkeletonError),
    /// The hand's own skeleton given for its proportions is not a valid hand.
    #[error("the hand's skeleton (its proportions): {0}")]
    Proportions(SkeletonError),
    /// The template's rest skeleton is unusable.
    #[error("rest skeleton: {0}")]
    Rest(SkeletonError),
}
/// Errors of reading or checking 2D keypoints.
#[derive(Debug, thiserror::Error)]
pub enum Keypoints2dError {
    /// The file could not be read, or its content is unusable.
    #[error(transparent)]
    File(#[from] crate::files::FileError),
    /// Another tool's keypoint file could not be read.
    #[error(transparent)]
    Format(#[from] FormatError),
    /// The keypoints do not match the camera.
    #[error(transparent)]
    Camera(#[from] CameraError),
    /// The file holds no hand of the side asked for (or none at all).
    #[error("{path}: {problem}")]
    NoHand {
        /// The file.
        path: String,
        /// Which hand is missing, as the file's format says it.
        problem: String,
    },
}

/// Errors of fitting a video ([`crate::fit::video::VideoFitter`]); the caller adds the
/// video's name.
#[derive(Debug, thiserror::Error)]
pub enum VideoFitError {
    /// A frame is not the camera's size.
    #[error("frame {frame}: a {}×{} image, but the camera is {}×{}", image.0, image.1, camera.0, camera.1)]
    Size {
        /// The frame's index.
        frame: usize,
        /// The frame's size (px).
        image: (u32, u32),
        /// The camera's image size (px).
        camera: (u32, u32),
    },
    /// The detector failed on a frame.
    #[error("frame {frame}: {error}")]
    Detect {
        /// The frame's index.
        frame: usize,
        /// What went wrong.
        error: crate::detector::DetectError,
    },
    /// No frame was pushed.
    #[error("the video has no frames")]
    NoFrames,
    /// No hand was found and fitted in any frame.
    #[error("no hand found in any frame")]
    NoHands,
    /// Images were pushed to a fitter made for 2D keypoints.
    #[error("this fitter lifts 2D keypoints; it has no detector for images")]
    NotImages,
    /// A keypoint folder's file could not be read or does not match the camera.
    #[error(transparent)]
    Keypoints(#[from] Keypoints2dError),
    /// A keypoint folder's files do not state their image's size, and no camera was given.
    #[error("its files do not state the image's size: the camera must be given")]
    NoImageSize,
    /// The default camera of the stated image size could not be made.
    #[error(transparent)]
    Camera(#[from] CameraError),
    /// A keypoint folder's frame rate is not a positive number.
    #[error("the frame rate must be a positive number, not {fps}")]
    BadFps {
        /// The rate given.
        fps: f32,
    },
    /// The caller cancelled.
    #[error("cancelled")]
    Cancelled,
}

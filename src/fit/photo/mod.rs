//! Fitting a photo: its 2D keypoint files, the 2D fit and its synthetic benchmark.

pub mod image;
pub mod image_eval;
pub mod keypoints2d;

//! Fitting a photo: its 2D keypoint files, the 2D fit, its synthetic benchmark, and a photo's
//! hands from the detector to fits.

pub mod detected;
pub mod image;
pub mod image_eval;
pub mod keypoints2d;

//! Fitting a photo: its 2D keypoint files, the 2D fit, its synthetic benchmark, a photo's
//! hands from the detector to fits, and the evaluation on real photos with 3D truth.

mod canvas;
pub mod detected;
pub mod energy;
pub mod image;
pub mod image_eval;
pub mod keypoint_frames;
pub mod keypoints2d;
pub mod photo_eval;
pub mod prior;

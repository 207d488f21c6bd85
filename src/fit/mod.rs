//! Fitting the hand model to a point cloud or scan (the paper's reconstruction task, Table 3):
//! the keypoints, through a low-dimensional bone-length-preserving parameterisation
//! ([`params`]), and the shape code γ are optimised by gradient descent through the
//! differentiable model ([`surface`]) under a bidirectional point-to-surface distance, normal
//! agreement, joint-limit, bone-length and ‖γ − γ̄‖ terms. Robust (Huber) distances and
//! trimming make it tolerate noise, holes and outliers; iterations and time are bounded.
//!
//! Without given keypoints the hand's orientation and scale come from the cloud's principal
//! axes, and several pose and orientation hypotheses are tried on the cheap LBS surface first.
//!
//! The stages, one file each:
//! - [`params`]: the 60-parameter hand (bone-length-preserving) and its keypoints;
//! - [`surface`]: the differentiable posed surface (PHRIT or LBS);
//! - [`reverse`]: the DeformNets' hand-written reverse pass, which PHRIT fits run on;
//! - [`cloud`]: the scan or point cloud and its principal axes;
//! - `options`, `report`: what a fit is asked, and what it reports;
//! - `fitter`: what is fitted (the surface, the LBS template, the shape prior);
//! - `energy`: the energy terms and their gradients at one step;
//! - `optimise`: Adam with per-parameter rates and the descent loop;
//! - `init`: the orientation and pose hypotheses from the cloud's principal axes;
//! - `schedule`: a whole fit (hypotheses, pose phase, shape phase);
//! - `score`: distances between a fitted mesh and its scan, and confidence warnings;
//! - [`vjp`]: the posed surface's vector-Jacobian product with respect to keypoints and γ.
//! - [`harder`]: partial, outlier and holed versions of a scan, for the robustness benchmark.
//!
//! From a photo instead of a scan (2D keypoints and a pinhole camera):
//! - [`camera`]: the pinhole camera (OpenCV axes), its file and default, the projection;
//! - [`keypoints2d`]: 2D keypoint files (phrit's, OpenPose's, MediaPipe's) and their checks;
//! - [`image`]: the 2D fit (reprojection, shape and pose priors, hypotheses, LM);
//! - [`image_eval`]: its synthetic benchmark and measures (PA-MPJPE, depth error, …);
//! - [`inputs`]: a photo fit's and a depth fit's files, read and checked (CLI and studio).
//!
//! From a depth image (one camera, one side of the hand):
//! - [`depth`]: depth PNG/NPY files, masks, the crop to the hand and its back-projection;
//! - [`visibility`]: what one camera sees of the fitted surface (the one-sided terms);
//! - [`depth_eval`]: depth images rendered from held-out synthetic scans, and the measures.

pub mod camera;
pub mod cloud;
pub mod depth;
pub mod depth_eval;
mod energy;
mod fitter;
pub mod harder;
pub mod image;
pub mod image_eval;
mod init;
pub mod inputs;
pub mod keypoints2d;
mod optimise;
mod options;
pub mod params;
mod report;
pub mod reverse;
mod schedule;
mod score;
pub mod surface;
pub mod visibility;
pub mod vjp;

pub use camera::{Camera, CameraError};
pub use cloud::Cloud;
pub use depth::{DepthError, DepthImage, HandPoints, Mask};
pub use fitter::{Fitter, coarse_resolution};
pub use image::{
    ImageFit, ImageFitError, ImageFitOptions, ImageObservation, ShapePrior, fit_image,
};
pub use inputs::{DepthFiles, DepthInput, InputError, PhotoFiles, PhotoInput};
pub use keypoints2d::{Keypoints2d, Keypoints2dError, Read2dOptions};
pub use options::{FitError, FitOptions};
pub use report::{FitResult, Progress, StageTime, Terms};
pub use score::{FitScores, confidence_warnings, score, score_from};
pub use surface::DiffSurface;
pub use vjp::{PoseGradient, PoseVjp};

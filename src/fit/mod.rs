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
//! - [`surface`]: the differentiable posed surface (PHRIT through autodiff, or LBS);
//! - [`cloud`]: the scan or point cloud and its principal axes;
//! - [`energy`]: the energy terms and their gradients at one step;
//! - [`optimise`]: Adam with per-parameter rates and the descent loop;
//! - [`init`]: the orientation and pose hypotheses from the cloud's principal axes;
//! - [`schedule`]: a whole fit (hypotheses, pose phase, shape phase);
//! - [`score`]: distances between a fitted mesh and its scan, and confidence warnings.

pub mod cloud;
mod energy;
mod init;
mod optimise;
pub mod params;
mod schedule;
mod score;
pub mod surface;

use std::time::Duration;

use glam::Vec3;

use crate::data::DataError;
use crate::engine::EngineError;
use crate::hand::Hand;
use crate::skeleton::{NUM_KEYPOINTS, Skeleton, SkeletonError};
pub use cloud::Cloud;
pub use energy::Terms;
pub use score::{FitScores, confidence_warnings, score};
pub use surface::DiffSurface;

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
    /// The caller cancelled the fit.
    #[error("the fit was cancelled")]
    Cancelled,
}

/// Settings of a fit.
#[derive(Clone, Debug)]
pub struct FitOptions {
    /// Which hand the scan shows.
    pub hand: Hand,
    /// Initial keypoints (world, mediapipe order), if known.
    pub keypoints: Option<[Vec3; NUM_KEYPOINTS]>,
    /// Gradient steps of the main fit.
    pub iterations: usize,
    /// Gradient steps per orientation/pose hypothesis (without keypoints).
    pub hypothesis_iterations: usize,
    /// Wall-clock bound of the whole fit.
    pub time_limit: Duration,
    /// Scan points sampled per step for the scan → model term.
    pub samples: usize,
    /// Fraction of the worst scan → model residuals dropped (outliers).
    pub trim: f32,
    /// Fraction of the worst model → scan residuals dropped (holes).
    pub trim_model: f32,
    /// Huber threshold (mm).
    pub huber_mm: f32,
    /// Whether γ is optimised (PHRIT only).
    pub fit_shape: bool,
    /// Random seed (sampling).
    pub seed: u64,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            hand: Hand::Right,
            keypoints: None,
            iterations: 150,
            hypothesis_iterations: 30,
            time_limit: Duration::from_secs(300),
            samples: 2000,
            trim: 0.0,
            trim_model: 0.2,
            huber_mm: 2.0,
            fit_shape: true,
            seed: 1,
        }
    }
}

/// What the progress callback sees.
#[derive(Clone, Debug)]
pub struct Progress {
    /// `hypotheses` or `fit`.
    pub stage: &'static str,
    /// Step within the stage.
    pub step: usize,
    /// Steps of the stage.
    pub steps: usize,
    /// Current energy.
    pub terms: Terms,
    /// Current keypoints (world, for the requested hand).
    pub keypoints: [Vec3; NUM_KEYPOINTS],
    /// Current γ (empty for LBS).
    pub gamma: Vec<f32>,
}

/// A fit's outcome.
#[derive(Clone, Debug)]
pub struct FitResult {
    /// Fitted keypoints (world, mediapipe order, for [`FitResult::hand`]).
    pub keypoints: [Vec3; NUM_KEYPOINTS],
    /// The hand.
    pub hand: Hand,
    /// The fitted shape code (PHRIT), or `None` (LBS).
    pub gamma: Option<Vec<f32>>,
    /// Final energy.
    pub terms: Terms,
    /// Steps run in the main fit.
    pub iterations: usize,
    /// Wall-clock seconds.
    pub seconds: f32,
    /// Which initial hypothesis won (`keypoints` when given).
    pub hypothesis: String,
    /// Whether the time limit cut the fit short.
    pub timed_out: bool,
}

/// What is fitted: a differentiable surface over the template's rest skeleton, the LBS
/// template for choosing hypotheses, and the prior shape code γ̄.
pub struct Fitter {
    rest: Skeleton,
    surface: DiffSurface,
    lbs: DiffSurface,
    mean_gamma: Vec<f32>,
}

impl Fitter {
    /// A fitter moving `surface` over the template rest skeleton `rest`, with `lbs` (the
    /// template under LBS) for hypotheses and `mean_gamma` as the shape prior.
    pub fn new(
        rest: &Skeleton,
        surface: DiffSurface,
        lbs: DiffSurface,
        mean_gamma: Vec<f32>,
    ) -> Fitter {
        Fitter {
            rest: rest.clone(),
            surface,
            lbs,
            mean_gamma,
        }
    }

    /// The LBS baseline: the template moved by linear blend skinning (no shape code).
    pub fn lbs(template: &crate::Template) -> Fitter {
        let canonical = crate::model::infer::Canonical::template(template);
        let surface = DiffSurface::lbs(&canonical, &template.rest);
        let lbs = DiffSurface::lbs(&canonical, &template.rest);
        Fitter::new(&template.rest, surface, lbs, Vec::new())
    }

    /// PHRIT: `model`'s canonical mesh at `resolution` (cached) moved through the training
    /// framework with autodiff; the mean training code is the shape prior.
    pub fn phrit(
        model: &crate::engine::LoadedModel,
        template: &crate::Template,
        resolution: usize,
    ) -> Result<Fitter, FitError> {
        let folder = model.folder().map_err(|e| FitError::Input {
            name: model.source.clone(),
            problem: format!("cannot unpack: {e}"),
        })?;
        let dir = folder.path();
        let device = burn::tensor::Device::flex().autodiff();
        let (net, _, _) = crate::train::load_model(dir, &device).map_err(|e| FitError::Input {
            name: dir.display().to_string(),
            problem: e.to_string(),
        })?;
        let canonical = model.canonical(template, resolution)?;
        let surface = DiffSurface::phrit(&net, &device, &canonical, &template.rest);
        let lbs = DiffSurface::lbs(
            &crate::model::infer::Canonical::template(template),
            &template.rest,
        );
        Ok(Fitter::new(
            &template.rest,
            surface,
            lbs,
            model.gamma(None)?,
        ))
    }

    /// Whether the surface has a shape code.
    pub fn has_shape_code(&self) -> bool {
        self.surface.has_shape_code()
    }
}

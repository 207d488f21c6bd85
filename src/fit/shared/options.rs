//! What a fit is asked to do, and how it can fail.

use std::time::{Duration, Instant};

use glam::Vec3;

use crate::hand::Hand;
use crate::skeleton::NUM_KEYPOINTS;

/// One fit's fixed inputs, the same for each of its descents: the evidence, the options and
/// the deadline.
#[derive(Clone, Copy)]
pub(in crate::fit) struct Task<'a> {
    /// The scan or point cloud fitted.
    pub(in crate::fit) cloud: &'a crate::fit::shared::cloud::Cloud,
    /// The fit's settings.
    pub(in crate::fit) opts: &'a FitOptions,
    /// When the fit must stop.
    pub(in crate::fit) deadline: Instant,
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
    /// Steps every hypothesis gets before all but the best [`Self::hypotheses_kept`] are
    /// dropped (successive halving); 15 of 45 by default (docs/fitting.md says why).
    pub hypothesis_probe: usize,
    /// Hypotheses that get all [`Self::hypothesis_iterations`] steps (2 by default).
    pub hypotheses_kept: usize,
    /// Gradient steps of each alternative finger pose tried after the hypotheses (30 by
    /// default).
    pub finger_iterations: usize,
    /// A finger alternative whose data energy has stayed at or above this multiple of the
    /// best state's for a third of its steps is dropped (`None`: every alternative runs all its
    /// steps); 2.5 by default, `None` for one-sided clouds.
    pub finger_give_up: Option<f32>,
    /// How many of the best starts (after the hypotheses) get the finger search and the whole
    /// fit, the lowest final energy kept: 1, or 2 for one-sided clouds.
    pub final_starts: usize,
    /// Wall-clock bound of the whole fit.
    pub time_limit: Duration,
    /// Scan points sampled per step for the scan → model term.
    pub samples: usize,
    /// Scan points sampled per step while the start is chosen (hypotheses and finger
    /// alternatives), which needs less precision than the fit itself (1,000 by default).
    pub hypothesis_samples: usize,
    /// Every how many model vertices one is paired with the scan (model → scan term).
    pub model_stride: usize,
    /// [`Self::model_stride`] while the start is chosen.
    pub hypothesis_model_stride: usize,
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
    /// Where the cloud was seen from, when it shows one side of the hand only (a depth
    /// camera's centre, in the cloud's coordinates): only the fitted surface visible from
    /// there is asked to lie on the cloud, and the unseen back goes free.
    pub viewpoint: Option<Vec3>,
}

impl FitOptions {
    /// The settings for a cloud seen from `eye` only (a depth image, a partial scan): the
    /// one-sided terms, and a longer runoff among the hypotheses (every hypothesis 30 steps,
    /// the best 5 another 60, each finger alternative 45, all on as many samples and vertices
    /// as the fit), the best 2 starts fitted in full.
    pub fn seen_from(eye: Vec3) -> FitOptions {
        FitOptions {
            viewpoint: Some(eye),
            hypothesis_iterations: 90,
            hypothesis_probe: 30,
            hypotheses_kept: 5,
            finger_iterations: 45,
            finger_give_up: None,
            hypothesis_samples: 2000,
            hypothesis_model_stride: 1,
            final_starts: 2,
            ..FitOptions::default()
        }
    }
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            hand: Hand::Right,
            keypoints: None,
            iterations: 150,
            hypothesis_iterations: 45,
            hypothesis_probe: 15,
            hypotheses_kept: 2,
            finger_iterations: 30,
            finger_give_up: Some(2.5),
            final_starts: 1,
            time_limit: Duration::from_secs(300),
            samples: 2000,
            hypothesis_samples: 1000,
            model_stride: 1,
            hypothesis_model_stride: 2,
            trim: 0.0,
            trim_model: 0.2,
            huber_mm: 2.0,
            fit_shape: true,
            seed: 1,
            viewpoint: None,
        }
    }
}

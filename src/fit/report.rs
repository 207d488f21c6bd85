//! What a fit reports: the energy terms, the progress seen at each step, and the outcome.

use glam::Vec3;
use serde::Serialize;

use crate::hand::Hand;
use crate::skeleton::NUM_KEYPOINTS;

/// The energy terms at one step.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct Terms {
    /// Mean robust scan → model distance (Huber, mm²-like).
    pub scan_to_model: f32,
    /// Mean robust model → scan distance.
    pub model_to_scan: f32,
    /// Normal disagreement, weighted.
    pub normal: f32,
    /// Joint-limit prior, weighted.
    pub limits: f32,
    /// Bone-length prior, weighted.
    pub lengths: f32,
    /// ‖γ − γ̄‖² prior, weighted.
    pub shape: f32,
}

impl Terms {
    /// The total energy.
    pub fn total(&self) -> f32 {
        self.scan_to_model
            + self.model_to_scan
            + self.normal
            + self.limits
            + self.lengths
            + self.shape
    }
    /// The data terms only.
    pub fn data(&self) -> f32 {
        self.scan_to_model + self.model_to_scan + self.normal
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

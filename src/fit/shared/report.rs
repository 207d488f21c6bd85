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
    /// Where the time went: each stage's steps and seconds, in order.
    pub stages: Vec<StageTime>,
}

/// One stage of a fit (`hypotheses`, `fingers`, `fit, coarse`, `fit`): its steps and
/// wall-clock seconds.
#[derive(Clone, Debug, Serialize)]
pub struct StageTime {
    /// The stage, as [`Progress::stage`] names it.
    pub stage: &'static str,
    /// Steps taken in it.
    pub steps: usize,
    /// Seconds spent in it.
    pub seconds: f32,
}

/// Counts a fit's steps and times per stage from its progress reports.
pub(in crate::fit) struct StageClock {
    stages: Vec<StageTime>,
    since: std::time::Instant,
}

impl StageClock {
    /// A clock started now.
    pub(in crate::fit) fn start() -> StageClock {
        StageClock {
            stages: Vec::new(),
            since: std::time::Instant::now(),
        }
    }
    /// Notes one step of `stage`.
    pub(in crate::fit) fn tick(&mut self, stage: &'static str) {
        let now = std::time::Instant::now();
        if let Some(last) = self.stages.last_mut() {
            last.seconds += (now - self.since).as_secs_f32();
        }
        self.since = now;
        match self.stages.last_mut() {
            Some(last) if last.stage == stage => last.steps += 1,
            _ => self.stages.push(StageTime {
                stage,
                steps: 1,
                seconds: 0.0,
            }),
        }
    }
    /// The stages, the last one closed now.
    pub(in crate::fit) fn finish(mut self) -> Vec<StageTime> {
        if let Some(last) = self.stages.last_mut() {
            last.seconds += self.since.elapsed().as_secs_f32();
        }
        self.stages
    }
}

//! The studio's background fit: a thread running [`crate::fit::Fitter::fit`] against a loaded
//! scan, streaming its progress (keypoints and γ at every step, for a live preview) over a
//! channel, cancellable at any step; and the error heat-map colours of a mesh against a scan.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;

use glam::Vec3;
use rayon::prelude::*;

use crate::engine::LoadedModel;
use crate::fit::{Cloud, FitError, FitOptions, FitResult, Fitter};
use crate::skeleton::NUM_KEYPOINTS;
use crate::template::Template;

/// Distance (mm) shown as the hottest heat-map colour.
pub const HEAT_MAX_MM: f32 = 5.0;

/// What the fit thread reports.
#[derive(Clone, Debug)]
pub enum FitMessage {
    /// One step done.
    Progress {
        /// Stage name (`hypotheses`, `fingers`, `fit`).
        stage: &'static str,
        /// Step within the stage.
        step: usize,
        /// Steps of the stage.
        steps: usize,
        /// Energy after the step.
        energy: f32,
        /// Current keypoints (world).
        keypoints: [Vec3; NUM_KEYPOINTS],
        /// Current γ (empty for LBS).
        gamma: Vec<f32>,
    },
    /// The fit ended (an error string for failures; `Err(None)` when cancelled).
    Done(Result<FitResult, Option<String>>),
}

/// A running fit.
pub struct FitJob {
    rx: mpsc::Receiver<FitMessage>,
    cancel: Arc<AtomicBool>,
}

impl FitJob {
    /// Starts fitting `scan`, with the PHRIT `model` (its canonical mesh at `resolution`) or
    /// LBS when `None`. `wake` is called after each message (to repaint the UI).
    pub fn start(
        scan: Arc<Cloud>,
        template: Template,
        model: Option<LoadedModel>,
        resolution: usize,
        opts: FitOptions,
        wake: Box<dyn Fn() + Send>,
    ) -> FitJob {
        let (tx, rx) = mpsc::channel();
        let cancel = Arc::new(AtomicBool::new(false));
        let flag = cancel.clone();
        std::thread::spawn(move || {
            let fitter = match &model {
                Some(m) => Fitter::phrit(m, &template, resolution),
                None => Ok(Fitter::lbs(&template)),
            };
            let result = fitter.and_then(|f| {
                f.fit(&scan, &opts, &mut |p| {
                    let _ = tx.send(FitMessage::Progress {
                        stage: p.stage,
                        step: p.step,
                        steps: p.steps,
                        energy: p.terms.total(),
                        keypoints: p.keypoints,
                        gamma: p.gamma.clone(),
                    });
                    wake();
                    !flag.load(Ordering::Relaxed)
                })
            });
            let _ = tx.send(FitMessage::Done(result.map_err(|e| match e {
                FitError::Cancelled => None,
                e => Some(e.to_string()),
            })));
            wake();
        });
        FitJob { rx, cancel }
    }

    /// Asks the fit to stop after its current step.
    pub fn cancel(&self) {
        self.cancel.store(true, Ordering::Relaxed);
    }

    /// Messages received since the last call.
    pub fn poll(&self) -> Vec<FitMessage> {
        self.rx.try_iter().collect()
    }

    /// Waits for the next message (tests and scripts).
    pub fn wait(&self) -> Option<FitMessage> {
        self.rx.recv().ok()
    }
}

/// Heat-map colour of a distance: blue (0) → green → yellow → red ([`HEAT_MAX_MM`] and more).
pub fn heat_colour(mm: f32) -> [f32; 3] {
    let t = (mm / HEAT_MAX_MM).clamp(0.0, 1.0);
    let stops = [
        [0.15, 0.3, 0.9],
        [0.1, 0.8, 0.3],
        [0.95, 0.85, 0.1],
        [0.9, 0.15, 0.1],
    ];
    let x = t * 3.0;
    let i = (x as usize).min(2);
    let f = x - i as f32;
    std::array::from_fn(|k| stops[i][k] * (1.0 - f) + stops[i + 1][k] * f)
}

/// Per vertex: its distance (mm) to the nearest scan point.
pub fn distances_mm(positions: &[Vec3], scan: &Cloud) -> Vec<f32> {
    positions
        .par_iter()
        .map(|p| scan.nearest(*p).1.sqrt() * 1e3)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn heat_colours_run_from_blue_to_red() {
        let cold = heat_colour(0.0);
        let hot = heat_colour(HEAT_MAX_MM * 2.0);
        assert!(cold[2] > cold[0]);
        assert!(hot[0] > hot[2]);
        assert_eq!(heat_colour(HEAT_MAX_MM), hot);
        let mid = heat_colour(HEAT_MAX_MM / 3.0);
        assert!(mid[1] > mid[0] && mid[1] > mid[2]);
    }
}

//! The two networks, run by tract: MediaPipe's palm detector and full hand-landmark model,
//! rewritten once from the `.tflite` files of the `mediapipe` 0.10.21 wheel into float32
//! `.tflite` files that tract-tflite reads (`assets/detector/convert.sh`), bundled in the
//! binary.

use std::sync::Arc;

use tract_tflite::prelude::*;

use super::error::DetectError;
use super::landmarks::{LANDMARK_INPUT, RawLandmarks};
use super::palm::{BOX_VALUES, NUM_ANCHORS, PALM_INPUT};
use crate::skeleton::NUM_KEYPOINTS;

/// The palm detector (`palm_detection_full.tflite`, float32).
const PALM_TFLITE: &[u8] = include_bytes!("../../assets/detector/palm_detection_full.tflite");

/// The hand-landmark model (`hand_landmark_full.tflite`, float32).
const LANDMARK_TFLITE: &[u8] = include_bytes!("../../assets/detector/hand_landmark_full.tflite");

/// A network ready to run on tract.
type Plan = Arc<TypedRunnableModel>;

/// Loads a TFLite network with one `[1, side, side, 3]` float input and optimises it.
fn load(name: &str, bytes: &[u8], side: usize) -> Result<Plan, DetectError> {
    let fail = |e: TractError| DetectError::Network {
        network: name.to_string(),
        problem: format!("{e:#}"),
    };
    tract_tflite::tflite()
        .model_for_read(&mut std::io::Cursor::new(bytes))
        .and_then(|m| m.with_input_fact(0, f32::fact([1, side, side, 3])))
        .and_then(|m| m.into_optimized())
        .and_then(|m| m.into_runnable())
        .map_err(fail)
}

/// Runs `plan` on one `side` × `side` RGB tensor and returns its outputs as flat vectors.
fn run(
    name: &str,
    plan: &Plan,
    input: Vec<f32>,
    side: usize,
) -> Result<Vec<Vec<f32>>, DetectError> {
    let fail = |e: TractError| DetectError::Network {
        network: name.to_string(),
        problem: format!("{e:#}"),
    };
    let tensor = Tensor::from_shape(&[1, side, side, 3], &input).map_err(fail)?;
    let outputs = plan.run(tvec!(tensor.into())).map_err(fail)?;
    outputs
        .iter()
        .map(|o| {
            o.try_as_plain_ram()
                .and_then(|v| v.as_slice::<f32>().map(<[f32]>::to_vec))
                .map_err(fail)
        })
        .collect()
}

/// The palm detector and the landmark model, loaded once.
pub struct Networks {
    palm: Plan,
    landmark: Plan,
}

impl std::fmt::Debug for Networks {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Networks(palm_detection_full, hand_landmark_full)")
    }
}

impl Networks {
    /// Loads the bundled networks.
    pub fn bundled() -> Result<Networks, DetectError> {
        Ok(Networks {
            palm: load("palm_detection_full", PALM_TFLITE, PALM_INPUT)?,
            landmark: load("hand_landmark_full", LANDMARK_TFLITE, LANDMARK_INPUT)?,
        })
    }

    /// The palm detector on a `[192 · 192 · 3]` tensor: the boxes `[2016 · 18]` and the raw
    /// scores `[2016]`.
    pub fn palm(&self, input: Vec<f32>) -> Result<(Vec<f32>, Vec<f32>), DetectError> {
        let name = "palm_detection_full";
        let mut out = run(name, &self.palm, input, PALM_INPUT)?;
        let bad = |problem: String| DetectError::Network {
            network: name.to_string(),
            problem,
        };
        if out.len() != 2 {
            return Err(bad(format!("{} outputs; expected 2", out.len())));
        }
        let scores = out.pop().unwrap_or_default();
        let boxes = out.pop().unwrap_or_default();
        if boxes.len() != NUM_ANCHORS * BOX_VALUES || scores.len() != NUM_ANCHORS {
            return Err(bad(format!(
                "outputs of {} and {} values; expected {} and {NUM_ANCHORS}",
                boxes.len(),
                scores.len(),
                NUM_ANCHORS * BOX_VALUES
            )));
        }
        Ok((boxes, scores))
    }

    /// The landmark model on a `[224 · 224 · 3]` tensor.
    pub fn landmarks(&self, input: Vec<f32>) -> Result<RawLandmarks, DetectError> {
        let name = "hand_landmark_full";
        let out = run(name, &self.landmark, input, LANDMARK_INPUT)?;
        let n = 3 * NUM_KEYPOINTS;
        match out.as_slice() {
            [l, p, h, w] if l.len() == n && p.len() == 1 && h.len() == 1 && w.len() == n => {
                Ok(RawLandmarks {
                    landmarks: l.clone(),
                    presence: p[0],
                    handedness: h[0],
                    world: w.clone(),
                })
            }
            _ => Err(DetectError::Network {
                network: name.to_string(),
                problem: format!(
                    "outputs of {:?} values; expected [63, 1, 1, 63]",
                    out.iter().map(Vec::len).collect::<Vec<_>>()
                ),
            }),
        }
    }
}

//! The palm detector's side of the pipeline, as MediaPipe's `PalmDetectionCpu` graph runs it:
//! the SSD anchors, the decoding of the network's 2016 boxes (each with 7 palm keypoints), the
//! weighted non-maximum suppression, the letterbox removal, and the hand rectangle a palm
//! gives the landmark model.

use glam::Vec2;

use super::rect::NormRect;
use super::tensor::Padding;

/// The palm detector's input side (px).
pub const PALM_INPUT: usize = 192;

/// Anchors (one per network box).
pub const NUM_ANCHORS: usize = 2016;

/// Values per network box: the box (centre x, y, width, height) and 7 keypoints (x, y).
pub const BOX_VALUES: usize = 18;

/// Keypoints per palm: the wrist's centre first, the middle finger's knuckle third.
pub const PALM_KEYPOINTS: usize = 7;

/// Scores are clipped to ±this before the sigmoid.
const SCORE_CLIP: f32 = 100.0;

/// Boxes overlapping a kept one by more than this (intersection over union) are merged into
/// it.
const NMS_OVERLAP: f32 = 0.3;

/// One palm found, in the image's unit square (x right, y down).
#[derive(Clone, Debug, PartialEq)]
pub struct Palm {
    /// The detector's score in [0, 1].
    pub score: f32,
    /// The box's smallest corner.
    pub min: Vec2,
    /// The box's size.
    pub size: Vec2,
    /// The palm keypoints.
    pub keypoints: [Vec2; PALM_KEYPOINTS],
}

/// The anchors' centres in the input's unit square (MediaPipe's `SsdAnchorsCalculator` with
/// the palm model's options: four layers of strides 8, 16, 16, 16, two anchors of fixed unit
/// size per layer and cell, the layers of one stride sharing their cells).
pub fn anchors() -> Vec<Vec2> {
    let strides = [8usize, 16, 16, 16];
    let mut out = Vec::with_capacity(NUM_ANCHORS);
    let mut layer = 0;
    while layer < strides.len() {
        let stride = strides[layer];
        let mut last = layer;
        while last < strides.len() && strides[last] == stride {
            last += 1;
        }
        let per_cell = 2 * (last - layer);
        let side = PALM_INPUT.div_ceil(stride);
        for y in 0..side {
            for x in 0..side {
                let c = Vec2::new(
                    (x as f32 + 0.5) / side as f32,
                    (y as f32 + 0.5) / side as f32,
                );
                out.extend(std::iter::repeat_n(c, per_cell));
            }
        }
        layer = last;
    }
    out
}

fn sigmoid(x: f32) -> f32 {
    1.0 / (1.0 + (-x).exp())
}

/// Decodes the network's outputs into palms scoring at least `min_score`, in the padded
/// input's unit square (MediaPipe's `TensorsToDetectionsCalculator`).
///
/// # Shapes
/// - `boxes`: `[NUM_ANCHORS * BOX_VALUES]`
/// - `scores`: `[NUM_ANCHORS]`
pub fn decode(boxes: &[f32], scores: &[f32], anchors: &[Vec2], min_score: f32) -> Vec<Palm> {
    let scale = PALM_INPUT as f32;
    let mut out = Vec::new();
    for (i, anchor) in anchors.iter().enumerate() {
        let score = sigmoid(scores[i].clamp(-SCORE_CLIP, SCORE_CLIP));
        if score < min_score {
            continue;
        }
        let b = &boxes[i * BOX_VALUES..(i + 1) * BOX_VALUES];
        let center = Vec2::new(b[0], b[1]) / scale + *anchor;
        let size = Vec2::new(b[2], b[3]) / scale;
        if !(size.x >= 0.0 && size.y >= 0.0) {
            continue;
        }
        let keypoints =
            std::array::from_fn(|k| Vec2::new(b[4 + 2 * k], b[5 + 2 * k]) / scale + *anchor);
        let min = center - size / 2.0;
        // MediaPipe stores the corners and takes the size back from them.
        let max = center + size / 2.0;
        out.push(Palm {
            score,
            min,
            size: max - min,
            keypoints,
        });
    }
    out
}

/// Intersection over union of two boxes given by corner and size.
fn iou(a_min: Vec2, a_size: Vec2, b_min: Vec2, b_size: Vec2) -> f32 {
    let lo = a_min.max(b_min);
    let hi = (a_min + a_size).min(b_min + b_size);
    if hi.x < lo.x || hi.y < lo.y {
        return 0.0;
    }
    let inter = (hi - lo).x * (hi - lo).y;
    let union = a_size.x * a_size.y + b_size.x * b_size.y - inter;
    if union > 0.0 { inter / union } else { 0.0 }
}

/// MediaPipe's weighted non-maximum suppression: the best remaining palm and every palm
/// overlapping it by more than 0.3 (IoU) become one palm, their boxes and keypoints
/// averaged by score, with the best one's score; best first.
pub fn suppress(mut palms: Vec<Palm>) -> Vec<Palm> {
    palms.sort_by(|a, b| b.score.total_cmp(&a.score));
    let mut out = Vec::new();
    while let Some(best) = palms.first().cloned() {
        let (merged, rest): (Vec<Palm>, Vec<Palm>) = palms
            .into_iter()
            .partition(|p| iou(p.min, p.size, best.min, best.size) > NMS_OVERLAP);
        if merged.is_empty() {
            // A box of no area overlaps nothing, not even itself: MediaPipe keeps it as it is
            // and stops.
            out.push(best);
            break;
        }
        let total: f32 = merged.iter().map(|p| p.score).sum();
        let mut min = Vec2::ZERO;
        let mut max = Vec2::ZERO;
        let mut keypoints = [Vec2::ZERO; PALM_KEYPOINTS];
        for p in &merged {
            min += p.min * p.score;
            max += (p.min + p.size) * p.score;
            for (k, kp) in keypoints.iter_mut().enumerate() {
                *kp += p.keypoints[k] * p.score;
            }
        }
        let (min, max) = (min / total, max / total);
        out.push(Palm {
            score: best.score,
            min,
            size: max - min,
            keypoints: keypoints.map(|k| k / total),
        });
        palms = rest;
    }
    out
}

impl Palm {
    /// The palm in the image's unit square, taken out of the letterboxed input.
    pub fn without_padding(&self, pad: &Padding) -> Palm {
        Palm {
            score: self.score,
            min: pad.remove(self.min),
            size: self.size * Vec2::new(pad.x_scale(), pad.y_scale()),
            keypoints: self.keypoints.map(|k| pad.remove(k)),
        }
    }

    /// The rectangle the landmark model reads for this palm (MediaPipe's
    /// `PalmDetectionDetectionToRoi`): the box turned so that the wrist-to-middle-knuckle line
    /// points up, shifted half a box towards the fingers, squared on its longer side and
    /// scaled 2.6 times, in an image of `size` pixels.
    pub fn hand_rect(&self, size: (u32, u32)) -> NormRect {
        let (w, h) = (size.0 as f32, size.1 as f32);
        let (p0, p2) = (self.keypoints[0], self.keypoints[2]);
        let rotation = NormRect::upright_rotation(
            Vec2::new(p0.x * w, p0.y * h),
            Vec2::new(p2.x * w, p2.y * h),
        );
        NormRect {
            center: self.min + self.size / 2.0,
            size: self.size,
            rotation,
        }
        .transformed(size, 2.6, -0.5)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn anchors_cover_the_input_as_mediapipe_lays_them_out() {
        let a = anchors();
        assert_eq!(a.len(), NUM_ANCHORS);
        // 24 × 24 cells of stride 8 with 2 anchors each, then 12 × 12 cells with 6.
        assert_eq!(a[0], Vec2::splat(0.5 / 24.0));
        assert_eq!(a[1], a[0]);
        assert_eq!(a[2], Vec2::new(1.5 / 24.0, 0.5 / 24.0));
        assert_eq!(a[1152], Vec2::splat(0.5 / 12.0));
        assert_eq!(a[1157], a[1152]);
        assert_eq!(a[1158], Vec2::new(1.5 / 12.0, 0.5 / 12.0));
        assert_eq!(a[2015], Vec2::splat(11.5 / 12.0));
    }

    fn palm(score: f32, x: f32) -> Palm {
        Palm {
            score,
            min: Vec2::new(x, 0.0),
            size: Vec2::splat(1.0),
            keypoints: [Vec2::new(x, 0.0); PALM_KEYPOINTS],
        }
    }

    #[test]
    fn overlapping_palms_merge_weighted_by_score_and_apart_ones_stay() {
        let out = suppress(vec![palm(0.6, 0.2), palm(0.9, 0.0), palm(0.7, 5.0)]);
        assert_eq!(out.len(), 2);
        assert_eq!(out[0].score, 0.9);
        let x = (0.9 * 0.0 + 0.6 * 0.2) / 1.5;
        assert!((out[0].min.x - x).abs() < 1e-6);
        assert!((out[0].keypoints[3].x - x).abs() < 1e-6);
        assert_eq!(out[1].min.x, 5.0);
    }

    #[test]
    fn decoding_adds_the_anchor_and_drops_low_scores() {
        let anchors = vec![Vec2::new(0.25, 0.5), Vec2::new(0.75, 0.5)];
        let mut boxes = vec![0f32; 2 * BOX_VALUES];
        boxes[0] = 19.2; // +0.1 in x
        boxes[2] = 96.0; // width 0.5
        boxes[3] = 48.0; // height 0.25
        boxes[4] = -19.2; // keypoint 0 at x − 0.1
        let out = decode(&boxes, &[3.0, -3.0], &anchors, 0.5);
        assert_eq!(out.len(), 1);
        let p = &out[0];
        assert!((p.min - Vec2::new(0.35 - 0.25, 0.5 - 0.125)).length() < 1e-6);
        assert!((p.size - Vec2::new(0.5, 0.25)).length() < 1e-6);
        assert!((p.keypoints[0] - Vec2::new(0.15, 0.5)).length() < 1e-6);
        assert!((p.score - sigmoid(3.0)).abs() < 1e-6);
    }
}

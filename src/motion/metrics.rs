//! How clean a clip is: jitter, the spread of each bone's length over the clip, and the
//! keypoint error against a reference clip. All in metres (or a fraction, for the spread).

use super::Frame;
use super::clip::bone_length;
use crate::skeleton::NUM_BONES;

/// Jitter: the mean norm of the second difference `p[t+1] − 2 p[t] + p[t−1]` over every
/// keypoint and inner frame (metres per frame²); 0 for clips under three frames.
pub fn jitter(frames: &[Frame]) -> f32 {
    if frames.len() < 3 {
        return 0.0;
    }
    let mut sum = 0.0f64;
    let mut count = 0usize;
    for w in frames.windows(3) {
        for ((a, b), c) in w[0].iter().zip(&w[1]).zip(&w[2]) {
            sum += f64::from((*c - 2.0 * *b + *a).length());
            count += 1;
        }
    }
    (sum / count as f64) as f32
}

/// Per bone, the coefficient of variation of its length over the clip (standard deviation
/// over mean; 0 for a bone of zero mean length).
pub fn bone_length_cv(frames: &[Frame]) -> [f32; NUM_BONES] {
    std::array::from_fn(|b| {
        let l: Vec<f64> = frames
            .iter()
            .map(|f| f64::from(bone_length(f, b)))
            .collect();
        let n = l.len().max(1) as f64;
        let mean = l.iter().sum::<f64>() / n;
        let var = l.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n;
        if mean > 0.0 {
            (var.sqrt() / mean) as f32
        } else {
            0.0
        }
    })
}

/// Per bone, its mean length over the clip (metres).
pub fn mean_bone_lengths(frames: &[Frame]) -> [f32; NUM_BONES] {
    std::array::from_fn(|b| {
        let s: f64 = frames.iter().map(|f| f64::from(bone_length(f, b))).sum();
        (s / frames.len().max(1) as f64) as f32
    })
}

/// The mean distance between corresponding keypoints of two clips (metres); `None` when
/// their frame counts differ or they are empty.
pub fn keypoint_error(a: &[Frame], b: &[Frame]) -> Option<f32> {
    if a.len() != b.len() || a.is_empty() {
        return None;
    }
    let mut sum = 0.0f64;
    for (fa, fb) in a.iter().zip(b) {
        for (pa, pb) in fa.iter().zip(fb) {
            sum += f64::from((*pa - *pb).length());
        }
    }
    Some((sum / (a.len() * a[0].len()) as f64) as f32)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use glam::Vec3;

    #[test]
    fn a_straight_line_has_no_jitter_and_a_fixed_skeleton_no_spread() {
        let frames: Vec<Frame> = (0..10)
            .map(|i| std::array::from_fn(|j| Vec3::new(0.01 * i as f32, 0.02 * j as f32, 0.0)))
            .collect();
        assert_relative_eq!(jitter(&frames), 0.0, epsilon = 1e-6);
        assert!(bone_length_cv(&frames).iter().all(|&c| c < 1e-5));
        assert_eq!(keypoint_error(&frames, &frames), Some(0.0));
        assert_eq!(keypoint_error(&frames, &frames[1..]), None);
    }
}

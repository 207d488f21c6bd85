//! One skeleton per clip: a person's bone lengths do not change within a clip, detector
//! output does, and PHRIT's shape follows bone lengths. So the clip gets one set of 20 bone
//! lengths (the per-bone median over frames, robust to the odd bad frame), and every frame is
//! re-posed to it from the wrist outwards, keeping each bone's direction.
//!
//! Noise inflates a measured length (noise across a bone of length L adds about σ²/L), so
//! [`estimate_bone_lengths`] takes the medians on a lightly smoothed copy of the clip.

use glam::Vec3;

use super::Frame;
use crate::skeleton::NUM_BONES;
use crate::skeleton::topology::BONES;

/// The length of bone `b` in `frame` (metres).
pub fn bone_length(frame: &Frame, b: usize) -> f32 {
    let (i, j) = BONES[b];
    (frame[j] - frame[i]).length()
}

/// The median of `values` (the mean of the middle two for an even count); `None` when
/// empty. Non-finite values are left out.
pub fn median(values: &mut Vec<f32>) -> Option<f32> {
    values.retain(|v| v.is_finite());
    if values.is_empty() {
        return None;
    }
    values.sort_by(f32::total_cmp);
    let n = values.len();
    Some(if n % 2 == 1 {
        values[n / 2]
    } else {
        0.5 * (values[n / 2 - 1] + values[n / 2])
    })
}

/// The clip's bone lengths: per bone, the median of its length over `frames` (0 for a bone
/// with no finite length in any frame).
pub fn clip_bone_lengths(frames: &[Frame]) -> [f32; NUM_BONES] {
    std::array::from_fn(|b| {
        let mut l: Vec<f32> = frames.iter().map(|f| bone_length(f, b)).collect();
        median(&mut l).unwrap_or(0.0)
    })
}

/// Frames of the estimation copy's smoothing: the Gaussian local fit's standard deviation.
const ESTIMATE_SIGMA_FRAMES: f32 = 3.0;

/// The clip's bone lengths, robustly: per bone, the median length over the frames of a copy
/// of the clip smoothed in position (a quadratic local fit over ±9 frames), which removes
/// most of the upward bias that noise gives raw lengths. Clips under five frames use
/// [`clip_bone_lengths`] directly.
pub fn estimate_bone_lengths(frames: &[Frame]) -> [f32; NUM_BONES] {
    if frames.len() < 5 {
        return clip_bone_lengths(frames);
    }
    let index: Vec<f32> = (0..frames.len()).map(|i| i as f32).collect();
    let signal: Vec<[f32; 63]> = frames
        .iter()
        .map(|f| std::array::from_fn(|k| f[k / 3][k % 3]))
        .collect();
    let opts = super::smooth::OfflineOptions {
        sigma_s: ESTIMATE_SIGMA_FRAMES,
        degree: 2,
    };
    match super::smooth::offline(&signal, &index, &opts) {
        Ok(s) => {
            let smoothed: Vec<Frame> = s
                .iter()
                .map(|c| std::array::from_fn(|j| Vec3::new(c[3 * j], c[3 * j + 1], c[3 * j + 2])))
                .collect();
            clip_bone_lengths(&smoothed)
        }
        Err(_) => clip_bone_lengths(frames),
    }
}

/// `frame` re-posed to bone `lengths`: the wrist stays, and each bone, parent first, keeps
/// its direction and gets its clip length. A zero-length bone keeps its parent bone's
/// direction (a palmar bone: the middle palmar bone's), so the result is always finite for
/// finite input.
pub fn repose(frame: &Frame, lengths: &[f32; NUM_BONES]) -> Frame {
    let mut out = *frame;
    let mut dirs = [Vec3::Z; NUM_BONES];
    // `BONES` lists every parent bone before its children, so one pass suffices.
    for (b, &(i, j)) in BONES.iter().enumerate() {
        let fallback = match parent_bone(b) {
            Some(p) => dirs[p],
            None => (frame[9] - frame[0]).try_normalize().unwrap_or(Vec3::Z),
        };
        let d = (frame[j] - frame[i]).try_normalize().unwrap_or(fallback);
        dirs[b] = d;
        out[j] = out[i] + d * lengths[b];
    }
    out
}

/// The bone ending where bone `b` starts; `None` for the five palmar bones (they start at
/// the wrist).
pub fn parent_bone(b: usize) -> Option<usize> {
    let start = BONES[b].0;
    BONES[..b].iter().position(|&(_, j)| j == start)
}

/// Every frame re-posed to the clip's bone lengths ([`estimate_bone_lengths`]); returns the
/// frames and lengths.
pub fn one_skeleton(frames: &[Frame]) -> (Vec<Frame>, [f32; NUM_BONES]) {
    let lengths = estimate_bone_lengths(frames);
    (
        frames.iter().map(|f| repose(f, &lengths)).collect(),
        lengths,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn median_of_odd_and_even() {
        assert_eq!(median(&mut vec![3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median(&mut vec![4.0, 1.0, 2.0, 3.0]), Some(2.5));
        assert_eq!(median(&mut vec![f32::NAN]), None);
    }

    #[test]
    fn parents_follow_the_chains() {
        assert_eq!(parent_bone(0), None);
        assert_eq!(parent_bone(5), Some(0));
        assert_eq!(parent_bone(6), Some(5));
        assert_eq!(parent_bone(8), Some(1));
        assert_eq!(parent_bone(19), Some(18));
    }

    #[test]
    fn repose_sets_lengths_and_keeps_directions() {
        let frame: Frame = std::array::from_fn(|i| {
            Vec3::new(i as f32 * 0.01, (i % 4) as f32 * 0.02, 0.003 * i as f32)
        });
        let lengths = [0.03; NUM_BONES];
        let out = repose(&frame, &lengths);
        for (b, &(i, j)) in BONES.iter().enumerate() {
            assert_relative_eq!(bone_length(&out, b), 0.03, epsilon = 1e-6);
            let d0 = (frame[j] - frame[i]).normalize();
            let d1 = (out[j] - out[i]).normalize();
            assert_relative_eq!(d0, d1, epsilon = 1e-5);
        }
        assert_eq!(out[0], frame[0]);
    }
}

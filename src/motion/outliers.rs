//! Outlier keypoints: a detector's occasional wild keypoint (a fingertip snapping to the wrong
//! finger for one frame) is found against the keypoint's temporal median, each frame taken
//! relative to its own centre (a whole hand shifted is not a wild keypoint), treated as
//! missing and refilled in time with [`crate::formats::fill_gaps`].

use glam::Vec3;

use super::Frame;
use super::clip::median;
use crate::skeleton::NUM_KEYPOINTS;

/// How outliers are found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OutlierOptions {
    /// Half-width of the temporal median window, in frames (the window is `2 h + 1`).
    pub half_window: usize,
    /// A keypoint is an outlier when its distance from the temporal median exceeds this many
    /// times that keypoint's median distance over the clip...
    pub factor: f32,
    /// ...and also this distance (metres), so that a clean clip loses nothing.
    pub min_distance_m: f32,
}

impl Default for OutlierOptions {
    fn default() -> Self {
        OutlierOptions {
            half_window: 3,
            factor: 3.0,
            min_distance_m: 0.008,
        }
    }
}

/// The component-wise median of `points` (of their finite coordinates; `fallback`'s where an
/// axis has none).
fn component_median(points: &[Vec3], fallback: Vec3) -> Vec3 {
    let axis = |k: usize| {
        let mut v: Vec<f32> = points.iter().map(|p| p[k]).collect();
        median(&mut v).unwrap_or(fallback[k])
    };
    Vec3::new(axis(0), axis(1), axis(2))
}

/// The component-wise median of keypoint `j` over frames `i - h ..= i + h` (clamped to the
/// clip).
fn temporal_median(frames: &[Frame], i: usize, j: usize, h: usize) -> Vec3 {
    let lo = i.saturating_sub(h);
    let hi = (i + h + 1).min(frames.len());
    let track: Vec<Vec3> = frames[lo..hi].iter().map(|f| f[j]).collect();
    component_median(&track, frames[i][j])
}

/// Per frame and keypoint, whether it is an outlier under `opts`.
pub fn find_outliers(frames: &[Frame], opts: &OutlierOptions) -> Vec<[bool; NUM_KEYPOINTS]> {
    let n = frames.len();
    let mut out = vec![[false; NUM_KEYPOINTS]; n];
    if n < 3 {
        return out;
    }
    for j in 0..NUM_KEYPOINTS {
        let residual: Vec<f32> = (0..n)
            .map(|i| (frames[i][j] - temporal_median(frames, i, j, opts.half_window)).length())
            .collect();
        let typical = median(&mut residual.clone()).unwrap_or(0.0);
        let threshold = (opts.factor * typical).max(opts.min_distance_m);
        for (i, r) in residual.iter().enumerate() {
            // NaN residuals (non-finite input) count as outliers too.
            out[i][j] = r.is_nan() || *r > threshold;
        }
    }
    out
}

/// Replaces outlier keypoints by interpolation in time from their valid neighbours
/// (`valid`: usable as read, e.g. confidence above zero), each frame taken relative to its
/// centre. Returns the outlier mask and how many keypoints were rejected.
pub fn reject_outliers(
    frames: &mut [Frame],
    valid: &[[bool; NUM_KEYPOINTS]],
    times: Option<&[f32]>,
    opts: &OutlierOptions,
) -> (Vec<[bool; NUM_KEYPOINTS]>, usize) {
    // Each frame relative to its own centre: the hand's shape, not its place, is what a wild
    // keypoint breaks (a whole frame a little nearer the camera is the smoother's to mend).
    let centres: Vec<Vec3> = frames
        .iter()
        .map(|f| component_median(f, Vec3::ZERO))
        .collect();
    let relative: Vec<Frame> = frames
        .iter()
        .zip(&centres)
        .map(|(f, c)| f.map(|p| p - *c))
        .collect();
    let mask = find_outliers(&relative, opts);
    let rejected = mask.iter().flatten().filter(|&&m| m).count();
    if rejected == 0 {
        return (mask, 0);
    }
    let keep = |use_valid: bool| -> Vec<[bool; NUM_KEYPOINTS]> {
        (0..frames.len())
            .map(|i| {
                std::array::from_fn(|j| {
                    !mask[i][j] && (!use_valid || valid.get(i).is_none_or(|v| v[j]))
                })
            })
            .collect()
    };
    let mut work = relative.clone();
    // A keypoint left with no valid frame falls back to ignoring `valid` (its earlier
    // gap-filled values count), and failing that is kept as it is.
    if crate::formats::fill_gaps(&mut work, &keep(true), times).is_err() {
        work = relative;
        if crate::formats::fill_gaps(&mut work, &keep(false), times).is_err() {
            return (mask, 0);
        }
    }
    for ((f, w), c) in frames.iter_mut().zip(&work).zip(&centres) {
        *f = w.map(|p| p + *c);
    }
    (mask, rejected)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn a_spike_is_found_and_refilled() {
        let mut frames: Vec<Frame> = (0..20)
            .map(|i| std::array::from_fn(|j| Vec3::new(i as f32 * 0.001, j as f32 * 0.01, 0.0)))
            .collect();
        let clean = frames.clone();
        frames[7][4] += Vec3::new(0.0, 0.02, 0.0);
        let valid = vec![[true; NUM_KEYPOINTS]; 20];
        let (mask, n) = reject_outliers(&mut frames, &valid, None, &OutlierOptions::default());
        assert_eq!(n, 1);
        assert!(mask[7][4]);
        assert_relative_eq!(frames[7][4], clean[7][4], epsilon = 1e-6);
    }

    #[test]
    fn a_whole_frame_shifted_is_not_an_outlier_but_its_spike_is() {
        let mut frames: Vec<Frame> = (0..20)
            .map(|i| std::array::from_fn(|j| Vec3::new(i as f32 * 0.001, j as f32 * 0.01, 0.0)))
            .collect();
        // Frame 7 a centimetre and a half further away (a fitted video's depth wobbles), and
        // one of its keypoints also 2 cm off the hand.
        for p in &mut frames[7] {
            p.z += 0.015;
        }
        let shifted = frames[7];
        frames[7][4] += Vec3::new(0.0, 0.02, 0.0);
        let valid = vec![[true; NUM_KEYPOINTS]; 20];
        let (mask, n) = reject_outliers(&mut frames, &valid, None, &OutlierOptions::default());
        assert_eq!(n, 1, "{mask:?}");
        assert!(mask[7][4]);
        // Refilled where it belongs in its own (shifted) frame.
        assert_relative_eq!(frames[7][4], shifted[4], epsilon = 1e-6);
        assert_eq!(frames[7][5], shifted[5]);
    }
}

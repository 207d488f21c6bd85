//! Missing keypoints: the confidence threshold, and filling gaps in time. [`fill_gaps`] is a
//! plain function on frames so that motion code can reuse it.

use glam::Vec3;

use super::error::FormatError;
use super::joints::keypoint_name;
use super::{ReadOptions, Recording};
use crate::skeleton::NUM_KEYPOINTS;

/// Fills every keypoint that is not `valid` by linear interpolation in time between the
/// nearest valid frames before and after it; before the first (after the last) valid frame
/// the keypoint is held at that frame's position. `times` (seconds, one per frame) weights the
/// interpolation when the frames are not evenly spaced; without it frames are one unit apart.
///
/// Returns how many keypoints were filled, or `(frame, joint)` of the first keypoint that is
/// valid in no frame at all.
pub fn fill_gaps(
    frames: &mut [[Vec3; NUM_KEYPOINTS]],
    valid: &[[bool; NUM_KEYPOINTS]],
    times: Option<&[f32]>,
) -> Result<usize, (usize, usize)> {
    let n = frames.len().min(valid.len());
    let time = |i: usize| -> f32 {
        match times {
            Some(t) if t.len() >= n => t[i],
            _ => i as f32,
        }
    };
    let mut filled = 0;
    for j in 0..NUM_KEYPOINTS {
        let known: Vec<usize> = (0..n).filter(|&i| valid[i][j]).collect();
        if known.is_empty() {
            if n == 0 {
                continue;
            }
            return Err((0, j));
        }
        let mut next = 0; // index into `known` of the first valid frame at or after i
        for i in 0..n {
            while next < known.len() && known[next] < i {
                next += 1;
            }
            if next < known.len() && known[next] == i {
                continue;
            }
            let after = known.get(next).copied();
            let before = next.checked_sub(1).map(|k| known[k]);
            frames[i][j] = match (before, after) {
                (Some(a), Some(b)) => {
                    let (ta, tb) = (time(a), time(b));
                    // Equal or unordered timestamps: fall back to frame spacing.
                    let s = if tb > ta {
                        ((time(i) - ta) / (tb - ta)).clamp(0.0, 1.0)
                    } else {
                        (i - a) as f32 / (b - a) as f32
                    };
                    frames[a][j].lerp(frames[b][j], s)
                }
                (Some(a), None) => frames[a][j],
                (None, Some(b)) => frames[b][j],
                (None, None) => unreachable!("known is not empty"),
            };
            filled += 1;
        }
    }
    Ok(filled)
}

/// Applies the confidence threshold, drops hands without a single valid keypoint, checks the
/// tracks agree in length and fills gaps (when asked). `path` labels errors.
pub(crate) fn finish(
    mut rec: Recording,
    opts: &ReadOptions,
    path: &str,
) -> Result<Recording, FormatError> {
    let bad = |p: String| super::error::invalid(path, p);
    if let (Some(h), true) = (opts.hand, rec.hands.len() > 1) {
        rec.hands.retain(|t| t.hand == h);
        rec.notes.push(format!("kept only the {h} hand (--hand)"));
    }
    for t in &mut rec.hands {
        for (c, p) in t.confidence.iter_mut().zip(&mut t.frames) {
            for j in 0..NUM_KEYPOINTS {
                let ok = c[j] > 0.0 && c[j] >= opts.min_confidence && p[j].is_finite();
                if !ok {
                    c[j] = 0.0;
                    p[j] = Vec3::NAN;
                }
            }
        }
    }
    let before: Vec<_> = rec.hands.iter().map(|t| t.hand).collect();
    rec.hands.retain(|t| t.valid_count() > 0);
    for h in before {
        if rec.track(h).is_none() {
            rec.notes
                .push(format!("the {h} hand has no valid keypoints; dropped"));
        }
    }
    if rec.hands.is_empty() {
        return Err(bad("no hand with valid keypoints".into()));
    }
    let n = rec.frame_count();
    if n == 0 {
        return Err(bad("no frames".into()));
    }
    if rec
        .hands
        .iter()
        .any(|t| t.len() != n || t.confidence.len() != n)
    {
        return Err(bad("the hands have different numbers of frames".into()));
    }
    if let Some(times) = &rec.times
        && times.len() != n
    {
        return Err(bad(format!("{} timestamps for {n} frames", times.len())));
    }
    if opts.fill_gaps {
        fill_tracks(&mut rec, path)?;
    }
    for t in &rec.hands {
        let problems = super::plausible::problems(t, true);
        if problems.is_empty() {
            continue;
        }
        if opts.strict {
            return Err(FormatError::Implausible {
                path: path.to_string(),
                hand: t.hand,
                problems: problems.join("; "),
            });
        }
        rec.notes.push(format!(
            "the {} hand does not look like a hand: {} (a wrong joint order or units? --strict refuses such files)",
            t.hand,
            problems.join("; ")
        ));
    }
    Ok(rec)
}

/// Fills every track's missing joints in time (a one-frame track must have them all).
fn fill_tracks(rec: &mut Recording, path: &str) -> Result<(), FormatError> {
    let n = rec.frame_count();
    let times = rec.times.clone();
    for t in &mut rec.hands {
        let valid: Vec<[bool; NUM_KEYPOINTS]> =
            t.confidence.iter().map(|c| c.map(|v| v > 0.0)).collect();
        if n == 1 {
            if let Some(j) = valid[0].iter().position(|v| !v) {
                return Err(FormatError::Unfillable {
                    path: path.to_string(),
                    frame: 0,
                    joint: j,
                    name: keypoint_name(j),
                    hint: format!(
                        " (the {} hand's only frame; lower --min-confidence or fix the file)",
                        t.hand
                    ),
                });
            }
            continue;
        }
        match fill_gaps(&mut t.frames, &valid, times.as_deref()) {
            Ok(0) => {}
            Ok(k) => rec.notes.push(format!(
                "filled {k} missing keypoints of the {} hand by interpolating in time",
                t.hand
            )),
            Err((frame, joint)) => {
                return Err(FormatError::Unfillable {
                    path: path.to_string(),
                    frame,
                    joint,
                    name: keypoint_name(joint),
                    hint: format!(" (the {} hand lacks it in every frame)", t.hand),
                });
            }
        }
    }
    Ok(())
}

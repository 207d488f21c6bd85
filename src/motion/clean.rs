//! The clean-up pipeline: outliers out, one skeleton per clip, then smoothing in the pose
//! parameters, for every hand of a recording. Frames, timing and sides are kept.

use super::outliers::{OutlierOptions, reject_outliers};
use super::pose::{NUM_CHANNELS, PoseParams, channel_groups, compose, decompose_clip};
use super::smooth::{OfflineOptions, OneEuroOptions, offline, one_euro};
use super::{Frame, MotionError, clip, metrics};
use crate::formats::Recording;
use crate::hand::Hand;
use crate::skeleton::NUM_BONES;

/// Which smoother runs after the per-clip skeleton.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Smoothing {
    /// None: outliers and bone lengths only.
    None,
    /// The online One-Euro filter (causal: usable live).
    OneEuro(OneEuroOptions),
    /// The offline zero-lag smoother (uses frames on both sides).
    Offline(OfflineOptions),
}

/// How to clean a clip.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CleanOptions {
    /// Outlier rejection; `None` skips it.
    pub outliers: Option<OutlierOptions>,
    /// The smoother.
    pub smoothing: Smoothing,
}

impl Default for CleanOptions {
    fn default() -> Self {
        CleanOptions {
            outliers: Some(OutlierOptions::default()),
            smoothing: Smoothing::Offline(OfflineOptions::default()),
        }
    }
}

/// What cleaning did to one hand.
#[derive(Clone, Debug, PartialEq)]
pub struct TrackReport {
    /// The hand.
    pub hand: Hand,
    /// Keypoints rejected as outliers and refilled.
    pub outliers: usize,
    /// The clip's bone lengths (metres), in bone order.
    pub lengths: [f32; NUM_BONES],
    /// Per bone, the length's coefficient of variation before clean-up.
    pub cv_before: [f32; NUM_BONES],
    /// The same after clean-up (zero up to rounding).
    pub cv_after: [f32; NUM_BONES],
    /// Jitter before and after (metres per frame², see [`metrics::jitter`]).
    pub jitter: (f32, f32),
}

/// What cleaning did to a recording, one entry per hand.
#[derive(Clone, Debug, PartialEq)]
pub struct CleanReport {
    /// Per hand, in the recording's order.
    pub tracks: Vec<TrackReport>,
}

/// Every frame's time in seconds (from timestamps, else fps); `None` when the recording has
/// neither.
pub fn frame_times(rec: &Recording) -> Option<Vec<f32>> {
    (0..rec.frame_count()).map(|i| rec.time(i)).collect()
}

/// One hand's frames after [`clean_frames`].
#[derive(Clone, Debug, PartialEq)]
pub struct CleanedFrames {
    /// The cleaned frames.
    pub frames: Vec<Frame>,
    /// Per frame and keypoint, whether it was rejected as an outlier.
    pub outliers: Vec<[bool; 21]>,
    /// The clip's bone lengths (metres).
    pub lengths: [f32; NUM_BONES],
}

/// Cleans one hand's frames: `valid` marks keypoints usable as read (refilling outliers
/// interpolates from those), `times` the frame times (needed to smooth).
pub fn clean_frames(
    frames: &[Frame],
    valid: &[[bool; 21]],
    times: Option<&[f32]>,
    opts: &CleanOptions,
) -> Result<CleanedFrames, MotionError> {
    if frames.is_empty() {
        return Err(MotionError::Empty);
    }
    for (frame, f) in frames.iter().enumerate() {
        if let Some(joint) = f.iter().position(|p| !p.is_finite()) {
            return Err(MotionError::NonFinite { frame, joint });
        }
    }
    let mut work = frames.to_vec();
    let mask = match &opts.outliers {
        Some(o) => reject_outliers(&mut work, valid, times, o).0,
        None => vec![[false; 21]; frames.len()],
    };
    let (reposed, lengths) = clip::one_skeleton(&work);
    if opts.smoothing == Smoothing::None {
        return Ok(CleanedFrames {
            frames: reposed,
            outliers: mask,
            lengths,
        });
    }
    let times = times.ok_or(MotionError::NoTiming)?;
    let params = decompose_clip(&reposed);
    // Wrist channels in hand lengths, so one beta suits every channel.
    let scale = lengths[2].max(1e-3);
    let signal: Vec<[f32; NUM_CHANNELS]> = params.iter().map(|p| p.to_channels(scale)).collect();
    let smoothed = match opts.smoothing {
        Smoothing::OneEuro(o) => one_euro(&signal, times, &channel_groups(), &o)?,
        Smoothing::Offline(o) => offline(&signal, times, &o)?,
        Smoothing::None => signal,
    };
    let out = smoothed
        .iter()
        .zip(&params)
        .map(|(c, p)| compose(&PoseParams::from_channels(c, scale, p), &lengths))
        .collect();
    Ok(CleanedFrames {
        frames: out,
        outliers: mask,
        lengths,
    })
}

/// The confidence written for a keypoint that was missing or rejected as an outlier: low,
/// but not 0, since readers treat a 0 as missing and would interpolate it again, undoing the
/// clip's fixed bone lengths.
pub const REFILLED_CONFIDENCE: f32 = 0.01;

/// Cleans every hand of `rec`. Missing and rejected keypoints get [`REFILLED_CONFIDENCE`];
/// frames, timing, image keypoints and notes are kept, and a note says what was done.
pub fn clean(
    rec: &Recording,
    opts: &CleanOptions,
) -> Result<(Recording, CleanReport), MotionError> {
    if rec.frame_count() == 0 {
        return Err(MotionError::Empty);
    }
    let times = frame_times(rec);
    let mut out = rec.clone();
    let mut tracks = Vec::new();
    for t in &mut out.hands {
        let valid: Vec<[bool; 21]> = t.confidence.iter().map(|c| c.map(|v| v > 0.0)).collect();
        let CleanedFrames {
            frames,
            outliers: mask,
            lengths,
        } = clean_frames(&t.frames, &valid, times.as_deref(), opts)?;
        for (c, m) in t.confidence.iter_mut().zip(&mask) {
            for (cj, mj) in c.iter_mut().zip(m) {
                if *mj || *cj <= 0.0 {
                    *cj = REFILLED_CONFIDENCE;
                }
            }
        }
        tracks.push(TrackReport {
            hand: t.hand,
            outliers: mask.iter().flatten().filter(|&&m| m).count(),
            lengths,
            cv_before: metrics::bone_length_cv(&t.frames),
            cv_after: metrics::bone_length_cv(&frames),
            jitter: (metrics::jitter(&t.frames), metrics::jitter(&frames)),
        });
        t.frames = frames;
    }
    let how = match opts.smoothing {
        Smoothing::None => "no smoothing".to_string(),
        Smoothing::OneEuro(o) => format!(
            "One-Euro smoothing (min cutoff {} Hz, beta {})",
            o.min_cutoff_hz, o.beta
        ),
        Smoothing::Offline(o) => format!(
            "offline smoothing (sigma {} s, degree {})",
            o.sigma_s, o.degree
        ),
    };
    out.notes.push(format!(
        "cleaned: {} outlier keypoints refilled, one skeleton per clip, {how}",
        tracks.iter().map(|t| t.outliers).sum::<usize>()
    ));
    Ok((out, CleanReport { tracks }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motion::synthetic_clip;

    #[test]
    fn smoothing_needs_timing_and_none_does_not() {
        let mut rec = synthetic_clip(3, 20).expect("bundled template");
        rec.fps = None;
        let r = clean(&rec, &CleanOptions::default());
        assert!(matches!(r, Err(MotionError::NoTiming)));
        let none = CleanOptions {
            smoothing: Smoothing::None,
            ..CleanOptions::default()
        };
        let (out, report) = clean(&rec, &none).expect("cleans without timing");
        assert_eq!(out.frame_count(), 20);
        assert!(report.tracks[0].cv_after.iter().all(|&c| c < 1e-4));
    }
}

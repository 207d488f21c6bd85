//! The one type every importer produces: a [`Recording`] of up to two hand [`Track`]s, one
//! frame for a pose, several for a sequence.

use glam::{Vec2, Vec3};

use super::Format;
use crate::hand::Hand;
use crate::skeleton::NUM_KEYPOINTS;

/// Where 2D image keypoints are measured.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ImageSpace {
    /// Pixels, origin at the top-left corner, x right, y down.
    Pixels,
    /// Fractions of the image width and height in [0, 1] (MediaPipe's normalised landmarks
    /// when the image size is unknown).
    Normalized,
}

/// 2D image keypoints of one track (kept for fitting to images later).
#[derive(Clone, Debug, PartialEq)]
pub struct ImageTrack {
    /// How the coordinates are measured.
    pub space: ImageSpace,
    /// Per frame, the 21 keypoints in mediapipe order; NaN where the file has none.
    pub points: Vec<[Vec2; NUM_KEYPOINTS]>,
}

/// One hand over time.
#[derive(Clone, Debug, PartialEq)]
pub struct Track {
    /// The hand's true side (a left hand is a left hand, in the file's own right-handed axes,
    /// not mirrored into a right one).
    pub hand: Hand,
    /// Per frame, the 21 keypoints in mediapipe order, metres.
    pub frames: Vec<[Vec3; NUM_KEYPOINTS]>,
    /// Per frame and keypoint, the file's confidence in [0, 1]; 0 for a joint that is missing,
    /// flagged invalid or below the threshold. After gap filling its position is interpolated
    /// but its confidence stays 0; before, its coordinates may be NaN.
    pub confidence: Vec<[f32; NUM_KEYPOINTS]>,
    /// 2D image keypoints, where the format has them.
    pub image: Option<ImageTrack>,
}

impl Track {
    /// A track of `hand` with every keypoint fully confident.
    pub fn new(hand: Hand, frames: Vec<[Vec3; NUM_KEYPOINTS]>) -> Track {
        let confidence = vec![[1.0; NUM_KEYPOINTS]; frames.len()];
        Track {
            hand,
            frames,
            confidence,
            image: None,
        }
    }

    /// A track of `n` frames in which every keypoint is missing.
    pub fn missing(hand: Hand, n: usize) -> Track {
        Track {
            hand,
            frames: vec![[Vec3::NAN; NUM_KEYPOINTS]; n],
            confidence: vec![[0.0; NUM_KEYPOINTS]; n],
            image: None,
        }
    }

    /// Number of frames.
    pub fn len(&self) -> usize {
        self.frames.len()
    }

    /// True when the track has no frames.
    pub fn is_empty(&self) -> bool {
        self.frames.is_empty()
    }

    /// True when keypoint `joint` of frame `frame` is usable as read (not filled in).
    pub fn is_valid(&self, frame: usize, joint: usize) -> bool {
        self.confidence
            .get(frame)
            .is_some_and(|c| c[joint] > 0.0 && self.frames[frame][joint].is_finite())
    }

    /// Number of keypoints (over all frames) with a confidence above zero.
    pub fn valid_count(&self) -> usize {
        self.confidence
            .iter()
            .map(|c| c.iter().filter(|&&v| v > 0.0).count())
            .sum()
    }

    /// Appends the frames of `other` (same hand) to this track.
    pub(crate) fn append(&mut self, other: Track) {
        let n = self.frames.len();
        self.frames.extend(other.frames);
        self.confidence.extend(other.confidence);
        match (&mut self.image, other.image) {
            (Some(a), Some(b)) if a.space == b.space => a.points.extend(b.points),
            (None, None) => {}
            (mine, theirs) => {
                // Mixed: keep what exists, NaN elsewhere.
                let space = mine
                    .as_ref()
                    .map(|a| a.space)
                    .or(theirs.as_ref().map(|b| b.space))
                    .unwrap_or(ImageSpace::Pixels);
                let mut pts = mine
                    .take()
                    .map(|a| a.points)
                    .unwrap_or_else(|| vec![[Vec2::NAN; NUM_KEYPOINTS]; n]);
                let added = self.frames.len() - n;
                match theirs {
                    Some(b) => pts.extend(b.points),
                    None => pts.extend(std::iter::repeat_n([Vec2::NAN; NUM_KEYPOINTS], added)),
                }
                *mine = Some(ImageTrack { space, points: pts });
            }
        }
    }
}

/// Keypoints read from a file: one frame is a pose, several a sequence; up to two hands.
#[derive(Clone, Debug, PartialEq)]
pub struct Recording {
    /// The format the file was read as.
    pub format: Format,
    /// Frames per second, where the file says.
    pub fps: Option<f32>,
    /// Per-frame timestamps in seconds, where the file has them.
    pub times: Option<Vec<f32>>,
    /// The hands, at most one per side, all with the same number of frames.
    pub hands: Vec<Track>,
    /// What was assumed or changed while reading (units guessed, labels swapped, gaps filled).
    pub notes: Vec<String>,
}

impl Recording {
    /// An empty recording of `format`.
    pub fn new(format: Format) -> Recording {
        Recording {
            format,
            fps: None,
            times: None,
            hands: Vec::new(),
            notes: Vec::new(),
        }
    }

    /// Number of frames (that of the first track; all tracks agree).
    pub fn frame_count(&self) -> usize {
        self.hands.first().map_or(0, Track::len)
    }

    /// The track of `hand`, if present.
    pub fn track(&self, hand: Hand) -> Option<&Track> {
        self.hands.iter().find(|t| t.hand == hand)
    }

    /// The time of `frame` in seconds: from `times`, else from `fps`.
    pub fn time(&self, frame: usize) -> Option<f32> {
        match (&self.times, self.fps) {
            (Some(t), _) => t.get(frame).copied(),
            (None, Some(fps)) if fps > 0.0 => Some(frame as f32 / fps),
            _ => None,
        }
    }

    /// The rate the recording's own timing gives: its fps, else its times' mean rate
    /// ([`mean_rate`]); `None` where it has neither.
    pub fn rate(&self) -> Option<f32> {
        match self.fps.filter(|f| f.is_finite() && *f > 0.0) {
            Some(f) => Some(f),
            None => self.times.as_deref().and_then(mean_rate),
        }
    }
}

/// The mean frame rate of frame times (seconds, increasing): frames less one over the span;
/// `None` for fewer than two frames or no span.
pub fn mean_rate(times: &[f32]) -> Option<f32> {
    match times {
        [a, .., b] if b > a => Some((times.len() - 1) as f32 / (b - a)),
        _ => None,
    }
}

//! Reading a clip: a keypoint sequence in any format (see [`crate::formats`]), its hands
//! picked, its timing settled and, when asked, cleaned up ([`clean()`](super::clean())). This
//! is the one way `phrit animate`, `phrit render --sequence`, `phrit sequence clean` and the
//! studio's *Open sequence…* load a clip.
//!
//! The timing rule, the same everywhere: a clip runs at its file's fps, else by its file's
//! timestamps; a file with neither is taken to run at [`DEFAULT_FPS`] (30 fps, what most
//! capture tools write), unless the caller gives another rate, and [`ReadClip::timing`] says
//! so, for the caller to tell the user.

use std::path::Path;

use super::clean::frame_times;
use super::{CleanOptions, CleanReport, MotionError, Smoothing, clean};
use crate::formats::{self, FormatError, ReadOptions, Recording};
use crate::hand::Hand;

/// The frame rate of a clip whose file gives neither fps nor timestamps.
pub const DEFAULT_FPS: f32 = 30.0;

/// How [`read_clip`] reads a clip.
#[derive(Clone, Debug, Default)]
pub struct ClipOptions {
    /// How the file is read. Its `hand` also picks the hand of a two-hand file (without it,
    /// both are kept, the right hand first) and is the side a one-hand file is taken as, even
    /// where the file declares the other ([`ReadClip::relabelled`] then says so).
    pub read: ReadOptions,
    /// A frame rate that replaces the file's timing (its fps and timestamps).
    pub fps: Option<f32>,
    /// The rate of a file without timing, instead of [`DEFAULT_FPS`].
    pub untimed_fps: Option<f32>,
    /// The clean-up; `None` keeps the keypoints as read.
    pub clean: Option<CleanOptions>,
}

/// Where a clip's timing came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Timing {
    /// The file's fps or timestamps.
    File,
    /// The caller's rate ([`ClipOptions::fps`], or [`ClipOptions::untimed_fps`] for a file
    /// without timing).
    Given,
    /// The file has none, so [`DEFAULT_FPS`] was assumed.
    Assumed,
}

/// A clip as [`read_clip`] returns it.
#[derive(Clone, Debug)]
pub struct ReadClip {
    /// The clip: the hands kept (the right hand first), timed (fps or timestamps always set),
    /// cleaned up when asked.
    pub recording: Recording,
    /// Where its timing came from.
    pub timing: Timing,
    /// What the reader assumed or changed (units guessed, labels swapped, gaps filled), for
    /// the caller to show.
    pub notes: Vec<String>,
    /// `(declared, used)` when the requested hand overrides the side a one-hand file declares.
    pub relabelled: Option<(Hand, Hand)>,
    /// What the clean-up did, when it ran.
    pub report: Option<CleanReport>,
}

impl ReadClip {
    /// The clip's frame rate: its fps, else the mean rate of its timestamps (else
    /// [`DEFAULT_FPS`] for a single timestamped frame).
    pub fn fps(&self) -> f32 {
        self.recording.rate().unwrap_or(DEFAULT_FPS)
    }

    /// Every frame's time in seconds.
    pub fn times(&self) -> Vec<f32> {
        frame_times(&self.recording).unwrap_or_else(|| {
            let fps = self.fps();
            (0..self.recording.frame_count())
                .map(|i| i as f32 / fps)
                .collect()
        })
    }
}

/// What can go wrong reading a clip.
#[derive(Debug, thiserror::Error)]
pub enum ClipError {
    /// The file could not be read as keypoints.
    #[error(transparent)]
    Read(#[from] FormatError),
    /// The file holds no frames.
    #[error("{path}: the file holds no frames")]
    NoFrames {
        /// The file.
        path: String,
    },
    /// The requested hand is not in the file.
    #[error("{path}: the file holds no {hand} hand")]
    NoHand {
        /// The file.
        path: String,
        /// The hand asked for.
        hand: Hand,
    },
    /// A frame rate that is not a positive number.
    #[error("the frame rate must be a finite number above 0, not {fps}")]
    BadFps {
        /// The rate given.
        fps: f32,
    },
    /// The clean-up failed.
    #[error("{path}: {error}")]
    Clean {
        /// The file.
        path: String,
        /// Why.
        error: MotionError,
    },
}

/// Reads the clip in `path` (any format [`formats::read`] reads), keeps the hands `opts`
/// asks for, settles its timing by the rule above and cleans it up with `opts.clean` (a
/// one-frame clip is not smoothed: there is nothing to smooth).
pub fn read_clip(path: &Path, opts: &ClipOptions) -> Result<ReadClip, ClipError> {
    let name = path.display().to_string();
    for fps in [opts.fps, opts.untimed_fps].into_iter().flatten() {
        if !(fps.is_finite() && fps > 0.0) {
            return Err(ClipError::BadFps { fps });
        }
    }
    let mut rec = formats::read(path, &opts.read)?;
    let notes = rec.notes.clone();
    if rec.hands.is_empty() || rec.frame_count() == 0 {
        return Err(ClipError::NoFrames { path: name });
    }
    let mut relabelled = None;
    if let Some(h) = opts.read.hand {
        if rec.hands.len() > 1 {
            rec.hands.retain(|t| t.hand == h);
            if rec.hands.is_empty() {
                return Err(ClipError::NoHand {
                    path: name,
                    hand: h,
                });
            }
        } else if rec.hands[0].hand != h {
            relabelled = Some((rec.hands[0].hand, h));
            rec.hands[0].hand = h;
        }
    }
    rec.hands.sort_by_key(|t| t.hand != Hand::Right);
    let timing = match (opts.fps, frame_times(&rec).is_some()) {
        (Some(fps), _) => {
            rec.fps = Some(fps);
            rec.times = None;
            Timing::Given
        }
        (None, true) => Timing::File,
        (None, false) => {
            rec.times = None;
            rec.fps = Some(opts.untimed_fps.unwrap_or(DEFAULT_FPS));
            match opts.untimed_fps {
                Some(_) => Timing::Given,
                None => Timing::Assumed,
            }
        }
    };
    let mut report = None;
    if let Some(clean_opts) = &opts.clean {
        let mut clean_opts = *clean_opts;
        if rec.frame_count() == 1 {
            clean_opts.smoothing = Smoothing::None;
        }
        let (cleaned, r) =
            clean(&rec, &clean_opts).map_err(|error| ClipError::Clean { path: name, error })?;
        rec = cleaned;
        report = Some(r);
    }
    Ok(ReadClip {
        recording: rec,
        timing,
        notes,
        relabelled,
        report,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::formats::Format;
    use crate::motion::synthetic_clip;

    fn write(rec: &Recording, dir: &Path) -> std::path::PathBuf {
        let path = dir.join("clip.json");
        formats::write(&path, rec, Format::Phrit).expect("writes");
        path
    }

    #[test]
    fn a_file_without_timing_runs_at_30_fps_and_says_so() {
        let dir = tempfile::tempdir().unwrap();
        let mut rec = synthetic_clip(2, 12).expect("bundled template");
        rec.fps = None;
        rec.times = None;
        let path = write(&rec, dir.path());
        let opts = ClipOptions {
            clean: Some(CleanOptions::default()),
            ..ClipOptions::default()
        };
        let clip = read_clip(&path, &opts).expect("reads and smooths");
        assert_eq!(clip.timing, Timing::Assumed);
        assert_eq!(clip.fps(), DEFAULT_FPS);
        assert_eq!(clip.times()[3], 3.0 / 30.0);
        assert!(clip.report.is_some());
        let given = ClipOptions {
            untimed_fps: Some(12.0),
            ..opts.clone()
        };
        let clip = read_clip(&path, &given).expect("reads");
        assert_eq!((clip.timing, clip.fps()), (Timing::Given, 12.0));
    }

    #[test]
    fn a_given_rate_replaces_the_files_and_a_hand_relabels_one() {
        let dir = tempfile::tempdir().unwrap();
        let rec = synthetic_clip(2, 6).expect("bundled template");
        let path = write(&rec, dir.path());
        let clip = read_clip(&path, &ClipOptions::default()).expect("reads");
        assert_eq!((clip.timing, clip.fps()), (Timing::File, rec.fps.unwrap()));
        assert!(clip.report.is_none() && clip.relabelled.is_none());
        let opts = ClipOptions {
            fps: Some(10.0),
            read: ReadOptions {
                hand: Some(Hand::Left),
                ..ReadOptions::default()
            },
            ..ClipOptions::default()
        };
        let clip = read_clip(&path, &opts).expect("reads");
        assert_eq!((clip.timing, clip.fps()), (Timing::Given, 10.0));
        assert_eq!(clip.relabelled, Some((Hand::Right, Hand::Left)));
        assert_eq!(clip.recording.hands[0].hand, Hand::Left);
        let bad = ClipOptions {
            fps: Some(0.0),
            ..ClipOptions::default()
        };
        assert!(matches!(
            read_clip(&path, &bad),
            Err(ClipError::BadFps { .. })
        ));
    }
}

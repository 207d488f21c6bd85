//! Errors of clip clean-up.

/// What can go wrong cleaning a clip.
#[derive(Debug, thiserror::Error)]
pub enum MotionError {
    /// The recording has no frames.
    #[error("the recording has no frames")]
    Empty,
    /// Smoothing needs frame times, and the recording has neither fps nor timestamps.
    #[error("the recording has neither fps nor timestamps; smoothing needs them")]
    NoTiming,
    /// Timestamps that do not increase.
    #[error("timestamps must increase: frame {frame} is at {t} s, after {previous} s")]
    TimesNotIncreasing {
        /// The offending frame.
        frame: usize,
        /// Its time (s).
        t: f32,
        /// The previous frame's time (s).
        previous: f32,
    },
    /// A keypoint that is not finite after gap filling.
    #[error("frame {frame}, keypoint {joint}: not a finite position")]
    NonFinite {
        /// Frame index.
        frame: usize,
        /// Keypoint index.
        joint: usize,
    },
    /// A smoothing parameter out of range.
    #[error("{name} must be {expected}, not {value}")]
    BadParameter {
        /// The parameter.
        name: &'static str,
        /// What it must be.
        expected: &'static str,
        /// The value given.
        value: f32,
    },
}

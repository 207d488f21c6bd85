//! Clip clean-up for keypoint sequences: one skeleton per clip, outlier rejection and
//! smoothing of joint rotations. Unlike [`crate::formats`] (which reads and gap-fills what a
//! file holds), this changes the keypoints: it takes a [`Recording`](crate::formats::Recording)
//! and returns a cleaner one with the same frames and timing.
//!
//! The pipeline ([`clean()`]), per hand track:
//! 1. [`outliers`]: keypoints (each frame relative to its centre) far from their temporal
//!    median count as missing and are refilled in time ([`crate::formats::fill_gaps`]).
//! 2. [`clip`]: one set of 20 bone lengths per clip (the per-bone median), and every frame
//!    re-posed to it, keeping each bone's direction.
//! 3. [`smooth`]: an online One-Euro filter or an offline zero-lag local regression, run on the
//!    [`pose`] parameters (wrist, palm rotation, each bone's direction in its parent's frame),
//!    so bone lengths stay exact.
//!
//! [`metrics`] measures jitter, bone-length spread and keypoint error; [`synthetic`] makes the
//! seeded test clip. One skeleton per clip also means one shape code γ per clip.
//!
//! [`read_clip`] reads a clip from a file (any format), picks its hands, settles its timing
//! (a file without fps or timestamps runs at [`DEFAULT_FPS`]) and cleans it up: the one way
//! the commands and the studio load a clip.

pub mod clean;
pub mod clip;
mod error;
pub mod metrics;
pub mod outliers;
pub mod pose;
pub mod read;
pub mod smooth;
pub mod synthetic;

pub use clean::{CleanOptions, CleanReport, Smoothing, TrackReport, clean};
pub use error::MotionError;
pub use metrics::{bone_length_cv, jitter, keypoint_error};
pub use read::{ClipError, ClipOptions, DEFAULT_FPS, ReadClip, Timing, read_clip};
pub use smooth::{OfflineOptions, OneEuroOptions};
pub use synthetic::{NoiseOptions, add_noise, synthetic_clip};

use glam::Vec3;

use crate::skeleton::NUM_KEYPOINTS;

/// One frame of 21 keypoints (mediapipe order, metres).
pub type Frame = [Vec3; NUM_KEYPOINTS];

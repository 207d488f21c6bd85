//! The studio's clip: keyframes of the 21 keypoints at integer frames, a frame rate and a
//! length, and the pose at any (fractional) frame, interpolated between the neighbouring
//! keyframes in the hand's own parameters (wrist position, palm rotation, each bone's
//! direction in its parent's frame; see [`crate::motion::pose`]): slerp per bone, never
//! straight-line keypoints, so bone lengths stay those of the keys. Plain data, unit-tested.

use std::collections::BTreeMap;

use glam::{Quat, Vec3};
use serde::{Deserialize, Serialize};

use crate::motion::pose::{PoseParams, compose, decompose};
use crate::motion::{Frame, clip::bone_length};
use crate::skeleton::NUM_BONES;

/// The default frame rate of a clip made from scratch.
pub const DEFAULT_FPS: f32 = 30.0;

/// A keyframed clip.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Timeline {
    /// Frames per second.
    pub fps: f32,
    /// Number of frames (the last frame is `frames - 1`).
    pub frames: usize,
    /// Keyframes: frame → world keypoints (mediapipe order).
    pub keys: BTreeMap<usize, Frame>,
    /// The playhead, in frames (fractional while playing).
    pub playhead: f32,
}

/// Spherical interpolation between unit vectors `a` and `b` (the shortest arc).
fn slerp_dir(a: Vec3, b: Vec3, t: f32) -> Vec3 {
    let arc = Quat::from_rotation_arc(a, b);
    (Quat::IDENTITY.slerp(arc, t) * a).normalize()
}

/// Interpolates two poses' parameters at `t` in [0, 1].
fn lerp_params(a: &PoseParams, b: &PoseParams, t: f32) -> PoseParams {
    let palm_b = if a.palm.dot(b.palm) < 0.0 {
        -b.palm
    } else {
        b.palm
    };
    PoseParams {
        wrist: a.wrist.lerp(b.wrist, t),
        palm: a.palm.slerp(palm_b, t).normalize(),
        dirs: std::array::from_fn(|k| slerp_dir(a.dirs[k], b.dirs[k], t)),
    }
}

impl Timeline {
    /// A clip with one keyframe per frame of `frames`.
    pub fn from_frames(frames: &[Frame], fps: f32) -> Timeline {
        Timeline {
            fps,
            frames: frames.len().max(1),
            keys: frames.iter().copied().enumerate().collect(),
            playhead: 0.0,
        }
    }

    /// A new clip of `frames` frames whose only keyframe is `pose` at frame 0.
    pub fn new(pose: Frame, frames: usize, fps: f32) -> Timeline {
        Timeline {
            fps,
            frames: frames.max(1),
            keys: BTreeMap::from([(0, pose)]),
            playhead: 0.0,
        }
    }

    /// The clip's length in seconds.
    pub fn duration(&self) -> f32 {
        (self.frames.saturating_sub(1)) as f32 / self.fps
    }

    /// The whole frame under the playhead.
    pub fn current_frame(&self) -> usize {
        (self.playhead.round().max(0.0) as usize).min(self.frames - 1)
    }

    /// The keypoints at `frame` (fractional frames between keys interpolate; before the first
    /// key or after the last, the nearest key holds). `None` without keys.
    pub fn pose_at(&self, frame: f32) -> Option<Frame> {
        let before = self
            .keys
            .range(..=frame.floor().max(0.0) as usize)
            .next_back();
        let after = self.keys.range(frame.ceil().max(0.0) as usize..).next();
        match (before, after) {
            (Some((&a, ka)), Some((&b, kb))) => {
                if a == b || (frame - a as f32).abs() < 1e-6 {
                    return Some(*ka);
                }
                if (frame - b as f32).abs() < 1e-6 {
                    return Some(*kb);
                }
                let t = (frame - a as f32) / (b - a) as f32;
                Some(interpolate(ka, kb, t))
            }
            (Some((_, k)), None) | (None, Some((_, k))) => Some(*k),
            (None, None) => None,
        }
    }

    /// Sets (or replaces) the keyframe at `frame`, lengthening the clip if needed.
    pub fn set_key(&mut self, frame: usize, pose: Frame) {
        self.keys.insert(frame, pose);
        self.frames = self.frames.max(frame + 1);
    }

    /// Deletes the keyframe at `frame`; the last one cannot go (a clip needs a pose).
    /// Returns whether a key was deleted.
    pub fn delete_key(&mut self, frame: usize) -> bool {
        if self.keys.len() <= 1 {
            return false;
        }
        self.keys.remove(&frame).is_some()
    }

    /// Moves the keyframe at `from` to `to` (replacing any key there). Returns whether it
    /// moved.
    pub fn move_key(&mut self, from: usize, to: usize) -> bool {
        if from == to || to >= self.frames {
            return false;
        }
        match self.keys.remove(&from) {
            Some(k) => {
                self.keys.insert(to, k);
                true
            }
            None => false,
        }
    }

    /// The keyframes just before and just after the playhead's frame (for onion skinning).
    pub fn neighbours(&self) -> (Option<usize>, Option<usize>) {
        let f = self.current_frame();
        (
            self.keys.range(..f).next_back().map(|(&k, _)| k),
            self.keys.range(f + 1..).next().map(|(&k, _)| k),
        )
    }

    /// Advances the playhead by `seconds × speed`; wraps when `looping`, else stops at the
    /// end. Returns whether playback goes on.
    pub fn advance(&mut self, seconds: f32, speed: f32, looping: bool) -> bool {
        let last = (self.frames - 1) as f32;
        if last <= 0.0 {
            self.playhead = 0.0;
            return false;
        }
        self.playhead += seconds * self.fps * speed;
        if self.playhead > last {
            if looping {
                self.playhead %= last + 1.0;
                if self.playhead > last {
                    self.playhead = 0.0;
                }
            } else {
                self.playhead = last;
                return false;
            }
        }
        true
    }

    /// Every frame's keypoints (the clip as a sequence).
    pub fn sample(&self) -> Vec<Frame> {
        (0..self.frames)
            .filter_map(|f| self.pose_at(f as f32))
            .collect()
    }
}

/// The pose a fraction `t` of the way from `a` to `b`: parameters interpolated (slerp per
/// bone), bone lengths interpolated linearly (equal lengths stay exact).
pub fn interpolate(a: &Frame, b: &Frame, t: f32) -> Frame {
    let pa = decompose(a, None);
    let pb = decompose(b, Some(&pa));
    let lengths: [f32; NUM_BONES] =
        std::array::from_fn(|k| bone_length(a, k) + t * (bone_length(b, k) - bone_length(a, k)));
    compose(&lerp_params(&pa, &pb, t), &lengths)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Template;
    use crate::skeleton::kinematics::NamedPose;

    fn poses() -> (Frame, Frame) {
        let rest = Template::bundled().expect("template").rest;
        (
            *NamedPose::Spread
                .skeleton(&rest)
                .expect("spread")
                .keypoints(),
            *NamedPose::Fist.skeleton(&rest).expect("fist").keypoints(),
        )
    }

    #[test]
    fn keys_are_exact_and_in_between_keeps_bone_lengths() {
        let (a, b) = poses();
        let mut t = Timeline::new(a, 31, 30.0);
        t.set_key(30, b);
        assert_eq!(t.pose_at(0.0), Some(a));
        assert_eq!(t.pose_at(30.0), Some(b));
        let mid = t.pose_at(15.0).expect("a pose");
        for k in 0..NUM_BONES {
            assert!(
                (bone_length(&mid, k) - bone_length(&a, k)).abs() < 1e-6,
                "bone {k}"
            );
        }
        // Not straight-line keypoints: a curling fingertip swings on an arc.
        let straight = (a[8] + b[8]) * 0.5;
        assert!((mid[8] - straight).length() > 1e-3);
        // Before the first and after the last key, the nearest key holds.
        t.move_key(0, 5);
        assert_eq!(t.pose_at(2.0), Some(a));
    }

    #[test]
    fn insert_delete_move_and_neighbours() {
        let (a, b) = poses();
        let mut t = Timeline::new(a, 10, 30.0);
        assert!(!t.delete_key(0), "the last key stays");
        t.set_key(20, b);
        assert_eq!(t.frames, 21);
        t.playhead = 10.0;
        assert_eq!(t.neighbours(), (Some(0), Some(20)));
        assert!(t.move_key(20, 12));
        assert_eq!(t.keys.keys().copied().collect::<Vec<_>>(), vec![0, 12]);
        assert!(!t.move_key(12, 99), "past the end");
        assert!(t.delete_key(12));
        assert_eq!(t.sample().len(), 21);
    }

    #[test]
    fn playback_wraps_or_stops() {
        let (a, _) = poses();
        let mut t = Timeline::new(a, 31, 30.0);
        assert!(t.advance(0.5, 1.0, false));
        assert!((t.playhead - 15.0).abs() < 1e-4);
        assert!(!t.advance(1.0, 1.0, false));
        assert_eq!(t.playhead, 30.0);
        assert!(t.advance(0.1, 2.0, true));
        assert!(t.playhead < 6.0 + 1e-3, "wrapped: {}", t.playhead);
        assert_eq!(t.current_frame(), t.playhead.round() as usize);
    }

    #[test]
    fn a_clip_survives_the_autosave_format() {
        let (a, b) = poses();
        let mut t = Timeline::new(a, 31, 24.0);
        t.set_key(30, b);
        t.playhead = 12.0;
        let text = serde_json::to_string(&t).expect("serialises");
        let back: Timeline = serde_json::from_str(&text).expect("reads back");
        assert_eq!(back, t);
    }
}

//! The scene's second hand: a [`Session`] edits one hand (its keypoints, side, shape and clip)
//! and may hold one more, of the other side, as a [`SceneHand`]. This file owns what acts on
//! the pair: which one is edited ([`Session::switch_hand`]), adding a hand of the missing side
//! beside the edited one ([`Session::add_hand`], [`beside`]), removing the edited one
//! ([`Session::remove_hand`]), mirroring both at once, and keeping the other hand's clip on the
//! edited clip's playhead. Plain data, unit-tested; the studio draws and exports both.

use glam::Vec3;
use serde::{Deserialize, Serialize};

use super::{Session, Timeline};
use crate::hand::Hand;
use crate::skeleton::NUM_KEYPOINTS;

/// The gap left between the edited hand and a hand added beside it (metres).
pub const ADD_GAP: f32 = 0.03;

/// A hand of the scene that is not the one being edited: all of it the session keeps.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SceneHand {
    /// World-space keypoints (mediapipe order).
    pub keypoints: [Vec3; NUM_KEYPOINTS],
    /// Which hand (never the edited hand's side).
    pub hand: Hand,
    /// Shape-slider values (σ along each principal direction).
    pub shape: Vec<f32>,
    /// A training identity whose code replaces the sliders' base, if picked.
    pub identity: Option<usize>,
    /// A fitted shape code, which replaces the sliders' base (before `identity`).
    pub code: Option<Vec<f32>>,
    /// Its clip, if any (played on the edited clip's playhead).
    pub timeline: Option<Timeline>,
}

/// The mirror image of hand keypoints `k` beside them: reflected across the plane whose normal
/// is the palm's width direction `n` (from the little finger's root to the index finger's)
/// and which lies [`ADD_GAP`] / 2 past the keypoint furthest along `n`, so the two hands are
/// `ADD_GAP` apart along `n`, thumb side to thumb side, whichever way the hand is turned. A
/// reflection turns a right hand into a left one and keeps every bone length.
pub fn beside(k: &[Vec3; NUM_KEYPOINTS]) -> [Vec3; NUM_KEYPOINTS] {
    let n = (k[5] - k[17]).try_normalize().unwrap_or(Vec3::X);
    let far = k.iter().map(|p| p.dot(n)).fold(f32::NEG_INFINITY, f32::max);
    let plane = far + ADD_GAP / 2.0;
    k.map(|p| p - 2.0 * (p.dot(n) - plane) * n)
}

/// The x-mirror of keypoints `k` across the plane `x = plane`.
fn mirror_across(k: &[Vec3; NUM_KEYPOINTS], plane: f32) -> [Vec3; NUM_KEYPOINTS] {
    k.map(|p| Vec3::new(2.0 * plane - p.x, p.y, p.z))
}

impl Session {
    /// The edited hand as a [`SceneHand`].
    fn edited(&self) -> SceneHand {
        SceneHand {
            keypoints: self.keypoints,
            hand: self.hand,
            shape: self.shape.clone(),
            identity: self.identity,
            code: self.code.clone(),
            timeline: self.timeline.clone(),
        }
    }

    /// Makes `h` the edited hand.
    fn set_edited(&mut self, h: SceneHand) {
        self.keypoints = h.keypoints;
        self.hand = h.hand;
        self.shape = h.shape;
        self.identity = h.identity;
        self.code = h.code;
        self.timeline = h.timeline;
    }

    /// The scene's hands, the edited one first, as `(side, keypoints)`.
    pub fn hands(&self) -> Vec<(Hand, [Vec3; NUM_KEYPOINTS])> {
        let mut v = vec![(self.hand, self.keypoints)];
        v.extend(self.other.as_ref().map(|o| (o.hand, o.keypoints)));
        v
    }

    /// Whether the scene holds a hand of `side`.
    pub fn has_hand(&self, side: Hand) -> bool {
        self.hand == side || self.other.as_ref().is_some_and(|o| o.hand == side)
    }

    /// Makes the other hand the edited one (and the edited one the other); `false` when there
    /// is no other hand.
    pub fn switch_hand(&mut self) -> bool {
        let Some(other) = self.other.take() else {
            return false;
        };
        self.other = Some(self.edited());
        self.set_edited(other);
        true
    }

    /// Makes the hand of `side` the edited one; `false` when the scene has none.
    pub fn edit_hand(&mut self, side: Hand) -> bool {
        self.hand == side || (self.has_hand(side) && self.switch_hand())
    }

    /// Adds a hand of `side` and makes it the edited one: the mirror image of the edited hand
    /// (its pose and shape) across a plane across its palm, just past its thumb side
    /// ([`beside`]), as two hands held alike with the thumbs towards each other. `None` (and no
    /// change) when the scene already has a hand of that side.
    pub fn add_hand(&mut self, side: Hand) -> Option<()> {
        if self.has_hand(side) {
            return None;
        }
        let new = SceneHand {
            keypoints: beside(&self.keypoints),
            hand: side,
            timeline: None,
            ..self.edited()
        };
        self.other = Some(self.edited());
        self.set_edited(new);
        Some(())
    }

    /// Removes the edited hand; the other one becomes the edited hand. `None` (and no change)
    /// when it is the only hand: a scene keeps at least one.
    pub fn remove_hand(&mut self) -> Option<Hand> {
        let other = self.other.take()?;
        let removed = self.hand;
        self.set_edited(other);
        Some(removed)
    }

    /// Replaces the scene's hands with `poses` (one or two, of different sides): each keeps the
    /// shape and clip of the scene's hand of its side, and a hand new to the scene takes the
    /// edited hand's shape. The edited side stays edited when it is among them. `None` (and no
    /// change) for no poses, more than two, or two of one side.
    pub fn set_poses(&mut self, poses: &[(Hand, [Vec3; NUM_KEYPOINTS])]) -> Option<()> {
        if poses.is_empty() || poses.len() > 2 || (poses.len() == 2 && poses[0].0 == poses[1].0) {
            return None;
        }
        let edited = self.edited();
        let of_side = |side: Hand, keypoints| {
            let base = if edited.hand == side {
                edited.clone()
            } else if let Some(o) = self.other.as_ref().filter(|o| o.hand == side) {
                o.clone()
            } else {
                SceneHand {
                    hand: side,
                    timeline: None,
                    ..edited.clone()
                }
            };
            SceneHand { keypoints, ..base }
        };
        let mut hands: Vec<SceneHand> = poses.iter().map(|&(h, k)| of_side(h, k)).collect();
        if let Some(i) = hands.iter().position(|h| h.hand == self.hand) {
            hands.swap(0, i);
        }
        let mut hands = hands.into_iter();
        self.set_edited(hands.next()?);
        self.other = hands.next();
        Some(())
    }

    /// Mirrors the scene across the world's x = 0 plane: every hand's keypoints and clip, each
    /// hand's side, and the camera (so a right hand becomes a left one where it is seen; a
    /// photo view's camera is left for the orbit view: the photo is not mirrored).
    pub fn mirror_scene(&mut self) {
        let flip = |k: [Vec3; NUM_KEYPOINTS]| mirror_across(&k, 0.0);
        let flip_clip = |t: &mut Option<Timeline>| {
            if let Some(t) = t {
                t.keys.values_mut().for_each(|k| *k = flip(*k));
            }
        };
        self.keypoints = flip(self.keypoints);
        flip_clip(&mut self.timeline);
        self.hand = self.hand.opposite();
        if let Some(o) = &mut self.other {
            o.keypoints = flip(o.keypoints);
            flip_clip(&mut o.timeline);
            o.hand = o.hand.opposite();
        }
        self.camera.target.x = -self.camera.target.x;
        self.camera.yaw = -self.camera.yaw;
        self.camera.lens = None;
    }

    /// Puts the other hand's clip on the edited clip's playhead and shows its pose there (a
    /// hand without a clip stays where it is).
    pub fn follow_playhead(&mut self) {
        let Some(playhead) = self.timeline.as_ref().map(|t| t.playhead) else {
            return;
        };
        if let Some(o) = &mut self.other
            && let Some(t) = &mut o.timeline
        {
            t.playhead = playhead.clamp(0.0, (t.frames - 1) as f32);
            if let Some(p) = t.pose_at(t.playhead) {
                o.keypoints = p;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::camera::OrbitCamera;
    use crate::skeleton::Skeleton;
    use crate::skeleton::kinematics::NamedPose;

    fn right_hand() -> Session {
        let rest = crate::Template::bundled().unwrap().rest;
        Session {
            keypoints: NamedPose::Relaxed.keypoints(&rest),
            hand: Hand::Right,
            shape: vec![0.5, -1.0],
            identity: Some(3),
            code: None,
            camera: OrbitCamera::default(),
            timeline: None,
            other: None,
        }
    }

    #[test]
    fn an_added_hand_is_a_valid_mirror_beside_the_first() {
        let mut s = right_hand();
        assert_eq!(s.add_hand(Hand::Right), None, "there is a right hand");
        let first = s.keypoints;
        assert_eq!(s.add_hand(Hand::Left), Some(()));
        assert_eq!(s.hand, Hand::Left, "the new hand is edited");
        assert_eq!(s.other.as_ref().unwrap().keypoints, first);
        assert_eq!(s.shape, vec![0.5, -1.0], "same shape");
        assert_eq!(s.identity, Some(3));
        // A valid left hand with the same bone lengths.
        let l = Skeleton::new(s.keypoints, Hand::Left).expect("valid left hand");
        let r = Skeleton::new(first, Hand::Right).unwrap();
        for (a, b) in l.bone_lengths().iter().zip(r.bone_lengths().iter()) {
            assert!((a - b).abs() < 1e-6);
        }
        // Beside it, not overlapping: apart by the gap along the palm's width.
        let n = (first[5] - first[17]).normalize();
        let range = |k: &[Vec3; 21]| {
            k.iter()
                .fold((f32::INFINITY, f32::NEG_INFINITY), |(a, b), p| {
                    (a.min(p.dot(n)), b.max(p.dot(n)))
                })
        };
        let (a, b) = (range(&first), range(&s.keypoints));
        let gap = (b.0 - a.1).max(a.0 - b.1);
        assert!((gap - ADD_GAP).abs() < 1e-5, "gap {gap}");
        // Turned any way, the new hand still lands beside it.
        let turn = glam::Quat::from_euler(glam::EulerRot::XYZ, 0.7, -1.2, 2.0);
        let turned = first.map(|p| turn * p);
        let other = beside(&turned);
        Skeleton::new(other, Hand::Left).expect("a valid left hand");
        let n = (turned[5] - turned[17]).normalize();
        let lo = other.iter().map(|p| p.dot(n)).fold(f32::INFINITY, f32::min);
        let hi = turned
            .iter()
            .map(|p| p.dot(n))
            .fold(f32::NEG_INFINITY, f32::max);
        assert!((lo - hi - ADD_GAP).abs() < 1e-5);
        assert_eq!(s.add_hand(Hand::Left), None, "two hands at most");
        assert_eq!(s.add_hand(Hand::Right), None);
    }

    #[test]
    fn switching_swaps_everything_of_the_edited_hand() {
        let mut s = right_hand();
        assert!(!s.switch_hand(), "one hand: nothing to switch to");
        s.add_hand(Hand::Left);
        s.shape = vec![2.0, 2.0];
        s.timeline = Some(Timeline::new(s.keypoints, 10, 30.0));
        let left = s.clone();
        assert!(s.switch_hand());
        assert_eq!(s.hand, Hand::Right);
        assert_eq!(s.shape, vec![0.5, -1.0]);
        assert!(s.timeline.is_none());
        assert_eq!(s.other.as_ref().unwrap().shape, vec![2.0, 2.0]);
        assert!(s.edit_hand(Hand::Right), "already edited");
        assert!(s.edit_hand(Hand::Left));
        assert_eq!(s, left, "switching twice is the identity");
    }

    #[test]
    fn removing_keeps_the_other_hand_and_never_the_last() {
        let mut s = right_hand();
        assert_eq!(s.remove_hand(), None);
        s.add_hand(Hand::Left);
        assert_eq!(s.remove_hand(), Some(Hand::Left));
        assert_eq!(s, right_hand());
    }

    #[test]
    fn mirroring_the_scene_swaps_both_sides() {
        let mut s = right_hand();
        s.add_hand(Hand::Left);
        let before = s.clone();
        s.mirror_scene();
        assert_eq!(s.hand, Hand::Right);
        assert_eq!(s.other.as_ref().unwrap().hand, Hand::Left);
        assert!(Skeleton::new(s.keypoints, s.hand).is_ok());
        assert!(Skeleton::new(s.other.as_ref().unwrap().keypoints, Hand::Left).is_ok());
        s.mirror_scene();
        assert_eq!(s, before);
    }

    #[test]
    fn the_other_clip_follows_the_playhead() {
        let mut s = right_hand();
        s.add_hand(Hand::Left);
        // The left hand (edited now) gets an 11-frame clip moving 10 cm.
        let a = s.keypoints;
        let mut t = Timeline::new(a, 11, 30.0);
        t.set_key(10, a.map(|p| p + Vec3::X * 0.1));
        s.timeline = Some(t.clone());
        // The right hand is edited with a 5-frame clip at frame 4; the left one follows.
        s.switch_hand();
        s.timeline = Some(Timeline::new(s.keypoints, 5, 30.0));
        s.timeline.as_mut().unwrap().playhead = 4.0;
        s.follow_playhead();
        let o = s.other.as_ref().unwrap();
        assert_eq!(o.timeline.as_ref().unwrap().playhead, 4.0);
        assert_eq!(o.keypoints, t.pose_at(4.0).unwrap());
        assert_ne!(o.keypoints, a, "it moved");
    }

    #[test]
    fn opened_poses_replace_the_hands_and_keep_their_shapes() {
        let mut s = right_hand();
        s.add_hand(Hand::Left);
        s.shape = vec![9.0, 9.0]; // the left hand's own shape
        s.switch_hand(); // edit the right hand
        let (r, l) = (s.keypoints, s.other.as_ref().unwrap().keypoints);
        let moved = |k: [Vec3; 21]| k.map(|p| p + Vec3::Y * 0.01);
        assert_eq!(s.set_poses(&[]), None);
        assert_eq!(s.set_poses(&[(Hand::Left, l), (Hand::Left, l)]), None);
        // Both, left first in the file: the right hand stays edited.
        s.set_poses(&[(Hand::Left, moved(l)), (Hand::Right, moved(r))]);
        assert_eq!((s.hand, s.keypoints), (Hand::Right, moved(r)));
        let o = s.other.clone().unwrap();
        assert_eq!(
            (o.hand, o.keypoints, o.shape),
            (Hand::Left, moved(l), vec![9.0, 9.0])
        );
        // One hand: the scene has that hand only, with its shape.
        s.set_poses(&[(Hand::Left, l)]);
        assert_eq!((s.hand, s.shape.clone()), (Hand::Left, vec![9.0, 9.0]));
        assert!(s.other.is_none());
        // A hand new to the scene takes the edited hand's shape.
        s.set_poses(&[(Hand::Right, r), (Hand::Left, l)]);
        assert_eq!(s.hand, Hand::Left);
        assert_eq!(s.other.as_ref().unwrap().shape, vec![9.0, 9.0]);
    }
}

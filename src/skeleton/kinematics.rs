//! Forward kinematics over the skeleton's own angle convention, and named pose presets.
//!
//! An [`Articulation`] holds the flexion and abduction of the 15 finger bones. Applied to a
//! rest skeleton it keeps the palm (wrist and first joints) and the bone lengths, and rebuilds
//! each finger chain so that [`Skeleton::new`] recovers exactly the given angles.

use glam::{Mat3, Vec3};

use super::frames::{JointAngles, child_frame, direction_from_angles};
use super::topology::{Finger, NUM_BONES, NUM_KEYPOINTS, finger_bone, palmar_bone};
use super::{Skeleton, SkeletonError};

/// Flexion and abduction of every finger bone: `angles[finger][level]`.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Articulation {
    /// Per finger (thumb first), per level (proximal first).
    pub angles: [[JointAngles; 3]; 5],
}

impl Articulation {
    /// The articulation of an existing skeleton.
    pub fn of(skeleton: &Skeleton) -> Articulation {
        Articulation {
            angles: std::array::from_fn(|f| {
                std::array::from_fn(|l| skeleton.bone_angles(finger_bone(Finger::ALL[f], l)))
            }),
        }
    }
}

/// Rebuilds the finger chains of `rest` with the angles of `art` and the bone `lengths`
/// (the rest lengths when `None`; palmar lengths are ignored, the palm is kept). Returns
/// world-space keypoints for `rest`'s hand.
pub fn forward(
    rest: &Skeleton,
    art: &Articulation,
    lengths: Option<&[f32; NUM_BONES]>,
) -> [Vec3; NUM_KEYPOINTS] {
    let rest_lengths = rest.bone_lengths();
    let lengths = lengths.unwrap_or(&rest_lengths);
    let mut hp = *rest.hand_points();
    for f in Finger::ALL {
        let mut frame = rest.bone_frame(palmar_bone(f));
        let mut pos = hp[f.keypoint(0)];
        for level in 0..3 {
            let a = art.angles[f.index()][level];
            let b = finger_bone(f, level);
            pos += frame * direction_from_angles(a) * lengths[b];
            frame = child_frame(frame, a);
            hp[f.keypoint(level + 1)] = pos;
        }
    }
    hp.map(|p| rest.hand().mirror_point(p))
}

/// The template's rest keypoints (hand space) with the palm reshaped: the MCPs spread across
/// the palm by `palm_width` about the middle MCP, the thumb's palmar bone turned by
/// `thumb = [yaw, pitch]` (radians, about the palm's y and x axes), each palmar bone scaled by
/// its `length_factors` entry and everything by `scale` about the wrist. The finger chains are
/// carried along unchanged; [`forward`] rebuilds them.
pub fn reshape_palm(
    rest: &Skeleton,
    scale: f32,
    palm_width: f32,
    thumb: [f32; 2],
    length_factors: &[f32; NUM_BONES],
) -> [Vec3; NUM_KEYPOINTS] {
    let hp = *rest.hand_points();
    let wrist = hp[0];
    let palm = rest.palm_rotation();
    let to_palm = |v: Vec3| palm.transpose() * v;
    let mid_x = to_palm(hp[Finger::Middle.keypoint(0)] - wrist).x;
    let thumb_rot = Mat3::from_rotation_y(thumb[0]) * Mat3::from_rotation_x(thumb[1]);
    let mut kp = hp;
    for f in Finger::ALL {
        let base = f.keypoint(0);
        let mut q = to_palm(hp[base] - wrist);
        q.x = mid_x + (q.x - mid_x) * palm_width;
        if f == Finger::Thumb {
            q = thumb_rot * q;
        }
        let q = q * length_factors[palmar_bone(f)] * scale;
        let new_base = wrist + palm * q;
        for j in 0..4 {
            kp[f.keypoint(j)] = hp[f.keypoint(j)] - hp[base] + new_base;
        }
    }
    kp
}

/// Named hand poses, used as presets by the studio, the sample poses of the tests and the
/// synthetic data.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum NamedPose {
    /// The template's rest pose: flat, open.
    Flat,
    /// Fingers straight and spread a little.
    Open,
    /// A natural resting curl.
    Relaxed,
    /// A closed fist with the thumb across the fingers.
    Fist,
    /// Index finger extended, the others closed.
    Point,
    /// Thumb and index tips brought together.
    Pinch,
    /// Thumb and index form a ring, the other fingers extended.
    Ok,
    /// Index and middle extended and spread, the others closed.
    Peace,
    /// Fingers straight and spread wide.
    Spread,
    /// Knuckles straight, finger joints strongly bent.
    Claw,
    /// A fist with the thumb extended.
    ThumbsUp,
}

/// Per finger: MCP flexion, MCP abduction, PIP flexion, DIP flexion (degrees, added to the rest
/// pose). For the thumb the four values are CMC flexion, CMC abduction, MCP flexion, IP flexion.
pub type Deltas = [[f32; 4]; 5];

/// Applies joint-angle deltas (degrees, see [`Deltas`]) to an articulation.
pub fn apply_deltas(rest: &Articulation, d: &Deltas) -> Articulation {
    let mut art = *rest;
    for (f, fd) in d.iter().enumerate() {
        let a = &mut art.angles[f];
        a[0].flexion += fd[0].to_radians();
        a[0].abduction += fd[1].to_radians();
        a[1].flexion += fd[2].to_radians();
        a[2].flexion += fd[3].to_radians();
    }
    art
}

impl NamedPose {
    /// All presets.
    pub const ALL: [NamedPose; 11] = [
        NamedPose::Flat,
        NamedPose::Open,
        NamedPose::Relaxed,
        NamedPose::Fist,
        NamedPose::Point,
        NamedPose::Pinch,
        NamedPose::Ok,
        NamedPose::Peace,
        NamedPose::Spread,
        NamedPose::Claw,
        NamedPose::ThumbsUp,
    ];

    /// Lower-case name, e.g. `"thumbs-up"`.
    pub fn name(self) -> &'static str {
        match self {
            NamedPose::Flat => "flat",
            NamedPose::Open => "open",
            NamedPose::Relaxed => "relaxed",
            NamedPose::Fist => "fist",
            NamedPose::Point => "point",
            NamedPose::Pinch => "pinch",
            NamedPose::Ok => "ok",
            NamedPose::Peace => "peace",
            NamedPose::Spread => "spread",
            NamedPose::Claw => "claw",
            NamedPose::ThumbsUp => "thumbs-up",
        }
    }

    /// Looks a preset up by name.
    pub fn from_name(name: &str) -> Option<NamedPose> {
        NamedPose::ALL.into_iter().find(|p| p.name() == name)
    }

    /// This preset's joint-angle deltas from the rest pose.
    pub fn deltas(self) -> Deltas {
        const CLOSED: [f32; 4] = [85.0, 0.0, 100.0, 65.0];
        const STRAIGHT: [f32; 4] = [0.0; 4];
        const THUMB_ACROSS: [f32; 4] = [35.0, -20.0, 35.0, 40.0];
        match self {
            NamedPose::Flat => [STRAIGHT; 5],
            NamedPose::Open => [
                [0.0, 8.0, 0.0, 0.0],
                [-5.0, 5.0, 0.0, 0.0],
                [-5.0, 0.0, 0.0, 0.0],
                [-5.0, -4.0, 0.0, 0.0],
                [-5.0, -8.0, 0.0, 0.0],
            ],
            NamedPose::Relaxed => [
                [10.0, -5.0, 15.0, 15.0],
                [20.0, 0.0, 30.0, 15.0],
                [25.0, 0.0, 35.0, 18.0],
                [30.0, 0.0, 38.0, 20.0],
                [35.0, 0.0, 40.0, 22.0],
            ],
            NamedPose::Fist => [THUMB_ACROSS, CLOSED, CLOSED, CLOSED, CLOSED],
            NamedPose::Point => [THUMB_ACROSS, STRAIGHT, CLOSED, CLOSED, CLOSED],
            NamedPose::Pinch => [
                [45.0, -25.0, 15.0, 0.0],
                [40.0, 0.0, 45.0, 25.0],
                [30.0, 0.0, 35.0, 20.0],
                [30.0, 0.0, 35.0, 20.0],
                [30.0, 0.0, 35.0, 20.0],
            ],
            NamedPose::Ok => [
                [30.0, -25.0, 45.0, 5.0],
                [45.0, 0.0, 60.0, 35.0],
                [5.0, 0.0, 5.0, 5.0],
                [5.0, -4.0, 5.0, 5.0],
                [5.0, -8.0, 5.0, 5.0],
            ],
            NamedPose::Peace => [
                THUMB_ACROSS,
                [0.0, 8.0, 0.0, 0.0],
                [0.0, -6.0, 0.0, 0.0],
                CLOSED,
                CLOSED,
            ],
            NamedPose::Spread => [
                [0.0, 20.0, 0.0, 0.0],
                [0.0, 15.0, 0.0, 0.0],
                [0.0, 0.0, 0.0, 0.0],
                [0.0, -12.0, 0.0, 0.0],
                [0.0, -22.0, 0.0, 0.0],
            ],
            NamedPose::Claw => [
                [20.0, -10.0, 30.0, 40.0],
                [0.0, 0.0, 80.0, 70.0],
                [0.0, 0.0, 80.0, 70.0],
                [0.0, 0.0, 80.0, 70.0],
                [0.0, 0.0, 80.0, 70.0],
            ],
            NamedPose::ThumbsUp => [[-10.0, 10.0, -5.0, 0.0], CLOSED, CLOSED, CLOSED, CLOSED],
        }
    }

    /// This preset's articulation, as deltas applied to a rest articulation.
    pub fn articulation(self, rest: &Articulation) -> Articulation {
        apply_deltas(rest, &self.deltas())
    }

    /// World keypoints of this preset on `rest`'s palm and bone lengths.
    pub fn keypoints(self, rest: &Skeleton) -> [Vec3; NUM_KEYPOINTS] {
        forward(rest, &self.articulation(&Articulation::of(rest)), None)
    }

    /// This preset as a skeleton built on `rest`.
    pub fn skeleton(self, rest: &Skeleton) -> Result<Skeleton, SkeletonError> {
        Skeleton::new(self.keypoints(rest), rest.hand())
    }
}

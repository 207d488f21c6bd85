//! Joint-local coordinates shared by the ground truth's detail and pose correctives: for a
//! finger joint, where a point sits along the parent bone (`s`, m, positive towards the child),
//! how far it is from the bone axis (`radius`, m) and on which side (`side`: +1 palm-wards,
//! −1 dorsal).

use glam::Vec3;

use crate::skeleton::topology::{finger_bone, palmar_bone};
use crate::skeleton::{Finger, Skeleton};

/// One finger joint of a skeleton (MCP, PIP or DIP; CMC, MCP or IP for the thumb).
#[derive(Clone, Copy, Debug)]
pub struct Joint {
    /// The finger.
    pub finger: Finger,
    /// 0 for the joint at the end of the palmar bone, 1 and 2 for the next ones.
    pub level: usize,
    /// The joint centre (hand space).
    pub centre: Vec3,
    /// Unit direction of the parent bone, towards the joint.
    pub axis: Vec3,
    /// Unit palm-ward direction perpendicular to the axis (the flexion direction).
    pub palmward: Vec3,
    /// The parent part (0 for the palm).
    pub parent_part: usize,
    /// The child part.
    pub child_part: usize,
}

/// Where a point sits relative to a joint.
#[derive(Clone, Copy, Debug)]
pub struct JointCoords {
    /// Signed distance along the axis from the centre (m).
    pub s: f32,
    /// Distance from the axis (m).
    pub radius: f32,
    /// Cosine of the angle from the palm-ward direction around the axis.
    pub side: f32,
    /// Unit radial direction (from the axis to the point).
    pub radial: Vec3,
}

impl Joint {
    /// The 15 finger joints of a skeleton, thumb first.
    pub fn all(skel: &Skeleton) -> Vec<Joint> {
        let mut out = Vec::with_capacity(15);
        for f in Finger::ALL {
            for level in 0..3 {
                let parent_bone = if level == 0 {
                    palmar_bone(f)
                } else {
                    finger_bone(f, level - 1)
                };
                let frame = skel.bone_frame(parent_bone);
                out.push(Joint {
                    finger: f,
                    level,
                    centre: skel.hand_points()[f.keypoint(level)],
                    axis: frame.z_axis,
                    palmward: frame.x_axis,
                    parent_part: if level == 0 { 0 } else { 3 * f.index() + level },
                    child_part: 1 + 3 * f.index() + level,
                });
            }
        }
        out
    }

    /// Coordinates of `p` relative to this joint.
    pub fn coords(&self, p: Vec3) -> JointCoords {
        let d = p - self.centre;
        let s = d.dot(self.axis);
        let r = d - s * self.axis;
        let radius = r.length();
        let radial = if radius > 1e-9 {
            r / radius
        } else {
            self.palmward
        };
        JointCoords {
            s,
            radius,
            side: radial.dot(self.palmward),
            radial,
        }
    }
}

/// exp(−(x/σ)²).
pub fn gauss(x: f32, sigma: f32) -> f32 {
    let t = x / sigma;
    (-t * t).exp()
}

/// Hermite smoothstep from 0 at `a` to 1 at `b`.
pub fn smoothstep(a: f32, b: f32, x: f32) -> f32 {
    let t = ((x - a) / (b - a)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

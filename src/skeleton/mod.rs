//! The hand skeleton: 21 keypoints in, bone frames, the 16 part local coordinate systems
//! (LCS), local poses θ_i and bone features out (PHRIT §3.1.2, restated in
//! `shared/design/skeleton.md`). Everything here is plain geometry on `glam` types; the model's
//! tensor version of the same maths lives with the model.
//!
//! Conventions: metres; keypoints in mediapipe order; all frames are computed in *hand space*
//! (the world for right hands, its x-mirror for left hands, see [`crate::hand`]), where they are
//! proper rotations whose columns are the x, y, z axes.

mod error;
pub mod frames;
pub mod ik;
pub mod kinematics;
pub mod limits;
mod order;
pub mod topology;

pub use error::SkeletonError;
pub use frames::JointAngles;
pub use order::KeypointOrder;
pub use topology::{Finger, NUM_BONES, NUM_KEYPOINTS, NUM_PARTS};

use glam::{Affine3A, Mat3, Vec3};

use crate::hand::Hand;
use frames::{child_frame, joint_angles, knuckle_frame, palm_frame, signed_angle};
use topology::{BONES, KEYPOINT_NAMES, bone_name, finger_bone, palmar_bone, part_bone};

/// Smallest accepted wrist→middle-MCP distance (1 cm).
pub const MIN_PALM_LENGTH_M: f32 = 0.01;
/// Largest accepted wrist→middle-MCP distance (1 m).
pub const MAX_PALM_LENGTH_M: f32 = 1.0;
/// A bone shorter than this fraction of the palm length counts as zero-length.
const MIN_BONE_FRACTION: f32 = 1e-3;
/// Adjacent palmar bones whose sine of angle is below this count as collinear.
const MIN_PALMAR_SINE: f32 = 1e-3;

/// A local coordinate system: a rotation and an origin, both in hand space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lcs {
    /// `hand_from_lcs` rotation: its columns are the LCS axes in hand space.
    pub rotation: Mat3,
    /// The LCS origin in hand space.
    pub origin: Vec3,
}

impl Lcs {
    /// The affine map `hand_from_lcs`.
    pub fn hand_from_lcs(&self) -> Affine3A {
        Affine3A::from_mat3_translation(self.rotation, self.origin)
    }
}

/// A validated hand skeleton with its frames, angles and bone lengths.
#[derive(Clone, Debug)]
pub struct Skeleton {
    hand: Hand,
    keypoints: [Vec3; NUM_KEYPOINTS],
    hand_points: [Vec3; NUM_KEYPOINTS],
    bone_frames: [Mat3; NUM_BONES],
    bone_angles: [JointAngles; NUM_BONES],
    palm_rotation: Mat3,
    spread: [f32; 4],
    arch: [f32; 3],
}

/// Converts a slice of points into the fixed-size array, or a [`SkeletonError::WrongCount`].
pub fn keypoints_from_slice(points: &[Vec3]) -> Result<[Vec3; NUM_KEYPOINTS], SkeletonError> {
    points.try_into().map_err(|_| SkeletonError::WrongCount {
        found: points.len(),
    })
}

impl Skeleton {
    /// Builds the skeleton of `hand` from world-space keypoints in mediapipe order (metres).
    ///
    /// Fails with a typed error on non-finite values, an absurd scale, zero-length bones,
    /// collinear adjacent palmar bones or a palm folded onto itself. Straight or hyper-flexed
    /// fingers are valid.
    pub fn new(keypoints: [Vec3; NUM_KEYPOINTS], hand: Hand) -> Result<Skeleton, SkeletonError> {
        if let Some(index) = keypoints.iter().position(|p| !p.is_finite()) {
            return Err(SkeletonError::NonFinite {
                index,
                name: KEYPOINT_NAMES[index],
            });
        }
        let hp: [Vec3; NUM_KEYPOINTS] = std::array::from_fn(|i| hand.mirror_point(keypoints[i]));
        let bone_vec = |b: usize| hp[BONES[b].1] - hp[BONES[b].0];

        let palm_length = bone_vec(palmar_bone(Finger::Middle)).length();
        if !(MIN_PALM_LENGTH_M..=MAX_PALM_LENGTH_M).contains(&palm_length) {
            return Err(SkeletonError::AbsurdScale {
                palm_length_m: palm_length,
                min_m: MIN_PALM_LENGTH_M,
                max_m: MAX_PALM_LENGTH_M,
            });
        }
        for b in 0..NUM_BONES {
            let length_m = bone_vec(b).length();
            if length_m < MIN_BONE_FRACTION * palm_length {
                return Err(SkeletonError::ZeroLengthBone {
                    bone: bone_name(b),
                    length_m,
                });
            }
        }

        // Unit palmar directions m_k and the plane normals p_k = m_k × m_{k+1} (palm-wards).
        let m: [Vec3; 5] = std::array::from_fn(|k| bone_vec(k).normalize());
        let mut p = [Vec3::ZERO; 4];
        for k in 0..4 {
            let c = m[k].cross(m[k + 1]);
            if c.length() < MIN_PALMAR_SINE {
                return Err(SkeletonError::CollinearPalmarBones {
                    a: bone_name(k),
                    b: bone_name(k + 1),
                });
            }
            p[k] = c.normalize();
        }
        // Finger-plane normals: thumb p0, index p1, middle mean(p1,p2), ring mean(p2,p3), pinky p3.
        let normals_raw = [p[0], p[1], p[1] + p[2], p[2] + p[3], p[3]];
        let mut normals = [Vec3::ZERO; 5];
        for (f, n) in normals_raw.iter().enumerate() {
            normals[f] = n.try_normalize().ok_or(SkeletonError::FoldedPalm {
                finger: Finger::ALL[f].name(),
            })?;
        }

        let palm_rotation =
            palm_frame(m[1], m[2]).ok_or_else(|| SkeletonError::CollinearPalmarBones {
                a: bone_name(1),
                b: bone_name(2),
            })?;

        let mut bone_frames = [Mat3::IDENTITY; NUM_BONES];
        let mut bone_angles = [JointAngles::default(); NUM_BONES];
        for f in Finger::ALL {
            // The palmar bone's frame is its knuckle frame: z along the bone.
            let mut frame = knuckle_frame(m[f.index()], normals[f.index()]);
            bone_frames[palmar_bone(f)] = frame;
            for level in 0..3 {
                let b = finger_bone(f, level);
                let l_in_parent = frame.transpose() * bone_vec(b).normalize();
                let a = joint_angles(l_in_parent);
                frame = frames::orthonormalize(child_frame(frame, a));
                bone_frames[b] = frame;
                bone_angles[b] = a;
            }
        }

        // Palm spreading: signed angles between adjacent palmar bones about the palm-ward
        // normal, so that a natural spread is positive (as in Hand-BMC's ranges).
        let palmward = -palm_rotation.y_axis;
        let spread = std::array::from_fn(|k| signed_angle(m[k], m[k + 1], palmward));
        // Palm arching: signed angles between adjacent palm planes about their shared bone.
        let arch = std::array::from_fn(|k| signed_angle(p[k], p[k + 1], m[k + 1]));

        Ok(Skeleton {
            hand,
            keypoints,
            hand_points: hp,
            bone_frames,
            bone_angles,
            palm_rotation,
            spread,
            arch,
        })
    }

    /// Which hand this is.
    pub fn hand(&self) -> Hand {
        self.hand
    }

    /// The keypoints as given, in world space (mediapipe order).
    pub fn keypoints(&self) -> &[Vec3; NUM_KEYPOINTS] {
        &self.keypoints
    }

    /// The keypoints in hand space (mirrored for left hands).
    pub fn hand_points(&self) -> &[Vec3; NUM_KEYPOINTS] {
        &self.hand_points
    }

    /// The global palm rotation `hand_from_palm` (z along the middle palmar bone, y dorsal,
    /// x towards the thumb).
    pub fn palm_rotation(&self) -> Mat3 {
        self.palm_rotation
    }

    /// The rotation of bone `b` in hand space (z along the bone).
    pub fn bone_frame(&self, b: usize) -> Mat3 {
        self.bone_frames[b]
    }

    /// Flexion and abduction of finger bone `b`, measured in its parent's frame (zero for the
    /// palmar bones, whose configuration is the palm's spread and arch).
    pub fn bone_angles(&self, b: usize) -> JointAngles {
        self.bone_angles[b]
    }

    /// The rotation `parent_from_bone` of bone `b`: its frame ([`Skeleton::bone_frame`]) in
    /// its parent's, which is the bone ending where `b` starts, or the palm
    /// ([`Skeleton::palm_rotation`]) for the five palmar bones. Hand space, so a left hand's
    /// rotations are those of its mirror image (the same numbers as the right hand's pose).
    pub fn parent_from_bone(&self, b: usize) -> glam::Quat {
        let start = BONES[b].0;
        let parent = BONES
            .iter()
            .position(|&(_, end)| end == start)
            .map_or(self.palm_rotation, |p| self.bone_frames[p]);
        // Both are proper rotations; the product is renormalised against rounding, and the
        // sign chosen so that w ≥ 0 (q and −q are the same rotation).
        let q = glam::Quat::from_mat3(&(parent.transpose() * self.bone_frames[b])).normalize();
        if q.w < 0.0 { -q } else { q }
    }

    /// The four palm spreading angles (thumb-index, index-middle, middle-ring, ring-pinky).
    pub fn spread(&self) -> [f32; 4] {
        self.spread
    }

    /// The three palm arching angles (thumb/index/middle, index/middle/ring, middle/ring/pinky).
    pub fn arch(&self) -> [f32; 3] {
        self.arch
    }

    /// Midpoint of bone `b`, in hand space.
    pub fn bone_midpoint(&self, b: usize) -> Vec3 {
        let (i, j) = BONES[b];
        0.5 * (self.hand_points[i] + self.hand_points[j])
    }

    /// The LCS of part `p` in hand space: the palm frame at the middle palmar bone's midpoint
    /// for the palm, each finger bone's frame at its midpoint otherwise.
    pub fn lcs(&self, p: usize) -> Lcs {
        let b = part_bone(p);
        let rotation = if p == 0 {
            self.palm_rotation
        } else {
            self.bone_frames[b]
        };
        Lcs {
            rotation,
            origin: self.bone_midpoint(b),
        }
    }

    /// All 16 LCS in hand space.
    pub fn all_lcs(&self) -> [Lcs; NUM_PARTS] {
        std::array::from_fn(|p| self.lcs(p))
    }

    /// `world_from_lcs` of part `p`: a proper rigid transform. For a left hand it is the mirror
    /// conjugate `M · hand_from_lcs · M`, so a left-hand LCS is right-handed too and a point's
    /// left-LCS coordinates are the x-mirror of its coordinates in the mirrored right hand.
    pub fn world_from_lcs(&self, p: usize) -> Affine3A {
        let lcs = self.lcs(p);
        let mirror = self.hand.mirror();
        Affine3A::from_mat3_translation(mirror * lcs.rotation * mirror, mirror * lcs.origin)
    }

    /// Bone lengths in metres, in bone order.
    pub fn bone_lengths(&self) -> [f32; NUM_BONES] {
        std::array::from_fn(|b| {
            let (i, j) = BONES[b];
            (self.hand_points[j] - self.hand_points[i]).length()
        })
    }

    /// Local pose θ_p of part `p` (radians): 17 values for the palm (4 spread, 3 arch, then
    /// flexion and abduction at each of the five palmar joints, thumb first); for a finger
    /// bone, the flexion and abduction at its proximal joint, then at its distal joint (level
    /// 0 and 1) or nothing more (level 2).
    pub fn theta(&self, p: usize) -> Vec<f32> {
        let push = |v: &mut Vec<f32>, a: JointAngles| v.extend([a.flexion, a.abduction]);
        let mut v = Vec::with_capacity(topology::theta_dim(p));
        match topology::part_finger(p) {
            None => {
                v.extend(self.spread);
                v.extend(self.arch);
                for f in Finger::ALL {
                    push(&mut v, self.bone_angles[finger_bone(f, 0)]);
                }
            }
            Some((f, level)) => {
                push(&mut v, self.bone_angles[finger_bone(f, level)]);
                if level < 2 {
                    push(&mut v, self.bone_angles[finger_bone(f, level + 1)]);
                }
            }
        }
        v
    }

    /// The bone-feature inputs: all 20 lengths (the global encoder's input) and each part's
    /// local lengths L_p (the palm's five palmar lengths, or the finger bone's own length).
    pub fn bone_features(&self) -> BoneFeatures {
        let lengths = self.bone_lengths();
        let local = (0..NUM_PARTS)
            .map(|p| {
                if p == 0 {
                    lengths[..5].to_vec()
                } else {
                    vec![lengths[part_bone(p)]]
                }
            })
            .collect();
        BoneFeatures { lengths, local }
    }
}

/// Inputs of the bone-feature encoder (PHRIT's F_i before the global MLP).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct BoneFeatures {
    /// All 20 bone lengths (m), the input of the global bone encoder producing F_g.
    pub lengths: [f32; NUM_BONES],
    /// Per part, its local lengths L_p: 5 values for the palm, 1 for each finger bone.
    pub local: Vec<Vec<f32>>,
}

//! Synthetic identities: bone lengths within the real ranges of skeleton.md, palm width, thumb
//! placement, finger and palm girth, and fingertip pads, sampled smoothly per identity.

use glam::Vec3;
use rand::Rng;
use serde::{Deserialize, Serialize};

use super::surface::ShapeFactors;
use crate::skeleton::kinematics::{Articulation, forward, reshape_palm};
use crate::skeleton::topology::{finger_bone, palmar_bone};
use crate::skeleton::{Finger, NUM_BONES, NUM_KEYPOINTS, NUM_PARTS, Skeleton, SkeletonError};

/// Normalised bone-length ranges (by wrist→middle-MCP) per finger: palmar bone, then the three
/// finger bones (Spurr et al. / Hand-BMC, as listed in skeleton.md).
pub const LENGTH_RANGES: [[[f32; 2]; 4]; 5] = [
    [
        [0.390, 0.615],
        [0.341, 0.533],
        [0.315, 0.464],
        [0.246, 0.456],
    ],
    [
        [0.980, 1.083],
        [0.300, 0.571],
        [0.259, 0.369],
        [0.213, 0.375],
    ],
    [[1.0, 1.0], [0.278, 0.682], [0.256, 0.421], [0.252, 0.412]],
    [
        [0.923, 1.023],
        [0.276, 0.653],
        [0.226, 0.373],
        [0.253, 0.459],
    ],
    [
        [0.845, 1.051],
        [0.293, 0.442],
        [0.152, 0.307],
        [0.157, 0.326],
    ],
];

/// The sampled parameters of one identity.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct IdentityParams {
    /// Overall size relative to the template (wrist→middle-MCP length ratio).
    pub scale: f32,
    /// Palm width factor (spread of the MCPs across the palm).
    pub palm_width: f32,
    /// Thumb placement: rotation of the thumb's palmar bone about the palm normal and about the
    /// palm's lateral axis (radians), and its length factor.
    pub thumb_yaw: f32,
    /// See `thumb_yaw`.
    pub thumb_pitch: f32,
    /// Bone-length factors relative to the template, after clamping to the real ranges.
    pub length_factors: [f32; NUM_BONES],
    /// Girth and fingertip pads.
    pub shape: ShapeFactors,
}

impl IdentityParams {
    /// Samples an identity for a template rest skeleton.
    pub fn sample(rng: &mut impl Rng, template_rest: &Skeleton) -> IdentityParams {
        let scale = rng.random_range(0.86..1.06);
        let palm_width = rng.random_range(0.9..1.1);
        let thumb_yaw = rng.random_range(-6f32..6.0).to_radians();
        let thumb_pitch = rng.random_range(-6f32..6.0).to_radians();
        let rest_len = template_rest.bone_lengths();
        let mid = rest_len[palmar_bone(Finger::Middle)];
        let mut length_factors = [1.0f32; NUM_BONES];
        let mut girth = [1.0f32; NUM_PARTS];
        girth[0] = rng.random_range(0.9..1.1);
        let mut pad = [0.0f32; 5];
        let mut flatness = [0.0f32; 5];
        let palm_pad = rng.random_range(-1.0..2.5) * 1e-3;
        let back_pad = rng.random_range(-0.5..1.5) * 1e-3;
        for f in Finger::ALL {
            let common: f32 = rng.random_range(0.85..1.15);
            let finger_girth: f32 = rng.random_range(0.9..1.1);
            pad[f.index()] = rng.random_range(-0.15..0.15);
            flatness[f.index()] = rng.random_range(-0.08..0.08);
            let palmar: f32 = match f {
                Finger::Middle => 1.0,
                Finger::Thumb => rng.random_range(0.9..1.1),
                _ => rng.random_range(0.95..1.05),
            };
            let bones = [
                palmar_bone(f),
                finger_bone(f, 0),
                finger_bone(f, 1),
                finger_bone(f, 2),
            ];
            for (k, &b) in bones.iter().enumerate() {
                let factor = if k == 0 {
                    palmar
                } else {
                    common * rng.random_range(0.9..1.1)
                };
                // Clamp the normalised length to the real range (widened to hold the template).
                let r_t = rest_len[b] / mid;
                let [lo, hi] = LENGTH_RANGES[f.index()][k];
                let r = (r_t * factor).clamp(lo.min(r_t), hi.max(r_t));
                length_factors[b] = r / r_t;
                if k > 0 {
                    girth[b - 4] = finger_girth * rng.random_range(0.97..1.03);
                }
            }
        }
        IdentityParams {
            scale,
            palm_width,
            thumb_yaw,
            thumb_pitch,
            length_factors,
            shape: ShapeFactors {
                girth,
                pad,
                palm_pad,
                back_pad,
                flatness,
                bumps: Vec::new(),
            },
        }
    }

    /// The identity pushed `amount` (0: unchanged, 1: about one more range's width) beyond the
    /// training distribution, for measuring what a model cannot learn from it: each finger
    /// thicker or thinner and longer or shorter past the sampled ranges (bone lengths no longer
    /// clamped to the real ones), fuller pads, a thicker palm, and `4·⌈amount⌉` bumps and
    /// creases of 3-6 mm radius and 0.6-1.5 mm (× `amount`) height on the template's surface
    /// (`surface`: its vertices in the rest pose).
    pub fn beyond(mut self, amount: f32, surface: &[Vec3], rng: &mut impl Rng) -> IdentityParams {
        if amount <= 0.0 || surface.is_empty() {
            return self;
        }
        let sign = |rng: &mut dyn rand::RngCore| if rng.random_bool(0.5) { 1.0 } else { -1.0 };
        for f in Finger::ALL {
            let thick = 1.0 + 0.12 * amount * sign(rng);
            let long = 1.0 + 0.08 * amount * sign(rng);
            for level in 0..3 {
                let b = finger_bone(f, level);
                self.length_factors[b] *= long;
                self.shape.girth[b - 4] *= thick;
            }
            self.shape.pad[f.index()] *= 1.0 + amount;
            self.shape.flatness[f.index()] *= 1.0 + amount;
        }
        self.shape.girth[0] *= 1.0 + 0.1 * amount;
        self.shape.palm_pad += 1.5e-3 * amount;
        self.shape.back_pad += 0.5e-3 * amount;
        for _ in 0..4 * amount.ceil() as usize {
            let centre = surface[rng.random_range(0..surface.len())].to_array();
            self.shape.bumps.push(super::surface::Bump {
                centre,
                radius: rng.random_range(3e-3..6e-3),
                height: rng.random_range(0.6e-3..1.5e-3) * amount * sign(rng),
            });
        }
        self
    }

    /// The same shape factors with the overall scale folded into the girth (skinning scales
    /// finger parts along their bones only).
    pub fn scaled_shape(&self) -> ShapeFactors {
        let mut s = self.shape.clone();
        s.girth.iter_mut().for_each(|g| *g *= self.scale);
        s
    }

    /// The identity's rest keypoints (hand space, tips not yet on its surface): the template's
    /// palm reshaped, and finger chains rebuilt with the template's rest angles.
    pub fn rest_keypoints(
        &self,
        template_rest: &Skeleton,
    ) -> Result<[Vec3; NUM_KEYPOINTS], SkeletonError> {
        let palm_only = Skeleton::new(
            reshape_palm(
                template_rest,
                self.scale,
                self.palm_width,
                [self.thumb_yaw, self.thumb_pitch],
                &self.length_factors,
            ),
            crate::Hand::Right,
        )?;
        let mut lengths = template_rest.bone_lengths();
        for (b, l) in lengths.iter_mut().enumerate() {
            *l *= self.length_factors[b] * self.scale;
        }
        let art = Articulation::of(template_rest);
        Ok(forward(&palm_only, &art, Some(&lengths)))
    }
}

//! The fit's low-dimensional, bone-length-preserving hand parameterisation: a root transform,
//! the palm's shape, per-bone length factors and the finger joint angles. Keypoints follow
//! from the parameters by forward kinematics on the template's rest skeleton, so every
//! parameter vector gives a valid hand with exactly the bone lengths it says.
//!
//! Layout of the 60 parameters (`q`):
//!
//! | index | meaning | unit |
//! |---|---|---|
//! | 0..3 | root rotation, axis-angle applied before the base rotation | rad |
//! | 3..6 | translation of the rest keypoints' centroid | m |
//! | 6 | log overall scale | - |
//! | 7 | log palm width (MCP spread) | - |
//! | 8..10 | thumb palmar-bone yaw and pitch | rad |
//! | 10..30 | log bone-length factors, bone order | - |
//! | 30..60 | flexion, abduction of each finger bone: finger, then level | rad |

use glam::{Mat3, Quat, Vec3};

use crate::hand::Hand;
use crate::linalg::{LmSettings, levenberg_marquardt};
use crate::skeleton::frames::JointAngles;
use crate::skeleton::kinematics::{Articulation, forward, reshape_palm};
use crate::skeleton::{NUM_BONES, NUM_KEYPOINTS, Skeleton, SkeletonError};

/// Number of parameters.
pub const DIM: usize = 60;
/// Index of the root rotation (3).
pub const ROTATION: usize = 0;
/// Index of the translation (3).
pub const TRANSLATION: usize = 3;
/// Index of the log overall scale.
pub const SCALE: usize = 6;
/// Index of the log palm width.
pub const PALM_WIDTH: usize = 7;
/// Index of the thumb yaw and pitch (2).
pub const THUMB: usize = 8;
/// Index of the 20 log bone-length factors.
pub const LENGTHS: usize = 10;
/// Index of the 30 joint angles.
pub const ANGLES: usize = 30;

/// A parameter vector.
pub type Params = [f32; DIM];

/// Index of finger `f`'s level-`level` flexion (its abduction follows).
pub fn angle_index(f: usize, level: usize) -> usize {
    ANGLES + 6 * f + 2 * level
}

/// Maps parameters to keypoints around a rest skeleton and a base orientation.
#[derive(Clone, Debug)]
pub struct Parameterisation {
    rest: Skeleton,
    centre: Vec3,
    base: Mat3,
}

impl Parameterisation {
    /// The parameterisation over `rest` (the template's rest skeleton, right hand) with the
    /// identity base rotation.
    pub fn new(rest: &Skeleton) -> Parameterisation {
        let hp = rest.hand_points();
        let centre = hp.iter().copied().sum::<Vec3>() / NUM_KEYPOINTS as f32;
        Parameterisation {
            rest: rest.clone(),
            centre,
            base: Mat3::IDENTITY,
        }
    }

    /// The same with another base rotation (the root rotation parameters act on top of it).
    pub fn with_base(mut self, base: Mat3) -> Parameterisation {
        self.base = base;
        self
    }

    /// The base rotation.
    pub fn base(&self) -> Mat3 {
        self.base
    }

    /// The rest skeleton's keypoint centroid (the point the root transform turns about).
    pub fn centre(&self) -> Vec3 {
        self.centre
    }

    /// The rest hand at the origin of this parameterisation: zero except the rest angles.
    pub fn rest_params(&self) -> Params {
        let mut q = [0.0; DIM];
        self.set_articulation(&mut q, &Articulation::of(&self.rest));
        q.iter_mut()
            .skip(TRANSLATION)
            .take(3)
            .zip(self.centre.to_array())
            .for_each(|(o, c)| *o = c);
        q
    }

    /// Writes an articulation's angles into `q`.
    pub fn set_articulation(&self, q: &mut Params, art: &Articulation) {
        for (f, chain) in art.angles.iter().enumerate() {
            for (level, a) in chain.iter().enumerate() {
                q[angle_index(f, level)] = a.flexion;
                q[angle_index(f, level) + 1] = a.abduction;
            }
        }
    }

    /// The articulation in `q`.
    pub fn articulation(&self, q: &Params) -> Articulation {
        Articulation {
            angles: std::array::from_fn(|f| {
                std::array::from_fn(|level| JointAngles {
                    flexion: q[angle_index(f, level)],
                    abduction: q[angle_index(f, level) + 1],
                })
            }),
        }
    }

    /// The root rotation of `q` (`world_from_hand` without translation).
    pub fn rotation(&self, q: &Params) -> Mat3 {
        let axis_angle = Vec3::new(q[ROTATION], q[ROTATION + 1], q[ROTATION + 2]);
        Mat3::from_quat(Quat::from_scaled_axis(axis_angle)) * self.base
    }

    /// The bone lengths `q` gives (m).
    pub fn bone_lengths(&self, q: &Params) -> [f32; NUM_BONES] {
        let rest = self.rest.bone_lengths();
        let scale = q[SCALE].exp();
        std::array::from_fn(|b| rest[b] * q[LENGTHS + b].exp() * scale)
    }

    /// World keypoints (right hand, mediapipe order) of `q`.
    pub fn keypoints(&self, q: &Params) -> Result<[Vec3; NUM_KEYPOINTS], SkeletonError> {
        if let Some(index) = q.iter().position(|v| !v.is_finite()) {
            return Err(SkeletonError::NonFinite {
                index: index.min(NUM_KEYPOINTS - 1),
                name: "fit parameter",
            });
        }
        let factors: [f32; NUM_BONES] = std::array::from_fn(|b| q[LENGTHS + b].exp());
        let palm = reshape_palm(
            &self.rest,
            q[SCALE].exp(),
            q[PALM_WIDTH].exp(),
            [q[THUMB], q[THUMB + 1]],
            &factors,
        );
        let palm_only = Skeleton::new(palm, Hand::Right)?;
        let hp = forward(
            &palm_only,
            &self.articulation(q),
            Some(&self.bone_lengths(q)),
        );
        let r = self.rotation(q);
        let t = Vec3::new(q[TRANSLATION], q[TRANSLATION + 1], q[TRANSLATION + 2]);
        Ok(hp.map(|p| r * (p - self.centre) + t))
    }

    /// The right-hand skeleton of `q`.
    pub fn skeleton(&self, q: &Params) -> Result<Skeleton, SkeletonError> {
        Skeleton::new(self.keypoints(q)?, Hand::Right)
    }

    /// Parameters whose keypoints best match `target` (right hand, world): the root from the
    /// palm frames, then Levenberg-Marquardt on the keypoint distances. Also returns the RMS
    /// keypoint error (m).
    pub fn from_keypoints(
        rest: &Skeleton,
        target: &[Vec3; NUM_KEYPOINTS],
    ) -> Result<(Parameterisation, Params, f32), SkeletonError> {
        let skel = Skeleton::new(*target, Hand::Right)?;
        let base = skel.palm_rotation() * rest.palm_rotation().transpose();
        let param = Parameterisation::new(rest).with_base(base);
        let mut q = param.rest_params();
        let rest_palm = rest.bone_lengths()[2];
        let target_palm = skel.bone_lengths()[2];
        q[SCALE] = (target_palm / rest_palm).ln();
        param.set_articulation(&mut q, &Articulation::of(&skel));
        let wrist_now = param.keypoints(&q)?[0];
        for k in 0..3 {
            q[TRANSLATION + k] += target[0][k] - wrist_now[k];
        }
        let residual = |q: &Params| -> Option<Vec<f32>> {
            let kp = param.keypoints(q).ok()?;
            Some(
                kp.iter()
                    .zip(target)
                    .flat_map(|(a, b)| (*a - *b).to_array())
                    .collect(),
            )
        };
        let settings = LmSettings {
            iterations: 60,
            step: 1e-4,
            tries: 8,
            min_gain: 0.0,
            done_below: 1e-14,
        };
        let all: Vec<usize> = (0..DIM).collect();
        let r = |x: &[f32]| -> Option<Vec<f32>> { residual(&x.try_into().ok()?) };
        levenberg_marquardt(&r, &mut q, &all, settings);
        let r = residual(&q).unwrap_or_default();
        let rms = (r.iter().map(|v| v * v).sum::<f32>() / NUM_KEYPOINTS as f32).sqrt();
        Ok((param, q, rms))
    }
}

/// Parameters the first (pose) phase holds still: palm shape and bone lengths.
pub fn shape_parameter(i: usize) -> bool {
    (PALM_WIDTH..ANGLES).contains(&i)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::kinematics::NamedPose;

    fn rest() -> Skeleton {
        crate::Template::bundled().unwrap().rest
    }

    #[test]
    fn rest_params_give_the_rest_keypoints() {
        let rest = rest();
        let p = Parameterisation::new(&rest);
        let kp = p.keypoints(&p.rest_params()).unwrap();
        for (a, b) in kp.iter().zip(rest.hand_points()) {
            assert!(a.distance(*b) < 1e-5, "{a} vs {b}");
        }
    }

    #[test]
    fn keypoints_are_recovered_from_a_posed_scaled_turned_hand() {
        let rest = rest();
        let p = Parameterisation::new(&rest).with_base(Mat3::from_rotation_x(1.0));
        let mut q = p.rest_params();
        p.set_articulation(
            &mut q,
            &NamedPose::Ok.articulation(&Articulation::of(&rest)),
        );
        q[SCALE] = 0.05;
        q[PALM_WIDTH] = -0.04;
        q[THUMB] = 0.05;
        q[LENGTHS + 7] = 0.08;
        q[TRANSLATION] = 0.3;
        let target = p.keypoints(&q).unwrap();
        let (p2, q2, rms) = Parameterisation::from_keypoints(&rest, &target).unwrap();
        assert!(rms < 2e-4, "rms {rms}");
        let kp = p2.keypoints(&q2).unwrap();
        let worst = kp
            .iter()
            .zip(&target)
            .map(|(a, b)| a.distance(*b))
            .fold(0.0f32, f32::max);
        assert!(worst < 5e-4, "worst {worst}");
    }

    #[test]
    fn non_finite_parameters_are_an_error() {
        let rest = rest();
        let p = Parameterisation::new(&rest);
        let mut q = p.rest_params();
        q[40] = f32::NAN;
        assert!(p.keypoints(&q).is_err());
    }
}

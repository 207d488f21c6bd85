//! Dual-quaternion skinning, the ground truth's posing method. Unlike linear blend skinning it
//! keeps volume at bent joints (no collapse on the inner side), so the LBS baseline cannot
//! reproduce it even with the right weights.

use glam::{Affine3A, Mat3, Quat, Vec3};

use crate::skeleton::NUM_PARTS;
use crate::template::PartWeights;

/// A unit dual quaternion `real + ε dual` representing a rigid motion.
#[derive(Clone, Copy, Debug)]
pub struct DualQuat {
    real: Quat,
    dual: Quat,
}

impl DualQuat {
    /// From a rigid transform (its linear part must be a rotation).
    pub fn from_rigid(t: &Affine3A) -> DualQuat {
        let real = Quat::from_mat3(&Mat3::from(t.matrix3)).normalize();
        let tr = Vec3::from(t.translation);
        let dual = Quat::from_xyzw(tr.x, tr.y, tr.z, 0.0) * real * 0.5;
        DualQuat { real, dual }
    }
}

/// Blends the part motions by `weights` in dual-quaternion space and applies the result to
/// `p` (Kavan et al. 2007, with antipodality resolved against the heaviest part).
pub fn dqs(p: Vec3, weights: &PartWeights, motions: &[DualQuat; NUM_PARTS]) -> Vec3 {
    let pivot = (0..NUM_PARTS)
        .max_by(|&a, &b| weights[a].total_cmp(&weights[b]))
        .unwrap_or(0);
    let mut real = Quat::from_xyzw(0.0, 0.0, 0.0, 0.0);
    let mut dual = Quat::from_xyzw(0.0, 0.0, 0.0, 0.0);
    for (k, &w) in weights.iter().enumerate() {
        if w <= 0.0 {
            continue;
        }
        let q = motions[k];
        let s = if q.real.dot(motions[pivot].real) < 0.0 {
            -w
        } else {
            w
        };
        real += q.real * s;
        dual += q.dual * s;
    }
    let norm = real.length();
    if norm < 1e-8 {
        return p;
    }
    let (real, dual) = (real * (1.0 / norm), dual * (1.0 / norm));
    let rotated = real * p;
    let t = (dual * real.conjugate()) * 2.0;
    rotated + Vec3::new(t.x, t.y, t.z)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn single_part_is_the_rigid_motion() {
        let t = Affine3A::from_rotation_translation(
            Quat::from_axis_angle(Vec3::new(1.0, 2.0, 0.5).normalize(), 1.1),
            Vec3::new(0.1, -0.2, 0.3),
        );
        let motions = [DualQuat::from_rigid(&t); NUM_PARTS];
        let mut w = [0.0; NUM_PARTS];
        w[3] = 1.0;
        let p = Vec3::new(0.3, 0.1, -0.4);
        assert!(dqs(p, &w, &motions).distance(t.transform_point3(p)) < 1e-6);
    }
}

//! The linear-blend-skinning baseline: PHRIT's inference step 3 with identity DeformNets.
//!
//! Each part is mapped rigidly from the template's rest LCS onto the target LCS, after scaling
//! it about its LCS origin so that its bone takes the target length (skeleton.md,
//! "Proportions"); parts are blended by skin weight. This is the "MANO-like" baseline of every
//! table and the studio's fallback while no model is loaded.

use glam::{Affine3A, Mat3A, Vec3, Vec3A};

use crate::hand::Hand;
use crate::skeleton::topology::{BONES, part_bone};
use crate::skeleton::{Finger, NUM_PARTS, Skeleton};
use crate::template::{PartWeights, RenderMesh, Template};

/// Scale applied in part `p`'s rest LCS before it is moved onto the target: the bone axis (z)
/// takes the target bone length; the palm also scales across (x) by the MCP span and in
/// thickness (y) by the mean of the two.
pub fn part_scale(p: usize, rest: &Skeleton, target: &Skeleton) -> Vec3 {
    let ratio = |r: f32, t: f32| if r > 0.0 { t / r } else { 1.0 };
    let length = |s: &Skeleton, b: usize| {
        let (i, j) = BONES[b];
        s.hand_points()[j].distance(s.hand_points()[i])
    };
    let b = part_bone(p);
    let sz = ratio(length(rest, b), length(target, b));
    if p != 0 {
        return Vec3::new(1.0, 1.0, sz);
    }
    // Palm width: index MCP to pinky MCP along the palm's lateral axis.
    let width = |s: &Skeleton| {
        let hp = s.hand_points();
        let span = hp[Finger::Index.keypoint(0)] - hp[Finger::Pinky.keypoint(0)];
        span.dot(s.palm_rotation().x_axis).abs()
    };
    let sx = ratio(width(rest), width(target));
    Vec3::new(sx, 0.5 * (sx + sz), sz)
}

/// `posed_from_rest` for every part, in hand space:
/// `hand_from_lcs(target) · scale · lcs_from_hand(rest)`.
pub fn part_transforms(rest: &Skeleton, target: &Skeleton) -> [Affine3A; NUM_PARTS] {
    std::array::from_fn(|p| {
        let r = rest.lcs(p).hand_from_lcs();
        let t = target.lcs(p).hand_from_lcs();
        t * Affine3A::from_scale(part_scale(p, rest, target)) * r.inverse()
    })
}

/// Blends `transforms` by `weights` and applies the result to `positions`:
/// `v' = (Σ_p w_p T_p) v`. Weights need not be sparse; zero weights are skipped.
pub fn blend(
    positions: &[Vec3],
    weights: &[PartWeights],
    transforms: &[Affine3A; NUM_PARTS],
) -> Vec<Vec3> {
    positions
        .iter()
        .zip(weights)
        .map(|(&v, w)| {
            let mut m = Mat3A::ZERO;
            let mut t = Vec3A::ZERO;
            for (p, &wp) in w.iter().enumerate() {
                if wp > 0.0 {
                    m += transforms[p].matrix3 * wp;
                    t += transforms[p].translation * wp;
                }
            }
            Vec3::from(m * Vec3A::from(v) + t)
        })
        .collect()
}

/// Poses the template's geometry vertices onto `target` by LBS (hand space).
pub fn pose_geometry(template: &Template, target: &Skeleton) -> Vec<Vec3> {
    let transforms = part_transforms(&template.rest, target);
    blend(&template.geometry.positions, &template.weights, &transforms)
}

/// Poses the template onto `target` by LBS and returns the world-space render mesh.
pub fn pose(template: &Template, target: &Skeleton) -> RenderMesh {
    crate::mesh::render_view(template, &pose_geometry(template, target), target.hand())
}

/// The rest template as a world-space render mesh of `hand`.
pub fn rest_mesh(template: &Template, hand: Hand) -> RenderMesh {
    crate::mesh::render_view(template, &template.geometry.positions, hand)
}

//! Inference with the training framework (§3.3), the reference the fast engine must match:
//! (1) a canonical mesh with skinning weights, extracted once from RefNet by marching cubes
//! (or the template itself: "template-resolution mode"); (2) LCS, θ and β from the keypoints
//! and γ; (3) DeformNets on every (vertex, part) pair with weight above ε, the LCS transform,
//! and the blend by weight. Normals come from the blended mesh.

use burn::tensor::{Device, Tensor};
use glam::Vec3;

use super::Phrit;
use crate::geometry::TriMesh;
use crate::geometry::bvh::Bvh;
use crate::geometry::marching_cubes::{marching_cubes, sample_narrow_band};
use crate::lbs::part_scale;
use crate::skeleton::{NUM_PARTS, Skeleton};
use crate::template::{PartWeights, Template};

/// Part weights below this are skipped (the rest are renormalised).
pub const WEIGHT_EPSILON: f32 = 1e-3;

/// A canonical mesh with per-vertex part weights.
#[derive(Clone, Debug)]
pub struct Canonical {
    /// The mesh in the template's rest pose (hand space).
    pub mesh: TriMesh,
    /// Per-vertex part weights.
    pub weights: Vec<PartWeights>,
}

impl Canonical {
    /// The template itself (the paper's "Ours-low").
    pub fn template(template: &Template) -> Canonical {
        Canonical {
            mesh: template.geometry.clone(),
            weights: template.weights.clone(),
        }
    }

    /// Extracts RefNet's zero level set at `resolution` cells over the template's bounding cube
    /// (grown by 2 cm), with the template's weights upsampled onto it (closest point,
    /// barycentric).
    pub fn extract(
        model: &Phrit,
        template: &Template,
        resolution: usize,
        device: &Device,
    ) -> Canonical {
        let mut sdf = |pts: &[Vec3]| -> Vec<f32> {
            let mut out = Vec::with_capacity(pts.len());
            for chunk in pts.chunks(65_536) {
                let flat: Vec<f32> = chunk.iter().flat_map(|p| p.to_array()).collect();
                let x = Tensor::<1>::from_floats(flat.as_slice(), device).reshape([chunk.len(), 3]);
                let v = model
                    .refnet
                    .forward(x)
                    .into_data()
                    .try_to_vec::<f32>()
                    .unwrap_or_default();
                out.extend(v);
            }
            out.resize(pts.len(), f32::NAN);
            out
        };
        Canonical::from_sdf(template, resolution, &mut sdf)
    }

    /// Extracts the zero level set of any canonical SDF (batched: points in, distances out)
    /// over the template's bounding cube grown by 2 cm, with upsampled weights.
    pub fn from_sdf(
        template: &Template,
        resolution: usize,
        sdf: &mut dyn FnMut(&[Vec3]) -> Vec<f32>,
    ) -> Canonical {
        let pos = &template.geometry.positions;
        let lo = pos.iter().fold(Vec3::INFINITY, |a, &p| a.min(p)) - 0.02;
        let hi = pos.iter().fold(Vec3::NEG_INFINITY, |a, &p| a.max(p)) + 0.02;
        let size = (hi - lo).max_element();
        let grid = sample_narrow_band(sdf, lo, size, resolution);
        let mesh = marching_cubes(&grid, 0.0);
        let weights = upsample_weights(template, &mesh.positions);
        Canonical { mesh, weights }
    }
}

/// Part `p`'s (vertex, part) pairs of `canonical`, the vertices whose weight for `p` is above
/// [`WEIGHT_EPSILON`]: vertex index, weight and the vertex in `p`'s rest LCS (m).
pub fn part_pairs<'a>(
    canonical: &'a Canonical,
    rest: &Skeleton,
    p: usize,
) -> impl Iterator<Item = (u32, f32, Vec3)> + 'a {
    let r = rest.lcs(p);
    canonical
        .mesh
        .positions
        .iter()
        .zip(&canonical.weights)
        .enumerate()
        .filter(move |(_, (_, w))| w[p] > WEIGHT_EPSILON)
        .map(move |(i, (v, w))| (i as u32, w[p], r.rotation.transpose() * (*v - r.origin)))
}

/// Template part weights at arbitrary points: barycentric interpolation on the closest
/// template triangle.
pub fn upsample_weights(template: &Template, points: &[Vec3]) -> Vec<PartWeights> {
    let bvh = Bvh::new(template.geometry.clone());
    points
        .iter()
        .map(|&p| {
            let Some(c) = bvh.closest_point(p) else {
                return template.weights[0];
            };
            let tri = template.geometry.triangles[c.triangle as usize];
            let [a, b, cc] = tri.map(|i| template.geometry.positions[i as usize]);
            let bary = barycentric(c.point, a, b, cc);
            let mut w = [0.0f32; NUM_PARTS];
            for (k, &vi) in tri.iter().enumerate() {
                for (o, v) in w.iter_mut().zip(&template.weights[vi as usize]) {
                    *o += bary[k] * v;
                }
            }
            w
        })
        .collect()
}

/// Barycentric coordinates of `p` (on the triangle's plane) in triangle `abc`, clamped to
/// be non-negative and renormalised (degenerate triangles give the first corner).
pub fn barycentric(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> [f32; 3] {
    let (v0, v1, v2) = (b - a, c - a, p - a);
    let (d00, d01, d11) = (v0.dot(v0), v0.dot(v1), v1.dot(v1));
    let (d20, d21) = (v2.dot(v0), v2.dot(v1));
    let den = d00 * d11 - d01 * d01;
    if den.abs() < 1e-20 {
        return [1.0, 0.0, 0.0];
    }
    let v = ((d11 * d20 - d01 * d21) / den).max(0.0);
    let w = ((d00 * d21 - d01 * d20) / den).max(0.0);
    let u = (1.0 - v - w).max(0.0);
    let s = u + v + w;
    [u / s, v / s, w / s]
}

/// Poses a canonical mesh onto `target` with shape code `gamma` (hand space).
pub fn pose(
    model: &Phrit,
    template: &Template,
    canonical: &Canonical,
    target: &Skeleton,
    gamma: &[f32],
    device: &Device,
) -> Vec<Vec3> {
    let rest = &template.rest;
    let theta: Vec<Tensor<2>> = (0..NUM_PARTS)
        .map(|p| {
            let t = target.theta(p);
            Tensor::<1>::from_floats(t.as_slice(), device).reshape([1, t.len()])
        })
        .collect();
    let g = Tensor::<1>::from_floats(gamma, device).reshape([1, gamma.len()]);
    let lengths = Tensor::<1>::from_floats(target.bone_lengths(), device).reshape([1, 20]);
    let conds = model.conditions(&theta, g, lengths);
    let n = canonical.mesh.positions.len();
    let mut sum = vec![Vec3::ZERO; n];
    let mut total = vec![0.0f32; n];
    for (p, cond) in conds.iter().enumerate() {
        let idx: Vec<usize> = (0..n)
            .filter(|&i| canonical.weights[i][p] > WEIGHT_EPSILON)
            .collect();
        if idx.is_empty() {
            continue;
        }
        let (r, t) = (rest.lcs(p), target.lcs(p));
        let s = part_scale(p, rest, target);
        let flat: Vec<f32> = idx
            .iter()
            .flat_map(|&i| {
                (s * (r.rotation.transpose() * (canonical.mesh.positions[i] - r.origin))).to_array()
            })
            .collect();
        let x = Tensor::<1>::from_floats(flat.as_slice(), device).reshape([idx.len(), 3]);
        let y = model.deform[p].forward(x, cond.clone().repeat_dim(0, idx.len()));
        let y = y.into_data().try_to_vec::<f32>().unwrap_or_default();
        for (k, &i) in idx.iter().enumerate() {
            let w = canonical.weights[i][p];
            let local = Vec3::new(y[3 * k], y[3 * k + 1], y[3 * k + 2]);
            sum[i] += (t.rotation * local + t.origin) * w;
            total[i] += w;
        }
    }
    sum.iter()
        .zip(&total)
        .map(|(&v, &w)| if w > 0.0 { v / w } else { v })
        .collect()
}

//! Surface metrics, in metres (callers report millimetres): vertex-to-surface (V2S) and
//! vertex-to-vertex (V2V) distances, and the Occupancy Networks metrics: volumetric IoU,
//! Chamfer-L1 and normal consistency.

use glam::Vec3;
use rayon::prelude::*;

use crate::geometry::bvh::Bvh;

/// Mean distance from `points` to the surface in `bvh` (V2S from the points' side). NaN for no
/// points.
pub fn v2s(points: &[Vec3], bvh: &Bvh) -> f32 {
    if points.is_empty() {
        return f32::NAN;
    }
    let sum: f64 = points.par_iter().map(|&p| bvh.distance(p) as f64).sum();
    (sum / points.len() as f64) as f32
}

/// Mean distance between corresponding vertices (V2V). NaN for no vertices or a length mismatch.
pub fn v2v(a: &[Vec3], b: &[Vec3]) -> f32 {
    if a.is_empty() || a.len() != b.len() {
        return f32::NAN;
    }
    let sum: f64 = a.iter().zip(b).map(|(p, q)| p.distance(*q) as f64).sum();
    (sum / a.len() as f64) as f32
}

/// Chamfer-L1 between two surfaces given as sampled points and meshes:
/// ½ (mean dist(a → B) + mean dist(b → A)). Distances are to the other *surface* (not to its
/// samples), which removes the sampling floor of the point-to-point form.
pub fn chamfer_l1(a_points: &[Vec3], a: &Bvh, b_points: &[Vec3], b: &Bvh) -> f32 {
    0.5 * (v2s(a_points, b) + v2s(b_points, a))
}

/// Normal consistency (Occupancy Networks): the mean |n · n'| between each sample's normal and
/// the normal of the closest triangle of the other mesh, averaged over both directions.
pub fn normal_consistency(
    a_points: &[Vec3],
    a_normals: &[Vec3],
    a: &Bvh,
    b_points: &[Vec3],
    b_normals: &[Vec3],
    b: &Bvh,
) -> f32 {
    let one_way = |pts: &[Vec3], nrm: &[Vec3], other: &Bvh| -> f32 {
        if pts.is_empty() {
            return f32::NAN;
        }
        let sum: f64 = pts
            .par_iter()
            .zip(nrm)
            .map(|(&p, &n)| {
                let Some(c) = other.closest_point(p) else {
                    return 0.0;
                };
                let [x, y, z] = other.mesh().corners(c.triangle as usize);
                let face = (y - x).cross(z - x).normalize_or_zero();
                face.dot(n).abs() as f64
            })
            .sum();
        (sum / pts.len() as f64) as f32
    };
    0.5 * (one_way(a_points, a_normals, b) + one_way(b_points, b_normals, a))
}

/// Volumetric IoU of two closed meshes from `samples` (uniform points in the union of their
/// bounding boxes, grown by 5 %; inside-ness by ray parity).
pub fn iou(a: &Bvh, b: &Bvh, samples: &[Vec3]) -> f32 {
    let (inter, union) = samples
        .par_iter()
        .map(|&p| {
            let (ia, ib) = (a.contains(p), b.contains(p));
            ((ia && ib) as u64, (ia || ib) as u64)
        })
        .reduce(|| (0, 0), |x, y| (x.0 + y.0, x.1 + y.1));
    if union == 0 {
        f32::NAN
    } else {
        inter as f32 / union as f32
    }
}

/// `n` uniform samples in the union of two meshes' bounding boxes, grown by 5 %, from a
/// deterministic sequence (a 3-D Halton sequence).
pub fn box_samples(a: &Bvh, b: &Bvh, n: usize) -> Vec<Vec3> {
    let bounds = |m: &Bvh| {
        m.mesh()
            .positions
            .iter()
            .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), &p| {
                (lo.min(p), hi.max(p))
            })
    };
    let ((la, ha), (lb, hb)) = (bounds(a), bounds(b));
    let (lo, hi) = (la.min(lb), ha.max(hb));
    let grow = (hi - lo) * 0.05;
    let (lo, size) = (lo - grow, hi - lo + 2.0 * grow);
    let halton = |mut i: usize, base: usize| {
        let (mut f, mut r) = (1.0f32, 0.0f32);
        while i > 0 {
            f /= base as f32;
            r += f * (i % base) as f32;
            i /= base;
        }
        r
    };
    (1..=n)
        .map(|i| lo + size * Vec3::new(halton(i, 2), halton(i, 3), halton(i, 5)))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::TriMesh;

    fn sphere(r: f32) -> TriMesh {
        let mut f = |p: &[Vec3]| p.iter().map(|q| q.length() - r).collect::<Vec<f32>>();
        let g =
            crate::geometry::marching_cubes::sample_narrow_band(&mut f, Vec3::splat(-1.5), 3.0, 60);
        crate::geometry::marching_cubes::marching_cubes(&g, 0.0)
    }

    #[test]
    fn two_concentric_spheres() {
        let (a, b) = (sphere(1.0), sphere(1.1));
        let (ba, bb) = (Bvh::new(a.clone()), Bvh::new(b.clone()));
        let samples = box_samples(&ba, &bb, 40_000);
        let i = iou(&ba, &bb, &samples);
        assert!((i - 1.0 / 1.331).abs() < 0.02, "IoU {i}");
        assert!((iou(&ba, &ba, &samples) - 1.0).abs() < 1e-6);
        let cd = chamfer_l1(&a.positions, &ba, &b.positions, &bb);
        assert!((cd - 0.1).abs() < 0.01, "Chamfer {cd}");
        let (na, nb) = (a.vertex_normals(), b.vertex_normals());
        let nc = normal_consistency(&a.positions, &na, &ba, &b.positions, &nb, &bb);
        assert!(nc > 0.99, "NC {nc}");
        assert!(v2v(&a.positions, &a.positions) == 0.0);
        assert!(v2v(&a.positions, &b.positions[..1]).is_nan());
    }
}

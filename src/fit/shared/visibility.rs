//! What a single camera sees of a mesh: the vertices that face it and that no other part of
//! the mesh hides. A fit to one-sided evidence (a depth image, a partial scan) asks only these
//! to lie on the evidence, and scores only these.

use glam::Vec3;
use rayon::prelude::*;

use crate::geometry::bvh::Bvh;

/// Rays start this far along themselves, off their own vertex (m).
const RAY_OFFSET_M: f32 = 2e-4;

/// For each vertex of the mesh in `bvh`, whether it is seen from `eye`: its (area-weighted)
/// normal faces the eye and the segment from it to the eye crosses no triangle. A vertex with
/// a zero normal is not seen.
pub fn visible_from(positions: &[Vec3], normals: &[Vec3], bvh: &Bvh, eye: Vec3) -> Vec<bool> {
    positions
        .par_iter()
        .zip(normals)
        .map(|(&p, &n)| {
            let to_eye = eye - p;
            let dist = to_eye.length();
            if n == Vec3::ZERO || dist < 1e-6 || n.dot(to_eye) <= 0.0 {
                return false;
            }
            let dir = to_eye / dist;
            match bvh.ray_cast(p + dir * RAY_OFFSET_M, dir) {
                Some((t, _)) => t > dist - 2.0 * RAY_OFFSET_M,
                None => true,
            }
        })
        .collect()
}

//! Surface metrics, in metres (callers report millimetres): vertex-to-surface (V2S) and
//! vertex-to-vertex (V2V) distances.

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

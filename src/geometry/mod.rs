//! Triangle-mesh primitives shared by the template, the posers and the metrics: closest point
//! on a triangle, ray casting, area-weighted vertex normals, welding by position and a
//! watertightness check. Triangles are counter-clockwise seen from outside, so face normals
//! `(b - a) × (c - a)` point outwards.

pub mod bvh;
pub mod grid;
pub mod marching_cubes;
pub mod subdivide;

use std::collections::HashMap;

use glam::{Vec3, Vec3A};

/// Closest point to `p` on triangle `abc` (Ericson, *Real-Time Collision Detection* §5.1.5).
/// Degenerate triangles are handled: the regions collapse onto edges and vertices.
pub fn closest_point_on_triangle(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> Vec3 {
    closest_point_on_triangle_a(p.into(), a.into(), b.into(), c.into()).into()
}

/// [`closest_point_on_triangle`] on SIMD-aligned vectors (the BVH's inner loop).
pub(crate) fn closest_point_on_triangle_a(p: Vec3A, a: Vec3A, b: Vec3A, c: Vec3A) -> Vec3A {
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(ap);
    let d2 = ac.dot(ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return a;
    }
    let bp = p - b;
    let d3 = ab.dot(bp);
    let d4 = ac.dot(bp);
    if d3 >= 0.0 && d4 <= d3 {
        return b;
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return a + ab * v;
    }
    let cp = p - c;
    let d5 = ab.dot(cp);
    let d6 = ac.dot(cp);
    if d6 >= 0.0 && d5 <= d6 {
        return c;
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return a + ac * w;
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return b + (c - b) * w;
    }
    let denom = va + vb + vc;
    if denom.abs() < f32::MIN_POSITIVE {
        // Zero-area triangle whose regions did not catch p (rounding): fall back to a vertex.
        return a;
    }
    let v = vb / denom;
    let w = vc / denom;
    a + ab * v + ac * w
}

/// Distance along the ray `origin + t dir` (t > 0) to triangle `abc` (Möller–Trumbore), or
/// `None` when it misses or is parallel.
pub fn ray_triangle(origin: Vec3, dir: Vec3, a: Vec3, b: Vec3, c: Vec3) -> Option<f32> {
    let e1 = b - a;
    let e2 = c - a;
    let h = dir.cross(e2);
    let det = e1.dot(h);
    if det.abs() < 1e-12 {
        return None;
    }
    let inv = 1.0 / det;
    let s = origin - a;
    let u = inv * s.dot(h);
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let q = s.cross(e1);
    let v = inv * dir.dot(q);
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    let t = inv * e2.dot(q);
    (t > 0.0).then_some(t)
}

/// An indexed triangle mesh (positions only).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TriMesh {
    /// Vertex positions.
    pub positions: Vec<Vec3>,
    /// Triangles as vertex indices, counter-clockwise from outside.
    pub triangles: Vec<[u32; 3]>,
}

impl TriMesh {
    /// The corners of triangle `t`.
    pub fn corners(&self, t: usize) -> [Vec3; 3] {
        self.triangles[t].map(|i| self.positions[i as usize])
    }

    /// Unsigned distance from `p` to the surface (brute force over all triangles), or infinity
    /// for a mesh without triangles.
    pub fn distance_to(&self, p: Vec3) -> f32 {
        (0..self.triangles.len())
            .map(|t| {
                let [a, b, c] = self.corners(t);
                closest_point_on_triangle(p, a, b, c).distance(p)
            })
            .fold(f32::INFINITY, f32::min)
    }

    /// Nearest hit of a ray with the mesh, as a distance along `dir` (unit).
    pub fn ray_cast(&self, origin: Vec3, dir: Vec3) -> Option<f32> {
        (0..self.triangles.len())
            .filter_map(|t| {
                let [a, b, c] = self.corners(t);
                ray_triangle(origin, dir, a, b, c)
            })
            .min_by(f32::total_cmp)
    }

    /// Area-weighted vertex normals (unit; zero for isolated vertices).
    pub fn vertex_normals(&self) -> Vec<Vec3> {
        vertex_normals(&self.positions, &self.triangles)
    }

    /// True when every edge is shared by exactly two triangles with opposite orientations.
    pub fn is_watertight(&self) -> bool {
        let mut edges: HashMap<(u32, u32), i32> = HashMap::new();
        for t in &self.triangles {
            for k in 0..3 {
                let (i, j) = (t[k], t[(k + 1) % 3]);
                *edges.entry((i, j)).or_default() += 1;
            }
        }
        edges
            .iter()
            .all(|(&(i, j), &n)| n == 1 && edges.get(&(j, i)) == Some(&1))
    }

    /// Total surface area.
    pub fn area(&self) -> f32 {
        (0..self.triangles.len())
            .map(|t| {
                let [a, b, c] = self.corners(t);
                0.5 * (b - a).cross(c - a).length()
            })
            .sum()
    }
}

/// Area-weighted vertex normals of `positions` under `triangles` (unit; zero for vertices that
/// no non-degenerate triangle touches).
pub fn vertex_normals(positions: &[Vec3], triangles: &[[u32; 3]]) -> Vec<Vec3> {
    let mut n = vec![Vec3::ZERO; positions.len()];
    for t in triangles {
        let [a, b, c] = t.map(|i| positions[i as usize]);
        // The cross product's length is twice the area: area weighting for free.
        let face = (b - a).cross(c - a);
        for &i in t {
            n[i as usize] += face;
        }
    }
    n.iter().map(|v| v.normalize_or_zero()).collect()
}

/// Welds vertices whose positions agree to within `tolerance` (by quantising to a grid of that
/// size). Returns the welded positions and, for each input vertex, its welded index. The first
/// vertex of each group supplies the position.
pub fn weld(positions: &[Vec3], tolerance: f32) -> (Vec<Vec3>, Vec<u32>) {
    let key = |p: Vec3| (p / tolerance).round().as_ivec3().to_array();
    let mut map: HashMap<[i32; 3], u32> = HashMap::new();
    let mut welded = Vec::new();
    let index = positions
        .iter()
        .map(|&p| {
            *map.entry(key(p)).or_insert_with(|| {
                welded.push(p);
                (welded.len() - 1) as u32
            })
        })
        .collect();
    (welded, index)
}

/// Eigen-decomposition of a symmetric matrix by cyclic Jacobi rotations: (values, vectors as
/// columns).
pub fn symmetric_eigen(mut a: Vec<Vec<f64>>) -> (Vec<f64>, Vec<Vec<f64>>) {
    let n = a.len();
    let mut v = vec![vec![0.0; n]; n];
    for (i, row) in v.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    for _sweep in 0..60 {
        let off: f64 = (0..n)
            .flat_map(|i| (0..n).filter(move |&j| j != i).map(move |j| (i, j)))
            .map(|(i, j)| a[i][j] * a[i][j])
            .sum();
        if off < 1e-22 {
            break;
        }
        for p in 0..n {
            for q in p + 1..n {
                if a[p][q].abs() < 1e-300 {
                    continue;
                }
                let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
                let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                let t = if theta == 0.0 { 1.0 } else { t };
                let c = 1.0 / (t * t + 1.0).sqrt();
                let s = t * c;
                for row in a.iter_mut() {
                    let (akp, akq) = (row[p], row[q]);
                    row[p] = c * akp - s * akq;
                    row[q] = s * akp + c * akq;
                }
                let (rp, rq) = (a[p].clone(), a[q].clone());
                for (k, (apk, aqk)) in rp.into_iter().zip(rq).enumerate() {
                    a[p][k] = c * apk - s * aqk;
                    a[q][k] = s * apk + c * aqk;
                }
                for row in v.iter_mut() {
                    let (vkp, vkq) = (row[p], row[q]);
                    row[p] = c * vkp - s * vkq;
                    row[q] = s * vkp + c * vkq;
                }
            }
        }
    }
    ((0..n).map(|i| a[i][i]).collect(), v)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn closest_point_regions() {
        let (a, b, c) = (Vec3::ZERO, Vec3::X, Vec3::Y);
        assert_relative_eq!(
            closest_point_on_triangle(Vec3::new(0.2, 0.2, 1.0), a, b, c),
            Vec3::new(0.2, 0.2, 0.0)
        );
        assert_relative_eq!(
            closest_point_on_triangle(Vec3::new(-1.0, -1.0, 0.0), a, b, c),
            a
        );
        assert_relative_eq!(
            closest_point_on_triangle(Vec3::new(1.0, 1.0, 0.0), a, b, c),
            Vec3::new(0.5, 0.5, 0.0)
        );
        // Degenerate (collinear) triangle: still a point on the segment.
        let q = closest_point_on_triangle(Vec3::new(0.5, 1.0, 0.0), a, b, 2.0 * b);
        assert_relative_eq!(q, Vec3::new(0.5, 0.0, 0.0), epsilon = 1e-6);
    }

    #[test]
    fn ray_hits_and_misses() {
        let (a, b, c) = (Vec3::ZERO, Vec3::X, Vec3::Y);
        let t = ray_triangle(Vec3::new(0.2, 0.2, 1.0), -Vec3::Z, a, b, c);
        assert_relative_eq!(t.unwrap_or(f32::NAN), 1.0);
        assert!(ray_triangle(Vec3::new(2.0, 2.0, 1.0), -Vec3::Z, a, b, c).is_none());
        assert!(ray_triangle(Vec3::new(0.2, 0.2, 1.0), Vec3::Z, a, b, c).is_none());
    }

    #[test]
    fn weld_merges_duplicates() {
        let p = [Vec3::ZERO, Vec3::X, Vec3::new(1e-9, 0.0, 0.0)];
        let (w, idx) = weld(&p, 1e-6);
        assert_eq!(w.len(), 2);
        assert_eq!(idx, vec![0, 1, 0]);
    }
}

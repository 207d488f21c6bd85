//! An axis-aligned bounding-box tree over a triangle mesh, for closest-point queries (V2S
//! metrics, correspondences) and ray casts on meshes with 10⁵ triangles or more.
//!
//! Written here rather than taken from parry3d: it is short, works on our `glam` types
//! directly, and avoids a second linear-algebra stack.

use glam::{Vec3, Vec3A};

use super::{TriMesh, closest_point_on_triangle_a, ray_triangle};

/// Largest number of triangles in a leaf.
const LEAF_SIZE: usize = 2;
/// Bins per axis of the surface-area split.
const BINS: usize = 12;
/// Depth below which nodes split at the median instead (bounding the tree's depth).
const SAH_DEPTH: usize = 24;

#[derive(Clone, Copy, Debug)]
struct Node {
    min: Vec3A,
    max: Vec3A,
    /// For a leaf, the first index into `order`; otherwise the left child, whose sibling is
    /// `first + 1`.
    first: u32,
    /// Triangle count for a leaf, 0 for an inner node.
    count: u32,
}

/// The closest surface point to a query.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClosestPoint {
    /// The point on the surface.
    pub point: Vec3,
    /// The triangle it lies on.
    pub triangle: u32,
    /// Its distance to the query.
    pub distance: f32,
}

/// A bounding-volume hierarchy over a mesh it owns.
#[derive(Clone, Debug)]
pub struct Bvh {
    mesh: TriMesh,
    nodes: Vec<Node>,
    order: Vec<u32>,
    /// The corners of triangle `order[k]` at `k`: leaves read their triangles contiguously.
    corners: Vec<[Vec3A; 3]>,
}

fn distance_sq_to_box(p: Vec3A, min: Vec3A, max: Vec3A) -> f32 {
    let d = (min - p).max(Vec3A::ZERO).max(p - max);
    d.length_squared()
}

/// Deepest stack a closest-point search needs: surface-area splits stop at [`SAH_DEPTH`] and
/// median splits below it add at most 32 levels over `u32` triangles (56 in all), and each
/// level leaves one sibling on the stack.
const STACK: usize = 64;

impl Bvh {
    /// Builds the tree (binned surface-area splits; the median where they cannot split).
    pub fn new(mesh: TriMesh) -> Bvh {
        let n = mesh.triangles.len();
        let boxes: Vec<(Vec3A, Vec3A)> = (0..n)
            .map(|t| {
                let [a, b, c] = mesh.corners(t).map(Vec3A::from);
                (a.min(b).min(c), a.max(b).max(c))
            })
            .collect();
        let centroids: Vec<Vec3A> = (0..n)
            .map(|t| {
                let [a, b, c] = mesh.corners(t).map(Vec3A::from);
                (a + b + c) / 3.0
            })
            .collect();
        let mut bvh = Bvh {
            nodes: Vec::with_capacity(2 * n / LEAF_SIZE + 1),
            order: (0..n as u32).collect(),
            corners: Vec::new(),
            mesh,
        };
        if n > 0 {
            bvh.nodes.push(Node {
                min: Vec3A::ZERO,
                max: Vec3A::ZERO,
                first: 0,
                count: 0,
            });
            bvh.build(0, 0, n, 0, &centroids, &boxes);
        }
        bvh.gather_corners();
        bvh.fit_boxes();
        bvh
    }

    /// Copies the mesh's triangle corners into leaf order.
    fn gather_corners(&mut self) {
        let mesh = &self.mesh;
        self.corners.clear();
        self.corners.extend(
            self.order
                .iter()
                .map(|&t| mesh.corners(t as usize).map(Vec3A::from)),
        );
    }

    /// Sets every node's box from the corners, bottom-up.
    fn fit_boxes(&mut self) {
        // Children come after their parent, so a reverse sweep sees them first.
        for i in (0..self.nodes.len()).rev() {
            let node = self.nodes[i];
            let (min, max) = if node.count > 0 {
                let first = node.first as usize;
                self.corners[first..first + node.count as usize]
                    .iter()
                    .flatten()
                    .fold((Vec3A::INFINITY, Vec3A::NEG_INFINITY), |(lo, hi), &p| {
                        (lo.min(p), hi.max(p))
                    })
            } else {
                let (l, r) = (
                    self.nodes[node.first as usize],
                    self.nodes[node.first as usize + 1],
                );
                (l.min.min(r.min), l.max.max(r.max))
            };
            self.nodes[i].min = min;
            self.nodes[i].max = max;
        }
    }

    /// Builds the subtree `node` over `order[start..end]` at `depth` (its boxes are set
    /// afterwards, [`Bvh::fit_boxes`]): a binned surface-area split ([`BINS`] bins on each
    /// axis), or the median of the centroids on their longest axis when they coincide, or
    /// once the tree is [`SAH_DEPTH`] deep (the median halves, so the depth stays within
    /// [`STACK`]).
    fn build(
        &mut self,
        node: usize,
        start: usize,
        end: usize,
        depth: usize,
        centroids: &[Vec3A],
        boxes: &[(Vec3A, Vec3A)],
    ) {
        if end - start <= LEAF_SIZE {
            self.nodes[node].first = start as u32;
            self.nodes[node].count = (end - start) as u32;
            return;
        }
        let (mut lo, mut hi) = (Vec3A::INFINITY, Vec3A::NEG_INFINITY);
        for &t in &self.order[start..end] {
            let c = centroids[t as usize];
            (lo, hi) = (lo.min(c), hi.max(c));
        }
        let split = if depth < SAH_DEPTH {
            self.sah_split(start, end, (lo, hi), centroids, boxes)
        } else {
            None
        };
        let mid = split.unwrap_or_else(|| {
            let extent = hi - lo;
            let axis = if extent.x >= extent.y && extent.x >= extent.z {
                0
            } else if extent.y >= extent.z {
                1
            } else {
                2
            };
            let mid = (start + end) / 2;
            self.order[start..end].select_nth_unstable_by(mid - start, |&a, &b| {
                centroids[a as usize][axis].total_cmp(&centroids[b as usize][axis])
            });
            mid
        });
        let left = self.nodes.len();
        for _ in 0..2 {
            self.nodes.push(Node {
                min: Vec3A::ZERO,
                max: Vec3A::ZERO,
                first: 0,
                count: 0,
            });
        }
        self.nodes[node].first = left as u32;
        self.build(left, start, mid, depth + 1, centroids, boxes);
        self.build(left + 1, mid, end, depth + 1, centroids, boxes);
    }

    /// Partitions `order[start..end]` (whose centroids span `lo..hi`) at the binned split of
    /// least surface-area cost and returns where the right part starts, or `None` when no
    /// split has both parts non-empty.
    fn sah_split(
        &mut self,
        start: usize,
        end: usize,
        (lo, hi): (Vec3A, Vec3A),
        centroids: &[Vec3A],
        boxes: &[(Vec3A, Vec3A)],
    ) -> Option<usize> {
        let area = |min: Vec3A, max: Vec3A| {
            let e = (max - min).max(Vec3A::ZERO);
            e.x * e.y + e.y * e.z + e.z * e.x
        };
        let bin = |t: u32, axis: usize, width: f32| {
            let f = (centroids[t as usize][axis] - lo[axis]) / width * BINS as f32;
            (f as usize).min(BINS - 1)
        };
        // (cost, axis, first bin of the right part)
        let mut best: Option<(f32, usize, usize)> = None;
        for axis in 0..3 {
            let width = hi[axis] - lo[axis];
            // Also skips a NaN width.
            if width.is_nan() || width <= 0.0 {
                continue;
            }
            let mut bins = [(Vec3A::INFINITY, Vec3A::NEG_INFINITY, 0usize); BINS];
            for &t in &self.order[start..end] {
                let b = &mut bins[bin(t, axis, width)];
                let (min, max) = boxes[t as usize];
                (b.0, b.1, b.2) = (b.0.min(min), b.1.max(max), b.2 + 1);
            }
            // Cost of splitting after bin k: the right parts' areas and counts from the end.
            let mut right = [(0.0f32, 0usize); BINS];
            let (mut rmin, mut rmax, mut rn) = (Vec3A::INFINITY, Vec3A::NEG_INFINITY, 0);
            for k in (1..BINS).rev() {
                (rmin, rmax, rn) = (rmin.min(bins[k].0), rmax.max(bins[k].1), rn + bins[k].2);
                right[k] = (area(rmin, rmax), rn);
            }
            let (mut lmin, mut lmax, mut ln) = (Vec3A::INFINITY, Vec3A::NEG_INFINITY, 0);
            for k in 0..BINS - 1 {
                (lmin, lmax, ln) = (lmin.min(bins[k].0), lmax.max(bins[k].1), ln + bins[k].2);
                let (ra, rn) = right[k + 1];
                if ln == 0 || rn == 0 {
                    continue;
                }
                let cost = area(lmin, lmax) * ln as f32 + ra * rn as f32;
                if best.is_none_or(|b| cost < b.0) {
                    best = Some((cost, axis, k + 1));
                }
            }
        }
        let (_, axis, k_cut) = best?;
        // The same bin arithmetic as above decides each side, so the counts match.
        let width = hi[axis] - lo[axis];
        let slice = &mut self.order[start..end];
        let mut mid = 0;
        for i in 0..slice.len() {
            if bin(slice[i], axis, width) < k_cut {
                slice.swap(i, mid);
                mid += 1;
            }
        }
        (mid > 0 && mid < slice.len()).then_some(start + mid)
    }

    /// Moves the mesh's vertices to `positions` (the same triangles) and refits every box
    /// bottom-up, keeping the tree's structure: queries stay exact, only slower the further
    /// the mesh has moved from the shape the tree was built on. Returns `false`, changing
    /// nothing, when `positions` has another length.
    pub fn refit(&mut self, positions: &[Vec3]) -> bool {
        if positions.len() != self.mesh.positions.len() {
            return false;
        }
        self.mesh.positions.copy_from_slice(positions);
        self.gather_corners();
        self.fit_boxes();
        true
    }

    /// A tree over bare points (each a degenerate triangle): closest-point queries then find
    /// the nearest point, whose index is the hit's triangle.
    pub fn over_points(points: &[Vec3]) -> Bvh {
        // Degenerate triangles make the tree a nearest-point structure.
        Bvh::new(TriMesh {
            positions: points.to_vec(),
            triangles: (0..points.len() as u32).map(|i| [i, i, i]).collect(),
        })
    }

    /// The mesh the tree was built on.
    pub fn mesh(&self) -> &TriMesh {
        &self.mesh
    }

    /// The closest point on the mesh to `p`, or `None` for an empty mesh or a non-finite query.
    pub fn closest_point(&self, p: Vec3) -> Option<ClosestPoint> {
        if self.nodes.is_empty() || !p.is_finite() {
            return None;
        }
        let q = Vec3A::from(p);
        let (mut best_point, mut best_k) = (Vec3A::ZERO, usize::MAX);
        let mut best_sq = f32::INFINITY;
        // Nodes still to visit, each with its box's squared distance (checked again on the
        // way out, since the best distance may have shrunk meanwhile).
        let mut stack = [(0u32, 0.0f32); STACK];
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let (i, box_sq) = stack[top];
            if box_sq >= best_sq {
                continue;
            }
            let node = self.nodes[i as usize];
            if node.count > 0 {
                let first = node.first as usize;
                for k in first..first + node.count as usize {
                    let [a, b, c] = self.corners[k];
                    let on = closest_point_on_triangle_a(q, a, b, c);
                    let d = on.distance_squared(q);
                    if d < best_sq {
                        (best_sq, best_point, best_k) = (d, on, k);
                    }
                }
            } else {
                // Visit the nearer child first so that pruning bites early.
                let (l, r) = (node.first, node.first + 1);
                let dl = {
                    let n = self.nodes[l as usize];
                    distance_sq_to_box(q, n.min, n.max)
                };
                let dr = {
                    let n = self.nodes[r as usize];
                    distance_sq_to_box(q, n.min, n.max)
                };
                let (near, far) = if dl < dr {
                    ((l, dl), (r, dr))
                } else {
                    ((r, dr), (l, dl))
                };
                if far.1 < best_sq {
                    stack[top] = far;
                    top += 1;
                }
                if near.1 < best_sq {
                    stack[top] = near;
                    top += 1;
                }
            }
        }
        let distance = best_sq.sqrt();
        (best_k != usize::MAX && distance.is_finite()).then(|| ClosestPoint {
            point: best_point.into(),
            triangle: self.order[best_k],
            distance,
        })
    }

    /// Distance from `p` to the surface (infinity for an empty mesh).
    pub fn distance(&self, p: Vec3) -> f32 {
        self.closest_point(p).map_or(f32::INFINITY, |c| c.distance)
    }

    /// Visits every triangle hit by the ray `origin + t dir` (t > 0) in a node the ray reaches
    /// before `limit`; `visit(t, triangle)` returns the new limit (the nearest-hit search
    /// shrinks it, a hit count keeps it infinite).
    fn traverse_ray(&self, origin: Vec3, dir: Vec3, visit: &mut dyn FnMut(f32, u32) -> f32) {
        if self.nodes.is_empty() {
            return;
        }
        let inv = Vec3A::from(dir.recip());
        let o = Vec3A::from(origin);
        let mut limit = f32::INFINITY;
        let mut stack = vec![0u32];
        while let Some(i) = stack.pop() {
            let node = self.nodes[i as usize];
            // Slab test; NaNs from 0 * inf compare false and keep the node (conservative).
            let t0 = (node.min - o) * inv;
            let t1 = (node.max - o) * inv;
            let tmin = t0.min(t1).max_element().max(0.0);
            let tmax = t0.max(t1).min_element();
            if tmin > tmax || tmin > limit {
                continue;
            }
            if node.count > 0 {
                let first = node.first as usize;
                for &t in &self.order[first..first + node.count as usize] {
                    let [a, b, c] = self.mesh.corners(t as usize);
                    if let Some(d) = ray_triangle(origin, dir, a, b, c) {
                        limit = visit(d, t);
                    }
                }
            } else {
                stack.push(node.first);
                stack.push(node.first + 1);
            }
        }
    }

    /// Nearest hit of the ray `origin + t dir` (t > 0), as (t, triangle).
    pub fn ray_cast(&self, origin: Vec3, dir: Vec3) -> Option<(f32, u32)> {
        let mut best: Option<(f32, u32)> = None;
        self.traverse_ray(origin, dir, &mut |d, t| {
            if best.is_none_or(|b| d < b.0) {
                best = Some((d, t));
            }
            best.map_or(f32::INFINITY, |b| b.0)
        });
        best
    }

    /// Number of crossings of the ray `origin + t dir` (t > 0) with the mesh.
    pub fn count_hits(&self, origin: Vec3, dir: Vec3) -> usize {
        let mut hits = 0;
        self.traverse_ray(origin, dir, &mut |_, _| {
            hits += 1;
            f32::INFINITY
        });
        hits
    }

    /// Whether `p` is inside the (closed) mesh: the parity of a ray's crossings, taken as the
    /// majority of three rays in skewed directions so that a ray grazing an edge cannot flip it.
    pub fn contains(&self, p: Vec3) -> bool {
        const DIRS: [Vec3; 3] = [
            Vec3::new(0.5773, 0.5774, 0.5774),
            Vec3::new(-0.6124, 0.3535, 0.7072),
            Vec3::new(0.2673, -0.8018, 0.5345),
        ];
        DIRS.iter()
            .filter(|&&d| self.count_hits(p, d) % 2 == 1)
            .count()
            >= 2
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sphere(n: usize) -> TriMesh {
        // A UV sphere of radius 1.
        let mut positions = vec![Vec3::Y, -Vec3::Y];
        for i in 1..n {
            let th = std::f32::consts::PI * i as f32 / n as f32;
            for j in 0..2 * n {
                let ph = std::f32::consts::PI * j as f32 / n as f32;
                positions.push(Vec3::new(
                    th.sin() * ph.cos(),
                    th.cos(),
                    th.sin() * ph.sin(),
                ));
            }
        }
        let ring = |i: usize, j: usize| (2 + (i - 1) * 2 * n + j % (2 * n)) as u32;
        let mut triangles = Vec::new();
        for j in 0..2 * n {
            triangles.push([0, ring(1, j + 1), ring(1, j)]);
            triangles.push([1, ring(n - 1, j), ring(n - 1, j + 1)]);
            for i in 1..n - 1 {
                triangles.push([ring(i, j), ring(i, j + 1), ring(i + 1, j)]);
                triangles.push([ring(i, j + 1), ring(i + 1, j + 1), ring(i + 1, j)]);
            }
        }
        TriMesh {
            positions,
            triangles,
        }
    }

    #[test]
    fn matches_brute_force() {
        let mesh = sphere(16);
        let bvh = Bvh::new(mesh.clone());
        for k in 0..200 {
            let f = k as f32;
            let p = Vec3::new(
                (f * 0.37).sin() * 2.0,
                (f * 0.71).cos() * 1.5,
                (f * 0.13).sin(),
            );
            let brute = mesh.distance_to(p);
            let fast = bvh.distance(p);
            assert!((brute - fast).abs() < 1e-6, "{p}: {brute} vs {fast}");
            let dir = (-p).normalize();
            let hit_b = mesh.ray_cast(p, dir);
            let hit_f = bvh.ray_cast(p, dir).map(|h| h.0);
            assert_eq!(hit_b.is_some(), hit_f.is_some());
            if let (Some(a), Some(b)) = (hit_b, hit_f) {
                assert!((a - b).abs() < 1e-6);
            }
        }
        // Refitted to a moved, stretched mesh, the tree answers as one built on it.
        let moved: Vec<Vec3> = mesh
            .positions
            .iter()
            .map(|p| Vec3::new(p.x * 1.7, p.y * 0.6 + 0.3 * p.x, p.z) + Vec3::X)
            .collect();
        let mut refitted = bvh.clone();
        assert!(refitted.refit(&moved));
        assert!(!refitted.clone().refit(&moved[1..]));
        let rebuilt = Bvh::new(TriMesh {
            positions: moved,
            triangles: mesh.triangles.clone(),
        });
        for k in 0..200 {
            let f = k as f32;
            let p = Vec3::new((f * 0.29).cos() * 2.5, (f * 0.53).sin(), (f * 0.17).cos());
            let (a, b) = (refitted.distance(p), rebuilt.distance(p));
            assert!((a - b).abs() < 1e-6, "{p}: {a} vs {b}");
        }
        assert!(
            Bvh::new(TriMesh::default())
                .closest_point(Vec3::ZERO)
                .is_none()
        );
    }
}

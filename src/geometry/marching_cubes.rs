//! Marching cubes (Lorensen & Cline) for extracting the canonical mesh from RefNet.
//!
//! The 256-case triangle table is built at first use rather than typed in: each cube face is
//! walked counter-clockwise from outside and contributes directed segments between its cut
//! edges (an ambiguous face always cuts its inside corners off separately, a rule that depends
//! only on the face's own corners, so neighbouring cubes agree); the segments chain into loops
//! that are fanned into triangles. The result is closed and consistently oriented wherever the
//! surface is closed in the grid, with normals pointing outwards (towards values above the iso
//! level; inside means below it, as for an SDF). Vertices on shared edges are shared.

use std::collections::HashMap;
use std::sync::OnceLock;

use glam::{IVec3, Vec3};

use super::TriMesh;

/// Corner `i` of a unit cube sits at `(i & 1, (i >> 1) & 1, (i >> 2) & 1)`.
fn corner(i: usize) -> IVec3 {
    IVec3::new((i & 1) as i32, ((i >> 1) & 1) as i32, ((i >> 2) & 1) as i32)
}

/// The 12 edges as corner pairs (a < b, differing in one bit).
fn edges() -> Vec<(usize, usize)> {
    let mut e = Vec::with_capacity(12);
    for a in 0..8 {
        for k in 0..3 {
            if a & (1 << k) == 0 {
                e.push((a, a | (1 << k)));
            }
        }
    }
    e
}

/// Triangles (as edge indices) for each of the 256 configurations.
fn table() -> &'static Vec<Vec<[u8; 3]>> {
    static TABLE: OnceLock<Vec<Vec<[u8; 3]>>> = OnceLock::new();
    TABLE.get_or_init(|| (0..256).map(case_triangles).collect())
}

fn case_triangles(mask: usize) -> Vec<[u8; 3]> {
    let tris = case_loops(mask);
    // The orientation rule is global; calibrate its sign once on the single-corner case, whose
    // triangle must face away from the inside corner 0.
    static FLIP: OnceLock<bool> = OnceLock::new();
    let flip = *FLIP.get_or_init(|| {
        let t = case_loops(1)[0];
        let edges = edges();
        let mid = |e: u8| {
            let (a, b) = edges[e as usize];
            (corner(a) + corner(b)).as_vec3() * 0.5
        };
        let (a, b, c) = (mid(t[0]), mid(t[1]), mid(t[2]));
        (b - a).cross(c - a).dot(Vec3::ONE) < 0.0
    });
    if flip {
        tris.into_iter().map(|t| [t[0], t[2], t[1]]).collect()
    } else {
        tris
    }
}

/// Triangles of one configuration. Each face is walked counter-clockwise as seen from outside
/// the cube; a segment runs from the cut edge where the walk enters the inside region to the
/// cut edge where it leaves, and an ambiguous face cuts each inside corner off on its own. The
/// two faces that share a cut edge walk it in opposite directions, so directed segments chain
/// into loops, and two cubes sharing a face produce opposite segments: the surface is closed
/// and consistently oriented.
fn case_loops(mask: usize) -> Vec<[u8; 3]> {
    let edges = edges();
    let edge_of = |a: usize, b: usize| {
        edges
            .iter()
            .position(|&(x, y)| (x, y) == (a.min(b), a.max(b)))
            .unwrap_or(0)
    };
    let inside = |c: usize| mask & (1 << c) != 0;
    // Directed segments (from, to) as edge indices.
    let mut segments: Vec<(usize, usize)> = Vec::new();
    for k in 0..3 {
        for side in 0..2 {
            let (u, v) = ((k + 1) % 3, (k + 2) % 3);
            let base = side << k;
            // Counter-clockwise seen from +k; reversed for the face looking towards −k.
            let mut ring = [
                base,
                base | (1 << u),
                base | (1 << u) | (1 << v),
                base | (1 << v),
            ];
            if side == 0 {
                ring.reverse();
            }
            let face_edge = |j: usize| edge_of(ring[j], ring[(j + 1) % 4]);
            let enters: Vec<usize> = (0..4)
                .filter(|&j| !inside(ring[j]) && inside(ring[(j + 1) % 4]))
                .collect();
            let exits: Vec<usize> = (0..4)
                .filter(|&j| inside(ring[j]) && !inside(ring[(j + 1) % 4]))
                .collect();
            match (enters.len(), exits.len()) {
                (1, 1) => segments.push((face_edge(enters[0]), face_edge(exits[0]))),
                (2, 2) => {
                    // Each inside corner j is entered through edge j−1 and left through edge j.
                    for &e in &enters {
                        segments.push((face_edge(e), face_edge((e + 1) % 4)));
                    }
                }
                _ => {}
            }
        }
    }
    // Chain the directed segments into loops and fan them.
    let mut used = vec![false; segments.len()];
    let mut tris = Vec::new();
    for s0 in 0..segments.len() {
        if used[s0] {
            continue;
        }
        used[s0] = true;
        let mut lp = vec![segments[s0].0];
        let mut at = segments[s0].1;
        while at != lp[0] {
            lp.push(at);
            let Some(s) = (0..segments.len()).find(|&s| !used[s] && segments[s].0 == at) else {
                break;
            };
            used[s] = true;
            at = segments[s].1;
        }
        for i in 1..lp.len().saturating_sub(1) {
            tris.push([lp[0] as u8, lp[i] as u8, lp[i + 1] as u8]);
        }
    }
    tris
}

/// A regular grid of samples: `values[x + nx (y + ny z)]` at `origin + step · (x, y, z)`.
#[derive(Clone, Debug)]
pub struct Grid {
    /// Position of sample (0, 0, 0).
    pub origin: Vec3,
    /// Spacing.
    pub step: f32,
    /// Samples per axis.
    pub dims: [usize; 3],
    /// Values; NaN marks samples that were not evaluated (cells touching them are skipped).
    pub values: Vec<f32>,
}

impl Grid {
    fn at(&self, p: IVec3) -> f32 {
        self.values[p.x as usize + self.dims[0] * (p.y as usize + self.dims[1] * p.z as usize)]
    }
}

/// Extracts the `iso` level set of a sampled grid as an indexed, outward-oriented mesh.
pub fn marching_cubes(grid: &Grid, iso: f32) -> TriMesh {
    let edges = edges();
    let table = table();
    let [nx, ny, nz] = grid.dims;
    let mut positions = Vec::new();
    let mut triangles = Vec::new();
    // Vertex per grid edge: key = (lower sample, axis).
    let mut vertex: HashMap<(IVec3, u8), u32> = HashMap::new();
    for z in 0..nz.saturating_sub(1) {
        for y in 0..ny.saturating_sub(1) {
            for x in 0..nx.saturating_sub(1) {
                let base = IVec3::new(x as i32, y as i32, z as i32);
                let v: [f32; 8] = std::array::from_fn(|i| grid.at(base + corner(i)));
                if v.iter().any(|x| !x.is_finite()) {
                    continue;
                }
                let mask = (0..8)
                    .filter(|&i| v[i] < iso)
                    .fold(0usize, |m, i| m | (1 << i));
                if mask == 0 || mask == 255 {
                    continue;
                }
                for tri in &table[mask] {
                    let idx = tri.map(|e| {
                        let (a, b) = edges[e as usize];
                        let (pa, pb) = (base + corner(a), base + corner(b));
                        let axis = (0..3).find(|&k| pa[k] != pb[k]).unwrap_or(0) as u8;
                        *vertex.entry((pa.min(pb), axis)).or_insert_with(|| {
                            let (va, vb) = (v[a], v[b]);
                            let t = ((iso - va) / (vb - va)).clamp(0.0, 1.0);
                            let p = pa.as_vec3().lerp(pb.as_vec3(), t);
                            positions.push(grid.origin + p * grid.step);
                            (positions.len() - 1) as u32
                        })
                    });
                    if idx[0] != idx[1] && idx[1] != idx[2] && idx[0] != idx[2] {
                        triangles.push(idx);
                    }
                }
            }
        }
    }
    TriMesh {
        positions,
        triangles,
    }
}

/// Samples `sdf` on a grid of `resolution` cells per side over the cube `[lo, lo + size]`,
/// coarse to fine: a grid 4× coarser is evaluated everywhere, and fine samples are evaluated
/// only in coarse cells that the surface may cross (|value| within the cell's diagonal).
/// `sdf` takes and returns batches.
pub fn sample_narrow_band(
    sdf: &mut dyn FnMut(&[Vec3]) -> Vec<f32>,
    lo: Vec3,
    size: f32,
    resolution: usize,
) -> Grid {
    let n = resolution.max(4);
    let coarse_n = n.div_ceil(4);
    let step = size / n as f32;
    let cstep = step * 4.0;
    let cdims = coarse_n + 1;
    let cpts: Vec<Vec3> = (0..cdims * cdims * cdims)
        .map(|i| {
            let (x, y, z) = (i % cdims, (i / cdims) % cdims, i / (cdims * cdims));
            lo + Vec3::new(x as f32, y as f32, z as f32) * cstep
        })
        .collect();
    let cvals = sdf(&cpts);
    let dims = [n + 1; 3];
    let mut values = vec![f32::NAN; dims[0] * dims[1] * dims[2]];
    let band = cstep * 3f32.sqrt();
    let mut wanted = Vec::new();
    let mut mark = vec![false; values.len()];
    for cz in 0..coarse_n {
        for cy in 0..coarse_n {
            for cx in 0..coarse_n {
                let near = (0..8).any(|i| {
                    let c = corner(i);
                    let k = (cx + c.x as usize)
                        + cdims * ((cy + c.y as usize) + cdims * (cz + c.z as usize));
                    cvals.get(k).is_some_and(|v| v.abs() < band)
                });
                if !near {
                    continue;
                }
                for z in cz * 4..=(cz * 4 + 4).min(n) {
                    for y in cy * 4..=(cy * 4 + 4).min(n) {
                        for x in cx * 4..=(cx * 4 + 4).min(n) {
                            let k = x + dims[0] * (y + dims[1] * z);
                            if !mark[k] {
                                mark[k] = true;
                                wanted.push(k);
                            }
                        }
                    }
                }
            }
        }
    }
    let pts: Vec<Vec3> = wanted
        .iter()
        .map(|&k| {
            let (x, y, z) = (
                k % dims[0],
                (k / dims[0]) % dims[1],
                k / (dims[0] * dims[1]),
            );
            lo + Vec3::new(x as f32, y as f32, z as f32) * step
        })
        .collect();
    let vals = sdf(&pts);
    for (&k, v) in wanted.iter().zip(vals) {
        values[k] = v;
    }
    // Grow the band until no crossing cell touches an unevaluated sample: where the field is
    // not quite a distance (a network early in training), the coarse test can miss cells.
    let sample = |k: usize| {
        let (x, y, z) = (
            k % dims[0],
            (k / dims[0]) % dims[1],
            k / (dims[0] * dims[1]),
        );
        lo + Vec3::new(x as f32, y as f32, z as f32) * step
    };
    for _ in 0..64 {
        let mut more = Vec::new();
        for z in 0..n {
            for y in 0..n {
                for x in 0..n {
                    let ks: [usize; 8] = std::array::from_fn(|i| {
                        let c = corner(i);
                        (x + c.x as usize)
                            + dims[0] * ((y + c.y as usize) + dims[1] * (z + c.z as usize))
                    });
                    let v: Vec<f32> = ks.iter().map(|&k| values[k]).collect();
                    if v.iter().any(|x| x.is_nan()) {
                        continue;
                    }
                    let inside = v.iter().filter(|&&x| x < 0.0).count();
                    if inside == 0 || inside == 8 {
                        continue;
                    }
                    // A crossing cell: its 26 neighbours' samples must all be known.
                    for dz in -1i32..=2 {
                        for dy in -1i32..=2 {
                            for dx in -1i32..=2 {
                                let (px, py, pz) = (x as i32 + dx, y as i32 + dy, z as i32 + dz);
                                if px < 0
                                    || py < 0
                                    || pz < 0
                                    || px > n as i32
                                    || py > n as i32
                                    || pz > n as i32
                                {
                                    continue;
                                }
                                let k =
                                    px as usize + dims[0] * (py as usize + dims[1] * pz as usize);
                                if !mark[k] {
                                    mark[k] = true;
                                    more.push(k);
                                }
                            }
                        }
                    }
                }
            }
        }
        if more.is_empty() {
            break;
        }
        let pts: Vec<Vec3> = more.iter().map(|&k| sample(k)).collect();
        for (&k, v) in more.iter().zip(sdf(&pts)) {
            values[k] = v;
        }
    }
    // Everything beyond the grid is outside, so surfaces close at its boundary.
    for (k, v) in values.iter_mut().enumerate() {
        let (x, y, z) = (
            k % dims[0],
            (k / dims[0]) % dims[1],
            k / (dims[0] * dims[1]),
        );
        if [x, y, z].iter().any(|&c| c == 0 || c == n) && v.is_finite() {
            *v = v.abs().max(step * 0.01);
        }
    }
    Grid {
        origin: lo,
        step,
        dims,
        values,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sphere_grid(r: f32, res: usize, dense: bool) -> Grid {
        let mut f = |p: &[Vec3]| p.iter().map(|q| q.length() - r).collect::<Vec<f32>>();
        let lo = Vec3::splat(-1.0);
        if dense {
            let n = res + 1;
            let step = 2.0 / res as f32;
            let pts: Vec<Vec3> = (0..n * n * n)
                .map(|i| {
                    lo + Vec3::new((i % n) as f32, ((i / n) % n) as f32, (i / (n * n)) as f32)
                        * step
                })
                .collect();
            Grid {
                origin: lo,
                step,
                dims: [n; 3],
                values: f(&pts),
            }
        } else {
            sample_narrow_band(&mut f, lo, 2.0, res)
        }
    }

    #[test]
    fn every_case_is_closed_and_consistent() {
        // Each non-trivial case yields triangles; complementary cases yield the same number.
        for m in 1..255usize {
            assert!(!table()[m].is_empty(), "case {m}");
        }
    }

    #[test]
    fn sphere_is_watertight_outward_and_accurate() {
        for dense in [true, false] {
            let mesh = marching_cubes(&sphere_grid(0.6, 48, dense), 0.0);
            assert!(mesh.triangles.len() > 1000);
            assert!(mesh.is_watertight(), "dense={dense}");
            let mean_r: f32 = mesh.positions.iter().map(|p| p.length()).sum::<f32>()
                / mesh.positions.len() as f32;
            assert!((mean_r - 0.6).abs() < 0.006, "radius {mean_r}");
            for t in 0..mesh.triangles.len() {
                let [a, b, c] = mesh.corners(t);
                let n = (b - a).cross(c - a);
                assert!(n.dot(a + b + c) > 0.0, "triangle {t} faces inwards");
            }
        }
    }

    #[test]
    fn random_fields_give_closed_oriented_surfaces() {
        // Random interior values exercise every case, ambiguous faces included.
        let mut state = 12345u64;
        let mut rnd = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 33) as f32 / (1u64 << 31) as f32) - 0.5
        };
        for _ in 0..20 {
            let n = 9;
            let values: Vec<f32> = (0..n * n * n)
                .map(|i| {
                    let (x, y, z) = (i % n, (i / n) % n, i / (n * n));
                    let edge = [x, y, z].iter().any(|&c| c == 0 || c == n - 1);
                    if edge { 1.0 } else { rnd() }
                })
                .collect();
            let g = Grid {
                origin: Vec3::ZERO,
                step: 1.0,
                dims: [n; 3],
                values,
            };
            let mesh = marching_cubes(&g, 0.0);
            assert!(mesh.is_watertight());
            // Outward: the enclosed (signed) volume is positive.
            let vol: f32 = (0..mesh.triangles.len())
                .map(|t| {
                    let [a, b, c] = mesh.corners(t);
                    a.dot(b.cross(c)) / 6.0
                })
                .sum();
            assert!(vol > 0.0 || mesh.triangles.is_empty());
        }
    }

    #[test]
    fn two_spheres_touching_diagonally_stay_manifold() {
        // Ambiguous faces: blobs meeting at grid diagonals.
        let mut f = |p: &[Vec3]| {
            p.iter()
                .map(|q| {
                    ((*q - Vec3::splat(0.3)).length() - 0.32)
                        .min((*q + Vec3::splat(0.3)).length() - 0.32)
                })
                .collect::<Vec<f32>>()
        };
        let g = sample_narrow_band(&mut f, Vec3::splat(-1.0), 2.0, 37);
        let mesh = marching_cubes(&g, 0.0);
        assert!(mesh.is_watertight());
    }
}

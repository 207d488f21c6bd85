//! The point cloud a fit targets: loading PLY/OBJ scans (points or meshes), validation (empty,
//! non-finite, degenerate, absurd size), normals (from the file, the mesh, or estimated from
//! neighbours), and a k-d tree and a grid for nearest-point queries.

use std::num::NonZero;
use std::path::Path;

use glam::Vec3;
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use rand::SeedableRng;

use crate::data::disk::read_obj;
use crate::data::ply;
use crate::fit::error::FitError;
use crate::geometry::TriMesh;
use crate::geometry::grid::PointGrid;

/// Fewest points a fit accepts.
pub const MIN_POINTS: usize = 200;
/// Points sampled on a scan given as a mesh.
pub const MESH_SAMPLES: usize = 50_000;
/// Most points kept from a point cloud (the rest are subsampled away, evenly).
pub const MAX_POINTS: usize = 200_000;
/// Hints farther than this many grid cells from their query go to the k-d tree instead.
const HINT_CELLS: f32 = 4.0;
/// Neighbours used to estimate a normal.
const NORMAL_NEIGHBOURS: usize = 12;

/// A validated point cloud with unit normals.
pub struct Cloud {
    /// Points (m).
    pub points: Vec<Vec3>,
    /// Unit normals, one per point.
    pub normals: Vec<Vec3>,
    /// Whether the normals are oriented (from the file or a mesh) rather than estimated up
    /// to sign.
    pub oriented: bool,
    /// The scan's surface, when it was given as a mesh.
    pub mesh: Option<TriMesh>,
    tree: ImmutableKdTree<f32, 3>,
    grid: PointGrid,
}

impl std::fmt::Debug for Cloud {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Cloud")
            .field("points", &self.points.len())
            .field("oriented", &self.oriented)
            .field("mesh", &self.mesh.is_some())
            .finish()
    }
}

fn err(name: &str, problem: impl Into<String>) -> FitError {
    FitError::Input {
        name: name.to_string(),
        problem: problem.into(),
    }
}

/// The k-d tree and the grid over the cloud `name`'s points.
fn index(name: &str, points: &[Vec3]) -> Result<(ImmutableKdTree<f32, 3>, PointGrid), FitError> {
    let flat: Vec<[f32; 3]> = points.iter().map(|p| p.to_array()).collect();
    let tree = ImmutableKdTree::new_from_slice(&flat)
        .map_err(|e| err(name, format!("cannot index the points: {e:?}")))?;
    let grid = PointGrid::new(points).ok_or_else(|| err(name, "the cloud has no points"))?;
    Ok((tree, grid))
}

impl Cloud {
    /// Reads a scan: a PLY point cloud (normals optional) or a PLY/OBJ mesh, whose surface is
    /// sampled. Coordinates are multiplied by `to_metres`.
    pub fn load(path: &Path, to_metres: f32) -> Result<Cloud, FitError> {
        let name = path.display().to_string();
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .unwrap_or("")
            .to_ascii_lowercase();
        let (positions, normals, triangles) = match ext.as_str() {
            "ply" => {
                let d = ply::read(path)?;
                (d.positions, d.normals, d.triangles)
            }
            "obj" => {
                let (p, t) = read_obj(path)?;
                (p, None, t)
            }
            _ => return Err(err(&name, "unknown scan format (use .ply or .obj)")),
        };
        let positions: Vec<Vec3> = positions.into_iter().map(|p| p * to_metres).collect();
        if triangles.is_empty() {
            Cloud::from_points(&name, positions, normals)
        } else {
            Cloud::from_mesh(
                &name,
                TriMesh {
                    positions,
                    triangles,
                },
            )
        }
    }

    /// A cloud sampled on a mesh's surface (oriented normals from the faces).
    pub fn from_mesh(name: &str, mesh: TriMesh) -> Result<Cloud, FitError> {
        check_finite(name, &mesh.positions)?;
        if mesh
            .triangles
            .iter()
            .flatten()
            .any(|&i| i as usize >= mesh.positions.len())
        {
            return Err(err(name, "a face refers to a vertex that does not exist"));
        }
        if mesh.area() <= 0.0 {
            return Err(err(name, "the mesh has no area"));
        }
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let zeros = vec![0u8; mesh.positions.len()];
        let (points, normals, _) =
            crate::data::synth::sample_surface(&mesh, &zeros, MESH_SAMPLES, &mut rng);
        let mut c = Cloud::from_points(name, points, Some(normals))?;
        c.mesh = Some(mesh);
        Ok(c)
    }

    /// A cloud from points and optional normals (estimated from neighbours when absent or
    /// unusable).
    pub fn from_points(
        name: &str,
        points: Vec<Vec3>,
        normals: Option<Vec<Vec3>>,
    ) -> Result<Cloud, FitError> {
        check_finite(name, &points)?;
        if points.len() < MIN_POINTS {
            return Err(err(
                name,
                format!(
                    "{} points is too few to fit a hand (at least {MIN_POINTS})",
                    points.len()
                ),
            ));
        }
        let keep: Vec<usize> = if points.len() > MAX_POINTS {
            (0..MAX_POINTS)
                .map(|k| k * points.len() / MAX_POINTS)
                .collect()
        } else {
            (0..points.len()).collect()
        };
        let points: Vec<Vec3> = keep.iter().map(|&i| points[i]).collect();
        let normals = normals.and_then(|n| {
            let n: Vec<Vec3> = keep.iter().filter_map(|&i| n.get(i).copied()).collect();
            let ok = n.len() == points.len()
                && n.iter()
                    .all(|v| v.is_finite() && (v.length() - 1.0).abs() < 0.1);
            ok.then(|| n.iter().map(|v| v.normalize()).collect::<Vec<_>>())
        });
        let (_, _, extents) = principal_axes(&points);
        if extents[0] < 0.03 || extents[0] > 1.0 {
            return Err(err(
                name,
                format!(
                    "the cloud is {:.3} m long; a hand is 0.03-1 m (wrong units? see --units)",
                    extents[0]
                ),
            ));
        }
        if extents[1] < 0.05 * extents[0] {
            return Err(err(name, "the points lie along a line: not a hand surface"));
        }
        let (tree, grid) = index(name, &points)?;
        let mut cloud = Cloud {
            grid,
            oriented: normals.is_some(),
            normals: normals.unwrap_or_default(),
            points,
            mesh: None,
            tree,
        };
        if !cloud.oriented {
            cloud.normals = cloud.estimate_normals();
        }
        Ok(cloud)
    }

    /// The cloud mirrored in x (a left hand seen as a right one).
    pub fn mirrored(&self) -> Result<Cloud, FitError> {
        let m = |v: &Vec3| Vec3::new(-v.x, v.y, v.z);
        let points: Vec<Vec3> = self.points.iter().map(m).collect();
        let (tree, grid) = index("mirrored scan", &points)?;
        Ok(Cloud {
            grid,
            points,
            normals: self.normals.iter().map(m).collect(),
            oriented: self.oriented,
            mesh: self.mesh.as_ref().map(|mesh| TriMesh {
                positions: mesh.positions.iter().map(m).collect(),
                triangles: mesh.triangles.iter().map(|t| [t[0], t[2], t[1]]).collect(),
            }),
            tree,
        })
    }

    /// Turns every normal to face `eye` (what a camera at `eye` sees faces it) and marks
    /// the normals oriented.
    pub fn orient_towards(&mut self, eye: Vec3) {
        for (n, p) in self.normals.iter_mut().zip(&self.points) {
            if n.dot(eye - *p) < 0.0 {
                *n = -*n;
            }
        }
        self.oriented = true;
    }

    /// Index and squared distance of the cloud point nearest to `p`.
    pub fn nearest(&self, p: Vec3) -> (usize, f32) {
        let r = self
            .tree
            .query(&p.to_array())
            .nearest_one::<SquaredEuclidean<f32>>()
            .execute();
        (r.item as usize, r.distance)
    }

    /// [`Self::nearest`] starting from a guess: `hint`, a point near `p` (last step's
    /// nearest, say), bounds the search to the grid cells within its distance, which is
    /// several times cheaper when it is close. The same answer as [`Self::nearest`] but for
    /// ties.
    pub fn nearest_from(&self, p: Vec3, hint: Option<usize>) -> (usize, f32) {
        if let Some(h) = hint.filter(|&h| h < self.points.len()) {
            let bound = self.points[h].distance(p) * (1.0 + 1e-5) + 1e-9;
            if bound <= HINT_CELLS * self.grid.cell_size()
                && let Some(hit) = self.grid.nearest_within(p, bound)
            {
                return hit;
            }
        }
        self.nearest(p)
    }

    /// Indices of the `k` cloud points nearest to `p`.
    pub fn nearest_k(&self, p: Vec3, k: usize) -> Vec<usize> {
        let Some(k) = NonZero::new(k) else {
            return Vec::new();
        };
        self.tree
            .query(&p.to_array())
            .nearest_n::<SquaredEuclidean<f32>>(k)
            .execute()
            .into_iter()
            .map(|r| r.item as usize)
            .collect()
    }

    /// Normals from the smallest principal axis of each point's neighbourhood, turned away
    /// from the cloud's centroid (their sign is a guess: [`Cloud::oriented`] is false).
    fn estimate_normals(&self) -> Vec<Vec3> {
        use rayon::prelude::*;
        let centroid = self.points.iter().copied().sum::<Vec3>() / self.points.len() as f32;
        self.points
            .par_iter()
            .map(|&p| {
                let nb: Vec<Vec3> = self
                    .nearest_k(p, NORMAL_NEIGHBOURS)
                    .into_iter()
                    .map(|i| self.points[i])
                    .collect();
                let (_, axes, _) = principal_axes(&nb);
                let n = axes[2];
                if n.dot(p - centroid) < 0.0 { -n } else { n }
            })
            .collect()
    }
}

fn check_finite(name: &str, points: &[Vec3]) -> Result<(), FitError> {
    let bad = points.iter().filter(|p| !p.is_finite()).count();
    if bad > 0 {
        let first = points.iter().position(|p| !p.is_finite()).unwrap_or(0);
        return Err(err(
            name,
            format!("{bad} points have non-finite coordinates (the first is point {first})"),
        ));
    }
    if points.is_empty() {
        return Err(err(name, "the scan has no points"));
    }
    Ok(())
}

/// Centroid, principal axes (largest spread first, a right-handed frame) and the extent
/// (max − min) along each.
pub fn principal_axes(points: &[Vec3]) -> (Vec3, [Vec3; 3], [f32; 3]) {
    let n = points.len().max(1) as f64;
    let c = points
        .iter()
        .fold(glam::DVec3::ZERO, |a, p| a + p.as_dvec3())
        / n;
    let mut cov = vec![vec![0.0f64; 3]; 3];
    for p in points {
        let d = p.as_dvec3() - c;
        let d = d.to_array();
        for i in 0..3 {
            for j in 0..3 {
                cov[i][j] += d[i] * d[j] / n;
            }
        }
    }
    let (values, vectors) = crate::geometry::symmetric_eigen(cov);
    let mut order = [0usize, 1, 2];
    order.sort_by(|&a, &b| values[b].total_cmp(&values[a]));
    let axis = |k: usize| {
        Vec3::new(
            vectors[0][order[k]] as f32,
            vectors[1][order[k]] as f32,
            vectors[2][order[k]] as f32,
        )
        .normalize_or(Vec3::X)
    };
    let (a0, a1) = (axis(0), axis(1));
    let axes = [a0, a1, a0.cross(a1).normalize_or(Vec3::Z)];
    let c = c.as_vec3();
    let extents = axes.map(|a| {
        let (lo, hi) = points
            .iter()
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(l, h), p| {
                let t = (*p - c).dot(a);
                (l.min(t), h.max(t))
            });
        if hi >= lo { hi - lo } else { 0.0 }
    });
    (c, axes, extents)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A hinted search gives the k-d tree's answer whether the hint is close, far, or absent.
    #[test]
    fn hinted_nearest_matches_the_tree() {
        // A 12 cm × 8 cm wavy sheet with some thickness, 6,000 points.
        let points: Vec<Vec3> = (0..6000)
            .map(|i| {
                let (u, v) = ((i % 100) as f32 * 0.0012, (i / 100) as f32 * 0.0013);
                Vec3::new(u, v, 0.004 * (u * 60.0).sin() + 0.002 * (i % 3) as f32)
            })
            .collect();
        let cloud = Cloud::from_points("sheet", points.clone(), None).expect("a valid cloud");
        for k in 0..400 {
            let f = k as f32;
            let p = Vec3::new(
                0.06 + 0.07 * (f * 0.37).sin(),
                0.04 + 0.05 * (f * 0.71).cos(),
                0.02 * (f * 0.13).sin(),
            );
            let (j, d) = cloud.nearest(p);
            for hint in [Some(j), Some((j + 7) % points.len()), Some(k * 13), None] {
                let (jh, dh) = cloud.nearest_from(p, hint);
                assert!((dh - d).abs() <= 1e-9, "{p} from {hint:?}: {dh} vs {d}");
                assert!((points[jh].distance_squared(p) - d).abs() <= 1e-9);
            }
        }
        // An out-of-range hint is ignored.
        assert_eq!(
            cloud.nearest_from(Vec3::ZERO, Some(usize::MAX)).1,
            cloud.nearest(Vec3::ZERO).1
        );
    }
}

//! The synthetic scan generator: identities × poses → ground-truth scans with exact
//! correspondences, generated on the fly (deterministically from the seed) or written to disk.

mod identity;
pub mod joints;
mod poses;
pub mod skinning;
pub mod surface;

pub use identity::{IdentityParams, LENGTH_RANGES};
pub use poses::{NAMED, PoseSpec, is_test_pose, pose_specs, random_deltas};

use glam::{Quat, Vec3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use super::{DataError, Scan, ScanMeta, ScanSource, Split};
use crate::Hand;
use crate::geometry::TriMesh;
use crate::skeleton::kinematics::{Articulation, apply_deltas, forward};
use crate::skeleton::{Finger, NUM_KEYPOINTS, Skeleton};
use crate::template::Template;
use surface::{BaseSurface, identity_canonical, pose_surface};

/// Settings of a synthetic set.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SynthConfig {
    /// Number of identities (split about 31:9 train:test, as MANO's subjects).
    pub identities: usize,
    /// Number of poses (neutral, the named poses, then random ones).
    pub poses: usize,
    /// Random seed: the same seed gives the same set, byte for byte.
    pub seed: u64,
    /// Surface points per scan.
    pub points: usize,
    /// Loop subdivision levels of the template (3 gives about 74k vertices).
    pub levels: usize,
    /// Scanner noise: standard deviation along the normal (mm); 0 for clean points.
    pub noise_mm: f32,
    /// Occlusion holes per scan (spheres of 4-10 mm radius with no points).
    pub holes: usize,
    /// Move each scan by a random rigid motion (as real scans are placed arbitrarily).
    pub random_placement: bool,
    /// How far beyond the training distribution the identities are pushed (0: within it;
    /// see [`IdentityParams::beyond`]): hands a model trained on this generator has not seen.
    pub beyond: f32,
}

impl Default for SynthConfig {
    fn default() -> Self {
        SynthConfig {
            identities: 40,
            poses: 60,
            seed: 0,
            points: 100_000,
            levels: 3,
            noise_mm: 0.0,
            holes: 0,
            random_placement: true,
            beyond: 0.0,
        }
    }
}

/// Number of test identities for `n` identities (9 of 40; at least one when n ≥ 2).
pub fn test_identities(n: usize) -> usize {
    if n < 2 {
        0
    } else {
        ((n as f32 * 9.0 / 40.0).round() as usize).clamp(1, n - 1)
    }
}

/// One generated identity.
#[derive(Clone, Debug)]
pub struct Identity {
    /// Its index.
    pub index: usize,
    /// Train or test.
    pub split: Split,
    /// Sampled parameters.
    pub params: IdentityParams,
    /// Its rest skeleton (tips on its own surface).
    pub rest: Skeleton,
    /// Its canonical surface in its rest pose (vertices of the base mesh's topology).
    pub canonical: Vec<Vec3>,
}

/// The generator: shared base surface, identities and poses.
#[derive(Clone, Debug)]
pub struct Synthesizer {
    /// Settings.
    pub config: SynthConfig,
    /// The template the set is built from.
    pub template: Template,
    /// The detailed, subdivided template.
    pub base: BaseSurface,
    /// The identities.
    pub identities: Vec<Identity>,
    /// The poses.
    pub poses: Vec<PoseSpec>,
    metas: Vec<ScanMeta>,
    labels: Vec<u8>,
}

fn rng_for(seed: u64, stream: u64, index: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    rng.set_word_pos(u128::from(index) << 20);
    rng
}

impl Synthesizer {
    /// Builds the base surface, the identities and the pose list.
    pub fn new(config: SynthConfig, template: Template) -> Result<Synthesizer, DataError> {
        let base = BaseSurface::new(&template, config.levels);
        let n_test = test_identities(config.identities);
        let n_train = config.identities - n_test;
        let identities = (0..config.identities)
            .into_par_iter()
            .map(|i| {
                let mut rng = rng_for(config.seed, 1, i as u64);
                let params = IdentityParams::sample(&mut rng, &template.rest).beyond(
                    config.beyond,
                    &template.geometry.positions,
                    &mut rng,
                );
                build_identity(
                    i,
                    if i < n_train {
                        Split::Train
                    } else {
                        Split::Test
                    },
                    params,
                    &template,
                    &base,
                )
            })
            .collect::<Result<Vec<_>, _>>()?;
        let mut prng = rng_for(config.seed, 2, 0);
        let poses = pose_specs(config.poses, &mut prng);
        let mut metas = Vec::new();
        for id in &identities {
            for pose in &poses {
                let include = pose.index == 0 || pose.split == id.split;
                if include {
                    metas.push(ScanMeta {
                        id: format!("i{:02}-p{:02}", id.index, pose.index),
                        identity: id.index,
                        pose: pose.index,
                        pose_name: pose.name.clone(),
                        split: id.split,
                        flexed: pose.flexed(),
                    });
                }
            }
        }
        let labels = base
            .weights
            .iter()
            .map(|w| {
                (0..w.len())
                    .max_by(|&a, &b| w[a].total_cmp(&w[b]))
                    .unwrap_or(0) as u8
            })
            .collect();
        Ok(Synthesizer {
            config,
            template,
            base,
            identities,
            poses,
            metas,
            labels,
        })
    }

    /// The canonical ground truth of the mean identity (the template's skeleton, no identity
    /// variation, all canonical detail), in the template's rest pose.
    pub fn canonical_mean(&self) -> TriMesh {
        self.base.mesh.clone()
    }

    /// Generates scan `index` with the full pipeline.
    pub fn generate(&self, index: usize) -> Option<Scan> {
        let meta = self.metas.get(index)?.clone();
        let id = &self.identities[meta.identity];
        let pose = &self.poses[meta.pose];
        let art = apply_deltas(&Articulation::of(&id.rest), &pose.deltas);
        let kp = forward(&id.rest, &art, None);
        let target = Skeleton::new(kp, Hand::Right).ok()?;
        let posed = pose_surface(
            &id.canonical,
            &self.base,
            &id.rest,
            &target,
            id.params.scale,
        );
        let mut rng = rng_for(self.config.seed, 3, index as u64);
        // Random placement of the whole scan (keypoints, mesh, points alike).
        let (rot, shift) = if self.config.random_placement {
            let q = Quat::from_xyzw(
                Normal::new(0.0f32, 1.0).map_or(0.0, |n| n.sample(&mut rng)),
                Normal::new(0.0f32, 1.0).map_or(0.0, |n| n.sample(&mut rng)),
                Normal::new(0.0f32, 1.0).map_or(0.0, |n| n.sample(&mut rng)),
                Normal::new(0.0f32, 1.0).map_or(1.0, |n| n.sample(&mut rng)),
            )
            .normalize();
            let t = Vec3::new(
                rng.random_range(-0.1..0.1),
                rng.random_range(-0.1..0.1),
                rng.random_range(-0.1..0.1),
            );
            (q, t)
        } else {
            (Quat::IDENTITY, Vec3::ZERO)
        };
        let place = |p: Vec3| rot * p + shift;
        let mesh = TriMesh {
            positions: posed.iter().map(|&p| place(p)).collect(),
            triangles: self.base.mesh.triangles.clone(),
        };
        let keypoints: [Vec3; NUM_KEYPOINTS] = kp.map(place);
        let registration = mesh.positions[..self.base.template_vertices].to_vec();
        let (points, normals, labels) =
            sample_surface(&mesh, &self.labels, self.config.points, &mut rng);
        let (points, normals, labels) =
            scanner_effects(points, normals, labels, &self.config, &mut rng);
        Some(Scan {
            meta,
            keypoints,
            points,
            normals,
            labels,
            registration,
            mesh: Some(mesh),
        })
    }
}

impl ScanSource for Synthesizer {
    fn metas(&self) -> &[ScanMeta] {
        &self.metas
    }

    fn load(&self, index: usize) -> Result<Scan, DataError> {
        self.generate(index).ok_or_else(|| DataError::NoSuchScan {
            dataset: "synthetic".into(),
            scan: index.to_string(),
        })
    }
}

fn build_identity(
    index: usize,
    split: Split,
    params: IdentityParams,
    template: &Template,
    base: &BaseSurface,
) -> Result<Identity, DataError> {
    let bad = |e: crate::SkeletonError| {
        DataError::format("synthetic identity", format!("identity {index}: {e}"))
    };
    let kp = params.rest_keypoints(&template.rest).map_err(bad)?;
    let provisional = Skeleton::new(kp, Hand::Right).map_err(bad)?;
    let canonical = identity_canonical(base, &template.rest, &provisional, &params.scaled_shape());
    // Put the tips on the identity's own surface, where the distal axes leave it.
    let bvh = crate::geometry::bvh::Bvh::new(TriMesh {
        positions: canonical.clone(),
        triangles: base.mesh.triangles.clone(),
    });
    let mut kp = *provisional.hand_points();
    for f in Finger::ALL {
        let dip = kp[f.keypoint(2)];
        let dir = (kp[f.keypoint(3)] - dip).normalize();
        if let Some((t, _)) = bvh.ray_cast(dip, dir) {
            kp[f.keypoint(3)] = dip + dir * t;
        }
    }
    let rest = Skeleton::new(kp, Hand::Right).map_err(bad)?;
    Ok(Identity {
        index,
        split,
        params,
        rest,
        canonical,
    })
}

/// Samples `n` points uniformly by area, with interpolated unit normals and the part label of
/// the nearest triangle corner.
pub fn sample_surface(
    mesh: &TriMesh,
    vertex_labels: &[u8],
    n: usize,
    rng: &mut impl Rng,
) -> (Vec<Vec3>, Vec<Vec3>, Vec<u8>) {
    let normals = mesh.vertex_normals();
    let mut pts = Vec::with_capacity(n);
    let mut nrm = Vec::with_capacity(n);
    let mut lab = Vec::with_capacity(n);
    for (t, bary) in sample_barycentric(mesh, n, rng) {
        let tri = mesh.triangles[t];
        let p: Vec3 = (0..3)
            .map(|k| mesh.positions[tri[k] as usize] * bary[k])
            .sum();
        let nn: Vec3 = (0..3).map(|k| normals[tri[k] as usize] * bary[k]).sum();
        let corner = (0..3)
            .max_by(|&a, &b| bary[a].total_cmp(&bary[b]))
            .unwrap_or(0);
        pts.push(p);
        nrm.push(nn.try_normalize().unwrap_or(Vec3::Z));
        lab.push(
            vertex_labels
                .get(tri[corner] as usize)
                .copied()
                .unwrap_or(0),
        );
    }
    (pts, nrm, lab)
}

/// `n` points uniform over `mesh`'s area, each as its triangle and barycentric coordinates
/// (none for a mesh without area).
pub fn sample_barycentric(mesh: &TriMesh, n: usize, rng: &mut impl Rng) -> Vec<(usize, [f32; 3])> {
    let mut cdf = Vec::with_capacity(mesh.triangles.len());
    let mut total = 0.0f64;
    for t in 0..mesh.triangles.len() {
        let [a, b, c] = mesh.corners(t);
        total += 0.5 * (b - a).cross(c - a).length() as f64;
        cdf.push(total);
    }
    if total <= 0.0 {
        return Vec::new();
    }
    (0..n)
        .map(|_| {
            let u = rng.random::<f64>() * total;
            let t = cdf.partition_point(|&c| c < u).min(cdf.len() - 1);
            let (r1, r2): (f32, f32) = (rng.random(), rng.random());
            let s = r1.sqrt();
            (t, [1.0 - s, s * (1.0 - r2), s * r2])
        })
        .collect()
}

/// Adds scanner-like noise along the normals and cuts occlusion holes.
fn scanner_effects(
    points: Vec<Vec3>,
    normals: Vec<Vec3>,
    labels: Vec<u8>,
    config: &SynthConfig,
    rng: &mut impl Rng,
) -> (Vec<Vec3>, Vec<Vec3>, Vec<u8>) {
    let mut points = points;
    if config.noise_mm > 0.0
        && let Ok(n) = Normal::new(0.0f32, config.noise_mm * 1e-3)
    {
        for (p, nn) in points.iter_mut().zip(&normals) {
            *p += *nn * n.sample(rng);
        }
    }
    if config.holes == 0 || points.is_empty() {
        return (points, normals, labels);
    }
    let holes: Vec<(Vec3, f32)> = (0..config.holes)
        .map(|_| {
            let c = points[rng.random_range(0..points.len())];
            (c, rng.random_range(0.004..0.010))
        })
        .collect();
    let keep: Vec<bool> = points
        .iter()
        .map(|p| holes.iter().all(|(c, r)| p.distance(*c) > *r))
        .collect();
    let filter = |v: Vec<Vec3>| -> Vec<Vec3> {
        v.into_iter()
            .zip(&keep)
            .filter(|(_, k)| **k)
            .map(|(x, _)| x)
            .collect()
    };
    let lab = labels
        .into_iter()
        .zip(&keep)
        .filter(|(_, k)| **k)
        .map(|(x, _)| x)
        .collect();
    (filter(points), filter(normals), lab)
}

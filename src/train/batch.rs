//! Training batches, built on the CPU from scans: surface points and normals grouped by part
//! and expressed in each part's deformed LCS, registered template vertices (for E_mano) in the
//! deformed LCS with their canonical targets, per-scan θ and bone lengths, and canonical-space
//! samples for the regularisers (E_O, E_IGR).

use glam::Vec3;
use rand::Rng;

use crate::Hand;
use crate::data::Scan;
use crate::geometry::bvh::Bvh;
use crate::skeleton::{NUM_PARTS, Skeleton, SkeletonError};
use crate::template::Template;

/// One part's points in a batch.
#[derive(Clone, Debug, Default)]
pub struct PartPoints {
    /// Surface points in the part's deformed LCS (m).
    pub x: Vec<[f32; 3]>,
    /// Their normals in the same LCS.
    pub normals: Vec<[f32; 3]>,
    /// Which scan of the batch each point comes from.
    pub scan: Vec<i32>,
    /// The LBS baseline's part scale for each point's scan (see [`crate::lbs::part_scale`]):
    /// canonical LCS coordinates are scaled by it before the DeformNet, so identity DeformNets
    /// are exactly the baseline.
    pub scale: Vec<[f32; 3]>,
    /// Registered template vertices in the deformed LCS.
    pub reg_x: Vec<[f32; 3]>,
    /// Their template positions in the canonical LCS, scaled by the part scale.
    pub reg_y: Vec<[f32; 3]>,
    /// Scan of each registered vertex.
    pub reg_scan: Vec<i32>,
}

/// A CPU-side batch.
#[derive(Clone, Debug)]
pub struct Batch {
    /// Per part.
    pub parts: Vec<PartPoints>,
    /// θ per part, per scan (rows of `theta_dim(p)`).
    pub theta: Vec<Vec<Vec<f32>>>,
    /// Bone lengths per scan (m).
    pub lengths: Vec<[f32; 20]>,
    /// Shape-code row of each scan.
    pub codes: Vec<i32>,
    /// Canonical-space samples for E_IGR.
    pub domain: Vec<[f32; 3]>,
    /// Those of them far from the surface (for E_O).
    pub off_surface: Vec<[f32; 3]>,
    /// What the sum of E_mano over the batch's correspondences is divided by: the
    /// registration's vertex count (its mean), which E_mano+'s ×k barycentric points keep, so
    /// that they weigh k× as Eq. 2's sum over points does (or their own count, the mean, with
    /// [`BatchSizes::dense_mean`]).
    pub mano_norm: usize,
}

/// Sizes of a batch.
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
pub struct BatchSizes {
    /// Surface points per scan.
    pub points: usize,
    /// Registered template vertices per scan.
    pub registration: usize,
    /// E_mano+ (`--dense-mano`): when above 0, the registration is upsampled through barycentric
    /// coordinates and `registration × dense_upsample` points on template faces (area-weighted)
    /// replace the vertices, each with the same barycentric mix of its canonical target.
    #[serde(default)]
    pub dense_upsample: usize,
    /// E_mano+ averaged over its points (the weight of E_mano) instead of summed like Eq. 2
    /// (`dense_upsample`× the weight).
    #[serde(default)]
    pub dense_mean: bool,
    /// Canonical-domain samples.
    pub domain: usize,
}

fn arr(v: Vec3) -> [f32; 3] {
    v.to_array()
}

/// `n` samples around `around` (a surface's points): every other one within ±8 mm of a random
/// one of them, the rest uniform in their bounding box grown by 2 cm.
pub fn domain_points(around: &[Vec3], n: usize, rng: &mut impl Rng) -> Vec<Vec3> {
    if around.is_empty() {
        return Vec::new();
    }
    let lo = around.iter().fold(Vec3::INFINITY, |a, &p| a.min(p)) - 0.02;
    let hi = around.iter().fold(Vec3::NEG_INFINITY, |a, &p| a.max(p)) + 0.02;
    (0..n)
        .map(|k| {
            if k % 2 == 0 {
                around[rng.random_range(0..around.len())]
                    + Vec3::new(
                        rng.random_range(-0.008..0.008),
                        rng.random_range(-0.008..0.008),
                        rng.random_range(-0.008..0.008),
                    )
            } else {
                Vec3::new(
                    rng.random_range(lo.x..hi.x),
                    rng.random_range(lo.y..hi.y),
                    rng.random_range(lo.z..hi.z),
                )
            }
        })
        .collect()
}

/// Canonical samples ([`domain_points`] around the template's vertices). Samples more than
/// 4 mm from the template surface count as off-surface.
pub fn domain_samples(
    template: &Template,
    bvh: &Bvh,
    n: usize,
    rng: &mut impl Rng,
) -> (Vec<[f32; 3]>, Vec<[f32; 3]>) {
    let all = domain_points(&template.geometry.positions, n, rng);
    let off = all
        .iter()
        .filter(|p| bvh.distance(**p) > 0.004)
        .map(|p| arr(*p))
        .collect();
    (all.into_iter().map(arr).collect(), off)
}

/// Builds a batch from scans (`codes[s]` is scan `s`'s shape-code row).
pub fn build(
    template: &Template,
    template_bvh: &Bvh,
    scans: &[Scan],
    codes: &[i32],
    sizes: BatchSizes,
    rng: &mut impl Rng,
) -> Result<Batch, SkeletonError> {
    let rest = &template.rest;
    let parts_of = template.dominant_parts();
    // Cumulative template face areas, for E_mano+ (only when every scan has the topology).
    let face_cdf: Option<Vec<f32>> = (sizes.dense_upsample > 0
        && !template.geometry.triangles.is_empty()
        && scans
            .iter()
            .all(|s| s.registration.len() == template.geometry.positions.len()))
    .then(|| {
        let mut total = 0.0;
        (0..template.geometry.triangles.len())
            .map(|t| {
                let [a, b, c] = template.geometry.corners(t);
                total += 0.5 * (b - a).cross(c - a).length() + 1e-12;
                total
            })
            .collect()
    });
    let mut parts: Vec<PartPoints> = vec![PartPoints::default(); NUM_PARTS];
    let mut theta = vec![Vec::new(); NUM_PARTS];
    let mut lengths = Vec::new();
    let mut mano_norm = 0;
    for (s, scan) in scans.iter().enumerate() {
        let skel = Skeleton::new(scan.keypoints, Hand::Right)?;
        let lcs = skel.all_lcs();
        for (p, rows) in theta.iter_mut().enumerate() {
            rows.push(skel.theta(p));
        }
        lengths.push(skel.bone_lengths());
        let to_lcs = |p: usize, v: Vec3| lcs[p].rotation.transpose() * (v - lcs[p].origin);
        let scales: Vec<Vec3> = (0..NUM_PARTS)
            .map(|p| crate::lbs::part_scale(p, rest, &skel))
            .collect();
        for _ in 0..sizes.points.min(scan.points.len()) {
            let i = rng.random_range(0..scan.points.len());
            let p = (scan.labels[i] as usize).min(NUM_PARTS - 1);
            let part = &mut parts[p];
            part.x.push(arr(to_lcs(p, scan.points[i])));
            part.normals
                .push(arr(lcs[p].rotation.transpose() * scan.normals[i]));
            part.scan.push(s as i32);
            part.scale.push(arr(scales[p]));
        }
        let n_reg = sizes.registration.min(scan.registration.len());
        mano_norm += n_reg;
        let mut push_reg = |p: usize, deformed: Vec3, canonical: Vec3| {
            let r = rest.lcs(p);
            let part = &mut parts[p];
            part.reg_x.push(arr(to_lcs(p, deformed)));
            part.reg_y.push(arr(
                scales[p] * (r.rotation.transpose() * (canonical - r.origin))
            ));
            part.reg_scan.push(s as i32);
        };
        if let Some(cdf) = face_cdf.as_deref() {
            // E_mano+: barycentric samples on the registration's faces.
            let tris = &template.geometry.triangles;
            for _ in 0..n_reg * sizes.dense_upsample {
                let u: f32 = rng.random_range(0.0..cdf[cdf.len() - 1]);
                let t = cdf.partition_point(|&c| c < u).min(tris.len() - 1);
                let (mut a, mut b): (f32, f32) = (rng.random(), rng.random());
                if a + b > 1.0 {
                    (a, b) = (1.0 - a, 1.0 - b);
                }
                let w = [1.0 - a - b, a, b];
                let tri = tris[t].map(|i| i as usize);
                let mix = |f: &dyn Fn(usize) -> Vec3| {
                    (0..3)
                        .map(|k| w[k] * f(tri[k]))
                        .fold(Vec3::ZERO, |acc, x| acc + x)
                };
                let major = (0..3).max_by(|&i, &j| w[i].total_cmp(&w[j])).unwrap_or(0);
                push_reg(
                    parts_of[tri[major]],
                    mix(&|v| scan.registration[v]),
                    mix(&|v| template.geometry.positions[v]),
                );
            }
        } else {
            for _ in 0..n_reg {
                let v = rng.random_range(0..scan.registration.len());
                push_reg(
                    parts_of[v],
                    scan.registration[v],
                    template.geometry.positions[v],
                );
            }
        }
    }
    if sizes.dense_mean {
        // The mean over every correspondence pushed.
        mano_norm = parts.iter().map(|p| p.reg_x.len()).sum();
    }
    let (domain, off_surface) = domain_samples(template, template_bvh, sizes.domain, rng);
    Ok(Batch {
        parts,
        theta,
        lengths,
        codes: codes.to_vec(),
        domain,
        off_surface,
        mano_norm,
    })
}

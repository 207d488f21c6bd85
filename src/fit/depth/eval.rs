//! The depth fit's benchmark: depth images rendered from held-out synthetic scans (unseen
//! identities in unseen poses), as one depth camera would see them, and the measures of a fit
//! to them. `tests/it/fit_depth.rs` and `phrit eval-fit-depth` share it.
//!
//! A view: the scan's ground-truth mesh turned by a uniformly random rotation and placed
//! 0.4-0.7 m in front of a 640×480 camera (f = 600 px, a RealSense-like depth camera) with
//! every keypoint inside the image; its depth rendered ([`crate::render::depth`]), Gaussian
//! noise of σ = `noise_mm` at 0.5 m growing with the square of the depth added, and the result
//! stored as whole millimetres, as a 16-bit depth PNG holds it.

use glam::Vec3;
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use rayon::prelude::*;
use serde::Serialize;

use crate::camera::pinhole::Camera;
use crate::camera::placement::ViewRange;
use crate::data::{Scan, ScanSource};
use crate::fit::depth::crop::{DepthImage, MM_SCALE};
use crate::fit::shared::cloud::Cloud;
use crate::fit::shared::visibility::visible_from;
use crate::geometry::TriMesh;
use crate::geometry::bvh::Bvh;
use crate::skeleton::NUM_KEYPOINTS;

/// One rendered depth view with its ground truth (camera coordinates, OpenCV axes, m).
#[derive(Clone, Debug)]
pub struct DepthView {
    /// The scan's id.
    pub name: String,
    /// The depth camera.
    pub camera: Camera,
    /// The depth image, noisy and in whole millimetres.
    pub depth: DepthImage,
    /// True keypoints.
    pub keypoints: [Vec3; NUM_KEYPOINTS],
    /// The true surface.
    pub mesh: TriMesh,
}

/// The benchmark's depth camera: 640×480, f = 600 px, principal point at the centre.
pub fn benchmark_camera() -> Camera {
    Camera::new(600.0, 600.0, 320.0, 240.0, 640, 480)
        .unwrap_or_else(|_| unreachable!("the benchmark camera is valid"))
}

/// The depth view of `scan` (which must carry its mesh), placed from `seed`.
pub fn depth_view(scan: &Scan, noise_mm: f32, seed: u64) -> Option<DepthView> {
    let mesh = scan.mesh.as_ref()?;
    let camera = benchmark_camera();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let range = ViewRange {
        depth: 0.4..0.7,
        across: 0.4..0.6,
    };
    let placement = camera.place_in_view(&scan.keypoints, &range, &mut rng)?;
    let keypoints = scan.keypoints.map(|p| placement.apply(p));
    let mesh = TriMesh {
        positions: mesh.positions.iter().map(|&p| placement.apply(p)).collect(),
        triangles: mesh.triangles.clone(),
    };
    let mut depth = crate::render::depth::depth_image(&[&mesh], &camera);
    let noise = Normal::new(0.0f32, noise_mm.max(0.0) * 1e-3)
        .unwrap_or_else(|_| unreachable!("a non-negative σ is valid"));
    for z in depth.metres.iter_mut().filter(|z| **z > 0.0) {
        let noisy = *z + noise.sample(&mut rng) * (*z / 0.5).powi(2);
        *z = (noisy / MM_SCALE).round().max(1.0) * MM_SCALE;
    }
    depth.scale = MM_SCALE;
    Some(DepthView {
        name: scan.meta.id.clone(),
        camera,
        depth,
        keypoints,
        mesh,
    })
}

/// The placement seed of scan `index`'s view in a benchmark run from `seed`.
pub fn view_seed(seed: u64, index: usize) -> u64 {
    seed.wrapping_mul(0x9e37_79b9).wrapping_add(index as u64)
}

/// Depth views of the scans `indices` of `source`, each placed from [`view_seed`].
pub fn depth_views(
    source: &(dyn ScanSource + Sync),
    indices: &[usize],
    noise_mm: f32,
    seed: u64,
) -> Result<Vec<DepthView>, crate::data::DataError> {
    indices
        .par_iter()
        .map(|&i| {
            let scan = source.load(i)?;
            Ok(depth_view(&scan, noise_mm, view_seed(seed, i)))
        })
        .collect::<Result<Vec<_>, _>>()
        .map(|v| v.into_iter().flatten().collect())
}

/// How well a fit matches one depth view (mm).
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct DepthScores {
    /// Mean distance of the true keypoints to the fitted ones (no alignment).
    pub keypoint_error_mm: f32,
    /// Fitted vertices the camera sees → the true surface.
    pub v2s_seen_fit_to_truth_mm: f32,
    /// True vertices the camera sees → the fitted surface.
    pub v2s_seen_truth_to_fit_mm: f32,
    /// The depth image's points (noisy) → the fitted surface.
    pub v2s_depth_to_fit_mm: f32,
}

impl DepthScores {
    /// The visible-surface V2S: the mean of both directions, noise free.
    pub fn v2s_seen_mm(&self) -> f32 {
        0.5 * (self.v2s_seen_fit_to_truth_mm + self.v2s_seen_truth_to_fit_mm)
    }
}

/// The vertices of `mesh` the camera at the origin sees.
fn seen(mesh: &TriMesh, bvh: &Bvh) -> Vec<Vec3> {
    let normals = mesh.vertex_normals();
    let v = visible_from(&mesh.positions, &normals, bvh, Vec3::ZERO);
    mesh.positions
        .iter()
        .zip(&v)
        .filter(|(_, s)| **s)
        .map(|(p, _)| *p)
        .collect()
}

fn mean_distance(points: &[Vec3], to: &Bvh) -> f32 {
    points.par_iter().map(|p| to.distance(*p)).sum::<f32>() / points.len().max(1) as f32 * 1e3
}

/// Scores a fitted mesh and keypoints (camera coordinates) against `view`; `cloud` is the
/// depth image's hand points the fit saw.
pub fn score_view(
    fitted: &TriMesh,
    keypoints: &[Vec3; NUM_KEYPOINTS],
    view: &DepthView,
    cloud: &Cloud,
) -> DepthScores {
    let fit_bvh = Bvh::new(fitted.clone());
    let truth_bvh = Bvh::new(view.mesh.clone());
    DepthScores {
        keypoint_error_mm: keypoints
            .iter()
            .zip(&view.keypoints)
            .map(|(a, b)| a.distance(*b))
            .sum::<f32>()
            / NUM_KEYPOINTS as f32
            * 1e3,
        v2s_seen_fit_to_truth_mm: mean_distance(&seen(fitted, &fit_bvh), &truth_bvh),
        v2s_seen_truth_to_fit_mm: mean_distance(&seen(&view.mesh, &truth_bvh), &fit_bvh),
        v2s_depth_to_fit_mm: mean_distance(&cloud.points, &fit_bvh),
    }
}

//! Dataset statistics: the quantitative floor that makes the synthetic set worth learning from
//! (the LBS baseline's error against the ground truth, and the template's distance from the
//! canonical ground truth).

use rand::SeedableRng;
use serde::Serialize;

use super::{DataError, Scan, ScanSource};
use crate::geometry::TriMesh;
use crate::geometry::bvh::Bvh;
use crate::skeleton::Skeleton;
use crate::template::Template;
use crate::{Hand, lbs, mesh, metrics};

/// The statistics `phrit data stats` reports.
#[derive(Clone, Debug, Serialize)]
pub struct DatasetStats {
    /// Scans measured.
    pub scans: usize,
    /// Of which flexed.
    pub flexed_scans: usize,
    /// Mean V2S (scan points → LBS surface posed from the scan's keypoints) over flexed scans, mm.
    pub lbs_v2s_mm_flexed: f32,
    /// The same over all scans, mm.
    pub lbs_v2s_mm_all: f32,
    /// The same over neutral (pose 0) scans, mm: the identity-shape part of the error.
    pub lbs_v2s_mm_neutral: f32,
    /// Mean V2S from the canonical ground truth (mean identity) to the template surface, mm.
    pub template_v2s_mm_canonical: f32,
    /// Fewest surface points in a scan.
    pub min_points: usize,
}

/// Mean V2S (mm) from a scan's points to the LBS baseline posed from its keypoints.
pub fn lbs_v2s_mm(template: &Template, scan: &Scan) -> Result<f32, DataError> {
    let skel = Skeleton::new(scan.keypoints, Hand::Right)
        .map_err(|e| DataError::format(&scan.meta.id, format!("keypoints: {e}")))?;
    let posed = mesh::geometry_view(template, &lbs::pose_geometry(template, &skel), Hand::Right);
    Ok(metrics::v2s(&scan.points, &Bvh::new(posed)) * 1e3)
}

/// Mean V2S (mm) from `samples` points on the canonical ground truth to the template surface.
pub fn template_v2s_mm(template: &Template, canonical: &TriMesh, samples: usize) -> f32 {
    let labels = vec![0u8; canonical.positions.len()];
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let (pts, _, _) = super::synth::sample_surface(canonical, &labels, samples, &mut rng);
    metrics::v2s(&pts, &Bvh::new(template.geometry.clone())) * 1e3
}

/// Computes the statistics over at most `max_scans` scans of `source` (evenly spread).
pub fn dataset_stats(
    template: &Template,
    source: &dyn ScanSource,
    canonical: &TriMesh,
    max_scans: Option<usize>,
) -> Result<DatasetStats, DataError> {
    let n = source.metas().len();
    let take = max_scans.unwrap_or(n).min(n).max(1);
    let mut flexed = Vec::new();
    let mut all = Vec::new();
    let mut neutral = Vec::new();
    let mut min_points = usize::MAX;
    for k in 0..take.min(n) {
        let index = k * n / take;
        let scan = source.load(index)?;
        let d = lbs_v2s_mm(template, &scan)?;
        min_points = min_points.min(scan.points.len());
        all.push(d);
        if scan.meta.flexed {
            flexed.push(d);
        }
        if scan.meta.pose == 0 {
            neutral.push(d);
        }
    }
    let mean = |v: &[f32]| {
        if v.is_empty() {
            f32::NAN
        } else {
            v.iter().sum::<f32>() / v.len() as f32
        }
    };
    Ok(DatasetStats {
        scans: all.len(),
        flexed_scans: flexed.len(),
        lbs_v2s_mm_flexed: mean(&flexed),
        lbs_v2s_mm_all: mean(&all),
        lbs_v2s_mm_neutral: mean(&neutral),
        template_v2s_mm_canonical: template_v2s_mm(template, canonical, 200_000),
        min_points: if all.is_empty() { 0 } else { min_points },
    })
}

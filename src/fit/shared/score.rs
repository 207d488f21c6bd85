//! Scores of a finished fit: distances between the fitted mesh and its scan, and warnings
//! for a fit that may not be trustworthy.

use glam::Vec3;
use rayon::prelude::*;
use serde::Serialize;

use crate::fit::shared::cloud::Cloud;
use crate::fit::shared::report::FitResult;
use crate::fit::shared::visibility::visible_from;
use crate::geometry::TriMesh;
use crate::geometry::bvh::Bvh;

/// Distances between a fitted mesh and the scan it was fitted to (mm).
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct FitScores {
    /// Fitted vertices → nearest scan point.
    pub v2v_fit_to_scan_mm: f32,
    /// Fitted vertices → scan surface (the scan mesh, or the nearest point's tangent plane
    /// for a point cloud).
    pub v2s_fit_to_scan_mm: f32,
    /// Scan points → nearest fitted vertex.
    pub v2v_scan_to_fit_mm: f32,
    /// Scan points → fitted surface.
    pub v2s_scan_to_fit_mm: f32,
    /// Fraction of scan points within 5 mm of the fitted surface.
    pub inliers: f32,
}

/// Scores a fitted mesh (world space) against `cloud`.
pub fn score(fitted: &TriMesh, cloud: &Cloud) -> FitScores {
    score_from(fitted, cloud, None)
}

/// Scores a fitted mesh against `cloud`; for a cloud seen from `viewpoint` only, the fit →
/// scan distances are over the fitted vertices seen from there
/// ([`crate::fit::shared::visibility::visible_from`]).
pub fn score_from(fitted: &TriMesh, cloud: &Cloud, viewpoint: Option<Vec3>) -> FitScores {
    let bvh = Bvh::new(fitted.clone());
    let seen: Vec<Vec3> = match viewpoint {
        Some(eye) => {
            let normals = fitted.vertex_normals();
            let v = visible_from(&fitted.positions, &normals, &bvh, eye);
            fitted
                .positions
                .iter()
                .zip(&v)
                .filter(|(_, s)| **s)
                .map(|(p, _)| *p)
                .collect()
        }
        None => fitted.positions.clone(),
    };
    let n_fit = seen.len().max(1) as f32;
    let n_scan = cloud.points.len().max(1) as f32;
    let v2v_fit: f32 = seen
        .par_iter()
        .map(|p| cloud.nearest(*p).1.sqrt())
        .sum::<f32>()
        / n_fit;
    let v2s_fit: f32 = match &cloud.mesh {
        Some(m) => {
            let bvh = Bvh::new(m.clone());
            seen.par_iter().map(|p| bvh.distance(*p)).sum::<f32>() / n_fit
        }
        None => {
            seen.par_iter()
                .map(|p| {
                    let (j, _) = cloud.nearest(*p);
                    (*p - cloud.points[j]).dot(cloud.normals[j]).abs()
                })
                .sum::<f32>()
                / n_fit
        }
    };
    let points = Bvh::over_points(&fitted.positions);
    let s2f: Vec<f32> = cloud.points.par_iter().map(|p| bvh.distance(*p)).collect();
    let v2v_scan: f32 = cloud
        .points
        .par_iter()
        .map(|p| points.distance(*p))
        .sum::<f32>()
        / n_scan;
    FitScores {
        v2v_fit_to_scan_mm: v2v_fit * 1e3,
        v2s_fit_to_scan_mm: v2s_fit * 1e3,
        v2v_scan_to_fit_mm: v2v_scan * 1e3,
        v2s_scan_to_fit_mm: s2f.iter().sum::<f32>() / n_scan * 1e3,
        inliers: s2f.iter().filter(|&&d| d < 5e-3).count() as f32 / n_scan,
    }
}

/// Warnings for a fit that may not be trustworthy (empty when it looks fine).
pub fn confidence_warnings(scores: &FitScores, result: &FitResult) -> Vec<String> {
    let mut w = Vec::new();
    if scores.inliers < 0.8 {
        w.push(format!(
            "low confidence: only {:.0}% of the scan lies within 5 mm of the fitted hand \
             (is it a hand? try --keypoints or --hand)",
            scores.inliers * 100.0
        ));
    }
    if scores.v2s_scan_to_fit_mm > 4.0 {
        w.push(format!(
            "low confidence: the scan is {:.1} mm from the fitted surface on average",
            scores.v2s_scan_to_fit_mm
        ));
    }
    if result.timed_out {
        w.push("the time limit stopped the fit before it finished".into());
    }
    w
}

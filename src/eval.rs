//! Evaluation (§4): reconstructions of held-out scans scored with IoU, Chamfer-L1, normal
//! consistency and V2V/V2S in both directions, for PHRIT and the LBS baseline, in two settings:
//! (a) skeleton only, γ the mean training code; (b) γ fitted on each identity's neutral scan,
//! then tested on its other poses.

use burn::module::Param;
use burn::optim::{AdamConfig, GradientsParams};
use burn::tensor::Device;
use rand::SeedableRng;
use serde::Serialize;

use crate::data::{DataError, Scan, ScanMeta, ScanSource, Split};
use crate::geometry::TriMesh;
use crate::geometry::bvh::Bvh;
use crate::metrics;
use crate::model::Phrit;
use crate::model::infer::{Canonical, pose};
use crate::model::losses::LossWeights;
use crate::skeleton::Skeleton;
use crate::template::Template;
use crate::train::batch::{BatchSizes, build};
use crate::train::objective;
use crate::{Hand, lbs, mesh};

/// The scores of one method in one setting, averaged over scans (distances in mm).
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct Scores {
    /// Volumetric IoU.
    pub iou: f32,
    /// Chamfer-L1 (mm).
    pub chamfer_l1_mm: f32,
    /// Normal consistency.
    pub normal_consistency: f32,
    /// Reconstruction vertices → nearest scan vertex (mm).
    pub v2v_recon_to_scan_mm: f32,
    /// Reconstruction vertices → scan surface (mm).
    pub v2s_recon_to_scan_mm: f32,
    /// Scan points → nearest reconstruction vertex (mm).
    pub v2v_scan_to_recon_mm: f32,
    /// Scan points → reconstruction surface (mm).
    pub v2s_scan_to_recon_mm: f32,
    /// Scans scored.
    pub scans: usize,
}

/// The scans of `split` other than the neutral ones, at most `max_scans` of them, evenly
/// spread (indices into `metas`).
pub fn held_out(metas: &[ScanMeta], split: Split, max_scans: Option<usize>) -> Vec<usize> {
    let chosen: Vec<usize> = (0..metas.len())
        .filter(|&i| metas[i].split == split && metas[i].pose != 0)
        .collect();
    let take = max_scans.unwrap_or(chosen.len()).min(chosen.len());
    (0..take)
        .map(|k| chosen[k * chosen.len() / take.max(1)])
        .collect()
}

/// Scores one reconstruction against one scan (which must carry its ground-truth mesh).
pub fn score(recon: &TriMesh, scan: &Scan, iou_samples: usize) -> Result<Scores, DataError> {
    let gt = scan.mesh.as_ref().ok_or_else(|| {
        DataError::format(
            &scan.meta.id,
            "the scan has no ground-truth mesh to score against",
        )
    })?;
    let (rb, gb) = (Bvh::new(recon.clone()), Bvh::new(gt.clone()));
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
    let zeros = vec![0u8; recon.positions.len()];
    let (rp, rn, _) = crate::data::synth::sample_surface(recon, &zeros, 20_000, &mut rng);
    let zeros = vec![0u8; gt.positions.len()];
    let (gp, gn, _) = crate::data::synth::sample_surface(gt, &zeros, 20_000, &mut rng);
    let samples = metrics::box_samples(&rb, &gb, iou_samples);
    Ok(Scores {
        iou: metrics::iou(&rb, &gb, &samples),
        chamfer_l1_mm: metrics::chamfer_l1(&rp, &rb, &gp, &gb) * 1e3,
        normal_consistency: metrics::normal_consistency(&rp, &rn, &rb, &gp, &gn, &gb),
        v2v_recon_to_scan_mm: metrics::v2s(&recon.positions, &Bvh::over_points(&gt.positions))
            * 1e3,
        v2s_recon_to_scan_mm: metrics::v2s(&recon.positions, &gb) * 1e3,
        v2v_scan_to_recon_mm: metrics::v2s(&scan.points, &Bvh::over_points(&recon.positions)) * 1e3,
        v2s_scan_to_recon_mm: metrics::v2s(&scan.points, &rb) * 1e3,
        scans: 1,
    })
}

fn mean(all: &[Scores]) -> Scores {
    let n = all.len().max(1) as f32;
    let avg = |f: fn(&Scores) -> f32| all.iter().map(f).sum::<f32>() / n;
    Scores {
        iou: avg(|s| s.iou),
        chamfer_l1_mm: avg(|s| s.chamfer_l1_mm),
        normal_consistency: avg(|s| s.normal_consistency),
        v2v_recon_to_scan_mm: avg(|s| s.v2v_recon_to_scan_mm),
        v2s_recon_to_scan_mm: avg(|s| s.v2s_recon_to_scan_mm),
        v2v_scan_to_recon_mm: avg(|s| s.v2v_scan_to_recon_mm),
        v2s_scan_to_recon_mm: avg(|s| s.v2s_scan_to_recon_mm),
        scans: all.len(),
    }
}

/// Fits γ to a scan with the model frozen (auto-decoding): Adam on γ alone, under the
/// scan-dependent terms of the objective, from the mean code.
pub fn fit_gamma(
    model: &Phrit,
    template: &Template,
    scan: &Scan,
    steps: usize,
    device: &Device,
) -> Vec<f32> {
    let mut m = model.clone();
    m.codes = Param::from_tensor(model.codes.val().mean_dim(0).detach());
    let id = m.codes.id;
    let bvh = Bvh::new(template.geometry.clone());
    let weights = LossWeights::new().with_regu(1e-4);
    let sizes = BatchSizes {
        points: 2048,
        registration: 0,
        dense_upsample: 0,
        dense_mean: false,
        domain: 0,
    };
    let mut optim = AdamConfig::new().init();
    let scans = [scan.clone()];
    for step in 0..steps {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(step as u64);
        let Ok(batch) = build(template, &bvh, &scans, &[0], sizes, &mut rng) else {
            break;
        };
        let (loss, _) = objective(&m, template, &batch, &weights, device);
        let mut grads = loss.backward();
        let g = GradientsParams::from_params(&mut grads, &m, &[id]);
        m = optim.step(1e-2, m, g);
    }
    m.codes
        .val()
        .into_data()
        .try_to_vec::<f32>()
        .unwrap_or_default()
}

/// The mean of the model's training shape codes (γ in setting (a)).
pub fn mean_code(model: &Phrit) -> Vec<f32> {
    model
        .codes
        .val()
        .mean_dim(0)
        .into_data()
        .try_to_vec::<f32>()
        .unwrap_or_default()
}

/// The evaluation report: per setting, per method.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    /// Setting (a): skeleton only, mean γ.
    pub skeleton_only: Methods,
    /// Setting (b): γ fitted on the neutral scan.
    pub fitted_shape: Methods,
}

/// Scores per method.
#[derive(Clone, Debug, Serialize)]
pub struct Methods {
    /// PHRIT.
    pub phrit: Scores,
    /// The LBS baseline (the same in both settings: it has no shape code).
    pub lbs: Scores,
}

/// Which scans an evaluation scores, and how.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EvalConfig {
    /// The split whose scans are scored (the neutral poses left out).
    pub split: Split,
    /// Marching-cubes resolution of the canonical mesh.
    pub resolution: usize,
    /// Gradient steps of the fitted-shape setting's γ fit.
    pub fit_steps: usize,
    /// At most this many scans, evenly spread (`None`: all).
    pub max_scans: Option<usize>,
}

/// Evaluates `model` (on an autodiff device, for fitting γ) on the scans of `source` that
/// `config` picks.
pub fn evaluate(
    model: &Phrit,
    template: &Template,
    source: &dyn ScanSource,
    config: &EvalConfig,
    device: &Device,
) -> Result<Report, DataError> {
    let EvalConfig {
        split,
        resolution,
        fit_steps,
        max_scans,
    } = *config;
    let canonical = Canonical::extract(model, template, resolution, device);
    let metas = source.metas();
    let chosen = held_out(metas, split, max_scans);
    let mean_code = mean_code(model);
    let mut fitted: std::collections::HashMap<usize, Vec<f32>> = Default::default();
    let (mut a, mut b, mut l) = (Vec::new(), Vec::new(), Vec::new());
    for &i in &chosen {
        let scan = source.load(i)?;
        let skel = Skeleton::new(scan.keypoints, Hand::Right)
            .map_err(|e| DataError::format(&scan.meta.id, format!("keypoints: {e}")))?;
        let recon = |gamma: &[f32]| TriMesh {
            positions: pose(model, template, &canonical, &skel, gamma, device),
            triangles: canonical.mesh.triangles.clone(),
        };
        a.push(score(&recon(&mean_code), &scan, 20_000)?);
        let code = match fitted.entry(scan.meta.identity) {
            std::collections::hash_map::Entry::Occupied(e) => e.into_mut(),
            std::collections::hash_map::Entry::Vacant(e) => {
                let neutral = metas
                    .iter()
                    .position(|m| m.identity == scan.meta.identity && m.pose == 0)
                    .ok_or_else(|| {
                        DataError::format(&scan.meta.id, "the identity has no neutral scan")
                    })?;
                e.insert(fit_gamma(
                    model,
                    template,
                    &source.load(neutral)?,
                    fit_steps,
                    device,
                ))
            }
        };
        b.push(score(&recon(code), &scan, 20_000)?);
        let lbs_mesh =
            mesh::geometry_view(template, &lbs::pose_geometry(template, &skel), Hand::Right);
        l.push(score(&lbs_mesh, &scan, 20_000)?);
    }
    let lbs = mean(&l);
    Ok(Report {
        skeleton_only: Methods {
            phrit: mean(&a),
            lbs,
        },
        fitted_shape: Methods {
            phrit: mean(&b),
            lbs,
        },
    })
}

//! The test-time optimisation of the canonical SDF for one hand: RefNet fine-tuned on the
//! scans carried into canonical space ([`super::pullback`]) under the paper's terms restricted
//! to this hand, E_SDF (Eq. 3) and E_norm (Eq. 4) on the scan points, E_IGR (Eq. 9) and E_O
//! (Eq. 8) on canonical samples, plus one term of ours, E_keep: where no scan point comes
//! near (holes, the wrist's cut, the far side of a one-sided scan), the SDF stays the trained
//! model's.

use burn::module::Module;
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::tensor::{Device, Tensor};
use glam::Vec3;
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use rand::Rng;
use rand::SeedableRng;
use serde::{Deserialize, Serialize};

use super::pullback::CanonicalPoints;
use crate::model::RefNet;
use crate::model::losses::{distances, loss_igr, loss_off_surface};
use crate::train::step::scalar;

/// Settings of the refinement.
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct RefineConfig {
    /// Adam steps.
    pub steps: usize,
    /// Learning rate (halved at half the steps, and again at three quarters).
    pub lr: f64,
    /// Scan points per step.
    pub points: usize,
    /// Canonical samples per step (for E_IGR, E_O, E_keep).
    pub domain: usize,
    /// Samples farther than this from every scan point keep the trained SDF (m).
    pub keep_beyond_m: f32,
    /// Weight of E_SDF (per mm).
    pub w_sdf: f64,
    /// Weight of E_norm.
    pub w_norm: f64,
    /// Weight of E_IGR.
    pub w_igr: f64,
    /// Weight of E_O.
    pub w_off: f64,
    /// Weight of E_keep (per mm).
    pub w_keep: f64,
    /// Seed of the draws.
    pub seed: u64,
}

impl Default for RefineConfig {
    fn default() -> Self {
        RefineConfig {
            steps: 150,
            lr: 5e-4,
            points: 2048,
            domain: 1024,
            keep_beyond_m: 0.006,
            w_sdf: 0.1,
            w_norm: 1.0,
            w_igr: 1.0,
            w_off: 0.1,
            w_keep: 0.1,
            seed: 0,
        }
    }
}

impl RefineConfig {
    /// The learning rate at `step`.
    pub fn lr_at(&self, step: usize) -> f64 {
        let f = step as f64 / self.steps.max(1) as f64;
        self.lr
            * if f >= 0.75 {
                0.25
            } else if f >= 0.5 {
                0.5
            } else {
                1.0
            }
    }
}

/// The loss terms of one refinement step.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize)]
pub struct RefineLosses {
    /// E_SDF (mm).
    pub sdf: f32,
    /// E_norm.
    pub norm: f32,
    /// E_IGR.
    pub igr: f32,
    /// E_O.
    pub off_surface: f32,
    /// E_keep (mm).
    pub keep: f32,
    /// The weighted total.
    pub total: f32,
}

/// Canonical samples with what the refinement knows about each: half within 8 mm of the
/// scan points, half uniform in their bounding box grown by 2 cm; the trained SDF there, and
/// whether each is far from every scan point (E_keep, E_O).
pub struct Domain {
    points: Vec<Vec3>,
    trained_sdf: Vec<f32>,
    far: Vec<bool>,
}

impl Domain {
    /// `n` samples around `scan` (canonical points), with `trained_sdf` evaluating the model's
    /// own RefNet.
    pub fn sample(
        scan: &[Vec3],
        n: usize,
        keep_beyond_m: f32,
        seed: u64,
        trained_sdf: &dyn Fn(&[Vec3]) -> Vec<f32>,
    ) -> Domain {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed ^ 0xD0_3A1);
        let points = crate::train::batch::domain_points(scan, n, &mut rng);
        let flat: Vec<[f32; 3]> = scan.iter().map(|p| p.to_array()).collect();
        let tree = ImmutableKdTree::<f32, 3>::new_from_slice(&flat).ok();
        let far = points
            .iter()
            .map(|p| {
                tree.as_ref().is_none_or(|t| {
                    let d2 = t
                        .query(&p.to_array())
                        .nearest_one::<SquaredEuclidean<f32>>()
                        .execute()
                        .distance;
                    d2 > keep_beyond_m * keep_beyond_m
                })
            })
            .collect();
        Domain {
            trained_sdf: trained_sdf(&points),
            points,
            far,
        }
    }
}

fn tensor3(rows: &[Vec3], device: &Device) -> Tensor<2> {
    let flat: Vec<f32> = rows.iter().flat_map(|p| p.to_array()).collect();
    Tensor::<1>::from_floats(flat.as_slice(), device).reshape([rows.len(), 3])
}

/// One refinement objective on a draw of scan points and domain samples.
fn objective(
    net: &RefNet,
    scan: &CanonicalPoints,
    domain: &Domain,
    config: &RefineConfig,
    rng: &mut impl Rng,
    device: &Device,
) -> (Tensor<1>, RefineLosses) {
    let unit = 1000.0; // distance-valued terms in mm, as the trainer's default
    let n = config.points.min(scan.len()).max(1);
    let picks: Vec<usize> = (0..n).map(|_| rng.random_range(0..scan.len())).collect();
    let p = tensor3(
        &picks.iter().map(|&i| scan.points[i]).collect::<Vec<_>>(),
        device,
    );
    let normals = tensor3(
        &picks.iter().map(|&i| scan.normals[i]).collect::<Vec<_>>(),
        device,
    );
    let m_flat: Vec<f32> = picks.iter().flat_map(|&i| scan.to_deformed[i]).collect();
    let m = Tensor::<1>::from_floats(m_flat.as_slice(), device).reshape([n, 3, 3]);
    let (sdf, grad_p) = net.forward_with_gradient(p);
    let grad_x = m.matmul(grad_p.reshape([n, 3, 1])).reshape([n, 3]);
    let e_sdf = sdf.abs().mean() * unit;
    let e_norm = distances(grad_x, normals).mean();

    let k = config.domain.min(domain.points.len()).max(1);
    let draws: Vec<usize> = (0..k)
        .map(|_| rng.random_range(0..domain.points.len()))
        .collect();
    let d = tensor3(
        &draws.iter().map(|&i| domain.points[i]).collect::<Vec<_>>(),
        device,
    );
    let (f_d, grad_d) = net.forward_with_gradient(d);
    let e_igr = loss_igr(grad_d);
    let far: Vec<i32> = draws
        .iter()
        .enumerate()
        .filter(|(_, i)| domain.far[**i])
        .map(|(j, _)| j as i32)
        .collect();
    let (e_keep, e_off) = if far.is_empty() {
        (Tensor::zeros([1], device), Tensor::zeros([1], device))
    } else {
        let idx = Tensor::<1, burn::tensor::Int>::from_ints(far.as_slice(), device);
        let f_far = f_d.select(0, idx);
        let trained: Vec<f32> = draws
            .iter()
            .filter(|i| domain.far[**i])
            .map(|&i| domain.trained_sdf[i])
            .collect();
        let t = Tensor::<1>::from_floats(trained.as_slice(), device).reshape([far.len(), 1]);
        (
            (f_far.clone() - t).abs().mean() * unit,
            loss_off_surface(f_far, 1000.0),
        )
    };
    let total = e_sdf.clone() * config.w_sdf
        + e_norm.clone() * config.w_norm
        + e_igr.clone() * config.w_igr
        + e_off.clone() * config.w_off
        + e_keep.clone() * config.w_keep;
    let losses = RefineLosses {
        sdf: scalar(&e_sdf),
        norm: scalar(&e_norm),
        igr: scalar(&e_igr),
        off_surface: scalar(&e_off),
        keep: scalar(&e_keep),
        total: scalar(&total),
    };
    (total, losses)
}

/// Where a refinement stands: the network, its optimiser and the steps done, so that a run
/// can be checkpointed and resumed.
pub struct Refinement {
    /// RefNet being refined (on an autodiff device).
    pub net: RefNet,
    /// Adam's state.
    pub optim: ModuleOptimizer,
    /// Steps done.
    pub step: usize,
}

impl Refinement {
    /// Starts from the trained `net` (on an autodiff device).
    pub fn new(net: RefNet) -> Refinement {
        Refinement {
            net,
            optim: AdamConfig::new().init(),
            step: 0,
        }
    }

    /// Runs steps up to `until` (at most `config.steps`), calling `progress` after each with
    /// the step and its losses; a `false` from it stops early. Step `s` draws from a seed of
    /// its own, so a resumed run takes the draws an uninterrupted one would.
    pub fn run(
        &mut self,
        scan: &CanonicalPoints,
        domain: &Domain,
        config: &RefineConfig,
        until: usize,
        device: &Device,
        progress: &mut dyn FnMut(usize, &RefineLosses) -> bool,
    ) -> Option<RefineLosses> {
        let mut last = None;
        while self.step < until.min(config.steps) && !scan.is_empty() {
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(
                config.seed ^ (self.step as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15),
            );
            let (loss, values) = objective(&self.net, scan, domain, config, &mut rng, device);
            let grads = GradientsParams::from_grads(loss.backward(), &self.net);
            let net = self.net.clone();
            self.net = self.optim.step(config.lr_at(self.step), net, grads);
            self.step += 1;
            last = Some(values);
            if !progress(self.step, &values) {
                break;
            }
        }
        last
    }

    /// The refined network for inference.
    pub fn inference(&self) -> RefNet {
        self.net.valid()
    }
}

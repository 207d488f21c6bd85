//! Fitting the hand model to a point cloud or scan (the paper's reconstruction task, Table 3):
//! the keypoints, through a low-dimensional bone-length-preserving parameterisation
//! ([`params`]), and the shape code γ are optimised by gradient descent through the
//! differentiable model ([`surface`]) under a bidirectional point-to-surface distance, normal
//! agreement, joint-limit, bone-length and ‖γ − γ̄‖ terms. Robust (Huber) distances and
//! trimming make it tolerate noise, holes and outliers; iterations and time are bounded.
//!
//! Without given keypoints the hand's orientation and scale come from the cloud's principal
//! axes, and several pose and orientation hypotheses are tried on the cheap LBS surface first.

pub mod cloud;
pub mod params;
pub mod surface;

use std::time::{Duration, Instant};

use glam::{Mat3, Vec3};
use rand::SeedableRng;
use rand::seq::SliceRandom;
use rayon::prelude::*;
use serde::Serialize;

use crate::data::DataError;
use crate::engine::EngineError;
use crate::geometry::TriMesh;
use crate::geometry::bvh::Bvh;
use crate::hand::Hand;
use crate::model::infer::barycentric;
use crate::skeleton::kinematics::{Articulation, NamedPose};
use crate::skeleton::limits::ranges;
use crate::skeleton::{Finger, NUM_KEYPOINTS, Skeleton, SkeletonError};
pub use cloud::Cloud;
use params::{DIM, Parameterisation, Params};
pub use surface::DiffSurface;
use surface::Features;

/// Errors of fitting.
#[derive(Debug, thiserror::Error)]
pub enum FitError {
    /// The scan (or other input) cannot be fitted.
    #[error("{name}: {problem}")]
    Input {
        /// The file or input.
        name: String,
        /// What is wrong with it.
        problem: String,
    },
    /// A file could not be read.
    #[error(transparent)]
    Data(#[from] DataError),
    /// Initial keypoints are not a valid hand.
    #[error("initial keypoints: {0}")]
    Skeleton(#[from] SkeletonError),
    /// The model could not be used.
    #[error(transparent)]
    Engine(#[from] EngineError),
    /// The caller cancelled the fit.
    #[error("the fit was cancelled")]
    Cancelled,
}

/// Settings of a fit.
#[derive(Clone, Debug)]
pub struct FitOptions {
    /// Which hand the scan shows.
    pub hand: Hand,
    /// Initial keypoints (world, mediapipe order), if known.
    pub keypoints: Option<[Vec3; NUM_KEYPOINTS]>,
    /// Gradient steps of the main fit.
    pub iterations: usize,
    /// Gradient steps per orientation/pose hypothesis (without keypoints).
    pub hypothesis_iterations: usize,
    /// Wall-clock bound of the whole fit.
    pub time_limit: Duration,
    /// Scan points sampled per step for the scan → model term.
    pub samples: usize,
    /// Fraction of the worst scan → model residuals dropped (outliers).
    pub trim: f32,
    /// Fraction of the worst model → scan residuals dropped (holes).
    pub trim_model: f32,
    /// Huber threshold (mm).
    pub huber_mm: f32,
    /// Whether γ is optimised (PHRIT only).
    pub fit_shape: bool,
    /// Random seed (sampling).
    pub seed: u64,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            hand: Hand::Right,
            keypoints: None,
            iterations: 150,
            hypothesis_iterations: 30,
            time_limit: Duration::from_secs(300),
            samples: 2000,
            trim: 0.0,
            trim_model: 0.2,
            huber_mm: 2.0,
            fit_shape: true,
            seed: 1,
        }
    }
}

/// Term weights (distances in mm).
const W_NORMAL: f32 = 4.0;
const W_LIMITS: f32 = 20.0;
const W_LENGTHS: f32 = 2.0;
const W_SHAPE: f32 = 0.5;
/// Model → scan pairs farther than this are ignored (mm).
const MAX_PAIR_MM: f32 = 30.0;

/// The energy terms at one step.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct Terms {
    /// Mean robust scan → model distance (Huber, mm²-like).
    pub scan_to_model: f32,
    /// Mean robust model → scan distance.
    pub model_to_scan: f32,
    /// Normal disagreement, weighted.
    pub normal: f32,
    /// Joint-limit prior, weighted.
    pub limits: f32,
    /// Bone-length prior, weighted.
    pub lengths: f32,
    /// ‖γ − γ̄‖² prior, weighted.
    pub shape: f32,
}

impl Terms {
    /// The total energy.
    pub fn total(&self) -> f32 {
        self.scan_to_model
            + self.model_to_scan
            + self.normal
            + self.limits
            + self.lengths
            + self.shape
    }
    /// The data terms only.
    pub fn data(&self) -> f32 {
        self.scan_to_model + self.model_to_scan + self.normal
    }
}

/// What the progress callback sees.
#[derive(Clone, Debug)]
pub struct Progress {
    /// `hypotheses` or `fit`.
    pub stage: &'static str,
    /// Step within the stage.
    pub step: usize,
    /// Steps of the stage.
    pub steps: usize,
    /// Current energy.
    pub terms: Terms,
    /// Current keypoints (world, for the requested hand).
    pub keypoints: [Vec3; NUM_KEYPOINTS],
    /// Current γ (empty for LBS).
    pub gamma: Vec<f32>,
}

/// A fit's outcome.
#[derive(Clone, Debug)]
pub struct FitResult {
    /// Fitted keypoints (world, mediapipe order, for [`FitResult::hand`]).
    pub keypoints: [Vec3; NUM_KEYPOINTS],
    /// The hand.
    pub hand: Hand,
    /// The fitted shape code (PHRIT), or `None` (LBS).
    pub gamma: Option<Vec<f32>>,
    /// Final energy.
    pub terms: Terms,
    /// Steps run in the main fit.
    pub iterations: usize,
    /// Wall-clock seconds.
    pub seconds: f32,
    /// Which initial hypothesis won (`keypoints` when given).
    pub hypothesis: String,
    /// Whether the time limit cut the fit short.
    pub timed_out: bool,
}

/// What is fitted: a differentiable surface over the template's rest skeleton, the LBS
/// template for choosing hypotheses, and the prior shape code γ̄.
pub struct Fitter {
    rest: Skeleton,
    surface: DiffSurface,
    lbs: DiffSurface,
    mean_gamma: Vec<f32>,
}

/// Per-parameter Adam learning rates (units as in [`params`]).
fn learning_rates() -> Params {
    let mut lr = [0.0f32; DIM];
    for (i, l) in lr.iter_mut().enumerate() {
        *l = match i {
            0..3 => 0.02,
            3..6 => 1.5e-3,
            6 => 0.01,
            7..10 => 0.01,
            10..30 => 0.008,
            _ => 0.03,
        };
    }
    lr
}

/// Parameters the first (pose) phase holds still: palm shape and bone lengths.
fn shape_parameter(i: usize) -> bool {
    (params::PALM_WIDTH..params::ANGLES).contains(&i)
}

/// Adam with per-parameter rates.
struct Adam {
    m: Vec<f32>,
    v: Vec<f32>,
    t: i32,
}

impl Adam {
    fn new(n: usize) -> Adam {
        Adam {
            m: vec![0.0; n],
            v: vec![0.0; n],
            t: 0,
        }
    }
    fn step(&mut self, x: &mut [f32], g: &[f32], lr: &dyn Fn(usize) -> f32) {
        self.t += 1;
        let (b1, b2) = (0.9f32, 0.999f32);
        let c1 = 1.0 - b1.powi(self.t);
        let c2 = 1.0 - b2.powi(self.t);
        for i in 0..x.len() {
            let gi = if g[i].is_finite() { g[i] } else { 0.0 };
            self.m[i] = b1 * self.m[i] + (1.0 - b1) * gi;
            self.v[i] = b2 * self.v[i] + (1.0 - b2) * gi * gi;
            x[i] -= lr(i) * (self.m[i] / c1) / ((self.v[i] / c2).sqrt() + 1e-12);
        }
    }
}

/// One evaluated step: energy and gradients.
struct Evaluation {
    terms: Terms,
    dq: Params,
    dgamma: Vec<f32>,
}

fn huber(d: f32, delta: f32) -> (f32, f32) {
    if d <= delta {
        (0.5 * d * d, d)
    } else {
        (delta * (d - 0.5 * delta), delta)
    }
}

/// The value below which a fraction `keep` of `values` lies.
fn quantile(values: &[f32], keep: f32) -> f32 {
    if values.is_empty() {
        return f32::INFINITY;
    }
    let mut v = values.to_vec();
    let k = ((v.len() as f32 * keep.clamp(0.0, 1.0)) as usize).min(v.len() - 1);
    v.select_nth_unstable_by(k, f32::total_cmp);
    v[k]
}

/// Pulls ∂E/∂(vertex normals) back to the positions (area-weighted normals, as
/// [`crate::geometry::vertex_normals`]).
fn normals_backward(positions: &[Vec3], triangles: &[[u32; 3]], dn: &[Vec3], out: &mut [Vec3]) {
    let mut raw = vec![Vec3::ZERO; positions.len()];
    for t in triangles {
        let [a, b, c] = t.map(|i| positions[i as usize]);
        let face = (b - a).cross(c - a);
        for &i in t {
            raw[i as usize] += face;
        }
    }
    // ∂E/∂raw = (I − n nᵀ) ∂E/∂n / |raw|.
    let draw: Vec<Vec3> = raw
        .iter()
        .zip(dn)
        .map(|(r, g)| {
            let len = r.length();
            if len < 1e-20 {
                return Vec3::ZERO;
            }
            let n = *r / len;
            (*g - n * n.dot(*g)) / len
        })
        .collect();
    for t in triangles {
        let [ia, ib, ic] = t.map(|i| i as usize);
        let h = draw[ia] + draw[ib] + draw[ic];
        if h == Vec3::ZERO {
            continue;
        }
        let (a, b, c) = (positions[ia], positions[ib], positions[ic]);
        let db = (c - a).cross(h);
        let dc = h.cross(b - a);
        out[ib] += db;
        out[ic] += dc;
        out[ia] -= db + dc;
    }
}

/// The joint-limit prior and its gradient on the angle parameters.
fn limit_prior(q: &Params, grad: &mut Params) -> f32 {
    let mut e = 0.0;
    for f in Finger::ALL {
        for level in 0..3 {
            let (_, flex, abd) = ranges(f, level);
            for (k, range) in [(0usize, flex), (1, abd)] {
                let Some((lo, hi)) = range else { continue };
                let i = params::angle_index(f.index(), level) + k;
                let (lo, hi) = (lo.to_radians(), hi.to_radians());
                let excess = if q[i] < lo {
                    q[i] - lo
                } else if q[i] > hi {
                    q[i] - hi
                } else {
                    0.0
                };
                e += W_LIMITS * excess * excess;
                grad[i] += 2.0 * W_LIMITS * excess;
            }
        }
    }
    e
}

impl Fitter {
    /// A fitter moving `surface` over the template rest skeleton `rest`, with `lbs` (the
    /// template under LBS) for hypotheses and `mean_gamma` as the shape prior.
    pub fn new(
        rest: &Skeleton,
        surface: DiffSurface,
        lbs: DiffSurface,
        mean_gamma: Vec<f32>,
    ) -> Fitter {
        Fitter {
            rest: rest.clone(),
            surface,
            lbs,
            mean_gamma,
        }
    }

    /// The LBS baseline: the template moved by linear blend skinning (no shape code).
    pub fn lbs(template: &crate::Template) -> Fitter {
        let canonical = crate::model::infer::Canonical::template(template);
        let surface = DiffSurface::lbs(&canonical, &template.rest);
        let lbs = DiffSurface::lbs(&canonical, &template.rest);
        Fitter::new(&template.rest, surface, lbs, Vec::new())
    }

    /// PHRIT: `model`'s canonical mesh at `resolution` (cached) moved through the training
    /// framework with autodiff; the mean training code is the shape prior.
    pub fn phrit(
        model: &crate::engine::LoadedModel,
        template: &crate::Template,
        resolution: usize,
    ) -> Result<Fitter, FitError> {
        let folder = model.folder().map_err(|e| FitError::Input {
            name: model.source.clone(),
            problem: format!("cannot unpack: {e}"),
        })?;
        let dir = folder.path();
        let device = burn::tensor::Device::flex().autodiff();
        let (net, _, _) = crate::train::load_model(dir, &device).map_err(|e| FitError::Input {
            name: dir.display().to_string(),
            problem: e.to_string(),
        })?;
        let canonical = model.canonical(template, resolution)?;
        let surface = DiffSurface::phrit(&net, &device, &canonical, &template.rest);
        let lbs = DiffSurface::lbs(
            &crate::model::infer::Canonical::template(template),
            &template.rest,
        );
        Ok(Fitter::new(
            &template.rest,
            surface,
            lbs,
            model.gamma(None)?,
        ))
    }

    /// Whether the surface has a shape code.
    pub fn has_shape_code(&self) -> bool {
        self.surface.has_shape_code()
    }

    /// ∂features/∂q by central differences (the skeleton maths is cheap; the network is not,
    /// and goes through autodiff instead).
    fn feature_jacobian(&self, param: &Parameterisation, q: &Params) -> Option<Vec<Vec<f32>>> {
        let feats = |q: &Params| -> Option<Vec<f32>> {
            let s = param.skeleton(q).ok()?;
            Some(Features::of(&self.rest, &s).flatten())
        };
        let base = feats(q)?;
        let h = 1e-3f32;
        Some(
            (0..DIM)
                .into_par_iter()
                .map(|j| {
                    let (mut qp, mut qm) = (*q, *q);
                    qp[j] += h;
                    qm[j] -= h;
                    match (feats(&qp), feats(&qm)) {
                        (Some(a), Some(b)) => {
                            a.iter().zip(&b).map(|(x, y)| (x - y) / (2.0 * h)).collect()
                        }
                        (Some(a), None) => a.iter().zip(&base).map(|(x, y)| (x - y) / h).collect(),
                        (None, Some(b)) => base.iter().zip(&b).map(|(x, y)| (x - y) / h).collect(),
                        (None, None) => vec![0.0; base.len()],
                    }
                })
                .collect(),
        )
    }

    /// Energy and gradient at (q, γ) against `cloud` using `samples` of its points.
    #[allow(clippy::too_many_arguments)]
    fn evaluate(
        &self,
        surface: &DiffSurface,
        param: &Parameterisation,
        q: &Params,
        gamma: &[f32],
        cloud: &Cloud,
        samples: &[usize],
        opts: &FitOptions,
    ) -> Option<Evaluation> {
        let skel = param.skeleton(q).ok()?;
        let feats = Features::of(&self.rest, &skel);
        let fwd = surface.forward(&feats, gamma);
        let pos = fwd.positions.clone();
        if pos.iter().any(|p| !p.is_finite()) {
            return None;
        }
        let tris = &surface.triangles;
        let normals = crate::geometry::vertex_normals(&pos, tris);
        let mut dv = vec![Vec3::ZERO; pos.len()];
        let mut terms = Terms::default();

        // Scan → model: closest surface points, trimmed, Huber.
        let bvh = Bvh::new(TriMesh {
            positions: pos.clone(),
            triangles: tris.clone(),
        });
        let hits: Vec<Option<(u32, Vec3, Vec3)>> = samples
            .par_iter()
            .map(|&i| {
                let s = cloud.points[i];
                let c = bvh.closest_point(s)?;
                Some((c.triangle, c.point, s))
            })
            .collect();
        let d: Vec<f32> = hits
            .iter()
            .flatten()
            .map(|(_, c, s)| c.distance(*s) * 1e3)
            .collect();
        let cut = quantile(&d, 1.0 - opts.trim);
        let kept: Vec<&(u32, Vec3, Vec3)> = hits
            .iter()
            .flatten()
            .filter(|(_, c, s)| c.distance(*s) * 1e3 <= cut)
            .collect();
        let n = kept.len().max(1) as f32;
        for (t, c, s) in kept {
            let r = (*c - *s) * 1e3;
            let dist = r.length();
            let (rho, drho) = huber(dist, opts.huber_mm);
            terms.scan_to_model += rho / n;
            if dist > 1e-9 {
                let g = r / dist * drho / n * 1e3;
                let tri = tris[*t as usize];
                let [a, b, cc] = tri.map(|i| pos[i as usize]);
                let w = barycentric(*c, a, b, cc);
                for (k, &vi) in tri.iter().enumerate() {
                    dv[vi as usize] += g * w[k];
                }
            }
        }

        // Model → scan: nearest scan points, normal-gated, trimmed, Huber; normal agreement.
        let pairs: Vec<Option<(usize, f32, f32)>> = pos
            .par_iter()
            .zip(&normals)
            .map(|(p, nv)| {
                if *nv == Vec3::ZERO {
                    return None;
                }
                let (j, d2) = cloud.nearest(*p);
                let dot = nv.dot(cloud.normals[j]);
                let agree = if cloud.oriented { dot } else { dot.abs() };
                let dist = d2.sqrt() * 1e3;
                (agree > 0.0 && dist < MAX_PAIR_MM).then_some((j, dist, dot))
            })
            .collect();
        let dists: Vec<f32> = pairs.iter().flatten().map(|p| p.1).collect();
        let cut = quantile(&dists, 1.0 - opts.trim_model);
        let count = dists.iter().filter(|&&d| d <= cut).count().max(1) as f32;
        let mut dn = vec![Vec3::ZERO; pos.len()];
        for (v, pair) in pairs.iter().enumerate() {
            let Some((j, dist, dot)) = *pair else {
                continue;
            };
            if dist > cut {
                continue;
            }
            let (rho, drho) = huber(dist, opts.huber_mm);
            terms.model_to_scan += rho / count;
            if dist > 1e-9 {
                let r = (pos[v] - cloud.points[j]) * 1e3;
                dv[v] += r / dist * drho / count * 1e3;
            }
            let sign = if cloud.oriented { 1.0 } else { dot.signum() };
            terms.normal += W_NORMAL * (1.0 - sign * dot) / count;
            dn[v] -= cloud.normals[j] * (W_NORMAL * sign / count);
        }
        normals_backward(&pos, tris, &dn, &mut dv);

        // Back through the surface, then the skeleton.
        let back = surface.backward(&feats, fwd, &dv);
        let jac = self.feature_jacobian(param, q)?;
        let gflat = back.features.flatten();
        let mut dq = [0.0f32; DIM];
        for (o, col) in dq.iter_mut().zip(&jac) {
            *o = col.iter().zip(&gflat).map(|(a, b)| a * b).sum();
        }
        terms.limits = limit_prior(q, &mut dq);
        for (i, g) in dq.iter_mut().enumerate().skip(params::PALM_WIDTH) {
            if i < params::ANGLES {
                terms.lengths += W_LENGTHS * q[i] * q[i];
                *g += 2.0 * W_LENGTHS * q[i];
            }
        }
        let mut dgamma = back.gamma;
        if !dgamma.is_empty() {
            let scale = W_SHAPE / gamma.len().max(1) as f32;
            for ((g, x), m) in dgamma.iter_mut().zip(gamma).zip(&self.mean_gamma) {
                terms.shape += scale * (x - m) * (x - m);
                *g += 2.0 * scale * (x - m);
            }
        }
        Some(Evaluation { terms, dq, dgamma })
    }

    /// Gradient descent from (param, q, γ) for `steps`; returns the best state seen.
    #[allow(clippy::too_many_arguments)]
    fn descend(
        &self,
        surface: &DiffSurface,
        param: &Parameterisation,
        q0: Params,
        gamma0: Vec<f32>,
        cloud: &Cloud,
        opts: &FitOptions,
        steps: usize,
        pose_phase: usize,
        deadline: Instant,
        stage: &'static str,
        progress: &mut dyn FnMut(&Progress) -> bool,
    ) -> Result<(Params, Vec<f32>, Terms, usize, bool), FitError> {
        let lr = learning_rates();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(opts.seed);
        let mut all: Vec<usize> = (0..cloud.points.len()).collect();
        let (mut q, mut gamma) = (q0, gamma0);
        let mut adam_q = Adam::new(DIM);
        let mut adam_g = Adam::new(gamma.len());
        let mut best: Option<(f32, Params, Vec<f32>, Terms)> = None;
        let mut timed_out = false;
        let mut done = 0;
        let gamma_lr = 0.02
            * (self.mean_gamma.iter().map(|g| g * g).sum::<f32>()
                / self.mean_gamma.len().max(1) as f32)
                .sqrt()
                .max(0.05);
        for step in 0..steps {
            if Instant::now() > deadline {
                timed_out = true;
                break;
            }
            all.shuffle(&mut rng);
            let samples = &all[..opts.samples.min(all.len())];
            let Some(ev) = self.evaluate(surface, param, &q, &gamma, cloud, samples, opts) else {
                // Left the valid region: go back to the best state with smaller steps.
                if let Some((_, bq, bg, _)) = &best {
                    q = *bq;
                    gamma = bg.clone();
                    adam_q = Adam::new(DIM);
                    continue;
                }
                return Err(FitError::Input {
                    name: "fit".into(),
                    problem: "the initial hand is not valid".into(),
                });
            };
            let e = ev.terms.total();
            if best.as_ref().is_none_or(|b| e < b.0) {
                best = Some((e, q, gamma.clone(), ev.terms));
            }
            done = step + 1;
            let kp = param.keypoints(&q).unwrap_or([Vec3::ZERO; NUM_KEYPOINTS]);
            let keep_going = progress(&Progress {
                stage,
                step,
                steps,
                terms: ev.terms,
                keypoints: kp.map(|p| opts.hand.mirror_point(p)),
                gamma: gamma.clone(),
            });
            if !keep_going {
                return Err(FitError::Cancelled);
            }
            let t = step as f32 / steps.max(1) as f32;
            let decay = 0.1 + 0.9 * 0.5 * (1.0 + (std::f32::consts::PI * t).cos());
            let posing = step < pose_phase;
            adam_q.step(&mut q, &ev.dq, &|i| {
                if posing && shape_parameter(i) {
                    0.0
                } else {
                    lr[i] * decay
                }
            });
            if opts.fit_shape && !posing && ev.dgamma.len() == gamma.len() {
                adam_g.step(&mut gamma, &ev.dgamma, &|_| gamma_lr * decay);
            }
        }
        let (_, q, gamma, terms) = best.ok_or_else(|| FitError::Input {
            name: "fit".into(),
            problem: "no fitting step could be evaluated".into(),
        })?;
        Ok((q, gamma, terms, done, timed_out))
    }

    /// Initial hypotheses from the cloud's principal axes: for each of three poses (flat,
    /// relaxed, fist) and the four right-handed sign choices of the two main axes.
    fn hypotheses(&self, cloud: &Cloud) -> Vec<(String, Parameterisation, Params)> {
        let (c_scan, a_scan, e_scan) = cloud::principal_axes(&cloud.points);
        let mut out = Vec::new();
        for pose in [NamedPose::Flat, NamedPose::Relaxed, NamedPose::Fist] {
            let base = Parameterisation::new(&self.rest);
            let mut q = base.rest_params();
            base.set_articulation(&mut q, &pose.articulation(&Articulation::of(&self.rest)));
            let Ok(skel) = base.skeleton(&q) else {
                continue;
            };
            let verts = self
                .lbs
                .forward(&Features::of(&self.rest, &skel), &[])
                .positions;
            let (_, a_t, e_t) = cloud::principal_axes(&verts);
            let scale = (e_scan[0] / e_t[0].max(1e-6)).ln().clamp(-0.5, 0.5);
            let template_axes = Mat3::from_cols(a_t[0], a_t[1], a_t[2]);
            for (s0, s1) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
                let (x, y) = (a_scan[0] * s0, a_scan[1] * s1);
                let scan_axes = Mat3::from_cols(x, y, x.cross(y));
                let r0 = scan_axes * template_axes.transpose();
                let param = Parameterisation::new(&self.rest).with_base(r0);
                let mut qh = q;
                qh[params::SCALE] = scale;
                for k in 0..3 {
                    qh[params::TRANSLATION + k] = 0.0;
                }
                let Ok(kp) = param.keypoints(&qh) else {
                    continue;
                };
                // Put the template's centroid on the scan's.
                let Ok(sk) = Skeleton::new(kp, Hand::Right) else {
                    continue;
                };
                let v = self
                    .lbs
                    .forward(&Features::of(&self.rest, &sk), &[])
                    .positions;
                let c = v.iter().copied().sum::<Vec3>() / v.len().max(1) as f32;
                for k in 0..3 {
                    qh[params::TRANSLATION + k] = c_scan[k] - c[k];
                }
                out.push((format!("{}, axes {s0:+} {s1:+}", pose.name()), param, qh));
            }
        }
        out
    }

    /// Fits the model to `cloud`. `progress` is called once per step; returning `false`
    /// cancels.
    pub fn fit(
        &self,
        cloud: &Cloud,
        opts: &FitOptions,
        progress: &mut dyn FnMut(&Progress) -> bool,
    ) -> Result<FitResult, FitError> {
        let start = Instant::now();
        let deadline = start + opts.time_limit;
        let mirrored;
        let cloud = if opts.hand == Hand::Left {
            mirrored = cloud.mirrored()?;
            &mirrored
        } else {
            cloud
        };
        let gamma0 = if self.surface.has_shape_code() {
            self.mean_gamma.clone()
        } else {
            Vec::new()
        };
        let (label, param, q) = match &opts.keypoints {
            Some(kp) => {
                let kp = kp.map(|p| opts.hand.mirror_point(p));
                let (param, q, _) = Parameterisation::from_keypoints(&self.rest, &kp)?;
                ("keypoints".to_string(), param, q)
            }
            None => {
                let mut best: Option<(f32, String, Parameterisation, Params)> = None;
                let hyps = self.hypotheses(cloud);
                let total = hyps.len();
                for (k, (label, param, q)) in hyps.into_iter().enumerate() {
                    let mut inner = |p: &Progress| {
                        progress(&Progress {
                            stage: "hypotheses",
                            step: k * opts.hypothesis_iterations + p.step,
                            steps: total * opts.hypothesis_iterations,
                            ..p.clone()
                        })
                    };
                    let n = opts.hypothesis_iterations;
                    let outcome = self.descend(
                        &self.lbs,
                        &param,
                        q,
                        Vec::new(),
                        cloud,
                        opts,
                        n,
                        n,
                        deadline,
                        "hypotheses",
                        &mut inner,
                    );
                    let (q, terms) = match outcome {
                        Ok((q, _, terms, _, _)) => (q, terms),
                        Err(FitError::Cancelled) => return Err(FitError::Cancelled),
                        Err(_) if Instant::now() > deadline => break,
                        Err(_) => continue,
                    };
                    let e = terms.data();
                    if best.as_ref().is_none_or(|b| e < b.0) {
                        best = Some((e, label, param, q));
                    }
                }
                let (mut e_best, label, param, mut q) = best.ok_or_else(|| FitError::Input {
                    name: "fit".into(),
                    problem: "no initial hypothesis could be evaluated".into(),
                })?;
                // Per finger, try the other pose families' angles (a curled finger read as a
                // straight one is a local minimum the descent cannot leave).
                let n = opts.hypothesis_iterations / 2;
                let families = [NamedPose::Flat, NamedPose::Relaxed, NamedPose::Fist].map(|pose| {
                    let mut qa = q;
                    param.set_articulation(
                        &mut qa,
                        &pose.articulation(&Articulation::of(&self.rest)),
                    );
                    qa
                });
                for f in 0..5 {
                    for (k, alt) in families.iter().enumerate() {
                        let mut qf = q;
                        let a = params::angle_index(f, 0);
                        qf[a..a + 6].copy_from_slice(&alt[a..a + 6]);
                        if qf == q {
                            continue;
                        }
                        let mut inner = |p: &Progress| {
                            progress(&Progress {
                                stage: "fingers",
                                step: (f * 3 + k) * n + p.step,
                                steps: 15 * n,
                                ..p.clone()
                            })
                        };
                        match self.descend(
                            &self.lbs,
                            &param,
                            qf,
                            Vec::new(),
                            cloud,
                            opts,
                            n,
                            n,
                            deadline,
                            "fingers",
                            &mut inner,
                        ) {
                            Ok((qn, _, terms, _, _)) if terms.data() < e_best => {
                                e_best = terms.data();
                                q = qn;
                            }
                            Err(FitError::Cancelled) => return Err(FitError::Cancelled),
                            _ => {}
                        }
                    }
                }
                (label, param, q)
            }
        };
        let steps = opts.iterations;
        let (q, gamma, terms, iterations, timed_out) = self.descend(
            &self.surface,
            &param,
            q,
            gamma0,
            cloud,
            opts,
            steps,
            steps * 3 / 10,
            deadline,
            "fit",
            progress,
        )?;
        let kp = param.keypoints(&q)?;
        Ok(FitResult {
            keypoints: kp.map(|p| opts.hand.mirror_point(p)),
            hand: opts.hand,
            gamma: self.surface.has_shape_code().then_some(gamma),
            terms,
            iterations,
            seconds: start.elapsed().as_secs_f32(),
            hypothesis: label,
            timed_out,
        })
    }
}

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
    let n_fit = fitted.positions.len().max(1) as f32;
    let n_scan = cloud.points.len().max(1) as f32;
    let v2v_fit: f32 = fitted
        .positions
        .par_iter()
        .map(|p| cloud.nearest(*p).1.sqrt())
        .sum::<f32>()
        / n_fit;
    let v2s_fit: f32 = match &cloud.mesh {
        Some(m) => {
            let bvh = Bvh::new(m.clone());
            fitted
                .positions
                .par_iter()
                .map(|p| bvh.distance(*p))
                .sum::<f32>()
                / n_fit
        }
        None => {
            fitted
                .positions
                .par_iter()
                .map(|p| {
                    let (j, _) = cloud.nearest(*p);
                    (*p - cloud.points[j]).dot(cloud.normals[j]).abs()
                })
                .sum::<f32>()
                / n_fit
        }
    };
    let bvh = Bvh::new(fitted.clone());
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

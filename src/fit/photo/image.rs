//! Fitting the hand to 2D keypoints in a photo with a known pinhole camera: pose, bone
//! lengths, rotation and translation in camera coordinates (OpenCV axes), by maximum a
//! posteriori estimation over the fit's 60 parameters ([`crate::fit::shared::params`]).
//!
//! The energy (all terms in units of their standard deviation, so it is a negative log
//! posterior up to a constant), each in one function (the priors in [`super::prior`]):
//! - [`reprojection_residual`]: the confidence-weighted pinhole reprojection error, in units of
//!   the pixel noise σ, through a pseudo-Huber loss (outliers pull with a bounded force);
//! - [`ShapePrior`] ([`shape_residuals`]): log overall scale, palm width, thumb placement and
//!   log bone-length factors near the population's (the synthetic identity distribution,
//!   which follows the real proportions of skeleton.md); overall scale and depth trade off
//!   exactly under perspective, so it is this prior that gives the depth without 3D help;
//! - [`pose_residuals`]: the joint-limit walls, hinge joints (no sideways bend of PIP, DIP
//!   and the thumb's MCP and IP), DIP-PIP coupling, and a weak pull towards the rest pose;
//! - [`synergy_residuals`]: neighbouring fingers flex together (without it a curled finger
//!   seen end-on and a straight one pointing at the camera look alike);
//! - [`thumb_residuals`]: the thumb's base and MCP near the rest (its CMC has no limits);
//! - [`given_residuals`]: with 3D keypoints in any frame, their joint angles, and for a known
//!   skeleton its bone lengths and palm shape, tightly ([`GivenSigmas::EXACT`]); the
//!   detector's world landmarks bind the angles loosely and the shape not at all
//!   ([`DetectorNoise`]).
//!
//! The search ([`fit_image`]): the hand's rigid placement is solved for many viewing
//! directions (a sphere of hypotheses, each with its in-plane turn and depth from the 2D
//! extent) and five poses (flat, relaxed, fist, point, pinch) (or the given 3D keypoints' own pose); the
//! best few are refined over all parameters by Levenberg-Marquardt, and the lowest energy
//! wins, which settles the mirror and depth-flip ambiguities of a single view.
//!
//! A left hand is fitted as the mirror image of a right one: mirroring camera x (x ↦ −x)
//! maps pixel u to 2·cx − u, so the observations are mirrored, a right hand is fitted and the
//! result mirrored back.

use std::time::Instant;

use glam::{Mat3, Quat, Vec2, Vec3};

use crate::camera::pinhole::Camera;
use crate::detector::DetectedHand;
use crate::fit::error::ImageFitError;
use crate::fit::shared::params::{
    ANGLES, DIM, Parameterisation, Params, ROTATION, SCALE, TRANSLATION,
};
use crate::hand::Hand;
use crate::linalg::{LmSettings, levenberg_marquardt};
use crate::skeleton::kinematics::{Articulation, NamedPose};
use crate::skeleton::{NUM_BONES, NUM_KEYPOINTS, Skeleton};

pub use super::prior::{
    DEFAULT_SYNERGY_SIGMA, DEFAULT_THUMB_SIGMA, GIVEN_SHAPE_LIMIT_SIGMAS, GivenSigmas, SHAPE_DIM,
    ShapePrior, given_residuals, pose_residuals, shape_residuals, synergy_residuals,
    thumb_residuals,
};

/// Identities sampled for a photo fit's shape prior ([`ShapePrior::synthetic`]): the
/// statistics have settled well before.
pub const PRIOR_SAMPLES: usize = 4000;

/// The confidence at or below which 2D keypoints are not used, by default (`phrit fit
/// --min-confidence`).
pub const DEFAULT_MIN_CONFIDENCE: f32 = 0.3;

/// What a 2D fit is given besides the camera.
#[derive(Clone, Debug)]
pub struct ImageObservation {
    /// Which hand.
    pub hand: Hand,
    /// The 21 keypoints in pixels (mediapipe order); ignored where the weight is 0.
    pub points: [Vec2; NUM_KEYPOINTS],
    /// Per keypoint weight (the detector's confidence; 0 = unused).
    pub weights: [f32; NUM_KEYPOINTS],
    /// 3D keypoints of the same hand in any frame (metres, its true side), when known: their
    /// bone lengths and angles then bind the fit, and with them the depth.
    pub world: Option<[Vec3; NUM_KEYPOINTS]>,
    /// Where `points` come from: the detector's have its noise ([`ImageFitOptions::detector`]).
    pub points_from: Origin,
    /// Where `world` comes from: the detector's binds the joint angles loosely and the shape
    /// not at all; given 3D keypoints bind both tightly ([`GivenSigmas`]).
    pub world_from: Origin,
}

/// Where a 2D fit's keypoints come from, which sets the noise they are fitted with.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Origin {
    /// A keypoint file, or known: [`ImageFitOptions::pixel_sigma`] and [`GivenSigmas::EXACT`].
    Given,
    /// phrit's detector: [`ImageFitOptions::detector`].
    Detector,
}

impl ImageObservation {
    /// What the detector saw of one hand: its landmarks, weighted by their confidence where
    /// that is above `min_confidence` (unused below), and its world landmarks as the 3D prior
    /// when `world` is set.
    pub fn detected(d: &DetectedHand, min_confidence: f32, world: bool) -> ImageObservation {
        ImageObservation {
            hand: d.hand,
            points: d.points(),
            weights: d
                .confidence()
                .map(|c| if c > min_confidence { c } else { 0.0 }),
            world: world.then_some(d.world),
            points_from: Origin::Detector,
            world_from: Origin::Detector,
        }
    }
}

/// The detector's noise, as the fit takes it (docs/seeing.md): how far its landmarks may be
/// from the true keypoints, and its world landmarks' joint angles from the hand's.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DetectorNoise {
    /// Standard deviation of its landmarks' error (px, per coordinate).
    pub pixel_sigma: f32,
    /// Standard deviation of its world landmarks' joint angles about the hand's (rad).
    pub world_angle_sigma: f32,
}

/// The detector's landmarks' measured noise (px per coordinate): their median distance from
/// the true keypoints on the real photos with 3D truth is 5.9 and 6.6 px where the palm
/// detector finds the hand (5.0-10.2 px from a box, docs/seeing.md), and a 2D Gaussian's
/// median distance is 1.18 σ. A video's frame-to-frame fit starts over at
/// [`RESTART_SIGMAS`] times this.
pub const DETECTOR_MEASURED_SIGMA: f32 = 5.3;

/// The σ the fit gives the detector's landmarks (px per coordinate): 1.5 times their measured
/// noise, since their errors are not independent (a finger's landmarks are off together, so
/// 21 of them hold less evidence than 21 independent errors would). Chosen on the photo set
/// itself, there being no other real hands with 3D truth here (docs/seeing.md).
pub const DETECTOR_PIXEL_SIGMA: f32 = 1.5 * DETECTOR_MEASURED_SIGMA;

/// How far (rad) the detector's world landmarks' joint angles are taken to stray from the
/// hand's: three times their measured 0.4 rad RMS, since those errors are far from Gaussian
/// (a few joints far off) and a tighter binding keeps their wrong poses (docs/seeing.md).
pub const DETECTOR_WORLD_ANGLE_SIGMA: f32 = 1.2;

impl Default for DetectorNoise {
    fn default() -> Self {
        DetectorNoise {
            pixel_sigma: DETECTOR_PIXEL_SIGMA,
            world_angle_sigma: DETECTOR_WORLD_ANGLE_SIGMA,
        }
    }
}

/// Settings of a 2D fit.
#[derive(Clone, Debug)]
pub struct ImageFitOptions {
    /// Standard deviation of a keypoint file's error (pixels).
    pub pixel_sigma: f32,
    /// The noise of phrit's own detector, for its landmarks ([`Origin::Detector`]).
    pub detector: DetectorNoise,
    /// Pseudo-Huber threshold, in units of `pixel_sigma`.
    pub huber: f32,
    /// Levenberg-Marquardt iterations of the final refinement.
    pub iterations: usize,
    /// Hypotheses refined over all parameters.
    pub refine: usize,
    /// Viewing directions tried for the rigid placement.
    pub directions: usize,
    /// Start poses of the hypotheses (without given 3D keypoints).
    pub start_poses: Vec<NamedPose>,
    /// Standard deviation (rad) of the finger-synergy prior ([`synergy_residuals`]): how far
    /// neighbouring fingers' flexions at one level may differ; `None` turns it off.
    pub synergy_sigma: Option<f32>,
    /// Standard deviation (rad) of the thumb prior ([`thumb_residuals`]); `None` turns it off.
    pub thumb_sigma: Option<f32>,
}

impl Default for ImageFitOptions {
    fn default() -> Self {
        ImageFitOptions {
            pixel_sigma: 2.0,
            detector: DetectorNoise::default(),
            huber: 3.0,
            iterations: 80,
            refine: 8,
            directions: 48,
            start_poses: vec![
                NamedPose::Flat,
                NamedPose::Relaxed,
                NamedPose::Fist,
                NamedPose::Point,
                NamedPose::Pinch,
            ],
            synergy_sigma: Some(DEFAULT_SYNERGY_SIGMA),
            thumb_sigma: Some(DEFAULT_THUMB_SIGMA),
        }
    }
}

/// The outcome of a 2D fit.
#[derive(Clone, Debug)]
pub struct ImageFit {
    /// The hand's side.
    pub hand: Hand,
    /// The fitted keypoints in camera coordinates (metres, OpenCV axes, the true side).
    pub keypoints: [Vec3; NUM_KEYPOINTS],
    /// Bone lengths (m).
    pub bone_lengths: [f32; NUM_BONES],
    /// Per keypoint reprojection error (pixels; NaN where unused).
    pub reprojection_px: [f32; NUM_KEYPOINTS],
    /// Mean reprojection error over the used keypoints (pixels).
    pub mean_reprojection_px: f32,
    /// The final energy.
    pub energy: f32,
    /// The winning hypothesis (pose, viewing direction).
    pub hypothesis: String,
    /// Whether 3D keypoints were given.
    pub world_given: bool,
    /// Wall-clock time (s).
    pub seconds: f32,
    /// The fitted parameters (of the right hand the fit solves for; a left hand is their
    /// mirror image): where the next frame's fit of a video starts.
    pub params: Params,
}

/// Pseudo-Huber residual: a 2D error vector `e` (in σ units) rescaled so that its squared
/// norm is `ρ(|e|) = 2δ²(√(1 + |e|²/δ²) − 1)`, quadratic near 0 and linear beyond δ.
fn pseudo_huber(e: Vec2, delta: f32) -> Vec2 {
    let d = e.length();
    if d < 1e-9 {
        return e;
    }
    // √(1 + x) − 1 written as x / (√(1 + x) + 1), exact for small x.
    let x = (d / delta).powi(2);
    let rho = 2.0 * delta * delta * x / ((1.0 + x).sqrt() + 1.0);
    e * (rho.sqrt() / d)
}

/// Penalty residual of a point behind (or within 1 mm of) the camera.
const BEHIND: f32 = 1e3;

/// The reprojection residuals of camera-space keypoints `kp` against the observations: per
/// keypoint √w · pseudo-Huber((π(K, X) − x) / σ), 2 numbers each.
pub fn reprojection_residual(
    camera: &Camera,
    kp: &[Vec3; NUM_KEYPOINTS],
    obs: &[Vec2; NUM_KEYPOINTS],
    weights: &[f32; NUM_KEYPOINTS],
    opts: &ImageFitOptions,
    out: &mut Vec<f32>,
) {
    for k in 0..NUM_KEYPOINTS {
        if weights[k] <= 0.0 {
            continue;
        }
        let r = match camera.project(kp[k]) {
            Some(uv) => {
                pseudo_huber((uv - obs[k]) / opts.pixel_sigma, opts.huber) * weights[k].sqrt()
            }
            None => Vec2::splat(BEHIND),
        };
        out.extend([r.x, r.y]);
    }
}

/// Everything one energy evaluation needs.
struct Problem<'a> {
    param: Parameterisation,
    camera: &'a Camera,
    obs: [Vec2; NUM_KEYPOINTS],
    weights: [f32; NUM_KEYPOINTS],
    prior: &'a ShapePrior,
    rest_q: Params,
    given: Option<(Params, GivenSigmas)>,
    opts: &'a ImageFitOptions,
}

impl Problem<'_> {
    /// All residuals at `q`, or `None` where `q` gives no valid hand.
    fn residuals(&self, q: &Params) -> Option<Vec<f32>> {
        let kp = self.param.keypoints(q).ok()?;
        let mut r = Vec::with_capacity(160);
        reprojection_residual(
            self.camera,
            &kp,
            &self.obs,
            &self.weights,
            self.opts,
            &mut r,
        );
        shape_residuals(q, self.prior, &mut r);
        pose_residuals(q, &self.rest_q, &mut r);
        if let Some(sigma) = self.opts.synergy_sigma.filter(|s| *s > 0.0) {
            synergy_residuals(q, &self.rest_q, sigma, &mut r);
        }
        if let Some(sigma) = self.opts.thumb_sigma.filter(|s| *s > 0.0) {
            thumb_residuals(q, &self.rest_q, sigma, &mut r);
        }
        if let Some((g, sigmas)) = &self.given {
            given_residuals(q, g, *sigmas, &mut r);
        }
        Some(r)
    }
}

/// The 2D fit's Levenberg-Marquardt: a coarser difference step than the keypoint solve's, and
/// it stops once an iteration gains less than 1e-7 of the cost.
fn lm_settings(iterations: usize) -> LmSettings {
    LmSettings {
        iterations,
        step: 5e-4,
        tries: 10,
        min_gain: 1e-7,
        done_below: 0.0,
    }
}

/// Viewing directions spread over the sphere (a Fibonacci lattice), in hand coordinates: the
/// camera's +z axis as seen from the hand.
fn directions(n: usize) -> Vec<Vec3> {
    let golden = std::f32::consts::PI * (3.0 - 5f32.sqrt());
    (0..n)
        .map(|i| {
            let y = 1.0 - 2.0 * (i as f32 + 0.5) / n as f32;
            let r = (1.0 - y * y).max(0.0).sqrt();
            let phi = golden * i as f32;
            Vec3::new(r * phi.cos(), y, r * phi.sin())
        })
        .collect()
}

/// A rotation whose third row is `d` (so it maps `d` onto the camera's +z axis).
fn rotation_viewing(d: Vec3) -> Mat3 {
    let z = d.normalize();
    let helper = if z.x.abs() < 0.9 { Vec3::X } else { Vec3::Y };
    let x = helper.cross(z).normalize();
    let y = z.cross(x);
    Mat3::from_cols(x, y, z).transpose()
}

/// A rigid placement: axis-angle rotation of hand-space points about their centroid, and the
/// centroid's camera-space position.
type Rigid = [f32; 6];

fn place(rigid: &Rigid, local: &[Vec3; NUM_KEYPOINTS]) -> [Vec3; NUM_KEYPOINTS] {
    let r = Mat3::from_quat(Quat::from_scaled_axis(Vec3::new(
        rigid[0], rigid[1], rigid[2],
    )));
    let t = Vec3::new(rigid[3], rigid[4], rigid[5]);
    local.map(|p| r * p + t)
}

/// The rigid placement of `local` (hand-space keypoints about their centroid) seen along `d`,
/// turned in the image plane and put at the depth that matches the observed 2D extent, then
/// refined by LM on the reprojection error alone. Returns the placement and its cost.
fn rigid_hypothesis(
    camera: &Camera,
    local: &[Vec3; NUM_KEYPOINTS],
    obs: &[Vec2; NUM_KEYPOINTS],
    weights: &[f32; NUM_KEYPOINTS],
    d: Vec3,
    opts: &ImageFitOptions,
) -> (Rigid, f64) {
    let used: Vec<usize> = (0..NUM_KEYPOINTS).filter(|&k| weights[k] > 0.0).collect();
    let r0 = rotation_viewing(d);
    // In-plane turn: the observed main axis (wrist → mean of the others) against the model's.
    let mean2 = used.iter().map(|&k| obs[k]).sum::<Vec2>() / used.len() as f32;
    let mean3 = used.iter().map(|&k| r0 * local[k]).sum::<Vec3>() / used.len() as f32;
    let anchor = if weights[0] > 0.0 { 0 } else { used[0] };
    let a2 = mean2 - obs[anchor];
    let a3 = (mean3 - r0 * local[anchor]).truncate();
    let turn = a2.y.atan2(a2.x) - a3.y.atan2(a3.x);
    let rot = Mat3::from_rotation_z(turn) * r0;
    let spread2 = (used
        .iter()
        .map(|&k| (obs[k] - mean2).length_squared())
        .sum::<f32>()
        / used.len() as f32)
        .sqrt();
    let m3 = used.iter().map(|&k| rot * local[k]).sum::<Vec3>() / used.len() as f32;
    let spread3 = (used
        .iter()
        .map(|&k| ((rot * local[k]) - m3).truncate().length_squared())
        .sum::<f32>()
        / used.len() as f32)
        .sqrt();
    let f = 0.5 * (camera.fx + camera.fy);
    let z = (f * spread3 / spread2.max(1.0)).clamp(0.05, 20.0);
    let t = camera.unproject(mean2, z) - Vec3::new(m3.x, m3.y, 0.0);
    let aa = Quat::from_mat3(&rot).to_scaled_axis();
    let mut x = [aa.x, aa.y, aa.z, t.x, t.y, t.z];
    let resid = |x: &[f32]| -> Option<Vec<f32>> {
        let rig: Rigid = x.try_into().ok()?;
        let kp = place(&rig, local);
        let mut r = Vec::with_capacity(42);
        reprojection_residual(camera, &kp, obs, weights, opts, &mut r);
        Some(r)
    };
    let (c, _) = levenberg_marquardt(&resid, &mut x, &[0, 1, 2, 3, 4, 5], lm_settings(25));
    (x, c)
}

/// The best `count` of the sorted rigid hypotheses `(energy, start, direction, rigid)`
/// whose placements are distinct: of another start, or turned more than 20° from every one
/// kept of the same start.
fn distinct_placements(
    hyps: Vec<(f64, usize, usize, Rigid)>,
    count: usize,
) -> Vec<(f64, usize, usize, Rigid)> {
    let mut chosen: Vec<(f64, usize, usize, Rigid)> = Vec::new();
    for h in hyps {
        let rot = |r: &Rigid| Quat::from_scaled_axis(Vec3::new(r[0], r[1], r[2]));
        let distinct = chosen
            .iter()
            .all(|c| c.1 != h.1 || rot(&c.3).angle_between(rot(&h.3)) > 20f32.to_radians());
        if distinct {
            chosen.push(h);
        }
        if chosen.len() >= count {
            break;
        }
    }
    chosen
}

/// Per keypoint, the distance (px) between `points` and `keypoints` seen by `camera` where
/// the weight is positive (NaN elsewhere; infinite behind the camera), and their mean.
fn reprojection(
    camera: &Camera,
    keypoints: &[Vec3; NUM_KEYPOINTS],
    points: &[Vec2; NUM_KEYPOINTS],
    weights: &[f32; NUM_KEYPOINTS],
) -> ([f32; NUM_KEYPOINTS], f32) {
    let mut reprojection_px = [f32::NAN; NUM_KEYPOINTS];
    let (mut sum, mut n) = (0.0, 0);
    for k in 0..NUM_KEYPOINTS {
        if weights[k] > 0.0 {
            let e = camera
                .project(keypoints[k])
                .map_or(f32::INFINITY, |uv| uv.distance(points[k]));
            reprojection_px[k] = e;
            sum += e;
            n += 1;
        }
    }
    (reprojection_px, sum / n.max(1) as f32)
}

/// Levenberg-Marquardt over all parameters from `q`: the energy and where it ends.
fn refine(problem: &Problem, mut q: Params, iterations: usize) -> (f64, Params) {
    let resid = |x: &[f32]| -> Option<Vec<f32>> {
        let q: Params = x.try_into().ok()?;
        problem.residuals(&q)
    };
    let all: Vec<usize> = (0..DIM).collect();
    let (c, _) = levenberg_marquardt(&resid, &mut q, &all, lm_settings(iterations));
    (c, q)
}

/// The search: the hand's rigid placement for every start pose (the given 3D keypoints' own,
/// else [`ImageFitOptions::start_poses`]) seen from every viewing direction, the best
/// distinct few refined over all parameters; the lowest energy, or `None` when none is finite.
fn search(
    problem: &Problem,
    template_rest: &Skeleton,
    given: Option<&Params>,
    opts: &ImageFitOptions,
) -> Result<Option<(f64, Params, String)>, ImageFitError> {
    let param = &problem.param;
    let rest_q = problem.rest_q;
    let prior = problem.prior;
    let camera = problem.camera;
    let points = &problem.obs;
    let weights = &problem.weights;
    // Start shapes and poses: the given hand's, else the prior's mean shape in three poses.
    let mut starts: Vec<(String, Params)> = Vec::new();
    match given {
        Some(g) => {
            let mut q = *g;
            q[ROTATION..ROTATION + 3].fill(0.0);
            starts.push(("given 3D keypoints".into(), q));
        }
        None => {
            let rest_art = Articulation::of(template_rest);
            for &pose in &opts.start_poses {
                let mut q = rest_q;
                q[SCALE..ANGLES].copy_from_slice(&prior.mean);
                param.set_articulation(&mut q, &pose.articulation(&rest_art));
                starts.push((pose.name().to_string(), q));
            }
        }
    }
    // Rigid hypotheses: every start × every viewing direction.
    let dirs = directions(opts.directions);
    let mut hyps: Vec<(f64, usize, usize, Rigid)> = Vec::new();
    for (s, (_, q)) in starts.iter().enumerate() {
        let mut q0 = *q;
        q0[ROTATION..ROTATION + 3].fill(0.0);
        q0[TRANSLATION..TRANSLATION + 3].fill(0.0);
        let local = param.keypoints(&q0).map_err(ImageFitError::Rest)?;
        let found: Vec<(f64, usize, usize, Rigid)> = {
            use rayon::prelude::*;
            dirs.par_iter()
                .enumerate()
                .map(|(i, &d)| {
                    let (rig, c) = rigid_hypothesis(camera, &local, points, weights, d, opts);
                    (c, s, i, rig)
                })
                .collect()
        };
        hyps.extend(found);
    }
    hyps.sort_by(|a, b| a.0.total_cmp(&b.0));
    let chosen = distinct_placements(hyps, opts.refine.max(1));
    // Refine each over all parameters.
    let refined: Vec<(f64, Params, String)> = {
        use rayon::prelude::*;
        chosen
            .par_iter()
            .map(|(_, s, i, rig)| {
                let (name, q) = &starts[*s];
                let mut q = *q;
                q[ROTATION..ROTATION + 3].copy_from_slice(&rig[..3]);
                q[TRANSLATION..TRANSLATION + 3].copy_from_slice(&rig[3..]);
                let (c, q) = refine(problem, q, opts.iterations);
                (c, q, format!("{name}, view {i}"))
            })
            .collect()
    };
    Ok(refined
        .into_iter()
        .filter(|r| r.0.is_finite())
        .min_by(|a, b| a.0.total_cmp(&b.0)))
}

/// Fits the hand to 2D keypoints seen by `camera` (searching placements and poses);
/// `template_rest` is the template's rest
/// skeleton (right hand), `prior` the shape prior.
pub fn fit_image(
    template_rest: &Skeleton,
    camera: &Camera,
    obs: &ImageObservation,
    prior: &ShapePrior,
    opts: &ImageFitOptions,
) -> Result<ImageFit, ImageFitError> {
    fit_image_started(template_rest, camera, obs, prior, opts, None)
}

/// [`fit_image`] for the next frame of a video: refined from `previous` (the last frame's fit
/// of the same hand) alone, without the search over placements and poses, unless that ends
/// more than [`RESTART_SIGMAS`] pixel σ off the keypoints on average (the hand moved too far,
/// or the last fit was wrong): then the full search runs too and the lower energy wins.
pub fn fit_image_from(
    template_rest: &Skeleton,
    camera: &Camera,
    obs: &ImageObservation,
    prior: &ShapePrior,
    opts: &ImageFitOptions,
    previous: &ImageFit,
) -> Result<ImageFit, ImageFitError> {
    let previous = (previous.hand == obs.hand).then_some(previous);
    fit_image_started(template_rest, camera, obs, prior, opts, previous)
}

/// A frame-to-frame refinement that ends this many pixel σ off on average starts over (for
/// the detector's landmarks, σ is their measured [`DETECTOR_MEASURED_SIGMA`]).
pub const RESTART_SIGMAS: f32 = 4.0;

/// [`fit_image`], started from `previous` when given.
fn fit_image_started(
    template_rest: &Skeleton,
    camera: &Camera,
    obs: &ImageObservation,
    prior: &ShapePrior,
    opts: &ImageFitOptions,
    previous: Option<&ImageFit>,
) -> Result<ImageFit, ImageFitError> {
    let start = Instant::now();
    let used = obs
        .weights
        .iter()
        .zip(&obs.points)
        .filter(|(w, p)| **w > 0.0 && p.is_finite())
        .count();
    if used < crate::fit::photo::keypoints2d::MIN_CONFIDENT {
        return Err(ImageFitError::Input {
            name: "2D keypoints".into(),
            problem: format!(
                "only {used} usable keypoints; a 2D fit needs at least {}",
                crate::fit::photo::keypoints2d::MIN_CONFIDENT
            ),
        });
    }
    // Into right-hand space: mirror the observations about the principal point's column.
    let left = obs.hand == Hand::Left;
    let points = obs.points.map(|p| {
        if left {
            Vec2::new(2.0 * camera.cx - p.x, p.y)
        } else {
            p
        }
    });
    let weights = std::array::from_fn(|k| {
        if points[k].is_finite() {
            obs.weights[k].max(0.0)
        } else {
            0.0
        }
    });
    // The detector's landmarks and world landmarks come with its own noise.
    let given_sigmas = match obs.world_from {
        Origin::Given => GivenSigmas::EXACT,
        Origin::Detector => GivenSigmas::detector(opts.detector.world_angle_sigma),
    };
    // The restart threshold is the keypoints' measured noise, not the σ they are fitted with.
    let restart_sigma = match obs.points_from {
        Origin::Given => opts.pixel_sigma,
        Origin::Detector => DETECTOR_MEASURED_SIGMA.min(opts.detector.pixel_sigma),
    };
    let detected_opts;
    let opts = match obs.points_from {
        Origin::Given => opts,
        Origin::Detector => {
            detected_opts = ImageFitOptions {
                pixel_sigma: opts.detector.pixel_sigma,
                ..opts.clone()
            };
            &detected_opts
        }
    };
    let param = Parameterisation::new(template_rest);
    let rest_q = param.rest_params();
    let given = match &obs.world {
        Some(w) => {
            let w = w.map(|p| obs.hand.mirror_point(p));
            let (_, mut q, _) = Parameterisation::from_keypoints(template_rest, &w)
                .map_err(ImageFitError::World)?;
            prior.clamp_given(&mut q);
            Some(q)
        }
        None => None,
    };
    let problem = Problem {
        param: param.clone(),
        camera,
        obs: points,
        weights,
        prior,
        rest_q,
        given: given.map(|g| (g, given_sigmas)),
        opts,
    };
    let warm = previous.map(|p| {
        let (c, q) = refine(&problem, p.params, opts.iterations);
        (c, q, "the last frame's fit".to_string())
    });
    let needs_search = match &warm {
        None => true,
        Some((c, q, _)) => {
            !c.is_finite()
                || param.keypoints(q).map_or(true, |kp| {
                    reprojection(camera, &kp, &points, &weights).1 > RESTART_SIGMAS * restart_sigma
                })
        }
    };
    let searched = if needs_search {
        search(&problem, template_rest, given.as_ref(), opts)?
    } else {
        None
    };
    let Some((energy, q, hypothesis)) = [warm, searched]
        .into_iter()
        .flatten()
        .filter(|r| r.0.is_finite())
        .min_by(|a, b| a.0.total_cmp(&b.0))
    else {
        return Err(ImageFitError::Input {
            name: "2D keypoints".into(),
            problem: "no hypothesis gave a valid hand".into(),
        });
    };
    let kp_right = param.keypoints(&q).map_err(ImageFitError::Rest)?;
    let (reprojection_px, mean_reprojection_px) =
        reprojection(camera, &kp_right, &points, &weights);
    Ok(ImageFit {
        hand: obs.hand,
        keypoints: kp_right.map(|p| obs.hand.mirror_point(p)),
        bone_lengths: param.bone_lengths(&q),
        reprojection_px,
        mean_reprojection_px,
        energy: energy as f32,
        hypothesis,
        world_given: given.is_some(),
        seconds: start.elapsed().as_secs_f32(),
        params: q,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pseudo_huber_loss_is_quadratic_then_linear() {
        let small = pseudo_huber(Vec2::new(0.01, 0.0), 3.0);
        assert!((small.x - 0.01).abs() < 1e-5);
        let big = pseudo_huber(Vec2::new(300.0, 0.0), 3.0).length_squared();
        assert!((big - 2.0 * 3.0 * 300.0).abs() / big < 0.02, "{big}");
    }

    #[test]
    fn the_viewing_rotation_maps_the_direction_onto_z() {
        for d in directions(20) {
            let r = rotation_viewing(d);
            assert!((r * d).distance(Vec3::Z) < 1e-5);
            assert!((r.determinant() - 1.0).abs() < 1e-5);
        }
    }
}

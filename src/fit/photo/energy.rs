//! The 2D fit's inputs and its energy: what a photo gives the fit ([`ImageObservation`], with
//! the noise of where it comes from, [`Origin`], [`DetectorNoise`]), its settings
//! ([`ImageFitOptions`]), and the energy [`super::image::fit_image`] minimises, term by term
//! ([`EnergyTerms`], [`energy_terms`]).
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
//!   ([`DetectorNoise`]); the hand's own skeleton in another pose binds the shape alone
//!   ([`GivenSigmas::PROPORTIONS`], [`ImageObservation::proportions`]): the proportions are
//!   what a single view cannot tell, and with them the depth follows.
//!
//! A left hand is fitted as the mirror image of a right one: mirroring camera x (x ↦ −x)
//! maps pixel u to 2·cx − u, so the observations are mirrored, a right hand is fitted and the
//! result mirrored back.

use glam::{Vec2, Vec3};

use crate::camera::pinhole::Camera;
use crate::detector::DetectedHand;
use crate::fit::error::ImageFitError;
use crate::fit::shared::params::{Parameterisation, Params};
use crate::hand::Hand;
use crate::skeleton::kinematics::NamedPose;
use crate::skeleton::{NUM_KEYPOINTS, Skeleton};

use super::prior::{
    DEFAULT_SYNERGY_SIGMA, DEFAULT_THUMB_SIGMA, GivenSigmas, ShapePrior, given_residuals,
    pose_residuals, shape_residuals, synergy_residuals, thumb_residuals,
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
    /// The hand's own skeleton in any pose and frame (a personal model's, a fit to a scan of
    /// it; metres, with its side), when known: its proportions (bone lengths, palm, thumb
    /// placement) bind the fit's shape tightly and its pose not at all
    /// ([`GivenSigmas::PROPORTIONS`]). A skeleton of the other side is mirrored.
    pub proportions: Option<Skeleton>,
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
            proportions: None,
            points_from: Origin::Detector,
            world_from: Origin::Detector,
        }
    }

    /// `self` bound to the proportions of the skeleton of its own side among `skeletons`
    /// (one person's hands), else of the first one (mirrored); to none when `skeletons` is
    /// empty.
    pub fn with_proportions_of(mut self, skeletons: &[Skeleton]) -> ImageObservation {
        let own = skeletons.iter().find(|s| s.hand() == self.hand);
        self.proportions = own.or(skeletons.first()).cloned();
        self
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
/// [`super::image::RESTART_SIGMAS`] times this.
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
    /// Start poses of the hypotheses (with given 3D keypoints, beside their own pose).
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

/// The 2D fit's energy term by term at one set of parameters: each the sum of its squared
/// residuals (in units of their σ, so [`EnergyTerms::total`] is the energy [`super::image::fit_image`]
/// minimises, a negative log posterior up to a constant).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
pub struct EnergyTerms {
    /// [`reprojection_residual`].
    pub reprojection: f32,
    /// [`shape_residuals`]: the shape prior (24 parameters, so a hand drawn from the prior
    /// costs 24 on average).
    pub shape: f32,
    /// [`pose_residuals`].
    pub pose: f32,
    /// [`synergy_residuals`] (0 when off).
    pub synergy: f32,
    /// [`thumb_residuals`] (0 when off).
    pub thumb: f32,
    /// [`given_residuals`]: given 3D keypoints and the hand's own proportions (0 without
    /// either).
    pub given: f32,
}

impl EnergyTerms {
    /// The energy: the sum of the terms.
    pub fn total(&self) -> f32 {
        self.reprojection + self.shape + self.pose + self.synergy + self.thumb + self.given
    }
}

/// Everything one energy evaluation needs.
pub(super) struct Problem<'a> {
    pub(super) param: Parameterisation,
    pub(super) camera: &'a Camera,
    pub(super) obs: [Vec2; NUM_KEYPOINTS],
    pub(super) weights: [f32; NUM_KEYPOINTS],
    pub(super) prior: &'a ShapePrior,
    pub(super) rest_q: Params,
    pub(super) given: Option<(Params, GivenSigmas)>,
    /// The parameters of [`ImageObservation::proportions`], whose shape binds the fit.
    pub(super) proportions: Option<Params>,
    /// The options, with the pixel σ of where the keypoints come from.
    pub(super) opts: ImageFitOptions,
}

impl<'a> Problem<'a> {
    /// The energy of `obs` seen by `camera`, in right-hand space (a left hand's observations
    /// mirrored about the principal point's column), each input with its own noise: the
    /// detector's landmarks and world landmarks with [`ImageFitOptions::detector`]'s.
    pub(super) fn new(
        template_rest: &Skeleton,
        camera: &'a Camera,
        obs: &ImageObservation,
        prior: &'a ShapePrior,
        opts: &ImageFitOptions,
    ) -> Result<Problem<'a>, ImageFitError> {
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
        let given_sigmas = match obs.world_from {
            Origin::Given => GivenSigmas::EXACT,
            Origin::Detector => GivenSigmas::detector(opts.detector.world_angle_sigma),
        };
        let pixel_sigma = match obs.points_from {
            Origin::Given => opts.pixel_sigma,
            Origin::Detector => opts.detector.pixel_sigma,
        };
        let param = Parameterisation::new(template_rest);
        let given = match &obs.world {
            Some(w) => {
                let w = w.map(|p| obs.hand.mirror_point(p));
                let (_, mut q, _) = Parameterisation::from_keypoints(template_rest, &w)
                    .map_err(ImageFitError::World)?;
                prior.clamp_given(&mut q);
                Some((q, given_sigmas))
            }
            None => None,
        };
        let proportions = match &obs.proportions {
            Some(skel) => {
                let right = skel.keypoints().map(|p| skel.hand().mirror_point(p));
                let (_, q, _) = Parameterisation::from_keypoints(template_rest, &right)
                    .map_err(ImageFitError::Proportions)?;
                Some(q)
            }
            None => None,
        };
        Ok(Problem {
            rest_q: param.rest_params(),
            param,
            camera,
            obs: points,
            weights,
            prior,
            given,
            proportions,
            opts: ImageFitOptions {
                pixel_sigma,
                ..opts.clone()
            },
        })
    }

    /// All residuals at `q` and where each term's end (in [`EnergyTerms`]' order), or
    /// `None` where `q` gives no valid hand.
    pub(super) fn residuals_by_term(&self, q: &Params) -> Option<(Vec<f32>, [usize; 6])> {
        let kp = self.param.keypoints(q).ok()?;
        let mut r = Vec::with_capacity(160);
        let mut ends = [0; 6];
        reprojection_residual(
            self.camera,
            &kp,
            &self.obs,
            &self.weights,
            &self.opts,
            &mut r,
        );
        ends[0] = r.len();
        shape_residuals(q, self.prior, &mut r);
        ends[1] = r.len();
        pose_residuals(q, &self.rest_q, &mut r);
        ends[2] = r.len();
        if let Some(sigma) = self.opts.synergy_sigma.filter(|s| *s > 0.0) {
            synergy_residuals(q, &self.rest_q, sigma, &mut r);
        }
        ends[3] = r.len();
        if let Some(sigma) = self.opts.thumb_sigma.filter(|s| *s > 0.0) {
            thumb_residuals(q, &self.rest_q, sigma, &mut r);
        }
        ends[4] = r.len();
        if let Some((g, sigmas)) = &self.given {
            given_residuals(q, g, *sigmas, &mut r);
        }
        if let Some(p) = &self.proportions {
            given_residuals(q, p, GivenSigmas::PROPORTIONS, &mut r);
        }
        ends[5] = r.len();
        Some((r, ends))
    }

    /// All residuals at `q`, or `None` where `q` gives no valid hand.
    pub(super) fn residuals(&self, q: &Params) -> Option<Vec<f32>> {
        self.residuals_by_term(q).map(|(r, _)| r)
    }

    /// The energy at `q` term by term, or `None` where `q` gives no valid hand.
    pub(super) fn terms(&self, q: &Params) -> Option<EnergyTerms> {
        let (r, ends) = self.residuals_by_term(q)?;
        let mut sums = [0.0f32; 6];
        let mut start = 0;
        for (sum, end) in sums.iter_mut().zip(ends) {
            *sum = r[start..end].iter().map(|v| v * v).sum();
            start = end;
        }
        let [reprojection, shape, pose, synergy, thumb, given] = sums;
        Some(EnergyTerms {
            reprojection,
            shape,
            pose,
            synergy,
            thumb,
            given,
        })
    }
}

/// The energy [`super::image::fit_image`] gives `obs` at parameters `q` (of the right hand it solves for,
/// as [`super::image::ImageFit::params`]), term by term; `None` where `q` gives no valid hand.
pub fn energy_terms(
    template_rest: &Skeleton,
    camera: &Camera,
    obs: &ImageObservation,
    prior: &ShapePrior,
    opts: &ImageFitOptions,
    q: &Params,
) -> Result<Option<EnergyTerms>, ImageFitError> {
    Ok(Problem::new(template_rest, camera, obs, prior, opts)?.terms(q))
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
}

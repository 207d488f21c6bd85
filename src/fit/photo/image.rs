//! Fitting the hand to 2D keypoints in a photo with a known pinhole camera: pose, bone
//! lengths, rotation and translation in camera coordinates (OpenCV axes), by maximum a
//! posteriori estimation over the fit's 60 parameters ([`crate::fit::shared::params`]), on
//! the energy of [`super::energy`] (its inputs and terms, re-exported here).
//!
//! The search ([`fit_image`]): the hand's rigid placement is solved for many viewing
//! directions (a sphere of hypotheses, each with its in-plane turn and depth from the 2D
//! extent) and five poses (flat, relaxed, fist, point, pinch) (or the given 3D keypoints' own pose); the
//! best few are refined over all parameters by Levenberg-Marquardt, and the lowest energy
//! wins, which settles the mirror and depth-flip ambiguities of a single view.

use std::time::Instant;

use glam::{Mat3, Quat, Vec2, Vec3};

use crate::camera::pinhole::Camera;
use crate::fit::error::ImageFitError;
use crate::fit::shared::params::{ANGLES, DIM, Params, ROTATION, SCALE, TRANSLATION};
use crate::hand::Hand;
use crate::linalg::{LmSettings, levenberg_marquardt};
use crate::skeleton::kinematics::Articulation;
use crate::skeleton::{NUM_BONES, NUM_KEYPOINTS, Skeleton};

pub use super::prior::{
    DEFAULT_SYNERGY_SIGMA, DEFAULT_THUMB_SIGMA, GIVEN_SHAPE_LIMIT_SIGMAS, GivenSigmas, SHAPE_DIM,
    ShapePrior, given_residuals, pose_residuals, shape_residuals, synergy_residuals,
    thumb_residuals,
};

use super::energy::Problem;
pub use super::energy::{
    DEFAULT_MIN_CONFIDENCE, DETECTOR_MEASURED_SIGMA, DETECTOR_PIXEL_SIGMA,
    DETECTOR_WORLD_ANGLE_SIGMA, DetectorNoise, EnergyTerms, ImageFitOptions, ImageObservation,
    Origin, PRIOR_SAMPLES, energy_terms, reprojection_residual,
};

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
    /// The final energy term by term.
    pub terms: EnergyTerms,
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

/// The search: the hand's rigid placement for every start pose (the given 3D keypoints' own
/// and [`ImageFitOptions::start_poses`]) seen from every viewing direction, the best
/// distinct few refined over all parameters; the lowest energy, or `None` when none is finite.
fn search(
    problem: &Problem,
    template_rest: &Skeleton,
) -> Result<Option<(f64, Params, String)>, ImageFitError> {
    let given = problem.given.as_ref().map(|(g, _)| g);
    let opts = &problem.opts;
    let param = &problem.param;
    let rest_q = problem.rest_q;
    let prior = problem.prior;
    let camera = problem.camera;
    let points = &problem.obs;
    let weights = &problem.weights;
    // Start shapes and poses: the prior's mean shape in each named start pose, and with given
    // 3D keypoints their own shape and pose first (a detector's world landmarks can be far
    // off, and from theirs alone the fit keeps their wrong pose). The hand's own proportions,
    // when known, replace every start's shape.
    let mut starts: Vec<(String, Params)> = Vec::new();
    if let Some(g) = given {
        let mut q = *g;
        q[ROTATION..ROTATION + 3].fill(0.0);
        starts.push(("given 3D keypoints".into(), q));
    }
    let rest_art = Articulation::of(template_rest);
    for &pose in &opts.start_poses {
        let mut q = rest_q;
        q[SCALE..ANGLES].copy_from_slice(&prior.mean);
        param.set_articulation(&mut q, &pose.articulation(&rest_art));
        starts.push((pose.name().to_string(), q));
    }
    if let Some(p) = &problem.proportions {
        for (_, q) in &mut starts {
            q[SCALE..ANGLES].copy_from_slice(&p[SCALE..ANGLES]);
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
    // The restart threshold is the keypoints' measured noise, not the σ they are fitted with.
    let restart_sigma = match obs.points_from {
        Origin::Given => opts.pixel_sigma,
        Origin::Detector => DETECTOR_MEASURED_SIGMA.min(opts.detector.pixel_sigma),
    };
    let problem = Problem::new(template_rest, camera, obs, prior, opts)?;
    let opts = &problem.opts;
    let param = &problem.param;
    let (points, weights) = (problem.obs, problem.weights);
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
        search(&problem, template_rest)?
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
    let terms = problem.terms(&q).unwrap_or_default();
    let (reprojection_px, mean_reprojection_px) =
        reprojection(camera, &kp_right, &points, &weights);
    Ok(ImageFit {
        hand: obs.hand,
        keypoints: kp_right.map(|p| obs.hand.mirror_point(p)),
        bone_lengths: param.bone_lengths(&q),
        reprojection_px,
        mean_reprojection_px,
        energy: energy as f32,
        terms,
        hypothesis,
        world_given: problem.given.is_some(),
        seconds: start.elapsed().as_secs_f32(),
        params: q,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::kinematics::NamedPose;

    #[test]
    fn the_energy_term_by_term_adds_up_to_the_fits() {
        let rest = crate::Template::bundled().unwrap().rest;
        let camera = Camera::default_for(640, 480).unwrap();
        let kp = *rest.keypoints();
        let hand = kp.map(|p| p - kp[0] + Vec3::new(0.0, 0.0, 0.5));
        let obs = ImageObservation {
            hand: Hand::Right,
            points: hand.map(|p| camera.project(p).unwrap() + Vec2::new(1.5, -1.0)),
            weights: [1.0; NUM_KEYPOINTS],
            world: None,
            proportions: None,
            points_from: Origin::Given,
            world_from: Origin::Given,
        };
        let prior = ShapePrior::synthetic(&rest, 200);
        let opts = ImageFitOptions {
            directions: 6,
            refine: 1,
            iterations: 10,
            start_poses: vec![NamedPose::Flat],
            ..Default::default()
        };
        let fit = fit_image(&rest, &camera, &obs, &prior, &opts).unwrap();
        let total = fit.terms.total();
        assert!(
            total > 0.0 && (total - fit.energy).abs() <= 1e-3 * fit.energy,
            "{fit:?}"
        );
        let again = energy_terms(&rest, &camera, &obs, &prior, &opts, &fit.params).unwrap();
        assert_eq!(again, Some(fit.terms));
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

//! The 2D fit's benchmark: synthetic photos' keypoints with exact ground truth, and the
//! field's measures of a 3D hand recovered from one view (PA-MPJPE, root-relative MPJPE,
//! reprojection error, depth error). `tests/it/fit2d.rs` and `phrit eval-fit2d` share it.
//!
//! A view: an identity drawn from the synthetic identity distribution (its own seed, so none
//! is a training identity) in a pose of the synthetic set's kinds (the named poses, and
//! random poses within the joint limits), turned by a uniformly random rotation and placed
//! 0.35-0.9 m in front of a pinhole camera with all keypoints inside the image; its
//! keypoints projected and Gaussian pixel noise added to each coordinate.

use glam::{DMat3, DVec3, Mat3, Vec2, Vec3};
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use serde::Serialize;

use crate::camera::pinhole::Camera;
use crate::camera::placement::{ViewRange, random_rotation};
use crate::data::synth::{IdentityParams, NAMED, random_deltas};
use crate::fit::error::ImageFitError;
use crate::fit::photo::image::{ImageFitOptions, ImageObservation, Origin, ShapePrior, fit_image};
use crate::hand::Hand;
use crate::skeleton::kinematics::{Articulation, apply_deltas, forward};
use crate::skeleton::{NUM_KEYPOINTS, Skeleton, SkeletonError};

/// One synthetic photo's ground truth and observations.
#[derive(Clone, Debug)]
pub struct SyntheticView {
    /// A label (pose name and view index).
    pub name: String,
    /// The camera.
    pub camera: Camera,
    /// Which hand.
    pub hand: Hand,
    /// True keypoints in camera coordinates (m).
    pub keypoints: [Vec3; NUM_KEYPOINTS],
    /// The projected keypoints with noise (pixels).
    pub observed: [Vec2; NUM_KEYPOINTS],
    /// The same hand's keypoints moved by an unknown rigid motion (as MediaPipe's world
    /// landmarks are), for fits given the bone lengths.
    pub world: [Vec3; NUM_KEYPOINTS],
}

/// `n` synthetic views with `noise_px` pixel noise (σ per coordinate), from `seed`; every
/// third view is a left hand, cameras alternate between a 640×480 one (f = 600 px) and the
/// default camera of a 1280×720 image.
pub fn synthetic_views(
    template_rest: &Skeleton,
    n: usize,
    noise_px: f32,
    seed: u64,
) -> Result<Vec<SyntheticView>, SkeletonError> {
    let noise = Normal::new(0.0f32, noise_px.max(0.0))
        .unwrap_or_else(|_| unreachable!("a non-negative σ is valid"));
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(
            seed.wrapping_mul(0x9e37_79b9).wrapping_add(i as u64),
        );
        let id = IdentityParams::sample(&mut rng, template_rest);
        let id_rest = Skeleton::new(id.rest_keypoints(template_rest)?, Hand::Right)?;
        let (pose_name, deltas) = if i % 2 == 0 {
            let p = NAMED[(i / 2) % NAMED.len()];
            (p.name().to_string(), p.deltas())
        } else {
            (format!("random-{i}"), random_deltas(&mut rng))
        };
        let art = apply_deltas(&Articulation::of(&id_rest), &deltas);
        let hand = if i % 3 == 2 { Hand::Left } else { Hand::Right };
        let local = forward(&id_rest, &art, None).map(|p| hand.mirror_point(p));
        let camera = if i % 2 == 0 {
            vga_camera()
        } else {
            Camera::default_for(1280, 720)
                .unwrap_or_else(|_| unreachable!("the default camera is valid"))
        };
        let Some((keypoints, observed)) = photograph(&camera, &local, &noise, &mut rng) else {
            continue;
        };
        let world_rot = random_rotation(&mut rng);
        let world = keypoints.map(|p| world_rot * p + Vec3::new(0.3, -1.0, 2.0));
        out.push(SyntheticView {
            name: format!("{i:02}-{pose_name}"),
            camera,
            hand,
            keypoints,
            observed,
            world,
        });
    }
    Ok(out)
}

/// The benchmark cameras' 640×480 pinhole camera (f = 600 px, centred).
pub fn vga_camera() -> Camera {
    Camera::new(600.0, 600.0, 320.0, 240.0, 640, 480)
        .unwrap_or_else(|_| unreachable!("the camera is valid"))
}

/// Keypoints `local` placed at random in `camera`'s view (turned at random, their centre
/// 0.35-0.9 m deep, within the middle 30-70 % of the image, every keypoint inside it) and
/// projected with `noise` added to each pixel coordinate: the camera-space keypoints and the
/// observed pixels, or `None` where no placement fitted. Draws the placement, then the noise
/// of each keypoint's x and y, from `rng`.
pub fn photograph(
    camera: &Camera,
    local: &[Vec3; NUM_KEYPOINTS],
    noise: &Normal<f32>,
    rng: &mut impl rand::Rng,
) -> Option<([Vec3; NUM_KEYPOINTS], [Vec2; NUM_KEYPOINTS])> {
    let range = ViewRange {
        depth: 0.35..0.9,
        across: 0.3..0.7,
    };
    let placement = camera.place_in_view(local, &range, rng)?;
    let keypoints = local.map(|p| placement.apply(p));
    let observed = keypoints.map(|p| {
        camera.project(p).unwrap_or(Vec2::ZERO) + Vec2::new(noise.sample(rng), noise.sample(rng))
    });
    Some((keypoints, observed))
}

/// The largest-eigenvalue unit eigenvector of a symmetric 4×4 matrix
/// ([`crate::geometry::symmetric_eigen`]).
fn top_eigenvector(a: [[f64; 4]; 4]) -> [f64; 4] {
    let (values, v) = crate::geometry::symmetric_eigen(a.iter().map(|r| r.to_vec()).collect());
    let best = (0..4)
        .max_by(|&i, &j| values[i].total_cmp(&values[j]))
        .unwrap_or(0);
    [v[0][best], v[1][best], v[2][best], v[3][best]]
}

/// The similarity transform (scale s, rotation R, translation t) minimising
/// Σ‖s·R·aᵢ + t − bᵢ‖² (Horn's closed-form quaternion solution with Umeyama's scale).
pub fn similarity_align(a: &[Vec3], b: &[Vec3]) -> (f32, Mat3, Vec3) {
    let n = a.len().min(b.len()).max(1) as f64;
    let ca = a.iter().map(|p| p.as_dvec3()).sum::<DVec3>() / n;
    let cb = b.iter().map(|p| p.as_dvec3()).sum::<DVec3>() / n;
    let mut s = [[0.0f64; 3]; 3];
    let mut var_a = 0.0;
    for (p, q) in a.iter().zip(b) {
        let (p, q) = (p.as_dvec3() - ca, q.as_dvec3() - cb);
        var_a += p.length_squared();
        for (i, pi) in p.to_array().into_iter().enumerate() {
            for (j, qj) in q.to_array().into_iter().enumerate() {
                s[i][j] += pi * qj;
            }
        }
    }
    let [[sxx, sxy, sxz], [syx, syy, syz], [szx, szy, szz]] = s;
    let nmat = [
        [sxx + syy + szz, syz - szy, szx - sxz, sxy - syx],
        [syz - szy, sxx - syy - szz, sxy + syx, szx + sxz],
        [szx - sxz, sxy + syx, -sxx + syy - szz, syz + szy],
        [sxy - syx, szx + sxz, syz + szy, -sxx - syy + szz],
    ];
    let [w, x, y, z] = top_eigenvector(nmat);
    let rot = DMat3::from_quat(glam::DQuat::from_xyzw(x, y, z, w).normalize());
    let dot: f64 = a
        .iter()
        .zip(b)
        .map(|(p, q)| (rot * (p.as_dvec3() - ca)).dot(q.as_dvec3() - cb))
        .sum();
    let scale = if var_a > 0.0 { dot / var_a } else { 1.0 };
    let t = cb - rot * ca * scale;
    (scale as f32, rot.as_mat3(), t.as_vec3())
}

/// Mean keypoint distance after the best similarity alignment of `pred` onto `truth`
/// (PA-MPJPE, m).
pub fn pa_mpjpe(pred: &[Vec3; NUM_KEYPOINTS], truth: &[Vec3; NUM_KEYPOINTS]) -> f32 {
    let (s, r, t) = similarity_align(pred, truth);
    mean_distance(&pred.map(|p| s * (r * p) + t), truth)
}

/// Mean keypoint distance with both hands' wrists moved to the origin (root-relative MPJPE,
/// no alignment, m).
pub fn root_relative_mpjpe(pred: &[Vec3; NUM_KEYPOINTS], truth: &[Vec3; NUM_KEYPOINTS]) -> f32 {
    mean_distance(&pred.map(|p| p - pred[0]), &truth.map(|p| p - truth[0]))
}

/// Mean distance between corresponding keypoints (m).
pub fn mean_distance(a: &[Vec3; NUM_KEYPOINTS], b: &[Vec3; NUM_KEYPOINTS]) -> f32 {
    a.iter().zip(b).map(|(p, q)| p.distance(*q)).sum::<f32>() / NUM_KEYPOINTS as f32
}

/// Relative error of the keypoints' mean depth.
pub fn depth_error(pred: &[Vec3; NUM_KEYPOINTS], truth: &[Vec3; NUM_KEYPOINTS]) -> f32 {
    let z = |k: &[Vec3; NUM_KEYPOINTS]| k.iter().map(|p| p.z).sum::<f32>() / NUM_KEYPOINTS as f32;
    (z(pred) - z(truth)).abs() / z(truth)
}

/// One view's scores.
#[derive(Clone, Debug, Serialize)]
pub struct ViewScores {
    /// The view.
    pub name: String,
    /// PA-MPJPE (mm).
    pub pa_mpjpe_mm: f32,
    /// Root-relative MPJPE (mm).
    pub root_relative_mm: f32,
    /// Mean keypoint distance in camera coordinates (mm).
    pub absolute_mm: f32,
    /// Mean reprojection error against the noisy observations (px).
    pub reprojection_px: f32,
    /// Relative error of the mean depth (fraction).
    pub depth_error: f32,
    /// Fit time (ms).
    pub ms: f32,
}

/// What each view's fit is given besides its 2D keypoints.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Given3d {
    /// Nothing more.
    Nothing,
    /// Its 3D keypoints in another frame: the bone lengths and the joint angles
    /// (`phrit fit --keypoints`).
    Keypoints,
    /// The hand's own proportions, its pose left free (`phrit fit --proportions`).
    Proportions,
}

/// Scores over a set of views: means and the worst view of each.
#[derive(Clone, Debug, Serialize)]
pub struct EvalSummary {
    /// What the fits were given besides the 2D keypoints.
    pub given: Given3d,
    /// Views fitted.
    pub views: usize,
    /// Mean PA-MPJPE (mm).
    pub pa_mpjpe_mm: f32,
    /// Worst PA-MPJPE (mm).
    pub worst_pa_mpjpe_mm: f32,
    /// Mean root-relative MPJPE (mm).
    pub root_relative_mm: f32,
    /// Worst root-relative MPJPE (mm).
    pub worst_root_relative_mm: f32,
    /// Mean absolute MPJPE in camera coordinates (mm).
    pub absolute_mm: f32,
    /// Mean reprojection error (px).
    pub reprojection_px: f32,
    /// Worst view's mean reprojection error (px).
    pub worst_reprojection_px: f32,
    /// Mean relative depth error.
    pub depth_error: f32,
    /// Worst relative depth error.
    pub worst_depth_error: f32,
    /// Mean fit time (ms).
    pub ms: f32,
    /// Per view.
    pub per_view: Vec<ViewScores>,
}

/// Fits every view, given what `given` says of its own 3D keypoints, and scores it against
/// the truth.
pub fn evaluate(
    template_rest: &Skeleton,
    views: &[SyntheticView],
    prior: &ShapePrior,
    opts: &ImageFitOptions,
    given: Given3d,
) -> Result<EvalSummary, ImageFitError> {
    let mut per_view = Vec::with_capacity(views.len());
    for v in views {
        let obs = ImageObservation {
            hand: v.hand,
            points: v.observed,
            weights: [1.0; NUM_KEYPOINTS],
            world: (given == Given3d::Keypoints).then_some(v.world),
            proportions: match given {
                Given3d::Proportions => {
                    Some(Skeleton::new(v.world, v.hand).map_err(ImageFitError::Proportions)?)
                }
                _ => None,
            },
            points_from: Origin::Given,
            world_from: Origin::Given,
        };
        let fit = fit_image(template_rest, &v.camera, &obs, prior, opts)?;
        per_view.push(ViewScores {
            name: v.name.clone(),
            pa_mpjpe_mm: pa_mpjpe(&fit.keypoints, &v.keypoints) * 1e3,
            root_relative_mm: root_relative_mpjpe(&fit.keypoints, &v.keypoints) * 1e3,
            absolute_mm: mean_distance(&fit.keypoints, &v.keypoints) * 1e3,
            reprojection_px: fit.mean_reprojection_px,
            depth_error: depth_error(&fit.keypoints, &v.keypoints),
            ms: fit.seconds * 1e3,
        });
    }
    let n = per_view.len().max(1) as f32;
    let mean = |f: fn(&ViewScores) -> f32| per_view.iter().map(f).sum::<f32>() / n;
    let worst = |f: fn(&ViewScores) -> f32| per_view.iter().map(f).fold(0.0f32, f32::max);
    Ok(EvalSummary {
        given,
        views: per_view.len(),
        pa_mpjpe_mm: mean(|s| s.pa_mpjpe_mm),
        worst_pa_mpjpe_mm: worst(|s| s.pa_mpjpe_mm),
        root_relative_mm: mean(|s| s.root_relative_mm),
        worst_root_relative_mm: worst(|s| s.root_relative_mm),
        absolute_mm: mean(|s| s.absolute_mm),
        reprojection_px: mean(|s| s.reprojection_px),
        worst_reprojection_px: worst(|s| s.reprojection_px),
        depth_error: mean(|s| s.depth_error),
        worst_depth_error: worst(|s| s.depth_error),
        ms: mean(|s| s.ms),
        per_view,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Quat;

    #[test]
    fn the_similarity_alignment_undoes_a_similarity() {
        let a: Vec<Vec3> = (0..21)
            .map(|i| Vec3::new((i as f32).sin(), (i as f32 * 0.7).cos(), i as f32 * 0.05))
            .collect();
        let q = Quat::from_axis_angle(Vec3::new(0.3, -0.5, 0.8).normalize(), 2.4);
        let b: Vec<Vec3> = a
            .iter()
            .map(|&p| 1.7 * (q * p) + Vec3::new(0.1, 2.0, -3.0))
            .collect();
        let (s, r, t) = similarity_align(&a, &b);
        assert!((s - 1.7).abs() < 1e-4, "{s}");
        for (p, q) in a.iter().zip(&b) {
            assert!((s * (r * *p) + t).distance(*q) < 1e-4);
        }
    }

    #[test]
    fn views_are_inside_their_images_and_noisy() {
        let rest = crate::Template::bundled().unwrap().rest;
        let views = synthetic_views(&rest, 6, 2.0, 3).unwrap();
        assert_eq!(views.len(), 6);
        for v in &views {
            let mut err = 0.0;
            for (p, o) in v.keypoints.iter().zip(&v.observed) {
                err += v.camera.project(*p).unwrap().distance(*o);
            }
            assert!(err / 21.0 > 0.5 && err / 21.0 < 6.0, "{}", err / 21.0);
        }
        assert!(views.iter().any(|v| v.hand == Hand::Left));
    }
}

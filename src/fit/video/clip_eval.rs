//! A video's fit on real hands with 3D truth: each hand of a photo set, its own proportions
//! at the template's rest angles, moving through the motion module's synthetic clip (named
//! poses eased one into the next, the hand turning and drifting about 40 cm in front of the
//! camera; [`crate::motion::synthetic`]), seen by a 640×480 camera (f = 600 px) with pixel
//! noise, and lifted to a clip as `phrit track FOLDER` lifts another tool's keypoints
//! ([`VideoFitter::for_keypoints`], its recording, [`crate::motion::clean()`]). Each frame of
//! the clean clip is scored against the truth as a photo's fit is. `phrit eval-photos
//! --clip-frames N` prints it.

use glam::{Vec2, Vec3};
use rand::SeedableRng;
use rand_distr::{Distribution, Normal};
use serde::Serialize;

use super::{VideoFitOptions, VideoFitter};
use crate::fit::photo::image::{ImageFitOptions, ShapePrior};
use crate::fit::photo::image_eval::vga_camera;
use crate::fit::photo::keypoints2d::Keypoints2d;
use crate::fit::photo::photo_eval::HandScores;
use crate::fit::photo::photo_eval::{PhotoEvalError, TruthPhoto};
use crate::hand::Hand;
use crate::motion::synthetic::{SYNTHETIC_FPS, synthetic_frames};
use crate::motion::{CleanOptions, clean};
use crate::skeleton::kinematics::{Articulation, forward};
use crate::skeleton::{NUM_KEYPOINTS, Skeleton};

/// One real hand moving through a clip: the truth and what the camera saw.
#[derive(Clone, Debug)]
pub struct TruthClip {
    /// The photo and hand it comes from.
    pub name: String,
    /// The subject's hand.
    pub hand: Hand,
    /// The hand's skeleton at the template's rest angles (its proportions).
    pub skeleton: Skeleton,
    /// Each frame's true keypoints in camera coordinates (m).
    pub keypoints: Vec<[Vec3; NUM_KEYPOINTS]>,
    /// Each frame's projected keypoints with noise (px; NaN outside the image).
    pub observed: Vec<[Vec2; NUM_KEYPOINTS]>,
}

/// Each hand of `photos` moving through a clip of `frames` frames at
/// [`SYNTHETIC_FPS`] (its own seeded sequence of poses, from `seed`), seen by
/// [`vga_camera`] with Gaussian noise of σ `noise_px` per coordinate; keypoints that fall
/// outside the image are missing, as a detector would not see them. A left hand's clip is
/// the mirror image of a right one's.
pub fn real_hand_clips(
    photos: &[TruthPhoto],
    template_rest: &Skeleton,
    frames: usize,
    noise_px: f32,
    seed: u64,
) -> Result<Vec<TruthClip>, PhotoEvalError> {
    let camera = vga_camera();
    let noise = Normal::new(0.0f32, noise_px.max(0.0))
        .unwrap_or_else(|_| unreachable!("a non-negative σ is valid"));
    let rest_angles = Articulation::of(template_rest);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::new();
    for photo in photos {
        let stem = photo.stem();
        for h in &photo.hands {
            let name = format!("{stem}-{}", h.hand);
            let bad = |e: crate::skeleton::SkeletonError| {
                PhotoEvalError::Input(format!("{name}: the true keypoints: {e}"))
            };
            let right = Skeleton::new(h.keypoints.map(|p| h.hand.mirror_point(p)), Hand::Right)
                .map_err(bad)?;
            let rest =
                Skeleton::new(forward(&right, &rest_angles, None), Hand::Right).map_err(bad)?;
            let clip_seed = seed.wrapping_add(out.len() as u64 + 1);
            let keypoints: Vec<[Vec3; NUM_KEYPOINTS]> = synthetic_frames(&rest, clip_seed, frames)
                .into_iter()
                .map(|f| f.map(|p| h.hand.mirror_point(p)))
                .collect();
            let observed = keypoints
                .iter()
                .map(|f| {
                    f.map(|p| {
                        let q = camera.project(p).unwrap_or(Vec2::NAN)
                            + Vec2::new(noise.sample(&mut rng), noise.sample(&mut rng));
                        let inside = q.x >= 0.0
                            && q.y >= 0.0
                            && q.x < camera.width as f32
                            && q.y < camera.height as f32;
                        if inside { q } else { Vec2::NAN }
                    })
                })
                .collect();
            let skeleton = Skeleton::new(rest.keypoints().map(|p| h.hand.mirror_point(p)), h.hand)
                .map_err(bad)?;
            out.push(TruthClip {
                name,
                hand: h.hand,
                skeleton,
                keypoints,
                observed,
            });
        }
    }
    Ok(out)
}

/// How a clip's frames are fitted, for [`evaluate_clips`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ClipMethod {
    /// Each frame its own shape from the population prior, then the clean-up's one skeleton
    /// (`phrit track --each-frame-shape`).
    EachFrame,
    /// One shape for the clip, its own ([`VideoFitter::share_shape`]; the default).
    ClipShape,
    /// The hand's own proportions given (`phrit track --proportions`).
    Proportions,
}

impl ClipMethod {
    /// Every method, in the report's order.
    pub const ALL: [ClipMethod; 3] = [
        ClipMethod::EachFrame,
        ClipMethod::ClipShape,
        ClipMethod::Proportions,
    ];

    /// The report's label.
    pub fn label(self) -> &'static str {
        match self {
            ClipMethod::EachFrame => "each frame its own shape, then one skeleton",
            ClipMethod::ClipShape => "one shape for the clip (default)",
            ClipMethod::Proportions => "the hand's own proportions given",
        }
    }
}

/// One clip's scores.
#[derive(Clone, Debug, Serialize)]
pub struct ClipEntry {
    /// The clip (photo and hand).
    pub name: String,
    /// Mean PA-MPJPE over its frames (mm).
    pub pa_mpjpe_mm: f32,
    /// Mean relative error of the wrist's depth.
    pub wrist_depth_error: f32,
}

/// One method's scores over every frame of every clip, each frame of the clean clip
/// against the truth.
#[derive(Clone, Debug, Serialize)]
pub struct ClipScores {
    /// The method.
    pub method: String,
    /// Clips.
    pub clips: usize,
    /// Frames scored.
    pub frames: usize,
    /// Mean PA-MPJPE (mm).
    pub pa_mpjpe_mm: f32,
    /// Worst frame's PA-MPJPE (mm).
    pub worst_pa_mpjpe_mm: f32,
    /// Mean root-relative MPJPE (mm).
    pub root_relative_mm: f32,
    /// Mean relative error of the wrist's depth.
    pub wrist_depth_error: f32,
    /// Worst frame's.
    pub worst_wrist_depth_error: f32,
    /// Frames whose wrist depth is within 5 %.
    pub frames_depth_within_5pct: usize,
    /// Mean distance of the clean clip's projected keypoints from those the camera saw (px):
    /// whether its one skeleton still matches the images.
    pub reprojection_px: f32,
    /// Per clip.
    pub per_clip: Vec<ClipEntry>,
}

/// Lifts every clip with `method` (the 2D fit's `prior` and `opts`), cleans it with the
/// default clean-up, and scores each frame. `from_detector`: the keypoints are fitted as
/// phrit's detector's landmarks are (at its noise, [`crate::fit::photo::image::Origin::Detector`];
/// without world landmarks), else as a keypoint file's.
pub fn evaluate_clips(
    template_rest: &Skeleton,
    clips: &[TruthClip],
    prior: &ShapePrior,
    opts: &ImageFitOptions,
    method: ClipMethod,
    from_detector: bool,
) -> Result<ClipScores, PhotoEvalError> {
    use rayon::prelude::*;
    let camera = vga_camera();
    let lifted: Vec<Vec<[Vec3; NUM_KEYPOINTS]>> = clips
        .par_iter()
        .map(|clip| {
            let options = VideoFitOptions {
                fit: opts.clone(),
                clip_shape: method == ClipMethod::ClipShape,
                proportions: (method == ClipMethod::Proportions)
                    .then(|| clip.skeleton.clone())
                    .into_iter()
                    .collect(),
                ..VideoFitOptions::default()
            };
            let mut fitter =
                VideoFitter::for_keypoints(camera, template_rest, prior.clone(), options);
            for (i, points) in clip.observed.iter().enumerate() {
                let seen = Keypoints2d {
                    hand: clip.hand,
                    points: *points,
                    confidence: points.map(|p| if p.is_finite() { 1.0 } else { 0.0 }),
                    image_size: Some((camera.width, camera.height)),
                    format: "phrit".into(),
                    from_detector,
                    notes: Vec::new(),
                };
                fitter.push_keypoints(&[seen], i as f32 / SYNTHETIC_FPS);
            }
            let fail = |e: String| PhotoEvalError::Fit(format!("the clip of {}: {e}", clip.name));
            let raw = fitter.recording().map_err(|e| fail(e.to_string()))?;
            let (clean_clip, _) =
                clean(&raw, &CleanOptions::default()).map_err(|e| fail(e.to_string()))?;
            clean_clip
                .hands
                .into_iter()
                .find(|t| t.hand == clip.hand)
                .map(|t| t.frames)
                .ok_or_else(|| fail("no frame was fitted".into()))
        })
        .collect::<Result<_, _>>()?;
    let mut pa = Vec::new();
    let mut root = Vec::new();
    let mut depth = Vec::new();
    let mut reprojection = Vec::new();
    let mut per_clip = Vec::new();
    for (clip, frames) in clips.iter().zip(&lifted) {
        let first = pa.len();
        for ((pred, truth), seen) in frames.iter().zip(&clip.keypoints).zip(&clip.observed) {
            let scores = HandScores::of(pred, truth, true);
            pa.push(scores.pa_mpjpe_mm);
            root.extend(scores.root_relative_mm);
            depth.extend(scores.wrist_depth_error);
            let off: Vec<f32> = pred
                .iter()
                .zip(seen)
                .filter(|(_, s)| s.is_finite())
                .filter_map(|(p, s)| camera.project(*p).map(|q| q.distance(*s)))
                .collect();
            if !off.is_empty() {
                reprojection.push(off.iter().sum::<f32>() / off.len() as f32);
            }
        }
        per_clip.push(ClipEntry {
            name: clip.name.clone(),
            pa_mpjpe_mm: mean(&pa[first..]),
            wrist_depth_error: mean(&depth[first..]),
        });
    }
    let worst = |v: &[f32]| v.iter().copied().fold(0.0, f32::max);
    Ok(ClipScores {
        method: method.label().to_string(),
        clips: clips.len(),
        frames: pa.len(),
        pa_mpjpe_mm: mean(&pa),
        worst_pa_mpjpe_mm: worst(&pa),
        root_relative_mm: mean(&root),
        wrist_depth_error: mean(&depth),
        worst_wrist_depth_error: worst(&depth),
        frames_depth_within_5pct: depth.iter().filter(|d| **d <= 0.05).count(),
        reprojection_px: mean(&reprojection),
        per_clip,
    })
}

/// The mean of `v` (0 for none).
fn mean(v: &[f32]) -> f32 {
    if v.is_empty() {
        0.0
    } else {
        v.iter().sum::<f32>() / v.len() as f32
    }
}

//! The photo fit on real photos with 3D truth: a photo set (`truth.json` beside its images:
//! each image's pinhole camera and each hand's 21 keypoints in camera coordinates) and the
//! field's measures of every way phrit recovers those hands from one view: the detector's own
//! world landmarks, the fit from the pixels (with and without the world landmarks as its 3D
//! prior), the same from a box around each hand (the landmark model alone, as `--box` runs it,
//! which reaches the hands the palm detector misses), and the fit from the true 2D keypoints;
//! and the same real hands seen again from random views ([`real_pose_views`]).
//! `phrit eval-photos` prints them.
//!
//! A truth hand is matched to the detection whose landmarks lie nearest its projected
//! keypoints (each detection used once, and only within a quarter of the hand's image size);
//! a hand with no such detection is missed, which the report counts.

use std::path::{Path, PathBuf};

use glam::{Vec2, Vec3};
use rand::SeedableRng;
use rand_distr::Normal;
use serde::{Deserialize, Serialize};

use crate::camera::pinhole::Camera;
use crate::detector::{DetectedHand, Detector, HandBox};
use crate::files::FileError;
use crate::fit::error::ImageFitError;
use crate::fit::photo::image::{
    EnergyTerms, ImageFit, ImageFitOptions, ImageObservation, Origin, ShapePrior, energy_terms,
    fit_image, fit_image_from,
};
use crate::fit::photo::image_eval::{
    SyntheticView, pa_mpjpe, photograph, root_relative_mpjpe, vga_camera,
};
use crate::fit::shared::params::{ANGLES, DIM, Parameterisation};
use crate::hand::Hand;
use crate::skeleton::{NUM_KEYPOINTS, Skeleton};

/// Largest `truth.json` read (bytes).
pub const MAX_TRUTH_BYTES: u64 = 16 << 20;

/// One hand's truth in a photo.
#[derive(Clone, Debug)]
pub struct TruthHand {
    /// The subject's hand.
    pub hand: Hand,
    /// Its 21 keypoints in camera coordinates (m, OpenCV axes, MediaPipe order).
    pub keypoints: [Vec3; NUM_KEYPOINTS],
}

/// One photo of a set: the image file, its camera and its hands.
#[derive(Clone, Debug)]
pub struct TruthPhoto {
    /// The image file.
    pub path: PathBuf,
    /// Where the photo comes from (dataset, sequence, frame), for the report.
    pub source: String,
    /// The photo's camera.
    pub camera: Camera,
    /// The hands with 3D truth.
    pub hands: Vec<TruthHand>,
}

impl TruthPhoto {
    /// The image file's name without its extension, to name its hands in reports.
    pub fn stem(&self) -> String {
        self.path
            .file_stem()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default()
    }
}

/// `truth.json`'s layout.
#[derive(Deserialize)]
struct TruthFile {
    images: Vec<TruthFileImage>,
}

/// One image of `truth.json`.
#[derive(Deserialize)]
struct TruthFileImage {
    image: String,
    #[serde(default)]
    source: String,
    camera: serde_json::Value,
    hands: Vec<TruthFileHand>,
}

/// One hand of `truth.json`.
#[derive(Deserialize)]
struct TruthFileHand {
    hand: String,
    keypoints: Vec<[f32; 3]>,
}

/// Reads a photo set: `dir/truth.json` and the images it names (checked to exist).
pub fn read_photo_set(dir: &Path) -> Result<Vec<TruthPhoto>, FileError> {
    let path = dir.join("truth.json");
    let name = path.display().to_string();
    let len = std::fs::metadata(&path)
        .map_err(|e| FileError::io(&name, e))?
        .len();
    if len > MAX_TRUTH_BYTES {
        return Err(FileError::invalid(
            &name,
            format!("{len} bytes; a photo set's truth is at most {MAX_TRUTH_BYTES}"),
        ));
    }
    let text = std::fs::read_to_string(&path).map_err(|e| FileError::io(&name, e))?;
    let file: TruthFile = serde_json::from_str(&text).map_err(|e| {
        FileError::invalid(
            &name,
            format!(
                "not a photo set ({e}); expected {{\"images\": [{{\"image\", \"camera\", \"hands\": [{{\"hand\", \"keypoints\"}}]}}]}}"
            ),
        )
    })?;
    let mut photos = Vec::with_capacity(file.images.len());
    for im in file.images {
        let at = |problem: String| FileError::invalid(&name, format!("{}: {problem}", im.image));
        let camera =
            Camera::parse(&im.camera.to_string(), "camera").map_err(|e| at(e.to_string()))?;
        let mut hands = Vec::with_capacity(im.hands.len());
        for h in &im.hands {
            let hand = match h.hand.as_str() {
                "left" => Hand::Left,
                "right" => Hand::Right,
                other => return Err(at(format!("hand \"{other}\" is not left or right"))),
            };
            let keypoints: [Vec3; NUM_KEYPOINTS] =
                <[[f32; 3]; NUM_KEYPOINTS]>::try_from(h.keypoints.as_slice())
                    .map_err(|_| {
                        at(format!(
                            "the {hand} hand has {} keypoints, not {NUM_KEYPOINTS}",
                            h.keypoints.len()
                        ))
                    })?
                    .map(Vec3::from_array);
            if keypoints.iter().any(|p| !p.is_finite() || p.z <= 0.0) {
                return Err(at(format!(
                    "the {hand} hand has a keypoint that is not finite or not in front of the camera"
                )));
            }
            hands.push(TruthHand { hand, keypoints });
        }
        let path = dir.join(&im.image);
        if !path.is_file() {
            return Err(at("the image file is missing".to_string()));
        }
        photos.push(TruthPhoto {
            path,
            source: im.source,
            camera,
            hands,
        });
    }
    Ok(photos)
}

/// One way of recovering the hands, scored on every hand it recovered.
#[derive(Clone, Debug, Serialize)]
pub struct MethodScores {
    /// What it is given.
    pub method: String,
    /// Hands scored (the others were missed by the detector).
    pub hands: usize,
    /// Mean PA-MPJPE (mm).
    pub pa_mpjpe_mm: f32,
    /// Worst PA-MPJPE (mm).
    pub worst_pa_mpjpe_mm: f32,
    /// Mean root-relative MPJPE (mm); absent for hand-centred keypoints (world landmarks).
    pub root_relative_mm: Option<f32>,
    /// Mean relative error of the wrist's depth; absent where there is no depth.
    pub wrist_depth_error: Option<f32>,
    /// Worst relative error of the wrist's depth.
    pub worst_wrist_depth_error: Option<f32>,
    /// Per hand (`None` where the hand was missed).
    pub per_hand: Vec<Option<HandScores>>,
}

/// One hand's scores under one method.
#[derive(Clone, Debug, Serialize)]
pub struct HandScores {
    /// PA-MPJPE (mm).
    pub pa_mpjpe_mm: f32,
    /// Root-relative MPJPE (mm), where the keypoints are in camera coordinates.
    pub root_relative_mm: Option<f32>,
    /// Relative error of the wrist's depth, where the keypoints are in camera coordinates.
    pub wrist_depth_error: Option<f32>,
}

impl HandScores {
    /// Scores camera-space keypoints (`camera_space`) or hand-centred ones against the truth.
    pub(crate) fn of(
        pred: &[Vec3; NUM_KEYPOINTS],
        truth: &[Vec3; NUM_KEYPOINTS],
        camera_space: bool,
    ) -> Self {
        HandScores {
            pa_mpjpe_mm: pa_mpjpe(pred, truth) * 1e3,
            root_relative_mm: camera_space.then(|| root_relative_mpjpe(pred, truth) * 1e3),
            wrist_depth_error: camera_space.then(|| (pred[0].z - truth[0].z).abs() / truth[0].z),
        }
    }
}

/// A hand of the set as the report lists it.
#[derive(Clone, Debug, Serialize)]
pub struct HandEntry {
    /// The image file's name.
    pub image: String,
    /// Where it comes from.
    pub source: String,
    /// The subject's hand.
    pub hand: String,
    /// The detector's side for it (`None`: missed).
    pub detected_as: Option<String>,
    /// The median distance of the detector's landmarks from the projected truth (px).
    pub detection_px: Option<f32>,
    /// The landmark model's side for it in a box around its true keypoints
    /// ([`Detector::hand_in_box`]; `None`: it saw no hand there).
    pub boxed_as: Option<String>,
    /// The median distance of those boxed landmarks from the projected truth (px).
    pub boxed_px: Option<f32>,
    /// The RMS difference (rad) between the joint angles of the detector's world landmarks and
    /// the truth's (the fit's 2D-fit parameters), which [`crate::fit::photo::image::DetectorNoise::world_angle_sigma`]
    /// stands for.
    pub world_angle_rms_rad: Option<f32>,
    /// The energy of the fit from the true 2D keypoints against the same energy at the truth.
    pub energy: HandEnergy,
}

/// Where the fit from a hand's true 2D keypoints ends against where the truth lies, in its
/// energy: if the truth cost less, the search would have missed it; where it costs more, the
/// energy itself (its priors) sets the error.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct HandEnergy {
    /// The energy at the fit, term by term.
    pub fit: EnergyTerms,
    /// The fit's PA-MPJPE (mm).
    pub fit_pa_mpjpe_mm: f32,
    /// The same energy at the fit bound to the true 3D keypoints (their joint angles, and their
    /// shape within [`crate::fit::photo::image::GIVEN_SHAPE_LIMIT_SIGMAS`] of the prior's),
    /// as near the truth as the fit's skeleton comes.
    pub truth: EnergyTerms,
    /// That bound fit's PA-MPJPE (mm).
    pub truth_pa_mpjpe_mm: f32,
    /// The fit refined from the bound one on the plain energy: where it ends (mm PA-MPJPE).
    pub refined_pa_mpjpe_mm: f32,
    /// That refined fit's energy.
    pub refined_energy: f32,
}

/// The RMS difference (rad) of the joint angles of two skeletons of one side, `None` where
/// either is degenerate.
fn joint_angle_rms(
    template_rest: &Skeleton,
    hand: Hand,
    a: &[Vec3; NUM_KEYPOINTS],
    b: &[Vec3; NUM_KEYPOINTS],
) -> Option<f32> {
    let angles = |k: &[Vec3; NUM_KEYPOINTS]| {
        Parameterisation::from_keypoints(template_rest, &k.map(|p| hand.mirror_point(p)))
            .ok()
            .map(|(_, q, _)| q)
    };
    let (qa, qb) = (angles(a)?, angles(b)?);
    let sq: f32 = (ANGLES..DIM).map(|i| (qa[i] - qb[i]).powi(2)).sum();
    Some((sq / (DIM - ANGLES) as f32).sqrt())
}

/// The whole report of `phrit eval-photos`.
#[derive(Clone, Debug, Serialize)]
pub struct PhotoEvalReport {
    /// Photos.
    pub photos: usize,
    /// Hands with 3D truth.
    pub hands: usize,
    /// Hands the detector reported, matched to a truth hand or not.
    pub detections: usize,
    /// Truth hands the detector found.
    pub detected: usize,
    /// Of those, the ones given the right side.
    pub right_side: usize,
    /// The hands.
    pub per_hand: Vec<HandEntry>,
    /// Each method's scores.
    pub methods: Vec<MethodScores>,
}

/// The methods compared, in the report's order.
pub const METHODS: [&str; 11] = [
    "detector's world landmarks",
    "pixels: 2D + world landmarks (fit --image)",
    "pixels: 2D landmarks only",
    "true 2D keypoints",
    "true 2D + detector's world landmarks",
    "a box given: world landmarks",
    "a box given: 2D + world (fit --image --box)",
    "a box given: 2D landmarks only",
    "true 2D + the hand's own proportions",
    "pixels: 2D + world + own proportions",
    "a box given: 2D + world + own proportions",
];

/// Mean and worst of the present values.
fn mean_worst(values: impl Iterator<Item = f32> + Clone) -> (f32, f32, usize) {
    let n = values.clone().count();
    let mean = values.clone().sum::<f32>() / n.max(1) as f32;
    (mean, values.fold(0.0, f32::max), n)
}

/// Summarises one method's per-hand scores.
fn summarise(method: &str, per_hand: Vec<Option<HandScores>>) -> MethodScores {
    let present = || per_hand.iter().flatten();
    let (pa, worst_pa, n) = mean_worst(present().map(|s| s.pa_mpjpe_mm));
    let (rr_mean, _, rn) = mean_worst(present().filter_map(|s| s.root_relative_mm));
    let (d_mean, d_worst, dn) = mean_worst(present().filter_map(|s| s.wrist_depth_error));
    MethodScores {
        method: method.to_string(),
        hands: n,
        pa_mpjpe_mm: pa,
        worst_pa_mpjpe_mm: worst_pa,
        root_relative_mm: (rn > 0).then_some(rr_mean),
        wrist_depth_error: (dn > 0).then_some(d_mean),
        worst_wrist_depth_error: (dn > 0).then_some(d_worst),
        per_hand,
    }
}

/// The median distance between corresponding keypoints (px; NaN where none is finite).
fn median_distance(a: &[Vec2; NUM_KEYPOINTS], b: &[Vec2; NUM_KEYPOINTS]) -> f32 {
    let mut d: Vec<f32> = a.iter().zip(b).map(|(p, q)| p.distance(*q)).collect();
    crate::motion::clip::median(&mut d).unwrap_or(f32::NAN)
}

/// The corners of the box around a hand's image keypoints.
fn image_bounds(pts: &[Vec2; NUM_KEYPOINTS]) -> (Vec2, Vec2) {
    pts.iter()
        .fold((pts[0], pts[0]), |(lo, hi), p| (lo.min(*p), hi.max(*p)))
}

/// The detection nearest each truth hand (by the median landmark distance from its projected
/// keypoints, within a quarter of the hand's image extent), each detection used once.
fn match_detections(
    truth: &[[Vec2; NUM_KEYPOINTS]],
    detected: &[DetectedHand],
) -> Vec<Option<(usize, f32)>> {
    let mut pairs = Vec::new();
    for (t, pts) in truth.iter().enumerate() {
        let (lo, hi) = image_bounds(pts);
        let limit = 0.25 * (hi - lo).max_element();
        for (d, hand) in detected.iter().enumerate() {
            let dist = median_distance(pts, &hand.points());
            if dist <= limit {
                pairs.push((dist, t, d));
            }
        }
    }
    pairs.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut out = vec![None; truth.len()];
    let mut used = vec![false; detected.len()];
    for (dist, t, d) in pairs {
        if out[t].is_none() && !used[d] {
            out[t] = Some((d, dist));
            used[d] = true;
        }
    }
    out
}

/// [`HandEnergy`] of the fit `plain` of the true 2D keypoints `true_2d` of a hand whose true
/// 3D keypoints are `truth`.
fn hand_energy(
    template_rest: &Skeleton,
    camera: &Camera,
    true_2d: &ImageObservation,
    truth: &[Vec3; NUM_KEYPOINTS],
    plain: &ImageFit,
    prior: &ShapePrior,
    opts: &ImageFitOptions,
) -> Result<HandEnergy, ImageFitError> {
    let bound_to_truth = ImageObservation {
        world: Some(*truth),
        world_from: Origin::Given,
        ..true_2d.clone()
    };
    let bound = fit_image(template_rest, camera, &bound_to_truth, prior, opts)?;
    let refined = fit_image_from(template_rest, camera, true_2d, prior, opts, &bound)?;
    let at_truth = energy_terms(template_rest, camera, true_2d, prior, opts, &bound.params)?;
    Ok(HandEnergy {
        fit: plain.terms,
        fit_pa_mpjpe_mm: pa_mpjpe(&plain.keypoints, truth) * 1e3,
        truth: at_truth.unwrap_or_default(),
        truth_pa_mpjpe_mm: pa_mpjpe(&bound.keypoints, truth) * 1e3,
        refined_pa_mpjpe_mm: pa_mpjpe(&refined.keypoints, truth) * 1e3,
        refined_energy: refined.energy,
    })
}

/// Runs every method on every hand of `photos` and scores it.
pub fn evaluate_photos(
    detector: &Detector,
    photos: &[TruthPhoto],
    template_rest: &Skeleton,
    prior: &ShapePrior,
    opts: &ImageFitOptions,
    min_confidence: f32,
) -> Result<PhotoEvalReport, PhotoEvalError> {
    let mut scores: Vec<Vec<Option<HandScores>>> = vec![Vec::new(); METHODS.len()];
    let mut entries = Vec::new();
    let mut detections = 0;
    for photo in photos {
        let name = photo.path.display().to_string();
        let image = crate::files::read_image(&photo.path)?;
        photo
            .camera
            .check_size(&name, &name, image.dimensions())
            .map_err(|e| PhotoEvalError::Input(e.to_string()))?;
        let detected = detector
            .detect(&image)
            .map_err(|e| PhotoEvalError::Input(format!("{name}: {e}")))?;
        let projected: Vec<[Vec2; NUM_KEYPOINTS]> = photo
            .hands
            .iter()
            .map(|h| {
                h.keypoints
                    .map(|p| photo.camera.project(p).unwrap_or(Vec2::ZERO))
            })
            .collect();
        let matches = match_detections(&projected, &detected);
        // The landmark model alone, in a box around each hand's true keypoints (as a
        // user gives one with `--box` where the palm detector misses the hand).
        let boxes: Vec<HandBox> = projected
            .iter()
            .map(|pts| {
                let (lo, hi) = image_bounds(pts);
                HandBox::new(lo, hi).map_err(|e| PhotoEvalError::Input(format!("{name}: {e}")))
            })
            .collect::<Result<_, _>>()?;
        let boxed = detector
            .hands_in_boxes(&image, &boxes)
            .map_err(|e| PhotoEvalError::Input(format!("{name}: {e}")))?;
        detections += detected.len();
        let fit = |obs: &ImageObservation| {
            fit_image(template_rest, &photo.camera, obs, prior, opts)
                .map_err(|e| PhotoEvalError::Fit(format!("{name}: the {} hand: {e}", obs.hand)))
        };
        for (((truth, pts), m), b) in photo.hands.iter().zip(&projected).zip(&matches).zip(&boxed) {
            let d = m.map(|(i, _)| &detected[i]);
            let b = b.as_ref();
            let t = &truth.keypoints;
            // The true 2D keypoints, with the detector's world landmarks when given.
            let true_2d = ImageObservation {
                hand: truth.hand,
                points: *pts,
                weights: [1.0; NUM_KEYPOINTS],
                world: None,
                proportions: None,
                points_from: Origin::Given,
                world_from: Origin::Detector,
            };
            let with_world = |world: [Vec3; NUM_KEYPOINTS]| ImageObservation {
                world: Some(world),
                ..true_2d.clone()
            };
            let plain = fit(&true_2d)?;
            let energy = hand_energy(
                template_rest,
                &photo.camera,
                &true_2d,
                t,
                &plain,
                prior,
                opts,
            )
            .map_err(|e| PhotoEvalError::Fit(format!("{name}: the {} hand: {e}", truth.hand)))?;
            entries.push(HandEntry {
                image: photo
                    .path
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default(),
                source: photo.source.clone(),
                hand: truth.hand.name().to_string(),
                detected_as: d.map(|d| d.hand.name().to_string()),
                detection_px: m.map(|(_, px)| px),
                boxed_as: b.map(|b| b.hand.name().to_string()),
                boxed_px: b.map(|b| median_distance(pts, &b.points())),
                world_angle_rms_rad: d.and_then(|d| {
                    joint_angle_rms(template_rest, truth.hand, &d.world, &truth.keypoints)
                }),
                energy,
            });
            // The hand's own proportions, as a perfect personal model of it would give them
            // (its pose is not bound).
            let own = Skeleton::new(*t, truth.hand).map_err(|e| {
                PhotoEvalError::Fit(format!("{name}: the {} hand: {e}", truth.hand))
            })?;
            let world = d.map(|d| HandScores::of(&d.world, t, false));
            let from_pixels = |d: Option<&DetectedHand>,
                               with_world: bool,
                               proportions: Option<&Skeleton>|
             -> Result<Option<HandScores>, PhotoEvalError> {
                d.map(|d| {
                    let obs = ImageObservation {
                        proportions: proportions.cloned(),
                        ..ImageObservation::detected(d, min_confidence, with_world)
                    };
                    Ok(HandScores::of(&fit(&obs)?.keypoints, t, true))
                })
                .transpose()
            };
            scores[0].push(world);
            scores[1].push(from_pixels(d, true, None)?);
            scores[2].push(from_pixels(d, false, None)?);
            scores[3].push(Some(HandScores::of(&plain.keypoints, t, true)));
            scores[4].push(
                d.map(|d| {
                    Ok::<_, PhotoEvalError>(HandScores::of(
                        &fit(&with_world(d.world))?.keypoints,
                        t,
                        true,
                    ))
                })
                .transpose()?,
            );
            scores[5].push(b.map(|b| HandScores::of(&b.world, t, false)));
            scores[6].push(from_pixels(b, true, None)?);
            scores[7].push(from_pixels(b, false, None)?);
            let with_own = ImageObservation {
                proportions: Some(own.clone()),
                ..true_2d.clone()
            };
            scores[8].push(Some(HandScores::of(&fit(&with_own)?.keypoints, t, true)));
            scores[9].push(from_pixels(d, true, Some(&own))?);
            scores[10].push(from_pixels(b, true, Some(&own))?);
        }
    }
    let detected = entries.iter().filter(|e| e.detected_as.is_some()).count();
    let right_side = entries
        .iter()
        .filter(|e| e.detected_as.as_deref() == Some(e.hand.as_str()))
        .count();
    Ok(PhotoEvalReport {
        photos: photos.len(),
        hands: entries.len(),
        detections,
        detected,
        right_side,
        per_hand: entries,
        methods: METHODS
            .iter()
            .zip(scores)
            .map(|(m, s)| summarise(m, s))
            .collect(),
    })
}

/// Why a photo set could not be evaluated.
#[derive(Debug, thiserror::Error)]
pub enum PhotoEvalError {
    /// A file could not be read.
    #[error(transparent)]
    File(#[from] FileError),
    /// A photo does not match its camera, or the detector failed on it.
    #[error("{0}")]
    Input(String),
    /// A fit failed.
    #[error("{0}")]
    Fit(String),
}

/// The set's real hands seen again from random views: each hand's true keypoints turned
/// uniformly at random and placed 0.35-0.9 m in front of a 640×480 camera (f = 600 px) with
/// every keypoint in the image, `per_hand` times, and Gaussian pixel noise (σ `noise_px` per
/// coordinate) added to their projections, as [`crate::fit::photo::image_eval`]'s synthetic
/// views are made; real poses and real proportions instead of the synthetic set's.
pub fn real_pose_views(
    photos: &[TruthPhoto],
    per_hand: usize,
    noise_px: f32,
    seed: u64,
) -> Vec<SyntheticView> {
    let noise = Normal::new(0.0f32, noise_px.max(0.0))
        .unwrap_or_else(|_| unreachable!("a non-negative σ is valid"));
    let camera = vga_camera();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let mut out = Vec::new();
    for photo in photos {
        let stem = photo.stem();
        for h in &photo.hands {
            for v in 0..per_hand {
                let Some((keypoints, observed)) =
                    photograph(&camera, &h.keypoints, &noise, &mut rng)
                else {
                    continue;
                };
                out.push(SyntheticView {
                    name: format!("{stem}-{}-{v}", h.hand),
                    camera,
                    hand: h.hand,
                    keypoints,
                    observed,
                    world: h.keypoints,
                });
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn set_dir() -> PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/photos3d")
    }

    #[test]
    fn the_photo_set_reads_with_its_cameras_and_hands() {
        let photos = read_photo_set(&set_dir()).unwrap();
        assert_eq!(photos.len(), 5);
        assert_eq!(photos.iter().map(|p| p.hands.len()).sum::<usize>(), 7);
        // DexYCB's frame: the camera solved from its labels is its RealSense's (616.6 px).
        let dex = photos
            .iter()
            .find(|p| p.source.starts_with("DexYCB"))
            .unwrap();
        assert!((dex.camera.fx - 616.64).abs() < 0.01, "{}", dex.camera.fx);
        assert_eq!(dex.hands[0].hand, Hand::Right);
        for p in &photos {
            for h in &p.hands {
                // Every keypoint of every hand projects into its photo, and the hand is a
                // hand-sized thing (wrist to the middle finger's knuckle 6-12 cm).
                for k in h.keypoints {
                    let uv = p.camera.project(k).unwrap();
                    assert!(uv.x >= 0.0 && uv.y >= 0.0, "{}", p.path.display());
                    assert!(uv.x <= p.camera.width as f32 && uv.y <= p.camera.height as f32);
                }
                let palm = h.keypoints[0].distance(h.keypoints[9]);
                assert!((0.06..0.12).contains(&palm), "{palm}");
            }
        }
    }

    #[test]
    fn a_bad_truth_file_is_an_error_naming_it_and_the_image() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("a.jpg"), b"x").unwrap();
        let camera = r#"{"fx": 500, "fy": 500, "cx": 100, "cy": 100, "width": 200, "height": 200}"#;
        let cases = [
            ("{\"images\": 3}".to_string(), "not a photo set"),
            (
                format!(r#"{{"images": [{{"image": "b.jpg", "camera": {camera}, "hands": []}}]}}"#),
                "b.jpg: the image file is missing",
            ),
            (
                format!(
                    r#"{{"images": [{{"image": "a.jpg", "camera": {camera}, "hands": [{{"hand": "right", "keypoints": [[0, 0, 1]]}}]}}]}}"#
                ),
                "has 1 keypoints, not 21",
            ),
            (
                format!(
                    r#"{{"images": [{{"image": "a.jpg", "camera": {camera}, "hands": [{{"hand": "both", "keypoints": []}}]}}]}}"#
                ),
                "not left or right",
            ),
            (
                r#"{"images": [{"image": "a.jpg", "camera": {"fx": -1}, "hands": []}]}"#
                    .to_string(),
                "a.jpg",
            ),
        ];
        for (text, problem) in cases {
            std::fs::write(dir.path().join("truth.json"), &text).unwrap();
            let e = read_photo_set(dir.path()).unwrap_err().to_string();
            assert!(e.contains("truth.json") && e.contains(problem), "{e}");
        }
        std::fs::remove_file(dir.path().join("truth.json")).unwrap();
        let e = read_photo_set(dir.path()).unwrap_err().to_string();
        assert!(e.contains("truth.json"), "{e}");
    }

    #[test]
    fn real_hands_seen_again_keep_their_shape_and_stay_in_the_picture() {
        let photos = read_photo_set(&set_dir()).unwrap();
        let views = real_pose_views(&photos, 3, 0.0, 5);
        assert_eq!(views.len(), 21);
        for v in &views {
            let truth = photos
                .iter()
                .flat_map(|p| &p.hands)
                .find(|h| v.world == h.keypoints)
                .unwrap();
            for (a, b) in [(0, 9), (5, 8), (1, 4)] {
                let d0 = truth.keypoints[a].distance(truth.keypoints[b]);
                assert!((v.keypoints[a].distance(v.keypoints[b]) - d0).abs() < 1e-5);
            }
            for (p, o) in v.keypoints.iter().zip(&v.observed) {
                assert!(v.camera.project(*p).unwrap().distance(*o) < 1e-3);
                assert!(v.camera.sees(*p));
            }
        }
    }
}

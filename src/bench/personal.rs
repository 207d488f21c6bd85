//! `phrit bench --personal`: personal models made from synthetic hands pushed beyond the
//! training distribution ([`crate::data::synth::IdentityParams::beyond`]), scored in the
//! scanned pose and in poses that were not scanned, against the plain fit and against the
//! model's own error on its training identities; with the time each took.

use rand::SeedableRng;
use serde::Serialize;

use glam::Vec3;

use crate::data::synth::{SynthConfig, Synthesizer, pose_specs};
use crate::data::{Scan, ScanSource, Split};
use crate::engine::{Engine, LoadedModel};
use crate::fit::{Cloud, score};
use crate::geometry::TriMesh;
use crate::hand::Hand;
use crate::personal::{self, PersonaliseOptions, ScanInput, Scores};
use crate::skeleton::Skeleton;
use crate::template::Template;

/// What the personal-model measurement is run on.
#[derive(Clone, Debug)]
pub struct PersonalBenchOptions {
    /// How far beyond the training distribution the hands are.
    pub beyond: f32,
    /// Hands measured.
    pub hands: usize,
    /// Seed of their generation (the bundled model's training set is seed 0).
    pub seed: u64,
    /// The scanned pose, the unscanned one, and the third pose of the two-scan comparison.
    pub poses: [String; 3],
    /// More poses scanned in neither scan at which the one-scan and two-scan models are also
    /// compared ([`PersonalRow::others`]).
    pub other_poses: Vec<String>,
    /// Training identities the model's own error is measured on.
    pub training_identities: usize,
    /// Scanner noise of the scans personalised from (mm along the normal); the scores are
    /// against the clean scans.
    pub noise_mm: f32,
    /// Occlusion holes per scan personalised from.
    pub holes: usize,
    /// Personalise from one side of each scan only: A seen from the palm, B from the back
    /// (the points facing a camera half a metre away).
    pub one_sided: bool,
    /// Render the figure of the first hand at this panel size (pixels).
    pub figure_size: Option<u32>,
    /// The personalisation's settings.
    pub options: PersonaliseOptions,
}

impl Default for PersonalBenchOptions {
    fn default() -> Self {
        PersonalBenchOptions {
            beyond: 1.0,
            hands: 3,
            seed: 7,
            poses: ["relaxed".into(), "spread".into(), "pinch".into()],
            other_poses: Vec::new(),
            training_identities: 5,
            noise_mm: 0.0,
            holes: 0,
            one_sided: false,
            figure_size: None,
            options: PersonaliseOptions::default(),
        }
    }
}

/// The scores of one hand, or their means (V2S in mm, both ways).
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct PoseScores {
    /// Pose A (scanned): the plain fit.
    pub plain_a: Scores,
    /// Pose A: the personal model from the scan of A.
    pub personal_a: Scores,
    /// Pose A posed to its true keypoints (not the fit's): the base model with the fit's γ.
    pub plain_a_keypoints: Scores,
    /// Pose A posed to its true keypoints: the personal model.
    pub personal_a_keypoints: Scores,
    /// Pose B (not scanned), posed to its keypoints: the base model with the plain fit's γ.
    pub plain_b: Scores,
    /// Pose B: the personal model from A.
    pub personal_b: Scores,
    /// Pose C: the base model with the plain fit's γ (from A).
    pub plain_c: Scores,
    /// Pose C: the personal model from A.
    pub one_scan_c: Scores,
    /// Pose C: the personal model from A and B.
    pub two_scans_c: Scores,
}

impl PoseScores {
    /// Each score's mean over `all`.
    fn mean(all: &[PoseScores]) -> PoseScores {
        let m = |f: fn(&PoseScores) -> Scores| mean_scores(&all.iter().map(f).collect::<Vec<_>>());
        PoseScores {
            plain_a: m(|s| s.plain_a),
            personal_a: m(|s| s.personal_a),
            plain_a_keypoints: m(|s| s.plain_a_keypoints),
            personal_a_keypoints: m(|s| s.personal_a_keypoints),
            plain_b: m(|s| s.plain_b),
            personal_b: m(|s| s.personal_b),
            plain_c: m(|s| s.plain_c),
            one_scan_c: m(|s| s.one_scan_c),
            two_scans_c: m(|s| s.two_scans_c),
        }
    }
}

/// The one-scan and the two-scan personal models at one more unscanned pose.
#[derive(Clone, Debug, Serialize)]
pub struct OtherPose {
    /// The pose.
    pub pose: String,
    /// The personal model from A, posed to this pose's keypoints.
    pub one_scan: Scores,
    /// The personal model from A and B.
    pub two_scans: Scores,
}

impl OtherPose {
    /// Each pose's means over the hands' `rows` (each holding the same poses in order).
    fn means(rows: &[&[OtherPose]]) -> Vec<OtherPose> {
        let Some(first) = rows.first() else {
            return Vec::new();
        };
        (0..first.len())
            .map(|k| {
                let m = |f: fn(&OtherPose) -> Scores| {
                    mean_scores(&rows.iter().map(|r| f(&r[k])).collect::<Vec<_>>())
                };
                OtherPose {
                    pose: first[k].pose.clone(),
                    one_scan: m(|o| o.one_scan),
                    two_scans: m(|o| o.two_scans),
                }
            })
            .collect()
    }
}

/// One hand's measurements.
#[derive(Clone, Debug, Serialize)]
pub struct PersonalRow {
    /// The synthetic identity.
    pub identity: usize,
    /// Its scores.
    #[serde(flatten)]
    pub scores: PoseScores,
    /// At [`PersonalBenchOptions::other_poses`].
    pub others: Vec<OtherPose>,
    /// Seconds of the one-scan personalisation (fit included).
    pub one_scan_seconds: f32,
    /// Seconds of the two-scan one.
    pub two_scans_seconds: f32,
}

/// The measurement.
#[derive(Clone, Debug, Serialize)]
pub struct PersonalBench {
    /// The machine.
    pub machine: String,
    /// Settings: how far beyond, the poses, the scan size, the refinement.
    pub beyond: f32,
    /// See `beyond`.
    pub poses: [String; 3],
    /// See `beyond`.
    pub other_poses: Vec<String>,
    /// See `beyond`.
    pub noise_mm: f32,
    /// See `beyond`.
    pub holes: usize,
    /// See `beyond`.
    pub one_sided: bool,
    /// See `beyond`.
    pub scan_points: usize,
    /// See `beyond`.
    pub refine: personal::RefineConfig,
    /// Per hand.
    pub rows: Vec<PersonalRow>,
    /// The base model on its own training identities at pose B (their codes, their
    /// keypoints), the mean over them.
    pub training_b: Scores,
    /// Means over the hands.
    pub mean: PersonalRowMean,
    /// The figure ([`PersonalBenchOptions::figure_size`]).
    #[serde(skip)]
    pub figure: Option<image::RgbImage>,
}

/// Means over the hands, and the goals' ratios.
#[derive(Clone, Debug, Default, Serialize)]
pub struct PersonalRowMean {
    /// The scores' means.
    #[serde(flatten)]
    pub scores: PoseScores,
    /// Personal at B over the training identities at B (mean of both ways).
    pub personal_b_over_training_b: f32,
    /// At each of [`PersonalBenchOptions::other_poses`], the means over the hands.
    pub others: Vec<OtherPose>,
    /// See [`PersonalRow`].
    pub one_scan_seconds: f32,
    /// See [`PersonalRow`].
    pub two_scans_seconds: f32,
}

fn both(s: &Scores) -> f32 {
    0.5 * (s.v2s_fit_to_scan_mm + s.v2s_scan_to_fit_mm)
}

fn mean_scores(v: &[Scores]) -> Scores {
    let n = v.len().max(1) as f32;
    Scores {
        v2s_fit_to_scan_mm: v.iter().map(|s| s.v2s_fit_to_scan_mm).sum::<f32>() / n,
        v2s_scan_to_fit_mm: v.iter().map(|s| s.v2s_scan_to_fit_mm).sum::<f32>() / n,
        inliers: v.iter().map(|s| s.inliers).sum::<f32>() / n,
    }
}

fn cloud_of(scan: &Scan) -> Result<Cloud, String> {
    Cloud::from_points(
        &scan.meta.id,
        scan.points.clone(),
        Some(scan.normals.clone()),
    )
    .map_err(|e| e.to_string())
}

/// `model` with shape code `gamma` posed to `scan`'s keypoints at `resolution`, scored
/// against the scan.
fn posed_at(
    model: &LoadedModel,
    template: &Template,
    resolution: usize,
    gamma: &[f32],
    scan: &Scan,
) -> Result<Scores, String> {
    Ok(posed_mesh(model, template, resolution, gamma, scan)?.0)
}

/// [`posed_at`]'s scores, with the posed mesh and each vertex's distance to the scan (m).
fn posed_mesh(
    model: &LoadedModel,
    template: &Template,
    resolution: usize,
    gamma: &[f32],
    scan: &Scan,
) -> Result<(Scores, TriMesh, Vec<f32>), String> {
    let canonical = model
        .canonical(template, resolution)
        .map_err(|e| e.to_string())?;
    let engine =
        Engine::new(model.weights.clone(), &template.rest, canonical).map_err(|e| e.to_string())?;
    let skel = Skeleton::new(scan.keypoints, Hand::Right).map_err(|e| e.to_string())?;
    let mesh = engine.pose_mesh(&skel, gamma).map_err(|e| e.to_string())?;
    let cloud = cloud_of(scan)?;
    let distances = mesh
        .positions
        .iter()
        .map(|p| cloud.nearest(*p).1.sqrt())
        .collect();
    Ok((score(&mesh, &cloud).into(), mesh, distances))
}

/// Distance (m) shown as the figure's hottest colour.
pub const FIGURE_HEAT_MAX_M: f32 = 0.002;

/// The figure: the plain fit and the personal model in the scanned pose A, then both in the
/// unscanned pose B (posed to its keypoints), coloured by each vertex's distance to the scan
/// (blue 0 … red ≥ [`FIGURE_HEAT_MAX_M`]); the back of the hand above, the palm below.
/// What [`figure`] draws.
struct Figure<'a> {
    /// The base model and the plain fit's γ.
    plain: (&'a LoadedModel, &'a [f32]),
    /// The personal model and its γ.
    personal: (&'a LoadedModel, &'a [f32]),
    /// The scans of poses A and B.
    scans: (&'a Scan, &'a Scan),
    /// Scan A with the plain fit's keypoints (the pose the plain fit found).
    fitted_a: &'a Scan,
}

fn figure(
    f: &Figure,
    template: &Template,
    resolution: usize,
    size: u32,
) -> Result<image::RgbImage, String> {
    use crate::render::{Paint, View, grid, render};
    let ((model, plain_gamma), (personal, own)) = (f.plain, f.personal);
    let ((sa, sb), fitted_a) = (f.scans, f.fitted_a);
    let panels = [
        posed_mesh(model, template, resolution, plain_gamma, fitted_a)?,
        posed_mesh(personal, template, resolution, own, sa)?,
        posed_mesh(model, template, resolution, plain_gamma, sb)?,
        posed_mesh(personal, template, resolution, own, sb)?,
    ];
    let rows: Vec<Vec<image::RgbImage>> = [false, true]
        .iter()
        .map(|&palm| {
            panels
                .iter()
                .enumerate()
                .map(|(k, (_, mesh, d))| {
                    let scan = if k < 2 { sa } else { sb };
                    let skel = Skeleton::new(scan.keypoints, Hand::Right).ok();
                    let r = skel.map_or(glam::Mat3::IDENTITY, |s| s.palm_rotation());
                    let view = View {
                        forward: if palm { r.y_axis } else { -r.y_axis },
                        up: r.z_axis,
                    };
                    render(mesh, Paint::Heat(d, FIGURE_HEAT_MAX_M), view, size, None)
                })
                .collect()
        })
        .collect();
    Ok(grid(&rows))
}

/// [`posed_at`] in the pose `keypoints` (a fit's) rather than the scan's own.
fn posed_at_fit(
    model: &LoadedModel,
    template: &Template,
    resolution: usize,
    keypoints: &[[f32; 3]],
    gamma: &[f32],
    scan: &Scan,
) -> Result<Scores, String> {
    let mut posed = scan.clone();
    for (k, p) in posed.keypoints.iter_mut().zip(keypoints) {
        *k = glam::Vec3::from(*p);
    }
    posed_at(model, template, resolution, gamma, &posed)
}

/// `scan` seen from its palm side (`palm`) or its back: the points facing a camera half a
/// metre away, and where that camera is.
fn one_side(scan: &Scan, palm: bool) -> Result<(Scan, Vec3), String> {
    let skel = Skeleton::new(scan.keypoints, Hand::Right).map_err(|e| e.to_string())?;
    let centre = scan.keypoints.iter().copied().sum::<Vec3>() / scan.keypoints.len() as f32;
    // The palm frame's y axis points out of the back of the hand.
    let back = skel.palm_rotation().y_axis;
    let eye = centre + if palm { -back } else { back } * 0.5;
    let mut seen = scan.clone();
    let keep: Vec<bool> = scan
        .points
        .iter()
        .zip(&scan.normals)
        .map(|(p, n)| n.dot(eye - *p) > 0.0)
        .collect();
    let pick = |v: &[Vec3]| -> Vec<Vec3> {
        v.iter()
            .zip(&keep)
            .filter(|(_, k)| **k)
            .map(|(x, _)| *x)
            .collect()
    };
    seen.points = pick(&scan.points);
    seen.normals = pick(&scan.normals);
    seen.labels = scan
        .labels
        .iter()
        .zip(&keep)
        .filter(|(_, k)| **k)
        .map(|(l, _)| *l)
        .collect();
    Ok((seen, eye))
}

/// The scan of `identity` in pose `name`.
fn scan_at(synth: &Synthesizer, identity: usize, name: &str) -> Result<Scan, String> {
    let i = synth
        .metas()
        .iter()
        .position(|m| m.identity == identity && m.pose_name == name)
        .ok_or_else(|| format!("identity {identity} has no scan in pose {name}"))?;
    synth.load(i).map_err(|e| e.to_string())
}

/// The poses the bench's hands are scanned in (those of the training split of a 12-pose
/// synthetic set); an error naming them for any of `names` that is not one.
fn check_pose_names<'a>(names: impl IntoIterator<Item = &'a String>) -> Result<(), String> {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let specs = pose_specs(SCANNED_POSES, &mut rng);
    let known: Vec<&str> = specs
        .iter()
        .filter(|p| p.split == Split::Train)
        .map(|p| p.name.as_str())
        .collect();
    for name in names {
        if !known.contains(&name.as_str()) {
            let held_out = specs.iter().any(|p| &p.name == name);
            return Err(format!(
                "no pose {name:?} among the bench's scans{}; the poses: {}",
                if held_out { " (a held-out pose)" } else { "" },
                known.join(", ")
            ));
        }
    }
    Ok(())
}

/// Poses of each hand's synthetic set.
const SCANNED_POSES: usize = 12;

/// A personal model of the scans, in a temporary folder, with the seconds it took.
fn personal_of(
    model: &LoadedModel,
    scans: &[(&Scan, Option<Vec3>)],
    options: &PersonaliseOptions,
) -> Result<(LoadedModel, personal::PersonalReport, tempfile::TempDir), String> {
    let inputs = scans
        .iter()
        .map(|(s, eye)| {
            Ok(ScanInput {
                name: s.meta.id.clone(),
                cloud: cloud_of(s)?,
                keypoints: Some(s.keypoints),
                hand: Hand::Right,
                seen_from: *eye,
                colours: None,
            })
        })
        .collect::<Result<Vec<_>, String>>()?;
    let dir = tempfile::tempdir().map_err(|e| e.to_string())?;
    let work = dir.path().join("hand");
    let report = personal::personalise(model, &inputs, options, &work, &mut |_, _| true)
        .map_err(|e| e.to_string())?;
    let personal = LoadedModel::from_dir(&work).map_err(|e| e.to_string())?;
    Ok((personal, report, dir))
}

/// Runs the measurement with `model`, calling `progress` with a line per step.
pub fn run(
    model: &LoadedModel,
    opts: &PersonalBenchOptions,
    progress: &mut dyn FnMut(&str),
) -> Result<PersonalBench, String> {
    check_pose_names(opts.poses.iter().chain(&opts.other_poses))?;
    let template = Template::bundled().map_err(|e| e.to_string())?;
    let res = opts.options.resolution;
    let [a, b, c] = &opts.poses;
    // The base model on its training identities at B.
    progress("the model on its training identities");
    let training = Synthesizer::new(
        SynthConfig {
            identities: 40,
            poses: SCANNED_POSES,
            ..SynthConfig::default()
        },
        template.clone(),
    )
    .map_err(|e| e.to_string())?;
    let mut training_b = Vec::new();
    for id in training
        .identities
        .iter()
        .filter(|i| i.split == Split::Train)
        .take(opts.training_identities)
    {
        let scan = scan_at(&training, id.index, b)?;
        let gamma = model.gamma(Some(id.index)).map_err(|e| e.to_string())?;
        training_b.push(posed_at(model, &template, res, &gamma, &scan)?);
    }
    let config = SynthConfig {
        identities: 2 * opts.hands.max(1),
        poses: SCANNED_POSES,
        seed: opts.seed,
        beyond: opts.beyond,
        ..SynthConfig::default()
    };
    // The scans scored against, and the (noisy, holed) ones personalised from: the same
    // hands, poses and placements.
    let synth = Synthesizer::new(config.clone(), template.clone()).map_err(|e| e.to_string())?;
    let scanned = Synthesizer::new(
        SynthConfig {
            noise_mm: opts.noise_mm,
            holes: opts.holes,
            ..config
        },
        template.clone(),
    )
    .map_err(|e| e.to_string())?;
    let mut rows = Vec::new();
    let mut picture = None;
    for id in synth
        .identities
        .iter()
        .filter(|i| i.split == Split::Train)
        .take(opts.hands)
    {
        progress(&format!("hand {}: one scan", id.index));
        let (sa, sb, sc) = (
            scan_at(&synth, id.index, a)?,
            scan_at(&synth, id.index, b)?,
            scan_at(&synth, id.index, c)?,
        );
        let (mut ia, mut ib) = (
            scan_at(&scanned, id.index, a)?,
            scan_at(&scanned, id.index, b)?,
        );
        let (ea, eb) = if opts.one_sided {
            let (a, ea) = one_side(&ia, true)?;
            let (b, eb) = one_side(&ib, false)?;
            (ia, ib) = (a, b);
            (Some(ea), Some(eb))
        } else {
            (None, None)
        };
        let (one, one_report, _keep_one) = personal_of(model, &[(&ia, ea)], &opts.options)?;
        let fit_a = &one_report.scans[0];
        let plain_gamma = fit_a.gamma.clone();
        let own = one.gamma(None).map_err(|e| e.to_string())?;
        progress(&format!("hand {}: two scans", id.index));
        let (two, two_report, _keep_two) =
            personal_of(model, &[(&ia, ea), (&ib, eb)], &opts.options)?;
        let two_gamma = two.gamma(None).map_err(|e| e.to_string())?;
        if let (Some(size), None) = (opts.figure_size, &picture) {
            let mut fitted = sa.clone();
            for (k, p) in fitted.keypoints.iter_mut().zip(&fit_a.keypoints) {
                *k = Vec3::from(*p);
            }
            let drawn = Figure {
                plain: (model, &plain_gamma),
                personal: (&one, &own),
                scans: (&sa, &sb),
                fitted_a: &fitted,
            };
            picture = Some(figure(&drawn, &template, res, size)?);
        }
        let scores = PoseScores {
            plain_a: posed_at_fit(model, &template, res, &fit_a.keypoints, &plain_gamma, &sa)?,
            personal_a: posed_at_fit(&one, &template, res, &fit_a.carried, &own, &sa)?,
            plain_a_keypoints: posed_at(model, &template, res, &plain_gamma, &sa)?,
            personal_a_keypoints: posed_at(&one, &template, res, &own, &sa)?,
            plain_b: posed_at(model, &template, res, &plain_gamma, &sb)?,
            personal_b: posed_at(&one, &template, res, &own, &sb)?,
            plain_c: posed_at(model, &template, res, &plain_gamma, &sc)?,
            one_scan_c: posed_at(&one, &template, res, &own, &sc)?,
            two_scans_c: posed_at(&two, &template, res, &two_gamma, &sc)?,
        };
        let others = opts
            .other_poses
            .iter()
            .map(|pose| {
                let scan = scan_at(&synth, id.index, pose)?;
                Ok(OtherPose {
                    pose: pose.clone(),
                    one_scan: posed_at(&one, &template, res, &own, &scan)?,
                    two_scans: posed_at(&two, &template, res, &two_gamma, &scan)?,
                })
            })
            .collect::<Result<Vec<_>, String>>()?;
        rows.push(PersonalRow {
            identity: id.index,
            scores,
            others,
            one_scan_seconds: one_report.seconds,
            two_scans_seconds: two_report.seconds,
        });
    }
    let training_b = mean_scores(&training_b);
    let n = rows.len().max(1) as f32;
    let scores = PoseScores::mean(&rows.iter().map(|r| r.scores).collect::<Vec<_>>());
    let mean = PersonalRowMean {
        personal_b_over_training_b: both(&scores.personal_b) / both(&training_b).max(1e-6),
        others: OtherPose::means(&rows.iter().map(|r| r.others.as_slice()).collect::<Vec<_>>()),
        scores,
        one_scan_seconds: rows.iter().map(|r| r.one_scan_seconds).sum::<f32>() / n,
        two_scans_seconds: rows.iter().map(|r| r.two_scans_seconds).sum::<f32>() / n,
    };
    Ok(PersonalBench {
        machine: super::machine_line(),
        beyond: opts.beyond,
        poses: opts.poses.clone(),
        other_poses: opts.other_poses.clone(),
        noise_mm: opts.noise_mm,
        holes: opts.holes,
        one_sided: opts.one_sided,
        scan_points: SynthConfig::default().points,
        refine: opts.options.refine,
        rows,
        training_b,
        mean,
        figure: picture,
    })
}

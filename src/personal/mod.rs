//! A personal model from scans of one hand (`phrit personalise`): each scan fitted as usual
//! (pose and γ), the scans carried into canonical space through the fitted poses and the
//! InvDeformNets ([`pullback`]), and RefNet refined for this hand alone under the paper's
//! losses ([`refine`]); the DeformNets stay as trained, so the pose-dependent deformation is
//! still the model's. The result is an ordinary model folder whose one shape code is this
//! hand's, so `--model MYHAND` works wherever a model does.
//!
//! The work folder `OUT.partial/` holds the fits and the refinement's checkpoints, so a run
//! that is killed resumes where it stopped; the finished folder is renamed into place.

pub mod checks;
pub mod folder;
pub mod pullback;
pub mod refine;
pub mod texture;

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use burn::module::{Module, Param};
use burn::tensor::{Device, Tensor};
use glam::Vec3;
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use serde::{Deserialize, Serialize};

use crate::engine::{Engine, LoadedModel, Weights, extract_canonical};
use crate::fit::{Cloud, FitOptions, FitScores, Fitter, score_from};
use crate::hand::Hand;
use crate::skeleton::{NUM_BONES, NUM_KEYPOINTS, Skeleton};
use crate::template::Template;
pub use checks::{
    MAX_FIT_V2S_MM, MIN_INLIERS, OTHER_SIDE_RATIO, SAME_HAND_LOG_RATIO, SIDE_CHECK_MM,
};
pub use folder::{check_out, finish, proportions, work_folder};
pub use pullback::{CanonicalPoints, ScanPoints, pull_back};
pub use refine::{Domain, RefineConfig, RefineLosses, Refinement};

/// The name of the file that marks a folder as a personal model, with its report.
pub const PERSONAL_FILE: &str = "personal.json";

/// Why a personal model could not be made.
#[derive(Debug, thiserror::Error)]
pub enum PersonalError {
    /// A scan could not be read or fitted.
    #[error(transparent)]
    Fit(#[from] crate::fit::FitError),
    /// The model could not be used.
    #[error(transparent)]
    Engine(#[from] crate::engine::EngineError),
    /// The model's training files could not be read, or the result written.
    #[error(transparent)]
    Train(#[from] crate::train::TrainError),
    /// A scan does not look like a hand of the side it was given as.
    #[error("{scan}: {problem}")]
    Scan {
        /// The scan.
        scan: String,
        /// What is wrong.
        problem: String,
    },
    /// The scans are of different hands.
    #[error(
        "{first} and {second} are not the same hand: their fitted bone lengths differ by {percent:.0}% on average (at most {limit:.0}% is one hand); make a personal model from one hand's scans"
    )]
    DifferentHands {
        /// One scan.
        first: String,
        /// Another.
        second: String,
        /// Their mean bone-length difference (%).
        percent: f32,
        /// The limit (%).
        limit: f32,
    },
    /// A file or folder could not be used.
    #[error("{path}: {problem}")]
    Folder {
        /// The path.
        path: PathBuf,
        /// What is wrong.
        problem: String,
    },
    /// Fitted keypoints are not a valid hand.
    #[error(transparent)]
    Skeleton(#[from] crate::skeleton::SkeletonError),
    /// The caller cancelled.
    #[error("cancelled")]
    Cancelled,
}

pub(super) fn folder_err(path: &Path, e: impl std::fmt::Display) -> PersonalError {
    PersonalError::Folder {
        path: path.to_path_buf(),
        problem: e.to_string(),
    }
}

/// One scan of the hand.
pub struct ScanInput {
    /// Its name (the file), for messages and the report.
    pub name: String,
    /// Its points.
    pub cloud: Cloud,
    /// Its keypoints (world, mediapipe order), when known.
    pub keypoints: Option<[Vec3; NUM_KEYPOINTS]>,
    /// Which hand it is.
    pub hand: Hand,
    /// Where a scan showing one side of the hand was seen from (world; a depth camera's
    /// centre): its fit leaves the unseen side free, and the personal surface keeps the
    /// model's there.
    pub seen_from: Option<Vec3>,
    /// Its colours (the scan's own frame), when it has them: baked into the model's texture.
    pub colours: Option<texture::ColouredPoints>,
}

impl ScanInput {
    /// Where it was seen from, in right-hand space.
    fn seen_from_right(&self) -> Option<Vec3> {
        self.seen_from.map(|e| self.hand.mirror_point(e))
    }
}

/// Settings of [`personalise`].
#[derive(Clone, Debug)]
pub struct PersonaliseOptions {
    /// Canonical-mesh resolution the fits deform.
    pub fit_resolution: usize,
    /// Canonical-mesh resolution of the before-and-after scores.
    pub resolution: usize,
    /// Time limit of each scan's fit.
    pub fit_time_limit: Duration,
    /// Scan points carried into canonical space, per scan (a random subset of larger scans).
    pub points_per_scan: usize,
    /// The refinement.
    pub refine: RefineConfig,
    /// Refinement steps between checkpoints in the work folder.
    pub checkpoint_every: usize,
    /// Carry a scan with given keypoints through those keypoints (not the fit's, which move
    /// to make up for the shape the plain model cannot reach); off for keypoints only known
    /// roughly (a detector's).
    pub keep_keypoints: bool,
    /// Newton steps moving the carried points so that the model's forward posing takes them
    /// back onto the scan ([`pullback::correct_cycle`]).
    pub cycle_steps: usize,
    /// Width and height of the texture baked from coloured scans (0: none).
    pub texture_size: u32,
}

impl Default for PersonaliseOptions {
    fn default() -> Self {
        PersonaliseOptions {
            fit_resolution: 64,
            resolution: 96,
            fit_time_limit: Duration::from_secs(20),
            points_per_scan: 40_000,
            refine: RefineConfig::default(),
            checkpoint_every: 50,
            keep_keypoints: true,
            cycle_steps: 2,
            texture_size: 1024,
        }
    }
}

/// What is happening, for a progress bar.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Stage {
    /// Fitting scan `k` of `n`.
    Fit {
        /// The scan.
        k: usize,
        /// How many.
        n: usize,
    },
    /// Carrying the scans into canonical space.
    PullBack,
    /// Refining RefNet: step `step` of `steps`.
    Refine {
        /// Done.
        step: usize,
        /// In all.
        steps: usize,
    },
    /// Scoring the result.
    Score,
}

/// One scan's fit and its scores before and after.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ScanFit {
    /// The scan.
    pub name: String,
    /// The hand.
    pub hand: String,
    /// Its fitted keypoints (world, the scan's own hand).
    pub keypoints: Vec<[f32; 3]>,
    /// The keypoints it was carried into canonical space through: the given ones (see
    /// [`PersonaliseOptions::keep_keypoints`]) or the fit's.
    #[serde(default)]
    pub carried: Vec<[f32; 3]>,
    /// The fit's shape code.
    pub gamma: Vec<f32>,
    /// Seconds the fit took.
    pub fit_seconds: f32,
    /// The plain fit's scores (in its fitted pose).
    pub before: Scores,
    /// The personal model's, posed to the carried keypoints.
    pub after: Option<Scores>,
    /// How far the model's forward posing puts the carried points from the scan points
    /// they came from (mm, mean), before and after [`pullback::correct_cycle`].
    #[serde(default)]
    pub cycle_mm: Option<[f32; 2]>,
}

/// Distances between a surface and a scan (mm), both ways.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize)]
pub struct Scores {
    /// Surface → scan.
    pub v2s_fit_to_scan_mm: f32,
    /// Scan → surface.
    pub v2s_scan_to_fit_mm: f32,
    /// Fraction of scan points within 5 mm.
    pub inliers: f32,
}

impl From<FitScores> for Scores {
    fn from(s: FitScores) -> Scores {
        Scores {
            v2s_fit_to_scan_mm: s.v2s_fit_to_scan_mm,
            v2s_scan_to_fit_mm: s.v2s_scan_to_fit_mm,
            inliers: s.inliers,
        }
    }
}

/// The report written as `personal.json`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PersonalReport {
    /// The model it was made from.
    pub base_model: String,
    /// The scans, their fits and scores.
    pub scans: Vec<ScanFit>,
    /// The hand's bone lengths (m, the mean of the fits'), bone order.
    pub bone_lengths: Vec<f32>,
    /// Scan points carried into canonical space.
    pub canonical_points: usize,
    /// The refinement's settings.
    pub refine: RefineConfig,
    /// Its last losses.
    pub losses: Option<RefineLosses>,
    /// Seconds in all, and in the fits and the refinement.
    pub seconds: f32,
    /// See `seconds`.
    pub fit_seconds: f32,
    /// See `seconds`.
    pub refine_seconds: f32,
    /// The texture baked from the scans' colours, when they had any.
    #[serde(default)]
    pub texture: Option<texture::TextureReport>,
}

/// The fits as saved in the work folder, with what they were made from.
#[derive(Serialize, Deserialize)]
struct SavedFits {
    key: String,
    fits: Vec<ScanFit>,
}

/// A key of the inputs: the scans' names and sizes and the model, so that a work folder of
/// another run is not resumed.
fn inputs_key(model: &LoadedModel, scans: &[ScanInput]) -> String {
    let mut k = format!("{:016x}", model.hash);
    for s in scans {
        k.push_str(&format!(
            "|{}:{}:{}:{}",
            s.name,
            s.cloud.points.len(),
            s.hand.name(),
            s.keypoints.is_some()
        ));
    }
    k
}

/// `cloud` as a right hand.
pub(super) fn as_right(cloud: &Cloud, hand: Hand) -> Result<Option<Cloud>, PersonalError> {
    Ok(match hand {
        Hand::Right => None,
        Hand::Left => Some(cloud.mirrored()?),
    })
}

/// Poses `weights` (canonical mesh `canonical`) on `skel` with `gamma` and scores it against
/// the right-hand `cloud` (seen from `seen_from` only, when given).
pub(super) fn score_posed(
    weights: &Weights,
    template: &Template,
    canonical: &crate::model::infer::Canonical,
    skel: &Skeleton,
    gamma: &[f32],
    cloud: &Cloud,
    seen_from: Option<Vec3>,
) -> Result<(Scores, crate::geometry::TriMesh), PersonalError> {
    let engine = Engine::new(weights.clone(), &template.rest, canonical.clone())?;
    let mesh = engine.pose_mesh(skel, gamma)?;
    Ok((score_from(&mesh, cloud, seen_from).into(), mesh))
}

/// Fits `scan`'s cloud as a `hand` (its own side, or the other one for the check).
pub(super) fn fit_scan(
    fitter: &Fitter,
    scan: &ScanInput,
    keypoints: Option<[Vec3; NUM_KEYPOINTS]>,
    hand: Hand,
    opts: &PersonaliseOptions,
    progress: &mut dyn FnMut(Stage, f32) -> bool,
    stage: Stage,
) -> Result<crate::fit::FitResult, PersonalError> {
    let fit_opts = FitOptions {
        hand,
        keypoints,
        time_limit: opts.fit_time_limit,
        ..scan
            .seen_from
            .map_or_else(FitOptions::default, FitOptions::seen_from)
    };
    let cloud = &scan.cloud;
    let mut report =
        |p: &crate::fit::Progress| progress(stage, p.step as f32 / p.steps.max(1) as f32);
    match fitter.fit(cloud, &fit_opts, &mut report) {
        Ok(r) => Ok(r),
        Err(crate::fit::FitError::Cancelled) => Err(PersonalError::Cancelled),
        Err(e) => Err(e.into()),
    }
}

/// Makes a personal model from `scans` of one hand, starting from `model` (a folder or the
/// bundled one), working in `work` (created; resumed when it holds an earlier run's files for
/// the same inputs). Returns the finished model's report; the model's files are in `work`,
/// ready for [`finish`]. `progress` gets the stage and its fraction done; `false` cancels.
pub fn personalise(
    model: &LoadedModel,
    scans: &[ScanInput],
    opts: &PersonaliseOptions,
    work: &Path,
    progress: &mut dyn FnMut(Stage, f32) -> bool,
) -> Result<PersonalReport, PersonalError> {
    let start = Instant::now();
    if scans.is_empty() {
        return Err(folder_err(work, "no scans given"));
    }
    std::fs::create_dir_all(work).map_err(|e| folder_err(work, e))?;
    let template = Template::bundled().map_err(|e| folder_err(work, e))?;
    let job = Job {
        model,
        scans,
        opts,
        work,
        canonical_fit: model.canonical(&template, opts.fit_resolution)?,
        template,
    };

    // 1. The fits (saved, so that a resumed run skips them).
    let fit_start = Instant::now();
    let mut fitted = job.fit_scans(progress)?;
    let fit_seconds = fit_start.elapsed().as_secs_f32();

    // 2. One hand: the bone lengths agree; its γ and lengths are the fits' means.
    let (gamma, mean_lengths) = job.one_hand(&fitted)?;

    // 3. The scans in canonical space.
    progress(Stage::PullBack, 0.0);
    let folder = model.folder().map_err(|e| folder_err(work, e))?;
    let device = Device::flex().autodiff();
    let (phrit, config, state) = crate::train::load_model(folder.path(), &device)?;
    let canonical = job.carry_to_canonical(&phrit.valid(), &gamma, &mut fitted)?;

    // 4. The refinement, checkpointed.
    let refine_start = Instant::now();
    let (refinement, losses) = job.refine(&phrit, &canonical, fitted.resumed, &device, progress)?;
    let refine_seconds = refine_start.elapsed().as_secs_f32();

    // 5. The personal model: the refined RefNet, this hand's one shape code.
    let mut personal = phrit.valid();
    personal.refnet = refinement.inference();
    let latent_t =
        Tensor::<1>::from_floats(gamma.as_slice(), &Device::flex()).reshape([1, gamma.len()]);
    personal.codes = Param::from_tensor(latent_t);
    let personal = personal.with_stable_ids();
    let mut config = config;
    if let Some(m) = config.model.get_mut("identities") {
        *m = serde_json::json!(1);
    }
    folder::write_model(work, &personal, &config, &state)?;

    // 6. Scores after, in each scan's fitted pose.
    progress(Stage::Score, 0.0);
    job.score_after(&gamma, &mut fitted)?;
    let texture = texture::bake_scans(work, &job.template, scans, &fitted.carried, &gamma, opts)?;
    let report = PersonalReport {
        base_model: model.source.clone(),
        scans: fitted.fits,
        bone_lengths: mean_lengths.to_vec(),
        canonical_points: canonical.len(),
        refine: opts.refine,
        losses,
        seconds: start.elapsed().as_secs_f32(),
        fit_seconds,
        refine_seconds,
        texture,
    };
    let path = work.join(PERSONAL_FILE);
    let text = serde_json::to_vec_pretty(&report).map_err(|e| folder_err(&path, e))?;
    crate::files::write_atomic(&path, &text).map_err(|e| folder_err(&path, e))?;
    Ok(report)
}

/// One run of [`personalise`]: its inputs, and what every stage reads.
struct Job<'a> {
    model: &'a LoadedModel,
    scans: &'a [ScanInput],
    opts: &'a PersonaliseOptions,
    work: &'a Path,
    template: Template,
    /// The model's canonical mesh at the fit's resolution.
    canonical_fit: crate::model::infer::Canonical,
}

/// The scans' fits, one entry per scan.
struct Fitted {
    /// The fits and their scores.
    fits: Vec<ScanFit>,
    /// The right-hand skeleton each scan is carried through (given keypoints or the fit's).
    carried: Vec<Skeleton>,
    /// The fit's own right-hand skeleton.
    fitted: Vec<Skeleton>,
    /// The scan as a right hand, where it had to be mirrored.
    right_clouds: Vec<Option<Cloud>>,
    /// Whether the fits came from an earlier run's work folder.
    resumed: bool,
}

impl Fitted {
    /// Scan `k`'s cloud as a right hand.
    fn right_cloud<'s>(&'s self, scans: &'s [ScanInput], k: usize) -> &'s Cloud {
        self.right_clouds[k].as_ref().unwrap_or(&scans[k].cloud)
    }
}

impl Job<'_> {
    /// Stage 1: fits every scan (or takes the work folder's fits of the same inputs) and
    /// checks each looks like a hand; saves the fits.
    fn fit_scans(
        &self,
        progress: &mut dyn FnMut(Stage, f32) -> bool,
    ) -> Result<Fitted, PersonalError> {
        let (model, scans, opts, template) = (self.model, self.scans, self.opts, &self.template);
        let key = inputs_key(model, scans);
        let fits_path = self.work.join("fits.json");
        let saved: Option<SavedFits> = std::fs::read(&fits_path)
            .ok()
            .and_then(|b| serde_json::from_slice(&b).ok())
            .filter(|s: &SavedFits| s.key == key && s.fits.len() == scans.len());
        let fitter = Fitter::phrit(model, template, opts.fit_resolution)?;
        let mut out = Fitted {
            fits: Vec::with_capacity(scans.len()),
            carried: Vec::with_capacity(scans.len()),
            fitted: Vec::with_capacity(scans.len()),
            right_clouds: Vec::with_capacity(scans.len()),
            resumed: saved.is_some(),
        };
        for (k, scan) in scans.iter().enumerate() {
            let right = as_right(&scan.cloud, scan.hand)?;
            let cloud = right.as_ref().unwrap_or(&scan.cloud);
            let mut fit = match saved.as_ref().map(|s| s.fits[k].clone()) {
                Some(f) => f,
                None => self.fit_one(&fitter, k, cloud, progress)?,
            };
            // Given keypoints are the scan's skeleton: the personal surface is carried through
            // them, so that the model posed to another pose's keypoints of the same kind stays
            // on the hand (the fit moves them to make up for the shape it cannot reach).
            fit.carried = match scan.keypoints {
                Some(given) if opts.keep_keypoints => given.iter().map(|p| p.to_array()).collect(),
                _ => fit.keypoints.clone(),
            };
            let right_skeleton = |kp: &[[f32; 3]]| {
                Skeleton::new(
                    std::array::from_fn(|i| {
                        scan.hand
                            .mirror_point(Vec3::from(kp.get(i).copied().unwrap_or_default()))
                    }),
                    Hand::Right,
                )
            };
            out.fitted.push(right_skeleton(&fit.keypoints)?);
            out.carried.push(right_skeleton(&fit.carried)?);
            out.fits.push(fit);
            out.right_clouds.push(right);
        }
        let text = serde_json::to_vec(&SavedFits {
            key,
            fits: out.fits.clone(),
        })
        .map_err(|e| folder_err(&fits_path, e))?;
        crate::files::write_atomic(&fits_path, &text).map_err(|e| folder_err(&fits_path, e))?;
        Ok(out)
    }

    /// Fits scan `k` (its right-hand cloud `cloud`), scores the fit and checks that it looks
    /// like a hand of its side.
    fn fit_one(
        &self,
        fitter: &Fitter,
        k: usize,
        cloud: &Cloud,
        progress: &mut dyn FnMut(Stage, f32) -> bool,
    ) -> Result<ScanFit, PersonalError> {
        let scan = &self.scans[k];
        let stage = Stage::Fit {
            k,
            n: self.scans.len(),
        };
        let r = fit_scan(
            fitter,
            scan,
            scan.keypoints,
            scan.hand,
            self.opts,
            progress,
            stage,
        )
        .map_err(|e| match e {
            PersonalError::Cancelled => e,
            e => PersonalError::Scan {
                scan: scan.name.clone(),
                problem: format!(
                    "this does not look like a hand: no fit of the hand to it could be made ({e})"
                ),
            },
        })?;
        let gamma = r.gamma.clone().unwrap_or_default();
        let kp = r.keypoints.map(|p| scan.hand.mirror_point(p));
        let skel = Skeleton::new(kp, Hand::Right)?;
        let (before, _) = score_posed(
            &self.model.weights,
            &self.template,
            &self.canonical_fit,
            &skel,
            &gamma,
            cloud,
            scan.seen_from_right(),
        )?;
        checks::check_looks_like_hand(
            fitter,
            self.model,
            &self.template,
            &self.canonical_fit,
            scan,
            &before,
            self.opts,
        )?;
        Ok(ScanFit {
            name: scan.name.clone(),
            hand: scan.hand.name().to_string(),
            keypoints: r.keypoints.iter().map(|p| p.to_array()).collect(),
            carried: Vec::new(),
            gamma,
            fit_seconds: r.seconds,
            before,
            after: None,
            cycle_mm: None,
        })
    }

    /// Stage 2: checks the scans are of one hand (their bone lengths agree) and returns its
    /// shape code and bone lengths, the means of the fits'.
    fn one_hand(&self, fitted: &Fitted) -> Result<(Vec<f32>, [f32; NUM_BONES]), PersonalError> {
        let scans = self.scans;
        let lengths: Vec<[f32; NUM_BONES]> =
            fitted.carried.iter().map(|s| s.bone_lengths()).collect();
        for i in 0..lengths.len() {
            for j in i + 1..lengths.len() {
                let d = checks::length_difference(&lengths[i], &lengths[j]);
                if d > SAME_HAND_LOG_RATIO {
                    return Err(PersonalError::DifferentHands {
                        first: scans[i].name.clone(),
                        second: scans[j].name.clone(),
                        percent: d * 100.0,
                        limit: SAME_HAND_LOG_RATIO * 100.0,
                    });
                }
            }
        }
        let fits = &fitted.fits;
        let mut gamma = vec![0.0f32; fits[0].gamma.len()];
        for f in fits {
            for (g, x) in gamma.iter_mut().zip(&f.gamma) {
                *g += x / fits.len() as f32;
            }
        }
        let mean_lengths: [f32; NUM_BONES] = std::array::from_fn(|b| {
            lengths.iter().map(|l| l[b]).sum::<f32>() / lengths.len() as f32
        });
        Ok((gamma, mean_lengths))
    }

    /// Stage 3: carries each scan's points (thinned to `points_per_scan`) into canonical
    /// space through its carried skeleton and the InvDeformNets of `frozen`, with the cycle
    /// correction; records each scan's cycle error.
    fn carry_to_canonical(
        &self,
        frozen: &crate::model::Phrit,
        gamma: &[f32],
        fitted: &mut Fitted,
    ) -> Result<CanonicalPoints, PersonalError> {
        let (model, template, work) = (self.model, &self.template, self.work);
        let inference = Device::flex();
        let mut canonical = CanonicalPoints::default();
        let parts_of: Vec<usize> = self
            .canonical_fit
            .weights
            .iter()
            .map(|w| {
                (0..w.len())
                    .max_by(|&a, &b| w[a].total_cmp(&w[b]))
                    .unwrap_or(0)
            })
            .collect();
        let engine = Engine::new(
            model.weights.clone(),
            &template.rest,
            self.canonical_fit.clone(),
        )?;
        for (k, skel) in fitted.carried.iter().enumerate() {
            let cloud = fitted.right_cloud(self.scans, k);
            let posed = engine.pose_mesh(skel, gamma)?;
            let normals = posed.vertex_normals();
            let flat: Vec<[f32; 3]> = posed.positions.iter().map(|p| p.to_array()).collect();
            let tree = ImmutableKdTree::<f32, 3>::new_from_slice(&flat)
                .map_err(|e| folder_err(work, format!("cannot index the fitted mesh: {e:?}")))?;
            let stride = cloud
                .points
                .len()
                .div_ceil(self.opts.points_per_scan.max(1))
                .max(1);
            let (mut pts, mut nrm, mut parts) = (Vec::new(), Vec::new(), Vec::new());
            for i in (0..cloud.points.len()).step_by(stride) {
                let p = cloud.points[i];
                let v = tree
                    .query(&p.to_array())
                    .nearest_one::<SquaredEuclidean<f32>>()
                    .execute()
                    .item as usize;
                let mut n = cloud.normals[i];
                if n.dot(normals[v]) < 0.0 {
                    n = -n;
                }
                pts.push(p);
                nrm.push(n);
                parts.push(parts_of[v]);
            }
            let carried = pullback::ScanPoints {
                points: &pts,
                normals: &nrm,
                parts: &parts,
            };
            let mut pulled = pull_back(frozen, &template.rest, skel, gamma, carried, &inference);
            let (before, after) = pullback::correct_cycle(
                &model.weights,
                template,
                skel,
                gamma,
                &mut pulled,
                carried,
                self.opts.cycle_steps,
            )?;
            fitted.fits[k].cycle_mm = Some([before * 1e3, after * 1e3]);
            canonical.extend(pulled);
        }
        Ok(canonical)
    }

    /// Stage 4: refines `phrit`'s RefNet on the canonical points, checkpointed in the work
    /// folder (resumed from there when the fits were). Returns it with its last losses.
    fn refine(
        &self,
        phrit: &crate::model::Phrit,
        canonical: &CanonicalPoints,
        resumed: bool,
        device: &Device,
        progress: &mut dyn FnMut(Stage, f32) -> bool,
    ) -> Result<(Refinement, Option<RefineLosses>), PersonalError> {
        let (opts, work) = (self.opts, self.work);
        let trained = |pts: &[Vec3]| crate::engine::refnet_sdf(&self.model.weights, pts);
        let domain = Domain::sample(
            &canonical.points,
            16 * opts.refine.domain.max(256),
            opts.refine.keep_beyond_m,
            opts.refine.seed,
            &trained,
        );
        let mut refinement = Refinement::new(phrit.refnet.clone());
        let checkpoint = work.join("refnet.safetensors");
        let optim_path = work.join("refnet-optimizer.bin");
        let step_path = work.join("refnet-step.json");
        if let Some(step) = std::fs::read_to_string(&step_path)
            .ok()
            .and_then(|s| s.trim().parse::<usize>().ok())
            && resumed
            && checkpoint.exists()
            && optim_path.exists()
        {
            let mut net = refinement.net.clone();
            let mut store = burn::store::SafetensorsStore::from_file(&checkpoint);
            use burn::store::ModuleSnapshot;
            net.load_from(&mut store)
                .map_err(|e| folder_err(&checkpoint, e))?;
            let rec = burn::optim::OptimizerRecord::load(optim_path.clone())
                .map_err(|e| folder_err(&optim_path, format!("{e:?}")))?;
            refinement = Refinement {
                net,
                optim: refinement.optim.load_record(rec),
                step,
            };
        }
        let steps = opts.refine.steps;
        let mut last = None;
        while refinement.step < steps {
            let until = (refinement.step + opts.checkpoint_every.max(1)).min(steps);
            let mut cancelled = false;
            let mut report = |s: usize, _: &RefineLosses| {
                cancelled = !progress(Stage::Refine { step: s, steps }, s as f32 / steps as f32);
                !cancelled
            };
            last = refinement
                .run(canonical, &domain, &opts.refine, until, device, &mut report)
                .or(last);
            if cancelled {
                return Err(PersonalError::Cancelled);
            }
            folder::save_refinement(&refinement, &checkpoint, &optim_path, &step_path)?;
        }
        Ok((refinement, last))
    }

    /// Stage 6: scores the plain fit and the personal model (written in the work folder,
    /// posed to the carried keypoints with `gamma`) against each scan.
    fn score_after(&self, gamma: &[f32], fitted: &mut Fitted) -> Result<(), PersonalError> {
        let (model, template, opts) = (self.model, &self.template, self.opts);
        let weights = Weights::load(self.work)?;
        let canonical_after = extract_canonical(&weights, template, opts.resolution);
        let canonical_before = model.canonical(template, opts.resolution)?;
        for k in 0..self.scans.len() {
            let cloud = fitted.right_cloud(self.scans, k);
            let eye = self.scans[k].seen_from_right();
            let (before, _) = score_posed(
                &model.weights,
                template,
                &canonical_before,
                &fitted.fitted[k],
                &fitted.fits[k].gamma,
                cloud,
                eye,
            )?;
            let (after, _) = score_posed(
                &weights,
                template,
                &canonical_after,
                &fitted.carried[k],
                gamma,
                cloud,
                eye,
            )?;
            fitted.fits[k].before = before;
            fitted.fits[k].after = Some(after);
        }
        Ok(())
    }
}

//! The trainer (§3.2): Adam at 5e-4, halved at 25 % and 50 % of the schedule, on batches of
//! training scans; periodic atomic checkpoints (weights in safetensors, optimiser state, step)
//! and a CSV loss log; resume after a kill, losing at most one checkpoint interval. Batches are
//! drawn from a per-step seed, so a resumed run sees the same batches as an uninterrupted one.

pub mod batch;
pub mod step;
pub mod warmup;

use std::io::Write as _;
use std::path::{Path, PathBuf};

use burn::module::Module;
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::store::{ModuleSnapshot, SafetensorsStore};
use burn::tensor::Device;
use rand::SeedableRng;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::data::{ScanSource, Split};
use crate::geometry::bvh::Bvh;
use crate::model::losses::LossWeights;
use crate::model::{Phrit, PhritConfig};
use crate::template::Template;
use batch::BatchSizes;
pub use step::{LossValues, objective};

/// Why training stopped.
#[derive(Debug, Error)]
pub enum TrainError {
    /// A file could not be read or written.
    #[error("{path}: {message}")]
    File {
        /// The file.
        path: String,
        /// What went wrong.
        message: String,
    },
    /// The data are unusable.
    #[error("data: {0}")]
    Data(String),
}

fn file_err(path: &Path, e: impl std::fmt::Display) -> TrainError {
    TrainError::File {
        path: path.display().to_string(),
        message: e.to_string(),
    }
}

/// Training settings; saved as `config.json` beside the weights.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct TrainConfig {
    /// Total optimisation steps.
    pub steps: usize,
    /// Scans per batch.
    pub batch_scans: usize,
    /// Batch sizes.
    pub sizes: BatchSizes,
    /// Initial learning rate.
    pub lr: f64,
    /// Steps between checkpoints.
    pub checkpoint_every: usize,
    /// Steps between loss-log rows.
    pub log_every: usize,
    /// Seed of the batch draws.
    pub seed: u64,
    /// RefNet warm-up steps on the template's SDF before the main objective.
    #[serde(default)]
    pub warmup_steps: usize,
    /// Replace each scan's registration by the template posed by LBS on the scan's keypoints
    /// ([`pseudo_register`]): approximate correspondences, like the MANO fits the paper's
    /// E_mano uses, instead of the synthetic set's exact ones.
    #[serde(default)]
    pub lbs_registration: bool,
    /// Model widths and depths (serialised as burn's config JSON).
    pub model: serde_json::Value,
    /// The loss weights (serialised as burn's config JSON).
    pub weights: serde_json::Value,
}

impl TrainConfig {
    /// The defaults of `phrit train` for a given number of training identities.
    pub fn new(identities: usize, steps: usize) -> TrainConfig {
        let model = PhritConfig::new(crate::model::RefNetConfig::new(), identities);
        TrainConfig {
            steps,
            batch_scans: 4,
            sizes: BatchSizes {
                points: 1024,
                registration: 256,
                dense_upsample: 0,
                dense_mean: false,
                domain: 2048,
            },
            lr: 5e-4,
            checkpoint_every: 100,
            log_every: 10,
            seed: 0,
            warmup_steps: 300,
            lbs_registration: false,
            model: serde_json::to_value(&model).unwrap_or_default(),
            weights: serde_json::to_value(LossWeights::new()).unwrap_or_default(),
        }
    }

    /// The model configuration.
    pub fn model_config(&self) -> Result<PhritConfig, TrainError> {
        serde_json::from_value(self.model.clone())
            .map_err(|e| TrainError::Data(format!("model config: {e}")))
    }

    /// The loss weights.
    pub fn loss_weights(&self) -> Result<LossWeights, TrainError> {
        serde_json::from_value(self.weights.clone())
            .map_err(|e| TrainError::Data(format!("loss weights: {e}")))
    }

    /// Learning rate at `step`: halved at 25 % and again at 50 % of the schedule.
    pub fn lr_at(&self, step: usize) -> f64 {
        let f = step as f64 / self.steps.max(1) as f64;
        self.lr
            * if f >= 0.5 {
                0.25
            } else if f >= 0.25 {
                0.5
            } else {
                1.0
            }
    }
}

/// The checkpoint's progress record (`state.json`).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct TrainState {
    /// Steps completed.
    pub step: usize,
    /// The last logged losses.
    pub last: Option<LossValues>,
    /// Training identities, in shape-code row order.
    pub identities: Vec<usize>,
}

/// Paths inside a model directory.
pub struct ModelDir(pub PathBuf);

impl ModelDir {
    /// `config.json`.
    pub fn config(&self) -> PathBuf {
        self.0.join("config.json")
    }
    /// `model.safetensors`.
    pub fn weights(&self) -> PathBuf {
        self.0.join("model.safetensors")
    }
    /// `optimizer.bin`.
    pub fn optimizer(&self) -> PathBuf {
        self.0.join("optimizer.bin")
    }
    /// `checkpoint/model-STEP.safetensors`: the weights `state.json` at `step` commits to.
    pub fn checkpoint_weights(&self, step: usize) -> PathBuf {
        self.0
            .join("checkpoint")
            .join(format!("model-{step:08}.safetensors"))
    }
    /// `checkpoint/optimizer-STEP.bin`.
    pub fn checkpoint_optimizer(&self, step: usize) -> PathBuf {
        self.0
            .join("checkpoint")
            .join(format!("optimizer-{step:08}.bin"))
    }
    /// `state.json`.
    pub fn state(&self) -> PathBuf {
        self.0.join("state.json")
    }
    /// `losses.csv`.
    pub fn losses(&self) -> PathBuf {
        self.0.join("losses.csv")
    }
}

/// Saves the weights atomically (safetensors written beside, then renamed).
pub fn save_weights(model: &Phrit, path: &Path) -> Result<(), TrainError> {
    let tmp = path.with_extension("safetensors.tmp");
    let mut store = SafetensorsStore::from_file(&tmp).overwrite(true);
    model.save_into(&mut store).map_err(|e| file_err(&tmp, e))?;
    std::fs::rename(&tmp, path).map_err(|e| file_err(path, e))
}

/// Loads weights into a model of the right configuration.
pub fn load_weights(model: Phrit, path: &Path) -> Result<Phrit, TrainError> {
    if !path.exists() {
        return Err(file_err(path, "no such file"));
    }
    let mut model = model;
    let mut store = SafetensorsStore::from_file(path);
    let result = model.load_from(&mut store).map_err(|e| {
        let text = e.to_string();
        let mismatches = text.matches("ShapeMismatch").count();
        if mismatches > 0 {
            let first = text.split("ShapeMismatch").nth(1).unwrap_or("").split('}').take(3).collect::<Vec<_>>().join("}");
            file_err(path, format!("weights do not fit the model: {mismatches} tensors have other shapes (first:{first}}})"))
        } else {
            let short: String = text.chars().take(300).collect();
            file_err(path, format!("not usable weights: {short}"))
        }
    })?;
    if !result.errors.is_empty() || !result.missing.is_empty() {
        return Err(file_err(
            path,
            format!(
                "weights do not fit the model ({} errors, {} missing tensors)",
                result.errors.len(),
                result.missing.len()
            ),
        ));
    }
    Ok(model.with_stable_ids())
}

/// Progress callback: step, losses.
pub type Progress<'a> = &'a mut dyn FnMut(usize, &LossValues);

/// Replaces `scan`'s registration by the template's geometry posed by LBS on the scan's
/// keypoints: a parametric model's fit, whose correspondences are only approximately on the
/// scan's surface (the synthetic set's own registrations are exact).
pub fn pseudo_register(
    template: &Template,
    scan: &mut crate::data::Scan,
) -> Result<(), TrainError> {
    let s = crate::Skeleton::new(scan.keypoints, crate::Hand::Right)
        .map_err(|e| TrainError::Data(format!("scan {}: {e}", scan.meta.id)))?;
    scan.registration = crate::lbs::pose_geometry(template, &s);
    Ok(())
}

/// Trains (or resumes) into `dir`. With `until`, stops after that step (after writing its
/// checkpoint), as a kill would.
pub fn train(
    source: &dyn ScanSource,
    dir: &Path,
    config: &TrainConfig,
    resume: bool,
    until: Option<usize>,
    progress: Progress,
) -> Result<TrainState, TrainError> {
    let md = ModelDir(dir.to_path_buf());
    std::fs::create_dir_all(dir).map_err(|e| file_err(dir, e))?;
    let template = Template::bundled().map_err(|e| TrainError::Data(e.to_string()))?;
    let bvh = Bvh::new(template.geometry.clone());
    let train_idx: Vec<usize> = (0..source.metas().len())
        .filter(|&i| source.metas()[i].split == Split::Train)
        .collect();
    if train_idx.is_empty() {
        return Err(TrainError::Data("the dataset has no training scans".into()));
    }
    let mut identities: Vec<usize> = train_idx
        .iter()
        .map(|&i| source.metas()[i].identity)
        .collect();
    identities.sort_unstable();
    identities.dedup();

    let device = Device::flex().autodiff();
    let model_config = config.model_config()?;
    let weights = config.loss_weights()?;
    // Seeded, so that a run is reproducible and a resumed run matches an uninterrupted one.
    let mut model = {
        let _guard = DEVICE_RNG.lock().unwrap_or_else(|e| e.into_inner());
        device.seed(config.seed);
        model_config.init(&device)
    };
    let mut optim: ModuleOptimizer = AdamConfig::new().init();
    let mut start = 0;
    if resume && md.state().exists() {
        let state: TrainState = serde_json::from_slice(
            &std::fs::read(md.state()).map_err(|e| file_err(&md.state(), e))?,
        )
        .map_err(|e| file_err(&md.state(), e))?;
        // The step-tagged files `state.json` committed to (older layouts: the top-level ones).
        let (weights_path, optimizer_path) = if md.checkpoint_weights(state.step).exists() {
            (
                md.checkpoint_weights(state.step),
                md.checkpoint_optimizer(state.step),
            )
        } else {
            (md.weights(), md.optimizer())
        };
        model = load_weights(model, &weights_path)?;
        if optimizer_path.exists() {
            let rec = burn::optim::OptimizerRecord::load(optimizer_path.clone()).map_err(|e| {
                file_err(&optimizer_path, format!("not an optimiser record: {e:?}"))
            })?;
            optim = optim.load_record(rec);
        } else {
            // A checkpoint copied without its optimiser state (to keep it small) resumes with
            // fresh Adam moments.
            tracing::warn!(
                "{}: missing; resuming with a fresh optimiser state",
                md.optimizer().display()
            );
        }
        start = state.step;
        identities = state.identities;
        truncate_log(&md.losses(), start)?;
    } else {
        let text = serde_json::to_vec_pretty(config).map_err(|e| file_err(&md.config(), e))?;
        crate::export::write_atomic(&md.config(), &text).map_err(|e| file_err(&md.config(), e))?;
        crate::export::write_atomic(
            &md.losses(),
            b"step,total,sdf,norm,cycle,mano,regu,off_surface,igr,lr\n",
        )
        .map_err(|e| file_err(&md.losses(), e))?;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(config.seed ^ 0x5EED);
        model.refnet = warmup::warm_up(
            model.refnet,
            &template,
            config.warmup_steps,
            &mut rng,
            &device,
        );
        model = model.with_stable_ids();
    }
    let mut last = None;
    let end = until.unwrap_or(config.steps).min(config.steps);
    for step in start..end {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(
            config.seed ^ (step as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15),
        );
        let mut scans = Vec::with_capacity(config.batch_scans);
        let mut codes = Vec::with_capacity(config.batch_scans);
        for _ in 0..config.batch_scans {
            let i = train_idx[rand::Rng::random_range(&mut rng, 0..train_idx.len())];
            let mut scan = source
                .load(i)
                .map_err(|e| TrainError::Data(e.to_string()))?;
            if config.lbs_registration {
                pseudo_register(&template, &mut scan)?;
            }
            let row = identities
                .binary_search(&scan.meta.identity)
                .map_err(|_| TrainError::Data("unknown identity".into()))?;
            codes.push(row as i32);
            scans.push(scan);
        }
        let batch = batch::build(&template, &bvh, &scans, &codes, config.sizes, &mut rng)
            .map_err(|e| TrainError::Data(e.to_string()))?;
        let (loss, values) = objective(&model, &template, &batch, &weights, &device);
        let grads = GradientsParams::from_grads(loss.backward(), &model);
        model = optim.step(config.lr_at(step), model, grads);
        progress(step + 1, &values);
        last = Some(values);
        if (step + 1) % config.log_every == 0 {
            append_log(&md.losses(), step + 1, &values, config.lr_at(step))?;
        }
        if (step + 1) % config.checkpoint_every == 0 || step + 1 == end {
            checkpoint(
                &md,
                &model,
                &optim,
                &TrainState {
                    step: step + 1,
                    last,
                    identities: identities.clone(),
                },
            )?;
        }
    }
    Ok(TrainState {
        step: end.max(start),
        last,
        identities,
    })
}

fn append_log(path: &Path, step: usize, v: &LossValues, lr: f64) -> Result<(), TrainError> {
    let mut f = std::fs::OpenOptions::new()
        .append(true)
        .open(path)
        .map_err(|e| file_err(path, e))?;
    writeln!(
        f,
        "{step},{},{},{},{},{},{},{},{},{lr}",
        v.total, v.sdf, v.norm, v.cycle, v.mano, v.regu, v.off_surface, v.igr
    )
    .map_err(|e| file_err(path, e))
}

/// Drops log rows after `step` (written after the last checkpoint of a killed run).
fn truncate_log(path: &Path, step: usize) -> Result<(), TrainError> {
    let Ok(text) = std::fs::read_to_string(path) else {
        return Ok(());
    };
    let kept: Vec<&str> = text
        .lines()
        .filter(|l| {
            l.split(',')
                .next()
                .and_then(|s| s.parse::<usize>().ok())
                .is_none_or(|s| s <= step)
        })
        .collect();
    crate::export::write_atomic(path, format!("{}\n", kept.join("\n")).as_bytes())
        .map_err(|e| file_err(path, e))
}

/// Writes a checkpoint so that a kill at any moment leaves a consistent one: the step-tagged
/// weights and optimiser state under `checkpoint/`, then `state.json` (the commit point: a
/// resume reads the files of its step), then the top-level `model.safetensors` and
/// `optimizer.bin` that inference reads; older step-tagged files are removed last. Every file is
/// written atomically.
fn checkpoint(
    md: &ModelDir,
    model: &Phrit,
    optim: &ModuleOptimizer,
    state: &TrainState,
) -> Result<(), TrainError> {
    let (w, o) = (
        md.checkpoint_weights(state.step),
        md.checkpoint_optimizer(state.step),
    );
    let folder = md.0.join("checkpoint");
    std::fs::create_dir_all(&folder).map_err(|e| file_err(&folder, e))?;
    save_weights(&model.valid(), &w)?;
    let bytes = optim
        .to_record()
        .into_bytes()
        .map_err(|e| file_err(&o, format!("{e:?}")))?;
    crate::export::write_atomic(&o, &bytes).map_err(|e| file_err(&o, e))?;
    let text = serde_json::to_vec_pretty(state).map_err(|e| file_err(&md.state(), e))?;
    crate::export::write_atomic(&md.state(), &text).map_err(|e| file_err(&md.state(), e))?;
    let weights = std::fs::read(&w).map_err(|e| file_err(&w, e))?;
    crate::export::write_atomic(&md.weights(), &weights).map_err(|e| file_err(&md.weights(), e))?;
    crate::export::write_atomic(&md.optimizer(), &bytes)
        .map_err(|e| file_err(&md.optimizer(), e))?;
    let keep = [w.file_name(), o.file_name()];
    for entry in std::fs::read_dir(&folder).into_iter().flatten().flatten() {
        if !keep.contains(&Some(entry.file_name().as_os_str())) {
            let _ = std::fs::remove_file(entry.path());
        }
    }
    Ok(())
}

/// Held while a model is initialised: the device's random generator is process-wide, and
/// a run seeds it, so another thread's draws in between (a test loading a model) would change
/// the run's initial weights.
static DEVICE_RNG: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Loads a trained model for inference (no autodiff).
pub fn load_model(
    dir: &Path,
    device: &Device,
) -> Result<(Phrit, TrainConfig, TrainState), TrainError> {
    let md = ModelDir(dir.to_path_buf());
    let config: TrainConfig =
        serde_json::from_slice(&std::fs::read(md.config()).map_err(|e| file_err(&md.config(), e))?)
            .map_err(|e| file_err(&md.config(), e))?;
    let state: TrainState =
        serde_json::from_slice(&std::fs::read(md.state()).map_err(|e| file_err(&md.state(), e))?)
            .map_err(|e| file_err(&md.state(), e))?;
    let model = {
        // Its draws (overwritten by the weights) must not shift a concurrent run's seeded ones.
        let _guard = DEVICE_RNG.lock().unwrap_or_else(|e| e.into_inner());
        config.model_config()?.init(device)
    };
    let model = load_weights(model, &md.weights())?;
    Ok((model, config, state))
}

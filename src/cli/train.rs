//! `phrit train`: a PHRIT model trained on a dataset, resumable from its last checkpoint.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use phrit::data::ScanSource;
use phrit::data::disk::DiskDataset;

/// Options of `phrit train`.
#[derive(Debug, Args)]
pub struct TrainArgs {
    /// Dataset folder (see `phrit data synth`).
    #[arg(long, value_name = "DIR")]
    pub data: PathBuf,
    /// Model folder: config, weights, optimiser state, loss log.
    #[arg(long, value_name = "MODEL_DIR")]
    pub out: PathBuf,
    /// Total optimisation steps (7,200 take about 2 hours on 2 cores).
    #[arg(long, default_value_t = 7_200)]
    pub steps: usize,
    /// Continue from the folder's last checkpoint.
    #[arg(long)]
    pub resume: bool,
    /// Steps between checkpoints.
    #[arg(long, default_value_t = 100)]
    pub checkpoint_every: usize,
    /// Ablation: drop E_norm (w_n = 0).
    #[arg(long)]
    pub no_norm_loss: bool,
    /// Ablation: a holistic DeformNet with the same total depth.
    #[arg(long)]
    pub no_skip: bool,
    /// Ablation E_mano+: the registration upsampled ×10 through barycentric coordinates,
    /// summed as in Eq. 2 (×10 the weight of E_mano).
    #[arg(long)]
    pub dense_mano: bool,
    /// E_mano+ averaged over its points instead (the weight of E_mano).
    #[arg(long, conflicts_with = "dense_mano")]
    pub dense_mano_mean: bool,
    /// Supervise E_mano with the template posed by LBS on each scan's keypoints (approximate,
    /// like the paper's MANO registrations) instead of the exact synthetic registrations.
    #[arg(long)]
    pub lbs_registration: bool,
}

/// Runs `phrit train`.
pub(super) fn run(args: &TrainArgs) -> Result<()> {
    let TrainArgs {
        data,
        out,
        steps,
        resume,
        checkpoint_every,
        no_norm_loss,
        no_skip,
        dense_mano,
        dense_mano_mean,
        lbs_registration,
    } = args;
    let (steps, resume, checkpoint_every) = (*steps, *resume, *checkpoint_every);
    use phrit::train::{TrainConfig, TrainState};
    let ds = DiskDataset::open(data)?.with_meshes(false);
    let out = out.as_path();
    let identities = {
        let mut ids: Vec<usize> = ds
            .metas()
            .iter()
            .filter(|m| m.split == phrit::data::Split::Train)
            .map(|m| m.identity)
            .collect();
        ids.sort_unstable();
        ids.dedup();
        ids.len()
    };
    let config_path = out.join("config.json");
    let mut config = if resume && config_path.exists() {
        serde_json::from_slice::<TrainConfig>(&std::fs::read(&config_path)?)
            .with_context(|| format!("{}: not a training config", config_path.display()))?
    } else {
        let mut c = TrainConfig::new(identities, steps);
        let mut model = c.model_config()?;
        model.no_skip = *no_skip;
        c.model = serde_json::to_value(&model)?;
        let mut w = c.loss_weights()?;
        if *no_norm_loss {
            w.norm = 0.0;
        }
        c.weights = serde_json::to_value(&w)?;
        if *dense_mano || *dense_mano_mean {
            c.sizes.dense_upsample = 10;
            c.sizes.dense_mean = *dense_mano_mean;
        }
        c.lbs_registration = *lbs_registration;
        c.checkpoint_every = checkpoint_every.max(1);
        c
    };
    config.steps = steps;
    let bar = indicatif::ProgressBar::new(steps as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} {elapsed}<{eta} {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let state: TrainState =
        phrit::train::train(&ds, out, &config, resume, None, &mut |step, v| {
            bar.set_position(step as u64);
            bar.set_message(format!(
            "total {:.4} sdf {:.5} norm {:.3} cyc {:.5} mano {:.5} regu {:.3} off {:.3} igr {:.3}",
            v.total, v.sdf, v.norm, v.cycle, v.mano, v.regu, v.off_surface, v.igr
        ));
        })?;
    bar.finish();
    eprintln!("trained to step {} into {}", state.step, out.display());
    Ok(())
}

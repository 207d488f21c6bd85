//! `phrit eval`: a model and the LBS baseline scored on held-out scans, skeleton-only and with
//! γ fitted per identity.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use phrit::Template;

use super::args::model_dir;

/// Options of `phrit eval`.
#[derive(Debug, Args)]
pub struct EvalArgs {
    /// The model: a `phrit train` folder or `bundled` (the default; see `phrit --help`).
    #[arg(long, value_name = "MODEL_DIR")]
    pub model: Option<PathBuf>,
    /// Dataset folder.
    #[arg(long, value_name = "DIR")]
    pub data: PathBuf,
    /// Which split to score (its non-neutral scans).
    #[arg(long, default_value = "test", value_name = "train|test")]
    pub split: String,
    /// Marching-cubes resolution of the canonical mesh.
    #[arg(long, default_value_t = 128)]
    pub resolution: usize,
    /// Adam steps fitting γ on each identity's neutral scan.
    #[arg(long, default_value_t = 100)]
    pub fit_steps: usize,
    /// Score at most this many scans (evenly spread).
    #[arg(long)]
    pub max_scans: Option<usize>,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// Runs `phrit eval`.
pub(super) fn run(a: &EvalArgs) -> Result<()> {
    let split: phrit::data::Split = a.split.parse().map_err(anyhow::Error::msg)?;
    let device = burn::tensor::Device::flex().autodiff();
    let folder = phrit::engine::ModelFolder::open(model_dir(a.model.as_deref()))?;
    let (m, _, _) = phrit::train::load_model(folder.path(), &device)?;
    let ds = phrit::data::disk::DiskDataset::open(&a.data)?;
    let t = Template::bundled()?;
    let config = phrit::eval::EvalConfig {
        split,
        resolution: a.resolution,
        fit_steps: a.fit_steps,
        max_scans: a.max_scans,
    };
    let report = phrit::eval::evaluate(&m, &t, &ds, &config, &device)?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    for (name, methods) in [
        ("(a) skeleton only", &report.skeleton_only),
        ("(b) fitted shape", &report.fitted_shape),
    ] {
        println!("{name}: {} scans", methods.phrit.scans);
        println!("  method  IoU    CD-L1(mm)  NC     V2V r→s  V2S r→s  V2V s→r  V2S s→r");
        for (label, s) in [("PHRIT", &methods.phrit), ("LBS", &methods.lbs)] {
            println!(
                "  {label:<6}  {:.3}  {:>9.3}  {:.3}  {:>7.3}  {:>7.3}  {:>7.3}  {:>7.3}",
                s.iou,
                s.chamfer_l1_mm,
                s.normal_consistency,
                s.v2v_recon_to_scan_mm,
                s.v2s_recon_to_scan_mm,
                s.v2v_scan_to_recon_mm,
                s.v2s_scan_to_recon_mm
            );
        }
    }
    Ok(())
}

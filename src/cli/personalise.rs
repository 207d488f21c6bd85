//! `phrit personalise --points SCAN [--points SCAN2 …] --out MYHAND/`: a personal model
//! folder from scans of one hand ([`phrit::personal`]), usable as `--model MYHAND` by every
//! command.

use std::path::PathBuf;
use std::time::Duration;

use anyhow::{Context, Result, bail};
use clap::Args;
use phrit::Hand;
use phrit::fit::Cloud;
use phrit::personal::texture::ColouredPoints;
use phrit::personal::{self, PersonaliseOptions, ScanInput, Stage};
use phrit::pose_file::Units;

use super::args::{ReadArgs, model_dir};
use super::common::read_skeleton;

/// Options of `phrit personalise`.
#[derive(Debug, Args)]
pub struct PersonaliseArgs {
    /// A scan of the hand (PLY points or mesh, OBJ mesh), in any pose; repeat for more scans
    /// of the same hand.
    #[arg(long, value_name = "SCAN", required = true)]
    pub points: Vec<PathBuf>,
    /// Keypoints of each scan (pose files, in the order of --points; all or none).
    #[arg(long, value_name = "FILE")]
    pub keypoints: Vec<PathBuf>,
    /// The keypoints are rough (a detector's): carry the scans through the fit's keypoints
    /// instead of the given ones.
    #[arg(long)]
    pub rough_keypoints: bool,
    /// A scan shows one side of the hand only, seen from this point (x,y,z in the scans'
    /// units, e.g. a depth camera's centre); one per scan, in the order of --points (all or
    /// none). The unseen side keeps the model's surface.
    #[arg(long, value_name = "X,Y,Z", value_parser = super::fit::parse_point)]
    pub seen_from: Vec<glam::Vec3>,
    /// Which hand the scans show.
    #[arg(long, value_name = "left|right", default_value = "right")]
    pub hand: Hand,
    /// The model folder to write (an earlier personal model there is replaced).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// The model to start from: a `phrit train` folder or `bundled` (the default).
    #[arg(long, value_name = "MODEL_DIR")]
    pub model: Option<PathBuf>,
    /// Units of the scans' coordinates.
    #[arg(long, default_value = "m", value_parser = ["m", "cm", "mm"])]
    pub units: String,
    /// Refinement steps of the canonical SDF.
    #[arg(long, default_value_t = PersonaliseOptions::default().refine.steps, value_name = "N")]
    pub steps: usize,
    /// Scan points per refinement step (half as many canonical samples join them).
    #[arg(long, default_value_t = PersonaliseOptions::default().refine.points, value_name = "N")]
    pub batch: usize,
    /// The refinement's learning rate (halved at half the steps and at three quarters).
    #[arg(long, default_value_t = PersonaliseOptions::default().refine.lr, value_name = "LR")]
    pub lr: f64,
    /// Time limit of each scan's fit (s).
    #[arg(long, default_value_t = 20.0, value_name = "S")]
    pub fit_time_limit: f32,
    /// Start again instead of resuming the work folder OUT.partial of an interrupted run.
    #[arg(long)]
    pub restart: bool,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
    /// Width and height of the texture baked from the scans' colours (a PLY's vertex
    /// colours, an OBJ's vertex colours or its map_Kd image) into MYHAND/texture.png, which
    /// pose and render then use; 0 for none.
    #[arg(long, default_value_t = PersonaliseOptions::default().texture_size, value_name = "N")]
    pub texture_size: u32,
}

/// `phrit personalise`.
pub fn run(a: &PersonaliseArgs) -> Result<()> {
    if !a.keypoints.is_empty() && a.keypoints.len() != a.points.len() {
        bail!(
            "--keypoints: {} files for {} scans (give one per scan, in the same order, or none)",
            a.keypoints.len(),
            a.points.len()
        );
    }
    if !a.seen_from.is_empty() && a.seen_from.len() != a.points.len() {
        bail!(
            "--seen-from: {} points for {} scans (give one per scan, in the same order, or none)",
            a.seen_from.len(),
            a.points.len()
        );
    }
    if a.seen_from.iter().any(|p| !p.is_finite()) {
        bail!("--seen-from must be three finite numbers");
    }
    if a.steps == 0 || a.batch == 0 {
        bail!("--steps and --batch must be at least 1");
    }
    if !(a.lr.is_finite() && a.lr > 0.0) {
        bail!("--lr must be a positive number");
    }
    if a.texture_size > 4096 {
        bail!("--texture-size must be at most 4096 texels");
    }
    if !(a.fit_time_limit.is_finite() && a.fit_time_limit > 0.0) {
        bail!("--fit-time-limit must be a positive number of seconds");
    }
    personal::check_out(&a.out)?;
    let to_metres = match a.units.as_str() {
        "cm" => Units::Cm.to_metres(),
        "mm" => Units::Mm.to_metres(),
        _ => 1.0,
    };
    let model = phrit::engine::LoadedModel::open(model_dir(a.model.as_deref()))?;
    let mut scans = Vec::with_capacity(a.points.len());
    for (k, path) in a.points.iter().enumerate() {
        let cloud = Cloud::load(path, to_metres)?;
        let colours = match a.texture_size {
            0 => None,
            _ => ColouredPoints::read(path, to_metres)?,
        };
        let keypoints = match a.keypoints.get(k) {
            Some(kp) => Some(*read_skeleton(kp, &ReadArgs::for_hand(a.hand))?.keypoints()),
            None => None,
        };
        scans.push(ScanInput {
            name: path.display().to_string(),
            cloud,
            keypoints,
            hand: a.hand,
            seen_from: a.seen_from.get(k).map(|p| *p * to_metres),
            colours,
        });
    }
    let defaults = PersonaliseOptions::default();
    let opts = PersonaliseOptions {
        fit_time_limit: Duration::from_secs_f32(a.fit_time_limit),
        refine: personal::RefineConfig {
            steps: a.steps,
            points: a.batch,
            domain: a.batch.div_ceil(2),
            lr: a.lr,
            ..defaults.refine
        },
        keep_keypoints: !a.rough_keypoints,
        texture_size: a.texture_size,
        ..defaults
    };
    let work = personal::work_folder(&a.out);
    if a.restart && work.exists() {
        std::fs::remove_dir_all(&work).with_context(|| work.display().to_string())?;
    }
    let bar = if a.json {
        indicatif::ProgressBar::hidden()
    } else {
        let bar = indicatif::ProgressBar::new(1000);
        bar.set_style(
            indicatif::ProgressStyle::with_template("{prefix:>14} {bar:30} {elapsed} {msg}")
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        bar
    };
    let mut progress = |stage: Stage, done: f32| {
        let prefix = match stage {
            Stage::Fit { k, n } => format!("fit {}/{n}", k + 1),
            Stage::PullBack => "canonical".to_string(),
            Stage::Refine { step, steps } => {
                bar.set_message(format!("step {step}/{steps}"));
                "refine".to_string()
            }
            Stage::Score => "score".to_string(),
        };
        bar.set_prefix(prefix);
        bar.set_position((done.clamp(0.0, 1.0) * 1000.0) as u64);
        true
    };
    // A run that fails on its input leaves nothing behind; a killed one leaves its work
    // folder to resume.
    let resuming = work.exists();
    let report = match personal::personalise(&model, &scans, &opts, &work, &mut progress) {
        Ok(r) => r,
        Err(e) => {
            if !resuming {
                let _ = std::fs::remove_dir_all(&work);
            }
            return Err(e.into());
        }
    };
    bar.finish_and_clear();
    personal::finish(&work, &a.out)?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    for s in &report.scans {
        let after = s.after.unwrap_or_default();
        println!(
            "{}: V2S fit→scan {:.3} → {:.3} mm, scan→fit {:.3} → {:.3} mm",
            s.name,
            s.before.v2s_fit_to_scan_mm,
            after.v2s_fit_to_scan_mm,
            s.before.v2s_scan_to_fit_mm,
            after.v2s_scan_to_fit_mm
        );
    }
    if let Some(t) = &report.texture {
        println!(
            "texture {} ({} × {}, {:.1} s): {:.0}% of the surface's texels from the scans' \
             colours, {:.2} mm from them on average; the rest from the nearest of those",
            t.file,
            t.size,
            t.size,
            t.seconds,
            100.0 * t.from_scan,
            t.mean_distance_mm
        );
    }
    println!(
        "wrote {} in {:.1} s (fits {:.1} s, refinement {:.1} s); use it as --model {}",
        a.out.display(),
        report.seconds,
        report.fit_seconds,
        report.refine_seconds,
        a.out.display()
    );
    Ok(())
}

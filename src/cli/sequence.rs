//! `phrit sequence`: inspect a keypoint sequence, clean it up (read and cleaned by
//! [`phrit::motion::read_clip`]), or write the synthetic test clip (see docs/motion.md).

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand};
use phrit::formats::{self, Format, Recording, Track};
use phrit::motion::clean::REFILLED_CONFIDENCE;
use phrit::motion::{self, NoiseOptions, Timing};
use phrit::skeleton::topology::bone_name;
use serde_json::json;

use super::args::{ReadArgs, SmoothArgs};
use super::common::read_clip;

/// `phrit sequence` subcommands.
#[derive(Debug, Subcommand)]
pub enum SequenceCommand {
    /// Print a sequence's frames, fps, filled keypoints, jitter and per-bone length spread.
    Info(InfoArgs),
    /// Clean a sequence up: outliers refilled, one skeleton per clip, smoothing; writes a phrit
    /// sequence with the same frames and fps.
    Clean(CleanArgs),
    /// Write the synthetic test clip: the template's right hand moving between presets at
    /// 30 fps, with detector-like noise.
    Demo(DemoArgs),
}

/// Options of `phrit sequence info`.
#[derive(Debug, Args)]
pub struct InfoArgs {
    /// The sequence: any format `phrit` reads (see docs/formats-import.md).
    pub seq: PathBuf,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
    /// Also report the mean keypoint error against this clip (same frames).
    #[arg(long, value_name = "CLEAN")]
    pub compare: Option<PathBuf>,
    /// How the keypoint file is read.
    #[command(flatten)]
    pub read: ReadArgs,
}

/// Options of `phrit sequence clean`.
#[derive(Debug, Args)]
pub struct CleanArgs {
    /// The sequence: any format `phrit` reads.
    pub seq: PathBuf,
    /// Output sequence (.json, or .npz / .npy).
    #[arg(long, value_name = "OUT.json")]
    pub out: PathBuf,
    /// How the clip is cleaned up.
    #[command(flatten)]
    pub smooth: SmoothArgs,
    /// How the keypoint file is read.
    #[command(flatten)]
    pub read: ReadArgs,
}

/// Options of `phrit sequence demo`.
#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Output sequence (with noise).
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Also write the clip without noise here.
    #[arg(long, value_name = "FILE")]
    pub clean_out: Option<PathBuf>,
    /// Number of frames.
    #[arg(long, default_value_t = 300)]
    pub frames: usize,
    /// Seed of the motion and the noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Gaussian noise on each coordinate: standard deviation in millimetres.
    #[arg(long, default_value_t = 3.0, value_name = "MM")]
    pub noise_mm: f32,
    /// Fraction of frames with one outlier keypoint.
    #[arg(long, default_value_t = 0.02, value_name = "FRACTION")]
    pub outliers: f32,
    /// Distance of an outlier keypoint from its place (millimetres).
    #[arg(long, default_value_t = 20.0, value_name = "MM")]
    pub outlier_mm: f32,
}

/// Runs one `phrit sequence` subcommand.
pub(super) fn run(command: SequenceCommand) -> Result<()> {
    match command {
        SequenceCommand::Info(a) => info(&a),
        SequenceCommand::Clean(a) => clean(&a),
        SequenceCommand::Demo(a) => demo(&a),
    }
}

/// `phrit sequence clean`: the clip read and cleaned as every command cleans one, written
/// with the file's own timing (a rate assumed for a file without timing is not written).
fn clean(a: &CleanArgs) -> Result<()> {
    let mut opts = a
        .read
        .clip_options("--frame picks one frame of a file; sequence clean cleans every frame")?;
    opts.clean = Some(a.smooth.options());
    let clip = read_clip(&a.seq, &opts, false)?;
    let mut cleaned = clip.recording;
    if clip.timing == Timing::Assumed {
        cleaned.fps = None;
    }
    formats::write(&a.out, &cleaned, Format::Phrit)?;
    println!(
        "wrote {}: {} frames{}",
        a.out.display(),
        cleaned.frame_count(),
        fps_text(&cleaned)
    );
    for t in clip.report.iter().flat_map(|r| &r.tracks) {
        let max = |v: &[f32]| v.iter().copied().fold(0.0f32, f32::max) * 100.0;
        println!(
            "{} hand: {} outlier keypoints refilled; jitter {:.3} → {:.3} mm; largest \
             bone-length spread {:.3} % → {:.3} %",
            t.hand,
            t.outliers,
            t.jitter.0 * 1e3,
            t.jitter.1 * 1e3,
            max(&t.cv_before),
            max(&t.cv_after)
        );
    }
    Ok(())
}

/// `phrit sequence demo`.
fn demo(a: &DemoArgs) -> Result<()> {
    if !(a.noise_mm.is_finite() && a.noise_mm >= 0.0) {
        bail!("--noise-mm must be a number ≥ 0, not {}", a.noise_mm);
    }
    if !(0.0..=1.0).contains(&a.outliers) {
        bail!(
            "--outliers must be a fraction in [0, 1], not {}",
            a.outliers
        );
    }
    if !(a.outlier_mm.is_finite() && a.outlier_mm >= 0.0) {
        bail!("--outlier-mm must be a number ≥ 0, not {}", a.outlier_mm);
    }
    if a.frames == 0 {
        bail!("--frames must be at least 1");
    }
    let clean = motion::synthetic_clip(a.seed, a.frames)?;
    let noisy = motion::add_noise(
        &clean,
        &NoiseOptions {
            sigma_m: a.noise_mm * 1e-3,
            outlier_fraction: a.outliers,
            outlier_m: a.outlier_mm * 1e-3,
            seed: a.seed,
        },
    );
    formats::write(&a.out, &noisy, Format::Phrit)?;
    if let Some(c) = &a.clean_out {
        formats::write(c, &clean, Format::Phrit)?;
    }
    Ok(())
}

/// The " at N fps" of a recording that has a rate.
fn fps_text(rec: &Recording) -> String {
    match rec.fps {
        Some(f) => format!(" at {f} fps"),
        None => String::new(),
    }
}

/// What `phrit sequence info` reports for one hand.
fn track_json(t: &Track, reference: Option<&Track>) -> Result<serde_json::Value> {
    let cv = motion::bone_length_cv(&t.frames);
    let lengths = motion::metrics::mean_bone_lengths(&t.frames);
    let filled = t.confidence.iter().flatten().filter(|&&c| c <= 0.0).count();
    let refilled = t
        .confidence
        .iter()
        .flatten()
        .filter(|&&c| c > 0.0 && c <= REFILLED_CONFIDENCE)
        .count();
    let bones: Vec<_> = (0..cv.len())
        .map(|b| {
            json!({
                "name": bone_name(b),
                "length_mm": lengths[b] * 1e3,
                "cv_percent": cv[b] * 100.0,
            })
        })
        .collect();
    let error = match reference {
        Some(r) => Some(
            motion::keypoint_error(&t.frames, &r.frames)
                .with_context(|| format!("the {} hand: the clips differ in frame count", t.hand))?
                * 1e3,
        ),
        None => None,
    };
    Ok(json!({
        "hand": t.hand.name(),
        "filled_keypoints": filled,
        "refilled_keypoints": refilled,
        "jitter_mm": motion::jitter(&t.frames) * 1e3,
        "max_bone_cv_percent": cv.iter().copied().fold(0.0f32, f32::max) * 100.0,
        "keypoint_error_mm": error,
        "bones": bones,
    }))
}

/// `phrit sequence info`.
fn info(a: &InfoArgs) -> Result<()> {
    let (path, as_json, compare) = (a.seq.as_path(), a.json, a.compare.as_deref());
    if a.read.frame.is_some() {
        bail!("--frame picks one frame of a file; sequence info reports on every frame");
    }
    let opts = a.read.options();
    let rec = formats::read(path, &opts)?;
    let compare_opts = formats::ReadOptions {
        format: None,
        ..opts.clone()
    };
    let reference = compare
        .map(|c| formats::read(c, &compare_opts))
        .transpose()?;
    let mut hands = Vec::new();
    for t in &rec.hands {
        let r = match &reference {
            Some(r) => Some(r.track(t.hand).with_context(|| {
                format!(
                    "{}: no {} hand to compare with",
                    compare.unwrap_or(path).display(),
                    t.hand
                )
            })?),
            None => None,
        };
        hands.push(track_json(t, r)?);
    }
    let report = json!({
        "path": path.display().to_string(),
        "format": rec.format.name(),
        "frames": rec.frame_count(),
        "fps": rec.fps,
        "compared_with": compare.map(|c| c.display().to_string()),
        "hands": hands,
        "notes": rec.notes,
    });
    if as_json {
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    println!(
        "{}: {}, {} frames{}",
        path.display(),
        rec.format.name(),
        rec.frame_count(),
        fps_text(&rec)
    );
    for h in &hands {
        println!(
            "{} hand: {} filled keypoints ({} refilled by `phrit sequence clean`), jitter {:.3} mm, largest bone-length spread {:.3} %{}",
            h["hand"].as_str().unwrap_or("?"),
            h["filled_keypoints"],
            h["refilled_keypoints"],
            h["jitter_mm"].as_f64().unwrap_or(f64::NAN),
            h["max_bone_cv_percent"].as_f64().unwrap_or(f64::NAN),
            match h["keypoint_error_mm"].as_f64() {
                Some(e) => format!(", keypoint error {e:.3} mm"),
                None => String::new(),
            }
        );
        println!("  {:<16} {:>10} {:>8}", "bone", "length mm", "cv %");
        for b in h["bones"].as_array().into_iter().flatten() {
            println!(
                "  {:<16} {:>10.2} {:>8.3}",
                b["name"].as_str().unwrap_or("?"),
                b["length_mm"].as_f64().unwrap_or(f64::NAN),
                b["cv_percent"].as_f64().unwrap_or(f64::NAN)
            );
        }
    }
    for n in &rec.notes {
        println!("note: {n}");
    }
    Ok(())
}

//! `phrit animate`: a keypoint clip, read and cleaned up ([`phrit::motion::read_clip`]), out
//! as a skinned or morph-target glTF, BVH, or a PC2 point cache (see docs/motion.md).

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Args;
use phrit::Template;
use phrit::animate::{self, AnimateError, Clip, Target};
use phrit::posing::Posing;
use serde_json::json;

use super::args::{ModelArgs, ReadArgs, SmoothArgs, TemplateArgs};
use super::common::{load_template, read_clip};

/// Options of `phrit animate`.
#[derive(Debug, Args)]
pub struct AnimateArgs {
    /// The clip: a keypoint sequence in any format `phrit formats` lists.
    #[arg(long, value_name = "SEQ")]
    pub sequence: PathBuf,
    /// Output: .glb or .gltf (skinned, or morph targets with --mode morph), .usda, .usdc or
    /// .usdz (UsdSkel, or a point cache with --mode morph), .bvh, or .pc2 (with an .obj of the first
    /// frame beside it). Both hands of a two-hand file (without
    /// --hand) go into one skinned glTF or USD layer (UsdSkel or point cache), or for morph
    /// glTF, BVH and PC2 into one file per hand, `NAME-right.EXT` and `NAME-left.EXT`.
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// glTF only: `skin` animates the 16-part skeleton (small, editable); `morph` stores
    /// PHRIT's exact surface of every frame as morph targets.
    #[arg(long, default_value = "skin", value_parser = ["skin", "morph"])]
    pub mode: String,
    /// Frame rate (default: the file's, else 30); replaces the file's timestamps.
    #[arg(long, value_name = "N")]
    pub fps: Option<f32>,
    /// The model and its shape code.
    #[command(flatten)]
    pub model: ModelArgs,
    /// Print a JSON summary (frames, fps, files, bytes, seconds).
    #[arg(long)]
    pub json: bool,
    /// How the clip is cleaned up.
    #[command(flatten)]
    pub smooth: SmoothArgs,
    /// The template.
    #[command(flatten)]
    pub template: TemplateArgs,
    /// How the keypoint file is read.
    #[command(flatten)]
    pub read: ReadArgs,
}

/// Runs `phrit animate`.
pub(super) fn run(a: &AnimateArgs) -> Result<()> {
    let start = Instant::now();
    let morph = a.mode == "morph";
    let target = Target::from_path(&a.out, morph).ok_or_else(|| AnimateError::UnknownFormat {
        path: a.out.clone(),
    })?;
    if morph && matches!(target, Target::Bvh | Target::Pc2) {
        bail!(
            "{}: --mode morph is for glTF; .bvh and .pc2 have one kind each",
            a.out.display()
        );
    }
    if let Some(fps) = a.fps
        && !(fps.is_finite() && fps > 0.0)
    {
        bail!("--fps must be a positive number, not {fps}");
    }
    let clips = read_clips(a)?;
    let t = load_template(&a.template)?;
    let (posing, gamma) = posing(&a.model, &t)?;

    let frames = clips[0].frames.len();
    let bar = indicatif::ProgressBar::new((frames * clips.len()) as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} frames, {elapsed} (eta {eta})",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    // Two hands in separate files report each file's frames in turn.
    let done_before = std::sync::atomic::AtomicUsize::new(0);
    let last = std::sync::atomic::AtomicUsize::new(0);
    let summary = animate::export_hands(&a.out, target, &clips, &posing, &gamma, &|done| {
        use std::sync::atomic::Ordering::Relaxed;
        if done < last.swap(done, Relaxed) {
            done_before.fetch_add(frames, Relaxed);
        }
        bar.set_position((done_before.load(Relaxed) + done) as u64)
    })
    .with_context(|| format!("{}", a.out.display()))?;
    bar.finish_and_clear();
    let seconds = start.elapsed().as_secs_f64();
    let kind = match target {
        Target::Skin { .. } => "skin",
        Target::Morph { .. } => "morph",
        Target::Bvh => "bvh",
        Target::Pc2 => "pc2",
        Target::UsdPoints => "usd-points",
    };
    if a.json {
        let files: Vec<String> = summary
            .files
            .iter()
            .map(|f| f.display().to_string())
            .collect();
        let value = json!({
            "out": a.out.display().to_string(),
            "kind": kind,
            "frames": summary.frames,
            "fps": summary.fps,
            "duration_s": clips[0].times.last().copied().unwrap_or(0.0),
            "hands": clips.iter().map(|c| c.hand.name()).collect::<Vec<_>>(),
            "vertices": summary.vertices,
            "files": files,
            "bytes": summary.bytes,
            "seconds": seconds,
        });
        println!("{}", serde_json::to_string_pretty(&value)?);
    } else {
        let files: Vec<String> = summary
            .files
            .iter()
            .map(|f| f.display().to_string())
            .collect();
        println!(
            "wrote {} ({kind}): {} frames at {:.3} fps{}, {:.2} MB, in {seconds:.1} s",
            files.join(", "),
            summary.frames,
            summary.fps,
            if summary.vertices > 0 {
                format!(", {} vertices", summary.vertices)
            } else {
                String::new()
            },
            summary.bytes as f64 / 1e6
        );
    }
    Ok(())
}

/// The clips: every hand of the sequence (a two-hand file without `--hand`: both, the right
/// hand first), timed (`--fps`, the file's timing, else 30 fps) and cleaned up (`--smooth`
/// and friends).
fn read_clips(a: &AnimateArgs) -> Result<Vec<Clip>> {
    let path = &a.sequence;
    let name = path.display();
    let mut opts = a.read.clip_options(
        "--frame picks one frame of a file; animate uses every frame of --sequence",
    )?;
    opts.fps = a.fps;
    opts.clean = Some(a.smooth.options());
    let clip = read_clip(path, &opts, true)?;
    let times = clip.times();
    clip.recording
        .hands
        .iter()
        .map(|t| {
            Clip::new(t.hand, &t.frames, &times)
                .with_context(|| format!("{name}: the {} hand", t.hand))
        })
        .collect()
}

/// The posing the model flags name, with its shape code: LBS, or PHRIT at its resolution.
pub(super) fn posing(model: &ModelArgs, t: &Template) -> Result<(Posing, Vec<f32>)> {
    let Some(shaped) = model.load()? else {
        return Ok((Posing::lbs(t), Vec::new()));
    };
    let resolution = model.canonical_resolution();
    Ok((Posing::phrit(&shaped.model, t, resolution)?, shaped.gamma))
}

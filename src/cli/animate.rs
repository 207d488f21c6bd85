//! `phrit animate`: a keypoint clip, cleaned up, out as a skinned or morph-target glTF, BVH,
//! or a PC2 point cache (see docs/motion.md).

use std::time::Instant;

use anyhow::{Context, Result, bail};
use phrit::animate::{self, Clip, Surface, Target};
use phrit::engine::LoadedModel;
use phrit::{Hand, Template};
use serde_json::json;

use super::AnimateArgs;
use super::common::{
    ShapeChoice, load_template, model_dir, pick_track, read_recording, shape_code,
};

/// Runs `phrit animate`.
pub(super) fn run(a: &AnimateArgs) -> Result<()> {
    let start = Instant::now();
    let morph = a.mode == "morph";
    let target = Target::from_path(&a.out, morph).with_context(|| {
        format!(
            "{}: unknown animation format (use .glb, .gltf, .bvh or .pc2)",
            a.out.display()
        )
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
    let surface = surface(a, &t)?;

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
    let summary = animate::export_hands(&a.out, target, &clips, &surface, &t, &|done| {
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

/// The clips: every hand of the sequence (a two-hand file without `--hand`: both), timed
/// (`--fps`, the file's timing, else 30 fps) and cleaned up (`--smooth` and friends).
fn read_clips(a: &AnimateArgs) -> Result<Vec<Clip>> {
    let path = &a.sequence;
    let name = path.display();
    let mut rec = read_recording(path, &a.read.options(a.hand))?;
    let mut sides = Vec::new();
    if rec.hands.len() > 1 && a.hand.is_none() {
        rec.hands.sort_by_key(|t| t.hand != Hand::Right);
        sides.extend(rec.hands.iter().map(|t| t.hand));
    } else {
        let (track, side) = pick_track(&rec, a.hand, path)?;
        let track = track.clone();
        rec.hands = vec![track];
        sides.push(side);
    }
    match a.fps {
        Some(fps) => {
            rec.fps = Some(fps);
            rec.times = None;
        }
        None if rec.fps.is_none() && rec.times.is_none() => {
            eprintln!("note: {name}: no frame rate in the file; using 30 fps (--fps N sets one)");
            rec.fps = Some(30.0);
        }
        None => {}
    }
    let (cleaned, _) =
        phrit::motion::clean(&rec, &a.smooth.options()).with_context(|| format!("{name}"))?;
    let times = phrit::motion::clean::frame_times(&cleaned)
        .with_context(|| format!("{name}: the frames have no times"))?;
    cleaned
        .hands
        .iter()
        .zip(sides)
        .map(|(t, side)| {
            Clip::new(side, &t.frames, &times).with_context(|| format!("{name}: the {side} hand"))
        })
        .collect()
}

/// The surface `--lbs`, `--model`, `--identity`/`--shape-code` and the resolution flags name.
fn surface(a: &AnimateArgs, t: &Template) -> Result<Surface> {
    if a.lbs {
        return Ok(Surface::Lbs);
    }
    let model = LoadedModel::open(model_dir(a.model.as_deref()))?;
    let gamma = shape_code(
        &model,
        ShapeChoice {
            identity: a.identity,
            file: a.shape_code.clone(),
            code: None,
        },
    )?;
    let resolution = (!a.template_resolution).then_some(a.resolution);
    Ok(Surface::phrit(&model, t, resolution, gamma)?)
}

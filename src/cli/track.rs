//! `phrit track VIDEO --out clip.json|.glb|.gltf|.bvh|.pc2|.mp4`: the hands of a video
//! detected, followed and fitted frame by frame in the camera's coordinates
//! ([`phrit::fit::VideoFitter`]), cleaned up into a clip with one skeleton per hand
//! ([`phrit::motion::clean()`]), then written as a phrit sequence, an animation (the writers of
//! `phrit animate`) or the video with the fitted hands drawn over it. `phrit track FOLDER`
//! lifts another tool's per-frame 2D keypoint files the same way.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Args;
use phrit::animate::{self, Clip, Target};
use phrit::detector::{Detector, DetectorOptions, TrackerOptions};
use phrit::files::VideoReader;
use phrit::fit::inputs::{DEFAULT_MIN_CONFIDENCE, PRIOR_SAMPLES};
use phrit::fit::video::{KeypointFolder, lift_keypoint_folder};
use phrit::fit::{Camera, ShapePrior, VideoFitError, VideoFitOptions, VideoFitter};
use phrit::formats::{Format, Recording};
use phrit::motion::{CleanReport, Smoothing};
use phrit::posing::Posing;
use phrit::skeleton::Skeleton;
use serde_json::json;

use super::args::{DetectorArgs, ModelArgs, SmoothArgs};
use super::common::{BOX_HINT, count_bar, hand_proportions};
use super::fit::overlay_image;
use super::render_out::{OutKind, Sink};

/// Options of `phrit track`.
#[derive(Debug, Args)]
pub struct TrackArgs {
    /// The video (.mp4, .mov, .avi, .mkv, .webm; read through ffmpeg), or a folder of
    /// per-frame 2D keypoint files to lift to 3D (OpenPose's `*_keypoints.json` of a video,
    /// a `phrit detect` or MediaPipe result per frame; in frame order by the last number in
    /// each name).
    #[arg(value_name = "VIDEO|FOLDER")]
    pub video: PathBuf,
    /// Output: .json (phrit's sequence file: both hands, camera coordinates in metres, the
    /// frame times), .glb/.gltf (skinned), .bvh or .pc2 (as `phrit animate` writes them), or
    /// .mp4 (the video with the fitted hands drawn over it).
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// The camera (K.json, the video's frame size); default: the default camera of that size.
    #[arg(long, value_name = "K.json")]
    pub camera: Option<PathBuf>,
    /// The detector's thresholds and the most hands followed.
    #[command(flatten)]
    pub detector: DetectorArgs,
    /// While fewer than --max-hands are followed, look for new hands every N frames (1: every
    /// frame, as MediaPipe does).
    #[arg(long, default_value_t = TrackerOptions::default().palm_interval, value_name = "N")]
    pub palm_interval: usize,
    /// Landmarks at or below this confidence are not fitted.
    #[arg(long, default_value_t = DEFAULT_MIN_CONFIDENCE, value_name = "C")]
    pub min_confidence: f32,
    /// Fit the 2D landmarks alone, without the detector's world landmarks as the 3D prior.
    #[arg(long)]
    pub no_world: bool,
    /// Give every frame its own hand shape, instead of one shape for each side's frames (the
    /// clip's own: a video of one person's hands).
    #[arg(long)]
    pub each_frame_shape: bool,
    /// Only the first N frames.
    #[arg(long, value_name = "N")]
    pub frames: Option<usize>,
    /// With a keypoint folder: its frame rate (its files hold no times).
    #[arg(long, default_value_t = 30.0, value_name = "F")]
    pub fps: f32,
    /// Where a hand is on the first frame, X0,Y0,X1,Y1 in pixels (once per hand), for a hand
    /// the palm detector misses: the landmark model finds it in the box and follows it.
    #[arg(long = "box", value_name = "X0,Y0,X1,Y1", allow_hyphen_values = true,
          value_parser = phrit::detector::HandBox::parse)]
    pub boxes: Vec<phrit::detector::HandBox>,
    /// This person's own hand skeleton in any pose (a pose file or any 3D keypoint file phrit
    /// reads): its bone lengths and palm shape bind every frame's fit, and the depth follows
    /// from them. A two-hand file gives each hand its own side's; a one-hand file serves
    /// either hand (the other side mirrored). A personal model (--model MYHAND) gives its own
    /// without this flag.
    #[arg(long, value_name = "FILE")]
    pub proportions: Option<PathBuf>,
    /// The model and its shape code (for .glb, .gltf, .pc2 and .mp4).
    #[command(flatten)]
    pub model: ModelArgs,
    /// How the clip is cleaned up.
    #[command(flatten)]
    pub smooth: SmoothArgs,
    /// Print a JSON summary (frames, hands, speed, clean-up, files).
    #[arg(long)]
    pub json: bool,
}

/// What `--out` names.
#[derive(Clone, Copy, Debug, PartialEq)]
enum TrackOut {
    /// phrit's sequence JSON.
    Sequence,
    /// An animation file.
    Animation(Target),
    /// The video with the hands over it.
    Video,
}

/// The output kind from `--out`'s extension.
fn track_out(a: &TrackArgs) -> Result<TrackOut> {
    let ext = a
        .out
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    Ok(match ext.as_str() {
        "json" => TrackOut::Sequence,
        "mp4" => TrackOut::Video,
        _ => match Target::from_path(&a.out, false) {
            Some(t) => TrackOut::Animation(t),
            None => bail!(
                "{}: unknown output (use .json, .glb, .gltf, .bvh, .pc2 or .mp4)",
                a.out.display()
            ),
        },
    })
}

/// Checks the flags before the video is read.
fn check_args(a: &TrackArgs) -> Result<TrackOut> {
    let out = track_out(a)?;
    a.detector.options()?;
    if a.palm_interval == 0 {
        bail!("--palm-interval must be at least 1");
    }
    if !(0.0..1.0).contains(&a.min_confidence) {
        bail!("--min-confidence must be in 0..1, not {}", a.min_confidence);
    }
    if a.frames == Some(0) {
        bail!("--frames must be at least 1");
    }
    if !(a.fps.is_finite() && a.fps > 0.0) {
        bail!("--fps must be a positive number, not {}", a.fps);
    }
    if a.video.is_dir() {
        let dir = a.video.display();
        if out == TrackOut::Video {
            bail!(
                "{dir}: --out .mp4 draws the hands over the video's frames, and a keypoint folder has none"
            );
        }
        if !a.boxes.is_empty() {
            bail!("{dir}: --box is for a video's first frame, not a keypoint folder");
        }
    }
    if out == TrackOut::Video {
        super::render_out::check_ffmpeg()?;
    }
    Ok(out)
}

/// The camera: `--camera`, checked against the video's frame size, or the default one.
fn camera(a: &TrackArgs, size: (u32, u32)) -> Result<Camera> {
    let video = a.video.display().to_string();
    Ok(match &a.camera {
        Some(p) => {
            let c = Camera::load(p)?;
            c.check_size(&p.display().to_string(), &video, size)?;
            c
        }
        None => Camera::default_for(size.0, size.1)?,
    })
}

/// Where the time went.
#[derive(Clone, Copy, Debug, Default)]
struct Timing {
    detect: f64,
    fit: f64,
    total: f64,
}

/// The fitter's options from the flags.
fn fit_options(a: &TrackArgs) -> Result<VideoFitOptions> {
    Ok(VideoFitOptions {
        detector: a.detector.options()?,
        tracker: TrackerOptions {
            palm_interval: a.palm_interval,
        },
        min_confidence: a.min_confidence,
        world_prior: !a.no_world,
        clip_shape: !a.each_frame_shape,
        first_boxes: a.boxes.clone(),
        proportions: hand_proportions(
            a.proportions.as_deref(),
            a.model.which.model.as_deref(),
            None,
            true,
        )?,
        ..VideoFitOptions::default()
    })
}

/// A progress bar of `total` frames (hidden with `--json`).
fn frame_bar(a: &TrackArgs, total: usize) -> indicatif::ProgressBar {
    if a.json {
        indicatif::ProgressBar::hidden()
    } else {
        count_bar(total as u64, "frames")
    }
}

/// Reads a keypoint folder's frames (the first `--frames`) and lifts each to 3D.
fn fit_keypoint_folder(a: &TrackArgs) -> Result<(VideoFitter, f64)> {
    let camera = match &a.camera {
        Some(p) => Some((Camera::load(p)?, p.display().to_string())),
        None => None,
    };
    let folder = KeypointFolder {
        dir: a.video.clone(),
        camera,
        fps: a.fps,
        frames: a.frames,
    };
    let t = phrit::Template::bundled()?;
    let prior = ShapePrior::synthetic(&t.rest, PRIOR_SAMPLES);
    let bar = frame_bar(a, 0);
    let lifted = lift_keypoint_folder(
        &folder,
        &t.rest,
        prior,
        fit_options(a)?,
        &mut |done, total| {
            bar.set_length(total as u64);
            bar.set_position(done as u64);
            true
        },
    );
    bar.finish_and_clear();
    let dir = a.video.display();
    let (fitter, notes) = match lifted {
        Err(VideoFitError::NoImageSize) => {
            bail!(
                "{dir}: its files do not state the image's size: give the camera with --camera K.json"
            )
        }
        lifted => lifted.with_context(|| dir.to_string())?,
    };
    if !a.json {
        for note in notes {
            eprintln!("note: {note}");
        }
    }
    Ok((fitter, f64::from(a.fps)))
}

/// Reads, detects and fits every frame (the first `--frames`), with a progress bar.
fn fit_video(a: &TrackArgs) -> Result<(VideoFitter, f64)> {
    if a.video.is_dir() {
        return fit_keypoint_folder(a);
    }
    let name = a.video.display().to_string();
    let mut video = VideoReader::open(&a.video)?;
    let camera = camera(a, video.size)?;
    let detector = Detector::new(DetectorOptions::default())?;
    let t = phrit::Template::bundled()?;
    let prior = ShapePrior::synthetic(&t.rest, PRIOR_SAMPLES);
    let mut fitter = VideoFitter::new(&detector, camera, &t.rest, prior, fit_options(a)?);
    let limit = a.frames.unwrap_or(usize::MAX);
    let bar = frame_bar(a, video.frame_count.map_or(0, |n| n.min(limit)));
    while fitter.frames().len() < limit {
        let Some((frame, time)) = video.next_frame()? else {
            break;
        };
        fitter
            .push(&frame, time as f32)
            .with_context(|| name.clone())?;
        bar.inc(1);
    }
    bar.finish_and_clear();
    Ok((fitter, video.fps))
}

/// Runs `phrit track`.
pub(super) fn run(a: &TrackArgs) -> Result<()> {
    let start = Instant::now();
    let out = check_args(a)?;
    let name = a.video.display().to_string();
    let (mut fitter, video_fps) = fit_video(a)?;
    let frames = fitter.frames();
    let mut timing = Timing {
        detect: frames.iter().map(|f| f.detect_seconds as f64).sum(),
        fit: frames.iter().map(|f| f.fit_seconds as f64).sum(),
        total: 0.0,
    };
    // The clip's one shape, with its own bar (a long clip's refit takes a while).
    let mut bar: Option<indicatif::ProgressBar> = None;
    let _ = fitter.share_shape_with(&mut |done, total| {
        let bar = bar.get_or_insert_with(|| match a.json {
            true => indicatif::ProgressBar::hidden(),
            false => count_bar(total as u64, "hands fitted with the clip's shape"),
        });
        bar.set_position(done as u64);
        true
    });
    if let Some(bar) = bar {
        bar.finish_and_clear();
    }
    let raw = match fitter.recording() {
        Err(e @ phrit::fit::VideoFitError::NoHands) if !a.video.is_dir() => {
            bail!("{name}: {e} ({BOX_HINT} on the first frame)")
        }
        raw => raw.with_context(|| name.clone())?,
    };
    let mut clean_opts = a.smooth.options();
    if raw.frame_count() < 2 {
        clean_opts.smoothing = Smoothing::None;
    }
    let (clip, report) =
        phrit::motion::clean(&raw, &clean_opts).with_context(|| format!("{name}: clean-up"))?;
    timing.total = start.elapsed().as_secs_f64();
    let files = write(a, out, &fitter, &clip)?;
    summary(a, &fitter, &clip, &report, video_fps, timing, &files)
}

/// Writes `clip` as `--out` asks.
fn write(
    a: &TrackArgs,
    out: TrackOut,
    fitter: &VideoFitter,
    clip: &Recording,
) -> Result<Vec<PathBuf>> {
    match out {
        TrackOut::Sequence => Ok(phrit::formats::write(&a.out, clip, Format::Phrit)?),
        TrackOut::Animation(target) => {
            let t = phrit::Template::bundled()?;
            let (posing, gamma) = super::animate::posing(&a.model, &t)?;
            let summary =
                animate::export_hands(&a.out, target, &clips(clip)?, &posing, &gamma, &|_| {})
                    .with_context(|| a.out.display().to_string())?;
            Ok(summary.files)
        }
        TrackOut::Video => {
            write_video(a, fitter, clip)?;
            Ok(vec![a.out.clone()])
        }
    }
}

/// The animation clips of every hand of `clip`.
fn clips(clip: &Recording) -> Result<Vec<Clip>> {
    let times = phrit::motion::clean::frame_times(clip).context("the clip has no frame times")?;
    clip.hands
        .iter()
        .map(|t| Clip::new(t.hand, &t.frames, &times).map_err(anyhow::Error::from))
        .collect()
}

/// The video again, with each frame's fitted (cleaned) hands drawn over it through the
/// camera, and the detected landmarks (green) where there were some, as an MP4.
fn write_video(a: &TrackArgs, fitter: &VideoFitter, clip: &Recording) -> Result<()> {
    let t = phrit::Template::bundled()?;
    let (posing, gamma) = super::animate::posing(&a.model, &t)?;
    let mut video = VideoReader::open(&a.video)?;
    let fps = match clip.fps {
        Some(f) if fitter.frames().len() > 1 => f,
        _ => video.fps as f32,
    };
    let mut sink = Sink::open(OutKind::Mp4, &a.out, video.size, fps)?;
    let bar = if a.json {
        indicatif::ProgressBar::hidden()
    } else {
        count_bar(fitter.frames().len() as u64, "frames drawn")
    };
    let drawn = (|| -> Result<()> {
        for (i, f) in fitter.frames().iter().enumerate() {
            let Some((frame, _)) = video.next_frame()? else {
                bail!(
                    "{}: frame {i} is gone on the second reading",
                    a.video.display()
                );
            };
            let image = draw_frame(&posing, &gamma, fitter.camera(), clip, i, &frame, f)?;
            sink.push(Sink::prepare(OutKind::Mp4, image)?)?;
            bar.inc(1);
        }
        Ok(())
    })();
    bar.finish_and_clear();
    match drawn {
        Ok(()) => sink.finish(),
        Err(e) => {
            sink.abandon();
            Err(e)
        }
    }
}

/// Frame `i` with the hands of `clip` posed over it, where that frame's hands were seen.
fn draw_frame(
    posing: &Posing,
    gamma: &[f32],
    camera: &Camera,
    clip: &Recording,
    i: usize,
    frame: &image::RgbImage,
    seen: &phrit::fit::FrameHands,
) -> Result<image::RgbImage> {
    let mut meshes = Vec::new();
    for track in &clip.hands {
        if !seen.hands.iter().any(|h| h.fit.hand == track.hand) {
            continue;
        }
        let skel = Skeleton::new(track.frames[i], track.hand)?;
        meshes.push(posing.pose(&skel, gamma)?);
    }
    let refs: Vec<&phrit::template::RenderMesh> = meshes.iter().collect();
    let used: Vec<glam::Vec2> = seen
        .hands
        .iter()
        .flat_map(|h| h.observation.points)
        .collect();
    Ok(overlay_image(frame, camera, &refs, &used, &[], false))
}

/// Prints what was done (JSON with `--json`).
fn summary(
    a: &TrackArgs,
    fitter: &VideoFitter,
    clip: &Recording,
    report: &CleanReport,
    video_fps: f64,
    timing: Timing,
    files: &[PathBuf],
) -> Result<()> {
    let n = fitter.frames().len();
    let rate = n as f64 / timing.total.max(1e-9);
    let hands: Vec<_> = clip
        .hands
        .iter()
        .zip(&report.tracks)
        .map(|(t, r)| {
            let fitted = fitter
                .frames()
                .iter()
                .filter(|f| f.hands.iter().any(|h| h.fit.hand == t.hand))
                .count();
            let reprojection: Vec<f32> = fitter
                .frames()
                .iter()
                .flat_map(|f| f.hands.iter().filter(|h| h.fit.hand == t.hand))
                .map(|h| h.fit.mean_reprojection_px)
                .collect();
            let mean_px = reprojection.iter().sum::<f32>() / reprojection.len().max(1) as f32;
            json!({
                "hand": t.hand.name(),
                "frames_fitted": fitted,
                "mean_reprojection_px": mean_px,
                "outliers": r.outliers,
                "jitter_before": r.jitter.0,
                "jitter_after": r.jitter.1,
            })
        })
        .collect();
    let files: Vec<String> = files.iter().map(|f| f.display().to_string()).collect();
    if a.json {
        let value = json!({
            "video": a.video.display().to_string(),
            "frames": n,
            "video_fps": video_fps,
            "hands": hands,
            "notes": clip.notes,
            "seconds": timing.total,
            "detect_seconds": timing.detect,
            "fit_seconds": timing.fit,
            "frames_per_second": rate,
            "files": files,
        });
        println!("{}", serde_json::to_string_pretty(&value)?);
        return Ok(());
    }
    for note in &clip.notes {
        eprintln!("note: {note}");
    }
    for h in &hands {
        println!(
            "{} hand: fitted in {} of {n} frames, {:.1} px mean reprojection",
            h["hand"].as_str().unwrap_or(""),
            h["frames_fitted"],
            h["mean_reprojection_px"].as_f64().unwrap_or(f64::NAN),
        );
    }
    println!(
        "wrote {}: {n} frames in {:.1} s ({rate:.1} frames/s; detection {:.1} s, fits {:.1} s)",
        files.join(", "),
        timing.total,
        timing.detect,
        timing.fit
    );
    Ok(())
}

//! `phrit detect`: the hands in a photo, a folder of photos or a video, as phrit's 2D
//! keypoint JSON (with world landmarks, confidence and handedness; per frame for a video),
//! and an overlay of what was found.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;
use image::RgbImage;
use phrit::detector::{DetectedHand, Detector, HandBox, json};
use phrit::files::{VideoReader, is_video, read_image, write_atomic};
use phrit::skeleton::topology::BONES;
use serde_json::Value;

use super::args::DetectorArgs;
use super::common::{BOX_HINT, count_bar};
use super::render_out::png_bytes;

/// Options of `phrit detect`.
#[derive(Debug, Args)]
pub struct DetectArgs {
    /// A photo (PNG or JPEG), a folder of photos, or a video (.mp4, .mov, .avi, .mkv, .webm;
    /// read through ffmpeg).
    pub input: PathBuf,
    /// Where the JSON goes: phrit's 2D keypoint file, every hand with its world landmarks
    /// (metres), per-keypoint confidence and handedness; for a folder an `images` list, for a
    /// video a `frames` list with their times.
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Draw what was found over the photo (a PNG); for a folder or a video, a folder of PNGs.
    #[arg(long, value_name = "PNG|DIR")]
    pub overlay: Option<PathBuf>,
    /// For one photo: where a hand is, X0,Y0,X1,Y1 in its pixels (once per hand), for a hand
    /// the palm detector misses; the landmark model then looks in each box alone.
    #[arg(long = "box", value_name = "X0,Y0,X1,Y1", allow_hyphen_values = true, value_parser = HandBox::parse)]
    pub boxes: Vec<HandBox>,
    /// The detector's thresholds.
    #[command(flatten)]
    pub detector: DetectorArgs,
}

/// Colours of the overlay: the right hand orange, the left hand blue.
fn colour(h: &DetectedHand) -> [u8; 3] {
    match h.hand {
        phrit::Hand::Right => [255, 140, 20],
        phrit::Hand::Left => [40, 150, 255],
    }
}

/// The photo with each hand's bones and keypoints drawn on it.
pub(super) fn overlay(image: &RgbImage, hands: &[DetectedHand]) -> RgbImage {
    let mut out = image.clone();
    let width = (image.width().max(image.height()) / 320).max(1) + 1;
    for h in hands {
        let p = h.points();
        let bones: Vec<_> = BONES.iter().map(|&(a, b)| (p[a], p[b])).collect();
        phrit::render::viewport::mark_segments(&mut out, &bones, colour(h), width);
        phrit::render::viewport::mark_points(&mut out, &p, [255, 255, 255], width);
    }
    out
}

/// The photos (.png, .jpg, .jpeg) of a folder, by name; none is an error.
pub(super) fn photos_in(dir: &Path) -> Result<Vec<PathBuf>> {
    let mut photos: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("{}: cannot list the folder", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.extension()
                .and_then(|e| e.to_str())
                .is_some_and(|e| matches!(e.to_ascii_lowercase().as_str(), "png" | "jpg" | "jpeg"))
        })
        .collect();
    photos.sort();
    if photos.is_empty() {
        bail!(
            "{}: no photos (.png, .jpg, .jpeg) in the folder",
            dir.display()
        );
    }
    Ok(photos)
}

fn name_of(path: &Path) -> String {
    path.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| path.display().to_string())
}

/// One photo read and searched: its JSON object and how many hands it holds; its overlay goes
/// to `overlays` when `png` names one.
fn detect_photo(
    detector: &Detector,
    path: &Path,
    boxes: &[HandBox],
    png: Option<PathBuf>,
    overlays: &mut Vec<(PathBuf, Vec<u8>)>,
) -> Result<(Value, usize)> {
    let image = read_image(path)?;
    let hands = match boxes {
        [] => detector.detect(&image),
        _ => detector.hand_in_each_box(&image, boxes),
    }
    .with_context(|| format!("{}", path.display()))?;
    if let Some(png) = png {
        overlays.push((png, png_bytes(&overlay(&image, &hands))?));
    }
    let item = json::image_json(&name_of(path), image.dimensions(), &hands);
    Ok((item, hands.len()))
}

/// Runs `phrit detect`.
pub(super) fn run(a: &DetectArgs) -> Result<()> {
    let detector = Detector::new(a.detector.options()?)?;
    let mut overlays: Vec<(PathBuf, Vec<u8>)> = Vec::new();
    let folder = a.input.is_dir();
    if !a.boxes.is_empty() && (folder || is_video(&a.input)) {
        bail!(
            "{}: --box is for one photo, not a folder or a video",
            a.input.display()
        );
    }
    let (items, fps, found): (Vec<Value>, Option<f64>, usize) = if folder {
        let photos = photos_in(&a.input)?;
        let bar = count_bar(photos.len() as u64, "photos");
        let mut items = Vec::new();
        let mut found = 0;
        for path in &photos {
            let png = a
                .overlay
                .as_ref()
                .map(|dir| dir.join(Path::new(&name_of(path)).with_extension("png")));
            let (item, n) = detect_photo(&detector, path, &[], png, &mut overlays)?;
            found += n;
            items.push(item);
            bar.inc(1);
        }
        bar.finish_and_clear();
        (items, None, found)
    } else if is_video(&a.input) {
        let mut video = VideoReader::open(&a.input)?;
        let bar = count_bar(0, "frames");
        let mut items = Vec::new();
        let mut found = 0;
        let mut last: Vec<DetectedHand> = Vec::new();
        while let Some((frame, time)) = video.next_frame()? {
            let i = video.frames_read() - 1;
            last = detector
                .track(&frame, &last)
                .with_context(|| format!("{}: frame {i}", a.input.display()))?;
            found += last.len();
            let mut item = json::image_json(&name_of(&a.input), frame.dimensions(), &last);
            if let Value::Object(m) = &mut item {
                m.insert("frame".into(), i.into());
                m.insert("time".into(), time.into());
            }
            items.push(item);
            if let Some(dir) = &a.overlay {
                let png = dir.join(format!("frame{i:05}.png"));
                overlays.push((png, png_bytes(&overlay(&frame, &last))?));
            }
            bar.inc(1);
        }
        bar.finish_and_clear();
        if items.is_empty() {
            bail!("{}: the video has no frames", a.input.display());
        }
        (items, Some(video.fps), found)
    } else {
        let (item, n) = detect_photo(
            &detector,
            &a.input,
            &a.boxes,
            a.overlay.clone(),
            &mut overlays,
        )?;
        (vec![item], None, n)
    };
    if found == 0 {
        match (folder, fps) {
            (false, None) => bail!("{}: no hand found ({BOX_HINT})", a.input.display()),
            _ => bail!("{}: no hand found", a.input.display()),
        }
    }
    let doc = json::document(items, fps);
    let text = serde_json::to_string_pretty(&doc)? + "\n";
    if let Some(dir) = a.overlay.as_ref().filter(|_| fps.is_some() || folder) {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("{}: cannot create the overlay folder", dir.display()))?;
    }
    for (path, bytes) in &overlays {
        write_atomic(path, bytes).with_context(|| format!("{}: cannot write", path.display()))?;
    }
    write_atomic(&a.out, text.as_bytes())
        .with_context(|| format!("{}: cannot write", a.out.display()))?;
    eprintln!("{found} hand(s) found; wrote {}", a.out.display());
    Ok(())
}

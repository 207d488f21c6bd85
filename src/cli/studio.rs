//! `phrit studio` (also `phrit` with no command): its arguments and the start of PHRIT
//! Studio, the desktop viewer and editor (cargo feature `gui`).

#[cfg(feature = "gui")]
use std::path::Path;
use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::Args;

#[cfg(feature = "gui")]
use super::args::model_dir;

/// Options of `phrit studio`.
#[derive(Debug, Args, Default)]
pub struct StudioArgs {
    /// A pose file to open.
    #[arg(long, value_name = "FILE")]
    pub keypoints: Option<PathBuf>,
    /// Start from a named preset pose.
    #[arg(long, value_name = "NAME")]
    pub preset: Option<String>,
    /// The model: a `phrit train` folder or `bundled` (the default; see `phrit --help`).
    #[arg(long, value_name = "MODEL_DIR")]
    pub model: Option<PathBuf>,
    /// Start with the LBS baseline.
    #[arg(long)]
    pub lbs: bool,
    /// Save a PNG screenshot of the window once the hand is shown.
    #[arg(long, value_name = "FILE")]
    pub screenshot: Option<PathBuf>,
    /// Close the window after writing --screenshot.
    #[arg(long, requires = "screenshot")]
    pub exit_after_screenshot: bool,
    /// Fit the hand to this scan (PLY/OBJ) at start-up, as File › Fit to scan… does.
    #[arg(long, value_name = "SCAN")]
    pub fit: Option<PathBuf>,
    /// The window's inner size in points, e.g. 1600x1000 (default 1280x800).
    #[arg(long, value_name = "WxH", value_parser = parse_size)]
    pub size: Option<(f32, f32)>,
    /// Neither restore nor write the autosaved session.
    #[arg(long)]
    pub no_autosave: bool,
    /// A keypoint sequence (any format `phrit formats` lists) to open as the clip on the
    /// timeline.
    #[arg(long, value_name = "SEQ")]
    pub sequence: Option<PathBuf>,
    /// Fit the hand to this photo (PNG/JPEG) at start-up, as File › Fit to photo… does: its
    /// 2D keypoints are --keypoints2d, its camera --camera (default: from the photo's size).
    #[arg(long, value_name = "PHOTO", requires = "keypoints2d", conflicts_with_all = ["fit", "fit_depth"])]
    pub fit_photo: Option<PathBuf>,
    /// The 2D keypoint file of --fit-photo.
    #[arg(long, value_name = "FILE", requires = "fit_photo")]
    pub keypoints2d: Option<PathBuf>,
    /// Fit the hand to this depth image (16-bit PNG or .npy) at start-up, as File › Fit to
    /// depth… does, with its camera --camera.
    #[arg(
        long,
        value_name = "DEPTH",
        requires = "camera",
        conflicts_with = "fit"
    )]
    pub fit_depth: Option<PathBuf>,
    /// The camera file of --fit-photo or --fit-depth.
    #[arg(long, value_name = "K.json")]
    pub camera: Option<PathBuf>,
}

/// Parses `WxH` (64 to 16384 each) for `--size`.
fn parse_size(s: &str) -> Result<(f32, f32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("{s:?}: expected WIDTHxHEIGHT, e.g. 1280x800"))?;
    let side = |v: &str| -> Result<f32, String> {
        match v.trim().parse::<u32>() {
            Ok(n) if (64..=16384).contains(&n) => Ok(n as f32),
            _ => Err(format!(
                "{s:?}: each side must be a whole number from 64 to 16384"
            )),
        }
    };
    Ok((side(w)?, side(h)?))
}

/// Runs `phrit studio`.
#[cfg(feature = "gui")]
pub(super) fn run(a: StudioArgs) -> Result<()> {
    let screenshot = a.screenshot.clone();
    phrit::app::run(phrit::app::StudioOptions {
        keypoints: a.keypoints,
        preset: a.preset,
        model: model_dir(a.model.as_deref()).map(Path::to_path_buf),
        lbs: a.lbs,
        screenshot: a.screenshot,
        exit_after_screenshot: a.exit_after_screenshot,
        fit: a.fit,
        size: a.size,
        no_autosave: a.no_autosave,
        sequence: a.sequence,
        fit_photo: match (a.fit_photo, a.keypoints2d) {
            (Some(image), Some(keypoints)) => Some(phrit::fit::PhotoFiles {
                keypoints,
                camera: a.camera.clone(),
                image: Some(image),
                min_confidence: phrit::fit::inputs::DEFAULT_MIN_CONFIDENCE,
                ..Default::default()
            }),
            _ => None,
        },
        fit_depth: a
            .fit_depth
            .zip(a.camera)
            .map(|(depth, camera)| phrit::fit::DepthFiles {
                depth,
                camera,
                ..Default::default()
            }),
    })?;
    if let Some(p) = screenshot
        && a.exit_after_screenshot
        && !p.exists()
    {
        bail!("{}: the screenshot was not written", p.display());
    }
    Ok(())
}

/// Runs `phrit studio` in a build without it: an error saying so.
#[cfg(not(feature = "gui"))]
pub(super) fn run(_: StudioArgs) -> Result<()> {
    bail!("this phrit was built without the studio (cargo feature \"gui\")")
}

//! `phrit fit`: its arguments, the fit to a scan (`--points`), and what every cloud fit
//! shares (a depth image's is in `fit_depth`; a photo's 2D keypoints are in `fit2d`): the
//! fitted mesh, its pose file and shape code written together, and the summary.

use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::{Context, Result, bail};
use clap::Args;
use glam::Vec3;
use phrit::engine::LoadedModel;
use phrit::export::{self, ExportMesh};
use phrit::fit::{Cloud, FitOptions, FitResult, FitScores, Fitter, ImageFitOptions, Progress};
use phrit::geometry::TriMesh;
use phrit::pose_file::{self, Units};
use phrit::skeleton::{KeypointOrder, Skeleton};
use phrit::{Hand, Template, lbs};
use serde_json::json;

use super::args::{ReadArgs, WhichModel};
use super::common::{PoseSettings, PosedMesh, pose_phrit, read_skeleton};

/// The options of `phrit fit`.
#[derive(Debug, Args)]
pub struct FitArgs {
    /// The scan: a PLY point cloud (normals optional) or a PLY/OBJ mesh.
    #[arg(
        long,
        value_name = "FILE",
        required_unless_present_any = ["keypoints2d", "depth", "image"],
        conflicts_with_all = ["keypoints2d", "depth", "image"]
    )]
    pub points: Option<PathBuf>,
    /// With --points: the scan shows one side of the hand only, as seen from this point
    /// (x,y,z in the scan's units, e.g. a depth camera's centre): the unseen back goes free.
    #[arg(long, value_name = "X,Y,Z", requires = "points", value_parser = parse_point)]
    pub seen_from: Option<glam::Vec3>,
    /// Fit to a depth image instead: a 16-bit PNG (millimetres) or a .npy array (floats in
    /// metres, integers in millimetres); needs --camera. Only the side the camera sees is
    /// fitted.
    #[arg(long, value_name = "FILE", conflicts_with = "keypoints2d")]
    pub depth: Option<PathBuf>,
    /// With --depth: the hand's pixels (a PNG, the hand not black); without it, the nearest
    /// hand-sized blob.
    #[arg(long, value_name = "PNG", requires = "depth")]
    pub mask: Option<PathBuf>,
    /// With --depth: metres per stored depth unit (default 0.001 for integer images, 1 for
    /// float arrays).
    #[arg(long, value_name = "S", requires = "depth")]
    pub depth_scale: Option<f32>,
    /// Fit to a photo instead: its 2D keypoints in pixels (phrit's 2D JSON, OpenPose's
    /// hand_*_keypoints_2d, MediaPipe's image landmarks; see docs/formats.md).
    #[arg(long, value_name = "FILE")]
    pub keypoints2d: Option<PathBuf>,
    /// With --keypoints2d or --depth: the pinhole camera, {"fx", "fy", "cx", "cy", "width",
    /// "height"} (for a photo, by default: focal length = the image's longer side, a 53°
    /// field of view, principal point at the centre; a depth image needs its own).
    #[arg(long, value_name = "K.json")]
    pub camera: Option<PathBuf>,
    /// Fit to a photo (PNG or JPEG): without --keypoints2d, phrit's detector finds every hand
    /// in it and each is fitted (its world landmarks binding the depth), into one scene file;
    /// with --keypoints2d, the photo gives their image's size and the overlay.
    #[arg(long, value_name = "IMAGE", conflicts_with = "depth")]
    pub image: Option<PathBuf>,
    /// With --image alone: where a hand is, X0,Y0,X1,Y1 in the photo's pixels (once per hand,
    /// at most two), for a hand the palm detector misses; the landmark model then looks in
    /// the box alone (--hand names a single box's side; by default the model's).
    #[arg(long = "box", value_name = "X0,Y0,X1,Y1", allow_hyphen_values = true, requires = "image",
          conflicts_with = "keypoints2d", value_parser = phrit::detector::HandBox::parse)]
    pub boxes: Vec<phrit::detector::HandBox>,
    /// With --image or --depth: write the fitted hand drawn over the photo (or the depth
    /// image) here (PNG).
    #[arg(long, value_name = "PNG")]
    pub overlay: Option<PathBuf>,
    /// Where the pose file goes (default: NAME.pose.json beside the mesh); with --keypoints2d
    /// it is in the camera's coordinates (x right, y down, z forward, metres).
    #[arg(long, value_name = "FILE")]
    pub pose_out: Option<PathBuf>,
    /// With --keypoints2d: 2D keypoints of lower confidence are not used (at least 8 must
    /// remain).
    #[arg(long, default_value_t = 0.3, value_name = "C")]
    pub min_confidence: f32,
    /// With --keypoints2d, MediaPipe results: the image was mirrored (selfie view) before
    /// detection, so its handedness labels are swapped.
    #[arg(long)]
    pub mirrored_image: bool,
    /// With --keypoints2d or --image: the 2D keypoints' noise (px per coordinate, standard
    /// deviation); by default 2 for a keypoint file and 8 for phrit's detector's own
    /// landmarks (1.5 times their measured noise, docs/seeing.md).
    #[arg(long, value_name = "PX")]
    pub pixel_sigma: Option<f32>,
    /// Output mesh (.glb, .gltf or .obj); the pose file and shape code are written beside
    /// it as NAME.pose.json and NAME.gamma.json.
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Initial keypoints (a pose file); without them the fit finds the hand's orientation
    /// and scale itself. With --keypoints2d: 3D keypoints of the hand in any frame
    /// (MediaPipe's world landmarks, a known skeleton), whose bone lengths and angles then
    /// bind the fit and give the depth.
    #[arg(long, value_name = "FILE")]
    pub keypoints: Option<PathBuf>,
    /// With --keypoints2d or --image: this hand's own skeleton in any pose (a pose file or
    /// any 3D keypoint file phrit reads, such as a fit to a scan of the hand): its bone
    /// lengths and palm shape bind the fit, the pose is found, and the depth follows from
    /// them. A two-hand file gives each of a photo's hands its own side's (with --image and
    /// no --hand; else the --hand side, default right, serving either hand). A personal
    /// model (--model MYHAND) gives its own without this flag.
    #[arg(long, value_name = "FILE")]
    pub proportions: Option<PathBuf>,
    /// Which hand the scan shows (default right; with --keypoints2d, the file's).
    #[arg(long, value_name = "left|right")]
    pub hand: Option<Hand>,
    /// `--lbs` (fit the LBS template, the baseline) and `--model`.
    #[command(flatten)]
    pub which: WhichModel,
    /// Units of the scan's coordinates.
    #[arg(long, default_value = "m", value_parser = ["m", "cm", "mm"])]
    pub units: String,
    /// Gradient steps of the main fit.
    #[arg(long, default_value_t = 150, value_name = "N")]
    pub iterations: usize,
    /// Stop after this many seconds, whatever the step.
    #[arg(long, default_value_t = 300.0, value_name = "S")]
    pub time_limit: f32,
    /// Fraction of the scan's worst-fitting points ignored at each step (outliers).
    #[arg(long, default_value_t = phrit::fit::FitOptions::default().trim, value_name = "F")]
    pub trim: f32,
    /// Canonical-mesh resolution the fit deforms (the output uses --resolution).
    #[arg(long, default_value_t = phrit::engine::DRAG_RESOLUTION, value_name = "R")]
    pub fit_resolution: usize,
    /// Canonical-mesh resolution of the written mesh.
    #[arg(long, default_value_t = phrit::engine::DEFAULT_RESOLUTION, value_name = "R")]
    pub resolution: usize,
    /// Write a skinned glTF.
    #[arg(long)]
    pub skinned: bool,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
}

/// Parses `X,Y,Z` (three finite numbers) for a point.
pub(super) fn parse_point(s: &str) -> Result<glam::Vec3, String> {
    let v: Vec<f32> = s
        .split(',')
        .map(|c| c.trim().parse::<f32>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("{s:?}: expected X,Y,Z, e.g. 0,0,-0.5"))?;
    match v.as_slice() {
        [x, y, z] if v.iter().all(|c| c.is_finite()) => Ok(glam::Vec3::new(*x, *y, *z)),
        _ => Err(format!("{s:?}: expected three finite numbers X,Y,Z")),
    }
}

/// `NAME.pose.json` / `NAME.gamma.json` beside the output mesh.
pub(super) fn beside(out: &Path, suffix: &str) -> PathBuf {
    let stem = out
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "fit".into());
    out.with_file_name(format!("{stem}.{suffix}"))
}

/// The fit's progress bar (hidden when `quiet`).
pub(super) fn progress_bar(quiet: bool) -> indicatif::ProgressBar {
    if quiet {
        return indicatif::ProgressBar::hidden();
    }
    let bar = indicatif::ProgressBar::new(1);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{prefix:>10} {bar:30} {pos}/{len} {elapsed} {msg}",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar
}

/// The fit's progress callback, shown on `bar`.
pub(super) fn report(bar: &indicatif::ProgressBar) -> impl FnMut(&Progress) -> bool + '_ {
    move |p: &Progress| {
        bar.set_prefix(p.stage);
        bar.set_length(p.steps as u64);
        bar.set_position(p.step as u64 + 1);
        bar.set_message(format!("energy {:.3}", p.terms.total()));
        true
    }
}

/// What a cloud fit is given besides the cloud: where it was seen from, and a picture to
/// draw the fitted hand over (with the camera that took it).
pub(super) struct Evidence {
    /// The scan's or depth image's file.
    pub(super) path: PathBuf,
    /// The camera centre of one-sided evidence.
    pub(super) viewpoint: Option<Vec3>,
    /// The picture for `--overlay` and its camera.
    pub(super) picture: Option<(image::RgbImage, phrit::fit::Camera)>,
}

/// Checks the options every cloud fit shares.
pub(super) fn check_cloud_args(a: &FitArgs) -> Result<()> {
    check_outputs(a)?;
    if !(0.0..0.9).contains(&a.trim) {
        bail!("--trim must be in 0..0.9");
    }
    if !(a.time_limit > 0.0 && a.time_limit.is_finite()) {
        bail!("--time-limit must be a positive number of seconds");
    }
    Ok(())
}

/// Checks `--out` (a mesh format) and `--overlay` (a PNG).
pub(super) fn check_outputs(a: &FitArgs) -> Result<()> {
    if export::Format::from_path(&a.out).is_none() {
        bail!(
            "{}: unknown output format (use .glb, .gltf or .obj)",
            a.out.display()
        );
    }
    if let Some(o) = &a.overlay
        && !o.extension().is_some_and(|e| e.eq_ignore_ascii_case("png"))
    {
        bail!("{}: the overlay is written as PNG (.png)", o.display());
    }
    Ok(())
}

/// Opacity of the fitted hand over the photo.
const OVERLAY_OPACITY: f32 = 0.65;

/// The fitted hands (camera coordinates) drawn over `picture` through `camera`, with the
/// keypoints `used` (green) and the fitted ones (magenta); `beside`: with the picture itself
/// on its left (for a depth image, which the hand would hide).
pub(super) fn overlay_image(
    picture: &image::RgbImage,
    camera: &phrit::fit::Camera,
    meshes: &[&phrit::template::RenderMesh],
    used: &[glam::Vec2],
    fitted: &[glam::Vec2],
    beside: bool,
) -> image::RgbImage {
    let surfaces: Vec<phrit::render::viewport::Surface> = meshes
        .iter()
        .map(|mesh| phrit::render::viewport::Surface {
            mesh,
            look: phrit::render::viewport::Look::Shaded,
        })
        .collect();
    let layer = phrit::render::viewport::render_pinhole(&surfaces, camera);
    let mut out = phrit::render::viewport::overlay(picture, &layer, OVERLAY_OPACITY);
    phrit::render::viewport::mark_points(&mut out, used, [40, 220, 60], 2);
    phrit::render::viewport::mark_points(&mut out, fitted, [230, 40, 200], 1);
    if beside {
        out = phrit::render::grid(&[vec![picture.clone(), out]]);
    }
    out
}

/// Runs `phrit fit` to a scan (the depth image's and the photo's fits are `fit_depth` and
/// `fit2d`, which the command's dispatch picks by the evidence given).
pub(super) fn run(a: &FitArgs) -> Result<()> {
    let Some(points) = a.points.clone() else {
        bail!(
            "give --points (a scan), --depth (a depth image) or --keypoints2d (a photo's keypoints)"
        );
    };
    check_cloud_args(a)?;
    if a.overlay.is_some() {
        bail!("--overlay needs a picture to draw on: --depth, or --keypoints2d with --image");
    }
    if a.camera.is_some() || a.image.is_some() {
        bail!("--camera and --image go with --keypoints2d or --depth, not --points");
    }
    if a.proportions.is_some() {
        bail!("--proportions goes with --keypoints2d or --image (a photo's fit), not --points");
    }
    let to_metres = match a.units.as_str() {
        "cm" => Units::Cm.to_metres(),
        "mm" => Units::Mm.to_metres(),
        _ => 1.0,
    };
    if let Some(p) = a.seen_from
        && !p.is_finite()
    {
        bail!("--seen-from must be three finite numbers");
    }
    let cloud = Cloud::load(&points, to_metres)?;
    let evidence = Evidence {
        path: points,
        viewpoint: a.seen_from.map(|p| p * to_metres),
        picture: None,
    };
    fit_cloud(a, &cloud, evidence)
}

/// The keypoints `--keypoints` gives the fit, as a hand of side `hand`.
pub(super) fn given_keypoints(a: &FitArgs, hand: Hand) -> Result<Option<[Vec3; 21]>> {
    let Some(k) = &a.keypoints else {
        return Ok(None);
    };
    Ok(Some(
        *read_skeleton(k, &ReadArgs::for_hand(hand))?.keypoints(),
    ))
}

/// The fitted hand as it is written: PHRIT with its fitted shape code (`model` and `gamma`)
/// at `--resolution`, or LBS.
pub(super) fn pose_fitted(
    a: &FitArgs,
    t: &Template,
    skel: &Skeleton,
    phrit: Option<(&LoadedModel, &[f32])>,
) -> Result<PosedMesh> {
    match phrit {
        Some((model, gamma)) => {
            let how = PoseSettings {
                resolution: Some(a.resolution),
                skinned: a.skinned,
                gpu: false,
            };
            let mut posed = pose_phrit(model, gamma, t, std::slice::from_ref(skel), &how)?;
            Ok(posed.remove(0))
        }
        None => Ok((
            lbs::pose(t, skel),
            a.skinned.then(|| export::skin_for(t, skel)),
        )),
    }
}

/// Writes the mesh, then the files beside it (`files`, all or none of them); a failure
/// removes the mesh, so no mesh is left without its pose file.
pub(super) fn write_fit(a: &FitArgs, posed: &PosedMesh, files: &[(&Path, &[u8])]) -> Result<()> {
    export::export(
        &a.out,
        &ExportMesh {
            mesh: &posed.0,
            skin: posed.1.as_ref(),
            texture: None,
        },
    )?;
    if let Err(e) = export::write_all_atomic(files) {
        let _ = std::fs::remove_file(&a.out);
        return Err(e).context(format!("{}: cannot write", files[0].0.display()));
    }
    Ok(())
}

/// The pose file's text for fitted `keypoints`.
pub(super) fn pose_text(keypoints: &[Vec3; 21], hand: Hand) -> String {
    let mut text = pose_file::to_json(keypoints, hand, KeypointOrder::Mediapipe, Units::M);
    text.push('\n');
    text
}

/// Fits `cloud` and writes the mesh, its pose file, its shape code and the overlay (all or
/// none of them), then prints the summary.
pub(super) fn fit_cloud(a: &FitArgs, cloud: &Cloud, evidence: Evidence) -> Result<()> {
    let hand = a.hand.unwrap_or_default();
    let points = evidence.path.clone();
    let t = Template::bundled()?;
    let keypoints = given_keypoints(a, hand)?;
    let model = a.which.open()?;
    let fitter = match &model {
        Some(m) => Fitter::phrit(m, &t, a.fit_resolution)?,
        None => Fitter::lbs(&t),
    };
    let opts = FitOptions {
        hand,
        keypoints,
        iterations: a.iterations,
        time_limit: Duration::from_secs_f32(a.time_limit),
        trim: a.trim,
        ..evidence
            .viewpoint
            .map_or_else(FitOptions::default, FitOptions::seen_from)
    };
    let bar = progress_bar(a.json);
    let result = fitter
        .fit(cloud, &opts, &mut report(&bar))
        .with_context(|| points.display().to_string())?;
    bar.finish_and_clear();
    let skel = Skeleton::new(result.keypoints, result.hand)?;
    let phrit = model.as_ref().zip(result.gamma.as_deref());
    let posed = pose_fitted(a, &t, &skel, phrit)?;
    let fitted = TriMesh {
        positions: posed.0.positions.clone(),
        triangles: posed.0.triangles.clone(),
    };
    let scores = phrit::fit::score_from(&fitted, cloud, evidence.viewpoint);
    let warnings = phrit::fit::confidence_warnings(&scores, &result);
    let overlay_png =
        match (&evidence.picture, &a.overlay) {
            (Some((picture, camera)), Some(_)) => Some(super::render_out::png_bytes(
                &overlay_image(picture, camera, &[&posed.0], &[], &[], true),
            )?),
            _ => None,
        };
    let pose_path = a
        .pose_out
        .clone()
        .unwrap_or_else(|| beside(&a.out, "pose.json"));
    let pose = pose_text(&result.keypoints, result.hand);
    let gamma = match &result.gamma {
        Some(g) => Some((
            beside(&a.out, "gamma.json"),
            format!("{}\n", serde_json::to_string(g)?),
        )),
        None => None,
    };
    let mut files: Vec<(&Path, &[u8])> = vec![(&pose_path, pose.as_bytes())];
    if let Some((p, text)) = &gamma {
        files.push((p, text.as_bytes()));
    }
    if let (Some(p), Some(bytes)) = (&a.overlay, &overlay_png) {
        files.push((p, bytes));
    }
    write_fit(a, &posed, &files)?;
    let summary = json!({
        "scan": points,
        "points": cloud.points.len(),
        "method": if a.which.lbs { "lbs" } else { "phrit" },
        "hand": result.hand.name(),
        "initialisation": result.hypothesis,
        "iterations": result.iterations,
        "seconds": result.seconds,
        "stages": result.stages,
        "timed_out": result.timed_out,
        "energy": result.terms,
        "scores": scores,
        "warnings": warnings,
        "seen_from": evidence.viewpoint.map(|v| v.to_array()),
        "outputs": {
            "mesh": a.out,
            "pose": pose_path,
            "gamma": gamma.map(|(p, _)| p),
            "overlay": overlay_png.as_ref().and(a.overlay.as_ref()),
        },
    });
    if a.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        let fitted = FittedCloud {
            points: &points,
            cloud,
            result: &result,
            scores: &scores,
            warnings: &warnings,
        };
        print_cloud_fit(a, &fitted, &pose_path);
    }
    Ok(())
}

/// What a cloud fit's text summary reports.
struct FittedCloud<'a> {
    /// The scan's file.
    points: &'a Path,
    /// The cloud fitted.
    cloud: &'a Cloud,
    /// The fit.
    result: &'a FitResult,
    /// Its scores.
    scores: &'a FitScores,
    /// Its low-confidence warnings.
    warnings: &'a [String],
}

/// The text summary of a cloud fit.
fn print_cloud_fit(a: &FitArgs, f: &FittedCloud, pose_path: &Path) {
    let (result, scores) = (f.result, f.scores);
    println!(
        "fitted {} ({} points) in {:.1} s, {} steps from {}",
        f.points.display(),
        f.cloud.points.len(),
        result.seconds,
        result.iterations,
        result.hypothesis
    );
    let stages: Vec<String> = result
        .stages
        .iter()
        .map(|s| format!("{} {:.2} s ({} steps)", s.stage, s.seconds, s.steps))
        .collect();
    println!("time: {}", stages.join(", "));
    println!(
        "V2V fit→scan {:.3} mm, V2S fit→scan {:.3} mm, V2V scan→fit {:.3} mm, V2S scan→fit {:.3} mm, inliers {:.1}%",
        scores.v2v_fit_to_scan_mm,
        scores.v2s_fit_to_scan_mm,
        scores.v2v_scan_to_fit_mm,
        scores.v2s_scan_to_fit_mm,
        scores.inliers * 100.0
    );
    for w in f.warnings {
        println!("warning: {w}");
    }
    println!("wrote {} and {}", a.out.display(), pose_path.display());
}

impl FitArgs {
    /// The 2D fit's options: the defaults, with `--pixel-sigma` for every kind of keypoints.
    pub(super) fn image_fit_options(&self) -> Result<ImageFitOptions> {
        let mut o = ImageFitOptions::default();
        if let Some(px) = self.pixel_sigma {
            if !(px > 0.0 && px.is_finite()) {
                bail!("--pixel-sigma must be a positive number of pixels, not {px}");
            }
            o.pixel_sigma = px;
            o.detector.pixel_sigma = px;
        }
        Ok(o)
    }
}

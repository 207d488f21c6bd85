//! `phrit fit --image photo.jpg` (no `--keypoints2d`): the detector finds every hand in the
//! photo, and each is fitted to its 2D landmarks with its world landmarks as the 3D prior (bone
//! lengths and angles, and with them the depth), in the camera's coordinates; the hands go into
//! one scene file, with their pose file, the camera, the detection and the overlay.

use std::path::Path;

use anyhow::{Context, Result, bail};
use phrit::Template;
use phrit::detector::{DetectedHand, Detector, DetectorOptions, json as detection_json};
use phrit::export::{self, ExportMesh};
use phrit::fit::Camera;
use phrit::fit::inputs::PRIOR_SAMPLES;
use phrit::fit::photo::image::{ImageFit, ShapePrior};
use phrit::fit::{DetectedFit, PhotoFitOptions, fit_photo};
use phrit::skeleton::Skeleton;
use serde_json::json;

use super::args::Shaped;
use super::common::hand_proportions;
use super::common::{BOX_HINT, PosedMesh};
use super::fit::{FitArgs, beside, check_outputs, overlay_image, pose_fitted};

/// One detected hand and its fit.
struct Fitted {
    detected: DetectedHand,
    fit: ImageFit,
    posed: PosedMesh,
}

/// Runs `phrit fit --image PHOTO` without 2D keypoints.
pub(super) fn run(a: &FitArgs) -> Result<()> {
    let Some(photo_path) = a.image.clone() else {
        bail!("--image is needed");
    };
    check_outputs(a)?;
    if !(0.0..1.0).contains(&a.min_confidence) {
        bail!("--min-confidence must be in 0..1");
    }
    if a.keypoints.is_some() {
        bail!("--keypoints: with --image alone the detector's world landmarks are the 3D prior");
    }
    // Everything is read, detected and fitted before anything is written.
    let photo = phrit::files::read_image(&photo_path)?;
    let size = photo.dimensions();
    let photo_name = photo_path.display().to_string();
    let camera = match &a.camera {
        Some(p) => {
            let c = Camera::load(p)?;
            c.check_size(&p.display().to_string(), &photo_name, size)?;
            c
        }
        None => Camera::default_for(size.0, size.1)?,
    };
    let detector = Detector::new(DetectorOptions::default())?;
    let t = Template::bundled()?;
    let prior = ShapePrior::synthetic(&t.rest, PRIOR_SAMPLES);
    let options = PhotoFitOptions {
        hand: a.hand,
        boxes: a.boxes.clone(),
        min_confidence: a.min_confidence,
        // A two-hand file gives each hand its own, unless --hand keeps one side.
        proportions: hand_proportions(
            a.proportions.as_deref(),
            a.which.model.as_deref(),
            a.hand,
            a.hand.is_none(),
        )?,
        fit: a.image_fit_options()?,
        ..PhotoFitOptions::default()
    };
    let found = match fit_photo(&detector, &photo, &camera, &t.rest, &prior, &options) {
        Err(e @ phrit::fit::PhotoFitError::NoHand(_)) => bail!("{photo_name}: {e} ({BOX_HINT})"),
        found => found.with_context(|| photo_name.clone())?,
    };
    let shaped = match a.which.lbs {
        true => None,
        false => Some(Shaped::mean(a.which.model.as_deref())?),
    };
    let mut fitted = Vec::new();
    for DetectedFit { detected, fit } in found {
        let skel = Skeleton::new(fit.keypoints, fit.hand)?;
        let phrit = shaped.as_ref().map(|s| (&s.model, s.gamma.as_slice()));
        let posed = pose_fitted(a, &t, &skel, phrit)?;
        fitted.push(Fitted {
            detected,
            fit,
            posed,
        });
    }
    write(a, &photo, &camera, &photo_name, &fitted)?;
    report(a, &photo_name, &fitted)
}

/// The overlay: every fitted hand drawn over the photo, with the detected landmarks (green)
/// and where the fits put them (magenta).
fn overlay(photo: &image::RgbImage, camera: &Camera, fitted: &[Fitted]) -> Result<Vec<u8>> {
    let meshes: Vec<&phrit::template::RenderMesh> = fitted.iter().map(|f| &f.posed.0).collect();
    let used: Vec<glam::Vec2> = fitted.iter().flat_map(|f| f.detected.points()).collect();
    let projected: Vec<glam::Vec2> = fitted
        .iter()
        .flat_map(|f| f.fit.keypoints.iter().filter_map(|p| camera.project(*p)))
        .collect();
    super::render_out::png_bytes(&overlay_image(
        photo, camera, &meshes, &used, &projected, false,
    ))
}

/// Writes the scene, then the pose file (both hands), the camera, the detection and the
/// overlay beside it, all or none.
fn write(
    a: &FitArgs,
    photo: &image::RgbImage,
    camera: &Camera,
    photo_name: &str,
    fitted: &[Fitted],
) -> Result<()> {
    let pose_path = a
        .pose_out
        .clone()
        .unwrap_or_else(|| beside(&a.out, "pose.json"));
    let camera_path = beside(&a.out, "camera.json");
    let detection_path = beside(&a.out, "keypoints2d.json");
    let mut sides = serde_json::Map::new();
    for f in fitted {
        let kp: Vec<[f32; 3]> = f.fit.keypoints.iter().map(|p| p.to_array()).collect();
        sides.insert(f.fit.hand.name().to_string(), json!([{"keypoints": kp}]));
    }
    // Camera coordinates (x right, y down, z forward), as phrit's sequence files hold hands.
    let pose = serde_json::to_string_pretty(&json!({
        "order": "mediapipe", "units": "m", "hands": sides,
    }))? + "\n";
    let camera_text = format!("{}\n", camera.to_json());
    let detected: Vec<DetectedHand> = fitted.iter().map(|f| f.detected.clone()).collect();
    let name = Path::new(photo_name)
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let detection = detection_json::document(
        vec![detection_json::image_json(
            &name,
            photo.dimensions(),
            &detected,
        )],
        None,
    );
    let detection_text = serde_json::to_string_pretty(&detection)? + "\n";
    let overlay_bytes = a
        .overlay
        .as_ref()
        .map(|_| overlay(photo, camera, fitted))
        .transpose()?;
    let mut files: Vec<(&Path, &[u8])> = vec![
        (&pose_path, pose.as_bytes()),
        (&camera_path, camera_text.as_bytes()),
        (&detection_path, detection_text.as_bytes()),
    ];
    if let (Some(p), Some(bytes)) = (&a.overlay, &overlay_bytes) {
        files.push((p, bytes));
    }
    let exports: Vec<(ExportMesh, phrit::Hand)> = fitted
        .iter()
        .map(|f| {
            (
                ExportMesh {
                    mesh: &f.posed.0,
                    skin: f.posed.1.as_ref(),
                    texture: None,
                },
                f.fit.hand,
            )
        })
        .collect();
    export::export_hands(&a.out, &exports)?;
    if let Err(e) = export::write_all_atomic(&files) {
        let _ = std::fs::remove_file(&a.out);
        return Err(e).context(format!("{}: cannot write", files[0].0.display()));
    }
    Ok(())
}

/// Prints the summary (JSON with `--json`).
fn report(a: &FitArgs, photo_name: &str, fitted: &[Fitted]) -> Result<()> {
    if a.json {
        let hands: Vec<_> = fitted
            .iter()
            .map(|f| {
                json!({
                    "hand": f.fit.hand.name(),
                    "handedness": f.detected.handedness,
                    "presence": f.detected.presence,
                    "seconds": f.fit.seconds,
                    "mean_reprojection_px": f.fit.mean_reprojection_px,
                    "wrist_camera_m": f.fit.keypoints[0].to_array(),
                    "bone_lengths_m": f.fit.bone_lengths,
                    "world_keypoints_given": f.fit.world_given,
                })
            })
            .collect();
        let summary = json!({"image": photo_name, "hands": hands, "out": a.out});
        println!("{}", serde_json::to_string_pretty(&summary)?);
        return Ok(());
    }
    for f in fitted {
        let w = f.fit.keypoints[0];
        println!(
            "{photo_name}: the {} hand (detected at {:.2}) fitted in {:.0} ms: mean reprojection error {:.2} px, wrist at ({:.3}, {:.3}, {:.3}) m in camera coordinates",
            f.fit.hand,
            f.detected.presence,
            f.fit.seconds * 1e3,
            f.fit.mean_reprojection_px,
            w.x,
            w.y,
            w.z
        );
    }
    println!("wrote {}", a.out.display());
    Ok(())
}

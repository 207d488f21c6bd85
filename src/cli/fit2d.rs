//! `phrit fit --keypoints2d`: a hand from a photo's 2D keypoints and its camera, with the
//! overlay of the fitted hand on the photo.

use std::path::Path;

use anyhow::{Context, Result, bail};
use phrit::Template;
use phrit::fit::inputs::{PRIOR_SAMPLES, PhotoFiles, PhotoInput, read_photo_input};
use phrit::fit::photo::image::{ImageFit, ShapePrior, fit_image};
use phrit::skeleton::Skeleton;
use serde_json::json;

use super::args::Shaped;
use super::common::hand_proportions;
use super::fit::{
    FitArgs, beside, check_outputs, given_keypoints, overlay_image, pose_fitted, pose_text,
    write_fit,
};

/// Runs `phrit fit --keypoints2d FILE [--camera K.json] [--image photo --overlay out.png]`.
pub(super) fn run(a: &FitArgs) -> Result<()> {
    let Some(kp_path) = a.keypoints2d.clone() else {
        bail!("--keypoints2d is needed");
    };
    check_outputs(a)?;
    if a.overlay.is_some() && a.image.is_none() {
        bail!("--overlay needs --image (the photo to draw the hand on)");
    }
    if !(0.0..1.0).contains(&a.min_confidence) {
        bail!("--min-confidence must be in 0..1");
    }
    // Everything is read and checked before anything is written.
    let input = read_photo_input(&PhotoFiles {
        keypoints: kp_path.clone(),
        camera: a.camera.clone(),
        image: a.image.clone(),
        hand: a.hand,
        mirrored_image: a.mirrored_image,
        min_confidence: a.min_confidence,
    })?;
    super::common::print_notes(&kp_path, &input.notes);
    let camera = input.camera;
    let world = given_keypoints(a, input.keypoints.hand)?;
    let proportions = hand_proportions(
        a.proportions.as_deref(),
        a.which.model.as_deref(),
        Some(input.keypoints.hand),
        false,
    )?
    .pop();
    let t = Template::bundled()?;
    let prior = ShapePrior::synthetic(&t.rest, PRIOR_SAMPLES);
    let obs = input.observation(world, proportions);
    let fit = fit_image(&t.rest, &camera, &obs, &prior, &a.image_fit_options()?)
        .with_context(|| input.keypoints_name.clone())?;
    let skel = Skeleton::new(fit.keypoints, fit.hand)?;
    let shaped = match a.which.lbs {
        true => None,
        false => Some(Shaped::mean(a.which.model.as_deref())?),
    };
    let phrit = shaped.as_ref().map(|s| (&s.model, s.gamma.as_slice()));
    let posed = pose_fitted(a, &t, &skel, phrit)?;
    // The keypoints used (green) and where the fitted hand puts them (magenta).
    let used: Vec<glam::Vec2> = (0..21)
        .filter(|&k| obs.weights[k] > 0.0)
        .map(|k| obs.points[k])
        .collect();
    let overlay_png = match (&input.photo, &a.overlay) {
        (Some(img), Some(_)) => {
            let fitted: Vec<glam::Vec2> = fit
                .keypoints
                .iter()
                .filter_map(|p| camera.project(*p))
                .collect();
            Some(super::render_out::png_bytes(&overlay_image(
                img,
                &camera,
                &[&posed.0],
                &used,
                &fitted,
                false,
            ))?)
        }
        _ => None,
    };
    let pose_path = a
        .pose_out
        .clone()
        .unwrap_or_else(|| beside(&a.out, "pose.json"));
    let camera_path = beside(&a.out, "camera.json");
    let pose = pose_text(&fit.keypoints, fit.hand);
    let camera_text = format!("{}\n", camera.to_json());
    let mut files: Vec<(&Path, &[u8])> = vec![
        (&pose_path, pose.as_bytes()),
        (&camera_path, camera_text.as_bytes()),
    ];
    if let (Some(p), Some(bytes)) = (&a.overlay, &overlay_png) {
        files.push((p, bytes));
    }
    write_fit(a, &posed, &files)?;
    let written = Written {
        pose: &pose_path,
        camera: &camera_path,
        used: used.len(),
    };
    report(a, &input, &fit, &written)
}

/// What a photo fit used and wrote, for its summary.
struct Written<'a> {
    /// The pose file.
    pose: &'a Path,
    /// The camera file.
    camera: &'a Path,
    /// How many keypoints the fit used.
    used: usize,
}

/// Far-off keypoints: a detector error, or not this hand.
fn warnings(fit: &ImageFit) -> Vec<String> {
    fit.reprojection_px
        .iter()
        .enumerate()
        .filter(|(_, e)| e.is_finite() && **e > 20.0)
        .map(|(k, e)| {
            format!(
                "keypoint {k} ({}) is {e:.0} px from its fitted position (a detector error, or not this hand?)",
                phrit::skeleton::topology::KEYPOINT_NAMES[k]
            )
        })
        .collect()
}

/// Prints the photo fit's summary (JSON with `--json`).
fn report(a: &FitArgs, input: &PhotoInput, fit: &ImageFit, written: &Written) -> Result<()> {
    let (camera, used) = (&input.camera, written.used);
    let warnings = warnings(fit);
    let wrist = fit.keypoints[0];
    if a.json {
        let summary = json!({
            "keypoints2d": a.keypoints2d,
            "format": input.keypoints.format,
            "hand": fit.hand.name(),
            "camera": {"fx": camera.fx, "fy": camera.fy, "cx": camera.cx, "cy": camera.cy, "width": camera.width, "height": camera.height, "source": input.camera_name},
            "keypoints_used": used,
            "world_keypoints_given": fit.world_given,
            "method": if a.which.lbs { "lbs" } else { "phrit" },
            "hypothesis": fit.hypothesis,
            "seconds": fit.seconds,
            "mean_reprojection_px": fit.mean_reprojection_px,
            "reprojection_px": fit.reprojection_px.map(|e| if e.is_finite() { Some(e) } else { None }),
            "wrist_camera_m": wrist.to_array(),
            "bone_lengths_m": fit.bone_lengths,
            "warnings": warnings,
            "outputs": {
                "mesh": a.out,
                "pose": written.pose,
                "camera": written.camera,
                "overlay": a.overlay,
            },
        });
        println!("{}", serde_json::to_string_pretty(&summary)?);
        return Ok(());
    }
    println!(
        "fitted {} ({} hand, {} of 21 keypoints) in {:.0} ms from {}: mean reprojection error {:.2} px, wrist at ({:.3}, {:.3}, {:.3}) m in camera coordinates",
        input.keypoints_name,
        fit.hand,
        used,
        fit.seconds * 1e3,
        fit.hypothesis,
        fit.mean_reprojection_px,
        wrist.x,
        wrist.y,
        wrist.z
    );
    for w in &warnings {
        println!("warning: {w}");
    }
    let mut wrote = vec![
        a.out.display().to_string(),
        written.pose.display().to_string(),
    ];
    wrote.extend(a.overlay.iter().map(|o| o.display().to_string()));
    println!("wrote {}", wrote.join(", "));
    Ok(())
}

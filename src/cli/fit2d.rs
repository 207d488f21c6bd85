//! `phrit fit --keypoints2d` (a hand from a photo's 2D keypoints and its camera) and
//! `phrit eval-fit2d` (its synthetic benchmark).

use std::path::Path;

use anyhow::{Context, Result, bail};
use image::RgbImage;
use phrit::export::{self, ExportMesh};
use phrit::fit::Camera;
use phrit::fit::image::{ImageFitOptions, ShapePrior, fit_image};
use phrit::fit::image_eval::{EvalSummary, evaluate, synthetic_views};
use phrit::fit::inputs::{PRIOR_SAMPLES, PhotoFiles, read_photo_input};
use phrit::pose_file::{self, Units};
use phrit::render::viewport::{Look, Surface, mark_points, overlay, render_pinhole};
use phrit::skeleton::{KeypointOrder, Skeleton};
use phrit::{Template, lbs};
use serde_json::json;

use super::FitArgs;
use super::KeypointArgs;
use super::common::{ShapeChoice, pose_with_model, read_skeleton};
use super::fit::beside;

/// Opacity of the fitted hand over the photo.
const OVERLAY_OPACITY: f32 = 0.65;

/// The fitted hand (camera coordinates) drawn over `picture` through `camera`, with the
/// keypoints `used` (green) and the fitted ones (magenta), as PNG bytes; `beside`: with the
/// picture itself on its left (for a depth image, which the hand would hide).
pub(super) fn overlay_png(
    picture: &RgbImage,
    camera: &Camera,
    mesh: &phrit::template::RenderMesh,
    used: &[glam::Vec2],
    fitted: &[glam::Vec2],
    beside: bool,
) -> Result<Vec<u8>> {
    let layer = render_pinhole(
        &[Surface {
            mesh,
            look: Look::Shaded,
        }],
        camera,
    );
    let mut out = overlay(picture, &layer, OVERLAY_OPACITY);
    mark_points(&mut out, used, [40, 220, 60], 2);
    mark_points(&mut out, fitted, [230, 40, 200], 1);
    if beside {
        out = phrit::render::grid(&[vec![picture.clone(), out]]);
    }
    let mut bytes = Vec::new();
    out.write_to(
        &mut std::io::Cursor::new(&mut bytes),
        image::ImageFormat::Png,
    )?;
    Ok(bytes)
}

/// `phrit fit --keypoints2d FILE [--camera K.json] [--image photo --overlay out.png]`.
pub fn fit2d(a: FitArgs) -> Result<()> {
    let Some(kp_path) = a.keypoints2d.clone() else {
        bail!("--keypoints2d is needed");
    };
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
    let (photo, camera, camera_name, kp_name) = (
        &input.photo,
        input.camera,
        &input.camera_name,
        &input.keypoints_name,
    );
    let keypoints = &input.keypoints;
    let world = match &a.keypoints {
        Some(k) => {
            Some(*read_skeleton(k, Some(keypoints.hand), &KeypointArgs::default())?.keypoints())
        }
        None => None,
    };
    let t = Template::bundled()?;
    let prior = ShapePrior::synthetic(&t.rest, PRIOR_SAMPLES);
    let obs = input.observation(world);
    let fit = fit_image(&t.rest, &camera, &obs, &prior, &ImageFitOptions::default())
        .with_context(|| kp_name.clone())?;
    let skel = Skeleton::new(fit.keypoints, fit.hand)?;
    let (render, skin) = if a.lbs {
        (
            lbs::pose(&t, &skel),
            a.skinned.then(|| export::skin_for(&t, &skel)),
        )
    } else {
        pose_with_model(
            a.model.as_deref(),
            &t,
            &skel,
            ShapeChoice {
                identity: None,
                file: None,
                code: None,
            },
            Some(a.resolution),
            a.skinned,
            false,
        )?
    };
    let overlay_png = match (photo, &a.overlay) {
        (Some(img), Some(_)) => {
            // The keypoints used (green) and where the fitted hand puts them (magenta).
            let used: Vec<glam::Vec2> = (0..21)
                .filter(|&k| obs.weights[k] > 0.0)
                .map(|k| obs.points[k])
                .collect();
            let fitted: Vec<glam::Vec2> = fit
                .keypoints
                .iter()
                .filter_map(|p| camera.project(*p))
                .collect();
            Some(overlay_png(img, &camera, &render, &used, &fitted, false)?)
        }
        _ => None,
    };
    let pose_path = a
        .pose_out
        .clone()
        .unwrap_or_else(|| beside(&a.out, "pose.json"));
    let camera_path = beside(&a.out, "camera.json");
    let mut pose_text =
        pose_file::to_json(&fit.keypoints, fit.hand, KeypointOrder::Mediapipe, Units::M);
    pose_text.push('\n');
    let camera_text = format!("{}\n", camera.to_json());
    export::export(
        &a.out,
        &ExportMesh {
            mesh: &render,
            skin: skin.as_ref(),
            texture: None,
        },
    )?;
    let mut files: Vec<(&Path, &[u8])> = vec![
        (&pose_path, pose_text.as_bytes()),
        (&camera_path, camera_text.as_bytes()),
    ];
    if let (Some(p), Some(bytes)) = (&a.overlay, &overlay_png) {
        files.push((p, bytes));
    }
    if let Err(e) = export::write_all_atomic(&files) {
        // Leave no mesh without its pose file.
        let _ = std::fs::remove_file(&a.out);
        return Err(e).context(format!("{}: cannot write", pose_path.display()));
    }
    let warnings: Vec<String> = fit
        .reprojection_px
        .iter()
        .enumerate()
        .filter(|(_, e)| e.is_finite() && **e > 20.0)
        .map(|(k, e)| {
            format!(
                "keypoint {k} ({}) is {e:.0} px from its fitted position (a detector error, or not this hand?)",
                phrit::skeleton::topology::KEYPOINT_NAMES[k]
            )
        })
        .collect();
    let wrist = fit.keypoints[0];
    let summary = json!({
        "keypoints2d": kp_path,
        "format": keypoints.format,
        "hand": fit.hand.name(),
        "camera": {"fx": camera.fx, "fy": camera.fy, "cx": camera.cx, "cy": camera.cy, "width": camera.width, "height": camera.height, "source": camera_name},
        "keypoints_used": obs.weights.iter().filter(|w| **w > 0.0).count(),
        "world_keypoints_given": fit.world_given,
        "method": if a.lbs { "lbs" } else { "phrit" },
        "hypothesis": fit.hypothesis,
        "seconds": fit.seconds,
        "mean_reprojection_px": fit.mean_reprojection_px,
        "reprojection_px": fit.reprojection_px.map(|e| if e.is_finite() { Some(e) } else { None }),
        "wrist_camera_m": wrist.to_array(),
        "bone_lengths_m": fit.bone_lengths,
        "warnings": warnings,
        "outputs": {
            "mesh": a.out,
            "pose": pose_path,
            "camera": camera_path,
            "overlay": a.overlay,
        },
    });
    if a.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        println!(
            "fitted {} ({} hand, {} of 21 keypoints) in {:.0} ms from {}: mean reprojection error {:.2} px, wrist at ({:.3}, {:.3}, {:.3}) m in camera coordinates",
            kp_name,
            fit.hand,
            obs.weights.iter().filter(|w| **w > 0.0).count(),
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
        let mut wrote = vec![a.out.display().to_string(), pose_path.display().to_string()];
        if let Some(o) = &a.overlay {
            wrote.push(o.display().to_string());
        }
        println!("wrote {}", wrote.join(", "));
    }
    Ok(())
}

fn print_row(label: &str, s: &EvalSummary) {
    println!(
        "  {label:<22} {:>8.2} {:>8.2} {:>8.2} {:>8.2} {:>8.2} {:>8.2} {:>7.1}% {:>7.1}% {:>6.0}",
        s.pa_mpjpe_mm,
        s.worst_pa_mpjpe_mm,
        s.root_relative_mm,
        s.worst_root_relative_mm,
        s.reprojection_px,
        s.worst_reprojection_px,
        s.depth_error * 100.0,
        s.worst_depth_error * 100.0,
        s.ms
    );
}

/// `phrit eval-fit2d`: the 2D fit on synthetic views, without and with the bone lengths given.
pub fn eval_fit2d(views: usize, noise_px: f32, seed: u64, json: bool) -> Result<()> {
    if !(noise_px >= 0.0 && noise_px.is_finite()) {
        bail!("--noise-px must be a non-negative number");
    }
    let t = Template::bundled()?;
    let prior = ShapePrior::synthetic(&t.rest, PRIOR_SAMPLES);
    let set = synthetic_views(&t.rest, views, noise_px, seed)?;
    let opts = ImageFitOptions::default();
    let plain = evaluate(&t.rest, &set, &prior, &opts, false)?;
    let given = evaluate(&t.rest, &set, &prior, &opts, true)?;
    if json {
        let report = json!({
            "views": set.len(),
            "noise_px": noise_px,
            "seed": seed,
            "keypoints_2d_only": plain,
            "bone_lengths_given": given,
        });
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!(
            "{} synthetic views, {noise_px} px noise (σ per coordinate), seed {seed}; errors in mm, depth error of the mean keypoint depth",
            set.len()
        );
        println!(
            "  {:<22} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>6}",
            "input",
            "PA-MPJPE",
            "worst",
            "root-rel",
            "worst",
            "reproj",
            "worst",
            "depth",
            "worst",
            "ms"
        );
        print_row("2D keypoints", &plain);
        print_row("2D + bone lengths", &given);
    }
    Ok(())
}

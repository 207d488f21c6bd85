//! `phrit fit` and `phrit eval-fit`.

use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::{Context, Result, bail};
use glam::Vec3;
use phrit::data::ScanSource;
use phrit::engine::{Engine, LoadedModel};
use phrit::export::{self, ExportMesh};
use phrit::fit::{Cloud, FitOptions, FitResult, Fitter, Progress};
use phrit::geometry::TriMesh;
use phrit::pose_file::{self, Units};
use phrit::skeleton::{KeypointOrder, Skeleton};
use phrit::{Hand, Template, lbs, mesh};
use serde::Serialize;
use serde_json::json;

use super::FitArgs;
use super::KeypointArgs;
use super::common::{ShapeChoice, model_dir, pose_with_model, read_skeleton};

/// `NAME.pose.json` / `NAME.gamma.json` beside the output mesh.
pub(super) fn beside(out: &Path, suffix: &str) -> PathBuf {
    let stem = out
        .file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "fit".into());
    out.with_file_name(format!("{stem}.{suffix}"))
}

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

fn report(bar: &indicatif::ProgressBar) -> impl FnMut(&Progress) -> bool + '_ {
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
    if !(0.0..0.9).contains(&a.trim) {
        bail!("--trim must be in 0..0.9");
    }
    if !(a.time_limit > 0.0 && a.time_limit.is_finite()) {
        bail!("--time-limit must be a positive number of seconds");
    }
    Ok(())
}

/// `phrit fit`.
pub fn fit(a: FitArgs) -> Result<()> {
    let points = match (&a.keypoints2d, &a.depth, &a.points) {
        (Some(_), _, _) => return super::fit2d::fit2d(a),
        (None, Some(_), _) => return super::depth::fit_depth(a),
        (None, None, Some(p)) => p.clone(),
        (None, None, None) => bail!(
            "give --points (a scan), --depth (a depth image) or --keypoints2d (a photo's keypoints)"
        ),
    };
    check_cloud_args(&a)?;
    if a.overlay.is_some() {
        bail!("--overlay needs a picture to draw on: --depth, or --keypoints2d with --image");
    }
    if a.camera.is_some() || a.image.is_some() {
        bail!("--camera and --image go with --keypoints2d or --depth, not --points");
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
    fit_cloud(&a, &cloud, evidence)
}

/// Fits `cloud` and writes the mesh, its pose file, its shape code and the overlay (all or
/// none of them), then prints the summary.
pub(super) fn fit_cloud(a: &FitArgs, cloud: &Cloud, evidence: Evidence) -> Result<()> {
    let hand = a.hand.unwrap_or_default();
    let points = evidence.path.clone();
    let t = Template::bundled()?;
    let keypoints = match &a.keypoints {
        Some(k) => Some(*read_skeleton(k, Some(hand), &KeypointArgs::default())?.keypoints()),
        None => None,
    };
    let model = if a.lbs {
        None
    } else {
        Some(LoadedModel::open(model_dir(a.model.as_deref()))?)
    };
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
        viewpoint: evidence.viewpoint,
        ..Default::default()
    };
    let bar = progress_bar(a.json);
    let result = fitter
        .fit(cloud, &opts, &mut report(&bar))
        .with_context(|| points.display().to_string())?;
    bar.finish_and_clear();
    let skel = Skeleton::new(result.keypoints, result.hand)?;
    let (render, skin) = match &result.gamma {
        Some(g) => pose_with_model(
            a.model.as_deref(),
            &t,
            &skel,
            ShapeChoice {
                identity: None,
                file: None,
                code: Some(g.clone()),
            },
            Some(a.resolution),
            a.skinned,
            false,
        )?,
        None => (
            lbs::pose(&t, &skel),
            a.skinned.then(|| export::skin_for(&t, &skel)),
        ),
    };
    let fitted = TriMesh {
        positions: render.positions.clone(),
        triangles: render.triangles.clone(),
    };
    let scores = phrit::fit::score_from(&fitted, cloud, evidence.viewpoint);
    let warnings = phrit::fit::confidence_warnings(&scores, &result);
    let overlay_png = match (&evidence.picture, &a.overlay) {
        (Some((picture, camera)), Some(_)) => Some(super::fit2d::overlay_png(
            picture,
            camera,
            &render,
            &[],
            &[],
        )?),
        _ => None,
    };
    let pose_path = a
        .pose_out
        .clone()
        .unwrap_or_else(|| beside(&a.out, "pose.json"));
    let mut pose_text = pose_file::to_json(
        &result.keypoints,
        result.hand,
        KeypointOrder::Mediapipe,
        Units::M,
    );
    pose_text.push('\n');
    let gamma = match &result.gamma {
        Some(g) => Some((
            beside(&a.out, "gamma.json"),
            format!("{}\n", serde_json::to_string(g)?),
        )),
        None => None,
    };
    export::export(
        &a.out,
        &ExportMesh {
            mesh: &render,
            skin: skin.as_ref(),
            texture: None,
        },
    )?;
    let mut files: Vec<(&Path, &[u8])> = vec![(&pose_path, pose_text.as_bytes())];
    if let Some((p, text)) = &gamma {
        files.push((p, text.as_bytes()));
    }
    if let (Some(p), Some(bytes)) = (&a.overlay, &overlay_png) {
        files.push((p, bytes));
    }
    if let Err(e) = export::write_all_atomic(&files) {
        // Leave no mesh without its pose file.
        let _ = std::fs::remove_file(&a.out);
        return Err(e).context(format!("{}: cannot write", pose_path.display()));
    }
    let gamma_path = gamma.map(|(p, _)| p);
    let summary = json!({
        "scan": points,
        "points": cloud.points.len(),
        "method": if a.lbs { "lbs" } else { "phrit" },
        "hand": result.hand.name(),
        "initialisation": result.hypothesis,
        "iterations": result.iterations,
        "seconds": result.seconds,
        "timed_out": result.timed_out,
        "energy": result.terms,
        "scores": scores,
        "warnings": warnings,
        "seen_from": evidence.viewpoint.map(|v| v.to_array()),
        "outputs": {
            "mesh": a.out,
            "pose": pose_path,
            "gamma": gamma_path,
            "overlay": overlay_png.as_ref().and(a.overlay.as_ref()),
        },
    });
    if a.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        println!(
            "fitted {} ({} points) in {:.1} s, {} steps from {}",
            points.display(),
            cloud.points.len(),
            result.seconds,
            result.iterations,
            result.hypothesis
        );
        println!(
            "V2V fit→scan {:.3} mm, V2S fit→scan {:.3} mm, V2V scan→fit {:.3} mm, V2S scan→fit {:.3} mm, inliers {:.1}%",
            scores.v2v_fit_to_scan_mm,
            scores.v2s_fit_to_scan_mm,
            scores.v2v_scan_to_fit_mm,
            scores.v2s_scan_to_fit_mm,
            scores.inliers * 100.0
        );
        for w in &warnings {
            println!("warning: {w}");
        }
        println!("wrote {} and {}", a.out.display(), pose_path.display());
    }
    Ok(())
}

/// One method's Table 3 scores, averaged over scans, with its worst scan.
#[derive(Clone, Debug, Default, Serialize)]
struct FitRow {
    v2v_fit_to_scan_mm: f32,
    v2s_fit_to_scan_mm: f32,
    v2v_scan_to_fit_mm: f32,
    v2s_scan_to_fit_mm: f32,
    keypoint_error_mm: f32,
    seconds: f32,
    scans: usize,
    /// The largest per-scan mean keypoint error (mm), and its scan.
    worst_keypoint_mm: f32,
    worst_scan: String,
    /// Scans whose mean keypoint error is over 5 mm.
    scans_over_5mm: usize,
}

impl FitRow {
    fn add(&mut self, id: &str, s: &phrit::eval::Scores, kp_mm: f32, seconds: f32) {
        if kp_mm > self.worst_keypoint_mm {
            self.worst_keypoint_mm = kp_mm;
            self.worst_scan = id.to_string();
        }
        self.scans_over_5mm += usize::from(kp_mm > 5.0);
        self.v2v_fit_to_scan_mm += s.v2v_recon_to_scan_mm;
        self.v2s_fit_to_scan_mm += s.v2s_recon_to_scan_mm;
        self.v2v_scan_to_fit_mm += s.v2v_scan_to_recon_mm;
        self.v2s_scan_to_fit_mm += s.v2s_scan_to_recon_mm;
        self.keypoint_error_mm += kp_mm;
        self.seconds += seconds;
        self.scans += 1;
    }
    fn mean(mut self) -> FitRow {
        let n = self.scans.max(1) as f32;
        for v in [
            &mut self.v2v_fit_to_scan_mm,
            &mut self.v2s_fit_to_scan_mm,
            &mut self.v2v_scan_to_fit_mm,
            &mut self.v2s_scan_to_fit_mm,
            &mut self.keypoint_error_mm,
            &mut self.seconds,
        ] {
            *v /= n;
        }
        self
    }
}

fn keypoint_error_mm(a: &[Vec3; 21], b: &[Vec3; 21]) -> f32 {
    a.iter().zip(b).map(|(x, y)| x.distance(*y)).sum::<f32>() / 21.0 * 1e3
}

/// `phrit eval-fit`: Table 3 analogue.
#[allow(clippy::too_many_arguments)]
pub fn eval_fit(
    data: &Path,
    model: Option<&Path>,
    split: &str,
    max_scans: Option<usize>,
    iterations: usize,
    fit_resolution: usize,
    resolution: usize,
    json: bool,
) -> Result<()> {
    let split: phrit::data::Split = split.parse().map_err(anyhow::Error::msg)?;
    let ds = phrit::data::disk::DiskDataset::open(data)?;
    let t = Template::bundled()?;
    let model = LoadedModel::open(model_dir(model))?;
    let phrit_fitter = Fitter::phrit(&model, &t, fit_resolution)?;
    let lbs_fitter = Fitter::lbs(&t);
    let engine = Engine::new(
        model.weights.clone(),
        &t.rest,
        model.canonical(&t, resolution)?,
    )?;
    let metas = ds.metas();
    let chosen = phrit::eval::held_out(metas, split, max_scans);
    let opts = FitOptions {
        iterations,
        ..Default::default()
    };
    let (mut rp, mut rl) = (FitRow::default(), FitRow::default());
    let mut per_scan = Vec::new();
    let bar = progress_bar(json);
    for (k, &i) in chosen.iter().enumerate() {
        let scan = ds.load(i)?;
        let cloud = Cloud::from_points(
            &scan.meta.id,
            scan.points.clone(),
            Some(scan.normals.clone()),
        )?;
        let run = |fitter: &Fitter| -> Result<FitResult> {
            bar.println(format!("[{}/{}] {}", k + 1, chosen.len(), scan.meta.id));
            Ok(fitter.fit(&cloud, &opts, &mut report(&bar))?)
        };
        let p = run(&phrit_fitter)?;
        let skel = Skeleton::new(p.keypoints, Hand::Right)?;
        let gamma = p.gamma.clone().unwrap_or_default();
        let recon = engine.pose_mesh(&skel, &gamma)?;
        let sp = phrit::eval::score(&recon, &scan, 20_000)?;
        let kp_p = keypoint_error_mm(&p.keypoints, &scan.keypoints);
        rp.add(&scan.meta.id, &sp, kp_p, p.seconds);
        let l = run(&lbs_fitter)?;
        let skel = Skeleton::new(l.keypoints, Hand::Right)?;
        let recon = mesh::geometry_view(&t, &lbs::pose_geometry(&t, &skel), Hand::Right);
        let sl = phrit::eval::score(&recon, &scan, 20_000)?;
        let kp_l = keypoint_error_mm(&l.keypoints, &scan.keypoints);
        rl.add(&scan.meta.id, &sl, kp_l, l.seconds);
        per_scan.push(json!({
            "scan": scan.meta.id,
            "phrit": {"v2s_fit_to_scan_mm": sp.v2s_recon_to_scan_mm, "v2s_scan_to_fit_mm": sp.v2s_scan_to_recon_mm, "keypoint_error_mm": kp_p, "initialisation": p.hypothesis},
            "lbs": {"v2s_fit_to_scan_mm": sl.v2s_recon_to_scan_mm, "v2s_scan_to_fit_mm": sl.v2s_scan_to_recon_mm, "keypoint_error_mm": kp_l, "initialisation": l.hypothesis},
        }));
    }
    bar.finish_and_clear();
    let (rp, rl) = (rp.mean(), rl.mean());
    let report = json!({ "phrit": rp, "lbs": rl, "scans": per_scan, "iterations": iterations, "fit_resolution": fit_resolution, "resolution": resolution });
    if json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!(
            "{} scans, no keypoints given (orientation, scale and pose found from the cloud)",
            rp.scans
        );
        println!(
            "  method  V2V f→s  V2S f→s  V2V s→f  V2S s→f  keypoints  worst (scan)        > 5 mm  seconds"
        );
        for (label, r) in [("PHRIT", &rp), ("LBS", &rl)] {
            println!(
                "  {label:<6}  {:>7.3}  {:>7.3}  {:>7.3}  {:>7.3}  {:>9.2}  {:>5.2} ({:<9})  {:>6}  {:>7.1}",
                r.v2v_fit_to_scan_mm,
                r.v2s_fit_to_scan_mm,
                r.v2v_scan_to_fit_mm,
                r.v2s_scan_to_fit_mm,
                r.keypoint_error_mm,
                r.worst_keypoint_mm,
                r.worst_scan,
                r.scans_over_5mm,
                r.seconds
            );
        }
    }
    Ok(())
}

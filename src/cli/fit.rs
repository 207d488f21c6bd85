//! `phrit fit` and `phrit eval-fit`.

use std::path::{Path, PathBuf};
use std::time::Duration;

use anyhow::{Context, Result, bail};
use glam::Vec3;
use phrit::data::ScanSource;
use phrit::engine::{Engine, LoadedModel};
use phrit::export::{self, ExportMesh};
use phrit::fit::harder::{Harder, degrade};
use phrit::fit::{Cloud, FitOptions, FitResult, Fitter, Progress};
use phrit::geometry::TriMesh;
use phrit::pose_file::{self, Units};
use phrit::skeleton::{KeypointOrder, Skeleton};
use phrit::{Hand, Template, lbs, mesh};
use rand::SeedableRng;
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
            true,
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
        "stages": result.stages,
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

/// Per finger (thumb to pinky), the mean error of its four keypoints (mm): which finger a
/// wrong fit got wrong.
fn finger_errors_mm(a: &[Vec3; 21], b: &[Vec3; 21]) -> [f32; 5] {
    phrit::skeleton::Finger::ALL.map(|f| {
        (0..4)
            .map(|j| a[f.keypoint(j)].distance(b[f.keypoint(j)]))
            .sum::<f32>()
            / 4.0
            * 1e3
    })
}

/// Settings of `phrit eval-fit`.
pub struct EvalFitArgs<'a> {
    /// The dataset folder (`None`: the default synthetic set, generated on the fly).
    pub data: Option<&'a Path>,
    /// The model folder.
    pub model: Option<&'a Path>,
    /// The split fitted.
    pub split: &'a str,
    /// At most this many scans.
    pub max_scans: Option<usize>,
    /// Only these scans (ids), in this order, when not empty.
    pub scans: &'a [String],
    /// Gradient steps per fit.
    pub iterations: usize,
    /// Canonical-mesh resolution the fit deforms.
    pub fit_resolution: usize,
    /// Canonical-mesh resolution scored.
    pub resolution: usize,
    /// How each scan is made harder.
    pub cloud: Harder,
    /// The fit's trim fraction.
    pub trim: f32,
    /// Where to draw the first scan's cloud and fit.
    pub figure: Option<&'a Path>,
    /// Whether each fit starts from the scan's true keypoints.
    pub given_keypoints: bool,
    /// Print JSON.
    pub json: bool,
}

/// The cloud (dots coloured by depth, left) and the fitted mesh (right), seen from the same
/// three-quarter camera, as PNG bytes.
fn figure_png(cloud: &Cloud, fitted: &TriMesh) -> Result<Vec<u8>> {
    use phrit::render::viewport::{Look, Shot, Surface, fit_camera, render_shot};
    let (w, h) = (480u32, 400u32);
    let (lo, hi) = fitted
        .positions
        .iter()
        .chain(&cloud.points)
        .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(*p), hi.max(*p))
        });
    let mut camera = phrit::studio::camera::OrbitCamera::default();
    camera.look_along(Vec3::new(0.4, 0.5, -1.0));
    fit_camera(&mut camera, lo, hi, w as f32 / h as f32);
    let shot = Shot {
        camera,
        width: w,
        height: h,
        grid: None,
    };
    let mut dots = render_shot(&[], &shot);
    let size = glam::Vec2::new(w as f32, h as f32);
    let eye = camera.eye();
    let (near, far) = cloud
        .points
        .iter()
        .fold((f32::INFINITY, 0.0f32), |(n, f), p| {
            let d = p.distance(eye);
            (n.min(d), f.max(d))
        });
    let step = (cloud.points.len() / 20_000).max(1);
    let mut order: Vec<&Vec3> = cloud.points.iter().step_by(step).collect();
    order.sort_by(|a, b| b.distance(eye).total_cmp(&a.distance(eye)));
    for p in order {
        if let Some(s) = camera.project(*p, size) {
            let t = ((p.distance(eye) - near) / (far - near).max(1e-6)).clamp(0.0, 1.0);
            let c = [
                (230.0 - 150.0 * t) as u8,
                (120.0 + 60.0 * t) as u8,
                (60.0 + 170.0 * t) as u8,
            ];
            phrit::render::viewport::mark_points(&mut dots, &[s], c, 0);
        }
    }
    let mesh = phrit::template::RenderMesh {
        normals: fitted.vertex_normals(),
        positions: fitted.positions.clone(),
        uvs: Vec::new(),
        triangles: fitted.triangles.clone(),
    };
    let hand = render_shot(
        &[Surface {
            mesh: &mesh,
            look: Look::Shaded,
        }],
        &shot,
    );
    let both = phrit::render::grid(&[vec![dots, hand]]);
    let mut bytes = Vec::new();
    both.write_to(
        &mut std::io::Cursor::new(&mut bytes),
        image::ImageFormat::Png,
    )?;
    Ok(bytes)
}

/// `phrit eval-fit`: Table 3 analogue.
pub fn eval_fit(a: EvalFitArgs) -> Result<()> {
    let EvalFitArgs {
        data,
        model,
        split,
        max_scans,
        scans,
        iterations,
        fit_resolution,
        resolution,
        cloud: harder,
        trim,
        figure,
        given_keypoints,
        json,
    } = a;
    if !(0.0..0.9).contains(&trim) {
        bail!("--trim must be in 0..0.9");
    }
    let split: phrit::data::Split = split.parse().map_err(anyhow::Error::msg)?;
    let t = Template::bundled()?;
    let ds: Box<dyn ScanSource> = match data {
        Some(d) => Box::new(phrit::data::disk::DiskDataset::open(d)?),
        None => Box::new(phrit::data::synth::Synthesizer::new(
            phrit::data::synth::SynthConfig::default(),
            t.clone(),
        )?),
    };
    let model = LoadedModel::open(model_dir(model))?;
    let phrit_fitter = Fitter::phrit(&model, &t, fit_resolution)?;
    let lbs_fitter = Fitter::lbs(&t);
    let engine = Engine::new(
        model.weights.clone(),
        &t.rest,
        model.canonical(&t, resolution)?,
    )?;
    let metas = ds.metas();
    let chosen = if scans.is_empty() {
        phrit::eval::held_out(metas, split, max_scans)
    } else {
        scans
            .iter()
            .map(|id| {
                metas.iter().position(|m| m.id == *id).with_context(|| {
                    format!("--scan {id}: no such scan in the dataset (ids look like i36-p41)")
                })
            })
            .collect::<Result<Vec<_>>>()?
    };
    let (mut rp, mut rl) = (FitRow::default(), FitRow::default());
    let mut per_scan = Vec::new();
    let bar = progress_bar(json);
    for (k, &i) in chosen.iter().enumerate() {
        let scan = ds.load(i)?;
        let surface = scan
            .mesh
            .clone()
            .map(phrit::geometry::bvh::Bvh::new)
            .with_context(|| format!("{}: no ground-truth mesh", scan.meta.id))?;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1000 + i as u64);
        let hard = degrade(harder, &scan.points, &scan.normals, &surface, &mut rng);
        let opts = FitOptions {
            iterations,
            trim,
            keypoints: given_keypoints.then_some(scan.keypoints),
            ..hard
                .viewpoint
                .map_or_else(FitOptions::default, FitOptions::seen_from)
        };
        let cloud = Cloud::from_points(&scan.meta.id, hard.points, Some(hard.normals))?;
        let run = |fitter: &Fitter| -> Result<FitResult> {
            bar.println(format!("[{}/{}] {}", k + 1, chosen.len(), scan.meta.id));
            Ok(fitter.fit(&cloud, &opts, &mut report(&bar))?)
        };
        let p = run(&phrit_fitter)?;
        let skel = Skeleton::new(p.keypoints, Hand::Right)?;
        let gamma = p.gamma.clone().unwrap_or_default();
        let recon = engine.pose_mesh(&skel, &gamma)?;
        let sp = phrit::eval::score(&recon, &scan, 20_000)?;
        if let (Some(path), 0) = (figure, k) {
            let png = figure_png(&cloud, &recon)?;
            export::write_atomic(path, &png)
                .with_context(|| format!("{}: cannot write", path.display()))?;
        }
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
            "points": cloud.points.len(),
            "phrit": {"v2s_fit_to_scan_mm": sp.v2s_recon_to_scan_mm, "v2s_scan_to_fit_mm": sp.v2s_scan_to_recon_mm, "keypoint_error_mm": kp_p, "finger_error_mm": finger_errors_mm(&p.keypoints, &scan.keypoints), "data_energy": p.terms.data(), "initialisation": p.hypothesis},
            "lbs": {"v2s_fit_to_scan_mm": sl.v2s_recon_to_scan_mm, "v2s_scan_to_fit_mm": sl.v2s_scan_to_recon_mm, "keypoint_error_mm": kp_l, "finger_error_mm": finger_errors_mm(&l.keypoints, &scan.keypoints), "data_energy": l.terms.data(), "initialisation": l.hypothesis},
        }));
    }
    bar.finish_and_clear();
    let (rp, rl) = (rp.mean(), rl.mean());
    let report = json!({ "phrit": rp, "lbs": rl, "scans": per_scan, "iterations": iterations, "fit_resolution": fit_resolution, "resolution": resolution, "cloud": harder.name(), "trim": trim, "given_keypoints": given_keypoints });
    if json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!(
            "{} scans ({} clouds), {}",
            rp.scans,
            harder.name(),
            if given_keypoints {
                "each fit started from the scan's true keypoints"
            } else {
                "no keypoints given (orientation, scale and pose found from the cloud)"
            }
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

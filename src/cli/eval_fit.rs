//! `phrit eval-fit`: PHRIT and the LBS template fitted to held-out scans (made harder on
//! request) and both scored: the Table 3 analogue (docs/fitting.md).

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use glam::Vec3;
use phrit::data::ScanSource;
use phrit::engine::{Engine, LoadedModel};
use phrit::export;
use phrit::fit::scan::harder::{Harder, degrade};
use phrit::fit::{Cloud, FitOptions, FitResult, Fitter};
use phrit::geometry::TriMesh;
use phrit::skeleton::Skeleton;
use phrit::{Hand, Template, lbs, mesh};
use rand::SeedableRng;
use serde::Serialize;
use serde_json::json;

use super::args::model_dir;
use super::fit::{progress_bar, report};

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

/// Options of `phrit eval-fit`.
#[derive(Debug, Args)]
pub struct EvalFitArgs {
    /// Dataset folder (`phrit data synth`); without it the default synthetic set's scans
    /// are generated on the fly (the same scans `phrit data synth` writes by default).
    #[arg(long, value_name = "DIR")]
    pub data: Option<PathBuf>,
    /// The model: a `phrit train` folder or `bundled` (the default; see `phrit --help`).
    #[arg(long, value_name = "MODEL_DIR")]
    pub model: Option<PathBuf>,
    /// Split to fit.
    #[arg(long, default_value = "test")]
    pub split: String,
    /// At most this many scans (evenly spread).
    #[arg(long, value_name = "N")]
    pub max_scans: Option<usize>,
    /// Only this scan (an id such as i36-p41, of any split; repeat for more, fitted in
    /// the order given): to look again at the worst scans of a run.
    #[arg(long = "scan", value_name = "ID", conflicts_with = "max_scans")]
    pub scans: Vec<String>,
    /// Gradient steps per fit.
    #[arg(long, default_value_t = 150, value_name = "N")]
    pub iterations: usize,
    /// Canonical-mesh resolution the fit deforms.
    #[arg(long, default_value_t = phrit::engine::DRAG_RESOLUTION, value_name = "R")]
    pub fit_resolution: usize,
    /// Canonical-mesh resolution scored.
    #[arg(long, default_value_t = 128, value_name = "R")]
    pub resolution: usize,
    /// Make each scan harder first: seen from one side only (a random camera 0.5 m away,
    /// given to the fit), 10 % outliers added, or 10 holes cut.
    #[arg(long, default_value = "full", value_parser = ["full", "partial", "outliers", "holes"])]
    pub cloud: String,
    /// Fraction of the worst-fitting scan points ignored at each step (as `phrit fit --trim`).
    #[arg(long, default_value_t = phrit::fit::FitOptions::default().trim, value_name = "F")]
    pub trim: f32,
    /// Also draw the first scan's cloud and its PHRIT fit side by side into this PNG.
    #[arg(long, value_name = "PNG")]
    pub figure: Option<PathBuf>,
    /// Start every fit from the scan's true keypoints (as `phrit fit --keypoints` from a
    /// perfect detector) instead of finding the hand's orientation, scale and pose.
    #[arg(long)]
    pub given_keypoints: bool,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
}

/// The cloud (dots coloured by depth, left) and the fitted mesh (right), seen from the same
/// three-quarter camera, as PNG bytes.
fn figure_png(cloud: &Cloud, fitted: &TriMesh) -> Result<Vec<u8>> {
    use phrit::render::viewport::{Look, Shot, Surface, render_shot};
    let (w, h) = (480u32, 400u32);
    let (lo, hi) = fitted
        .positions
        .iter()
        .chain(&cloud.points)
        .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(*p), hi.max(*p))
        });
    let mut camera = phrit::camera::orbit::OrbitCamera::default();
    camera.look_along(Vec3::new(0.4, 0.5, -1.0));
    camera.fit(lo, hi, w as f32 / h as f32);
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
    super::render_out::png_bytes(&both)
}

/// Runs `phrit eval-fit`: the Table 3 analogue.
pub(super) fn run(a: &EvalFitArgs) -> Result<()> {
    let harder: Harder = a.cloud.parse().map_err(anyhow::Error::msg)?;
    let (iterations, fit_resolution, resolution, trim) =
        (a.iterations, a.fit_resolution, a.resolution, a.trim);
    let (given_keypoints, json) = (a.given_keypoints, a.json);
    if !(0.0..0.9).contains(&trim) {
        bail!("--trim must be in 0..0.9");
    }
    let split: phrit::data::Split = a.split.parse().map_err(anyhow::Error::msg)?;
    let t = Template::bundled()?;
    let ds: Box<dyn ScanSource> = match &a.data {
        Some(d) => Box::new(phrit::data::disk::DiskDataset::open(d)?),
        None => Box::new(phrit::data::synth::Synthesizer::new(
            phrit::data::synth::SynthConfig::default(),
            t.clone(),
        )?),
    };
    let model = LoadedModel::open(model_dir(a.model.as_deref()))?;
    let phrit_fitter = Fitter::phrit(&model, &t, fit_resolution)?;
    let lbs_fitter = Fitter::lbs(&t);
    let engine = Engine::new(
        model.weights.clone(),
        &t.rest,
        model.canonical(&t, resolution)?,
    )?;
    let chosen = chosen_scans(ds.metas(), split, a)?;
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
        if let (Some(path), 0) = (&a.figure, k) {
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
        print_table(&rp, &rl, harder, given_keypoints);
    }
    Ok(())
}

/// The scans to fit: `--scan`'s, in their order, else up to `--max-scans` of the split.
fn chosen_scans(
    metas: &[phrit::data::ScanMeta],
    split: phrit::data::Split,
    a: &EvalFitArgs,
) -> Result<Vec<usize>> {
    if a.scans.is_empty() {
        return Ok(phrit::eval::held_out(metas, split, a.max_scans));
    }
    a.scans
        .iter()
        .map(|id| {
            metas.iter().position(|m| m.id == *id).with_context(|| {
                format!("--scan {id}: no such scan in the dataset (ids look like i36-p41)")
            })
        })
        .collect()
}

/// The text report: both methods' mean scores and worst scans.
fn print_table(rp: &FitRow, rl: &FitRow, harder: Harder, given_keypoints: bool) {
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
    for (label, r) in [("PHRIT", rp), ("LBS", rl)] {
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

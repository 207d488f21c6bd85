//! `phrit eval-fit-depth`: depth images rendered from held-out synthetic scans, fitted with
//! PHRIT and the LBS template, and both scored on the visible surface and the keypoints.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result};
use clap::Args;
use glam::Vec3;
use phrit::data::synth::{SynthConfig, Synthesizer};
use phrit::data::{ScanSource, Split};
use phrit::engine::{Engine, LoadedModel};
use phrit::export;
use phrit::fit::depth::crop::{MM_SCALE, depth_cloud};
use phrit::fit::depth::eval::{DepthScores, DepthView, depth_views, score_view};
use phrit::fit::{FitOptions, Fitter};
use phrit::geometry::TriMesh;
use phrit::pose_file::{self, Units};
use phrit::skeleton::{KeypointOrder, Skeleton};
use phrit::{Hand, Template, lbs, mesh};
use serde::Serialize;
use serde_json::json;

use super::args::model_dir;
use super::fit::progress_bar;

/// One method's scores over the views, with its worst view.
#[derive(Clone, Debug, Default, Serialize)]
struct DepthRow {
    keypoint_error_mm: f32,
    v2s_seen_fit_to_truth_mm: f32,
    v2s_seen_truth_to_fit_mm: f32,
    v2s_depth_to_fit_mm: f32,
    seconds: f32,
    views: usize,
    /// The largest per-view mean keypoint error (mm), and its view.
    worst_keypoint_mm: f32,
    worst_view: String,
    /// Views whose mean keypoint error is over 8 mm.
    views_over_8mm: usize,
}

impl DepthRow {
    fn add(&mut self, name: &str, s: &DepthScores, seconds: f32) {
        if s.keypoint_error_mm > self.worst_keypoint_mm {
            self.worst_keypoint_mm = s.keypoint_error_mm;
            self.worst_view = name.to_string();
        }
        self.views_over_8mm += usize::from(s.keypoint_error_mm > 8.0);
        self.keypoint_error_mm += s.keypoint_error_mm;
        self.v2s_seen_fit_to_truth_mm += s.v2s_seen_fit_to_truth_mm;
        self.v2s_seen_truth_to_fit_mm += s.v2s_seen_truth_to_fit_mm;
        self.v2s_depth_to_fit_mm += s.v2s_depth_to_fit_mm;
        self.seconds += seconds;
        self.views += 1;
    }
    fn mean(mut self) -> DepthRow {
        let n = self.views.max(1) as f32;
        for v in [
            &mut self.keypoint_error_mm,
            &mut self.v2s_seen_fit_to_truth_mm,
            &mut self.v2s_seen_truth_to_fit_mm,
            &mut self.v2s_depth_to_fit_mm,
            &mut self.seconds,
        ] {
            *v /= n;
        }
        self
    }
}

/// Writes a view's depth PNG, camera and true pose into `dir` (for `phrit fit --depth`).
fn save_view(dir: &Path, view: &DepthView) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("{}: cannot create", dir.display()))?;
    let depth = dir.join(format!("{}.depth.png", view.name));
    let camera = dir.join(format!("{}.camera.json", view.name));
    let truth = dir.join(format!("{}.truth.pose.json", view.name));
    let png = view.depth.to_png16(MM_SCALE);
    let cam = format!("{}\n", view.camera.to_json());
    let mut pose = pose_file::to_json(
        &view.keypoints,
        Hand::Right,
        KeypointOrder::Mediapipe,
        Units::M,
    );
    pose.push('\n');
    export::write_all_atomic(&[
        (&depth, &png),
        (&camera, cam.as_bytes()),
        (&truth, pose.as_bytes()),
    ])
    .with_context(|| format!("{}: cannot write", depth.display()))
}

/// Options of `phrit eval-fit-depth`.
#[derive(Debug, Args)]
pub struct EvalFitDepthArgs {
    /// Number of held-out scans rendered (evenly spread over the test split).
    #[arg(long, default_value_t = 24, value_name = "N")]
    pub scans: usize,
    /// Depth noise at 0.5 m (standard deviation, mm; it grows with the depth squared).
    #[arg(long, default_value_t = 1.0, value_name = "MM")]
    pub noise_mm: f32,
    /// Random seed of the placements and the noise.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The model: a `phrit train` folder or `bundled` (the default; see `phrit --help`).
    #[arg(long, value_name = "MODEL_DIR")]
    pub model: Option<PathBuf>,
    /// Gradient steps per fit.
    #[arg(long, default_value_t = 150, value_name = "N")]
    pub iterations: usize,
    /// Canonical-mesh resolution the fit deforms.
    #[arg(long, default_value_t = phrit::engine::DRAG_RESOLUTION, value_name = "R")]
    pub fit_resolution: usize,
    /// Canonical-mesh resolution scored.
    #[arg(long, default_value_t = 128, value_name = "R")]
    pub resolution: usize,
    /// Also write each view's depth PNG, camera and true pose into this folder.
    #[arg(long, value_name = "DIR")]
    pub save: Option<PathBuf>,
    /// Print the report as JSON (with every view's scores).
    #[arg(long)]
    pub json: bool,
}

/// Runs `phrit eval-fit-depth`.
pub(super) fn run(a: &EvalFitDepthArgs) -> Result<()> {
    let t = Template::bundled()?;
    let synth = Synthesizer::new(
        SynthConfig {
            points: 1000,
            ..SynthConfig::default()
        },
        t.clone(),
    )?;
    let chosen = phrit::eval::held_out(synth.metas(), Split::Test, Some(a.scans));
    let views = depth_views(&synth, &chosen, a.noise_mm, a.seed)?;
    if let Some(dir) = &a.save {
        for v in &views {
            save_view(dir, v)?;
        }
    }
    let model = LoadedModel::open(model_dir(a.model.as_deref()))?;
    let phrit_fitter = Fitter::phrit(&model, &t, a.fit_resolution)?;
    let lbs_fitter = Fitter::lbs(&t);
    let engine = Engine::new(
        model.weights.clone(),
        &t.rest,
        model.canonical(&t, a.resolution)?,
    )?;
    let opts = FitOptions {
        iterations: a.iterations,
        ..FitOptions::seen_from(Vec3::ZERO)
    };
    let (mut rp, mut rl) = (DepthRow::default(), DepthRow::default());
    let mut per_view = Vec::new();
    let bar = progress_bar(a.json);
    for (k, view) in views.iter().enumerate() {
        bar.println(format!("[{}/{}] {}", k + 1, views.len(), view.name));
        let cloud = depth_cloud(&view.depth, &view.camera, None, &view.name)?;
        let mut quiet = |_: &phrit::fit::Progress| true;
        let start = Instant::now();
        let p = phrit_fitter.fit(&cloud, &opts, &mut quiet)?;
        let sp_seconds = start.elapsed().as_secs_f32();
        let skel = Skeleton::new(p.keypoints, Hand::Right)?;
        let recon: TriMesh = engine.pose_mesh(&skel, &p.gamma.clone().unwrap_or_default())?;
        let sp = score_view(&recon, &p.keypoints, view, &cloud);
        rp.add(&view.name, &sp, sp_seconds);
        let start = Instant::now();
        let l = lbs_fitter.fit(&cloud, &opts, &mut quiet)?;
        let sl_seconds = start.elapsed().as_secs_f32();
        let skel = Skeleton::new(l.keypoints, Hand::Right)?;
        let recon = mesh::geometry_view(&t, &lbs::pose_geometry(&t, &skel), Hand::Right);
        let sl = score_view(&recon, &l.keypoints, view, &cloud);
        rl.add(&view.name, &sl, sl_seconds);
        per_view.push(json!({
            "view": view.name,
            "points": cloud.points.len(),
            "phrit": sp, "phrit_initialisation": p.hypothesis,
            "lbs": sl, "lbs_initialisation": l.hypothesis,
        }));
    }
    bar.finish_and_clear();
    let (rp, rl) = (rp.mean(), rl.mean());
    let report = json!({
        "phrit": rp, "lbs": rl, "views": per_view,
        "noise_mm": a.noise_mm, "seed": a.seed, "iterations": a.iterations,
        "fit_resolution": a.fit_resolution, "resolution": a.resolution,
        "camera": phrit::fit::depth::eval::benchmark_camera().to_json(),
    });
    if a.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!(
            "{} depth views of held-out scans (640×480, f = 600 px, 0.4-0.7 m, noise {} mm at 0.5 m, whole mm)",
            rp.views, a.noise_mm
        );
        println!(
            "  method  keypoints  worst (view)        > 8 mm  V2S seen f→t  V2S seen t→f  V2S depth→f  seconds"
        );
        for (label, r) in [("PHRIT", &rp), ("LBS", &rl)] {
            println!(
                "  {label:<6}  {:>9.2}  {:>5.2} ({:<9})  {:>6}  {:>12.3}  {:>12.3}  {:>11.3}  {:>7.1}",
                r.keypoint_error_mm,
                r.worst_keypoint_mm,
                r.worst_view,
                r.views_over_8mm,
                r.v2s_seen_fit_to_truth_mm,
                r.v2s_seen_truth_to_fit_mm,
                r.v2s_depth_to_fit_mm,
                r.seconds
            );
        }
    }
    Ok(())
}

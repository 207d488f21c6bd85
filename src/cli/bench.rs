//! `phrit bench`: the fast engine timed against the training framework and LBS, with the
//! animate and fitting measurements (docs/performance.md).

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use phrit::Template;
use phrit::export;

use super::args::model_dir;

/// Options of `phrit bench`.
#[derive(Debug, Args)]
pub struct BenchArgs {
    /// The model: a `phrit train` folder or `bundled` (the default; see `phrit --help`).
    #[arg(long, value_name = "MODEL_DIR")]
    pub model: Option<PathBuf>,
    /// Marching-cubes resolutions to report.
    #[arg(long, value_delimiter = ',', default_value = "64,128,256")]
    pub resolutions: Vec<usize>,
    /// Frames timed per measurement (the median is reported).
    #[arg(long, default_value_t = 20)]
    pub frames: usize,
    /// Frames of the animate measurement (a morph-target GLB at the default resolution);
    /// 0 skips it.
    #[arg(long, default_value_t = 1000, value_name = "N")]
    pub animate_frames: usize,
    /// Whole fits timed per kind in the fitting measurement (PHRIT and LBS without
    /// keypoints, PHRIT from keypoints, on a fixed synthetic scan); 0 skips it.
    #[arg(long, default_value_t = 1, value_name = "N")]
    pub fit_runs: usize,
    /// Print JSON (one object per resolution).
    #[arg(long)]
    pub json: bool,
    /// Also write the JSON here.
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
}

/// Runs `phrit bench`.
pub(super) fn run(a: &BenchArgs) -> Result<()> {
    let model = a.model.as_deref();
    let fit_runs = a.fit_runs;
    let device = burn::tensor::Device::flex();
    let folder = phrit::engine::ModelFolder::open(model_dir(model))?;
    let dir = folder.path();
    let (framework, _, _) = phrit::train::load_model(dir, &device)?;
    let weights = phrit::engine::Weights::load(dir)?;
    let t = Template::bundled()?;
    let opts = phrit::bench::BenchOptions {
        resolutions: a.resolutions.clone(),
        frames: a.frames,
        animate_frames: a.animate_frames,
        ..Default::default()
    };
    let loaded = phrit::engine::LoadedModel::open(model_dir(model))?;
    let autodiff = burn::tensor::Device::flex().autodiff();
    let fitting = if fit_runs > 0 {
        let (net, _, _) = phrit::train::load_model(dir, &autodiff)?;
        Some(net)
    } else {
        None
    };
    let inputs = fitting.as_ref().map(|net| phrit::bench::FitInputs {
        model: &loaded,
        framework: net,
        device: &autodiff,
        runs: fit_runs,
    });
    let rows = phrit::bench::run(&weights, &framework, &t, &opts, inputs);
    let text = serde_json::to_string_pretty(&rows)?;
    if let Some(out) = &a.out {
        export::write_atomic(out, text.as_bytes())
            .with_context(|| format!("{}: cannot write", out.display()))?;
    }
    if a.json {
        println!("{text}");
        return Ok(());
    }
    print_table(&rows);
    Ok(())
}

/// The timings as a table, then the playback, animate and fitting lines.
fn print_table(rows: &[phrit::bench::BenchRow]) {
    let r0 = &rows[0];
    println!(
        "{} threads, {:?}; extraction at 256³ {:.0} ms; drag LOD {} vertices {:.1} ms",
        rayon::current_num_threads(),
        phrit::engine::act::isa(),
        r0.extract_256_ms,
        r0.drag_lod_vertices,
        r0.drag_lod_ms
    );
    println!(
        "{:>5} {:>8} {:>8} {:>9} {:>9} {:>10} {:>8} {:>8} {:>7} {:>9} {:>7}",
        "res",
        "verts",
        "pairs",
        "phrit ms",
        "gpu ms",
        "burn ms",
        "x faster",
        "lbs ms",
        "GFLOP",
        "GEMM GF/s",
        "% GEMM"
    );
    for r in rows {
        println!(
            "{:>5}{} {:>7} {:>8} {:>9.2} {:>9} {:>10.1} {:>8.1} {:>8.2} {:>7.3} {:>9.0} {:>6.0}%",
            r.resolution,
            if r.default { "*" } else { " " },
            r.vertices,
            r.pairs,
            r.phrit_ms,
            r.gpu_ms.map_or("-".to_string(), |g| format!("{g:.1}")),
            r.framework_ms,
            r.speedup_vs_framework,
            r.lbs_ms,
            r.gflops_needed,
            r.gflops_machine,
            100.0 * r.gemm_fraction
        );
    }
    if let Some(a) = &r0.gpu_adapter {
        println!("gpu: {a}");
    }
    for r in rows.iter().filter(|r| r.default) {
        if let (Some(d), Some(f)) = (r.playback_drag_ms, r.playback_full_ms) {
            println!(
                "timeline playback: {d:.1} ms per frame at the drag level of detail, {f:.1} ms at \
                 resolution {}",
                r.resolution
            );
        }
    }
    for r in rows.iter().filter(|r| r.animate_frames > 0) {
        if let (Some(ms), Some(ratio), Some(bytes)) =
            (r.animate_ms, r.animate_vs_engine, r.animate_bytes)
        {
            println!(
                "animate: {} frames at resolution {} as morph targets in {:.0} ms ({:.2} × the \
                 engine's frames), {:.0} MB",
                r.animate_frames,
                r.resolution,
                ms,
                ratio,
                bytes as f64 / 1e6
            );
        }
    }
    for f in rows.iter().filter_map(|r| r.fit.as_ref()) {
        println!(
            "fit ({}, {} points, median of {}): PHRIT {:.0} ms ({:.2} mm keypoints), LBS {:.0} ms, \
             PHRIT from keypoints {:.0} ms; one PHRIT step {:.1} ms (autodiff {:.1} ms, {:.1}×)",
            f.scan,
            f.points,
            f.runs,
            f.fit_phrit_ms,
            f.fit_phrit_keypoint_mm,
            f.fit_lbs_ms,
            f.fit_keypoints_ms,
            f.step_reverse_ms,
            f.step_framework_ms,
            f.step_speedup
        );
    }
}

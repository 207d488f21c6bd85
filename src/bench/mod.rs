//! `phrit bench`: per-frame timings of the fast engine against the training framework's own
//! forward pass and plain LBS on the same canonical meshes, the GEMM rate the machine reaches
//! between those frames, and canonical-mesh extraction time, with the machine they ran on (the
//! CPU model and the SIMD level the kernels picked: the ratios depend on both). Every ratio in
//! docs/performance.md's table comes from one run of this. [`seeing`] times the detector and
//! `phrit track`'s pipeline (docs/seeing.md).

pub mod personal;
pub mod seeing;

use std::time::Instant;

use glam::Vec3;
use serde::Serialize;

use crate::engine::kernel::matmul_t;
use crate::engine::{Engine, Weights, extract_canonical};
use crate::model::Phrit;
use crate::skeleton::Skeleton;
use crate::skeleton::kinematics::NamedPose;
use crate::template::Template;

/// What to measure.
#[derive(Clone, Debug)]
pub struct BenchOptions {
    /// Marching-cubes resolutions to report (the default one is added if missing).
    pub resolutions: Vec<usize>,
    /// The resolution of the default canonical mesh.
    pub default_resolution: usize,
    /// The studio's drag level of detail.
    pub drag_resolution: usize,
    /// Frames timed per measurement (the median is reported).
    pub frames: usize,
    /// Frames for the (slow) framework forward.
    pub framework_frames: usize,
    /// Frames of the `phrit animate` measurement (a morph-target GLB of a synthetic clip at
    /// the default resolution); 0 skips it.
    pub animate_frames: usize,
    /// Print [`machine_line`] (the CPU and the kernels' SIMD levels) to stderr first, so that
    /// both the table and `--json` runs show it (the rows carry it too).
    pub print_machine: bool,
}

/// The CPU's model name: `/proc/cpuinfo`'s "model name" on Linux, `sysctl
/// machdep.cpu.brand_string` on macOS, `PROCESSOR_IDENTIFIER` on Windows; else the
/// architecture ("unknown x86_64 CPU").
pub fn cpu_model() -> String {
    let named = if cfg!(target_os = "linux") {
        std::fs::read_to_string("/proc/cpuinfo").ok().and_then(|s| {
            s.lines().find_map(|l| {
                let (key, value) = l.split_once(':')?;
                (key.trim() == "model name").then(|| value.trim().to_string())
            })
        })
    } else if cfg!(target_os = "macos") {
        std::process::Command::new("sysctl")
            .args(["-n", "machdep.cpu.brand_string"])
            .output()
            .ok()
            .and_then(|o| String::from_utf8(o.stdout).ok())
            .map(|s| s.trim().to_string())
    } else {
        std::env::var("PROCESSOR_IDENTIFIER").ok()
    };
    named
        .filter(|n| !n.is_empty())
        .unwrap_or_else(|| format!("unknown {} CPU", std::env::consts::ARCH))
}

/// The SIMD level the `gemm` crate's f32 kernels use on this CPU, as its dispatch
/// (`gemm_common::gemm::init_gemm_fn`, gemm 0.19) picks it: AVX-512F when the crate is built
/// with `x86-v4` (this crate enables it) and the CPU has `avx512f`, else its 256-bit FMA
/// kernels when the CPU has `fma`, else scalar code.
#[cfg(any(target_arch = "x86", target_arch = "x86_64"))]
pub fn gemm_simd() -> &'static str {
    if std::arch::is_x86_feature_detected!("avx512f") {
        "avx512f (AVX-512, 512-bit)"
    } else if std::arch::is_x86_feature_detected!("fma") {
        "fma (AVX2-class, 256-bit)"
    } else {
        "scalar"
    }
}

/// The SIMD level the `gemm` crate's f32 kernels use on this CPU: NEON when it has it.
#[cfg(target_arch = "aarch64")]
pub fn gemm_simd() -> &'static str {
    if std::arch::is_aarch64_feature_detected!("neon") {
        "neon (128-bit)"
    } else {
        "scalar"
    }
}

/// The SIMD level the `gemm` crate's f32 kernels use on this CPU: scalar code on this
/// architecture.
#[cfg(not(any(target_arch = "x86", target_arch = "x86_64", target_arch = "aarch64")))]
pub fn gemm_simd() -> &'static str {
    "scalar"
}

/// One line naming the machine: the CPU, the threads, and the SIMD levels of the GEMM and
/// activation kernels.
pub fn machine_line() -> String {
    format!(
        "CPU {}, {} threads; GEMM kernels {}; activation kernels {:?}",
        cpu_model(),
        rayon::current_num_threads(),
        gemm_simd(),
        crate::engine::act::isa()
    )
}

/// The fitting measurement's inputs ([`fit`]).
pub struct FitInputs<'a> {
    /// The model as the engine loads it.
    pub model: &'a crate::engine::LoadedModel,
    /// The same model on an autodiff device (the reference step).
    pub framework: &'a Phrit,
    /// That device.
    pub device: &'a burn::tensor::Device,
    /// Whole fits timed per kind.
    pub runs: usize,
}

impl Default for BenchOptions {
    fn default() -> Self {
        BenchOptions {
            resolutions: vec![64, 128, 256],
            default_resolution: crate::engine::DEFAULT_RESOLUTION,
            drag_resolution: crate::engine::DRAG_RESOLUTION,
            frames: 20,
            framework_frames: 3,
            animate_frames: 1000,
            print_machine: true,
        }
    }
}

/// One row of the report: one canonical-mesh resolution.
#[derive(Clone, Debug, Serialize)]
pub struct BenchRow {
    /// Marching-cubes resolution of the canonical mesh.
    pub resolution: usize,
    /// Whether this is the default canonical mesh.
    pub default: bool,
    /// Canonical vertices.
    pub vertices: usize,
    /// (vertex, part) pairs evaluated per frame.
    pub pairs: usize,
    /// The CPU the row was measured on ([`cpu_model`]).
    pub cpu: String,
    /// The SIMD level of the `gemm` crate's f32 kernels on this CPU, which run the
    /// DeformNets' hidden layers ([`gemm_simd`]).
    pub gemm_simd: String,
    /// The instruction set the engine's own activation and output kernels picked
    /// (`engine::act::isa`).
    pub activation_simd: String,
    /// Fast engine, CPU: ms per frame (DeformNets, transform, blend, normals).
    pub phrit_ms: f64,
    /// Fast engine on the GPU (wgpu compute), when an adapter is present (ms, with readback).
    pub gpu_ms: Option<f64>,
    /// The wgpu adapter `gpu_ms` ran on.
    pub gpu_adapter: Option<String>,
    /// The training framework's (burn, flex backend) forward pass of the same model, ms,
    /// its frames interleaved with the engine's.
    pub framework_ms: f64,
    /// LBS only (plus normals) on the same mesh, ms.
    pub lbs_ms: f64,
    /// GEMM rate this machine reached in this run (GFLOP/s, all cores), probed between this
    /// row's engine and framework frames.
    pub gflops_machine: f64,
    /// FLOPs the DeformNets need per frame (GFLOP).
    pub gflops_needed: f64,
    /// Achieved DeformNet FLOP rate as a fraction of `gflops_machine`.
    pub gemm_fraction: f64,
    /// Engine ms per frame at the studio's drag level of detail.
    pub drag_lod_ms: f64,
    /// Vertices of the drag level of detail.
    pub drag_lod_vertices: usize,
    /// Canonical-mesh extraction at 256³ (narrow band + marching cubes + weights), ms.
    pub extract_256_ms: f64,
    /// Framework ms / engine ms.
    pub speedup_vs_framework: f64,
    /// Default row: frames of the animate measurement (0 when skipped).
    pub animate_frames: usize,
    /// Default row: `phrit animate`'s export of `animate_frames` frames as morph targets
    /// (posing, streaming and writing the GLB), ms.
    pub animate_ms: Option<f64>,
    /// `animate_ms` when `animate_frames` is 1,000 (the default).
    pub animate_1000_ms: Option<f64>,
    /// `animate_ms` / (`animate_frames` × `phrit_ms`): the export's cost over the engine's own
    /// frames (the target is at most 2).
    pub animate_vs_engine: Option<f64>,
    /// Size of the animate measurement's GLB (bytes).
    pub animate_bytes: Option<u64>,
    /// Default row: studio timeline playback at the drag level of detail, ms per frame (the
    /// pose interpolated between keyframes, the skeleton, the engine, the render view).
    pub playback_drag_ms: Option<f64>,
    /// The same at full (this row's) resolution, as shown when paused.
    pub playback_full_ms: Option<f64>,
    /// Default row: the fitting measurement (see [`fit`]), when asked for.
    pub fit: Option<FitBench>,
}

/// Fitting times on one fixed synthetic scan ([`fit_scan`]): whole fits as `phrit fit` runs
/// them, and one PHRIT step through the hand-written reverse pass against the same step
/// through the training framework's autodiff.
#[derive(Clone, Debug, Serialize)]
pub struct FitBench {
    /// The scan (its id in the generator's set).
    pub scan: String,
    /// Its points.
    pub points: usize,
    /// A PHRIT fit without keypoints (hypotheses, pose phase, full fit), ms (median).
    pub fit_phrit_ms: f64,
    /// An LBS-template fit without keypoints, ms.
    pub fit_lbs_ms: f64,
    /// A PHRIT fit from the scan's keypoints, ms.
    pub fit_keypoints_ms: f64,
    /// The PHRIT fit's mean keypoint error (mm), so speed is not bought with accuracy.
    pub fit_phrit_keypoint_mm: f64,
    /// The PHRIT fit's energy terms' scan → model distance (mm, Huber).
    pub fit_phrit_scan_to_model: f64,
    /// One PHRIT forward + backward pass at the fit resolution, reverse pass, ms.
    pub step_reverse_ms: f64,
    /// The same through the training framework's autodiff, ms.
    pub step_framework_ms: f64,
    /// `step_framework_ms / step_reverse_ms`.
    pub step_speedup: f64,
    /// Whole fits timed (the median is reported).
    pub runs: usize,
}

/// The bench's fixed scan: the first flexed test-split scan of a small generated set (10
/// identities, 12 poses, 100k points, seed 0).
pub fn fit_scan(template: &Template) -> Option<crate::data::Scan> {
    let config = crate::data::synth::SynthConfig {
        identities: 10,
        poses: 12,
        ..Default::default()
    };
    let synth = crate::data::synth::Synthesizer::new(config, template.clone()).ok()?;
    let metas = crate::data::ScanSource::metas(&synth).to_vec();
    let i = (0..metas.len())
        .find(|&i| metas[i].split == crate::data::Split::Test && metas[i].pose >= 5)?;
    synth.generate(i)
}

/// Times fitting on [`fit_scan`] (`runs` whole fits per kind) and one step of each
/// differentiable PHRIT surface; `framework` is the model on an autodiff device.
pub fn fit(
    model: &crate::engine::LoadedModel,
    framework: (&Phrit, &burn::tensor::Device),
    template: &Template,
    runs: usize,
) -> Result<FitBench, String> {
    use crate::fit::shared::surface::{DiffSurface, Features};
    use crate::fit::{Cloud, FitOptions, Fitter};
    let scan = fit_scan(template).ok_or("the bench scan could not be generated")?;
    let cloud = Cloud::from_points(
        &scan.meta.id,
        scan.points.clone(),
        Some(scan.normals.clone()),
    )
    .map_err(|e| e.to_string())?;
    let resolution = 64;
    let phrit = Fitter::phrit(model, template, resolution).map_err(|e| e.to_string())?;
    let lbs = Fitter::lbs(template);
    let quiet = |_: &crate::fit::Progress| true;
    let mut result = None;
    let mut time = |fitter: &Fitter, opts: &FitOptions, keep: bool| -> Result<f64, String> {
        let mut err = None;
        let ms = median_ms(runs.max(1), || {
            match fitter.fit(&cloud, opts, &mut { quiet }) {
                Ok(r) => {
                    if keep {
                        result = Some(r);
                    }
                }
                Err(e) => err = Some(e.to_string()),
            }
        });
        err.map_or(Ok(ms), Err)
    };
    let plain = FitOptions::default();
    let fit_phrit_ms = time(&phrit, &plain, true)?;
    let fit_lbs_ms = time(&lbs, &plain, false)?;
    let given = FitOptions {
        keypoints: Some(scan.keypoints),
        ..FitOptions::default()
    };
    let fit_keypoints_ms = time(&phrit, &given, false)?;
    let r = result.ok_or("no PHRIT fit result")?;
    let keypoint_mm = r
        .keypoints
        .iter()
        .zip(&scan.keypoints)
        .map(|(a, b)| a.distance(*b) as f64)
        .sum::<f64>()
        / 21.0
        * 1e3;
    // One step of each surface, at the fit's pose.
    let canonical = model
        .canonical(template, resolution)
        .map_err(|e| e.to_string())?;
    let reverse = DiffSurface::phrit_fast(&model.weights, &canonical, &template.rest);
    let autodiff = DiffSurface::phrit(framework.0, framework.1, &canonical, &template.rest);
    let skel = Skeleton::new(r.keypoints, crate::hand::Hand::Right).map_err(|e| e.to_string())?;
    let feats = Features::of(&template.rest, &skel);
    let gamma = r.gamma.clone().unwrap_or_else(|| model.weights.mean_code());
    let dv = vec![Vec3::new(0.3, -0.2, 0.1); reverse.vertices()];
    let step = |s: &DiffSurface, n: usize| {
        median_ms(n, || {
            let f = s.forward(&feats, &gamma);
            std::hint::black_box(s.backward(&feats, f, &dv));
        })
    };
    let step_reverse_ms = step(&reverse, 20);
    let step_framework_ms = step(&autodiff, 5);
    Ok(FitBench {
        scan: scan.meta.id.clone(),
        points: scan.points.len(),
        fit_phrit_ms,
        fit_lbs_ms,
        fit_keypoints_ms,
        fit_phrit_keypoint_mm: keypoint_mm,
        fit_phrit_scan_to_model: r.terms.scan_to_model as f64,
        step_reverse_ms,
        step_framework_ms,
        step_speedup: step_framework_ms / step_reverse_ms,
        runs: runs.max(1),
    })
}

/// Median ms per frame of timeline playback on `engine`: a clip keyed every 10 frames,
/// sampled at fractional frames, each pose interpolated, skinned by the engine and turned
/// into the render mesh.
fn playback_ms(engine: &Engine, template: &Template, gamma: &[f32], n: usize) -> f64 {
    use crate::studio::Timeline;
    let frames = crate::motion::synthetic::synthetic_frames(&template.rest, 2, 121);
    let mut t = Timeline::new(frames[0], frames.len(), 30.0);
    for f in (0..frames.len()).step_by(10) {
        t.set_key(f, frames[f]);
    }
    let view = crate::model::uv::transfer_uvs(template, &engine.canonical().mesh);
    let hand = template.rest.hand();
    let mut at = 0.0f32;
    median_ms(n, || {
        at = (at + 1.37) % 120.0;
        let Some(k) = t.pose_at(at) else { return };
        let Ok(s) = Skeleton::new(k, hand) else {
            return;
        };
        if let Ok(p) = engine.pose(&s, gamma) {
            std::hint::black_box(view.render(&p.positions, &p.normals, hand));
        }
    })
}

/// Times `phrit animate`'s morph export of a synthetic clip of `frames` frames on `engine`
/// (into a temporary folder, removed after): `(ms, bytes)`.
fn animate_ms(engine: Engine, template: &Template, gamma: &[f32], frames: usize) -> (f64, u64) {
    use crate::animate::{Clip, Target};
    let view = crate::model::uv::transfer_uvs(template, &engine.canonical().mesh);
    let posing =
        crate::posing::Posing::with_engine(crate::engine::RenderEngine { engine, view }, template);
    let keypoints = crate::motion::synthetic::synthetic_frames(&template.rest, 1, frames);
    let times: Vec<f32> = (0..frames).map(|f| f as f32 / 30.0).collect();
    let clip = Clip::new(template.rest.hand(), &keypoints, &times).expect("the synthetic clip");
    let dir = tempfile::tempdir().expect("a temporary folder");
    let path = dir.path().join("bench.glb");
    let start = Instant::now();
    let summary = crate::animate::export(
        &path,
        Target::Morph { binary: true },
        &clip,
        &posing,
        gamma,
        &|_| {},
    )
    .expect("the morph export");
    (start.elapsed().as_secs_f64() * 1e3, summary.bytes)
}

/// Median wall time of `f` over `n` runs (after one warm-up run), in ms.
pub fn median_ms(n: usize, mut f: impl FnMut()) -> f64 {
    f();
    median(
        (0..n.max(1))
            .map(|_| {
                let s = Instant::now();
                f();
                s.elapsed().as_secs_f64() * 1e3
            })
            .collect(),
    )
}

/// The GEMM probe: the engine's own kernel and shape run on every core, [`matmul_t`] on
/// blocks of `[256 × k]·[k × k]` with k = the DeformNets' width, as many blocks as cores × 64.
struct GemmProbe {
    k: usize,
    a: Vec<f32>,
    b: Vec<f32>,
    jobs: usize,
}

impl GemmProbe {
    fn new(width: usize) -> GemmProbe {
        let m = crate::engine::kernel::BLOCK;
        let k = width.max(8);
        GemmProbe {
            k,
            a: (0..m * k).map(|i| (i % 17) as f32 * 0.01).collect(),
            b: (0..k * k).map(|i| (i % 13) as f32 * 0.01).collect(),
            jobs: rayon::current_num_threads() * 64,
        }
    }

    /// One timed run: GFLOP/s.
    fn sample(&self) -> f64 {
        use rayon::prelude::*;
        let (m, k) = (crate::engine::kernel::BLOCK, self.k);
        let s = Instant::now();
        (0..self.jobs).into_par_iter().for_each_init(
            || vec![0.0f32; m * k],
            |c, _| matmul_t(m, k, k, &self.a, &self.b, c),
        );
        let secs = s.elapsed().as_secs_f64();
        2.0 * (m * k * k * self.jobs) as f64 / secs / 1e9
    }
}

/// The median of `v` (NaN when empty).
pub fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Engine frames interleaved with GEMM probes and the framework's frames, so that the rates
/// whose ratios are reported see the same machine (it is shared: its speed drifts by tens of
/// percent within minutes). Rounds of one probe and `ROUND` engine frames run until there are
/// at least `frames` engine frames and the rounds have taken half a second; one framework
/// frame follows every few rounds, spread evenly over the rounds the warm-up's timings
/// predict (more rounds run until all `framework_frames` have). Returns the median ms per
/// engine frame, the median probe GFLOP/s and the median ms per framework frame (NaN when
/// `framework_frames` is 0).
fn interleaved(
    probe: &GemmProbe,
    (frames, framework_frames): (usize, usize),
    mut engine: impl FnMut(),
    mut framework: impl FnMut(),
) -> (f64, f64, f64) {
    const ROUND: usize = 4;
    const SECONDS: f64 = 0.5;
    let ms = |s: Instant| s.elapsed().as_secs_f64() * 1e3;
    // Warm-up, then one engine frame and one probe timed to predict the rounds.
    engine();
    probe.sample();
    if framework_frames > 0 {
        framework();
    }
    let s = Instant::now();
    engine();
    let engine_ms = ms(s);
    let s = Instant::now();
    probe.sample();
    let round_ms = ROUND as f64 * engine_ms + ms(s);
    let rounds = frames
        .max(1)
        .div_ceil(ROUND)
        .max((SECONDS * 1e3 / round_ms.max(1e-3)).ceil() as usize);
    let every = (rounds / framework_frames.max(1)).max(1);
    let (mut times, mut rates, mut slow) = (Vec::new(), Vec::new(), Vec::new());
    let mut fast_seconds = 0.0;
    let mut round = 0;
    while times.len() < frames.max(1) || fast_seconds < SECONDS || slow.len() < framework_frames {
        let start = Instant::now();
        rates.push(probe.sample());
        for _ in 0..ROUND {
            let s = Instant::now();
            engine();
            times.push(ms(s));
        }
        fast_seconds += start.elapsed().as_secs_f64();
        if round % every == every / 2 && slow.len() < framework_frames {
            let s = Instant::now();
            framework();
            slow.push(ms(s));
        }
        round += 1;
    }
    (median(times), median(rates), median(slow))
}

/// [`interleaved`] without framework frames: the median ms per engine frame and the median
/// probe GFLOP/s.
fn frames_and_gemm(probe: &GemmProbe, frames: usize, frame: impl FnMut()) -> (f64, f64) {
    let (ms, gflops, _) = interleaved(probe, (frames, 0), frame, || {});
    (ms, gflops)
}

/// Two skeletons the frames alternate between.
fn bench_poses(template: &Template) -> [Skeleton; 2] {
    [NamedPose::Fist, NamedPose::Spread].map(|p| {
        Skeleton::new(p.keypoints(&template.rest), template.rest.hand())
            .expect("preset poses are valid skeletons")
    })
}

/// Runs the benchmark. `framework` is the same model in burn, for its forward pass.
pub fn run(
    weights: &Weights,
    framework: &Phrit,
    template: &Template,
    opts: &BenchOptions,
    fitting: Option<FitInputs>,
) -> Vec<BenchRow> {
    let cpu = cpu_model();
    if opts.print_machine {
        eprintln!("bench machine: {}", machine_line());
    }
    let fit_bench = fitting.and_then(|f| {
        fit(f.model, (f.framework, f.device), template, f.runs)
            .map_err(|e| tracing::warn!("fit bench: {e}"))
            .ok()
    });
    let device = burn::tensor::Device::flex();
    let poses = bench_poses(template);
    let gamma = weights.mean_code();
    let width = weights
        .deform
        .first()
        .and_then(|s| s.first())
        .map_or(96, |m| m.width());
    let probe = GemmProbe::new(width);
    let mut extracted = None;
    let extract_256_ms = median_ms(2, || {
        extracted = Some(extract_canonical(weights, template, 256));
    });
    let engine_for = |r: usize| {
        let c = if r == 256 {
            extracted.clone().expect("extracted above")
        } else {
            extract_canonical(weights, template, r)
        };
        Engine::new(weights.clone(), &template.rest, c).expect("a consistent model")
    };
    let drag = engine_for(opts.drag_resolution);
    let mut k = 0;
    let (drag_lod_ms, _) = frames_and_gemm(&probe, opts.frames, || {
        k += 1;
        std::hint::black_box(drag.pose(&poses[k % 2], &gamma).ok());
    });
    let mut resolutions = opts.resolutions.clone();
    if !resolutions.contains(&opts.default_resolution) {
        resolutions.push(opts.default_resolution);
    }
    resolutions.sort_unstable();
    resolutions
        .into_iter()
        .map(|r| {
            let e = engine_for(r);
            let c = e.canonical();
            let (mut k, mut j) = (0, 0);
            let (phrit_ms, gflops_machine, framework_ms) = interleaved(
                &probe,
                (opts.frames, opts.framework_frames.max(1)),
                || {
                    k += 1;
                    std::hint::black_box(e.pose(&poses[k % 2], &gamma).ok());
                },
                || {
                    j += 1;
                    let p = crate::model::infer::pose(
                        framework,
                        template,
                        c,
                        &poses[j % 2],
                        &gamma,
                        &device,
                    );
                    std::hint::black_box(crate::geometry::vertex_normals(&p, &c.mesh.triangles));
                },
            );
            let (gpu_ms, gpu_adapter) = gpu_frame_ms(&e, &poses, &gamma, opts.frames);
            let lbs_ms = median_ms(opts.frames, || {
                k += 1;
                let tr = crate::lbs::part_transforms(&template.rest, &poses[k % 2]);
                let p: Vec<Vec3> = crate::lbs::blend(&c.mesh.positions, &c.weights, &tr);
                std::hint::black_box(crate::geometry::vertex_normals(&p, &c.mesh.triangles));
            });
            let gflops_needed = e.flops_per_frame() as f64 / 1e9;
            let animate_frames = if r == opts.default_resolution {
                opts.animate_frames
            } else {
                0
            };
            let animate = (animate_frames > 0)
                .then(|| animate_ms(engine_for(r), template, &gamma, animate_frames));
            let playback = (r == opts.default_resolution).then(|| {
                (
                    playback_ms(&drag, template, &gamma, opts.frames),
                    playback_ms(&e, template, &gamma, opts.frames),
                )
            });
            BenchRow {
                resolution: r,
                default: r == opts.default_resolution,
                vertices: c.mesh.positions.len(),
                pairs: e.pairs(),
                cpu: cpu.clone(),
                gemm_simd: gemm_simd().to_string(),
                activation_simd: format!("{:?}", crate::engine::act::isa()),
                phrit_ms,
                gpu_ms,
                gpu_adapter,
                framework_ms,
                lbs_ms,
                gflops_machine,
                gflops_needed,
                gemm_fraction: gflops_needed / (phrit_ms * 1e-3) / gflops_machine,
                drag_lod_ms,
                drag_lod_vertices: drag.canonical().mesh.positions.len(),
                extract_256_ms,
                speedup_vs_framework: framework_ms / phrit_ms,
                animate_frames,
                animate_ms: animate.map(|a| a.0),
                animate_1000_ms: animate.filter(|_| animate_frames == 1000).map(|a| a.0),
                animate_vs_engine: animate.map(|a| a.0 / (animate_frames as f64 * phrit_ms)),
                animate_bytes: animate.map(|a| a.1),
                playback_drag_ms: playback.map(|p| p.0),
                playback_full_ms: playback.map(|p| p.1),
                fit: (r == opts.default_resolution)
                    .then(|| fit_bench.clone())
                    .flatten(),
            }
        })
        .collect()
}

/// Median ms per frame of the wgpu compute path (with readback), and its adapter.
#[cfg(feature = "gpu")]
fn gpu_frame_ms(
    e: &Engine,
    poses: &[Skeleton; 2],
    gamma: &[f32],
    frames: usize,
) -> (Option<f64>, Option<String>) {
    let Some(g) = crate::engine::gpu::GpuEngine::new(e) else {
        return (None, None);
    };
    let mut k = 0;
    let ms = median_ms(frames, || {
        k += 1;
        std::hint::black_box(g.pose_positions(e, &poses[k % 2], gamma).ok());
    });
    (Some(ms), Some(g.adapter.clone()))
}

#[cfg(not(feature = "gpu"))]
fn gpu_frame_ms(
    _: &Engine,
    _: &[Skeleton; 2],
    _: &[f32],
    _: usize,
) -> (Option<f64>, Option<String>) {
    (None, None)
}

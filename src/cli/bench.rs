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
    /// Time the detector instead, on the photos (PNG, JPEG) of this folder (for example
    /// tests/data/detector), per photo, per hand and by stage.
    #[arg(long, value_name = "DIR")]
    pub detector: Option<PathBuf>,
    /// With --detector: MediaPipe's Python package (in this interpreter) timed on the same
    /// photos, its rounds interleaved with phrit's, for the ratio.
    #[arg(long, value_name = "PYTHON", requires = "detector")]
    pub mediapipe: Option<PathBuf>,
    /// With --detector: `phrit track`'s pipeline (tracking, fits, clean-up) on this video's
    /// frames, decoded first.
    #[arg(long, value_name = "VIDEO", requires = "detector")]
    pub video: Option<PathBuf>,
    /// With --detector: rounds over the photos.
    #[arg(long, default_value_t = 5, value_name = "N")]
    pub rounds: usize,
    /// Measure `phrit personalise` instead: personal models of synthetic hands beyond the
    /// training distribution, scored in the scanned pose, in poses not scanned, from one scan
    /// and from two, with the time each took (docs/model.md).
    #[arg(long, conflicts_with = "detector")]
    pub personal: bool,
    /// With --personal: how far beyond the training distribution the hands are.
    #[arg(
        long,
        default_value_t = 1.0,
        value_name = "AMOUNT",
        requires = "personal"
    )]
    pub beyond: f32,
    /// With --personal: how many hands.
    #[arg(long, default_value_t = 3, value_name = "N", requires = "personal")]
    pub hands: usize,
    /// With --personal: scanner noise of the scans personalised from (mm along the normal;
    /// the scores are against the clean scans).
    #[arg(long, default_value_t = 0.0, value_name = "MM", requires = "personal")]
    pub noise_mm: f32,
    /// With --personal: occlusion holes per scan personalised from.
    #[arg(long, default_value_t = 0, value_name = "N", requires = "personal")]
    pub holes: usize,
    /// With --personal: also render the first hand (plain fit and personal model in the
    /// scanned pose and in a new one, coloured by distance to the scan) to this PNG.
    #[arg(long, value_name = "PNG", requires = "personal")]
    pub figure: Option<PathBuf>,
    /// With --personal: personalise from one side of each scan (the scanned pose seen from
    /// the palm, the second scan's from the back).
    #[arg(long, requires = "personal")]
    pub one_sided: bool,
    /// With --personal: more poses scanned in neither scan (named poses of the synthetic
    /// set, comma-separated) at which the one-scan and two-scan models are also compared.
    #[arg(
        long,
        value_name = "POSE,...",
        value_delimiter = ',',
        requires = "personal"
    )]
    pub other_poses: Vec<String>,
}

/// What `phrit bench --detector` measured.
#[derive(Debug, serde::Serialize)]
struct SeeingReport {
    machine: String,
    detector: phrit::bench::seeing::DetectorBench,
    mediapipe: Option<MediapipeTiming>,
    track: Option<phrit::bench::seeing::TrackBench>,
    video: Option<String>,
}

/// MediaPipe's timings on the same photos, and phrit's over them.
#[derive(Debug, serde::Serialize)]
struct MediapipeTiming {
    version: String,
    photo_ms: f64,
    hand_ms: f64,
    hands: usize,
    photo_ratio: f64,
    hand_ratio: f64,
}

/// MediaPipe's side of the interleaved rounds: the Python process, waiting for "round".
struct Mediapipe {
    child: std::process::Child,
    input: std::process::ChildStdin,
    output: std::io::Lines<std::io::BufReader<std::process::ChildStdout>>,
    version: String,
    ms: Vec<f64>,
    hands: usize,
}

impl Mediapipe {
    /// Starts `python` on the photos and waits until it has warmed up.
    fn start(python: &std::path::Path, photos: &[PathBuf]) -> Result<Mediapipe> {
        use std::io::BufRead;
        let script =
            std::env::temp_dir().join(format!("phrit-mediapipe-{}.py", std::process::id()));
        std::fs::write(&script, include_str!("mediapipe_rounds.py"))?;
        let mut child = std::process::Command::new(python)
            .arg(&script)
            .args(photos)
            .stdin(std::process::Stdio::piped())
            .stdout(std::process::Stdio::piped())
            .spawn()
            .with_context(|| format!("{}: cannot run", python.display()))?;
        let (Some(input), Some(out)) = (child.stdin.take(), child.stdout.take()) else {
            anyhow::bail!("{}: no pipes", python.display());
        };
        let mut output = std::io::BufReader::new(out).lines();
        let first = output.next().transpose()?.unwrap_or_default();
        let _ = std::fs::remove_file(&script);
        let ready: serde_json::Value = serde_json::from_str(&first).with_context(|| {
            format!(
                "{}: MediaPipe did not start (is mediapipe 0.10 installed there?)",
                python.display()
            )
        })?;
        Ok(Mediapipe {
            child,
            input,
            output,
            version: ready["ready"].as_str().unwrap_or("?").to_string(),
            ms: Vec::new(),
            hands: 0,
        })
    }

    /// One timed round over the photos.
    fn round(&mut self) -> Result<()> {
        use std::io::Write;
        writeln!(self.input, "round")?;
        self.input.flush()?;
        let line = self.output.next().transpose()?.unwrap_or_default();
        let v: serde_json::Value =
            serde_json::from_str(&line).context("MediaPipe's round did not answer")?;
        let ms = v["ms"].as_array().context("MediaPipe's round: no times")?;
        self.ms.extend(ms.iter().filter_map(|m| m.as_f64()));
        self.hands = v["hands"].as_u64().unwrap_or(0) as usize;
        Ok(())
    }
}

impl Drop for Mediapipe {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Runs `phrit bench --detector DIR`.
fn run_detector(a: &BenchArgs, dir: &std::path::Path) -> Result<()> {
    let paths = super::detect::photos_in(dir)?;
    let photos = paths
        .iter()
        .map(|p| phrit::files::read_image(p))
        .collect::<Result<Vec<_>, _>>()?;
    let detector = phrit::detector::Detector::new(Default::default())?;
    let mut mediapipe = a
        .mediapipe
        .as_deref()
        .map(|py| Mediapipe::start(py, &paths))
        .transpose()?;
    let mut failed = None;
    let detector_bench = phrit::bench::seeing::detector(&detector, &photos, a.rounds, |_| {
        if let Some(m) = mediapipe.as_mut()
            && failed.is_none()
            && let Err(e) = m.round()
        {
            failed = Some(e);
        }
    });
    if let Some(e) = failed {
        return Err(e);
    }
    let mediapipe = mediapipe.map(|m| {
        let photo_ms = phrit::bench::median(m.ms.clone());
        let hand_ms = m.ms.iter().sum::<f64>() / (a.rounds.max(1) * m.hands.max(1)) as f64;
        MediapipeTiming {
            version: m.version.clone(),
            photo_ms,
            hand_ms,
            hands: m.hands,
            photo_ratio: detector_bench.photo_ms / photo_ms,
            hand_ratio: detector_bench.hand_ms / hand_ms,
        }
    });
    let track = match &a.video {
        Some(v) => {
            let mut reader = phrit::files::VideoReader::open(v)?;
            let mut frames = Vec::new();
            while let Some((f, _)) = reader.next_frame()? {
                frames.push(f);
            }
            let t = Template::bundled()?;
            let bench = phrit::bench::seeing::track(
                &detector,
                &t.rest,
                &frames,
                reader.fps as f32,
                Default::default(),
            )
            .with_context(|| format!("{}: the track pipeline failed", v.display()))?;
            Some(bench)
        }
        None => None,
    };
    let report = SeeingReport {
        machine: phrit::bench::machine_line(),
        detector: detector_bench,
        mediapipe,
        track,
        video: a.video.as_ref().map(|v| v.display().to_string()),
    };
    if emit(a, &report)? {
        return Ok(());
    }
    let d = &report.detector;
    println!("{}", report.machine);
    println!(
        "detector: {} photos, {} hands, {} rounds, {} threads: {:.1} ms a photo (median), {:.1} ms \
         a hand (mean); palm stage {:.1} ms, landmark stage {:.1} ms a hand",
        d.photos, d.hands, d.rounds, d.threads, d.photo_ms, d.hand_ms, d.palm_ms, d.landmark_ms
    );
    if let Some(m) = &report.mediapipe {
        println!(
            "MediaPipe {} (Python, the same photos, interleaved): {:.1} ms a photo, {:.1} ms a \
             hand ({} hands); phrit / MediaPipe: {:.2}× a photo, {:.2}× a hand",
            m.version, m.photo_ms, m.hand_ms, m.hands, m.photo_ratio, m.hand_ratio
        );
    }
    if let (Some(t), Some(v)) = (&report.track, &report.video) {
        println!(
            "track ({v}, {} frames of {}×{}, {} hands): {:.1} ms a frame = {:.1} frames/s \
             (detection {:.1}, fits {:.1}, one shape {:.1}, clean-up {:.2} ms a frame)",
            t.frames,
            t.size.0,
            t.size.1,
            t.hands,
            t.total_ms,
            t.fps,
            t.detect_ms,
            t.fit_ms,
            t.shape_ms,
            t.clean_ms
        );
    }
    Ok(())
}

/// `phrit bench --personal`.
fn run_personal(a: &BenchArgs) -> Result<()> {
    if !(a.beyond.is_finite() && (0.0..=3.0).contains(&a.beyond)) || a.hands == 0 {
        anyhow::bail!("--beyond must be from 0 to 3 and --hands at least 1");
    }
    if !(a.noise_mm.is_finite() && a.noise_mm >= 0.0) {
        anyhow::bail!("--noise-mm must be a non-negative number");
    }
    let model = phrit::engine::LoadedModel::open(model_dir(a.model.as_deref()))?;
    let opts = phrit::bench::personal::PersonalBenchOptions {
        beyond: a.beyond,
        hands: a.hands,
        noise_mm: a.noise_mm,
        holes: a.holes,
        one_sided: a.one_sided,
        other_poses: a.other_poses.clone(),
        figure_size: a.figure.as_ref().map(|_| 320),
        ..Default::default()
    };
    let quiet = a.json;
    let report = phrit::bench::personal::run(&model, &opts, &mut |line| {
        if !quiet {
            eprintln!("{line}…");
        }
    })
    .map_err(anyhow::Error::msg)?;
    if let (Some(path), Some(img)) = (&a.figure, &report.figure) {
        let mut bytes = Vec::new();
        img.write_to(
            &mut std::io::Cursor::new(&mut bytes),
            image::ImageFormat::Png,
        )?;
        export::write_atomic(path, &bytes)
            .with_context(|| format!("{}: cannot write", path.display()))?;
    }
    if emit(a, &report)? {
        return Ok(());
    }
    println!("{}", report.machine);
    let [pa, pb, pc] = &report.poses;
    println!(
        "hands beyond the training set by {}, scanned {}with {} mm noise and {} holes; V2S fit→scan / scan→fit (mm, against the clean whole scans); scanned {pa}, new poses {pb} and {pc}",
        report.beyond,
        if report.one_sided {
            "from one side (A the palm, B the back) "
        } else {
            ""
        },
        report.noise_mm,
        report.holes
    );
    let cell = |s: &phrit::personal::Scores| {
        format!("{:.2} / {:.2}", s.v2s_fit_to_scan_mm, s.v2s_scan_to_fit_mm)
    };
    println!(
        "| hand | {pa}: plain fit | {pa}: personal | {pb}: plain γ | {pb}: personal | {pc}: plain γ | {pc}: one scan | {pc}: two scans | seconds (1 scan, 2 scans) |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    let row = |label: &str, s: &phrit::bench::personal::PoseScores, one: f32, two: f32| {
        println!(
            "| {label} | {} | {} | {} | {} | {} | {} | {} | {one:.1}, {two:.1} |",
            cell(&s.plain_a),
            cell(&s.personal_a),
            cell(&s.plain_b),
            cell(&s.personal_b),
            cell(&s.plain_c),
            cell(&s.one_scan_c),
            cell(&s.two_scans_c),
        );
    };
    for r in &report.rows {
        row(
            &r.identity.to_string(),
            &r.scores,
            r.one_scan_seconds,
            r.two_scans_seconds,
        );
    }
    let m = &report.mean;
    row("mean", &m.scores, m.one_scan_seconds, m.two_scans_seconds);
    println!(
        "the model on its own training identities at {pb}: {}; personal at {pb} / that: {:.2}×",
        cell(&report.training_b),
        m.personal_b_over_training_b
    );
    if !m.others.is_empty() {
        println!(
            "| more poses scanned in neither (means) | one scan ({pa}) | two scans ({pa}, {pb}) |"
        );
        println!("|---|---|---|");
        for o in &m.others {
            println!(
                "| {} | {} | {} |",
                o.pose,
                cell(&o.one_scan),
                cell(&o.two_scans)
            );
        }
    }
    Ok(())
}

/// Runs `phrit bench`.
pub(super) fn run(a: &BenchArgs) -> Result<()> {
    if let Some(dir) = &a.detector {
        return run_detector(a, dir);
    }
    if a.personal {
        return run_personal(a);
    }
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
    if !emit(a, &rows)? {
        print_table(&rows);
    }
    Ok(())
}

/// Writes the report's JSON to `--out` (when given) and prints it with `--json`; true when
/// it was printed (no table then).
fn emit(a: &BenchArgs, report: &impl serde::Serialize) -> Result<bool> {
    let text = serde_json::to_string_pretty(report)?;
    if let Some(out) = &a.out {
        export::write_atomic(out, text.as_bytes())
            .with_context(|| format!("{}: cannot write", out.display()))?;
    }
    if a.json {
        println!("{text}");
    }
    Ok(a.json)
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

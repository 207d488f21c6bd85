//! `phrit data`: synthetic and real scan datasets: generate, list, show, export a scan, the
//! accuracy floor, and the ground-truth-against-model figure.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::{Args, Subcommand};
use glam::Vec3;
use phrit::data::disk::{DiskDataset, write_synthetic};
use phrit::data::stats::dataset_stats;
use phrit::data::synth::{SynthConfig, Synthesizer};
use phrit::data::{ScanSource, ply};
use phrit::export::{self, ExportMesh};
use phrit::geometry::bvh::Bvh;
use phrit::render::{Paint, View, grid, render};
use phrit::template::RenderMesh;
use phrit::{Hand, KeypointOrder, Skeleton, Template, lbs, mesh, pose_file};

/// The `data` subcommands.
#[derive(Debug, Subcommand)]
pub enum DataCommand {
    /// Generate a synthetic scan set.
    Synth(SynthArgs),
    /// List the scans of a dataset.
    List(ListArgs),
    /// Export a scan's ground-truth mesh (and its keypoints) for a look.
    Show(ShowArgs),
    /// Write a scan's point cloud with normals and part labels as PLY.
    ExportScan(ExportScanArgs),
    /// Report the dataset's accuracy floor: LBS error against the ground truth and the
    /// template's distance from the canonical ground truth.
    Stats(StatsArgs),
    /// Render a scan's ground truth next to the LBS baseline and their difference (PNG); with
    /// `--model`, also the PHRIT reconstruction, its difference, the canonical mesh and the
    /// reconstruction textured through dense correspondence.
    Render(DataRenderArgs),
}

/// Options of `phrit data synth`.
#[derive(Debug, Args)]
pub struct SynthArgs {
    /// Output folder.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Number of identities (about 31:9 train:test).
    #[arg(long, default_value_t = 40)]
    pub identities: usize,
    /// Number of poses (neutral, ten named poses, then random ones).
    #[arg(long, default_value_t = 60)]
    pub poses: usize,
    /// Random seed; the same seed gives byte-identical output.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Surface points per scan.
    #[arg(long, default_value_t = 100_000)]
    pub points: usize,
    /// Scanner noise along the normals, standard deviation in mm.
    #[arg(long, default_value_t = 0.0)]
    pub noise_mm: f32,
    /// Occlusion holes per scan.
    #[arg(long, default_value_t = 0)]
    pub holes: usize,
    /// Loop subdivision levels of the template (3: about 74k vertices).
    #[arg(long, default_value_t = 3)]
    pub levels: usize,
    /// Keep every scan in the hand's own frame instead of a random placement.
    #[arg(long)]
    pub no_placement: bool,
    /// Push the identities this far beyond the training distribution (0: within it; 1: thicker
    /// or thinner, longer or shorter fingers past the ranges, fuller pads, bumps and creases):
    /// hands for testing `phrit personalise`.
    #[arg(long, default_value_t = 0.0, value_name = "AMOUNT")]
    pub beyond: f32,
}

/// Options of `phrit data list`.
#[derive(Debug, Args)]
pub struct ListArgs {
    /// Dataset folder.
    pub dir: PathBuf,
    /// Print JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// Options of `phrit data show`.
#[derive(Debug, Args)]
pub struct ShowArgs {
    /// Dataset folder.
    pub dir: PathBuf,
    /// Scan id (see `phrit data list`).
    pub scan: String,
    /// Output mesh (.glb, .gltf or .obj).
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Also write the scan's keypoints as a pose file.
    #[arg(long, value_name = "FILE")]
    pub keypoints_out: Option<PathBuf>,
}

/// Options of `phrit data export-scan`.
#[derive(Debug, Args)]
pub struct ExportScanArgs {
    /// Dataset folder.
    pub dir: PathBuf,
    /// Scan id.
    pub scan: String,
    /// Output PLY.
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
}

/// Options of `phrit data stats`.
#[derive(Debug, Args)]
pub struct StatsArgs {
    /// Dataset folder.
    #[arg(long, value_name = "DIR")]
    pub data: PathBuf,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
    /// Measure at most this many scans (evenly spread).
    #[arg(long)]
    pub max_scans: Option<usize>,
}

/// Options of `phrit data render`.
#[derive(Debug, Args)]
pub struct DataRenderArgs {
    /// Dataset folder.
    pub dir: PathBuf,
    /// Scan id.
    pub scan: String,
    /// Output PNG.
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Size of each panel in pixels.
    #[arg(long, default_value_t = 400)]
    pub size: u32,
    /// Add the PHRIT panels, from this model: a folder written by `phrit train`, or
    /// `bundled` (left out: LBS panels only; see MODEL in `phrit --help`).
    #[arg(long, value_name = "MODEL_DIR")]
    pub model: Option<PathBuf>,
    /// Texture for the textured panel (PNG/JPEG; a UV checker when absent).
    #[arg(long, value_name = "FILE")]
    pub texture: Option<PathBuf>,
    /// Marching-cubes resolution of the canonical mesh.
    #[arg(long, default_value_t = 128)]
    pub resolution: usize,
    /// Adam steps fitting γ on the identity's neutral scan (0: the mean code).
    #[arg(long, default_value_t = 30)]
    pub fit_steps: usize,
}

/// Runs a `data` subcommand.
pub(super) fn run(cmd: DataCommand) -> Result<()> {
    match cmd {
        DataCommand::Synth(a) => synth(&a),
        DataCommand::List(a) => list(&a),
        DataCommand::Show(a) => show(&a),
        DataCommand::ExportScan(a) => {
            let (ds, i) = open_scan(&a.dir, &a.scan)?;
            let s = ds.load(i)?;
            ply::write_file(
                &a.out,
                &ply::encode_points(&s.points, &s.normals, &s.labels),
            )?;
            Ok(())
        }
        DataCommand::Stats(a) => stats(&a),
        DataCommand::Render(a) => data_render(&a),
    }
}

/// `phrit data synth`.
fn synth(a: &SynthArgs) -> Result<()> {
    if a.identities == 0 || a.poses == 0 {
        bail!("--identities and --poses must be at least 1");
    }
    if !(a.noise_mm.is_finite() && a.noise_mm >= 0.0) {
        bail!("--noise-mm must be a non-negative number");
    }
    if !(a.beyond.is_finite() && (0.0..=3.0).contains(&a.beyond)) {
        bail!("--beyond must be a number from 0 to 3");
    }
    if a.levels > 4 {
        bail!("--levels above 4 would need gigabytes per scan");
    }
    let config = SynthConfig {
        identities: a.identities,
        poses: a.poses,
        seed: a.seed,
        points: a.points,
        levels: a.levels,
        noise_mm: a.noise_mm,
        holes: a.holes,
        random_placement: !a.no_placement,
        beyond: a.beyond,
    };
    let start = std::time::Instant::now();
    let synth = Synthesizer::new(config, Template::bundled()?)?;
    let bar = indicatif::ProgressBar::new(synth.metas().len() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} scans, {elapsed} (eta {eta})",
        )
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let index = write_synthetic(&synth, &a.out, &|| bar.inc(1))?;
    bar.finish_and_clear();
    eprintln!(
        "wrote {} scans of {} identities to {} in {:.1} s",
        index.scans.len(),
        a.identities,
        a.out.display(),
        start.elapsed().as_secs_f32()
    );
    Ok(())
}

/// `phrit data list`.
fn list(a: &ListArgs) -> Result<()> {
    let ds = DiskDataset::open(&a.dir)?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(ds.metas())?);
        return Ok(());
    }
    println!(
        "{:<12} {:<6} {:>8} {:>5} {:<14} flexed",
        "id", "split", "identity", "pose", "pose name"
    );
    for m in ds.metas() {
        println!(
            "{:<12} {:<6} {:>8} {:>5} {:<14} {}",
            m.id,
            m.split.name(),
            m.identity,
            m.pose,
            m.pose_name,
            if m.flexed { "yes" } else { "no" }
        );
    }
    Ok(())
}

/// `phrit data show`.
fn show(a: &ShowArgs) -> Result<()> {
    let (ds, i) = open_scan(&a.dir, &a.scan)?;
    let s = ds.load(i)?;
    let Some(gt) = &s.mesh else {
        bail!(
            "{}: scan {} has no ground-truth mesh",
            a.dir.display(),
            a.scan
        );
    };
    let m = RenderMesh {
        normals: gt.vertex_normals(),
        positions: gt.positions.clone(),
        uvs: Vec::new(),
        triangles: gt.triangles.clone(),
    };
    if let Some(k) = &a.keypoints_out {
        pose_file::write(
            k,
            &s.keypoints,
            Hand::Right,
            KeypointOrder::Mediapipe,
            pose_file::Units::M,
        )
        .with_context(|| format!("{}: cannot write", k.display()))?;
    }
    export::export(
        &a.out,
        &ExportMesh {
            mesh: &m,
            skin: None,
            texture: None,
        },
    )?;
    Ok(())
}

/// `phrit data stats`.
fn stats(a: &StatsArgs) -> Result<()> {
    let ds = DiskDataset::open(&a.data)?;
    let t = Template::bundled()?;
    let canonical = ds.canonical()?.with_context(|| {
        format!(
            "{}: the dataset has no canonical ground truth",
            a.data.display()
        )
    })?;
    let stats = dataset_stats(&t, &ds, &canonical, a.max_scans)?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&stats)?);
        return Ok(());
    }
    println!("scans measured            {}", stats.scans);
    println!("flexed scans              {}", stats.flexed_scans);
    println!(
        "LBS V2S, flexed poses     {:.3} mm",
        stats.lbs_v2s_mm_flexed
    );
    println!("LBS V2S, all poses        {:.3} mm", stats.lbs_v2s_mm_all);
    println!(
        "LBS V2S, neutral poses    {:.3} mm",
        stats.lbs_v2s_mm_neutral
    );
    println!(
        "template V2S, canonical   {:.3} mm",
        stats.template_v2s_mm_canonical
    );
    println!("fewest points in a scan   {}", stats.min_points);
    Ok(())
}

/// `phrit data render`: two rows (back and palm views) of panels, written as one PNG.
fn data_render(a: &DataRenderArgs) -> Result<()> {
    let (ds, i) = open_scan(&a.dir, &a.scan)?;
    let s = ds.load(i)?;
    let Some(gt) = &s.mesh else {
        bail!(
            "{}: scan {} has no ground-truth mesh",
            a.dir.display(),
            a.scan
        );
    };
    let t = Template::bundled()?;
    let skel = Skeleton::new(s.keypoints, Hand::Right)?;
    let lbs_mesh = mesh::geometry_view(&t, &lbs::pose_geometry(&t, &skel), Hand::Right);
    let distances = |m: &phrit::geometry::TriMesh| -> Vec<f32> {
        let bvh = Bvh::new(m.clone());
        gt.positions.iter().map(|&p| bvh.distance(p)).collect()
    };
    let lbs_dist = distances(&lbs_mesh);
    let texture = match &a.texture {
        Some(path) => image::open(path)
            .with_context(|| format!("{}: not a readable image", path.display()))?
            .to_rgb8(),
        None => phrit::render::uv_checker(512),
    };
    let phrit_panels = match &a.model {
        Some(m) => {
            let p = phrit_reconstruction(m, &t, &ds, i, &skel, (a.resolution, a.fit_steps))?;
            let dist = distances(&p.posed);
            Some((p, dist))
        }
        None => None,
    };
    let views_of = |palm: glam::Mat3| {
        [
            View {
                forward: -palm.y_axis,
                up: palm.z_axis,
            },
            View {
                forward: palm.y_axis,
                up: palm.z_axis,
            },
        ]
    };
    let views = views_of(skel.palm_rotation());
    let rest_views = views_of(t.rest.palm_rotation());
    let frame: Vec<Vec3> = gt.positions.clone();
    let size = a.size;
    let (skin, lbs_blue, phrit_green) = ([222, 184, 160], [170, 190, 220], [176, 214, 170]);
    let rows: Vec<_> = (0..2)
        .map(|r| {
            let v = views[r];
            let mut row = vec![
                render(gt, Paint::Solid(skin), v, size, Some(&frame)),
                render(&lbs_mesh, Paint::Solid(lbs_blue), v, size, Some(&frame)),
                render(gt, Paint::Heat(&lbs_dist, 0.004), v, size, Some(&frame)),
            ];
            if let Some((p, dist)) = &phrit_panels {
                row.extend([
                    render(&p.posed, Paint::Solid(phrit_green), v, size, Some(&frame)),
                    render(gt, Paint::Heat(dist, 0.004), v, size, Some(&frame)),
                    render(
                        &p.textured,
                        Paint::Texture(&p.uvs, &texture),
                        v,
                        size,
                        Some(&frame),
                    ),
                    render(&p.canonical, Paint::Solid(skin), rest_views[r], size, None),
                ]);
            }
            row
        })
        .collect();
    if let Some((p, dist)) = &phrit_panels {
        let mean = |d: &[f32]| d.iter().sum::<f32>() / d.len().max(1) as f32 * 1e3;
        eprintln!(
            "{}: mean ground-truth vertex to surface: LBS {:.3} mm, PHRIT {:.3} mm ({})",
            a.scan,
            mean(&lbs_dist),
            mean(dist),
            p.code
        );
    }
    let img = grid(&rows);
    let bytes = super::render_out::png_bytes(&img)?;
    export::write_atomic(&a.out, &bytes)
        .with_context(|| format!("{}: cannot write", a.out.display()))?;
    Ok(())
}

/// The dataset in `dir` and the index of scan `scan` in it.
fn open_scan(dir: &Path, scan: &str) -> Result<(DiskDataset, usize)> {
    let ds = DiskDataset::open(dir)?;
    let i = ds.find(scan).with_context(|| {
        format!(
            "{}: no scan {scan:?} (see `phrit data list`)",
            dir.display()
        )
    })?;
    Ok((ds, i))
}

/// The PHRIT panels of `phrit data render`.
struct PhritPanels {
    /// The reconstruction on the scan's keypoints.
    posed: phrit::geometry::TriMesh,
    /// The same with the canonical mesh's UV seams (render vertices).
    textured: phrit::geometry::TriMesh,
    /// UVs of `textured`'s vertices.
    uvs: Vec<glam::Vec2>,
    /// The canonical mesh in the rest pose.
    canonical: phrit::geometry::TriMesh,
    /// Which shape code was used.
    code: String,
}

/// Reconstructs scan `i` with the model in `model_dir` (`bundled` for the bundled model) at
/// `resolution`: γ fitted in `fit_steps` steps on the identity's neutral scan (as in `phrit
/// eval` setting (b)), or the mean code.
fn phrit_reconstruction(
    model_dir: &Path,
    t: &Template,
    ds: &DiskDataset,
    i: usize,
    skel: &Skeleton,
    (resolution, fit_steps): (usize, usize),
) -> Result<PhritPanels> {
    use phrit::model::infer::{Canonical, pose};
    let device = burn::tensor::Device::flex().autodiff();
    let folder = phrit::engine::ModelFolder::open(super::args::model_dir(Some(model_dir)))?;
    let dir = folder.path();
    let (m, _, _) = phrit::train::load_model(dir, &device)?;
    if !(8..=512).contains(&resolution) {
        bail!("--resolution {resolution} is outside 8..=512");
    }
    let canonical = Canonical::extract(&m, t, resolution, &device);
    if canonical.mesh.triangles.is_empty() {
        bail!(
            "{}: the model's canonical surface is empty at resolution {resolution}",
            model_dir.display()
        );
    }
    let identity = ds.metas()[i].identity;
    let neutral = ds
        .metas()
        .iter()
        .position(|mm| mm.identity == identity && mm.pose == 0);
    let (gamma, code) = match neutral {
        Some(n) if fit_steps > 0 => (
            phrit::eval::fit_gamma(&m, t, &ds.load(n)?, fit_steps, &device),
            format!("γ fitted on {} in {fit_steps} steps", ds.metas()[n].id),
        ),
        _ => (phrit::eval::mean_code(&m), "mean γ".to_string()),
    };
    let positions = pose(&m, t, &canonical, skel, &gamma, &device);
    let uv = phrit::model::uv::transfer_uvs(t, &canonical.mesh);
    let textured = phrit::geometry::TriMesh {
        positions: uv.source.iter().map(|&k| positions[k as usize]).collect(),
        triangles: uv.triangles.clone(),
    };
    Ok(PhritPanels {
        posed: phrit::geometry::TriMesh {
            positions,
            triangles: canonical.mesh.triangles.clone(),
        },
        textured,
        uvs: uv.uvs,
        canonical: canonical.mesh,
        code,
    })
}

//! The `phrit data` commands.

use std::path::Path;

use anyhow::{Context, Result, bail};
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

use super::{DataCommand, TrainArgs};

/// Runs a `data` subcommand.
pub fn run(cmd: DataCommand) -> Result<()> {
    match cmd {
        DataCommand::Synth {
            out,
            identities,
            poses,
            seed,
            points,
            noise_mm,
            holes,
            levels,
            no_placement,
        } => {
            if identities == 0 || poses == 0 {
                bail!("--identities and --poses must be at least 1");
            }
            if !(noise_mm.is_finite() && noise_mm >= 0.0) {
                bail!("--noise-mm must be a non-negative number");
            }
            if levels > 4 {
                bail!("--levels above 4 would need gigabytes per scan");
            }
            let config = SynthConfig {
                identities,
                poses,
                seed,
                points,
                levels,
                noise_mm,
                holes,
                random_placement: !no_placement,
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
            let index = write_synthetic(&synth, &out, &|| bar.inc(1))?;
            bar.finish_and_clear();
            eprintln!(
                "wrote {} scans of {} identities to {} in {:.1} s",
                index.scans.len(),
                identities,
                out.display(),
                start.elapsed().as_secs_f32()
            );
            Ok(())
        }
        DataCommand::List { dir, json } => {
            let ds = DiskDataset::open(&dir)?;
            if json {
                println!("{}", serde_json::to_string_pretty(ds.metas())?);
            } else {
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
            }
            Ok(())
        }
        DataCommand::Show {
            dir,
            scan,
            out,
            keypoints_out,
        } => {
            let (ds, i) = open_scan(&dir, &scan)?;
            let s = ds.load(i)?;
            let Some(gt) = &s.mesh else {
                bail!("{}: scan {scan} has no ground-truth mesh", dir.display());
            };
            let m = RenderMesh {
                normals: gt.vertex_normals(),
                positions: gt.positions.clone(),
                uvs: Vec::new(),
                triangles: gt.triangles.clone(),
            };
            if let Some(k) = keypoints_out {
                pose_file::write(
                    &k,
                    &s.keypoints,
                    Hand::Right,
                    KeypointOrder::Mediapipe,
                    pose_file::Units::M,
                )
                .with_context(|| format!("{}: cannot write", k.display()))?;
            }
            export::export(
                &out,
                &ExportMesh {
                    mesh: &m,
                    skin: None,
                    texture: None,
                },
            )?;
            Ok(())
        }
        DataCommand::ExportScan { dir, scan, out } => {
            let (ds, i) = open_scan(&dir, &scan)?;
            let s = ds.load(i)?;
            ply::write_file(&out, &ply::encode_points(&s.points, &s.normals, &s.labels))?;
            Ok(())
        }
        DataCommand::Stats {
            data,
            json,
            max_scans,
        } => {
            let ds = DiskDataset::open(&data)?;
            let t = Template::bundled()?;
            let canonical = ds.canonical()?.with_context(|| {
                format!(
                    "{}: the dataset has no canonical ground truth",
                    data.display()
                )
            })?;
            let stats = dataset_stats(&t, &ds, &canonical, max_scans)?;
            if json {
                println!("{}", serde_json::to_string_pretty(&stats)?);
            } else {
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
            }
            Ok(())
        }
        DataCommand::Render {
            dir,
            scan,
            out,
            size,
            model,
            texture,
            resolution,
            fit_steps,
        } => {
            let (ds, i) = open_scan(&dir, &scan)?;
            let s = ds.load(i)?;
            let Some(gt) = &s.mesh else {
                bail!("{}: scan {scan} has no ground-truth mesh", dir.display());
            };
            let t = Template::bundled()?;
            let skel = Skeleton::new(s.keypoints, Hand::Right)?;
            let lbs_mesh = mesh::geometry_view(&t, &lbs::pose_geometry(&t, &skel), Hand::Right);
            let distances = |m: &phrit::geometry::TriMesh| -> Vec<f32> {
                let bvh = Bvh::new(m.clone());
                gt.positions.iter().map(|&p| bvh.distance(p)).collect()
            };
            let lbs_dist = distances(&lbs_mesh);
            let texture = match &texture {
                Some(path) => image::open(path)
                    .with_context(|| format!("{}: not a readable image", path.display()))?
                    .to_rgb8(),
                None => phrit::render::uv_checker(512),
            };
            let phrit_panels = match &model {
                Some(m) => {
                    let p = phrit_reconstruction(m, &t, &ds, i, &skel, resolution, fit_steps)?;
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
                    "{scan}: mean ground-truth vertex to surface: LBS {:.3} mm, PHRIT {:.3} mm ({})",
                    mean(&lbs_dist),
                    mean(dist),
                    p.code
                );
            }
            let img = grid(&rows);
            let mut bytes = Vec::new();
            img.write_to(
                &mut std::io::Cursor::new(&mut bytes),
                image::ImageFormat::Png,
            )?;
            export::write_atomic(&out, &bytes)
                .with_context(|| format!("{}: cannot write", out.display()))?;
            Ok(())
        }
    }
}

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

/// `phrit train`.
pub fn train(args: &TrainArgs) -> Result<()> {
    let TrainArgs {
        data,
        out,
        steps,
        resume,
        checkpoint_every,
        no_norm_loss,
        no_skip,
        dense_mano,
        dense_mano_mean,
        lbs_registration,
    } = args;
    let (steps, resume, checkpoint_every) = (*steps, *resume, *checkpoint_every);
    use phrit::train::{TrainConfig, TrainState};
    let ds = DiskDataset::open(data)?.with_meshes(false);
    let out = out.as_path();
    let identities = {
        let mut ids: Vec<usize> = ds
            .metas()
            .iter()
            .filter(|m| m.split == phrit::data::Split::Train)
            .map(|m| m.identity)
            .collect();
        ids.sort_unstable();
        ids.dedup();
        ids.len()
    };
    let config_path = out.join("config.json");
    let mut config = if resume && config_path.exists() {
        serde_json::from_slice::<TrainConfig>(&std::fs::read(&config_path)?)
            .with_context(|| format!("{}: not a training config", config_path.display()))?
    } else {
        let mut c = TrainConfig::new(identities, steps);
        let mut model = c.model_config()?;
        model.no_skip = *no_skip;
        c.model = serde_json::to_value(&model)?;
        let mut w = c.loss_weights()?;
        if *no_norm_loss {
            w.norm = 0.0;
        }
        c.weights = serde_json::to_value(&w)?;
        if *dense_mano || *dense_mano_mean {
            c.sizes.dense_upsample = 10;
            c.sizes.dense_mean = *dense_mano_mean;
        }
        c.lbs_registration = *lbs_registration;
        c.checkpoint_every = checkpoint_every.max(1);
        c
    };
    config.steps = steps;
    let bar = indicatif::ProgressBar::new(steps as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} {elapsed}<{eta} {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let state: TrainState =
        phrit::train::train(&ds, out, &config, resume, None, &mut |step, v| {
            bar.set_position(step as u64);
            bar.set_message(format!(
            "total {:.4} sdf {:.5} norm {:.3} cyc {:.5} mano {:.5} regu {:.3} off {:.3} igr {:.3}",
            v.total, v.sdf, v.norm, v.cycle, v.mano, v.regu, v.off_surface, v.igr
        ));
        })?;
    bar.finish();
    eprintln!("trained to step {} into {}", state.step, out.display());
    Ok(())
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

/// Reconstructs scan `i` with the model in `model_dir` (`bundled` for the bundled model): γ
/// fitted on the identity's neutral scan (as in `phrit eval` setting (b)), or the mean code.
fn phrit_reconstruction(
    model_dir: &Path,
    t: &Template,
    ds: &DiskDataset,
    i: usize,
    skel: &Skeleton,
    resolution: usize,
    fit_steps: usize,
) -> Result<PhritPanels> {
    use phrit::model::infer::{Canonical, pose};
    let device = burn::tensor::Device::flex().autodiff();
    let folder = phrit::engine::ModelFolder::open(super::common::model_dir(Some(model_dir)))?;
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

//! The commands' implementations.

use std::path::Path;

use anyhow::{Context, Result, bail};
use phrit::export::{self, ExportMesh, Texture};
use phrit::pose_file::{self, Units};
use phrit::skeleton::kinematics::NamedPose;
use phrit::skeleton::topology::{BONES, KEYPOINT_NAMES, NUM_BONES, PART_NAMES, bone_name};
use phrit::skeleton::{NUM_PARTS, Skeleton};
use phrit::{Hand, Template, lbs};
use serde_json::json;

use super::common::{
    JOINT_CONVENTION, ShapeChoice, joint_angles_json, load_template, model_dir, pose_with_model,
    preset_skeleton, read_skeleton, read_skeletons,
};
use super::{Cli, Command, StudioArgs};

/// Runs one parsed command line.
pub fn run(cli: Cli) -> Result<()> {
    let command = cli
        .command
        .unwrap_or(Command::Studio(StudioArgs::default()));
    match command {
        Command::Studio(args) => studio(args),
        Command::Template {
            out,
            hand,
            order,
            units,
            preset,
            template,
        } => {
            let t = load_template(&template)?;
            let kp = match preset {
                Some(name) => preset_skeleton(&t, &name)?.keypoints().to_owned(),
                None => *t.rest.keypoints(),
            };
            let kp = kp.map(|p| hand.mirror_point(p));
            let units = match units.as_str() {
                "cm" => Units::Cm,
                "mm" => Units::Mm,
                _ => Units::M,
            };
            pose_file::write(&out, &kp, hand, order, units)
                .with_context(|| format!("{}: cannot write", out.display()))?;
            Ok(())
        }
        Command::Skeleton {
            keypoints,
            hand,
            out,
            angles,
            input,
        } => {
            let skel = read_skeleton(&keypoints, hand, &input)?;
            let mut value = skeleton_json(&skel);
            if angles {
                value["joint_convention"] = JOINT_CONVENTION.into();
                value["joints"] = joint_angles_json(&skel);
            }
            let text = serde_json::to_string_pretty(&value)?;
            if let Some(out) = out {
                export::write_atomic(&out, format!("{text}\n").as_bytes())
                    .with_context(|| format!("{}: cannot write", out.display()))?;
            }
            println!("{text}");
            Ok(())
        }
        Command::Pose {
            keypoints,
            preset,
            out,
            hand,
            lbs,
            model,
            identity,
            shape_code,
            resolution,
            template_resolution,
            gpu,
            skinned,
            texture,
            template,
            input,
        } => {
            if export::Format::from_path(&out).is_none() {
                bail!(
                    "{}: unknown output format (use .glb, .gltf or .obj)",
                    out.display()
                );
            }
            let t = load_template(&template)?;
            let skels = match (keypoints, preset) {
                (Some(k), _) => read_skeletons(&k, hand, &input, true)?,
                (None, Some(name)) => {
                    let s = preset_skeleton(&t, &name)?;
                    let hand = hand.unwrap_or(Hand::Right);
                    vec![Skeleton::new(
                        s.keypoints().map(|p| hand.mirror_point(p)),
                        hand,
                    )?]
                }
                (None, None) => bail!("give --keypoints FILE or --preset NAME"),
            };
            let texture = texture.as_deref().map(Texture::from_file).transpose()?;
            let mut posed = Vec::with_capacity(skels.len());
            for skel in &skels {
                posed.push(if lbs {
                    (
                        lbs::pose(&t, skel),
                        skinned.then(|| export::skin_for(&t, skel)),
                    )
                } else {
                    let code = ShapeChoice {
                        identity,
                        file: shape_code.clone(),
                        code: None,
                    };
                    let resolution = (!template_resolution).then_some(resolution);
                    pose_with_model(model.as_deref(), &t, skel, code, resolution, skinned, gpu)?
                });
            }
            let exports: Vec<(ExportMesh, Hand)> = posed
                .iter()
                .zip(&skels)
                .map(|((mesh, skin), s)| {
                    (
                        ExportMesh {
                            mesh,
                            skin: skin.as_ref(),
                            texture: texture.as_ref(),
                        },
                        s.hand(),
                    )
                })
                .collect();
            export::export_hands(&out, &exports)?;
            if exports.len() > 1 {
                eprintln!(
                    "wrote {}: both hands ({})",
                    out.display(),
                    exports
                        .iter()
                        .map(|(_, h)| format!("{h} hand"))
                        .collect::<Vec<_>>()
                        .join(", ")
                );
            }
            Ok(())
        }
        Command::Render(args) => super::render::run(args),
        Command::Data { command } => super::data::run(command),
        Command::Bench {
            model,
            resolutions,
            frames,
            animate_frames,
            fit_runs,
            json,
            out,
        } => bench(
            model.as_deref(),
            resolutions,
            (frames, animate_frames, fit_runs),
            json,
            out.as_deref(),
        ),
        Command::Train(args) => super::data::train(&args),
        Command::Eval {
            model,
            data,
            split,
            resolution,
            fit_steps,
            max_scans,
            json,
        } => {
            let split: phrit::data::Split = split.parse().map_err(anyhow::Error::msg)?;
            let device = burn::tensor::Device::flex().autodiff();
            let folder = phrit::engine::ModelFolder::open(model_dir(model.as_deref()))?;
            let (m, _, _) = phrit::train::load_model(folder.path(), &device)?;
            let ds = phrit::data::disk::DiskDataset::open(&data)?;
            let t = Template::bundled()?;
            let report = phrit::eval::evaluate(
                &m, &t, &ds, split, resolution, fit_steps, max_scans, &device,
            )?;
            if json {
                println!("{}", serde_json::to_string_pretty(&report)?);
            } else {
                for (name, methods) in [
                    ("(a) skeleton only", &report.skeleton_only),
                    ("(b) fitted shape", &report.fitted_shape),
                ] {
                    println!("{name}: {} scans", methods.phrit.scans);
                    println!(
                        "  method  IoU    CD-L1(mm)  NC     V2V r→s  V2S r→s  V2V s→r  V2S s→r"
                    );
                    for (label, s) in [("PHRIT", &methods.phrit), ("LBS", &methods.lbs)] {
                        println!(
                            "  {label:<6}  {:.3}  {:>9.3}  {:.3}  {:>7.3}  {:>7.3}  {:>7.3}  {:>7.3}",
                            s.iou,
                            s.chamfer_l1_mm,
                            s.normal_consistency,
                            s.v2v_recon_to_scan_mm,
                            s.v2s_recon_to_scan_mm,
                            s.v2v_scan_to_recon_mm,
                            s.v2s_scan_to_recon_mm
                        );
                    }
                }
            }
            Ok(())
        }
        Command::Fit(args) => super::fit::fit(args),
        Command::EvalFit2d {
            views,
            noise_px,
            seed,
            json,
        } => super::fit2d::eval_fit2d(views, noise_px, seed, json),
        Command::EvalFitDepth {
            scans,
            noise_mm,
            seed,
            model,
            iterations,
            fit_resolution,
            resolution,
            save,
            json,
        } => super::depth::eval_fit_depth(super::depth::EvalDepthArgs {
            scans,
            noise_mm,
            seed,
            model: model.as_deref(),
            iterations,
            fit_resolution,
            resolution,
            save: save.as_deref(),
            json,
        }),
        Command::EvalFit {
            data,
            model,
            split,
            max_scans,
            scans,
            iterations,
            fit_resolution,
            resolution,
            cloud,
            trim,
            figure,
            given_keypoints,
            json,
        } => super::fit::eval_fit(super::fit::EvalFitArgs {
            data: data.as_deref(),
            model: model.as_deref(),
            split: &split,
            max_scans,
            scans: &scans,
            iterations,
            fit_resolution,
            resolution,
            cloud: cloud.parse().map_err(anyhow::Error::msg)?,
            trim,
            figure: figure.as_deref(),
            given_keypoints,
            json,
        }),
        Command::Presets => {
            for p in NamedPose::ALL {
                println!("{}", p.name());
            }
            Ok(())
        }
        Command::Formats { json } => super::convert::list_formats(json),
        Command::Convert {
            input,
            out,
            to,
            hand,
            read,
        } => super::convert::convert(&input, &out, to, hand, &read),
        Command::Sequence { command } => super::sequence::run(command),
        Command::Animate(args) => super::animate::run(&args),
    }
}

fn skeleton_json(s: &Skeleton) -> serde_json::Value {
    let v = |p: glam::Vec3| [p.x, p.y, p.z];
    let features = s.bone_features();
    let parts: Vec<_> = (0..NUM_PARTS)
        .map(|p| {
            let w = s.world_from_lcs(p);
            json!({
                "part": p,
                "name": PART_NAMES[p],
                "origin": v(w.translation.into()),
                "x_axis": v(w.matrix3.x_axis.into()),
                "y_axis": v(w.matrix3.y_axis.into()),
                "z_axis": v(w.matrix3.z_axis.into()),
                "theta": s.theta(p),
                "local_lengths": features.local[p],
            })
        })
        .collect();
    let lengths = s.bone_lengths();
    let bones: Vec<_> = (0..NUM_BONES)
        .map(|b| {
            let a = s.bone_angles(b);
            json!({
                "name": bone_name(b),
                "from": KEYPOINT_NAMES[BONES[b].0],
                "to": KEYPOINT_NAMES[BONES[b].1],
                "length": lengths[b],
                "flexion": a.flexion,
                "abduction": a.abduction,
            })
        })
        .collect();
    json!({
        "hand": s.hand().name(),
        "units": "m",
        "angles": "radians",
        "frames": "world_from_lcs: columns are the LCS axes in world space",
        "parts": parts,
        "bones": bones,
        "spread": s.spread(),
        "arch": s.arch(),
        "bone_lengths": lengths,
    })
}

/// `phrit bench`.
fn bench(
    model: Option<&Path>,
    resolutions: Vec<usize>,
    (frames, animate_frames, fit_runs): (usize, usize, usize),
    json: bool,
    out: Option<&Path>,
) -> Result<()> {
    let device = burn::tensor::Device::flex();
    let folder = phrit::engine::ModelFolder::open(model_dir(model))?;
    let dir = folder.path();
    let (framework, _, _) = phrit::train::load_model(dir, &device)?;
    let weights = phrit::engine::Weights::load(dir)?;
    let t = Template::bundled()?;
    let opts = phrit::bench::BenchOptions {
        resolutions,
        frames,
        animate_frames,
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
    if let Some(out) = out {
        export::write_atomic(out, text.as_bytes())
            .with_context(|| format!("{}: cannot write", out.display()))?;
    }
    if json {
        println!("{text}");
        return Ok(());
    }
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
    for r in &rows {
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
    Ok(())
}

#[cfg(feature = "gui")]
fn studio(a: StudioArgs) -> Result<()> {
    let screenshot = a.screenshot.clone();
    phrit::app::run(phrit::app::StudioOptions {
        keypoints: a.keypoints,
        preset: a.preset,
        model: model_dir(a.model.as_deref()).map(Path::to_path_buf),
        lbs: a.lbs,
        screenshot: a.screenshot,
        exit_after_screenshot: a.exit_after_screenshot,
        fit: a.fit,
        size: a.size,
        no_autosave: a.no_autosave,
        sequence: a.sequence,
        fit_photo: match (a.fit_photo, a.keypoints2d) {
            (Some(image), Some(keypoints)) => Some(phrit::fit::PhotoFiles {
                keypoints,
                camera: a.camera.clone(),
                image: Some(image),
                min_confidence: phrit::fit::inputs::DEFAULT_MIN_CONFIDENCE,
                ..Default::default()
            }),
            _ => None,
        },
        fit_depth: a
            .fit_depth
            .zip(a.camera)
            .map(|(depth, camera)| phrit::fit::DepthFiles {
                depth,
                camera,
                ..Default::default()
            }),
    })
    .map_err(anyhow::Error::msg)?;
    if let Some(p) = screenshot
        && a.exit_after_screenshot
        && !p.exists()
    {
        bail!("{}: the screenshot was not written", p.display());
    }
    Ok(())
}

#[cfg(not(feature = "gui"))]
fn studio(_: StudioArgs) -> Result<()> {
    bail!("this phrit was built without the studio (cargo feature \"gui\")")
}

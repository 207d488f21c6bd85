//! Helpers the commands share: templates, skeletons from pose files and presets, the model
//! named by `--model`, and posing with it.

use std::path::Path;

use anyhow::{Context, Result, bail};
use phrit::export;
use phrit::pose_file;
use phrit::skeleton::Skeleton;
use phrit::skeleton::kinematics::NamedPose;
use phrit::template::{ImportOptions, import_gltf};
use phrit::{Hand, Template};

use super::TemplateArgs;

/// The model folder `--model` names: `None` (the bundled model) when the flag is left out or
/// says `bundled`.
pub(super) fn model_dir(arg: Option<&Path>) -> Option<&Path> {
    arg.filter(|p| *p != Path::new("bundled"))
}

/// The template `--template` names, or the bundled one.
pub(super) fn load_template(args: &TemplateArgs) -> Result<Template> {
    Ok(match &args.template {
        Some(path) => import_gltf(
            path,
            &ImportOptions {
                hand: args.template_hand,
            },
        )?,
        None => Template::bundled()?,
    })
}

/// The named preset pose on the template's rest skeleton.
pub(super) fn preset_skeleton(t: &Template, name: &str) -> Result<Skeleton> {
    let preset = NamedPose::from_name(name).with_context(|| {
        let names: Vec<&str> = NamedPose::ALL.iter().map(|p| p.name()).collect();
        format!(
            "unknown preset {name:?} (expected one of {})",
            names.join(", ")
        )
    })?;
    Ok(preset.skeleton(&t.rest)?)
}

/// The skeleton of a pose file; `hand` overrides the file's.
pub(super) fn read_skeleton(path: &Path, hand: Option<Hand>) -> Result<Skeleton> {
    let file = pose_file::read(path)?;
    let hand = match (hand, file.hand) {
        (Some(h), Some(f)) if h != f => {
            tracing::warn!(
                "{}: the file says {f} hand; using --hand {h}",
                path.display()
            );
            h
        }
        (Some(h), _) => h,
        (None, f) => f.unwrap_or_default(),
    };
    Skeleton::new(file.keypoints, hand).with_context(|| format!("{}", path.display()))
}

/// Which shape code `phrit pose --model` uses.
pub(super) struct ShapeChoice {
    pub(super) identity: Option<usize>,
    pub(super) file: Option<std::path::PathBuf>,
    pub(super) code: Option<Vec<f32>>,
}

/// Poses with a PHRIT model (the bundled one, or a folder) through the fast engine.
/// `resolution: None` deforms the template mesh itself.
pub(super) fn pose_with_model(
    dir: Option<&Path>,
    t: &Template,
    skel: &Skeleton,
    choice: ShapeChoice,
    resolution: Option<usize>,
    skinned: bool,
    gpu: bool,
) -> Result<(phrit::template::RenderMesh, Option<export::ExportSkin>)> {
    use phrit::engine::{Engine, LoadedModel};
    use phrit::model::infer::Canonical;
    let model = LoadedModel::open(model_dir(dir))?;
    let latent = model.weights.latent();
    let gamma: Vec<f32> = match (choice.code, choice.file) {
        (Some(c), _) => c,
        (None, Some(f)) => {
            let text = std::fs::read_to_string(&f)
                .with_context(|| format!("{}: cannot read", f.display()))?;
            let v: Vec<f32> = serde_json::from_str(&text)
                .with_context(|| format!("{}: not a JSON array of numbers", f.display()))?;
            if v.len() != latent || v.iter().any(|x| !x.is_finite()) {
                bail!(
                    "{}: expected {latent} finite numbers, found {}",
                    f.display(),
                    v.len()
                );
            }
            v
        }
        (None, None) => model.gamma(choice.identity)?,
    };
    let canonical = match resolution {
        Some(r) => model.canonical(t, r)?,
        None => Canonical::template(t),
    };
    let engine = Engine::new(model.weights.clone(), &t.rest, canonical)?;
    let canonical = engine.canonical();
    let hand = skel.hand();
    let posed = if gpu {
        pose_on_gpu(&engine, skel, &gamma)?
    } else {
        engine.pose(skel, &gamma)?
    };
    // The render view: template UVs through the dense correspondence, seams split.
    let view = phrit::model::uv::transfer_uvs(t, &canonical.mesh);
    let mesh = phrit::studio::poser::render_view(&view, &posed.positions, &posed.normals, hand);
    let skin = skinned.then(|| {
        let weights: Vec<_> = view
            .source
            .iter()
            .map(|&g| canonical.weights[g as usize])
            .collect();
        export::skin_from_weights(&weights, skel)
    });
    Ok((mesh, skin))
}

/// The engine's frame on the GPU, or on the CPU with a warning when there is no adapter.
#[cfg(feature = "gui")]
pub(super) fn pose_on_gpu(
    engine: &phrit::engine::Engine,
    skel: &Skeleton,
    gamma: &[f32],
) -> Result<phrit::engine::Posed> {
    match phrit::engine::gpu::GpuEngine::new(engine) {
        Some(g) => {
            eprintln!("GPU engine: {}", g.adapter);
            let positions = g.pose_positions(engine, skel, gamma)?;
            let normals =
                phrit::geometry::vertex_normals(&positions, &engine.canonical().mesh.triangles);
            Ok(phrit::engine::Posed { positions, normals })
        }
        None => {
            tracing::warn!(
                "no GPU adapter found (or the model does not fit the shader); using the CPU engine"
            );
            Ok(engine.pose(skel, gamma)?)
        }
    }
}

#[cfg(not(feature = "gui"))]
pub(super) fn pose_on_gpu(
    engine: &phrit::engine::Engine,
    skel: &Skeleton,
    gamma: &[f32],
) -> Result<phrit::engine::Posed> {
    tracing::warn!(
        "this phrit was built without the GPU engine (cargo feature \"gui\"); using the CPU engine"
    );
    Ok(engine.pose(skel, gamma)?)
}

//! Helpers the commands share: templates, skeletons from pose files and presets, the model
//! named by `--model`, and posing with it.

use std::path::Path;

use anyhow::{Context, Result, bail};
use phrit::export;
use phrit::formats::{self, ReadOptions, Recording, Track};
use phrit::skeleton::Skeleton;
use phrit::skeleton::kinematics::NamedPose;
use phrit::skeleton::topology::{BONES, KEYPOINT_NAMES, NUM_BONES, bone_name};
use phrit::template::{ImportOptions, import_gltf};
use phrit::{Hand, Template};
use serde_json::json;

use phrit::motion::outliers::OutlierOptions;
use phrit::motion::{CleanOptions, OfflineOptions, OneEuroOptions, Smoothing};

use super::{KeypointArgs, ReadArgs, SmoothArgs, TemplateArgs};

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

impl KeypointArgs {
    /// The reader's options, with `hand` as the side for files that do not say.
    pub(super) fn options(&self, hand: Option<Hand>) -> ReadOptions {
        self.read.options(hand)
    }
}

impl ReadArgs {
    /// The reader's options, with `hand` as the side for files that do not say.
    pub(super) fn options(&self, hand: Option<Hand>) -> ReadOptions {
        ReadOptions {
            format: self.format,
            units: self.units,
            hand,
            mirrored_image: self.mirrored_image,
            min_confidence: self.min_confidence,
            select: self.select.clone(),
            ..ReadOptions::default()
        }
    }
}

impl SmoothArgs {
    /// The clean-up these flags ask for.
    pub(super) fn options(&self) -> CleanOptions {
        let smoothing = match self.smooth.as_str() {
            "none" => Smoothing::None,
            "one-euro" => Smoothing::OneEuro(OneEuroOptions {
                min_cutoff_hz: self.min_cutoff,
                beta: self.beta,
                ..OneEuroOptions::default()
            }),
            _ => Smoothing::Offline(OfflineOptions {
                sigma_s: self.sigma,
                ..OfflineOptions::default()
            }),
        };
        CleanOptions {
            outliers: (!self.keep_outliers).then(OutlierOptions::default),
            smoothing,
        }
    }
}

/// Reads a keypoint file in any format, printing what the reader assumed (units guessed,
/// labels swapped, gaps filled) as notes on stderr.
pub(super) fn read_recording(path: &Path, opts: &ReadOptions) -> Result<Recording> {
    let rec = formats::read(path, opts)?;
    for note in &rec.notes {
        eprintln!("note: {}: {note}", path.display());
    }
    Ok(rec)
}

/// The hand of `rec` that `hand` picks (the only one, or the named one of two) and the side
/// to treat it as (`hand` overrides the side a one-hand file declares, with a warning).
pub(super) fn pick_track<'a>(
    rec: &'a Recording,
    hand: Option<Hand>,
    path: &Path,
) -> Result<(&'a Track, Hand)> {
    let name = path.display();
    let track = match (rec.hands.as_slice(), hand) {
        ([], _) => bail!("{name}: the file holds no hand"),
        ([one], _) => one,
        (_, Some(h)) => rec
            .track(h)
            .with_context(|| format!("{name}: the file holds no {h} hand"))?,
        (_, None) => bail!("{name}: the file holds both hands; choose one with --hand left|right"),
    };
    let side = match hand {
        Some(h) if h != track.hand => {
            tracing::warn!(
                "{name}: the file says {} hand; using --hand {h}",
                track.hand
            );
            h
        }
        _ => track.hand,
    };
    Ok((track, side))
}

/// The skeleton of one frame of a keypoint file (any format); `hand` picks the hand of a
/// two-hand file, and overrides the side a one-hand file declares.
pub(super) fn read_skeleton(
    path: &Path,
    hand: Option<Hand>,
    args: &KeypointArgs,
) -> Result<Skeleton> {
    let mut s = read_skeletons(path, hand, args, false)?;
    Ok(s.remove(0))
}

/// The skeletons of one frame of a keypoint file: of both hands of a two-hand file when
/// `both` and `hand` is `None` (the right hand first), else of the
/// one hand [`pick_track`] picks.
pub(super) fn read_skeletons(
    path: &Path,
    hand: Option<Hand>,
    args: &KeypointArgs,
    both: bool,
) -> Result<Vec<Skeleton>> {
    let rec = read_recording(path, &args.options(hand))?;
    let name = path.display();
    let tracks: Vec<(&Track, Hand)> = if both && hand.is_none() && rec.hands.len() > 1 {
        let mut t: Vec<(&Track, Hand)> = rec.hands.iter().map(|t| (t, t.hand)).collect();
        t.sort_by_key(|(_, h)| *h != Hand::Right);
        t
    } else {
        vec![pick_track(&rec, hand, path)?]
    };
    let frame = args.frame.unwrap_or(0);
    let mut out = Vec::with_capacity(tracks.len());
    for (track, side) in tracks {
        let frames = track.frames.len();
        if frame >= frames {
            bail!("{name}: --frame {frame}: the file has {frames} frame(s)");
        }
        if frames > 1 && args.frame.is_none() && out.is_empty() {
            eprintln!(
                "note: {name}: a sequence of {frames} frames; using frame 0 (--frame N picks another)"
            );
        }
        let at = match (frames > 1, rec.hands.len() > 1) {
            (true, true) => format!("{name}, {side} hand, frame {frame}"),
            (true, false) => format!("{name}, frame {frame}"),
            (false, true) => format!("{name}, {side} hand"),
            (false, false) => name.to_string(),
        };
        out.push(Skeleton::new(track.frames[frame], side).with_context(|| at)?);
    }
    Ok(out)
}

/// Which shape code `phrit pose --model` uses.
pub(super) struct ShapeChoice {
    pub(super) identity: Option<usize>,
    pub(super) file: Option<std::path::PathBuf>,
    pub(super) code: Option<Vec<f32>>,
}

/// The shape code `choice` names for `model`: given, from a JSON file, a training identity's,
/// or the mean.
pub(super) fn shape_code(
    model: &phrit::engine::LoadedModel,
    choice: ShapeChoice,
) -> Result<Vec<f32>> {
    let latent = model.weights.latent();
    Ok(match (choice.code, choice.file) {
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
    })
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
    use phrit::engine::{LoadedModel, RenderEngine};
    let model = LoadedModel::open(model_dir(dir))?;
    let gamma = shape_code(&model, choice)?;
    let render = RenderEngine::new(&model, t, resolution)?;
    let posed = if gpu {
        pose_on_gpu(&render.engine, skel, &gamma)?
    } else {
        render.engine.pose(skel, &gamma)?
    };
    let mesh = render.render(&posed, skel.hand());
    let skin = skinned.then(|| render.skin(skel));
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

/// How `phrit skeleton --angles` and `phrit convert --to angles-csv` state joint angles.
pub(super) const JOINT_CONVENTION: &str = "per bone: flexion and abduction (radians) of the \
bone in its parent's frame (the previous bone, or the palm for the five palmar bones; z along \
the parent, y dorsal, x towards the palm for finger bones), and parent_from_bone as a unit \
quaternion [x, y, z, w] with w ≥ 0; hand space (a left hand as its mirror image)";

/// `phrit skeleton --angles`: per bone, the joint at its start, flexion and abduction in the
/// parent frame, and the rotation `parent_from_bone` as a quaternion.
pub(super) fn joint_angles_json(s: &Skeleton) -> serde_json::Value {
    let joints: Vec<_> = (0..NUM_BONES)
        .map(|b| {
            let a = s.bone_angles(b);
            let q = s.parent_from_bone(b);
            json!({
                "bone": bone_name(b),
                "joint": KEYPOINT_NAMES[BONES[b].0],
                "flexion": a.flexion,
                "abduction": a.abduction,
                "quaternion_xyzw": [q.x, q.y, q.z, q.w],
            })
        })
        .collect();
    serde_json::Value::Array(joints)
}

//! Helpers the commands share: templates and presets, skeletons and clips from keypoint files
//! (with the notes and warnings the user sees), and posing with a PHRIT model and its shape
//! code.

use std::path::Path;

use anyhow::{Context, Result, bail};
use phrit::engine::LoadedModel;
use phrit::export::ExportSkin;
use phrit::formats::{self, ReadOptions, Recording, Track};
use phrit::motion::{ClipOptions, DEFAULT_FPS, ReadClip, Timing};
use phrit::posing::Posing;
use phrit::skeleton::Skeleton;
use phrit::skeleton::kinematics::NamedPose;
use phrit::skeleton::topology::{BONES, KEYPOINT_NAMES, NUM_BONES, bone_name};
use phrit::template::{ImportOptions, RenderMesh, import_gltf};
use phrit::{Hand, Template};
use serde_json::json;

use super::args::{ReadArgs, Shaped, TemplateArgs, model_dir};

/// What a "no hand found" says to do (after the photo or video's name and the error).
pub(super) const BOX_HINT: &str =
    "a hand the palm detector misses can be given with --box X0,Y0,X1,Y1";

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

/// The named preset as a hand of side `hand` (default right; a left hand is the mirror
/// image).
pub(super) fn preset_hand(t: &Template, name: &str, hand: Option<Hand>) -> Result<Skeleton> {
    let s = preset_skeleton(t, name)?;
    let hand = hand.unwrap_or(Hand::Right);
    Ok(Skeleton::new(
        s.keypoints().map(|p| hand.mirror_point(p)),
        hand,
    )?)
}

/// Reads a keypoint file in any format, printing what the reader assumed (units guessed,
/// labels swapped, gaps filled) as notes on stderr.
pub(super) fn read_recording(path: &Path, opts: &ReadOptions) -> Result<Recording> {
    let rec = formats::read(path, opts)?;
    print_notes(path, &rec.notes);
    Ok(rec)
}

/// Prints the reader's notes about `path` on stderr.
pub(super) fn print_notes(path: &Path, notes: &[String]) {
    for note in notes {
        eprintln!("note: {}: {note}", path.display());
    }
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
            warn_relabelled(path, track.hand, h);
            h
        }
        _ => track.hand,
    };
    Ok((track, side))
}

/// The warning when `--hand` overrides the side a file declares.
fn warn_relabelled(path: &Path, declared: Hand, used: Hand) {
    tracing::warn!(
        "{}: the file says {declared} hand; using --hand {used}",
        path.display()
    );
}

/// The skeleton of one frame of a keypoint file (any format); `--hand` picks the hand of a
/// two-hand file, and overrides the side a one-hand file declares.
pub(super) fn read_skeleton(path: &Path, args: &ReadArgs) -> Result<Skeleton> {
    let mut s = read_skeletons(path, args, false)?;
    Ok(s.remove(0))
}

/// The hand's own skeletons whose proportions bind a photo's or a video's fit: `file`'s
/// (`--proportions`: a one-hand file's hand; of a two-hand file both hands when `both` and no
/// `hand` is named (the right first), else the side `hand`, default right), else the personal
/// model's in `model_dir` (`--model`, said in a note); none otherwise.
pub(super) fn hand_proportions(
    file: Option<&Path>,
    model_dir: Option<&Path>,
    hand: Option<Hand>,
    both: bool,
) -> Result<Vec<Skeleton>> {
    if let Some(path) = file {
        let read = || {
            let rec = read_recording(path, &ReadArgs::default().options())?;
            let two = rec.hands.len() > 1;
            let args = match hand {
                Some(h) if two => ReadArgs::for_hand(h),
                None if two && !both => ReadArgs::for_hand(Hand::Right),
                _ => ReadArgs::default(),
            };
            skeletons_of(&rec, path, &args, both)
        };
        return read().with_context(|| format!("--proportions {}", path.display()));
    }
    let Some(dir) = model_dir else {
        return Ok(Vec::new());
    };
    let skeleton = phrit::personal::proportions(dir)?;
    if skeleton.is_some() {
        eprintln!(
            "note: the hand's proportions are the personal model's ({}); --proportions FILE gives others",
            dir.display()
        );
    }
    Ok(skeleton.into_iter().collect())
}

/// The skeletons of one frame (`--frame`, default the first) of a keypoint file: of both
/// hands of a two-hand file when `both` and no `--hand` (the right hand first), else of the
/// one hand [`pick_track`] picks.
pub(super) fn read_skeletons(path: &Path, args: &ReadArgs, both: bool) -> Result<Vec<Skeleton>> {
    let rec = read_recording(path, &args.options())?;
    skeletons_of(&rec, path, args, both)
}

/// The skeletons [`read_skeletons`] picks from `rec`, read from `path`.
fn skeletons_of(
    rec: &Recording,
    path: &Path,
    args: &ReadArgs,
    both: bool,
) -> Result<Vec<Skeleton>> {
    let hand = args.hand();
    let name = path.display();
    let tracks: Vec<(&Track, Hand)> = if both && hand.is_none() && rec.hands.len() > 1 {
        let mut t: Vec<(&Track, Hand)> = rec.hands.iter().map(|t| (t, t.hand)).collect();
        t.sort_by_key(|(_, h)| *h != Hand::Right);
        t
    } else {
        vec![pick_track(rec, hand, path)?]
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

/// Reads a clip with [`phrit::motion::read_clip`] and tells the user what was assumed: the
/// reader's notes, a warning where `--hand` relabels the file's hand, and, for a clip of
/// several frames whose file gives no timing, that it runs at 30 fps (`fps_flag`: the command
/// takes `--fps N` to say otherwise).
pub(super) fn read_clip(path: &Path, opts: &ClipOptions, fps_flag: bool) -> Result<ReadClip> {
    let clip = phrit::motion::read_clip(path, opts)?;
    print_notes(path, &clip.notes);
    if let Some((declared, used)) = clip.relabelled {
        warn_relabelled(path, declared, used);
    }
    if clip.timing == Timing::Assumed && clip.recording.frame_count() > 1 {
        eprintln!(
            "note: {}: no frame rate in the file; using {DEFAULT_FPS} fps{}",
            path.display(),
            if fps_flag { " (--fps N sets one)" } else { "" }
        );
    }
    Ok(clip)
}

/// How [`Shaped::pose`] makes its meshes.
pub(super) struct PoseSettings {
    /// The canonical mesh's resolution; `None` deforms the template mesh itself.
    pub(super) resolution: Option<usize>,
    /// Also make the skin of a skinned glTF.
    pub(super) skinned: bool,
    /// Run the DeformNets on the GPU (falling back to the CPU, with a warning).
    pub(super) gpu: bool,
}

/// A posed hand as it is exported: its render mesh and, when asked, its skin.
pub(super) type PosedMesh = (RenderMesh, Option<ExportSkin>);

impl Shaped {
    /// The model in folder `dir` (`None` or `bundled`: the bundled one) with its mean shape
    /// code.
    pub(super) fn mean(dir: Option<&Path>) -> Result<Shaped> {
        let model = LoadedModel::open(model_dir(dir))?;
        let gamma = model.gamma(None)?;
        Ok(Shaped { model, gamma })
    }

    /// Poses each of `skels` through the fast engine (the canonical mesh extracted once).
    pub(super) fn pose(
        &self,
        t: &Template,
        skels: &[Skeleton],
        how: &PoseSettings,
    ) -> Result<Vec<PosedMesh>> {
        pose_phrit(&self.model, &self.gamma, t, skels, how)
    }
}

/// Poses each of `skels` with `model` and shape code `gamma` through the fast engine (the
/// canonical mesh extracted once).
pub(super) fn pose_phrit(
    model: &LoadedModel,
    gamma: &[f32],
    t: &Template,
    skels: &[Skeleton],
    how: &PoseSettings,
) -> Result<Vec<PosedMesh>> {
    let mut posing = Posing::phrit(model, t, how.resolution)?;
    if how.gpu {
        use_gpu(&mut posing);
    }
    skels
        .iter()
        .map(|skel| {
            let mesh = posing.pose(skel, gamma)?;
            Ok((mesh, how.skinned.then(|| posing.skin(skel))))
        })
        .collect()
}

/// Switches `posing` to the GPU, or warns and stays on the CPU when there is no adapter.
#[cfg(feature = "gpu")]
fn use_gpu(posing: &mut Posing) {
    match posing.set_gpu(true) {
        Ok(Some(adapter)) => eprintln!("GPU engine: {adapter}"),
        Ok(None) => {}
        Err(e) => tracing::warn!("{e}; using the CPU engine"),
    }
}

/// Warns that this build has no GPU engine and stays on the CPU.
#[cfg(not(feature = "gpu"))]
fn use_gpu(_: &mut Posing) {
    tracing::warn!(
        "this phrit was built without the GPU engine (cargo feature \"gpu\"); using the CPU engine"
    );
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

/// A progress bar over `len` items of `what` (`len` 0: a counter of unknown length).
pub(super) fn count_bar(len: u64, what: &str) -> indicatif::ProgressBar {
    let (bar, template) = if len == 0 {
        (
            indicatif::ProgressBar::new_spinner(),
            format!("{{spinner}} {{pos}} {what}, {{elapsed}}"),
        )
    } else {
        (
            indicatif::ProgressBar::new(len),
            format!("{{bar:40}} {{pos}}/{{len}} {what}, {{elapsed}} (eta {{eta}})"),
        )
    };
    bar.set_style(
        indicatif::ProgressStyle::with_template(&template)
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar
}

//! `phrit retarget`: a keypoint clip (or one pose) onto a character's own rigged hand: the
//! character's glTF/VRM written back with the animation added, and BVH with its bone names
//! (see docs/retarget.md).

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Args;
use phrit::animate::Clip;
use phrit::retarget::{self, HandChoice, RetargetOptions, Rig, SolveOptions};
use serde_json::json;

use super::args::{HandArg, ReadArgs, SmoothArgs};
use super::common::{preset_hand, read_clip, read_skeletons};

/// Options of `phrit retarget`.
#[derive(Debug, Args)]
pub struct RetargetArgs {
    /// The clip: a keypoint sequence in any format `phrit formats` lists.
    #[arg(long, value_name = "SEQ", required_unless_present_any = ["keypoints", "preset"])]
    pub sequence: Option<PathBuf>,
    /// One pose instead: a keypoint file (its --frame), written as a one-frame animation.
    #[arg(long, value_name = "FILE", conflicts_with = "sequence")]
    pub keypoints: Option<PathBuf>,
    /// One named preset pose instead (`phrit presets`).
    #[arg(long, value_name = "NAME", conflicts_with_all = ["sequence", "keypoints"])]
    pub preset: Option<String>,
    /// The character: a rigged .glb, .vrm or .gltf.
    #[arg(long, value_name = "CHARACTER")]
    pub rig: PathBuf,
    /// Output: the character's file with the animation added (.glb or .vrm for a binary rig,
    /// .gltf for a JSON one).
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Also write BVH with the rig's bone names.
    #[arg(long, value_name = "FILE")]
    pub bvh: Option<PathBuf>,
    /// How the rig's hand bones are found: `auto` (VRM humanoid, bone names, hierarchy) or a
    /// map file (JSON, see docs/retarget.md).
    #[arg(long, value_name = "auto|MAP.json", default_value = "auto")]
    pub map: String,
    /// Write the bone map that was used (found or given) as a map file, to check or edit.
    #[arg(long, value_name = "MAP.json")]
    pub write_map: Option<PathBuf>,
    /// Keep the rig's wrist still (by default it turns as the clip's palm turns from its first
    /// frame).
    #[arg(long)]
    pub no_wrist: bool,
    /// Clamp the joint angles into their typical ranges first.
    #[arg(long)]
    pub limits: bool,
    /// Follow the clip's bone directions only: do not move the thumb to keep a pinch's
    /// contact on the rig's proportions.
    #[arg(long)]
    pub no_contacts: bool,
    /// Frame rate (default: the file's, else 30); replaces the file's timestamps.
    #[arg(long, value_name = "N")]
    pub fps: Option<f32>,
    /// Print a JSON report (bones found, agreement, files).
    #[arg(long)]
    pub json: bool,
    /// How the clip is cleaned up.
    #[command(flatten)]
    pub smooth: SmoothArgs,
    /// How the keypoint file is read; --hand here picks the character's hands to drive.
    #[command(flatten)]
    pub read: ReadArgs,
}

/// Runs `phrit retarget`.
pub(super) fn run(a: &RetargetArgs) -> Result<()> {
    let start = Instant::now();
    if a.out.is_none() && a.bvh.is_none() && a.write_map.is_none() {
        bail!("nothing to write: give --out FILE, --bvh FILE or --write-map MAP.json");
    }
    let rig = Rig::open(&a.rig)?;
    if let Some(out) = &a.out {
        retarget::write::check_destination(&rig, &a.rig, out)?;
    }
    let map = if a.map == "auto" {
        retarget::map::find(&rig)?
    } else {
        let text = std::fs::read_to_string(&a.map).with_context(|| a.map.clone())?;
        retarget::map::from_map_file(&rig, &text, &a.map)?
    };
    if !a.json {
        for h in &map.hands {
            eprintln!(
                "{}: {} hand: wrist {}, fingers {} (found by {})",
                a.rig.display(),
                h.hand,
                rig.nodes[h.wrist].name,
                h.fingers
                    .iter()
                    .map(|c| rig.nodes[c[0]].name.as_str())
                    .collect::<Vec<_>>()
                    .join(", "),
                map.found_by
            );
        }
    }
    if let Some(path) = &a.write_map {
        let text = serde_json::to_string_pretty(&map.to_file(&rig))?;
        phrit::files::write_atomic(path, text.as_bytes())
            .with_context(|| path.display().to_string())?;
    }
    if a.out.is_none() && a.bvh.is_none() {
        return Ok(());
    }
    let clips = clips(a)?;
    let opts = RetargetOptions {
        hands: match a.read.hand {
            None => HandChoice::Auto,
            Some(HandArg::Both) => HandChoice::Both,
            Some(HandArg::One(h)) => HandChoice::One(h),
        },
        solve: SolveOptions {
            wrist: !a.no_wrist,
            limits: a.limits,
            contacts: !a.no_contacts,
        },
    };
    let result = retarget::retarget(&rig, &map, &clips, &opts)?;
    for n in &result.notes {
        eprintln!("note: {n}");
    }
    let frame_time = match result.times.as_slice() {
        [a, b, ..] => b - a,
        _ => 1.0 / a.fps.unwrap_or(phrit::motion::DEFAULT_FPS),
    };
    let files: Vec<String> = retarget::write::save(
        &rig,
        &map,
        &result,
        a.out.as_deref(),
        a.bvh.as_deref(),
        frame_time,
    )?
    .iter()
    .map(|p| p.display().to_string())
    .collect();
    let seconds = start.elapsed().as_secs_f64();
    if a.json {
        let hands: Vec<_> = result
            .hands
            .iter()
            .map(|d| {
                json!({
                    "hand": d.rig.bones.hand.name(),
                    "source": d.source.name(),
                    "wrist": rig.nodes[d.rig.bones.wrist].name,
                    "wrist_turns": !a.no_wrist,
                    "agreement": d.agreement,
                })
            })
            .collect();
        let value = json!({
            "rig": a.rig.display().to_string(),
            "found_by": map.found_by,
            "map": map.to_file(&rig),
            "frames": result.times.len(),
            "hands": hands,
            "clamped": result.clamped,
            "notes": result.notes,
            "files": files,
            "seconds": seconds,
        });
        println!("{}", serde_json::to_string_pretty(&value)?);
    } else {
        for d in &result.hands {
            println!(
                "{} hand: bone directions within {:.2}° median, {:.2}° worst of the clip's",
                d.rig.bones.hand, d.agreement.median_deg, d.agreement.worst_deg
            );
        }
        println!(
            "wrote {}: {} frames, {} bones, in {seconds:.1} s",
            files.join(", "),
            result.times.len(),
            result.tracks.len()
        );
    }
    Ok(())
}

/// The clip's hands: every hand of --sequence (read with both kept: --hand picks the rig's
/// hands, not the file's), or one pose.
fn clips(a: &RetargetArgs) -> Result<Vec<Clip>> {
    let mut read = a.read.clone();
    read.hand = None;
    if let Some(path) = &a.sequence {
        let mut opts = read.clip_options(
            "--frame picks one frame of a file; retarget --sequence uses every frame (use \
             --keypoints FILE --frame N for one)",
        )?;
        opts.fps = a.fps;
        opts.clean = Some(a.smooth.options());
        let clip = read_clip(path, &opts, true)?;
        let times = clip.times();
        return clip
            .recording
            .hands
            .iter()
            .map(|t| {
                Clip::new(t.hand, &t.frames, &times)
                    .with_context(|| format!("{}: the {} hand", path.display(), t.hand))
            })
            .collect();
    }
    let skels = match (&a.keypoints, &a.preset) {
        (Some(path), _) => read_skeletons(path, &read, true)?,
        (None, Some(name)) => vec![preset_hand(
            &phrit::Template::bundled()?,
            name,
            a.read.hand(),
        )?],
        (None, None) => bail!("give --sequence SEQ, --keypoints FILE or --preset NAME"),
    };
    skels
        .into_iter()
        .map(|s| Ok(Clip::new(s.hand(), &[*s.keypoints()], &[0.0])?))
        .collect()
}

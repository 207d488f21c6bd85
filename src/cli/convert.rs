//! `phrit convert`: read a keypoint file in any format, write phrit's own or another tool's
//! layout (or joint angles as CSV), to see exactly what was read.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;
use phrit::Skeleton;
use phrit::formats::{self, Format, Recording};
use phrit::skeleton::topology::{BONES, KEYPOINT_NAMES, NUM_BONES, bone_name};

use super::args::ReadArgs;
use super::common::{JOINT_CONVENTION, read_recording};

/// Options of `phrit convert`.
#[derive(Debug, Args)]
pub struct ConvertArgs {
    /// Input keypoints (a file, or a folder of per-frame files).
    #[arg(value_name = "IN")]
    pub input: PathBuf,
    /// Output file (.json; .npy/.npz for phrit arrays; an OpenPose sequence is a folder).
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Output: keypoints in a format, or `angles-csv` (joint angles per frame).
    #[arg(
        long,
        default_value = "phrit",
        value_name = "phrit|mediapipe|openpose|interhand|angles-csv"
    )]
    pub to: ConvertTo,
    /// How the keypoint file is read.
    #[command(flatten)]
    pub read: ReadArgs,
}

/// What `phrit convert --to` writes: keypoints in a format, or joint angles as CSV.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ConvertTo {
    /// Keypoints, in one of the writable formats.
    Keypoints(Format),
    /// Per frame, hand and joint: flexion, abduction and the quaternion (`phrit skeleton
    /// --angles`'s convention), one row each.
    AnglesCsv,
}

impl std::str::FromStr for ConvertTo {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "angles-csv" => Ok(ConvertTo::AnglesCsv),
            _ => s.parse().map(ConvertTo::Keypoints),
        }
    }
}

/// Runs `phrit convert`: one frame (`--frame`) or the whole clip, one hand (`--hand`) or all.
pub(super) fn run(a: &ConvertArgs) -> Result<()> {
    let (input, out, to, hand) = (a.input.as_path(), a.out.as_path(), a.to, a.read.hand());
    if let ConvertTo::Keypoints(f) = to
        && !f.info().writable
    {
        let names: Vec<&str> = Format::writable().map(Format::name).collect();
        bail!("--to {f}: phrit writes only {}", names.join(", "));
    }
    let mut rec = read_recording(input, &a.read.options())?;
    if let Some(h) = hand
        && rec.hands.len() > 1
    {
        rec.hands.retain(|t| t.hand == h);
    }
    if let Some(n) = a.read.frame {
        rec = one_frame(rec, n, input)?;
    }
    let to = match to {
        ConvertTo::Keypoints(f) => f,
        ConvertTo::AnglesCsv => return angles_csv(&rec, input, out),
    };
    let written = formats::write(out, &rec, to)?;
    let hands: Vec<&str> = rec.hands.iter().map(|t| t.hand.name()).collect();
    eprintln!(
        "{}: {} as {} → {} ({} frame(s), {} hand)",
        input.display(),
        rec.format,
        to,
        written.first().unwrap_or(&out.to_path_buf()).display(),
        rec.frame_count(),
        hands.join(" and ")
    );
    Ok(())
}

/// The recording cut down to frame `n`.
fn one_frame(mut rec: Recording, n: usize, input: &Path) -> Result<Recording> {
    let frames = rec.frame_count();
    if n >= frames {
        bail!(
            "{}: --frame {n}: the file has {frames} frame(s)",
            input.display()
        );
    }
    for t in &mut rec.hands {
        t.frames = vec![t.frames[n]];
        t.confidence = vec![t.confidence[n]];
        if let Some(img) = &mut t.image {
            img.points = vec![img.points[n]];
        }
    }
    rec.times = rec.times.map(|t| vec![t[n]]);
    Ok(rec)
}

/// Joint angles of every frame and hand as CSV, one row per (frame, hand, bone), in `phrit
/// skeleton --angles`'s convention (the first line, a comment, states it).
fn angles_csv(rec: &Recording, input: &Path, out: &Path) -> Result<()> {
    use std::fmt::Write;
    let mut text = format!("# {JOINT_CONVENTION}\n");
    text += "frame,t,hand,bone,joint,flexion,abduction,qx,qy,qz,qw\n";
    for track in &rec.hands {
        for (i, kp) in track.frames.iter().enumerate() {
            let s = Skeleton::new(*kp, track.hand)
                .with_context(|| format!("{}, frame {i}, {} hand", input.display(), track.hand))?;
            let t = rec.time(i).map_or(String::new(), |t| format!("{t}"));
            for b in 0..NUM_BONES {
                let a = s.bone_angles(b);
                let q = s.parent_from_bone(b);
                writeln!(
                    text,
                    "{i},{t},{},{},{},{},{},{},{},{},{}",
                    track.hand,
                    bone_name(b),
                    KEYPOINT_NAMES[BONES[b].0],
                    a.flexion,
                    a.abduction,
                    q.x,
                    q.y,
                    q.z,
                    q.w
                )?;
            }
        }
    }
    phrit::export::write_atomic(out, text.as_bytes())
        .with_context(|| format!("{}: cannot write", out.display()))?;
    eprintln!(
        "{}: joint angles of {} frame(s) → {}",
        input.display(),
        rec.frame_count(),
        out.display()
    );
    Ok(())
}

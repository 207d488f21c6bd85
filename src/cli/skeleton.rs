//! `phrit skeleton`: one frame's skeleton (part LCS, local poses θ, bone lengths and angles)
//! printed as JSON.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use phrit::export;
use phrit::skeleton::topology::{BONES, KEYPOINT_NAMES, NUM_BONES, PART_NAMES, bone_name};
use phrit::skeleton::{NUM_PARTS, Skeleton};
use serde_json::json;

use super::args::ReadArgs;
use super::common::{JOINT_CONVENTION, joint_angles_json, read_skeleton};

/// Options of `phrit skeleton`.
#[derive(Debug, Args)]
pub struct SkeletonArgs {
    /// Input keypoints: a pose file, or any format `phrit formats` lists.
    #[arg(long, value_name = "FILE")]
    pub keypoints: PathBuf,
    /// Also write the JSON to this file.
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Add, per joint, flexion and abduction in the parent frame and the rotation as a
    /// quaternion (for retargeting; the convention is in the output).
    #[arg(long)]
    pub angles: bool,
    /// How the keypoint file is read.
    #[command(flatten)]
    pub read: ReadArgs,
}

/// Runs `phrit skeleton`.
pub(super) fn run(a: &SkeletonArgs) -> Result<()> {
    let skel = read_skeleton(&a.keypoints, &a.read)?;
    let mut value = skeleton_json(&skel);
    if a.angles {
        value["joint_convention"] = JOINT_CONVENTION.into();
        value["joints"] = joint_angles_json(&skel);
    }
    let text = serde_json::to_string_pretty(&value)?;
    if let Some(out) = &a.out {
        export::write_atomic(out, format!("{text}\n").as_bytes())
            .with_context(|| format!("{}: cannot write", out.display()))?;
    }
    println!("{text}");
    Ok(())
}

/// The skeleton as `phrit skeleton` prints it.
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

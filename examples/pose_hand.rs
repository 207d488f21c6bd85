//! Poses the bundled template from a pose file and writes a GLB: the README's library example.
//!
//! `cargo run --example pose_hand -- pose.json hand.glb`

use std::path::Path;

use phrit::export::{ExportMesh, export};
use phrit::{Hand, Skeleton, Template, lbs, pose_file};

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let (pose, out) = match args.as_slice() {
        [_, pose, out] => (pose.as_str(), out.as_str()),
        _ => anyhow::bail!("usage: pose_hand POSE.json OUT.glb"),
    };
    let template = Template::bundled()?;
    let file = pose_file::read(Path::new(pose))?;
    let skeleton = Skeleton::new(file.keypoints, file.hand.unwrap_or(Hand::Right))?;
    let lcs = skeleton.world_from_lcs(4); // index0's LCS
    let theta = skeleton.theta(0); // the palm's 17-d local pose
    println!(
        "index0 LCS origin {:?}, palm θ[0..4] {:?}",
        lcs.translation,
        &theta[..4]
    );
    let mesh = lbs::pose(&template, &skeleton); // world-space render mesh
    export(
        Path::new(out),
        &ExportMesh {
            mesh: &mesh,
            skin: None,
            texture: None,
        },
    )?;
    Ok(())
}

//! `phrit template`: the template's rest keypoints (or a preset pose) written as a pose file.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use phrit::Hand;
use phrit::pose_file::{self, Units};
use phrit::skeleton::KeypointOrder;

use super::args::TemplateArgs;
use super::common::{load_template, preset_skeleton};

/// Options of `phrit template`.
#[derive(Debug, Args)]
pub struct TemplateCommandArgs {
    /// Output pose file (.json).
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Hand to write (left is the mirror image).
    #[arg(long, default_value = "right", value_name = "left|right")]
    pub hand: Hand,
    /// Keypoint order of the file.
    #[arg(
        long,
        default_value = "mediapipe",
        value_name = "mediapipe|biomech|mano"
    )]
    pub order: KeypointOrder,
    /// Units of the file.
    #[arg(long, default_value = "m", value_parser = ["m", "cm", "mm"])]
    pub units: String,
    /// Write a named preset pose instead of the rest pose (see `phrit presets`).
    #[arg(long, value_name = "NAME")]
    pub preset: Option<String>,
    /// The template.
    #[command(flatten)]
    pub template: TemplateArgs,
}

/// Runs `phrit template`.
pub(super) fn run(a: &TemplateCommandArgs) -> Result<()> {
    let t = load_template(&a.template)?;
    let kp = match &a.preset {
        Some(name) => preset_skeleton(&t, name)?.keypoints().to_owned(),
        None => *t.rest.keypoints(),
    };
    let kp = kp.map(|p| a.hand.mirror_point(p));
    let units = match a.units.as_str() {
        "cm" => Units::Cm,
        "mm" => Units::Mm,
        _ => Units::M,
    };
    pose_file::write(&a.out, &kp, a.hand, a.order, units)
        .with_context(|| format!("{}: cannot write", a.out.display()))?;
    Ok(())
}

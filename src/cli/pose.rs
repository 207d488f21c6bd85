//! `phrit pose`: a pose (a keypoint file's frame, or a preset) posed with PHRIT or LBS and
//! written as a mesh; a two-hand file gives both hands in one file.

use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::Args;
use phrit::export::{self, ExportMesh, Texture};
use phrit::{Hand, lbs};

use super::args::{ModelArgs, ReadArgs, TemplateArgs};
use super::common::{PoseSettings, PosedMesh, load_template, preset_hand, read_skeletons};

/// Options of `phrit pose`.
#[derive(Debug, Args)]
pub struct PoseArgs {
    /// Input keypoints: a pose file, or any format `phrit formats` lists (or use --preset).
    #[arg(long, value_name = "FILE", required_unless_present = "preset")]
    pub keypoints: Option<PathBuf>,
    /// A named preset pose on the template's skeleton instead of a pose file.
    #[arg(long, value_name = "NAME", conflicts_with = "keypoints")]
    pub preset: Option<String>,
    /// Output mesh: .glb, .gltf, .obj (with .mtl), or USD (.usda text, .usdc binary, .usdz
    /// packaged; with --skinned a UsdSkel skeleton and binding). Both hands of a two-hand pose file go into one file.
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// The model and its shape code.
    #[command(flatten)]
    pub model: ModelArgs,
    /// Run the DeformNets on the GPU (wgpu compute); falls back to the CPU engine, with a
    /// warning, when no adapter is found.
    #[arg(long, conflicts_with = "lbs")]
    pub gpu: bool,
    /// Write a skinned glTF with the 16-part skeleton (joints, inverse bind matrices,
    /// weights).
    #[arg(long)]
    pub skinned: bool,
    /// Base-colour texture (PNG or JPEG) to embed or copy (default: the model folder's own
    /// texture.png, which a personal model baked from coloured scans has).
    #[arg(long, value_name = "FILE")]
    pub texture: Option<PathBuf>,
    /// The template.
    #[command(flatten)]
    pub template: TemplateArgs,
    /// How the keypoint file is read.
    #[command(flatten)]
    pub read: ReadArgs,
}

/// Runs `phrit pose`.
pub(super) fn run(a: &PoseArgs) -> Result<()> {
    if !export::usd::is_usd(&a.out) && export::Format::from_path(&a.out).is_none() {
        bail!(
            "{}: unknown output format (use .glb, .gltf, .obj, .usda, .usdc or .usdz)",
            a.out.display()
        );
    }
    let t = load_template(&a.template)?;
    let skels = match (&a.keypoints, &a.preset) {
        (Some(k), _) => read_skeletons(k, &a.read, true)?,
        (None, Some(name)) => vec![preset_hand(&t, name, a.read.hand())?],
        (None, None) => bail!("give --keypoints FILE or --preset NAME"),
    };
    // The model's own texture (a personal model's) unless one is given.
    let texture = a.texture.clone().or_else(|| a.model.which.texture());
    let texture = texture.as_deref().map(Texture::from_file).transpose()?;
    let posed: Vec<PosedMesh> = match a.model.load()? {
        None => skels
            .iter()
            .map(|skel| {
                (
                    lbs::pose(&t, skel),
                    a.skinned.then(|| export::skin_for(&t, skel)),
                )
            })
            .collect(),
        Some(shaped) => shaped.pose(
            &t,
            &skels,
            &PoseSettings {
                resolution: a.model.canonical_resolution(),
                skinned: a.skinned,
                gpu: a.gpu,
            },
        )?,
    };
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
    export::export_hands(&a.out, &exports)?;
    if exports.len() > 1 {
        let hands: Vec<String> = exports.iter().map(|(_, h)| format!("{h} hand")).collect();
        eprintln!(
            "wrote {}: both hands ({})",
            a.out.display(),
            hands.join(", ")
        );
    }
    Ok(())
}

//! Writers for posed meshes: glTF 2.0 (`.glb` binary and `.gltf` with embedded buffers), static
//! or skinned with the 16-part skeleton, and Wavefront OBJ with MTL and a copy of the texture;
//! and for motion: a skinned glTF with an animation of its joints, a glTF whose morph targets
//! hold every frame's surface (written as the frames come), BVH and Blender's point cache
//! (PC2). Every write is atomic (temporary file, then rename).

mod anim;
mod buffer;

pub mod bvh;
mod gltf;
pub mod morph;
mod obj;
pub mod pc2;
mod skin;
pub mod usd;

pub use crate::files::{AtomicFile, write_all_atomic, write_atomic};
pub use anim::JointAnimation;
pub use skin::{
    ExportSkin, joint_hierarchy, joint_keypoints, joint_transforms, skin_for, skin_from_weights,
};

use std::path::{Path, PathBuf};

use thiserror::Error;

use crate::files::FileError;
use crate::template::RenderMesh;

/// Why an export failed. Nothing is left at the destination when it does.
#[derive(Debug, Error)]
pub enum ExportError {
    /// The destination's extension is not one we write.
    #[error("{path}: unknown output format (use .glb, .gltf, .obj, .usda, .usdc or .usdz)")]
    UnknownFormat {
        /// The destination.
        path: PathBuf,
    },
    /// Writing the destination or reading the texture failed, or the texture file is not a
    /// usable PNG or JPEG.
    #[error(transparent)]
    File(#[from] FileError),
    /// The mesh is unusable (empty, non-finite, or inconsistent with its skin).
    #[error("cannot export: {0}")]
    BadMesh(String),
}

/// The error of a failed write of `path`, as a closure for `map_err`.
pub(crate) fn cannot_write(path: &Path) -> impl Fn(std::io::Error) -> ExportError + use<> {
    let name = path.display().to_string();
    move |source| ExportError::File(FileError::write(&name, source))
}

/// Why encoded bytes are not a usable texture.
#[derive(Debug, thiserror::Error)]
pub enum TextureError {
    /// Not an image the decoder knows, or one it cannot read.
    #[error(transparent)]
    Image(#[from] image::ImageError),
    /// An image, but neither PNG nor JPEG.
    #[error("{0:?} images are not supported")]
    Unsupported(image::ImageFormat),
}

/// A base-colour texture to embed or copy.
#[derive(Clone, Debug)]
pub struct Texture {
    /// The encoded image (PNG or JPEG).
    pub bytes: Vec<u8>,
    /// True for PNG, false for JPEG.
    pub is_png: bool,
    /// Image width and height in pixels.
    pub size: (u32, u32),
}

impl Texture {
    /// Reads and checks a PNG or JPEG file.
    pub fn from_file(path: &Path) -> Result<Texture, ExportError> {
        let name = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|e| FileError::io(&name, e))?;
        Texture::from_bytes(bytes).map_err(|e| {
            FileError::invalid(&name, format!("not a PNG or JPEG texture: {e}")).into()
        })
    }

    /// Checks encoded PNG or JPEG bytes (format and dimensions).
    pub fn from_bytes(bytes: Vec<u8>) -> Result<Texture, TextureError> {
        let format = image::guess_format(&bytes)?;
        let is_png = match format {
            image::ImageFormat::Png => true,
            image::ImageFormat::Jpeg => false,
            other => return Err(TextureError::Unsupported(other)),
        };
        let reader = image::ImageReader::with_format(std::io::Cursor::new(&bytes), format);
        let size = reader.into_dimensions()?;
        Ok(Texture {
            bytes,
            is_png,
            size,
        })
    }

    /// The MIME type.
    pub fn mime(&self) -> &'static str {
        if self.is_png {
            "image/png"
        } else {
            "image/jpeg"
        }
    }

    /// The usual file extension.
    pub fn extension(&self) -> &'static str {
        if self.is_png { "png" } else { "jpg" }
    }
}

/// Everything an export needs: the world-space mesh, an optional skin and texture.
#[derive(Clone, Debug)]
pub struct ExportMesh<'a> {
    /// The mesh to write.
    pub mesh: &'a RenderMesh,
    /// The skeleton and weights for a skinned glTF (ignored by OBJ).
    pub skin: Option<&'a ExportSkin>,
    /// The base-colour texture.
    pub texture: Option<&'a Texture>,
}

/// Output formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// Binary glTF.
    Glb,
    /// JSON glTF with embedded (data URI) buffers.
    Gltf,
    /// Wavefront OBJ + MTL.
    Obj,
}

impl Format {
    /// The format implied by a path's extension.
    pub fn from_path(path: &Path) -> Option<Format> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "glb" => Some(Format::Glb),
            "gltf" => Some(Format::Gltf),
            "obj" => Some(Format::Obj),
            _ => None,
        }
    }
}

/// Writes `export` to `path` in the format its extension names. Returns the files written.
pub fn export(path: &Path, export: &ExportMesh) -> Result<Vec<PathBuf>, ExportError> {
    if usd::is_usd(path) {
        check_mesh(export)?;
        return usd::write(path, export, usd::Motion::Still, 30.0);
    }
    let format = Format::from_path(path).ok_or_else(|| ExportError::UnknownFormat {
        path: path.to_path_buf(),
    })?;
    check_mesh(export)?;
    let io = cannot_write(path);
    match format {
        Format::Glb | Format::Gltf => {
            let bytes = gltf::encode(export, format == Format::Glb)?;
            write_atomic(path, &bytes).map_err(io)?;
            Ok(vec![path.to_path_buf()])
        }
        Format::Obj => obj::write(path, export).map_err(io),
    }
}

/// Writes several hands (a scene: usually a left and a right one) into one file: a glTF with a
/// mesh, material and (when given) skin per hand, one OBJ with an object and group per hand,
/// or a USD layer with a prim per hand (`/Hands/RightHand`, ...). `hands` pairs each export
/// with its name (`"left hand"`, `"right hand"`).
pub fn export_scene(
    path: &Path,
    hands: &[(ExportMesh, &str)],
) -> Result<Vec<PathBuf>, ExportError> {
    if usd::is_usd(path) {
        let names: Vec<String> = hands.iter().map(|(_, n)| usd::prim_name(n)).collect();
        let items = usd_hands(hands.iter().map(|(e, _)| (e, usd::Motion::Still)), &names)?;
        return usd::write_scene(path, &items, 30.0);
    }
    let format = Format::from_path(path).ok_or_else(|| ExportError::UnknownFormat {
        path: path.to_path_buf(),
    })?;
    if hands.is_empty() {
        return Err(ExportError::BadMesh("the scene has no hands".into()));
    }
    for (e, _) in hands {
        check_mesh(e)?;
    }
    let io = cannot_write(path);
    match format {
        Format::Glb | Format::Gltf => {
            let items: Vec<(&ExportMesh, Option<&JointAnimation>, &str)> =
                hands.iter().map(|(e, n)| (e, None, *n)).collect();
            let bytes = gltf::encode_scene(&items, format == Format::Glb)?;
            write_atomic(path, &bytes).map_err(io)?;
            Ok(vec![path.to_path_buf()])
        }
        Format::Obj => {
            let items: Vec<(&ExportMesh, &str)> = hands.iter().map(|(e, n)| (e, *n)).collect();
            obj::write_groups(path, &items).map_err(io)
        }
    }
}

/// The hands of a USD scene, each checked, named `names` in order.
fn usd_hands<'a>(
    hands: impl Iterator<Item = (&'a ExportMesh<'a>, usd::Motion<'a>)>,
    names: &'a [String],
) -> Result<Vec<usd::UsdHand<'a>>, ExportError> {
    let items: Vec<usd::UsdHand> = hands
        .zip(names)
        .map(|((export, motion), name)| usd::UsdHand {
            export,
            motion,
            name,
        })
        .collect();
    for h in &items {
        check_mesh(h.export)?;
    }
    Ok(items)
}

/// The USD prim names of hands named after their sides (`RightHand`, `LeftHand`).
fn usd_names(hands: impl Iterator<Item = crate::hand::Hand>) -> Vec<String> {
    hands
        .map(|h| usd::prim_name(&format!("{h} hand")))
        .collect()
}

/// Writes several hands' point caches into one USD layer (`.usda`, `.usdc` or `.usdz`), each a prim
/// under `/Hands` named after its side, as [`export_animated_scene`] names them.
pub fn export_point_caches(
    path: &Path,
    hands: &[(ExportMesh, &usd::PointCache, crate::hand::Hand)],
) -> Result<Vec<PathBuf>, ExportError> {
    let names = usd_names(hands.iter().map(|(_, _, h)| *h));
    let motions = hands.iter().map(|(e, c, _)| (e, usd::Motion::Points(c)));
    let items = usd_hands(motions, &names)?;
    let fps = hands.first().map_or(30.0, |(_, c, _)| clip_fps(&c.times));
    usd::write_scene(path, &items, fps)
}

/// The frame rate of a clip's frame times: their mean rate (30 for a single frame).
pub fn clip_fps(times: &[f32]) -> f32 {
    crate::formats::mean_rate(times).unwrap_or(30.0)
}

/// Writes a skinned glTF (`.glb` or `.gltf`) whose animation moves the skin's joints through
/// `animation`'s frames. The skin's own `world_from_joint` is the bind pose.
pub fn export_animated(
    path: &Path,
    export: &ExportMesh,
    animation: &JointAnimation,
) -> Result<Vec<PathBuf>, ExportError> {
    if usd::is_usd(path) {
        check_mesh(export)?;
        let fps = clip_fps(&animation.times);
        return usd::write(path, export, usd::Motion::Joints(animation), fps);
    }
    let format = Format::from_path(path).filter(|f| *f != Format::Obj);
    let Some(format) = format else {
        return Err(ExportError::UnknownFormat {
            path: path.to_path_buf(),
        });
    };
    check_mesh(export)?;
    if export.skin.is_none() {
        return Err(ExportError::BadMesh("an animation needs a skin".into()));
    }
    let bytes = gltf::encode_animated(export, Some(animation), format == Format::Glb)?;
    write_atomic(path, &bytes).map_err(cannot_write(path))?;
    Ok(vec![path.to_path_buf()])
}

/// Writes the hands of a scene: one as [`export`] writes it, two (or more) into one file as
/// [`export_scene`] does, each named after its side (`right hand`, `left hand`), in the order
/// given.
pub fn export_hands(
    path: &Path,
    hands: &[(ExportMesh, crate::hand::Hand)],
) -> Result<Vec<PathBuf>, ExportError> {
    if let [(one, _)] = hands {
        return export(path, one);
    }
    let names: Vec<String> = hands.iter().map(|(_, h)| format!("{h} hand")).collect();
    let named: Vec<(ExportMesh, &str)> = hands
        .iter()
        .zip(&names)
        .map(|((e, _), n)| (e.clone(), n.as_str()))
        .collect();
    export_scene(path, &named)
}

/// Writes several skinned hands with their joint animations into one glTF or GLB (one mesh
/// and skin per hand, named after its side as [`export_hands`] names them, and one animation
/// that moves them all).
pub fn export_animated_scene(
    path: &Path,
    hands: &[(ExportMesh, &JointAnimation, crate::hand::Hand)],
) -> Result<Vec<PathBuf>, ExportError> {
    if usd::is_usd(path) {
        let names = usd_names(hands.iter().map(|(_, _, h)| *h));
        let motions = hands.iter().map(|(e, a, _)| (e, usd::Motion::Joints(a)));
        let items = usd_hands(motions, &names)?;
        let fps = hands.first().map_or(30.0, |(_, a, _)| clip_fps(&a.times));
        return usd::write_scene(path, &items, fps);
    }
    let format = Format::from_path(path).filter(|f| *f != Format::Obj);
    let Some(format) = format else {
        return Err(ExportError::UnknownFormat {
            path: path.to_path_buf(),
        });
    };
    for (e, _, _) in hands {
        check_mesh(e)?;
        if e.skin.is_none() {
            return Err(ExportError::BadMesh("an animation needs a skin".into()));
        }
    }
    let names: Vec<String> = hands.iter().map(|(_, _, h)| format!("{h} hand")).collect();
    let items: Vec<(&ExportMesh, Option<&JointAnimation>, &str)> = hands
        .iter()
        .zip(&names)
        .map(|((e, a, _), n)| (e, Some(*a), n.as_str()))
        .collect();
    let bytes = gltf::encode_scene(&items, format == Format::Glb)?;
    write_atomic(path, &bytes).map_err(cannot_write(path))?;
    Ok(vec![path.to_path_buf()])
}

/// Checks a clip's frame times: every one finite, each after the one before. The error names
/// the first frame that is not.
pub fn check_times(times: &[f32]) -> Result<(), String> {
    if let Some(f) = times.iter().position(|t| !t.is_finite()) {
        return Err(format!("frame {f}: the time is not a finite number"));
    }
    if let Some(f) = times.windows(2).position(|w| w[1] <= w[0]) {
        return Err(format!(
            "frame {}: times must increase ({} s after {} s)",
            f + 1,
            times[f + 1],
            times[f]
        ));
    }
    Ok(())
}

/// Checks a mesh before it is written: not empty, finite, consistent attribute counts.
pub(crate) fn check_render_mesh(m: &RenderMesh) -> Result<(), ExportError> {
    check_mesh(&ExportMesh {
        mesh: m,
        skin: None,
        texture: None,
    })
}

fn check_mesh(export: &ExportMesh) -> Result<(), ExportError> {
    let m = export.mesh;
    let n = m.positions.len();
    if n == 0 || m.triangles.is_empty() {
        return Err(ExportError::BadMesh("the mesh is empty".into()));
    }
    if m.normals.len() != n || (m.uvs.len() != n && !m.uvs.is_empty()) {
        return Err(ExportError::BadMesh(
            "vertex attribute counts differ".into(),
        ));
    }
    if m.uvs.is_empty() && export.texture.is_some() {
        return Err(ExportError::BadMesh(
            "a texture needs UVs, and this mesh has none".into(),
        ));
    }
    if m.positions.iter().chain(&m.normals).any(|p| !p.is_finite())
        || m.uvs.iter().any(|u| !u.is_finite())
    {
        return Err(ExportError::BadMesh(
            "the mesh has non-finite values".into(),
        ));
    }
    if m.triangles.iter().flatten().any(|&i| i as usize >= n) {
        return Err(ExportError::BadMesh(
            "a triangle index is out of range".into(),
        ));
    }
    if let Some(s) = export.skin
        && (s.joints.len() != n || s.weights.len() != n)
    {
        return Err(ExportError::BadMesh(
            "skin weights do not match the vertices".into(),
        ));
    }
    Ok(())
}

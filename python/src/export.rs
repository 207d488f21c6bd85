//! Writing files: `Model.export` (a posed frame, as `phrit pose --out`), `Model.animate` (a
//! clip, as `phrit animate --out`) and `export` (any mesh as glTF or OBJ).

use std::path::PathBuf;

use glam::Vec2;
use phrit::export::{ExportError, ExportMesh, Texture};
use phrit::skeleton::NUM_KEYPOINTS;
use phrit::template::RenderMesh;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use crate::convert::{float_array, keypoint_frames, parse_hand, rows3, skeletons};
use crate::errors::{Res, input};
use crate::model::Model;
use crate::signature::Signature;

/// `Model.export`'s arguments.
pub struct ExportArgs<'py> {
    path: PathBuf,
    keypoints: Bound<'py, PyAny>,
    hand: String,
    gamma: Option<Bound<'py, PyAny>>,
    resolution: Option<usize>,
    skinned: bool,
    texture: Option<PathBuf>,
    order: String,
    units: String,
}

impl<'py> ExportArgs<'py> {
    const SIGNATURE: Signature = Signature {
        name: "Model.export",
        params: &[
            "path",
            "keypoints",
            "hand",
            "gamma",
            "resolution",
            "skinned",
            "texture",
            "order",
            "units",
        ],
        required: 2,
    };

    /// Binds a call's arguments (defaults as in the text signature).
    pub fn bind(args: &Bound<'py, PyTuple>, kwargs: Option<&Bound<'py, PyDict>>) -> PyResult<Self> {
        let a = Self::SIGNATURE.bind(args, kwargs)?;
        Ok(ExportArgs {
            path: a.req("path")?,
            keypoints: a.req("keypoints")?,
            hand: a.or("hand", "right".into())?,
            gamma: a.or("gamma", None)?,
            resolution: a.or("resolution", Some(160))?,
            skinned: a.or("skinned", false)?,
            texture: a.or("texture", None)?,
            order: a.or("order", "mediapipe".into())?,
            units: a.or("units", "m".into())?,
        })
    }
}

/// `Model.export`: poses one frame and writes it as `phrit pose --out` does.
pub fn pose_and_export(model: &Model, a: ExportArgs<'_>) -> PyResult<Vec<PathBuf>> {
    let py = a.keypoints.py();
    let hand = parse_hand(&a.hand)?;
    let (frames, batched) = keypoint_frames(&a.keypoints, &a.order, &a.units)?;
    if batched {
        return Err(input("keypoints: export takes one (21, 3) frame").into());
    }
    let skel = skeletons(&frames, hand, false)?.remove(0);
    let gamma = model.one_gamma(a.gamma.as_ref())?;
    let (path, texture, skinned) = (a.path, a.texture, a.skinned);
    Ok(py.detach(|| -> Res<Vec<PathBuf>> {
        if phrit::export::Format::from_path(&path).is_none() && !phrit::export::usd::is_usd(&path) {
            return Err(ExportError::UnknownFormat { path: path.clone() }.into());
        }
        // The model's own texture (a personal model's) unless one is given.
        let texture = texture.or_else(|| model.model.as_ref().and_then(|m| m.texture_file()));
        let texture = texture.as_deref().map(Texture::from_file).transpose()?;
        let posing = model.posing(a.resolution)?;
        let mesh = posing.pose(&skel, gamma.as_deref().unwrap_or_default())?;
        let skin = skinned.then(|| posing.skin(&skel));
        Ok(phrit::export::export(
            &path,
            &ExportMesh {
                mesh: &mesh,
                skin: skin.as_ref(),
                texture: texture.as_ref(),
            },
        )?)
    })?)
}

/// `Model.animate`'s arguments.
pub struct AnimateArgs<'py> {
    path: PathBuf,
    keypoints: Bound<'py, PyAny>,
    fps: f32,
    hand: String,
    gamma: Option<Bound<'py, PyAny>>,
    resolution: Option<usize>,
    mode: String,
    smooth: String,
    order: String,
    units: String,
}

impl<'py> AnimateArgs<'py> {
    const SIGNATURE: Signature = Signature {
        name: "Model.animate",
        params: &[
            "path",
            "keypoints",
            "fps",
            "hand",
            "gamma",
            "resolution",
            "mode",
            "smooth",
            "order",
            "units",
        ],
        required: 2,
    };

    /// Binds a call's arguments (defaults as in the text signature).
    pub fn bind(args: &Bound<'py, PyTuple>, kwargs: Option<&Bound<'py, PyDict>>) -> PyResult<Self> {
        let a = Self::SIGNATURE.bind(args, kwargs)?;
        Ok(AnimateArgs {
            path: a.req("path")?,
            keypoints: a.req("keypoints")?,
            fps: a.or("fps", 30.0)?,
            hand: a.or("hand", "right".into())?,
            gamma: a.or("gamma", None)?,
            resolution: a.or("resolution", Some(160))?,
            mode: a.or("mode", "skin".into())?,
            smooth: a.or("smooth", "offline".into())?,
            order: a.or("order", "mediapipe".into())?,
            units: a.or("units", "m".into())?,
        })
    }
}

/// `Model.animate`: cleans a clip and writes it as `phrit animate --out` does; the summary dict.
pub fn animate<'py>(model: &Model, a: AnimateArgs<'py>) -> PyResult<Bound<'py, PyDict>> {
    use phrit::animate::{Clip, Target};
    use phrit::motion::{CleanOptions, Smoothing};
    use phrit::posing::Posing;
    let py = a.keypoints.py();
    let (fps, path) = (a.fps, a.path);
    let hand = parse_hand(&a.hand)?;
    if !(fps.is_finite() && fps > 0.0) {
        return Err(input(format!("fps: must be a positive number, not {fps}")).into());
    }
    let morph = match a.mode.as_str() {
        "skin" => false,
        "morph" => true,
        m => return Err(input(format!("mode: {m:?} (expected skin or morph)")).into()),
    };
    let smoothing = match a.smooth.as_str() {
        "offline" => Smoothing::Offline(Default::default()),
        "one-euro" => Smoothing::OneEuro(Default::default()),
        "none" => Smoothing::None,
        s => {
            return Err(input(format!(
                "smooth: {s:?} (expected offline, one-euro or none)"
            ))
            .into());
        }
    };
    let target = Target::from_path(&path, morph).ok_or_else(|| {
        input(phrit::animate::AnimateError::UnknownFormat { path: path.clone() }.to_string())
    })?;
    let (frames, _) = keypoint_frames(&a.keypoints, &a.order, &a.units)?;
    // Every frame must make a skeleton before anything is cleaned or written.
    skeletons(&frames, hand, true)?;
    let gamma = model.one_gamma(a.gamma.as_ref())?;
    let summary = py.detach(|| -> Res<phrit::animate::Summary> {
        let times: Vec<f32> = (0..frames.len()).map(|f| f as f32 / fps).collect();
        let opts = CleanOptions {
            smoothing: if frames.len() > 1 {
                smoothing
            } else {
                Smoothing::None
            },
            ..CleanOptions::default()
        };
        let valid = vec![[true; NUM_KEYPOINTS]; frames.len()];
        let cleaned = phrit::motion::clean::clean_frames(&frames, &valid, Some(&times), &opts)
            .map_err(|e| input(e.to_string()))?;
        let clip = Clip::new(hand, &cleaned.frames, &times)?;
        let (posing, gamma) = match (&model.model, gamma) {
            (Some(m), Some(g)) => (Posing::phrit(m, &model.template, a.resolution)?, g),
            _ => (Posing::lbs(&model.template), Vec::new()),
        };
        Ok(phrit::animate::export(
            &path,
            target,
            &clip,
            &posing,
            &gamma,
            &|_| {},
        )?)
    })?;
    let d = PyDict::new(py);
    d.set_item("frames", summary.frames)?;
    d.set_item("fps", summary.fps)?;
    d.set_item("vertices", summary.vertices)?;
    d.set_item("files", summary.files)?;
    d.set_item("bytes", summary.bytes)?;
    Ok(d)
}

/// Writes a mesh as glTF (`.glb`, `.gltf`) or OBJ (`.obj`), atomically, as `phrit pose` does.
///
/// `vertices` `(V, 3)` (metres), `faces` `(F, 3)` indices; optional `uv` `(V, 2)`,
/// `normals` `(V, 3)` (computed from the faces when None) and `texture` (a PNG or JPEG file).
/// Returns the files written.
#[pyfunction]
#[pyo3(signature = (path, vertices, faces, uv=None, texture=None, normals=None))]
pub fn export(
    py: Python<'_>,
    path: PathBuf,
    vertices: &Bound<'_, PyAny>,
    faces: &Bound<'_, PyAny>,
    uv: Option<&Bound<'_, PyAny>>,
    texture: Option<PathBuf>,
    normals: Option<&Bound<'_, PyAny>>,
) -> PyResult<Vec<PathBuf>> {
    let positions = rows3(vertices, "vertices")?;
    let n = positions.len();
    let f = float_array(faces, "faces")?;
    if f.ndim() != 2 || f.shape()[1] != 3 {
        return Err(input(format!("faces: expected shape (F, 3), got {:?}", f.shape())).into());
    }
    let mut triangles = Vec::with_capacity(f.shape()[0]);
    for (i, r) in f.rows().into_iter().enumerate() {
        let t: [f64; 3] = [r[0], r[1], r[2]];
        if t.iter()
            .any(|&x| !(x >= 0.0 && x < n as f64 && x.fract() == 0.0))
        {
            return Err(input(format!(
                "faces: row {i} {t:?} is not three vertex indices in 0..{n}"
            ))
            .into());
        }
        triangles.push(t.map(|x| x as u32));
    }
    let normals = match normals.filter(|x| !x.is_none()) {
        Some(x) => rows3(x, "normals")?,
        None => phrit::geometry::vertex_normals(&positions, &triangles),
    };
    let uvs: Vec<Vec2> = match uv.filter(|x| !x.is_none()) {
        Some(x) => {
            let a = float_array(x, "uv")?;
            if a.shape() != [n, 2] {
                return Err(
                    input(format!("uv: expected shape ({n}, 2), got {:?}", a.shape())).into(),
                );
            }
            let v: Vec<Vec2> = a
                .rows()
                .into_iter()
                .map(|r| Vec2::new(r[0] as f32, r[1] as f32))
                .collect();
            if v.iter().any(|u| !u.is_finite()) {
                return Err(input("uv: non-finite values").into());
            }
            v
        }
        None => Vec::new(),
    };
    if normals.len() != n {
        return Err(input(format!("normals: expected {n} rows, got {}", normals.len())).into());
    }
    let mesh = RenderMesh {
        positions,
        normals,
        uvs,
        triangles,
    };
    Ok(py.detach(|| -> Res<Vec<PathBuf>> {
        let texture = texture.as_deref().map(Texture::from_file).transpose()?;
        Ok(phrit::export::export(
            &path,
            &ExportMesh {
                mesh: &mesh,
                skin: None,
                texture: texture.as_ref(),
            },
        )?)
    })?)
}

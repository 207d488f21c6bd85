//! `phrit._phrit`: the Python extension module. A thin layer over the `phrit` crate: every
//! computation is a call into its library (the engine, the skeleton, the readers and writers,
//! the fitter, the VJP); this file converts arrays and errors, and releases the GIL around
//! the work. The Python package (`python/phrit/__init__.py`) re-exports it.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use glam::{Mat4, Vec2, Vec3};
use numpy::ndarray::{Array1, Array2, Array3, ArrayD, IxDyn};
use numpy::{AllowTypeChange, IntoPyArray, PyArrayLikeDyn};
use phrit::engine::{EngineError, LoadedModel, RenderEngine};
use phrit::export::{ExportError, ExportMesh, Texture};
use phrit::fit::{Cloud, FitError, FitOptions, Fitter, PoseGradient};
use phrit::formats::{Format, FormatError, ReadOptions, Recording, Track};
use phrit::pose_file::Units;
use phrit::skeleton::topology::{NUM_BONES, PART_NAMES};
use phrit::skeleton::{KeypointOrder, NUM_KEYPOINTS, NUM_PARTS, Skeleton, SkeletonError};
use phrit::template::RenderMesh;
use phrit::{Hand, Template};
use pyo3::exceptions::PyException;
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyList, PyTuple, PyType};
use rayon::prelude::*;

// --- Errors

/// Which Python exception a failure becomes.
#[derive(Clone, Copy, Debug)]
enum Kind {
    /// `phrit.InputError` (a `ValueError`): bad arrays, names, or file contents.
    Input,
    /// `phrit.MissingFileError` (a `FileNotFoundError`).
    Missing,
    /// `phrit.FileError` (an `OSError`): reading or writing failed.
    File,
    /// `phrit.Error`.
    Other,
}

/// A failure with the crate's message, convertible to a Python exception (and `Send`, so
/// work without the GIL can return it).
#[derive(Debug)]
struct Fail {
    kind: Kind,
    msg: String,
}

type Res<T> = Result<T, Fail>;

fn input(msg: impl Into<String>) -> Fail {
    Fail {
        kind: Kind::Input,
        msg: msg.into(),
    }
}

/// The exception classes, made once: `Error(Exception)` and its subclasses that are also the
/// matching built-in exceptions.
struct Errors {
    base: Py<PyType>,
    input: Py<PyType>,
    missing: Py<PyType>,
    file: Py<PyType>,
}

static ERRORS: PyOnceLock<Errors> = PyOnceLock::new();

fn errors(py: Python<'_>) -> PyResult<&'static Errors> {
    ERRORS.get_or_try_init(py, || {
        let builtins = py.import("builtins")?;
        let ty = builtins.getattr("type")?;
        let make = |name: &str, doc: &str, bases: Bound<'_, PyTuple>| -> PyResult<Py<PyType>> {
            let d = PyDict::new(py);
            d.set_item("__module__", "phrit")?;
            d.set_item("__doc__", doc)?;
            Ok(ty.call1((name, bases, d))?.cast_into::<PyType>()?.unbind())
        };
        let base = make(
            "Error",
            "Base class of every error phrit raises.",
            PyTuple::new(py, [py.get_type::<PyException>()])?,
        )?;
        let sub = |name: &str, doc: &str, builtin: &str| -> PyResult<Py<PyType>> {
            make(
                name,
                doc,
                PyTuple::new(py, [base.bind(py).as_any(), &builtins.getattr(builtin)?])?,
            )
        };
        Ok(Errors {
            input: sub(
                "InputError",
                "Bad input: an array's shape, dtype or values, a name, or a file's contents.",
                "ValueError",
            )?,
            missing: sub(
                "MissingFileError",
                "A file or folder does not exist.",
                "FileNotFoundError",
            )?,
            file: sub("FileError", "Reading or writing a file failed.", "OSError")?,
            base,
        })
    })
}

impl From<Fail> for PyErr {
    fn from(f: Fail) -> PyErr {
        Python::attach(|py| match errors(py) {
            Ok(e) => {
                let ty = match f.kind {
                    Kind::Input => &e.input,
                    Kind::Missing => &e.missing,
                    Kind::File => &e.file,
                    Kind::Other => &e.base,
                };
                PyErr::from_type(ty.bind(py).clone(), f.msg)
            }
            Err(err) => err,
        })
    }
}

/// `Missing` when `path` does not exist, else `otherwise`.
fn missing_or(path: &Path, otherwise: Kind) -> Kind {
    if path.exists() {
        otherwise
    } else {
        Kind::Missing
    }
}

impl From<EngineError> for Fail {
    fn from(e: EngineError) -> Fail {
        let kind = match &e {
            EngineError::File { path, .. } => missing_or(path, Kind::File),
            EngineError::Input(_) => Kind::Input,
        };
        Fail {
            kind,
            msg: e.to_string(),
        }
    }
}

impl From<SkeletonError> for Fail {
    fn from(e: SkeletonError) -> Fail {
        input(e.to_string())
    }
}

impl From<FormatError> for Fail {
    fn from(e: FormatError) -> Fail {
        let kind = match &e {
            FormatError::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound => {
                Kind::Missing
            }
            FormatError::Io { .. } | FormatError::Write { .. } => Kind::File,
            _ => Kind::Input,
        };
        Fail {
            kind,
            msg: e.to_string(),
        }
    }
}

impl From<ExportError> for Fail {
    fn from(e: ExportError) -> Fail {
        let kind = match &e {
            ExportError::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound => {
                Kind::Missing
            }
            ExportError::Io { .. } => Kind::File,
            ExportError::BadTexture { path, .. } => missing_or(path, Kind::Input),
            _ => Kind::Input,
        };
        Fail {
            kind,
            msg: e.to_string(),
        }
    }
}

impl From<phrit::animate::AnimateError> for Fail {
    fn from(e: phrit::animate::AnimateError) -> Fail {
        use phrit::animate::AnimateError as A;
        match e {
            A::Export(x) => x.into(),
            A::Model(x) => x.into(),
            other => input(other.to_string()),
        }
    }
}

impl From<FitError> for Fail {
    fn from(e: FitError) -> Fail {
        match e {
            FitError::Engine(e) => e.into(),
            FitError::Cancelled => Fail {
                kind: Kind::Other,
                msg: e.to_string(),
            },
            FitError::Data(_) => Fail {
                kind: Kind::File,
                msg: e.to_string(),
            },
            _ => input(e.to_string()),
        }
    }
}

/// An I/O failure on `path`, as the crate's writers word it.
fn io_fail(path: &Path, e: std::io::Error) -> Fail {
    Fail {
        kind: Kind::File,
        msg: format!("{}: cannot write: {e}", path.display()),
    }
}

// --- Arguments

fn parse_hand(s: &str) -> Res<Hand> {
    s.parse().map_err(|e: String| input(format!("hand: {e}")))
}

fn parse_order(s: &str) -> Res<KeypointOrder> {
    s.parse().map_err(|e| input(format!("order: {e}")))
}

fn parse_units(s: &str) -> Res<Units> {
    match s {
        "m" => Ok(Units::M),
        "cm" => Ok(Units::Cm),
        "mm" => Ok(Units::Mm),
        _ => Err(input(format!(
            "units: unknown units {s:?} (expected m, cm or mm)"
        ))),
    }
}

/// Any array-like of numbers as an `f64` array (NumPy converts the dtype).
fn float_array(obj: &Bound<'_, PyAny>, what: &str) -> Res<ArrayD<f64>> {
    let a: PyArrayLikeDyn<'_, f64, AllowTypeChange> = obj
        .extract()
        .map_err(|e| input(format!("{what}: expected an array of numbers ({e})")))?;
    Ok(a.as_array().to_owned())
}

/// Keypoint frames from `(21, 3)` or `(B, 21, 3)` in `order` and `units`, as mediapipe order
/// in metres; `true` when batched.
fn keypoint_frames(
    obj: &Bound<'_, PyAny>,
    order: &str,
    units: &str,
) -> Res<(Vec<[Vec3; NUM_KEYPOINTS]>, bool)> {
    let order = parse_order(order)?;
    let scale = parse_units(units)?.to_metres();
    let a = float_array(obj, "keypoints")?;
    let shape = a.shape().to_vec();
    let batched = match shape.as_slice() {
        [21, 3] => false,
        [b, 21, 3] if *b > 0 => true,
        _ => {
            return Err(input(format!(
                "keypoints: expected shape (21, 3) or (B, 21, 3) with B > 0, got {shape:?}"
            )));
        }
    };
    let flat: Vec<f64> = a.iter().copied().collect();
    let frames = flat
        .chunks_exact(3 * NUM_KEYPOINTS)
        .map(|f| {
            let pts: [Vec3; NUM_KEYPOINTS] = std::array::from_fn(|j| {
                Vec3::new(f[3 * j] as f32, f[3 * j + 1] as f32, f[3 * j + 2] as f32) * scale
            });
            order.to_mediapipe(&pts)
        })
        .collect();
    Ok((frames, batched))
}

/// Skeletons of `frames`, naming the frame in a batch's errors.
fn skeletons(frames: &[[Vec3; NUM_KEYPOINTS]], hand: Hand, batched: bool) -> Res<Vec<Skeleton>> {
    frames
        .iter()
        .enumerate()
        .map(|(i, f)| {
            Skeleton::new(*f, hand).map_err(|e| {
                if batched {
                    input(format!("keypoints[{i}]: {e}"))
                } else {
                    input(format!("keypoints: {e}"))
                }
            })
        })
        .collect()
}

/// `(n, 3)` rows of an array (any leading shape flattened), checked finite.
fn rows3(obj: &Bound<'_, PyAny>, what: &str) -> Res<Vec<Vec3>> {
    let a = float_array(obj, what)?;
    if a.ndim() != 2 || a.shape()[1] != 3 {
        return Err(input(format!(
            "{what}: expected shape (N, 3), got {:?}",
            a.shape()
        )));
    }
    let v: Vec<Vec3> = a
        .rows()
        .into_iter()
        .map(|r| Vec3::new(r[0] as f32, r[1] as f32, r[2] as f32))
        .collect();
    if let Some(i) = v.iter().position(|p| !p.is_finite()) {
        return Err(input(format!("{what}: row {i} is not finite")));
    }
    Ok(v)
}

fn vec3s_array<'py>(py: Python<'py>, v: &[Vec3]) -> Bound<'py, PyAny> {
    let flat: Vec<f32> = v.iter().flat_map(|p| p.to_array()).collect();
    Array2::from_shape_vec((v.len(), 3), flat)
        .expect("n × 3 values")
        .into_pyarray(py)
        .into_any()
}

fn f32_array<'py>(py: Python<'py>, v: Vec<f32>) -> Bound<'py, PyAny> {
    Array1::from_vec(v).into_pyarray(py).into_any()
}

// --- Posed meshes

/// A posed hand: arrays of vertices, normals, faces and texture coordinates.
///
/// `vertices` and `normals` are `(V, 3)` float32 for one frame, `(B, V, 3)` for a batch
/// (metres, world space: a left hand is the mirror image); `faces` `(F, 3)` int64
/// (counter-clockwise from outside) and `uv` `(V, 2)` float32 (glTF convention) are shared by
/// the batch. Vertices are the render vertices `phrit pose` writes (split at UV seams).
#[pyclass(module = "phrit", frozen, get_all)]
struct Posed {
    /// Vertex positions, `(V, 3)` or `(B, V, 3)` float32.
    vertices: Py<PyAny>,
    /// Unit vertex normals, shaped like `vertices`.
    normals: Py<PyAny>,
    /// Triangles, `(F, 3)` int64.
    faces: Py<PyAny>,
    /// Texture coordinates, `(V, 2)` float32.
    uv: Py<PyAny>,
    /// `"left"` or `"right"`.
    hand: String,
}

#[pymethods]
impl Posed {
    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        let shape = self.vertices.bind(py).getattr("shape")?.repr()?.to_string();
        Ok(format!("Posed(hand={:?}, vertices{shape})", self.hand))
    }
}

/// The arrays of posed render meshes (one frame, or a batch when `batched`).
fn posed_from_meshes(
    py: Python<'_>,
    meshes: &[RenderMesh],
    hand: Hand,
    batched: bool,
) -> Res<Posed> {
    let first = meshes.first().ok_or_else(|| input("an empty batch"))?;
    let (b, v) = (meshes.len(), first.positions.len());
    let pack = |f: fn(&RenderMesh) -> &Vec<Vec3>| -> Vec<f32> {
        let mut out = vec![0.0f32; b * v * 3];
        out.par_chunks_mut(v * 3).zip(meshes).for_each(|(o, m)| {
            for (c, p) in o.chunks_exact_mut(3).zip(f(m)) {
                c.copy_from_slice(&p.to_array());
            }
        });
        out
    };
    let (pos, nrm) = (pack(|m| &m.positions), pack(|m| &m.normals));
    let arr = |data: Vec<f32>| -> Bound<'_, PyAny> {
        if batched {
            Array3::from_shape_vec((b, v, 3), data)
                .expect("b × v × 3 values")
                .into_pyarray(py)
                .into_any()
        } else {
            Array2::from_shape_vec((v, 3), data)
                .expect("v × 3 values")
                .into_pyarray(py)
                .into_any()
        }
    };
    let faces: Vec<i64> = first
        .triangles
        .iter()
        .flatten()
        .map(|&i| i as i64)
        .collect();
    let uv: Vec<f32> = first.uvs.iter().flat_map(|u| u.to_array()).collect();
    Ok(Posed {
        vertices: arr(pos).unbind(),
        normals: arr(nrm).unbind(),
        faces: Array2::from_shape_vec((first.triangles.len(), 3), faces)
            .expect("f × 3 indices")
            .into_pyarray(py)
            .into_any()
            .unbind(),
        uv: Array2::from_shape_vec((first.uvs.len(), 2), uv)
            .expect("v × 2 values")
            .into_pyarray(py)
            .into_any()
            .unbind(),
        hand: hand.name().to_string(),
    })
}

// --- The model

/// A PHRIT hand model: the bundled one, a folder written by `phrit train`, or the LBS baseline.
///
/// `Model()` is the bundled model; `Model(path)` a model folder; `Model.lbs()` the
/// linear-blend-skinning baseline on the template (no shape code). Canonical meshes are
/// extracted once per resolution and cached (on disk, as the CLI does, and in this object).
#[pyclass(module = "phrit", frozen)]
struct Model {
    template: Template,
    /// `None` for the LBS baseline.
    model: Option<LoadedModel>,
    engines: Mutex<HashMap<Option<usize>, Arc<RenderEngine>>>,
    gradients: Mutex<HashMap<usize, Arc<Mutex<PoseGradient>>>>,
    fitters: Mutex<HashMap<usize, Arc<Mutex<Fitter>>>>,
}

impl Model {
    fn loaded(&self, what: &str) -> Res<&LoadedModel> {
        self.model.as_ref().ok_or_else(|| {
            input(format!(
                "{what}: the LBS baseline has no shape code or learned surface"
            ))
        })
    }

    /// The engine at `resolution` (cached).
    fn engine(&self, resolution: Option<usize>) -> Res<Arc<RenderEngine>> {
        let model = self.loaded("pose")?;
        let mut cache = self.engines.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(e) = cache.get(&resolution) {
            return Ok(Arc::clone(e));
        }
        let e = Arc::new(RenderEngine::new(model, &self.template, resolution)?);
        cache.insert(resolution, Arc::clone(&e));
        Ok(e)
    }

    /// Shape codes for a batch of `n` frames: the mean code, one `(D,)` code, or `(n, D)`.
    fn gammas(&self, gamma: Option<&Bound<'_, PyAny>>, n: usize) -> Res<Vec<Vec<f32>>> {
        let model = self.loaded("gamma")?;
        let d = model.weights.latent();
        let Some(g) = gamma.filter(|g| !g.is_none()) else {
            return Ok(vec![model.weights.mean_code()]);
        };
        let a = float_array(g, "gamma")?;
        let rows: Vec<Vec<f32>> = match a.shape() {
            [k] if *k == d => vec![a.iter().map(|&x| x as f32).collect()],
            [b, k] if *k == d && *b == n => a
                .rows()
                .into_iter()
                .map(|r| r.iter().map(|&x| x as f32).collect())
                .collect(),
            s => {
                return Err(input(format!(
                    "gamma: expected shape ({d},) or ({n}, {d}), got {s:?}"
                )));
            }
        };
        if rows.iter().flatten().any(|x| !x.is_finite()) {
            return Err(input("gamma: the shape code has non-finite values"));
        }
        Ok(rows)
    }
}

#[pymethods]
impl Model {
    /// Loads the bundled model (`path=None`) or the model folder `path`.
    #[new]
    #[pyo3(signature = (path=None))]
    fn new(py: Python<'_>, path: Option<PathBuf>) -> PyResult<Model> {
        let model = py.detach(|| -> Res<(Template, LoadedModel)> {
            let t = Template::bundled().map_err(|e| Fail {
                kind: Kind::Other,
                msg: e.to_string(),
            })?;
            if let Some(p) = &path
                && !p.is_dir()
            {
                return Err(Fail {
                    kind: missing_or(p, Kind::Input),
                    msg: format!("{}: not a model folder (no such directory)", p.display()),
                });
            }
            Ok((t, LoadedModel::open(path.as_deref())?))
        })?;
        Ok(Model {
            template: model.0,
            model: Some(model.1),
            engines: Mutex::default(),
            gradients: Mutex::default(),
            fitters: Mutex::default(),
        })
    }

    /// The linear-blend-skinning baseline on the bundled template (no shape code).
    #[staticmethod]
    fn lbs() -> PyResult<Model> {
        let t = Template::bundled().map_err(|e| Fail {
            kind: Kind::Other,
            msg: e.to_string(),
        })?;
        Ok(Model {
            template: t,
            model: None,
            engines: Mutex::default(),
            gradients: Mutex::default(),
            fitters: Mutex::default(),
        })
    }

    fn __repr__(&self) -> String {
        match &self.model {
            Some(m) => format!("phrit.Model({:?})", m.source),
            None => "phrit.Model.lbs()".into(),
        }
    }

    /// Where the model came from: `"bundled"`, the folder, or `"lbs"`.
    #[getter]
    fn source(&self) -> String {
        self.model
            .as_ref()
            .map_or_else(|| "lbs".into(), |m| m.source.clone())
    }

    /// The length of a shape code γ (0 for the LBS baseline).
    #[getter]
    fn latent(&self) -> usize {
        self.model.as_ref().map_or(0, |m| m.weights.latent())
    }

    /// The number of training identities (`identity(n)` takes 0..identities).
    #[getter]
    fn identities(&self) -> usize {
        self.model.as_ref().map_or(0, |m| m.weights.codes.len())
    }

    /// Poses keypoints: `(21, 3)` or `(B, 21, 3)`, any float dtype, in `order` and `units`.
    ///
    /// `gamma` is a shape code `(D,)` (or `(B, D)`, one per frame; the mean code when None).
    /// `resolution` is the canonical mesh's marching-cubes resolution (None: the template mesh
    /// itself, as `phrit pose --template-resolution`; the LBS baseline always deforms the
    /// template mesh). A batch runs in parallel with the GIL released. Returns a `Posed`: the
    /// same vertices `phrit pose` writes.
    #[pyo3(signature = (keypoints, hand="right", gamma=None, resolution=Some(160), order="mediapipe", units="m"))]
    #[pyo3(
        text_signature = "(self, keypoints, hand='right', gamma=None, resolution=160, order='mediapipe', units='m')"
    )]
    #[allow(clippy::too_many_arguments)]
    fn pose(
        &self,
        py: Python<'_>,
        keypoints: &Bound<'_, PyAny>,
        hand: &str,
        gamma: Option<&Bound<'_, PyAny>>,
        resolution: Option<usize>,
        order: &str,
        units: &str,
    ) -> PyResult<Posed> {
        let hand = parse_hand(hand)?;
        let (frames, batched) = keypoint_frames(keypoints, order, units)?;
        let skels = skeletons(&frames, hand, batched)?;
        let meshes: Vec<RenderMesh> = if self.model.is_none() {
            if gamma.is_some_and(|g| !g.is_none()) {
                return Err(input("gamma: the LBS baseline has no shape code").into());
            }
            let t = &self.template;
            py.detach(|| skels.par_iter().map(|s| phrit::lbs::pose(t, s)).collect())
        } else {
            let gammas = self.gammas(gamma, skels.len())?;
            py.detach(|| -> Res<Vec<RenderMesh>> {
                let e = self.engine(resolution)?;
                skels
                    .par_iter()
                    .enumerate()
                    .map(|(i, s)| Ok(e.pose(s, &gammas[i.min(gammas.len() - 1)])?))
                    .collect()
            })?
        };
        Ok(posed_from_meshes(py, &meshes, hand, batched)?)
    }

    /// Poses one frame `(21, 3)` and writes it as `phrit pose --out PATH` does: glTF (`.glb`,
    /// `.gltf`) or OBJ, optionally `skinned` (the skeleton and weights, re-posable in Blender)
    /// and with a `texture` (PNG or JPEG). Returns the files written.
    #[pyo3(signature = (path, keypoints, hand="right", gamma=None, resolution=Some(160), skinned=false, texture=None, order="mediapipe", units="m"))]
    #[pyo3(
        text_signature = "(self, path, keypoints, hand='right', gamma=None, resolution=160, skinned=False, texture=None, order='mediapipe', units='m')"
    )]
    #[allow(clippy::too_many_arguments)]
    fn export(
        &self,
        py: Python<'_>,
        path: PathBuf,
        keypoints: &Bound<'_, PyAny>,
        hand: &str,
        gamma: Option<&Bound<'_, PyAny>>,
        resolution: Option<usize>,
        skinned: bool,
        texture: Option<PathBuf>,
        order: &str,
        units: &str,
    ) -> PyResult<Vec<PathBuf>> {
        let hand = parse_hand(hand)?;
        let (frames, batched) = keypoint_frames(keypoints, order, units)?;
        if batched {
            return Err(input("keypoints: export takes one (21, 3) frame").into());
        }
        let skel = skeletons(&frames, hand, false)?.remove(0);
        let gammas = match self.model {
            Some(_) => self.gammas(gamma, 1)?,
            None if gamma.is_some_and(|g| !g.is_none()) => {
                return Err(input("gamma: the LBS baseline has no shape code").into());
            }
            None => Vec::new(),
        };
        Ok(py.detach(|| -> Res<Vec<PathBuf>> {
            if phrit::export::Format::from_path(&path).is_none() {
                return Err(ExportError::UnknownFormat { path: path.clone() }.into());
            }
            let texture = texture.as_deref().map(Texture::from_file).transpose()?;
            let (mesh, skin) = match &self.model {
                Some(_) => {
                    let e = self.engine(resolution)?;
                    (e.pose(&skel, &gammas[0])?, skinned.then(|| e.skin(&skel)))
                }
                None => (
                    phrit::lbs::pose(&self.template, &skel),
                    skinned.then(|| phrit::export::skin_for(&self.template, &skel)),
                ),
            };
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

    /// Writes a clip `(T, 21, 3)` at `fps` as `phrit animate --out PATH` does: `.glb`/`.gltf`
    /// (`mode="skin"`: the skinned hand and a joint animation; `mode="morph"`: every frame's
    /// surface as morph targets), `.bvh`, or `.pc2` beside an `.obj` of the first frame. The
    /// clip is cleaned up first (outliers, one skeleton, then `smooth`: "offline", "one-euro"
    /// or "none"); one shape code `gamma` holds for every frame. Returns a summary dict
    /// (`frames`, `fps`, `vertices`, `files`, `bytes`).
    #[pyo3(signature = (path, keypoints, fps=30.0, hand="right", gamma=None, resolution=Some(160), mode="skin", smooth="offline", order="mediapipe", units="m"))]
    #[pyo3(
        text_signature = "(self, path, keypoints, fps=30.0, hand='right', gamma=None, resolution=160, mode='skin', smooth='offline', order='mediapipe', units='m')"
    )]
    #[allow(clippy::too_many_arguments)]
    fn animate<'py>(
        &self,
        py: Python<'py>,
        path: PathBuf,
        keypoints: &Bound<'py, PyAny>,
        fps: f32,
        hand: &str,
        gamma: Option<&Bound<'py, PyAny>>,
        resolution: Option<usize>,
        mode: &str,
        smooth: &str,
        order: &str,
        units: &str,
    ) -> PyResult<Bound<'py, PyDict>> {
        use phrit::animate::{Clip, Surface, Target};
        use phrit::motion::{CleanOptions, Smoothing};
        let hand = parse_hand(hand)?;
        if !(fps.is_finite() && fps > 0.0) {
            return Err(input(format!("fps: must be a positive number, not {fps}")).into());
        }
        let morph = match mode {
            "skin" => false,
            "morph" => true,
            m => return Err(input(format!("mode: {m:?} (expected skin or morph)")).into()),
        };
        let smoothing = match smooth {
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
            input(format!(
                "{}: unknown animation format (use .glb, .gltf, .bvh or .pc2)",
                path.display()
            ))
        })?;
        let (frames, _) = keypoint_frames(keypoints, order, units)?;
        // Every frame must make a skeleton before anything is cleaned or written.
        skeletons(&frames, hand, true)?;
        let gamma = match self.model {
            Some(_) => Some(self.gammas(gamma, 1)?.remove(0)),
            None if gamma.is_some_and(|g| !g.is_none()) => {
                return Err(input("gamma: the LBS baseline has no shape code").into());
            }
            None => None,
        };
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
            let surface = match (&self.model, gamma) {
                (Some(m), Some(g)) => Surface::phrit(m, &self.template, resolution, g)?,
                _ => Surface::Lbs,
            };
            Ok(phrit::animate::export(
                &path,
                target,
                &clip,
                &surface,
                &self.template,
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

    /// The mean training shape code, `(D,)` float32.
    fn mean_gamma<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        Ok(f32_array(
            py,
            self.loaded("mean_gamma")?.weights.mean_code(),
        ))
    }

    /// Training identity `n`'s shape code, `(D,)` float32.
    fn identity<'py>(&self, py: Python<'py>, n: usize) -> PyResult<Bound<'py, PyAny>> {
        Ok(f32_array(
            py,
            self.loaded("identity")?
                .gamma(Some(n))
                .map_err(Fail::from)?,
        ))
    }

    /// The shape code at `pca` (in standard deviations along the training codes' principal
    /// directions, largest first, as the studio's shape sliders), from the mean code.
    #[pyo3(signature = (pca))]
    fn shape<'py>(&self, py: Python<'py>, pca: &Bound<'py, PyAny>) -> PyResult<Bound<'py, PyAny>> {
        let space = self.space()?;
        let a = float_array(pca, "pca")?;
        if a.ndim() != 1 || a.len() > space.directions.len() {
            return Err(input(format!(
                "pca: expected at most {} values (one per principal direction), got shape {:?}",
                space.directions.len(),
                a.shape()
            ))
            .into());
        }
        let c: Vec<f32> = a.iter().map(|&x| x as f32).collect();
        if c.iter().any(|x| !x.is_finite()) {
            return Err(input("pca: non-finite values").into());
        }
        Ok(f32_array(py, space.code(&c, None)))
    }

    /// The shape space `shape()` uses: `mean` `(D,)`, `directions` `(K, D)`, `sigma` `(K,)`
    /// and `explained` (variance fractions, `(K,)`).
    fn shape_space<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let s = self.space()?;
        let d = PyDict::new(py);
        let k = s.directions.len();
        let dim = s.mean.len();
        d.set_item("mean", f32_array(py, s.mean.clone()))?;
        d.set_item(
            "directions",
            Array2::from_shape_vec((k, dim), s.directions.concat())
                .map_err(|e| input(e.to_string()))?
                .into_pyarray(py),
        )?;
        d.set_item("sigma", f32_array(py, s.sigma.clone()))?;
        d.set_item("explained", f32_array(py, s.explained.clone()))?;
        Ok(d)
    }

    /// Gradients of `L = sum(grad_vertices * pose(keypoints, gamma).vertices)` with respect to
    /// the keypoints (as given: same shape, order and units) and to `gamma`.
    ///
    /// `grad_vertices` is `(V, 3)` (or `(B, V, 3)` for a batch of keypoints) at the same
    /// `resolution` as the pose. The network is differentiated by the training framework's
    /// autodiff, the skeleton maths by central differences (the fitter's method). Returns
    /// `(grad_keypoints, grad_gamma)` as float32 arrays.
    #[pyo3(signature = (keypoints, gamma, grad_vertices, hand="right", resolution=160, order="mediapipe", units="m"))]
    #[allow(clippy::too_many_arguments)]
    fn pose_vjp<'py>(
        &self,
        py: Python<'py>,
        keypoints: &Bound<'py, PyAny>,
        gamma: Option<&Bound<'py, PyAny>>,
        grad_vertices: &Bound<'py, PyAny>,
        hand: &str,
        resolution: usize,
        order: &str,
        units: &str,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let model = self.loaded("pose_vjp")?;
        let hand = parse_hand(hand)?;
        let kp_order = parse_order(order)?;
        let scale = parse_units(units)?.to_metres();
        let (frames, batched) = keypoint_frames(keypoints, order, units)?;
        skeletons(&frames, hand, batched)?;
        let gammas = self.gammas(gamma, frames.len())?;
        let g = float_array(grad_vertices, "grad_vertices")?;
        let b = frames.len();
        let render = py.detach(|| self.engine(Some(resolution)))?;
        let v = render.view.source.len();
        let want: Vec<usize> = if batched { vec![b, v, 3] } else { vec![v, 3] };
        if g.shape() != want.as_slice() {
            return Err(input(format!(
                "grad_vertices: expected shape {want:?} (the posed vertices' at resolution \
                 {resolution}), got {:?}",
                g.shape()
            ))
            .into());
        }
        let flat: Vec<f32> = g.iter().map(|&x| x as f32).collect();
        if flat.iter().any(|x| !x.is_finite()) {
            return Err(input("grad_vertices: non-finite values").into());
        }
        let (dk, dg) = py.detach(|| -> Res<(Vec<f32>, Vec<f32>)> {
            let grad = {
                let mut cache = self.gradients.lock().unwrap_or_else(|e| e.into_inner());
                match cache.get(&resolution) {
                    Some(g) => Arc::clone(g),
                    None => {
                        let g = Arc::new(Mutex::new(PoseGradient::new(
                            model,
                            &self.template,
                            resolution,
                        )?));
                        cache.insert(resolution, Arc::clone(&g));
                        g
                    }
                }
            };
            let grad = grad.lock().unwrap_or_else(|e| e.into_inner());
            let (mut dk, mut dg) = (Vec::new(), Vec::new());
            for (i, f) in frames.iter().enumerate() {
                let rows: Vec<Vec3> = flat[i * v * 3..(i + 1) * v * 3]
                    .chunks_exact(3)
                    .map(Vec3::from_slice)
                    .collect();
                let dv = render.pull_back(&rows, hand);
                let out = grad.vjp(f, hand, &gammas[i.min(gammas.len() - 1)], &dv)?;
                // Back to the caller's order and units.
                let k = kp_order.from_mediapipe(&out.keypoints);
                dk.extend(k.iter().flat_map(|p| (*p * scale).to_array()));
                dg.push(out.gamma);
            }
            // One code for the batch: its gradient is the sum over frames.
            let dg = if gammas.len() == 1 && batched {
                let mut s = vec![0.0f32; dg[0].len()];
                for row in &dg {
                    for (a, b) in s.iter_mut().zip(row) {
                        *a += b;
                    }
                }
                s
            } else {
                dg.concat()
            };
            Ok((dk, dg))
        })?;
        let dk = if batched {
            Array3::from_shape_vec((b, NUM_KEYPOINTS, 3), dk)
                .expect("b × 21 × 3")
                .into_pyarray(py)
                .into_any()
        } else {
            Array2::from_shape_vec((NUM_KEYPOINTS, 3), dk)
                .expect("21 × 3")
                .into_pyarray(py)
                .into_any()
        };
        let d = model.weights.latent();
        let dg = if gammas.len() > 1 {
            Array2::from_shape_vec((b, d), dg)
                .expect("b × d")
                .into_pyarray(py)
                .into_any()
        } else {
            f32_array(py, dg)
        };
        Ok((dk, dg))
    }

    /// Fits the model to a point cloud (`(N, 3)` metres, optional `(N, 3)` normals), as
    /// `phrit fit`: returns a dict with `keypoints` (21, 3), `gamma`, `posed` (a `Posed` at
    /// `resolution`), `scores` and `energy` (dicts), `iterations`, `seconds`, `hypothesis`,
    /// `timed_out` and `warnings`. `keypoints` gives a starting pose (else the fit finds one).
    #[pyo3(signature = (points, normals=None, keypoints=None, iterations=150, hand="right", resolution=160, fit_resolution=64, time_limit=300.0, trim=0.0))]
    #[allow(clippy::too_many_arguments)]
    fn fit<'py>(
        &self,
        py: Python<'py>,
        points: &Bound<'py, PyAny>,
        normals: Option<&Bound<'py, PyAny>>,
        keypoints: Option<&Bound<'py, PyAny>>,
        iterations: usize,
        hand: &str,
        resolution: usize,
        fit_resolution: usize,
        time_limit: f64,
        trim: f32,
    ) -> PyResult<Bound<'py, PyDict>> {
        let hand = parse_hand(hand)?;
        if !(0.0..0.9).contains(&trim) {
            return Err(input("trim must be in 0..0.9").into());
        }
        if !(time_limit > 0.0 && time_limit.is_finite()) {
            return Err(input("time_limit must be a positive number of seconds").into());
        }
        let pts = rows3(points, "points")?;
        let nrm = match normals.filter(|n| !n.is_none()) {
            Some(n) => {
                let n = rows3(n, "normals")?;
                if n.len() != pts.len() {
                    return Err(input(format!(
                        "normals: {} rows for {} points",
                        n.len(),
                        pts.len()
                    ))
                    .into());
                }
                Some(n)
            }
            None => None,
        };
        let start = match keypoints.filter(|k| !k.is_none()) {
            Some(k) => {
                let (f, batched) = keypoint_frames(k, "mediapipe", "m")?;
                if batched {
                    return Err(input("keypoints: one (21, 3) starting pose").into());
                }
                Some(*skeletons(&f, hand, false)?[0].keypoints())
            }
            None => None,
        };
        let cloud = Cloud::from_points("points", pts, nrm).map_err(Fail::from)?;
        let lbs = self.model.is_none();
        let (result, mesh, scores, warnings) = py.detach(|| -> Res<_> {
            let fitter = {
                let mut cache = self.fitters.lock().unwrap_or_else(|e| e.into_inner());
                match cache.get(&fit_resolution) {
                    Some(f) => Arc::clone(f),
                    None => {
                        let f = match &self.model {
                            Some(m) => Fitter::phrit(m, &self.template, fit_resolution)?,
                            None => Fitter::lbs(&self.template),
                        };
                        let f = Arc::new(Mutex::new(f));
                        cache.insert(fit_resolution, Arc::clone(&f));
                        f
                    }
                }
            };
            let opts = FitOptions {
                hand,
                keypoints: start,
                iterations,
                time_limit: Duration::from_secs_f64(time_limit),
                trim,
                ..Default::default()
            };
            let result =
                fitter
                    .lock()
                    .unwrap_or_else(|e| e.into_inner())
                    .fit(&cloud, &opts, &mut |_| true)?;
            let skel = Skeleton::new(result.keypoints, result.hand)?;
            let mesh = match &result.gamma {
                Some(g) if !lbs => self.engine(Some(resolution))?.pose(&skel, g)?,
                _ => phrit::lbs::pose(&self.template, &skel),
            };
            let fitted = phrit::geometry::TriMesh {
                positions: mesh.positions.clone(),
                triangles: mesh.triangles.clone(),
            };
            let scores = phrit::fit::score(&fitted, &cloud);
            let warnings = phrit::fit::confidence_warnings(&scores, &result);
            Ok((result, mesh, scores, warnings))
        })?;
        let d = PyDict::new(py);
        d.set_item("keypoints", vec3s_array(py, &result.keypoints))?;
        d.set_item("hand", result.hand.name())?;
        match &result.gamma {
            Some(g) => d.set_item("gamma", f32_array(py, g.clone()))?,
            None => d.set_item("gamma", py.None())?,
        }
        d.set_item(
            "posed",
            Py::new(py, posed_from_meshes(py, &[mesh], result.hand, false)?)?,
        )?;
        d.set_item(
            "scores",
            json_to_py(py, &serde_json::to_value(scores).map_err(other)?)?,
        )?;
        d.set_item(
            "energy",
            json_to_py(py, &serde_json::to_value(result.terms).map_err(other)?)?,
        )?;
        d.set_item("iterations", result.iterations)?;
        d.set_item("seconds", result.seconds)?;
        d.set_item("hypothesis", result.hypothesis)?;
        d.set_item("timed_out", result.timed_out)?;
        d.set_item("warnings", warnings)?;
        Ok(d)
    }
}

impl Model {
    fn space(&self) -> Res<phrit::studio::ShapeSpace> {
        let m = self.loaded("shape")?;
        Ok(phrit::studio::ShapeSpace::from_codes(&m.weights.codes, 10))
    }
}

fn other(e: impl std::fmt::Display) -> Fail {
    Fail {
        kind: Kind::Other,
        msg: e.to_string(),
    }
}

/// A JSON value as Python objects (via the `json` module: exact for these small records).
fn json_to_py<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (v.to_string(),))
}

// --- Functions

/// The skeleton of keypoints `(21, 3)` (or `(B, 21, 3)`: every array gains a leading `B`).
///
/// Returns a dict: `lcs` `(16, 4, 4)` world-from-part-LCS matrices, `theta` (a list of 16
/// arrays, θ per part), `bone_lengths` `(20,)` (m), `flexion` and `abduction` `(20,)`
/// (radians, per bone in its parent's frame), `quaternions` `(20, 4)` (parent_from_bone,
/// xyzw), `spread` `(4,)`, `arch` `(3,)`, and `parts` (the part names).
#[pyfunction]
#[pyo3(signature = (keypoints, hand="right", order="mediapipe", units="m"))]
fn skeleton<'py>(
    py: Python<'py>,
    keypoints: &Bound<'py, PyAny>,
    hand: &str,
    order: &str,
    units: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let hand = parse_hand(hand)?;
    let (frames, batched) = keypoint_frames(keypoints, order, units)?;
    let skels = skeletons(&frames, hand, batched)?;
    let b = skels.len();
    let lead = |rest: &[usize]| -> Vec<usize> {
        if batched {
            [&[b][..], rest].concat()
        } else {
            rest.to_vec()
        }
    };
    let arr = |shape: Vec<usize>, data: Vec<f32>| -> PyResult<Bound<'py, PyAny>> {
        Ok(ArrayD::from_shape_vec(IxDyn(&shape), data)
            .map_err(|e| input(e.to_string()))?
            .into_pyarray(py)
            .into_any())
    };
    let per =
        |f: &dyn Fn(&Skeleton) -> Vec<f32>| -> Vec<f32> { skels.iter().flat_map(f).collect() };
    let d = PyDict::new(py);
    d.set_item(
        "lcs",
        arr(
            lead(&[NUM_PARTS, 4, 4]),
            per(&|s| {
                (0..NUM_PARTS)
                    .flat_map(|p| Mat4::from(s.world_from_lcs(p)).transpose().to_cols_array())
                    .collect()
            }),
        )?,
    )?;
    let theta = PyList::empty(py);
    for p in 0..NUM_PARTS {
        let t = per(&|s| s.theta(p));
        theta.append(arr(lead(&[t.len() / b]), t)?)?;
    }
    d.set_item("theta", theta)?;
    d.set_item(
        "bone_lengths",
        arr(lead(&[NUM_BONES]), per(&|s| s.bone_lengths().to_vec()))?,
    )?;
    d.set_item(
        "flexion",
        arr(
            lead(&[NUM_BONES]),
            per(&|s| (0..NUM_BONES).map(|k| s.bone_angles(k).flexion).collect()),
        )?,
    )?;
    d.set_item(
        "abduction",
        arr(
            lead(&[NUM_BONES]),
            per(&|s| (0..NUM_BONES).map(|k| s.bone_angles(k).abduction).collect()),
        )?,
    )?;
    d.set_item(
        "quaternions",
        arr(
            lead(&[NUM_BONES, 4]),
            per(&|s| {
                (0..NUM_BONES)
                    .flat_map(|k| s.parent_from_bone(k).to_array())
                    .collect()
            }),
        )?,
    )?;
    d.set_item("spread", arr(lead(&[4]), per(&|s| s.spread().to_vec()))?)?;
    d.set_item("arch", arr(lead(&[3]), per(&|s| s.arch().to_vec()))?)?;
    d.set_item("parts", PART_NAMES.to_vec())?;
    d.set_item("hand", hand.name())?;
    Ok(d)
}

/// Reads a keypoint file (or folder of per-frame files) in any format the CLI reads
/// (`format="auto"` detects it): MediaPipe, OpenPose, FreiHAND, HO-3D, InterHand2.6M,
/// DexYCB, HaMeR, and phrit pose/sequence JSON, `.jsonl`, `.npy` and `.npz`.
///
/// Returns a dict: `format`, `fps` (or None), `times` (`(T,)` or None), `notes` (what the
/// reader assumed), `hands` (`{side: {"keypoints": (T, 21, 3), "confidence": (T, 21)}}`,
/// mediapipe order, metres), and, when the file holds one hand (or `hand` picks one), that
/// track's `hand`, `keypoints` and `confidence` at the top level.
#[pyfunction]
#[pyo3(signature = (path, format="auto", hand=None, units=None, mirrored_image=false, min_confidence=0.0, select=None, fill_gaps=true))]
#[allow(clippy::too_many_arguments)]
fn read_keypoints<'py>(
    py: Python<'py>,
    path: PathBuf,
    format: &str,
    hand: Option<&str>,
    units: Option<&str>,
    mirrored_image: bool,
    min_confidence: f32,
    select: Option<String>,
    fill_gaps: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let opts = ReadOptions {
        format: match format {
            "auto" => None,
            f => Some(
                f.parse::<Format>()
                    .map_err(|e| input(format!("format: {e}")))?,
            ),
        },
        units: units.map(parse_units).transpose()?,
        hand: hand.map(parse_hand).transpose()?,
        mirrored_image,
        min_confidence,
        fill_gaps,
        select,
        ..ReadOptions::default()
    };
    let rec = py.detach(|| phrit::formats::read(&path, &opts).map_err(Fail::from))?;
    let d = PyDict::new(py);
    d.set_item("format", rec.format.name())?;
    d.set_item("fps", rec.fps)?;
    match &rec.times {
        Some(t) => d.set_item("times", f32_array(py, t.clone()))?,
        None => d.set_item("times", py.None())?,
    }
    d.set_item("notes", rec.notes.clone())?;
    let hands = PyDict::new(py);
    let track_dict = |t: &Track| -> PyResult<Bound<'py, PyDict>> {
        let h = PyDict::new(py);
        let n = t.frames.len();
        let kp: Vec<f32> = t
            .frames
            .iter()
            .flatten()
            .flat_map(|p| p.to_array())
            .collect();
        h.set_item(
            "keypoints",
            Array3::from_shape_vec((n, NUM_KEYPOINTS, 3), kp)
                .map_err(|e| input(e.to_string()))?
                .into_pyarray(py),
        )?;
        let c: Vec<f32> = t.confidence.iter().flatten().copied().collect();
        h.set_item(
            "confidence",
            Array2::from_shape_vec((t.confidence.len(), NUM_KEYPOINTS), c)
                .map_err(|e| input(e.to_string()))?
                .into_pyarray(py),
        )?;
        Ok(h)
    };
    for t in &rec.hands {
        hands.set_item(t.hand.name(), track_dict(t)?)?;
    }
    let chosen = match (rec.hands.as_slice(), opts.hand) {
        ([one], _) => Some(one),
        (_, Some(h)) => rec.track(h),
        _ => None,
    };
    if let Some(t) = chosen {
        let td = track_dict(t)?;
        d.set_item("hand", t.hand.name())?;
        d.set_item("keypoints", td.get_item("keypoints")?)?;
        d.set_item("confidence", td.get_item("confidence")?)?;
    }
    d.set_item("hands", hands)?;
    d.set_item("frames", rec.frame_count())?;
    Ok(d)
}

/// Writes keypoints (mediapipe order, metres) as a phrit file, atomically.
///
/// `(21, 3)`: a pose file in `order` and `units` (`.json`), or a one-frame `.npy`/`.npz`.
/// `(T, 21, 3)`: a sequence (`.json`, `.npz` or `.npy`; mediapipe order, metres) with
/// optional `fps` and `confidence` `(T, 21)`. Returns the files written.
#[pyfunction]
#[pyo3(signature = (path, keypoints, hand="right", order="mediapipe", units="m", fps=None, confidence=None))]
#[allow(clippy::too_many_arguments)]
fn write_pose(
    py: Python<'_>,
    path: PathBuf,
    keypoints: &Bound<'_, PyAny>,
    hand: &str,
    order: &str,
    units: &str,
    fps: Option<f32>,
    confidence: Option<&Bound<'_, PyAny>>,
) -> PyResult<Vec<PathBuf>> {
    let hand = parse_hand(hand)?;
    let file_order = parse_order(order)?;
    let file_units = parse_units(units)?;
    let (frames, batched) = keypoint_frames(keypoints, "mediapipe", "m")?;
    for (i, f) in frames.iter().enumerate() {
        if let Some(j) = f.iter().position(|p| !p.is_finite()) {
            return Err(input(format!("keypoints[{i}]: keypoint {j} is not finite")).into());
        }
    }
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let numpy_file = ext == "npz" || ext == "npy";
    if !batched && !numpy_file && confidence.is_none() && fps.is_none() {
        py.detach(|| phrit::pose_file::write(&path, &frames[0], hand, file_order, file_units))
            .map_err(|e| io_fail(&path, e))?;
        return Ok(vec![path]);
    }
    if file_order != KeypointOrder::Mediapipe || file_units != Units::M {
        return Err(
            input("sequences and NumPy files are written in mediapipe order and metres").into(),
        );
    }
    let mut track = Track::new(hand, frames);
    if let Some(c) = confidence.filter(|c| !c.is_none()) {
        let a = float_array(c, "confidence")?;
        let n = track.frames.len();
        if a.shape() != [n, NUM_KEYPOINTS] && !(n == 1 && a.shape() == [NUM_KEYPOINTS]) {
            return Err(input(format!(
                "confidence: expected shape ({n}, 21), got {:?}",
                a.shape()
            ))
            .into());
        }
        let v: Vec<f32> = a.iter().map(|&x| x as f32).collect();
        track.confidence = v
            .chunks_exact(NUM_KEYPOINTS)
            .map(|r| std::array::from_fn(|j| r[j]))
            .collect();
    }
    let mut rec = Recording::new(Format::Phrit);
    if let Some(f) = fps {
        if !(f > 0.0 && f.is_finite()) {
            return Err(input("fps must be a positive number").into());
        }
        rec.fps = Some(f);
    }
    rec.hands.push(track);
    Ok(py.detach(|| phrit::formats::write(&path, &rec, Format::Phrit).map_err(Fail::from))?)
}

/// Writes a mesh as glTF (`.glb`, `.gltf`) or OBJ (`.obj`), atomically, as `phrit pose` does.
///
/// `vertices` `(V, 3)` (metres), `faces` `(F, 3)` indices; optional `uv` `(V, 2)`,
/// `normals` `(V, 3)` (computed from the faces when None) and `texture` (a PNG or JPEG file).
/// Returns the files written.
#[pyfunction]
#[pyo3(signature = (path, vertices, faces, uv=None, texture=None, normals=None))]
fn export(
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

/// Reads a scan as `phrit fit --points` does: a PLY point cloud (normals optional) or a
/// PLY/OBJ mesh (its surface sampled), coordinates times `to_metres`. Returns a dict with
/// `points` and `normals` `(N, 3)` float32 (normals estimated when the file has none) and
/// `oriented` (whether the normals' signs are known).
#[pyfunction]
#[pyo3(signature = (path, to_metres=1.0))]
fn read_scan<'py>(py: Python<'py>, path: PathBuf, to_metres: f32) -> PyResult<Bound<'py, PyDict>> {
    if !(to_metres > 0.0 && to_metres.is_finite()) {
        return Err(input("to_metres must be a positive number").into());
    }
    if !path.exists() {
        return Err(Fail {
            kind: Kind::Missing,
            msg: format!("{}: no such file", path.display()),
        }
        .into());
    }
    let cloud = py.detach(|| Cloud::load(&path, to_metres).map_err(Fail::from))?;
    let d = PyDict::new(py);
    d.set_item("points", vec3s_array(py, &cloud.points))?;
    d.set_item("normals", vec3s_array(py, &cloud.normals))?;
    d.set_item("oriented", cloud.oriented)?;
    Ok(d)
}

/// The Rust engine's `phrit bench` rows (a JSON string) for `resolutions`, measured in this
/// process by the crate's `phrit::bench::run`, as `phrit bench --json` prints them.
#[pyfunction]
#[pyo3(signature = (resolutions=vec![160], frames=20))]
fn bench_engine(py: Python<'_>, resolutions: Vec<usize>, frames: usize) -> PyResult<String> {
    Ok(py.detach(|| -> Res<String> {
        let device = burn::tensor::Device::flex();
        let folder = phrit::engine::ModelFolder::open(None).map_err(other)?;
        let (framework, _, _) = phrit::train::load_model(folder.path(), &device).map_err(other)?;
        let weights = phrit::engine::Weights::load(folder.path())?;
        let t = Template::bundled().map_err(other)?;
        let opts = phrit::bench::BenchOptions {
            resolutions,
            frames,
            ..Default::default()
        };
        let rows = phrit::bench::run(&weights, &framework, &t, &opts, None);
        serde_json::to_string(&rows).map_err(other)
    })?)
}

/// Keypoints `(21, 3)` float32 (mediapipe order, metres) of the template's rest pose
/// (`name="rest"`) or of a named preset, for `hand` (a left hand is the mirror image): the
/// keypoints `phrit template [--preset NAME] [--hand left]` writes.
#[pyfunction]
#[pyo3(signature = (name="rest", hand="right"))]
fn preset<'py>(py: Python<'py>, name: &str, hand: &str) -> PyResult<Bound<'py, PyAny>> {
    use phrit::skeleton::kinematics::NamedPose;
    let hand = parse_hand(hand)?;
    let t = Template::bundled().map_err(other)?;
    let kp = if name == "rest" {
        *t.rest.keypoints()
    } else {
        let p = NamedPose::from_name(name).ok_or_else(|| {
            input(format!(
                "unknown preset {name:?} (expected rest or one of {})",
                preset_names().join(", ")
            ))
        })?;
        p.keypoints(&t.rest)
    };
    Ok(vec3s_array(py, &kp.map(|p| hand.mirror_point(p))))
}

fn preset_names() -> Vec<&'static str> {
    phrit::skeleton::kinematics::NamedPose::ALL
        .iter()
        .map(|p| p.name())
        .collect()
}

/// The names `preset()` takes: `"rest"` and the CLI's presets (`phrit presets`).
#[pyfunction]
fn presets() -> Vec<&'static str> {
    [&["rest"][..], &preset_names()].concat()
}

/// The number of threads the Rust side runs batches on.
#[pyfunction]
fn threads() -> usize {
    rayon::current_num_threads()
}

#[pymodule]
fn _phrit(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    let e = errors(py)?;
    m.add("Error", e.base.bind(py))?;
    m.add("InputError", e.input.bind(py))?;
    m.add("MissingFileError", e.missing.bind(py))?;
    m.add("FileError", e.file.bind(py))?;
    m.add_class::<Model>()?;
    m.add_class::<Posed>()?;
    m.add_function(wrap_pyfunction!(skeleton, m)?)?;
    m.add_function(wrap_pyfunction!(read_keypoints, m)?)?;
    m.add_function(wrap_pyfunction!(write_pose, m)?)?;
    m.add_function(wrap_pyfunction!(export, m)?)?;
    m.add_function(wrap_pyfunction!(bench_engine, m)?)?;
    m.add_function(wrap_pyfunction!(read_scan, m)?)?;
    m.add_function(wrap_pyfunction!(threads, m)?)?;
    m.add_function(wrap_pyfunction!(preset, m)?)?;
    m.add_function(wrap_pyfunction!(presets, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add("DEFAULT_RESOLUTION", phrit::engine::DEFAULT_RESOLUTION)?;
    Ok(())
}

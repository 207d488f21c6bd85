//! `phrit.Model`: the class, its caches (posings, gradients and fitters per resolution) and its
//! methods. Posing and the shape space are here; exporting (`export.rs`), the VJP (`vjp.rs`)
//! and fitting (`fitting.rs`) are in their own modules.

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use numpy::IntoPyArray;
use numpy::ndarray::Array2;
use phrit::Template;
use phrit::engine::LoadedModel;
use phrit::fit::{Fitter, PoseGradient};
use phrit::posing::Posing;
use phrit::template::RenderMesh;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};
use rayon::prelude::*;

use crate::convert::{f32_array, float_array, keypoint_frames, parse_hand, skeletons};
use crate::errors::{Fail, Kind, Res, input, missing_or, other};
use crate::export::{AnimateArgs, ExportArgs};
use crate::fitting::FitArgs;
use crate::posed::{Posed, posed_from_meshes};
use crate::vjp::VjpArgs;

/// A PHRIT hand model: the bundled one, a folder written by `phrit train`, or the LBS baseline.
///
/// `Model()` is the bundled model; `Model(path)` a model folder; `Model.lbs()` the
/// linear-blend-skinning baseline on the template (no shape code). Canonical meshes are
/// extracted once per resolution and cached (on disk, as the CLI does, and in this object).
#[pyclass(module = "phrit", frozen)]
pub struct Model {
    /// The bundled template.
    pub template: Template,
    /// The model (`None` for the LBS baseline).
    pub model: Option<LoadedModel>,
    posings: Mutex<HashMap<Option<usize>, Arc<Posing>>>,
    gradients: Mutex<HashMap<usize, Arc<Mutex<PoseGradient>>>>,
    fitters: Mutex<HashMap<usize, Arc<Mutex<Fitter>>>>,
}

impl Model {
    /// The loaded model, or an error naming `what` for the LBS baseline.
    pub fn loaded(&self, what: &str) -> Res<&LoadedModel> {
        self.model.as_ref().ok_or_else(|| {
            input(format!(
                "{what}: the LBS baseline has no shape code or learned surface"
            ))
        })
    }

    /// The posing at `resolution` (cached): PHRIT through the engine on the canonical mesh of
    /// that resolution, or LBS for the baseline (which has one, whatever the resolution).
    pub fn posing(&self, resolution: Option<usize>) -> Res<Arc<Posing>> {
        let key = self.model.as_ref().and(resolution);
        let mut cache = self.posings.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(p) = cache.get(&key) {
            return Ok(Arc::clone(p));
        }
        let p = Arc::new(match &self.model {
            Some(model) => Posing::phrit(model, &self.template, resolution)?,
            None => Posing::lbs(&self.template),
        });
        cache.insert(key, Arc::clone(&p));
        Ok(p)
    }

    /// Shape codes for a batch of `n` frames: the mean code, one `(D,)` code, or `(n, D)`.
    pub fn gammas(&self, gamma: Option<&Bound<'_, PyAny>>, n: usize) -> Res<Vec<Vec<f32>>> {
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

    /// One shape code for every frame (`None` for the LBS baseline, which takes none).
    pub fn one_gamma(&self, gamma: Option<&Bound<'_, PyAny>>) -> Res<Option<Vec<f32>>> {
        match self.model {
            Some(_) => Ok(Some(self.gammas(gamma, 1)?.remove(0))),
            None if gamma.is_some_and(|g| !g.is_none()) => {
                Err(input("gamma: the LBS baseline has no shape code"))
            }
            None => Ok(None),
        }
    }

    /// The pose gradient at `resolution` (cached).
    pub fn gradient(&self, resolution: usize) -> Res<Arc<Mutex<PoseGradient>>> {
        let model = self.loaded("pose_vjp")?;
        let mut cache = self.gradients.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(g) = cache.get(&resolution) {
            return Ok(Arc::clone(g));
        }
        let g = Arc::new(Mutex::new(PoseGradient::new(
            model,
            &self.template,
            resolution,
        )?));
        cache.insert(resolution, Arc::clone(&g));
        Ok(g)
    }

    /// The fitter deforming the canonical mesh at `fit_resolution` (cached).
    pub fn fitter(&self, fit_resolution: usize) -> Res<Arc<Mutex<Fitter>>> {
        let mut cache = self.fitters.lock().unwrap_or_else(|e| e.into_inner());
        if let Some(f) = cache.get(&fit_resolution) {
            return Ok(Arc::clone(f));
        }
        let f = match &self.model {
            Some(m) => Fitter::phrit(m, &self.template, fit_resolution)?,
            None => Fitter::lbs(&self.template),
        };
        let f = Arc::new(Mutex::new(f));
        cache.insert(fit_resolution, Arc::clone(&f));
        Ok(f)
    }

    /// The shape space of the training codes (`shape`, `shape_space`).
    fn space(&self) -> Res<phrit::studio::ShapeSpace> {
        let m = self.loaded("shape")?;
        Ok(phrit::studio::ShapeSpace::from_codes(&m.weights.codes, 10))
    }

    /// A model with empty caches.
    fn with(template: Template, model: Option<LoadedModel>) -> Model {
        Model {
            template,
            model,
            posings: Mutex::default(),
            gradients: Mutex::default(),
            fitters: Mutex::default(),
        }
    }
}

#[pymethods]
impl Model {
    /// Loads the bundled model (`path=None`) or the model folder `path`.
    #[new]
    #[pyo3(signature = (path=None))]
    fn new(py: Python<'_>, path: Option<PathBuf>) -> PyResult<Model> {
        let model = py.detach(|| -> Res<(Template, LoadedModel)> {
            let t = Template::bundled().map_err(other)?;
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
        Ok(Model::with(model.0, Some(model.1)))
    }

    /// The linear-blend-skinning baseline on the bundled template (no shape code).
    #[staticmethod]
    fn lbs() -> PyResult<Model> {
        let t = Template::bundled().map_err(other)?;
        Ok(Model::with(t, None))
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
    fn pose(
        &self,
        keypoints: &Bound<'_, PyAny>,
        hand: &str,
        gamma: Option<&Bound<'_, PyAny>>,
        resolution: Option<usize>,
        order: &str,
        units: &str,
    ) -> PyResult<Posed> {
        let py = keypoints.py();
        let hand = parse_hand(hand)?;
        let (frames, batched) = keypoint_frames(keypoints, order, units)?;
        let skels = skeletons(&frames, hand, batched)?;
        let gammas = match self.model {
            Some(_) => self.gammas(gamma, skels.len())?,
            None if gamma.is_some_and(|g| !g.is_none()) => {
                return Err(input("gamma: the LBS baseline has no shape code").into());
            }
            None => vec![Vec::new()],
        };
        let meshes: Vec<RenderMesh> = py.detach(|| -> Res<Vec<RenderMesh>> {
            let p = self.posing(resolution)?;
            skels
                .par_iter()
                .enumerate()
                .map(|(i, s)| Ok(p.pose(s, &gammas[i.min(gammas.len() - 1)])?))
                .collect()
        })?;
        Ok(posed_from_meshes(py, &meshes, hand, batched)?)
    }

    /// Poses one frame `(21, 3)` and writes it as `phrit pose --out PATH` does: glTF (`.glb`,
    /// `.gltf`) or OBJ, optionally `skinned` (the skeleton and weights, re-posable in Blender)
    /// and with a `texture` (PNG or JPEG). Returns the files written.
    #[pyo3(signature = (*args, **kwargs))]
    #[pyo3(
        text_signature = "(self, path, keypoints, hand='right', gamma=None, resolution=160, skinned=False, texture=None, order='mediapipe', units='m')"
    )]
    fn export<'py>(
        &self,
        args: &Bound<'py, PyTuple>,
        kwargs: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Vec<PathBuf>> {
        crate::export::pose_and_export(self, ExportArgs::bind(args, kwargs)?)
    }

    /// Writes a clip `(T, 21, 3)` at `fps` as `phrit animate --out PATH` does: `.glb`/`.gltf`
    /// (`mode="skin"`: the skinned hand and a joint animation; `mode="morph"`: every frame's
    /// surface as morph targets), `.bvh`, or `.pc2` beside an `.obj` of the first frame. The
    /// clip is cleaned up first (outliers, one skeleton, then `smooth`: "offline", "one-euro"
    /// or "none"); one shape code `gamma` holds for every frame. Returns a summary dict
    /// (`frames`, `fps`, `vertices`, `files`, `bytes`).
    #[pyo3(signature = (*args, **kwargs))]
    #[pyo3(
        text_signature = "(self, path, keypoints, fps=30.0, hand='right', gamma=None, resolution=160, mode='skin', smooth='offline', order='mediapipe', units='m')"
    )]
    fn animate<'py>(
        &self,
        args: &Bound<'py, PyTuple>,
        kwargs: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        crate::export::animate(self, AnimateArgs::bind(args, kwargs)?)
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
    #[pyo3(signature = (*args, **kwargs))]
    #[pyo3(
        text_signature = r#"($self, keypoints, gamma, grad_vertices, hand="right", resolution=160, order="mediapipe", units="m")"#
    )]
    fn pose_vjp<'py>(
        &self,
        args: &Bound<'py, PyTuple>,
        kwargs: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        crate::vjp::pose_vjp(self, VjpArgs::bind(args, kwargs)?)
    }

    /// Fits the model to a point cloud (`(N, 3)` metres, optional `(N, 3)` normals), as
    /// `phrit fit`: returns a dict with `keypoints` (21, 3), `gamma`, `posed` (a `Posed` at
    /// `resolution`), `scores` and `energy` (dicts), `iterations`, `seconds`, `hypothesis`,
    /// `timed_out` and `warnings`. `keypoints` gives a starting pose (else the fit finds one).
    #[pyo3(signature = (*args, **kwargs))]
    #[pyo3(
        text_signature = r#"($self, points, normals=None, keypoints=None, iterations=150, hand="right", resolution=160, fit_resolution=64, time_limit=300.0, trim=0.0)"#
    )]
    fn fit<'py>(
        &self,
        args: &Bound<'py, PyTuple>,
        kwargs: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        crate::fitting::fit(self, FitArgs::bind(args, kwargs)?)
    }

    /// Detects and fits every hand of a photo (an `(H, W, 3)` uint8 RGB array, unmirrored),
    /// one of each side, as `phrit fit --image` does: each fitted to its 2D landmarks with its
    /// world landmarks as the 3D prior (`world=False`: the 2D landmarks alone), in the
    /// coordinates of `camera` (a `K.json` path or a dict with `fx`, `fy`, `cx`, `cy`; default:
    /// the default camera of the image's size). `hand` keeps one side. `boxes` (at most two
    /// `(x0, y0, x1, y1)` pixel boxes, one hand each) fits the hand in each box instead, for
    /// hands the palm detector misses (`hand` then names a single box's side). `proportions`,
    /// the hand's own keypoints in any pose (`(21, 3)` metres, MediaPipe order, of a right
    /// hand, or `(keypoints, "left")`; or a list of such pairs, one of each side, each hand
    /// taking its side's and else the other's mirrored), binds the fits' bone lengths and palm
    /// shape (the pose is found, the depth follows); a personal model gives its own. Returns
    /// one dict per hand: `detect`'s keys plus `keypoints3d` `(21, 3)` metres (x right, y down, z forward),
    /// `bone_lengths`, `reprojection_px`, `mean_reprojection_px` and `posed`.
    #[pyo3(signature = (*args, **kwargs))]
    #[pyo3(
        text_signature = r#"($self, image, camera=None, hand=None, min_confidence=0.3, world=True, resolution=160, boxes=None, proportions=None)"#
    )]
    fn fit_image<'py>(
        &self,
        args: &Bound<'py, PyTuple>,
        kwargs: Option<&Bound<'py, PyDict>>,
    ) -> PyResult<Bound<'py, PyList>> {
        crate::track::fit_image(self, crate::track::FitImageArgs::bind(args, kwargs)?)
    }
}

//! Fitting: `Model.fit` (the model to a point cloud, as `phrit fit`) and `read_scan` (a scan as
//! `phrit fit --points` reads it).

use std::path::PathBuf;
use std::time::Duration;

use phrit::fit::{Cloud, FitOptions};
use phrit::skeleton::Skeleton;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use crate::convert::{
    f32_array, json_to_py, keypoint_frames, parse_hand, rows3, skeletons, vec3s_array,
};
use crate::errors::{Fail, Kind, Res, input, other};
use crate::model::Model;
use crate::posed::posed_from_meshes;
use crate::signature::Signature;

/// `Model.fit`'s arguments.
pub struct FitArgs<'py> {
    points: Bound<'py, PyAny>,
    normals: Option<Bound<'py, PyAny>>,
    keypoints: Option<Bound<'py, PyAny>>,
    iterations: usize,
    hand: String,
    resolution: usize,
    fit_resolution: usize,
    time_limit: f64,
    trim: f32,
}

impl<'py> FitArgs<'py> {
    const SIGNATURE: Signature = Signature {
        name: "Model.fit",
        params: &[
            "points",
            "normals",
            "keypoints",
            "iterations",
            "hand",
            "resolution",
            "fit_resolution",
            "time_limit",
            "trim",
        ],
        required: 1,
    };

    /// Binds a call's arguments (defaults as in the text signature).
    pub fn bind(args: &Bound<'py, PyTuple>, kwargs: Option<&Bound<'py, PyDict>>) -> PyResult<Self> {
        let a = Self::SIGNATURE.bind(args, kwargs)?;
        Ok(FitArgs {
            points: a.req("points")?,
            normals: a.or("normals", None)?,
            keypoints: a.or("keypoints", None)?,
            iterations: a.or("iterations", 150)?,
            hand: a.or("hand", "right".into())?,
            resolution: a.or("resolution", 160)?,
            fit_resolution: a.or("fit_resolution", 64)?,
            time_limit: a.or("time_limit", 300.0)?,
            trim: a.or("trim", 0.0)?,
        })
    }

    /// The checked inputs: the cloud, the fit's options and the starting pose.
    fn inputs(&self) -> PyResult<(Cloud, FitOptions)> {
        let hand = parse_hand(&self.hand)?;
        let trim = self.trim;
        if !(0.0..0.9).contains(&trim) {
            return Err(input("trim must be in 0..0.9").into());
        }
        let time_limit = self.time_limit;
        if !(time_limit > 0.0 && time_limit.is_finite()) {
            return Err(input("time_limit must be a positive number of seconds").into());
        }
        let pts = rows3(&self.points, "points")?;
        let nrm = match &self.normals {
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
        let start = match &self.keypoints {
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
        let opts = FitOptions {
            hand,
            keypoints: start,
            iterations: self.iterations,
            time_limit: Duration::from_secs_f64(time_limit),
            trim,
            ..Default::default()
        };
        Ok((cloud, opts))
    }
}

/// `Model.fit`: fits the model to a point cloud as `phrit fit` does; the result dict.
pub fn fit<'py>(model: &Model, a: FitArgs<'py>) -> PyResult<Bound<'py, PyDict>> {
    let py = a.points.py();
    let (cloud, opts) = a.inputs()?;
    let (resolution, fit_resolution) = (a.resolution, a.fit_resolution);
    let lbs = model.model.is_none();
    let (result, mesh, scores, warnings) = py.detach(|| -> Res<_> {
        let fitter = model.fitter(fit_resolution)?;
        let result =
            fitter
                .lock()
                .unwrap_or_else(|e| e.into_inner())
                .fit(&cloud, &opts, &mut |_| true)?;
        let skel = Skeleton::new(result.keypoints, result.hand)?;
        let gamma = result.gamma.clone().filter(|_| !lbs).unwrap_or_default();
        let mesh = model.posing(Some(resolution))?.pose(&skel, &gamma)?;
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

/// Reads a scan as `phrit fit --points` does: a PLY point cloud (normals optional) or a
/// PLY/OBJ mesh (its surface sampled), coordinates times `to_metres`. Returns a dict with
/// `points` and `normals` `(N, 3)` float32 (normals estimated when the file has none) and
/// `oriented` (whether the normals' signs are known).
#[pyfunction]
#[pyo3(signature = (path, to_metres=1.0))]
pub fn read_scan<'py>(
    py: Python<'py>,
    path: PathBuf,
    to_metres: f32,
) -> PyResult<Bound<'py, PyDict>> {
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

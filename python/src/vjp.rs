//! `Model.pose_vjp`: the vector-Jacobian product of the posed vertices with respect to the
//! keypoints and the shape code, for autodiff frameworks (PyTorch) on the Python side.

use glam::Vec3;
use numpy::IntoPyArray;
use numpy::ndarray::{Array2, Array3};
use phrit::skeleton::NUM_KEYPOINTS;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use crate::convert::{
    f32_array, float_array, keypoint_frames, parse_hand, parse_order, parse_units, skeletons,
};
use crate::errors::{Res, input};
use crate::model::Model;
use crate::signature::Signature;

/// `Model.pose_vjp`'s arguments.
pub struct VjpArgs<'py> {
    keypoints: Bound<'py, PyAny>,
    gamma: Option<Bound<'py, PyAny>>,
    grad_vertices: Bound<'py, PyAny>,
    hand: String,
    resolution: usize,
    order: String,
    units: String,
}

impl<'py> VjpArgs<'py> {
    const SIGNATURE: Signature = Signature {
        name: "Model.pose_vjp",
        params: &[
            "keypoints",
            "gamma",
            "grad_vertices",
            "hand",
            "resolution",
            "order",
            "units",
        ],
        required: 3,
    };

    /// Binds a call's arguments (defaults as in the text signature).
    pub fn bind(args: &Bound<'py, PyTuple>, kwargs: Option<&Bound<'py, PyDict>>) -> PyResult<Self> {
        let a = Self::SIGNATURE.bind(args, kwargs)?;
        Ok(VjpArgs {
            keypoints: a.req("keypoints")?,
            gamma: a.req("gamma")?,
            grad_vertices: a.req("grad_vertices")?,
            hand: a.or("hand", "right".into())?,
            resolution: a.or("resolution", 160)?,
            order: a.or("order", "mediapipe".into())?,
            units: a.or("units", "m".into())?,
        })
    }
}

/// `Model.pose_vjp`: `(grad_keypoints, grad_gamma)` of `L = sum(grad_vertices * vertices)`.
pub fn pose_vjp<'py>(
    model: &Model,
    a: VjpArgs<'py>,
) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
    let py = a.keypoints.py();
    let loaded = model.loaded("pose_vjp")?;
    let hand = parse_hand(&a.hand)?;
    let kp_order = parse_order(&a.order)?;
    let scale = parse_units(&a.units)?.to_metres();
    let (frames, batched) = keypoint_frames(&a.keypoints, &a.order, &a.units)?;
    skeletons(&frames, hand, batched)?;
    let gammas = model.gammas(a.gamma.as_ref(), frames.len())?;
    let g = float_array(&a.grad_vertices, "grad_vertices")?;
    let (b, resolution) = (frames.len(), a.resolution);
    let posing = py.detach(|| model.posing(Some(resolution)))?;
    let render = posing
        .render_engine()
        .ok_or_else(|| input("pose_vjp: the LBS baseline has no learned surface"))?;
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
        let grad = model.gradient(resolution)?;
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
    let d = loaded.weights.latent();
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

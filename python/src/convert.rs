//! Conversions: the names (`hand`, `order`, `units`), NumPy arrays and array-likes in, keypoint
//! frames and their skeletons, and arrays and JSON records out.

use glam::Vec3;
use numpy::ndarray::{Array1, Array2, ArrayD};
use numpy::{AllowTypeChange, IntoPyArray, PyArrayLikeDyn};
use phrit::Hand;
use phrit::pose_file::Units;
use phrit::skeleton::{KeypointOrder, NUM_KEYPOINTS, Skeleton};
use pyo3::prelude::*;

use crate::errors::{Res, input};

/// `hand`: `"left"` or `"right"`.
pub fn parse_hand(s: &str) -> Res<Hand> {
    s.parse().map_err(|e: String| input(format!("hand: {e}")))
}

/// `order`: `mediapipe`, `biomech` or `mano`.
pub fn parse_order(s: &str) -> Res<KeypointOrder> {
    s.parse().map_err(|e| input(format!("order: {e}")))
}

/// `units`: `m`, `cm` or `mm`.
pub fn parse_units(s: &str) -> Res<Units> {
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
pub fn float_array(obj: &Bound<'_, PyAny>, what: &str) -> Res<ArrayD<f64>> {
    let a: PyArrayLikeDyn<'_, f64, AllowTypeChange> = obj
        .extract()
        .map_err(|e| input(format!("{what}: expected an array of numbers ({e})")))?;
    Ok(a.as_array().to_owned())
}

/// Keypoint frames from `(21, 3)` or `(B, 21, 3)` in `order` and `units`, as mediapipe order
/// in metres; `true` when batched.
pub fn keypoint_frames(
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
pub fn skeletons(
    frames: &[[Vec3; NUM_KEYPOINTS]],
    hand: Hand,
    batched: bool,
) -> Res<Vec<Skeleton>> {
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
pub fn rows3(obj: &Bound<'_, PyAny>, what: &str) -> Res<Vec<Vec3>> {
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

/// Points as an `(n, 3)` float32 array.
pub fn vec3s_array<'py>(py: Python<'py>, v: &[Vec3]) -> Bound<'py, PyAny> {
    let flat: Vec<f32> = v.iter().flat_map(|p| p.to_array()).collect();
    Array2::from_shape_vec((v.len(), 3), flat)
        .expect("n × 3 values")
        .into_pyarray(py)
        .into_any()
}

/// Values as a `(n,)` float32 array.
pub fn f32_array<'py>(py: Python<'py>, v: Vec<f32>) -> Bound<'py, PyAny> {
    Array1::from_vec(v).into_pyarray(py).into_any()
}

/// A JSON value as Python objects (via the `json` module: exact for these small records).
pub fn json_to_py<'py>(py: Python<'py>, v: &serde_json::Value) -> PyResult<Bound<'py, PyAny>> {
    py.import("json")?.call_method1("loads", (v.to_string(),))
}

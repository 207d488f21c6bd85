//! The skeleton and the presets: `skeleton` (the part frames, angles and bone lengths of
//! keypoints), `preset` and `presets` (the CLI's named poses).

use glam::Mat4;
use numpy::IntoPyArray;
use numpy::ndarray::{ArrayD, IxDyn};
use phrit::Template;
use phrit::skeleton::topology::{NUM_BONES, PART_NAMES};
use phrit::skeleton::{NUM_PARTS, Skeleton};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::convert::{keypoint_frames, parse_hand, skeletons, vec3s_array};
use crate::errors::{input, other};

/// The skeleton of keypoints `(21, 3)` (or `(B, 21, 3)`: every array gains a leading `B`).
///
/// Returns a dict: `lcs` `(16, 4, 4)` world-from-part-LCS matrices, `theta` (a list of 16
/// arrays, θ per part), `bone_lengths` `(20,)` (m), `flexion` and `abduction` `(20,)`
/// (radians, per bone in its parent's frame), `quaternions` `(20, 4)` (parent_from_bone,
/// xyzw), `spread` `(4,)`, `arch` `(3,)`, and `parts` (the part names).
#[pyfunction]
#[pyo3(signature = (keypoints, hand="right", order="mediapipe", units="m"))]
pub fn skeleton<'py>(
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

/// Keypoints `(21, 3)` float32 (mediapipe order, metres) of the template's rest pose
/// (`name="rest"`) or of a named preset, for `hand` (a left hand is the mirror image): the
/// keypoints `phrit template [--preset NAME] [--hand left]` writes.
#[pyfunction]
#[pyo3(signature = (name="rest", hand="right"))]
pub fn preset<'py>(py: Python<'py>, name: &str, hand: &str) -> PyResult<Bound<'py, PyAny>> {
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

/// The CLI's preset names.
fn preset_names() -> Vec<&'static str> {
    phrit::skeleton::kinematics::NamedPose::ALL
        .iter()
        .map(|p| p.name())
        .collect()
}

/// The names `preset()` takes: `"rest"` and the CLI's presets (`phrit presets`).
#[pyfunction]
pub fn presets() -> Vec<&'static str> {
    [&["rest"][..], &preset_names()].concat()
}

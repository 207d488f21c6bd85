//! `retarget`: a keypoint clip onto a character's own rigged hand, as `phrit retarget` does
//! (the crate's `retarget` module): the character's file written back with the animation
//! added, BVH with its bone names, and a report of the bones found and how closely the rig
//! follows the clip.

use std::path::PathBuf;

use phrit::animate::Clip;
use phrit::retarget as rt;
use phrit::retarget::{HandChoice, RetargetError, RetargetOptions, Rig, SolveOptions};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use crate::convert::{json_to_py, keypoint_frames, parse_hand};
use crate::errors::{Fail, Kind, Res, input, missing_or};
use crate::signature::Signature;

impl From<RetargetError> for Fail {
    fn from(e: RetargetError) -> Fail {
        let kind = match &e {
            RetargetError::File(f) => match f.io_kind() {
                Some(_) => missing_or(std::path::Path::new(f.path()), Kind::File),
                None => Kind::Input,
            },
            _ => Kind::Input,
        };
        Fail {
            kind,
            msg: e.to_string(),
        }
    }
}

/// `retarget`'s arguments.
struct RetargetArgs<'py> {
    keypoints: Bound<'py, PyAny>,
    rig: PathBuf,
    out: Option<PathBuf>,
    bvh: Option<PathBuf>,
    hand: String,
    fps: f32,
    rig_hands: String,
    bone_map: Option<PathBuf>,
    wrist: bool,
    limits: bool,
    contacts: bool,
    order: String,
    units: String,
}

const SIGNATURE: Signature = Signature {
    name: "retarget",
    params: &[
        "keypoints",
        "rig",
        "out",
        "bvh",
        "hand",
        "fps",
        "rig_hands",
        "bone_map",
        "wrist",
        "limits",
        "contacts",
        "order",
        "units",
    ],
    required: 2,
};

impl<'py> RetargetArgs<'py> {
    fn bind(args: &Bound<'py, PyTuple>, kwargs: Option<&Bound<'py, PyDict>>) -> PyResult<Self> {
        let a = SIGNATURE.bind(args, kwargs)?;
        Ok(RetargetArgs {
            keypoints: a.req("keypoints")?,
            rig: a.req("rig")?,
            out: a.or("out", None)?,
            bvh: a.or("bvh", None)?,
            hand: a.or("hand", "right".into())?,
            fps: a.or("fps", 30.0)?,
            rig_hands: a.or("rig_hands", "auto".into())?,
            bone_map: a.or("bone_map", None)?,
            wrist: a.or("wrist", true)?,
            limits: a.or("limits", false)?,
            contacts: a.or("contacts", true)?,
            order: a.or("order", "mediapipe".into())?,
            units: a.or("units", "m".into())?,
        })
    }
}

/// Retargets `keypoints` (`(F, 21, 3)` or one pose `(21, 3)`, of `hand`, at `fps`) onto the
/// rigged character in `rig` (.glb, .vrm, .gltf), as `phrit retarget` does.
///
/// `out`: the character's file with the animation added; `bvh`: BVH with its bone names;
/// `rig_hands`: `auto`, `left`, `right` or `both`; `bone_map`: a map file instead of finding
/// the bones; `wrist`, `limits`, `contacts` as the CLI's `--no-wrist`, `--limits`,
/// `--no-contacts`. Returns a dict: `found_by`, `map` (node names per side), `hands` (per
/// driven hand: `hand`, `source`, `median_deg`, `worst_deg`), `frames`, `notes`, `files`.
#[pyfunction]
#[pyo3(signature = (*args, **kwargs))]
#[pyo3(
    text_signature = "(keypoints, rig, out=None, bvh=None, hand='right', fps=30.0, rig_hands='auto', bone_map=None, wrist=True, limits=False, contacts=True, order='mediapipe', units='m')"
)]
pub fn retarget<'py>(
    args: &Bound<'py, PyTuple>,
    kwargs: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let py = args.py();
    let a = RetargetArgs::bind(args, kwargs)?;
    let hand = parse_hand(&a.hand)?;
    if !(a.fps.is_finite() && a.fps > 0.0) {
        return Err(input(format!("fps: must be a positive number, not {}", a.fps)).into());
    }
    let hands = match a.rig_hands.as_str() {
        "auto" => HandChoice::Auto,
        "both" => HandChoice::Both,
        h => HandChoice::One(parse_hand(h).map_err(|_| {
            input(format!(
                "rig_hands: {h:?} (expected auto, left, right or both)"
            ))
        })?),
    };
    let (frames, _) = keypoint_frames(&a.keypoints, &a.order, &a.units)?;
    let (rig_path, out, bvh, bone_map) = (a.rig, a.out, a.bvh, a.bone_map);
    let opts = RetargetOptions {
        hands,
        solve: SolveOptions {
            wrist: a.wrist,
            limits: a.limits,
            contacts: a.contacts,
        },
    };
    let fps = a.fps;
    let report = py.detach(move || -> Res<serde_json::Value> {
        let times: Vec<f32> = (0..frames.len()).map(|f| f as f32 / fps).collect();
        let clip = Clip::new(hand, &frames, &times).map_err(|e| input(e.to_string()))?;
        let rig = Rig::open(&rig_path)?;
        if let Some(out) = &out {
            rt::write::check_destination(&rig, &rig_path, out)?;
        }
        let map = match &bone_map {
            Some(p) => {
                let text = std::fs::read_to_string(p).map_err(|e| Fail {
                    kind: missing_or(p, Kind::File),
                    msg: format!("{}: {e}", p.display()),
                })?;
                rt::map::from_map_file(&rig, &text, &p.display().to_string())?
            }
            None => rt::map::find(&rig)?,
        };
        let result = rt::retarget(&rig, &map, std::slice::from_ref(&clip), &opts)?;
        let files: Vec<String> = rt::write::save(
            &rig,
            &map,
            &result,
            out.as_deref(),
            bvh.as_deref(),
            1.0 / fps,
        )?
        .iter()
        .map(|p| p.display().to_string())
        .collect();
        let hands: Vec<serde_json::Value> = result
            .hands
            .iter()
            .map(|d| {
                serde_json::json!({
                    "hand": d.rig.bones.hand.name(),
                    "source": d.source.name(),
                    "median_deg": d.agreement.median_deg,
                    "worst_deg": d.agreement.worst_deg,
                })
            })
            .collect();
        Ok(serde_json::json!({
            "found_by": map.found_by,
            "map": map.to_file(&rig),
            "hands": hands,
            "frames": result.times.len(),
            "notes": result.notes,
            "files": files,
        }))
    })?;
    Ok(json_to_py(py, &report)?.cast_into::<PyDict>()?)
}

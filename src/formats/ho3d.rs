//! HO-3D and H2O-3D annotation pickles (`meta/*.pkl`): a dict with `handJoints3D` (21×3, MANO
//! joint order with the tips appended thumb..pinky) — or `rightHandJoints3D` /
//! `leftHandJoints3D` for H2O-3D's two hands — in metres, in OpenGL camera axes (y up, the hand
//! along −z; the HO-3D README and `project_3D_points` in its `vis_utils.py`). phrit reads them
//! in camera axes x right, y down, z forward (y and z negated, a rotation, so sides are kept),
//! and projects with `camMat` for image pixels. The evaluation split's `handJoints3D` is only
//! the root joint, which phrit cannot use.

use glam::{Mat3, Vec2, Vec3};

use super::error::{FormatError, invalid};
use super::freihand::project;
use super::joints::JointOrder;
use super::npy::NdArray;
use super::pickle::{Id, Node, Pickle};
use super::recording::{ImageSpace, ImageTrack};
use super::{Format, ReadOptions, Recording, Track};
use crate::hand::Hand;
use crate::skeleton::NUM_KEYPOINTS;

/// The joint keys, with the side each holds.
const KEYS: [(&str, Hand); 3] = [
    ("handJoints3D", Hand::Right),
    ("rightHandJoints3D", Hand::Right),
    ("leftHandJoints3D", Hand::Left),
];

/// True when the pickle's root dict has HO-3D joint keys.
pub(crate) fn looks_like(p: &Pickle) -> bool {
    KEYS.iter().any(|(k, _)| p.get(p.root(), k).is_some())
}

/// OpenGL camera axes → x right, y down, z forward.
fn from_opengl(p: Vec3) -> Vec3 {
    Vec3::new(p.x, -p.y, -p.z)
}

fn joints(a: &NdArray, key: &str) -> Result<[Vec3; NUM_KEYPOINTS], String> {
    match a.squeezed_shape() {
        [21, 3] => {}
        [3] => {
            return Err(format!(
                "{key} is only the root joint (HO-3D's evaluation split); phrit needs all 21 joints"
            ));
        }
        s => return Err(format!("{key} has shape {s:?}, expected 21×3")),
    }
    let raw: Vec<Vec3> = a
        .data
        .chunks_exact(3)
        .map(|c| Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32))
        .collect();
    JointOrder::Mano
        .to_mediapipe(&raw)
        .map(|m| m.map(from_opengl))
}

/// Reads one HO-3D frame from pickle bytes (a `.pkl`, or the pickle of an object `.npy`).
pub(crate) fn parse_pickle(
    p: &Pickle,
    name: &str,
    opts: &ReadOptions,
) -> Result<Recording, FormatError> {
    let root = p.root();
    if !matches!(p.node(root), Node::Dict(_)) {
        return Err(invalid(name, "the pickle is not a dict"));
    }
    let cam = p
        .get(root, "camMat")
        .and_then(|id| p.array(id))
        .filter(|a| a.data.len() == 9)
        .map(|a| {
            let d: Vec<f32> = a.data.iter().map(|&x| x as f32).collect();
            Mat3::from_cols_slice(&d).transpose()
        });
    let mut rec = Recording::new(Format::Ho3d);
    // A `side` ("left" / "right") says which hand `handJoints3D` is (HO-3D's own files hold
    // right hands only and say nothing).
    let file_side = match p.get(root, "side").map(|id| p.text(id)) {
        None => None,
        Some(Some(t)) => Some(
            t.parse::<Hand>()
                .map_err(|e| invalid(name, format!("\"side\": {e}")))?,
        ),
        Some(None) => return Err(invalid(name, "\"side\" is not a string")),
    };
    for (key, side) in KEYS {
        let Some(id) = p.get(root, key) else { continue };
        let hand = if key == "handJoints3D" {
            opts.hand.or(file_side).unwrap_or(side)
        } else {
            side
        };
        rec.hands
            .push(track(p, id, key, hand, cam).map_err(|e| invalid(name, e))?);
    }
    if rec.hands.is_empty() {
        return Err(invalid(
            name,
            format!("no handJoints3D (keys: {})", p.keys(root).join(", ")),
        ));
    }
    if let (Some(f), Some(h)) = (file_side, opts.hand)
        && f != h
    {
        rec.notes.push(format!(
            "the file says \"side\": \"{f}\"; read as the {h} hand (--hand)"
        ));
    }
    Ok(rec)
}

fn track(p: &Pickle, id: Id, key: &str, hand: Hand, cam: Option<Mat3>) -> Result<Track, String> {
    if matches!(p.node(id), Node::None) {
        // A frame without an annotation: missing, to be filled from its neighbours.
        return Ok(Track::missing(hand, 1));
    }
    let a = p
        .array(id)
        .ok_or_else(|| format!("{key} is not a numeric array"))?;
    let kp = joints(&a, key)?;
    let mut t = Track::new(hand, vec![kp]);
    if let Some(k) = cam {
        let img: [Vec2; NUM_KEYPOINTS] = kp.map(|q| project(k, q));
        t.image = Some(ImageTrack {
            space: ImageSpace::Pixels,
            points: vec![img],
        });
    }
    Ok(t)
}

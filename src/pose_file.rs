//! Keypoint (pose) files: JSON in a named order and unit, or a bare 21×3 array.
//!
//! ```json
//! {"order": "mediapipe", "units": "m", "hand": "right", "keypoints": [[x, y, z], ...21]}
//! ```
//! `order` is `mediapipe` (default), `biomech` or `mano`; `units` is `m` (default), `cm` or
//! `mm`; `hand` is `right` (default) or `left`. A bare `[[x, y, z], ...]` array is read as
//! mediapipe order in metres. Keypoints are returned in mediapipe order, in metres.

use std::path::Path;

use glam::Vec3;
use serde_json::Value;
use thiserror::Error;

use crate::hand::Hand;
use crate::skeleton::{KeypointOrder, NUM_KEYPOINTS};

/// Largest pose file accepted (a pose needs a few kB).
pub const MAX_POSE_FILE_BYTES: u64 = 4 << 20;

/// A problem with a pose file; `problem` says what, `path` names the file.
#[derive(Debug, Error)]
#[error("{path}: {problem}")]
pub struct PoseFileError {
    /// The file (or `"<input>"` for in-memory text).
    pub path: String,
    /// What is wrong.
    pub problem: String,
}

/// Length units a pose file may use.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Units {
    /// Metres.
    #[default]
    M,
    /// Centimetres.
    Cm,
    /// Millimetres.
    Mm,
}

impl Units {
    /// Metres per unit.
    pub fn to_metres(self) -> f32 {
        match self {
            Units::M => 1.0,
            Units::Cm => 0.01,
            Units::Mm => 0.001,
        }
    }

    /// The name used in files.
    pub fn name(self) -> &'static str {
        match self {
            Units::M => "m",
            Units::Cm => "cm",
            Units::Mm => "mm",
        }
    }
}

/// A parsed pose file.
#[derive(Clone, Debug, PartialEq)]
pub struct PoseFile {
    /// Keypoints in mediapipe order, metres.
    pub keypoints: [Vec3; NUM_KEYPOINTS],
    /// The hand the file declares (`None` for a bare array or when the key is absent).
    pub hand: Option<Hand>,
}

/// Reads a pose file.
pub fn read(path: &Path) -> Result<PoseFile, PoseFileError> {
    let name = path.display().to_string();
    let err = |problem: String| PoseFileError {
        path: name.clone(),
        problem,
    };
    let len = std::fs::metadata(path)
        .map_err(|e| err(format!("cannot read: {e}")))?
        .len();
    if len > MAX_POSE_FILE_BYTES {
        return Err(err(format!(
            "too large for a pose file ({len} bytes; limit {MAX_POSE_FILE_BYTES})"
        )));
    }
    let text = std::fs::read_to_string(path).map_err(|e| err(format!("cannot read: {e}")))?;
    parse(&text, &name)
}

/// Parses pose JSON; `name` labels errors.
pub fn parse(text: &str, name: &str) -> Result<PoseFile, PoseFileError> {
    let err = |problem: String| PoseFileError {
        path: name.to_string(),
        problem,
    };
    let value: Value =
        serde_json::from_str(text).map_err(|e| err(format!("not valid JSON: {e}")))?;
    let (points, order, units, hand) = match &value {
        Value::Array(_) => (&value, KeypointOrder::Mediapipe, Units::M, None),
        Value::Object(map) => {
            for key in map.keys() {
                if !matches!(key.as_str(), "order" | "units" | "hand" | "keypoints") {
                    return Err(err(format!(
                        "unknown key {key:?} (expected order, units, hand, keypoints)"
                    )));
                }
            }
            let text_field = |key: &str| -> Result<Option<&str>, PoseFileError> {
                match map.get(key) {
                    None => Ok(None),
                    Some(Value::String(s)) => Ok(Some(s.as_str())),
                    Some(_) => Err(err(format!("{key:?} must be a string"))),
                }
            };
            let order = match text_field("order")? {
                None => KeypointOrder::Mediapipe,
                Some(s) => s.parse().map_err(err)?,
            };
            let units = match text_field("units")? {
                None | Some("m") => Units::M,
                Some("cm") => Units::Cm,
                Some("mm") => Units::Mm,
                Some(other) => {
                    return Err(err(format!(
                        "unknown units {other:?} (expected m, cm or mm)"
                    )));
                }
            };
            let hand = text_field("hand")?
                .map(|s| s.parse::<Hand>())
                .transpose()
                .map_err(err)?;
            let points = map
                .get("keypoints")
                .ok_or_else(|| err("missing \"keypoints\"".into()))?;
            (points, order, units, hand)
        }
        _ => {
            return Err(err(
                "expected an object with \"keypoints\" or a bare 21×3 array".into(),
            ));
        }
    };
    let Value::Array(rows) = points else {
        return Err(err(
            "\"keypoints\" must be an array of 21 [x, y, z] points".into()
        ));
    };
    if rows.len() != NUM_KEYPOINTS {
        return Err(err(format!("expected 21 keypoints, found {}", rows.len())));
    }
    let mut pts = [Vec3::ZERO; NUM_KEYPOINTS];
    for (i, row) in rows.iter().enumerate() {
        let Value::Array(xyz) = row else {
            return Err(err(format!("keypoint {i} is not an [x, y, z] array")));
        };
        if xyz.len() != 3 {
            return Err(err(format!(
                "keypoint {i} has {} coordinates, expected 3",
                xyz.len()
            )));
        }
        for (k, c) in xyz.iter().enumerate() {
            let v = c
                .as_f64()
                .ok_or_else(|| err(format!("keypoint {i} coordinate {k} is not a number")))?;
            let v = v as f32 * units.to_metres();
            if !v.is_finite() {
                return Err(err(format!("keypoint {i} coordinate {k} is out of range")));
            }
            pts[i][k] = v;
        }
    }
    Ok(PoseFile {
        keypoints: order.to_mediapipe(&pts),
        hand,
    })
}

/// Serialises keypoints (mediapipe order, metres) as a pose file in `order` and `units`.
pub fn to_json(
    keypoints: &[Vec3; NUM_KEYPOINTS],
    hand: Hand,
    order: KeypointOrder,
    units: Units,
) -> String {
    let pts = order.from_mediapipe(keypoints);
    let s = 1.0 / units.to_metres();
    // Hand-formatted so that each keypoint sits on one line; f32 Display round-trips exactly.
    let rows: Vec<String> = pts
        .iter()
        .map(|p| format!("    [{}, {}, {}]", p.x * s, p.y * s, p.z * s))
        .collect();
    format!(
        "{{\n  \"order\": \"{}\",\n  \"units\": \"{}\",\n  \"hand\": \"{}\",\n  \"keypoints\": [\n{}\n  ]\n}}",
        order.name(),
        units.name(),
        hand.name(),
        rows.join(",\n")
    )
}

/// Writes a pose file atomically.
pub fn write(
    path: &Path,
    keypoints: &[Vec3; NUM_KEYPOINTS],
    hand: Hand,
    order: KeypointOrder,
    units: Units,
) -> std::io::Result<()> {
    let mut text = to_json(keypoints, hand, order, units);
    text.push('\n');
    crate::files::write_atomic(path, text.as_bytes())
}

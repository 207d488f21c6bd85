//! InterHand2.6M `*_joint_3d.json`: `{capture: {frame: {"world_coord": 42×3, "joint_valid":
//! 42, "hand_type": "right" | "left" | "interacting", "hand_type_valid"}}}` in millimetres,
//! world coordinates; the first release stored the 42×3 list directly under the frame. Joints
//! 0-20 are the right hand and 21-41 the left, each thumb, index, middle, ring, pinky tip
//! first, then the wrist (20 / 41: `root_joint_idx` in the dataset code). One capture is one
//! recording; frames are sorted by number.

use glam::Vec3;
use serde_json::{Map, Value};

use super::error::{FormatError, invalid};
use super::joints::JointOrder;
use super::{Format, Input, ReadOptions, Recording, Track, json};
use crate::hand::Hand;
use crate::skeleton::NUM_KEYPOINTS;

fn digits(s: &str) -> Option<u64> {
    s.parse().ok()
}

/// True when `v` has InterHand2.6M's capture → frame nesting.
pub(crate) fn looks_like(v: &Value) -> bool {
    let Value::Object(caps) = v else { return false };
    let Some((k, Value::Object(frames))) = caps.iter().next() else {
        return false;
    };
    if digits(k).is_none() {
        return false;
    }
    match frames.iter().next() {
        Some((f, e)) => {
            digits(f).is_some() && (e.get("world_coord").is_some() || json::is_points(e, 42))
        }
        None => false,
    }
}

/// Reads one capture.
pub(crate) fn parse(input: &Input, opts: &ReadOptions) -> Result<Recording, FormatError> {
    let name = input.name;
    let v: Value = serde_json::from_slice(input.bytes)
        .map_err(|e| invalid(name, format!("not valid JSON: {e}")))?;
    let Value::Object(caps) = &v else {
        return Err(invalid(name, "expected {capture: {frame: joints}}"));
    };
    let mut ids: Vec<(&String, &Value)> = caps.iter().collect();
    ids.sort_by_key(|(k, _)| (digits(k), (*k).clone()));
    let mut rec = Recording::new(Format::Interhand);
    let (cap, frames) = match &opts.select {
        Some(s) => ids
            .iter()
            .find(|(k, _)| *k == s)
            .copied()
            .ok_or_else(|| invalid(name, format!("capture {s:?} not found")))?,
        None => *ids.first().ok_or_else(|| invalid(name, "no captures"))?,
    };
    if ids.len() > 1 {
        rec.notes.push(format!(
            "{} captures; read capture {cap} (choose with --select)",
            ids.len()
        ));
    }
    let Value::Object(frames) = frames else {
        return Err(invalid(
            name,
            format!("capture {cap} is not an object of frames"),
        ));
    };
    let mut keys: Vec<(&String, &Value)> = frames.iter().collect();
    keys.sort_by_key(|(k, _)| (digits(k), (*k).clone()));
    let n = keys.len();
    let mut right = Track::missing(Hand::Right, n);
    let mut left = Track::missing(Hand::Left, n);
    for (i, (fk, fv)) in keys.iter().enumerate() {
        let at = |p: String| invalid(name, format!("capture {cap}, frame {fk}: {p}"));
        let (coords, valid, hand_type) = match fv {
            Value::Object(m) => entry(m).map_err(at)?,
            Value::Array(_) => (json::points(fv, "joints").map_err(at)?, None, None),
            _ => return Err(at("expected an object or a 42×3 list".into())),
        };
        if coords.len() != 2 * NUM_KEYPOINTS {
            return Err(invalid(
                name,
                format!(
                    "capture {cap}, frame {fk}: {} joints, expected 42",
                    coords.len()
                ),
            ));
        }
        for (k, t) in [&mut right, &mut left].into_iter().enumerate() {
            let side = if k == 0 { "right" } else { "left" };
            if hand_type
                .as_deref()
                .is_some_and(|h| h != side && h != "interacting")
            {
                continue; // the other hand is absent from this frame
            }
            let half = &coords[k * NUM_KEYPOINTS..(k + 1) * NUM_KEYPOINTS];
            let ok: Vec<f32> = match &valid {
                Some(v) => v[k * NUM_KEYPOINTS..(k + 1) * NUM_KEYPOINTS].to_vec(),
                None => vec![1.0; NUM_KEYPOINTS],
            };
            t.frames[i] = JointOrder::Interhand
                .to_mediapipe(half)
                .map_err(|e| invalid(name, e))?
                .map(|p| p * 0.001);
            t.confidence[i] = JointOrder::Interhand
                .to_mediapipe(&ok)
                .map_err(|e| invalid(name, e))?
                .map(|c| if c > 0.0 { 1.0 } else { 0.0 });
        }
    }
    rec.hands = [right, left]
        .into_iter()
        .filter(|t| t.valid_count() > 0)
        .collect();
    if rec.hands.is_empty() {
        return Err(invalid(name, format!("capture {cap} has no valid joints")));
    }
    Ok(rec)
}

type Entry = (Vec<Vec3>, Option<Vec<f32>>, Option<String>);

/// A validity flag: a number, or a boolean (1 or 0).
fn flag(v: &Value) -> Option<f32> {
    match v {
        Value::Bool(b) => Some(f32::from(u8::from(*b))),
        other => json::num(other),
    }
}

fn entry(m: &Map<String, Value>) -> Result<Entry, String> {
    let coords = json::points(
        m.get("world_coord").ok_or("no \"world_coord\"")?,
        "world_coord",
    )?;
    let valid = match m.get("joint_valid") {
        None => None,
        Some(v) => {
            // [[1], [0], ...] or [1, 0, ...], numbers or booleans (the released files hold
            // [[true], [false], ...]).
            let flat: Vec<f32> = match v {
                Value::Array(a) => a
                    .iter()
                    .map(|x| match x {
                        Value::Array(inner) => inner.first().and_then(flag),
                        other => flag(other),
                    })
                    .collect::<Option<_>>()
                    .ok_or("\"joint_valid\" must be numbers or booleans")?,
                _ => return Err("\"joint_valid\" must be a list".into()),
            };
            if flat.len() != 2 * NUM_KEYPOINTS {
                return Err(format!(
                    "\"joint_valid\" has {} flags, expected 42",
                    flat.len()
                ));
            }
            Some(flat)
        }
    };
    let hand_type = m
        .get("hand_type")
        .and_then(Value::as_str)
        .map(str::to_string);
    Ok((coords, valid, hand_type))
}

/// InterHand2.6M joint_3d JSON: capture `"0"`, frames `"0"`.. (42 joints in mm).
pub(crate) fn to_json(rec: &Recording) -> String {
    let frames: Vec<String> = (0..rec.frame_count())
        .map(|f| {
            let mut coords = Vec::with_capacity(42);
            let mut valid = Vec::with_capacity(42);
            let mut present = [false; 2];
            for (k, h) in [Hand::Right, Hand::Left].into_iter().enumerate() {
                let (pts, conf) = match rec.track(h) {
                    Some(t) => (t.frames[f], t.confidence[f]),
                    None => ([Vec3::ZERO; NUM_KEYPOINTS], [0.0; NUM_KEYPOINTS]),
                };
                present[k] = conf.iter().any(|&c| c > 0.0);
                let laid = JointOrder::Interhand.from_mediapipe(&pts).unwrap_or(pts);
                let c = JointOrder::Interhand.from_mediapipe(&conf).unwrap_or(conf);
                for (p, c) in laid.iter().zip(c) {
                    let q = if p.is_finite() { *p * 1000.0 } else { Vec3::ZERO };
                    coords.push(format!("[{}, {}, {}]", q.x, q.y, q.z));
                    valid.push(if c > 0.0 && p.is_finite() { "1" } else { "0" });
                }
            }
            let hand_type = match present {
                [true, true] => "interacting",
                [false, true] => "left",
                _ => "right",
            };
            format!(
                "    \"{f}\": {{\"world_coord\": [{}], \"joint_valid\": [{}], \"hand_type\": \"{hand_type}\", \"hand_type_valid\": 1}}",
                coords.join(", "),
                valid.join(", ")
            )
        })
        .collect();
    format!("{{\n  \"0\": {{\n{}\n  }}\n}}\n", frames.join(",\n"))
}

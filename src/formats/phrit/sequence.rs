//! phrit's sequence JSON (issue 17: `frames`, or `hands` for two), pose objects, bare 21×3
//! arrays, and lists of poses (JSON arrays or JSON Lines).

use serde_json::Value;

use super::frame::{Decl, decl, frame, track_of};
use super::note_default_hand;
use crate::formats::error::{FormatError, invalid};
use crate::formats::{Format, ReadOptions, Recording, Track, json};
use crate::hand::Hand;
use crate::pose_file::Units;
use crate::skeleton::{KeypointOrder, NUM_KEYPOINTS};

/// The keys a sequence or pose object may have.
const KEYS: [&str; 8] = [
    "order",
    "units",
    "hand",
    "fps",
    "frames",
    "hands",
    "keypoints",
    "confidence",
];

pub(super) fn parse_json(
    value: &Value,
    name: &str,
    opts: &ReadOptions,
) -> Result<Recording, FormatError> {
    let base = Decl {
        order: KeypointOrder::Mediapipe,
        units: Units::M,
        hand: None,
    };
    let mut rec = Recording::new(Format::Phrit);
    let mut times: Vec<Option<f32>> = Vec::new();
    match value {
        Value::Object(m) if m.contains_key("frames") || m.contains_key("hands") => {
            if let Some(k) = m.keys().find(|k| {
                !KEYS.contains(&k.as_str())
                    || k.as_str() == "keypoints"
                    || k.as_str() == "confidence"
            }) {
                return Err(invalid(
                    name,
                    format!(
                        "unknown key {k:?} (expected order, units, hand, fps, frames or hands)"
                    ),
                ));
            }
            let d = decl(m, base, name)?;
            rec.fps = match m.get("fps") {
                None | Some(Value::Null) => None,
                Some(v) => Some(
                    v.as_f64()
                        .filter(|f| *f > 0.0)
                        .ok_or_else(|| invalid(name, "\"fps\" must be a positive number"))?
                        as f32,
                ),
            };
            if let Some(Value::Array(frames)) = m.get("frames") {
                let (mut t, ts, hand) = track_of(frames, d, name, "")?;
                t.hand = hand.or(opts.hand).unwrap_or_default();
                note_default_hand(&mut rec, hand, opts);
                times = ts;
                rec.hands.push(t);
            } else if let Some(Value::Object(hands)) = m.get("hands") {
                if m.contains_key("hand") {
                    return Err(invalid(name, "\"hand\" and \"hands\" together"));
                }
                for (k, v) in hands {
                    let h: Hand = k
                        .parse()
                        .map_err(|e: String| invalid(name, format!("\"hands\": {e}")))?;
                    let Value::Array(frames) = v else {
                        return Err(invalid(
                            name,
                            format!("\"hands\".{k} must be an array of frames"),
                        ));
                    };
                    let (mut t, ts, _) = track_of(
                        frames,
                        Decl { hand: Some(h), ..d },
                        name,
                        &format!("{k} hand, "),
                    )?;
                    t.hand = h;
                    if rec.track(h).is_some() {
                        return Err(invalid(name, format!("the {h} hand appears twice")));
                    }
                    if times.is_empty() {
                        times = ts;
                    }
                    rec.hands.push(t);
                }
            } else {
                return Err(invalid(
                    name,
                    "\"frames\" must be an array, \"hands\" an object",
                ));
            }
        }
        Value::Object(m) => {
            if let Some(k) = m.keys().find(|k| {
                !matches!(
                    k.as_str(),
                    "order" | "units" | "hand" | "keypoints" | "confidence" | "t"
                )
            }) {
                return Err(invalid(
                    name,
                    format!("unknown key {k:?} (expected order, units, hand, keypoints)"),
                ));
            }
            let (t, p, c, d) = frame(value, base, "", name)?;
            let mut track = Track::new(d.hand.or(opts.hand).unwrap_or_default(), vec![p]);
            track.confidence = vec![c];
            note_default_hand(&mut rec, d.hand, opts);
            times.push(t);
            rec.hands.push(track);
        }
        Value::Array(items)
            if json::is_points(value, NUM_KEYPOINTS) || items.iter().all(Value::is_object) =>
        {
            let frames: &[Value] = if json::is_points(value, NUM_KEYPOINTS) {
                std::slice::from_ref(value)
            } else {
                items
            };
            if frames.is_empty() {
                return Err(invalid(name, "no frames"));
            }
            times = poses(frames, base, name, opts, &mut rec)?;
        }
        _ => {
            return Err(invalid(
                name,
                "expected a phrit pose or sequence object, or a 21×3 array",
            ));
        }
    }
    if !times.is_empty() && times.iter().all(Option::is_some) {
        rec.times = Some(times.into_iter().flatten().collect());
    } else if times.iter().any(Option::is_some) {
        return Err(invalid(name, "some frames have \"t\" and some do not"));
    }
    Ok(rec)
}

/// A list of poses (JSON Lines or a JSON array) into `rec`'s tracks, each pose's hand picking
/// its track; returns the frames' times.
fn poses(
    frames: &[Value],
    base: Decl,
    name: &str,
    opts: &ReadOptions,
    rec: &mut Recording,
) -> Result<Vec<Option<f32>>, FormatError> {
    let mut times = Vec::new();
    let mut right = Vec::new();
    let mut left = Vec::new();
    for (i, f) in frames.iter().enumerate() {
        let (ti, p, c, d) = frame(f, base, &format!("pose {i}"), name)?;
        let h = d.hand.or(opts.hand).unwrap_or_default();
        if h == Hand::Left {
            left.push((ti, p, c))
        } else {
            right.push((ti, p, c))
        }
    }
    if !right.is_empty() && !left.is_empty() && right.len() != left.len() {
        return Err(invalid(
            name,
            format!(
                "{} right and {} left poses: cannot pair them into frames",
                right.len(),
                left.len()
            ),
        ));
    }
    for (h, v) in [(Hand::Right, right), (Hand::Left, left)] {
        if v.is_empty() {
            continue;
        }
        if times.is_empty() {
            times = v.iter().map(|x| x.0).collect();
        }
        let mut t = Track::new(h, v.iter().map(|x| x.1).collect());
        t.confidence = v.iter().map(|x| x.2).collect();
        rec.hands.push(t);
    }
    Ok(times)
}

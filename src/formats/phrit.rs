//! phrit's own files: the pose JSON (one frame), the sequence JSON (issue 17: `frames`, or
//! `hands` for two), JSON Lines and JSON arrays of poses, and NumPy `.npy` / `.npz`.

use glam::Vec3;
use serde_json::{Map, Value};

use super::error::{FormatError, invalid};
use super::npy::{self, NdArray, Npy};
use super::{Format, Input, ReadOptions, Recording, Track, json, npz};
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

/// Reads any phrit file.
pub(crate) fn parse(input: &Input, opts: &ReadOptions) -> Result<Recording, FormatError> {
    if input.bytes.starts_with(b"\x93NUMPY") {
        return parse_npy(input, opts);
    }
    if npz::is_zip(input.bytes) {
        return parse_npz(input, opts);
    }
    let value = json::parse_any(input.bytes).map_err(|e| invalid(input.name, e))?;
    parse_json(&value, input.name, opts)
}

/// Order, units and hand declared by an object (or inherited from `outer`).
#[derive(Clone, Copy)]
struct Decl {
    order: KeypointOrder,
    units: Units,
    hand: Option<Hand>,
}

fn decl(map: &Map<String, Value>, outer: Decl, name: &str) -> Result<Decl, FormatError> {
    let text = |k: &str| match map.get(k) {
        None => Ok(None),
        Some(Value::String(s)) => Ok(Some(s.as_str())),
        Some(_) => Err(invalid(name, format!("{k:?} must be a string"))),
    };
    let order = match text("order")? {
        None => outer.order,
        Some(s) => s.parse().map_err(|e: String| invalid(name, e))?,
    };
    let units = match text("units")? {
        None => outer.units,
        Some("m") => Units::M,
        Some("cm") => Units::Cm,
        Some("mm") => Units::Mm,
        Some(o) => {
            return Err(invalid(
                name,
                format!("unknown units {o:?} (expected m, cm or mm)"),
            ));
        }
    };
    let hand = match text("hand")? {
        None => outer.hand,
        Some(s) => Some(s.parse().map_err(|e: String| invalid(name, e))?),
    };
    Ok(Decl { order, units, hand })
}

/// A parsed frame: its time, keypoints, confidences and the declarations in force.
type FrameParts = (
    Option<f32>,
    [Vec3; NUM_KEYPOINTS],
    [f32; NUM_KEYPOINTS],
    Decl,
);
/// A parsed list of frames: the track, per-frame times and the hand declared.
type TrackParts = (Track, Vec<Option<f32>>, Option<Hand>);

/// One frame: `[[x, y, z] x 21]` or `{"t", "keypoints", "confidence", ...}`.
fn frame(v: &Value, d: Decl, at: &str, name: &str) -> Result<FrameParts, FormatError> {
    let bad = |p: String| invalid(name, format!("{at}: {p}"));
    let (pts, conf, t, d) = match v {
        Value::Array(_) => (v, None, None, d),
        Value::Object(m) => {
            if let Some(k) = m.keys().find(|k| {
                !matches!(
                    k.as_str(),
                    "t" | "keypoints" | "confidence" | "order" | "units" | "hand"
                )
            }) {
                return Err(bad(format!(
                    "unknown key {k:?} (expected t, keypoints, confidence)"
                )));
            }
            let t = match m.get("t") {
                None => None,
                Some(x) => Some(
                    x.as_f64()
                        .ok_or_else(|| bad("\"t\" must be a number".into()))?
                        as f32,
                ),
            };
            let pts = m
                .get("keypoints")
                .ok_or_else(|| bad("missing \"keypoints\"".into()))?;
            (pts, m.get("confidence"), t, decl(m, d, name)?)
        }
        _ => return Err(bad("expected a frame object or a 21×3 array".into())),
    };
    let p = json::points(pts, "keypoints").map_err(&bad)?;
    let p: [Vec3; NUM_KEYPOINTS] = p
        .try_into()
        .map_err(|p: Vec<Vec3>| bad(format!("expected 21 keypoints, found {}", p.len())))?;
    let s = d.units.to_metres();
    let mut c = [1.0f32; NUM_KEYPOINTS];
    if let Some(cv) = conf {
        let cs = json::numbers(cv, "confidence").map_err(&bad)?;
        c = cs
            .try_into()
            .map_err(|v: Vec<f32>| bad(format!("expected 21 confidences, found {}", v.len())))?;
    }
    let p = d.order.to_mediapipe(&p).map(|q| q * s);
    let c = d
        .order
        .to_mediapipe(&c)
        .map(|x| if x.is_finite() { x } else { 0.0 });
    Ok((t, p, c, d))
}

fn track_of(frames: &[Value], d: Decl, name: &str, at: &str) -> Result<TrackParts, FormatError> {
    let mut t = Track::new(Hand::Right, Vec::with_capacity(frames.len()));
    let mut times = Vec::with_capacity(frames.len());
    let mut hand = d.hand;
    for (i, f) in frames.iter().enumerate() {
        let (ti, p, c, fd) = frame(f, d, &format!("{at}frame {i}"), name)?;
        if let (Some(a), Some(b)) = (hand, fd.hand)
            && a != b
        {
            return Err(invalid(
                name,
                format!("{at}frame {i} is a {b} hand among {a} hands"),
            ));
        }
        hand = hand.or(fd.hand);
        t.frames.push(p);
        t.confidence.push(c);
        times.push(ti);
    }
    Ok((t, times, hand))
}

fn parse_json(value: &Value, name: &str, opts: &ReadOptions) -> Result<Recording, FormatError> {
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
            let (t, p, c, d) = frame(value, base, "pose", name)?;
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
            // A list of poses (JSON Lines or a JSON array): each pose's hand picks its track.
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

fn note_default_hand(rec: &mut Recording, declared: Option<Hand>, opts: &ReadOptions) {
    if declared.is_none() && opts.hand.is_none() {
        rec.notes.push("no hand given: read as a right hand".into());
    }
}

/// `T×21×3` (or `21×3`) keypoints as frames.
pub(crate) fn frames_of(a: &NdArray, what: &str) -> Result<Vec<[Vec3; NUM_KEYPOINTS]>, String> {
    let s = a.squeezed_shape();
    let t = match s {
        [21, 3] => 1,
        [t, 21, 3] => *t,
        _ => return Err(format!("{what} has shape {:?}, expected T×21×3", a.shape)),
    };
    Ok((0..t)
        .map(|i| {
            std::array::from_fn(|j| {
                let o = (i * NUM_KEYPOINTS + j) * 3;
                Vec3::new(a.data[o] as f32, a.data[o + 1] as f32, a.data[o + 2] as f32)
            })
        })
        .collect())
}

fn parse_npy(input: &Input, opts: &ReadOptions) -> Result<Recording, FormatError> {
    let a = match npy::parse(input.bytes).map_err(|e| invalid(input.name, e))? {
        Npy::Array(a) => a,
        Npy::Object(_) => {
            return Err(invalid(
                input.name,
                "an object array (a saved dict), not T×21×3 keypoints",
            ));
        }
    };
    let frames = frames_of(&a, "the array").map_err(|e| invalid(input.name, e))?;
    let mut rec = Recording::new(Format::Phrit);
    note_default_hand(&mut rec, None, opts);
    rec.hands
        .push(Track::new(opts.hand.unwrap_or_default(), frames));
    Ok(rec)
}

fn parse_npz(input: &Input, opts: &ReadOptions) -> Result<Recording, FormatError> {
    let z =
        npz::parse(input.bytes, super::MAX_RECORDING_BYTES).map_err(|e| invalid(input.name, e))?;
    let kp = z.get("keypoints").ok_or_else(|| {
        invalid(
            input.name,
            format!("no \"keypoints\" array (found {:?})", z.names()),
        )
    })?;
    let frames = frames_of(kp, "\"keypoints\"").map_err(|e| invalid(input.name, e))?;
    let n = frames.len();
    let mut t = Track::new(opts.hand.unwrap_or_default(), frames);
    if let Some(c) = z.get("confidence") {
        if c.data.len() != n * NUM_KEYPOINTS {
            return Err(invalid(
                input.name,
                format!("\"confidence\" has shape {:?}, expected {n}×21", c.shape),
            ));
        }
        t.confidence = c
            .data
            .chunks_exact(NUM_KEYPOINTS)
            .map(|r| std::array::from_fn(|j| r[j] as f32))
            .collect();
    }
    let mut rec = Recording::new(Format::Phrit);
    if let Some(f) = z.get("fps") {
        rec.fps = Some(
            f.scalar()
                .filter(|f| *f > 0.0)
                .ok_or_else(|| invalid(input.name, "\"fps\" must be one positive number"))?
                as f32,
        );
    }
    if let Some(ts) = z.get("t") {
        rec.times = Some(ts.data.iter().map(|&x| x as f32).collect());
    }
    note_default_hand(&mut rec, None, opts);
    rec.hands.push(t);
    Ok(rec)
}

/// phrit JSON for a recording: a pose file for one frame of one hand, else a sequence.
pub(crate) fn to_json(rec: &Recording) -> String {
    if rec.hands.len() == 1 && rec.frame_count() == 1 && rec.times.is_none() {
        let t = &rec.hands[0];
        if t.confidence[0].iter().all(|&c| c == 1.0) {
            return crate::pose_file::to_json(
                &t.frames[0],
                t.hand,
                KeypointOrder::Mediapipe,
                Units::M,
            );
        }
    }
    let frames = |t: &Track| -> String {
        let rows: Vec<String> = (0..t.len())
            .map(|i| {
                let kp: Vec<String> = t.frames[i]
                    .iter()
                    .map(|p| {
                        format!(
                            "[{}, {}, {}]",
                            json::fmt(p.x),
                            json::fmt(p.y),
                            json::fmt(p.z)
                        )
                    })
                    .collect();
                let mut s = String::from("{");
                if let Some(ti) = rec.times.as_ref().and_then(|v| v.get(i)) {
                    s += &format!("\"t\": {}, ", json::fmt(*ti));
                }
                s += &format!("\"keypoints\": [{}]", kp.join(", "));
                if t.confidence[i].iter().any(|&c| c != 1.0) {
                    let c: Vec<String> = t.confidence[i].iter().map(|c| json::fmt(*c)).collect();
                    s += &format!(", \"confidence\": [{}]", c.join(", "));
                }
                s + "}"
            })
            .collect();
        format!("[\n    {}\n  ]", rows.join(",\n    "))
    };
    let fps = rec
        .fps
        .map(|f| format!("  \"fps\": {},\n", json::fmt(f)))
        .unwrap_or_default();
    if rec.hands.len() == 1 {
        let t = &rec.hands[0];
        format!(
            "{{\n  \"order\": \"mediapipe\",\n  \"units\": \"m\",\n  \"hand\": \"{}\",\n{fps}  \"frames\": {}\n}}\n",
            t.hand,
            frames(t)
        )
    } else {
        let hands: Vec<String> = rec
            .hands
            .iter()
            .map(|t| {
                format!(
                    "    \"{}\": {}",
                    t.hand,
                    frames(t).replace("\n  ", "\n    ")
                )
            })
            .collect();
        format!(
            "{{\n  \"order\": \"mediapipe\",\n  \"units\": \"m\",\n{fps}  \"hands\": {{\n{}\n  }}\n}}\n",
            hands.join(",\n")
        )
    }
}

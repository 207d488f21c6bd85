//! One frame of a phrit JSON file, and the order, units and hand an object declares.

use glam::Vec3;
use serde_json::{Map, Value};

use crate::formats::error::{FormatError, invalid};
use crate::formats::{Track, json};
use crate::hand::Hand;
use crate::pose_file::Units;
use crate::skeleton::{KeypointOrder, NUM_KEYPOINTS};

/// Order, units and hand declared by an object (or inherited from `outer`).
#[derive(Clone, Copy)]
pub(super) struct Decl {
    pub(super) order: KeypointOrder,
    pub(super) units: Units,
    pub(super) hand: Option<Hand>,
}

pub(super) fn decl(map: &Map<String, Value>, outer: Decl, name: &str) -> Result<Decl, FormatError> {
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
pub(super) type FrameParts = (
    Option<f32>,
    [Vec3; NUM_KEYPOINTS],
    [f32; NUM_KEYPOINTS],
    Decl,
);
/// A parsed list of frames: the track, per-frame times and the hand declared.
pub(super) type TrackParts = (Track, Vec<Option<f32>>, Option<Hand>);

/// One frame: `[[x, y, z] x 21]` or `{"t", "keypoints", "confidence", ...}`.
pub(super) fn frame(v: &Value, d: Decl, at: &str, name: &str) -> Result<FrameParts, FormatError> {
    // A lone pose needs no "where" (its errors read as the pose file's always did).
    let bad = |p: String| {
        invalid(
            name,
            if at.is_empty() {
                p
            } else {
                format!("{at}: {p}")
            },
        )
    };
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

pub(super) fn track_of(
    frames: &[Value],
    d: Decl,
    name: &str,
    at: &str,
) -> Result<TrackParts, FormatError> {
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

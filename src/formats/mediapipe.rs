//! MediaPipe Hand Landmarker results saved as JSON: the JavaScript result object
//! (`landmarks`, `worldLandmarks`, `handedness`/`handednesses`), the Python result as dicts
//! (`hand_landmarks`, `hand_world_landmarks`, `handedness` with `category_name`), and the
//! legacy Solutions API (`multi_hand_landmarks`, `multi_hand_world_landmarks`,
//! `multi_handedness`). A list of results (or JSON Lines) is a sequence.
//!
//! World landmarks are the 3D keypoints: metres, origin at the hand's approximate geometric
//! centre, image axes (x right, y down, z away from the camera). Image landmarks are
//! normalised to [0, 1] by the image size.
//!
//! Handedness: the Tasks API labels the subject's hands for an unmirrored image and "passing a
//! horizontally mirrored image will invert these outputs" (its `HandLandmarkerResult` docs);
//! the legacy Solutions API assumed a mirrored (selfie) input instead. phrit's default is an
//! unmirrored image, as from a video file or a rear camera, so Tasks labels are taken as
//! they are; with `mirrored_image` the image was flipped before detection, so the
//! geometry is flipped back (x ↦ −x, image x ↦ 1 − x) and Tasks labels are inverted.

use glam::{Vec2, Vec3};
use serde_json::{Map, Value};

use super::error::{FormatError, invalid};
use super::recording::{ImageSpace, ImageTrack};
use super::{Format, Input, ReadOptions, Recording, Track, json};
use crate::hand::Hand;
use crate::skeleton::NUM_KEYPOINTS;

/// Keys that mark a MediaPipe result object.
pub(crate) const KEYS: [&str; 6] = [
    "worldLandmarks",
    "landmarks",
    "hand_world_landmarks",
    "hand_landmarks",
    "multi_hand_world_landmarks",
    "multi_hand_landmarks",
];

/// True when `m` looks like one result.
pub(crate) fn is_result(m: &Map<String, Value>) -> bool {
    KEYS.iter().any(|k| m.contains_key(*k))
}

struct Hit {
    side: Hand,
    score: f32,
    world: [Vec3; NUM_KEYPOINTS],
    image: Option<[Vec2; NUM_KEYPOINTS]>,
}

/// A landmark list: `[{x, y, z}, ...]` or `{"landmark": [...]}`.
fn landmarks(v: &Value, what: &str) -> Result<Vec<Vec3>, String> {
    let list = match v {
        Value::Object(o) => o
            .get("landmark")
            .ok_or_else(|| format!("{what}: no \"landmark\" list"))?,
        _ => v,
    };
    json::points(list, what)
}

/// The top category of a handedness entry: `[{categoryName | category_name | label, score}]`
/// or `{"classification": [...]}`.
fn category(v: &Value) -> Option<(String, f32)> {
    let list = match v {
        Value::Object(o) => o.get("classification")?,
        _ => v,
    };
    let top = match list {
        Value::Array(a) => a.first()?,
        Value::Object(_) => list,
        _ => return None,
    };
    let o = top.as_object()?;
    let label = [
        "categoryName",
        "category_name",
        "label",
        "displayName",
        "display_name",
    ]
    .iter()
    .find_map(|k| o.get(*k).and_then(Value::as_str).filter(|s| !s.is_empty()))?;
    let score = o.get("score").and_then(json::num).unwrap_or(1.0);
    Some((label.to_string(), score))
}

fn frame(
    m: &Map<String, Value>,
    at: &str,
    opts: &ReadOptions,
    legacy_seen: &mut bool,
) -> Result<(Vec<Hit>, Option<f32>), String> {
    let pick = |keys: &[&str]| keys.iter().find_map(|k| m.get(*k));
    let legacy =
        m.contains_key("multi_hand_world_landmarks") || m.contains_key("multi_hand_landmarks");
    *legacy_seen |= legacy;
    let world = pick(&[
        "worldLandmarks",
        "hand_world_landmarks",
        "multi_hand_world_landmarks",
    ]);
    let image = pick(&["landmarks", "hand_landmarks", "multi_hand_landmarks"]);
    let hands = pick(&["handedness", "handednesses", "multi_handedness"]);
    let list = |v: Option<&Value>, what: &str| -> Result<Vec<Value>, String> {
        match v {
            None | Some(Value::Null) => Ok(Vec::new()),
            Some(Value::Array(a)) => Ok(a.clone()),
            Some(_) => Err(format!("{at}: {what} must be a list (one entry per hand)")),
        }
    };
    let world = list(world, "world landmarks")?;
    let image = list(image, "landmarks")?;
    let hands = list(hands, "handedness")?;
    if world.is_empty() && !image.is_empty() {
        return Err(format!(
            "{at}: image landmarks but no world landmarks: phrit needs MediaPipe's 3D world landmarks"
        ));
    }
    let mut hits = Vec::new();
    for (i, w) in world.iter().enumerate() {
        let w = landmarks(w, &format!("{at}, hand {i} world landmarks"))?;
        let w: [Vec3; NUM_KEYPOINTS] = w.try_into().map_err(|w: Vec<Vec3>| {
            format!("{at}, hand {i}: {} world landmarks, expected 21", w.len())
        })?;
        let im = match image.get(i) {
            Some(v) => {
                let p = landmarks(v, &format!("{at}, hand {i} landmarks"))?;
                let p: [Vec3; NUM_KEYPOINTS] = p.try_into().map_err(|p: Vec<Vec3>| {
                    format!("{at}, hand {i}: {} landmarks, expected 21", p.len())
                })?;
                Some(p.map(|q| q.truncate()))
            }
            None => None,
        };
        let (label, score) = hands
            .get(i)
            .and_then(category)
            .ok_or_else(|| format!("{at}, hand {i}: no handedness label"))?;
        let label: Hand = label.parse().map_err(|e| format!("{at}, hand {i}: {e}"))?;
        // Tasks: labels are the subject's for unmirrored input; legacy: for mirrored input.
        let side = if legacy != opts.mirrored_image {
            label.opposite()
        } else {
            label
        };
        let (world, image) = if opts.mirrored_image {
            (
                w.map(|p| Vec3::new(-p.x, p.y, p.z)),
                im.map(|q| q.map(|p| Vec2::new(1.0 - p.x, p.y))),
            )
        } else {
            (w, im)
        };
        hits.push(Hit {
            side,
            score,
            world,
            image,
        });
    }
    let t = ["timestampMs", "timestamp_ms"]
        .iter()
        .find_map(|k| m.get(*k).and_then(Value::as_f64))
        .map(|ms| (ms / 1000.0) as f32);
    Ok((hits, t))
}

/// Reads MediaPipe results.
pub(crate) fn parse(input: &Input, opts: &ReadOptions) -> Result<Recording, FormatError> {
    let name = input.name;
    let value = json::parse_any(input.bytes).map_err(|e| invalid(name, e))?;
    let frames: Vec<&Map<String, Value>> = match &value {
        Value::Object(m) => vec![m],
        Value::Array(a) => a
            .iter()
            .enumerate()
            .map(|(i, v)| {
                v.as_object()
                    .ok_or_else(|| invalid(name, format!("frame {i} is not a result object")))
            })
            .collect::<Result<_, _>>()?,
        _ => {
            return Err(invalid(
                name,
                "expected a MediaPipe result object or a list of them",
            ));
        }
    };
    if frames.is_empty() {
        return Err(invalid(name, "no frames"));
    }
    let n = frames.len();
    let mut rec = Recording::new(Format::Mediapipe);
    let mut tracks = [
        Track::missing(Hand::Right, n),
        Track::missing(Hand::Left, n),
    ];
    let mut images = [
        vec![[Vec2::NAN; NUM_KEYPOINTS]; n],
        vec![[Vec2::NAN; NUM_KEYPOINTS]; n],
    ];
    let mut any_image = false;
    let mut times = Vec::with_capacity(n);
    let mut legacy = false;
    let mut duplicates = 0;
    for (f, m) in frames.iter().enumerate() {
        let at = if n == 1 {
            "result".to_string()
        } else {
            format!("frame {f}")
        };
        let (hits, t) = frame(m, &at, opts, &mut legacy).map_err(|e| invalid(name, e))?;
        times.push(t);
        let mut best = [f32::NEG_INFINITY; 2];
        for h in hits {
            let k = usize::from(h.side == Hand::Left);
            if h.score <= best[k] {
                duplicates += 1;
                continue;
            }
            if best[k] > f32::NEG_INFINITY {
                duplicates += 1;
            }
            best[k] = h.score;
            tracks[k].frames[f] = h.world;
            tracks[k].confidence[f] = [1.0; NUM_KEYPOINTS];
            if let Some(im) = h.image {
                images[k][f] = im;
                any_image = true;
            }
        }
    }
    if duplicates > 0 {
        rec.notes.push(format!("{duplicates} extra detections of an already-seen side were dropped (kept the higher handedness score)"));
    }
    let size = opts.image_size;
    for (k, t) in tracks.iter_mut().enumerate() {
        if any_image {
            let mut pts = std::mem::take(&mut images[k]);
            let space = match size {
                Some((w, h)) => {
                    for f in &mut pts {
                        for p in f.iter_mut() {
                            *p *= Vec2::new(w as f32, h as f32);
                        }
                    }
                    ImageSpace::Pixels
                }
                None => ImageSpace::Normalized,
            };
            t.image = Some(ImageTrack { space, points: pts });
        }
    }
    if any_image && size.is_none() {
        rec.notes
            .push("image landmarks kept normalised to [0, 1] (image size unknown)".into());
    }
    rec.notes.push(match (legacy, opts.mirrored_image) {
        (false, false) => "handedness labels taken as the subject's (unmirrored input; pass --mirrored-image for selfie input)".into(),
        (false, true) => "mirrored input: labels inverted and x flipped back".into(),
        (true, false) => "legacy results assume mirrored input: labels swapped for unmirrored input (pass --mirrored-image if it was mirrored)".into(),
        (true, true) => "legacy results of mirrored input: labels kept, x flipped back".into(),
    });
    if times.iter().all(Option::is_some) {
        rec.times = Some(times.into_iter().flatten().collect());
    }
    rec.hands = tracks.into_iter().filter(|t| t.valid_count() > 0).collect();
    if rec.hands.is_empty() {
        return Err(invalid(name, "no hands detected in any frame"));
    }
    Ok(rec)
}

/// MediaPipe JavaScript-shaped results: one object for one frame, else a list.
pub(crate) fn to_json(rec: &Recording) -> String {
    let pt = |p: Vec3| {
        format!(
            "{{\"x\": {}, \"y\": {}, \"z\": {}}}",
            json::fmt(p.x),
            json::fmt(p.y),
            json::fmt(p.z)
        )
    };
    let frames: Vec<String> = (0..rec.frame_count())
        .map(|f| {
            let hands: Vec<&Track> = rec
                .hands
                .iter()
                .filter(|t| t.confidence[f].iter().any(|&c| c > 0.0))
                .collect();
            let world: Vec<String> = hands
                .iter()
                .map(|t| format!("[{}]", t.frames[f].map(pt).join(", ")))
                .collect();
            let labels: Vec<String> = hands
                .iter()
                .map(|t| {
                    let l = if t.hand == Hand::Left {
                        "Left"
                    } else {
                        "Right"
                    };
                    format!(
                        "[{{\"score\": 1, \"categoryName\": \"{l}\", \"displayName\": \"{l}\"}}]"
                    )
                })
                .collect();
            let mut s = String::from("{");
            if let Some(t) = rec
                .time(f)
                .filter(|_| rec.times.is_some() || rec.fps.is_some())
            {
                s += &format!("\"timestampMs\": {}, ", json::fmt(t * 1000.0));
            }
            let normalised = hands.iter().all(|t| {
                t.image
                    .as_ref()
                    .is_some_and(|i| i.space == ImageSpace::Normalized)
            });
            if !hands.is_empty() && normalised {
                let image: Vec<String> = hands
                    .iter()
                    .filter_map(|t| t.image.as_ref())
                    .map(|i| format!("[{}]", i.points[f].map(|p| pt(p.extend(0.0))).join(", ")))
                    .collect();
                s += &format!("\"landmarks\": [{}], ", image.join(", "));
            }
            s += &format!(
                "\"worldLandmarks\": [{}], \"handedness\": [{}]}}",
                world.join(", "),
                labels.join(", ")
            );
            s
        })
        .collect();
    if frames.len() == 1 {
        format!("{}\n", frames[0])
    } else {
        format!("[\n{}\n]\n", frames.join(",\n"))
    }
}

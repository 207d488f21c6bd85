//! One MediaPipe result: its hands' world and image landmarks and their resolved sides.

use glam::{Vec2, Vec3};
use serde_json::{Map, Value};

use crate::formats::{ReadOptions, json};
use crate::hand::Hand;
use crate::skeleton::NUM_KEYPOINTS;

pub(super) struct Hit {
    pub(super) side: Hand,
    pub(super) score: f32,
    pub(super) world: [Vec3; NUM_KEYPOINTS],
    pub(super) image: Option<[Vec2; NUM_KEYPOINTS]>,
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

pub(super) fn frame(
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
        // Tasks (0.10.5 on): labels are the subject's for unmirrored input; legacy (and Tasks
        // up to 0.10.3): for mirrored input; `--mediapipe-labels` says which when given.
        let side = if super::swapped_labels(legacy, opts) != opts.mirrored_image {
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

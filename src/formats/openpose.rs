//! OpenPose `--write_json` files: `people[]`, each with `hand_{left,right}_keypoints_3d`
//! (`x y z c` flat, `c` 1 where the 3D reconstruction succeeded) and `_2d` (`x y c`, pixels
//! unless `--keypoint_scale` changed them). The hand's 21 keypoints are in mediapipe order.
//! 3D units are those of the camera calibration (OpenPose's examples use millimetres), so
//! they come from the `units` option or are guessed. One file is one frame; a folder of
//! `*_keypoints.json` files is a sequence (see [`super::folder`]).

use glam::{Vec2, Vec3};
use serde_json::Value;

use super::error::{FormatError, invalid};
use super::recording::{ImageSpace, ImageTrack};
use super::{Format, Input, ReadOptions, Recording, Track, json, units};
use crate::hand::Hand;
use crate::skeleton::NUM_KEYPOINTS;

fn hand_key(h: Hand, dim: &str) -> String {
    format!("hand_{}_keypoints_{dim}", h.name())
}

/// Reads one OpenPose frame. Units are left as in the file when `raw_units` (a folder reader
/// resolves them once for the whole sequence).
pub(crate) fn parse_frame(
    input: &Input,
    opts: &ReadOptions,
    raw_units: bool,
) -> Result<Recording, FormatError> {
    let name = input.name;
    let value: Value = serde_json::from_slice(input.bytes)
        .map_err(|e| invalid(name, format!("not valid JSON: {e}")))?;
    let people = value
        .get("people")
        .and_then(Value::as_array)
        .ok_or_else(|| invalid(name, "no \"people\" array"))?;
    let has = |p: &Value, dim: &str| {
        [Hand::Right, Hand::Left].iter().any(|&h| {
            p.get(hand_key(h, dim))
                .and_then(Value::as_array)
                .is_some_and(|a| !a.is_empty())
        })
    };
    let mut rec = Recording::new(Format::Openpose);
    let person = match &opts.select {
        Some(s) => {
            let i: usize = s
                .parse()
                .map_err(|_| invalid(name, format!("--select {s:?}: expected a person index")))?;
            Some(people.get(i).ok_or_else(|| {
                invalid(
                    name,
                    format!("person {i} not found ({} people)", people.len()),
                )
            })?)
        }
        None => {
            let with_hands: Vec<&Value> = people.iter().filter(|p| has(p, "3d")).collect();
            if with_hands.len() > 1 {
                rec.notes.push(format!(
                    "{} people have hands; read the first (choose with --select)",
                    with_hands.len()
                ));
            }
            if with_hands.is_empty() && people.iter().any(|p| has(p, "2d")) {
                return Err(invalid(
                    name,
                    "only 2D hand keypoints (hand_*_keypoints_2d); phrit needs 3D keypoints (OpenPose's --3d), or lifts 2D ones: `phrit fit --keypoints2d FILE`, `phrit track FOLDER --camera K.json`",
                ));
            }
            with_hands.first().copied()
        }
    };
    for h in [Hand::Right, Hand::Left] {
        let mut t = Track::missing(h, 1);
        if let Some(p) = person {
            if let Some(v) = p
                .get(hand_key(h, "3d"))
                .filter(|v| v.as_array().is_some_and(|a| !a.is_empty()))
            {
                let flat = json::numbers(v, &hand_key(h, "3d")).map_err(|e| invalid(name, e))?;
                if flat.len() != NUM_KEYPOINTS * 4 {
                    return Err(invalid(
                        name,
                        format!(
                            "{}: {} numbers, expected 84 (21 × x y z c)",
                            hand_key(h, "3d"),
                            flat.len()
                        ),
                    ));
                }
                for j in 0..NUM_KEYPOINTS {
                    let q = &flat[4 * j..4 * j + 4];
                    t.frames[0][j] = Vec3::new(q[0], q[1], q[2]);
                    t.confidence[0][j] = if q[3].is_finite() {
                        q[3].clamp(0.0, 1.0)
                    } else {
                        0.0
                    };
                }
            }
            if let Some(v) = p
                .get(hand_key(h, "2d"))
                .filter(|v| v.as_array().is_some_and(|a| !a.is_empty()))
            {
                let flat = json::numbers(v, &hand_key(h, "2d")).map_err(|e| invalid(name, e))?;
                if flat.len() != NUM_KEYPOINTS * 3 {
                    return Err(invalid(
                        name,
                        format!(
                            "{}: {} numbers, expected 63 (21 × x y c)",
                            hand_key(h, "2d"),
                            flat.len()
                        ),
                    ));
                }
                let pts = std::array::from_fn(|j| {
                    let q = &flat[3 * j..3 * j + 3];
                    if q[2] > 0.0 {
                        Vec2::new(q[0], q[1])
                    } else {
                        Vec2::NAN
                    }
                });
                t.image = Some(ImageTrack {
                    space: ImageSpace::Pixels,
                    points: vec![pts],
                });
            }
        }
        rec.hands.push(t);
    }
    if !raw_units {
        units::resolve(&mut rec.hands, opts.units, &mut rec.notes);
    }
    Ok(rec)
}

/// Reads one OpenPose file.
pub(crate) fn parse(input: &Input, opts: &ReadOptions) -> Result<Recording, FormatError> {
    let mut rec = parse_frame(input, opts, false)?;
    rec.hands.retain(|t| t.valid_count() > 0);
    if rec.hands.is_empty() {
        return Err(invalid(input.name, "no person with 3D hand keypoints"));
    }
    Ok(rec)
}

/// One OpenPose JSON file per frame (3D in millimetres, 2D where the track has pixels).
pub(crate) fn to_json(rec: &Recording, frame: usize) -> String {
    let mut fields = vec![
        "\"person_id\": [-1]".to_string(),
        "\"pose_keypoints_2d\": []".into(),
        "\"face_keypoints_2d\": []".into(),
    ];
    let mut fields_3d = vec![
        "\"pose_keypoints_3d\": []".to_string(),
        "\"face_keypoints_3d\": []".into(),
    ];
    for h in [Hand::Left, Hand::Right] {
        let t = rec.track(h);
        let d2: Vec<String> = match t
            .and_then(|t| t.image.as_ref())
            .filter(|i| i.space == ImageSpace::Pixels)
        {
            Some(im) => im.points[frame]
                .iter()
                .flat_map(|p| {
                    if p.is_finite() {
                        [json::fmt(p.x), json::fmt(p.y), "1".into()]
                    } else {
                        ["0".into(), "0".into(), "0".into()]
                    }
                })
                .collect(),
            None => Vec::new(),
        };
        let d3: Vec<String> = match t {
            Some(t) => (0..NUM_KEYPOINTS)
                .flat_map(|j| {
                    let p = t.frames[frame][j] * 1000.0;
                    let c = t.confidence[frame][j];
                    if p.is_finite() {
                        [json::fmt(p.x), json::fmt(p.y), json::fmt(p.z), json::fmt(c)]
                    } else {
                        ["0".into(), "0".into(), "0".into(), "0".into()]
                    }
                })
                .collect(),
            None => Vec::new(),
        };
        fields.push(format!("\"{}\": [{}]", hand_key(h, "2d"), d2.join(",")));
        fields_3d.push(format!("\"{}\": [{}]", hand_key(h, "3d"), d3.join(",")));
    }
    fields.extend(fields_3d);
    format!(
        "{{\"version\": 1.3, \"people\": [{{{}}}]}}\n",
        fields.join(", ")
    )
}

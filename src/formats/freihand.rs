//! FreiHAND `*_xyz.json`: a list of N hands, each 21 × [x, y, z] in metres, camera axes
//! (x right, y down, z forward), mediapipe order, right hands only. A sibling `*_K.json`
//! (N camera matrices) gives the image keypoints in pixels.

use glam::{Mat3, Vec2, Vec3};
use serde_json::Value;

use super::error::{FormatError, invalid};
use super::recording::{ImageSpace, ImageTrack};
use super::{Format, Input, ReadOptions, Recording, Track, json};
use crate::hand::Hand;
use crate::skeleton::NUM_KEYPOINTS;

/// True when `v` is a non-empty list of 21×3 arrays.
pub(crate) fn looks_like(v: &Value) -> bool {
    matches!(v, Value::Array(a) if !a.is_empty() && json::is_points(&a[0], NUM_KEYPOINTS))
}

/// Reads a FreiHAND xyz file.
pub(crate) fn parse(input: &Input, opts: &ReadOptions) -> Result<Recording, FormatError> {
    let name = input.name;
    let v: Value = serde_json::from_slice(input.bytes)
        .map_err(|e| invalid(name, format!("not valid JSON: {e}")))?;
    let Value::Array(items) = &v else {
        return Err(invalid(name, "expected a list of 21×3 keypoint arrays"));
    };
    if items.is_empty() {
        return Err(invalid(name, "no frames"));
    }
    let mut frames = Vec::with_capacity(items.len());
    for (i, item) in items.iter().enumerate() {
        let p = json::points(item, &format!("hand {i}")).map_err(|e| invalid(name, e))?;
        let p: [Vec3; NUM_KEYPOINTS] = p.try_into().map_err(|p: Vec<Vec3>| {
            invalid(
                name,
                format!("hand {i}: {} keypoints, expected 21", p.len()),
            )
        })?;
        frames.push(p);
    }
    let mut rec = Recording::new(Format::Freihand);
    let hand = opts.hand.unwrap_or(Hand::Right);
    let mut t = Track::new(hand, frames);
    if let Some(k) = input.path.and_then(sibling_k) {
        match intrinsics(&k, t.len()) {
            Ok(ks) => {
                let points = t
                    .frames
                    .iter()
                    .zip(&ks)
                    .map(|(f, k)| f.map(|p| project(*k, p)))
                    .collect();
                t.image = Some(ImageTrack {
                    space: ImageSpace::Pixels,
                    points,
                });
                rec.notes
                    .push("image keypoints projected with the sibling *_K.json".into());
            }
            Err(e) => rec.notes.push(format!("sibling *_K.json ignored: {e}")),
        }
    }
    rec.hands.push(t);
    Ok(rec)
}

/// Pixel position of camera-space point `p` under intrinsics `k`.
pub(crate) fn project(k: Mat3, p: Vec3) -> Vec2 {
    let q = k * p;
    Vec2::new(q.x / q.z, q.y / q.z)
}

fn sibling_k(path: &std::path::Path) -> Option<Vec<u8>> {
    let file = path.file_name()?.to_str()?;
    let stem = file.strip_suffix("_xyz.json")?;
    let k = path.with_file_name(format!("{stem}_K.json"));
    let len = std::fs::metadata(&k).ok()?.len();
    if len > super::MAX_RECORDING_BYTES {
        return None;
    }
    std::fs::read(k).ok()
}

/// `n` row-major 3×3 camera matrices.
fn intrinsics(bytes: &[u8], n: usize) -> Result<Vec<Mat3>, String> {
    let v: Value = serde_json::from_slice(bytes).map_err(|e| format!("not valid JSON: {e}"))?;
    let Value::Array(items) = v else {
        return Err("not a list of 3×3 matrices".into());
    };
    if items.len() != n {
        return Err(format!("{} matrices for {n} hands", items.len()));
    }
    items
        .iter()
        .map(|m| {
            let rows = json::points(m, "K")
                .ok()
                .filter(|r| r.len() == 3)
                .ok_or("not a 3×3 matrix")?;
            Ok(Mat3::from_cols(rows[0], rows[1], rows[2]).transpose())
        })
        .collect()
}

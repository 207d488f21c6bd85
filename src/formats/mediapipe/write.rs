//! Writing MediaPipe JavaScript-shaped results.

use glam::Vec3;

use crate::formats::recording::ImageSpace;
use crate::formats::{Recording, Track, json};
use crate::hand::Hand;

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

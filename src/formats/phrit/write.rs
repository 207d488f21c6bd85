//! Writing phrit JSON: a pose file for one frame of one hand, else a sequence.

use crate::formats::{Recording, Track, json};
use crate::pose_file::Units;
use crate::skeleton::KeypointOrder;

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

//! 2D keypoint files (one hand in one photo, pixels): phrit's own JSON, OpenPose's
//! `hand_*_keypoints_2d` arrays, and MediaPipe's image landmarks (through [`crate::formats`],
//! normalised coordinates turned to pixels with the image size), and the checks a 2D fit
//! needs: enough confident keypoints, finite, inside the image, a size matching the camera's.
//!
//! phrit's 2D keypoint JSON:
//!
//! ```json
//! {"order": "mediapipe", "units": "px", "hand": "right", "image_size": [640, 480],
//!  "keypoints": [[u, v], ... 21], "confidence": [21 numbers in 0..1]}
//! ```
//!
//! `order` (default mediapipe), `hand` (default right), `image_size` and `confidence`
//! (default 1 each) are optional; a keypoint may be `null` (missing, confidence 0); `units` is
//! `px`, or `normalized` (fractions of the image size, which `image_size` then must give).
//!
//! `phrit detect`'s output holds several such hand objects in a `hands` array (the order,
//! units and image size said once beside it, as [`crate::detector::json`] writes them): the
//! reader takes the hand the options name, else the first.

use std::path::Path;

use glam::Vec2;
use serde_json::Value;

use crate::camera::pinhole::{Camera, image_side};
use crate::fit::error::Keypoints2dError;
use crate::formats::{self, ImageSpace, ReadOptions};
use crate::hand::Hand;
use crate::skeleton::topology::KEYPOINT_NAMES;
use crate::skeleton::{KeypointOrder, NUM_KEYPOINTS};

/// Largest 2D keypoint file read (bytes).
pub const MAX_KEYPOINTS2D_BYTES: u64 = 16 << 20;

/// Fewest confident keypoints a 2D fit accepts.
pub const MIN_CONFIDENT: usize = 8;

/// How far outside the image (as a fraction of its width or height) a confident keypoint may
/// lie: detectors place keypoints of a hand cut by the frame a little outside it.
pub const OUTSIDE_MARGIN: f32 = 0.1;

/// One hand's 2D keypoints in one image.
#[derive(Clone, Debug, PartialEq)]
pub struct Keypoints2d {
    /// The hand's side.
    pub hand: Hand,
    /// The 21 keypoints (mediapipe order) in pixels; NaN where missing.
    pub points: [Vec2; NUM_KEYPOINTS],
    /// Per keypoint confidence in [0, 1]; 0 where missing.
    pub confidence: [f32; NUM_KEYPOINTS],
    /// The image size the file states, if it does.
    pub image_size: Option<(u32, u32)>,
    /// The format read: `phrit`, `openpose` or another [`formats::Format`]'s name.
    pub format: String,
    /// Whether phrit's detector (these networks) wrote them (`phrit detect`'s JSON): they
    /// are then fitted with its noise ([`crate::fit::photo::image::Origin::Detector`]).
    pub from_detector: bool,
    /// What the reader chose or changed (which hand of several it took).
    pub notes: Vec<String>,
}

/// How a 2D keypoint file is read.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Read2dOptions {
    /// The hand: picks one from a two-hand file, or overrides the side the file declares.
    pub hand: Option<Hand>,
    /// The image size, to turn normalised keypoints into pixels (and to check against).
    pub image_size: Option<(u32, u32)>,
    /// OpenPose: the person index (default: the first with 2D keypoints of the hand).
    pub select: Option<usize>,
    /// MediaPipe: the image was mirrored (selfie view) before detection.
    pub mirrored_image: bool,
}

fn invalid(name: &str, problem: impl Into<String>) -> Keypoints2dError {
    Keypoints2dError::File(crate::files::FileError::invalid(name, problem))
}

fn no_hand(name: &str, problem: String) -> Keypoints2dError {
    Keypoints2dError::NoHand {
        path: name.to_string(),
        problem,
    }
}

impl Keypoints2d {
    /// Reads a 2D keypoint file (at most [`MAX_KEYPOINTS2D_BYTES`]).
    pub fn load(path: &Path, opts: &Read2dOptions) -> Result<Keypoints2d, Keypoints2dError> {
        let name = path.display().to_string();
        let io = |source| Keypoints2dError::File(crate::files::FileError::io(name.clone(), source));
        let len = std::fs::metadata(path).map_err(io)?.len();
        if len > MAX_KEYPOINTS2D_BYTES {
            return Err(invalid(
                &name,
                format!("{len} bytes; a 2D keypoint file is at most {MAX_KEYPOINTS2D_BYTES}"),
            ));
        }
        let bytes = std::fs::read(path).map_err(io)?;
        Keypoints2d::parse(&bytes, &name, opts)
    }

    /// Parses a 2D keypoint file's bytes; `name` labels errors. The format is told apart by
    /// content: a `people` array is OpenPose, `keypoints` of pairs phrit's own, anything else
    /// goes to [`formats::read_bytes`] for its image keypoints.
    pub fn parse(
        bytes: &[u8],
        name: &str,
        opts: &Read2dOptions,
    ) -> Result<Keypoints2d, Keypoints2dError> {
        if bytes.len() as u64 > MAX_KEYPOINTS2D_BYTES {
            return Err(invalid(name, "too large for a 2D keypoint file"));
        }
        let text = std::str::from_utf8(bytes).ok();
        let json_like = text.is_some_and(|t| t.trim_start().starts_with(['{', '[']));
        let value: Option<Value> = match text.map(serde_json::from_str::<Value>) {
            Some(Ok(v)) => Some(v),
            Some(Err(e)) if json_like => {
                return Err(invalid(name, format!("not valid JSON: {e}")));
            }
            _ => None,
        };
        match &value {
            Some(Value::Object(m)) if m.contains_key("people") => openpose(m, name, opts),
            Some(Value::Object(m)) if matches!(m.get("hands"), Some(Value::Array(_))) => {
                detection(m, name, opts)
            }
            Some(Value::Object(m)) if m.contains_key("keypoints") && !m.contains_key("frames") => {
                phrit(m, name, opts)
            }
            _ => other_format(bytes, name, opts),
        }
    }

    /// Number of keypoints with confidence above `min` and finite coordinates.
    pub fn confident(&self, min: f32) -> usize {
        (0..NUM_KEYPOINTS)
            .filter(|&k| self.is_confident(k, min))
            .count()
    }

    /// True when keypoint `k` has confidence above `min` and finite coordinates.
    pub fn is_confident(&self, k: usize, min: f32) -> bool {
        self.confidence[k] > min && self.points[k].is_finite()
    }

    /// The weights a fit gives the keypoints: the confidence where above `min`, else 0.
    pub fn weights(&self, min: f32) -> [f32; NUM_KEYPOINTS] {
        std::array::from_fn(|k| {
            if self.is_confident(k, min) {
                self.confidence[k]
            } else {
                0.0
            }
        })
    }

    /// Checks the keypoints (file `name`) against `camera` (file `camera_name`): the image
    /// size the file states, and at least [`MIN_CONFIDENT`] confident keypoints inside the
    /// image up to [`OUTSIDE_MARGIN`]. A confident keypoint further out (a detector's
    /// extrapolation past the frame) is dropped (its confidence set to 0) rather than the file
    /// refused; returns a note for each one dropped. Coordinates that all lie in 0..1 while
    /// some fall outside are taken as normalised ones given as pixels, and refused.
    pub fn check(
        &mut self,
        name: &str,
        camera: &Camera,
        camera_name: &str,
        min_confidence: f32,
    ) -> Result<Vec<String>, Keypoints2dError> {
        if let Some(size) = self.image_size {
            camera.check_size(camera_name, name, size)?;
        }
        let (w, h) = (camera.width as f32, camera.height as f32);
        let (mx, my) = (OUTSIDE_MARGIN * w, OUTSIDE_MARGIN * h);
        let all_unit = self
            .points
            .iter()
            .filter(|p| p.is_finite())
            .all(|p| (0.0..=1.0).contains(&p.x) && (0.0..=1.0).contains(&p.y));
        let mut notes = Vec::new();
        for (k, joint) in KEYPOINT_NAMES.iter().enumerate() {
            if !self.is_confident(k, min_confidence) {
                continue;
            }
            let p = self.points[k];
            if p.x < -mx || p.y < -my || p.x > w + mx || p.y > h + my {
                if all_unit {
                    return Err(invalid(
                        name,
                        format!(
                            "keypoint {k} ({joint}) at ({:.1}, {:.1}) px is outside the {}×{} image (all keypoints are within 0..1: normalised coordinates? give units \"normalized\" and the image size)",
                            p.x, p.y, camera.width, camera.height
                        ),
                    ));
                }
                self.confidence[k] = 0.0;
                notes.push(format!(
                    "keypoint {k} ({joint}) at ({:.1}, {:.1}) px lies outside the {}×{} image: not used",
                    p.x, p.y, camera.width, camera.height
                ));
            }
        }
        let n = self.confident(min_confidence);
        if n < MIN_CONFIDENT {
            let dropped = if notes.is_empty() {
                String::new()
            } else {
                format!(" ({} dropped outside the image)", notes.len())
            };
            return Err(invalid(
                name,
                format!(
                    "only {n} of 21 keypoints are confident (confidence above {min_confidence}, finite){dropped}; a 2D fit needs at least {MIN_CONFIDENT}"
                ),
            ));
        }
        Ok(notes)
    }

    /// phrit's 2D keypoint JSON of these keypoints (missing ones as `null`).
    pub fn to_json(&self) -> String {
        let pts: Vec<String> = self
            .points
            .iter()
            .map(|p| {
                if p.is_finite() {
                    format!("[{}, {}]", p.x, p.y)
                } else {
                    "null".into()
                }
            })
            .collect();
        let conf: Vec<String> = self.confidence.iter().map(|c| c.to_string()).collect();
        let size = self
            .image_size
            .map(|(w, h)| format!("\n  \"image_size\": [{w}, {h}],"))
            .unwrap_or_default();
        format!(
            "{{\n  \"order\": \"mediapipe\",\n  \"units\": \"px\",\n  \"hand\": \"{}\",{size}\n  \"keypoints\": [{}],\n  \"confidence\": [{}]\n}}\n",
            self.hand.name(),
            pts.join(", "),
            conf.join(", ")
        )
    }
}

/// A finite JSON number.
fn number(v: &Value, what: &str) -> Result<f32, String> {
    let x = v
        .as_f64()
        .ok_or_else(|| format!("{what} is not a number"))?;
    if !x.is_finite() || x.abs() > 1e7 {
        return Err(format!("{what} = {x} is not a finite pixel coordinate"));
    }
    Ok(x as f32)
}

/// phrit's own 2D keypoint JSON.
fn phrit(
    m: &serde_json::Map<String, Value>,
    name: &str,
    opts: &Read2dOptions,
) -> Result<Keypoints2d, Keypoints2dError> {
    let bad = |p: String| invalid(name, p);
    let text = |key: &str| -> Result<Option<&str>, Keypoints2dError> {
        match m.get(key) {
            None | Some(Value::Null) => Ok(None),
            Some(Value::String(s)) => Ok(Some(s)),
            Some(_) => Err(bad(format!("\"{key}\" is not a string"))),
        }
    };
    let order: KeypointOrder = match text("order")? {
        Some(s) => s.parse().map_err(bad)?,
        None => KeypointOrder::Mediapipe,
    };
    let normalised = match text("units")? {
        Some("px") | None => false,
        Some("normalized") | Some("normalised") => true,
        Some(other) => {
            return Err(bad(format!(
                "units {other:?}: 2D keypoints are in \"px\" or \"normalized\""
            )));
        }
    };
    let file_hand: Option<Hand> = text("hand")?.map(str::parse).transpose().map_err(bad)?;
    let image_size = match m.get("image_size") {
        None | Some(Value::Null) => None,
        Some(Value::Array(a)) if a.len() == 2 => {
            let side = |v: &Value, what: &str| {
                v.as_f64()
                    .ok_or_else(|| format!("image_size {what} is not a number"))
                    .and_then(|x| image_side(x, &format!("image_size {what}")))
            };
            Some((
                side(&a[0], "width").map_err(bad)?,
                side(&a[1], "height").map_err(bad)?,
            ))
        }
        Some(_) => return Err(bad("\"image_size\" is not [width, height]".into())),
    };
    let Some(Value::Array(kps)) = m.get("keypoints") else {
        return Err(bad("\"keypoints\" is not an array".into()));
    };
    if kps.len() != NUM_KEYPOINTS {
        return Err(bad(format!(
            "{} keypoints; expected 21 [u, v] pairs",
            kps.len()
        )));
    }
    let mut points = [Vec2::NAN; NUM_KEYPOINTS];
    let mut present = [false; NUM_KEYPOINTS];
    for (k, v) in kps.iter().enumerate() {
        match v {
            Value::Null => {}
            Value::Array(p) if p.len() == 2 => {
                points[k] = Vec2::new(
                    number(&p[0], &format!("keypoint {k} u")).map_err(bad)?,
                    number(&p[1], &format!("keypoint {k} v")).map_err(bad)?,
                );
                present[k] = true;
            }
            _ => {
                return Err(bad(format!("keypoint {k} is not an [u, v] pair or null")));
            }
        }
    }
    let mut confidence = [1.0f32; NUM_KEYPOINTS];
    match m.get("confidence") {
        None | Some(Value::Null) => {}
        Some(Value::Array(c)) if c.len() == NUM_KEYPOINTS => {
            for (k, v) in c.iter().enumerate() {
                let x = number(v, &format!("confidence {k}")).map_err(bad)?;
                if !(0.0..=1.0).contains(&x) {
                    return Err(bad(format!("confidence {k} = {x} is not in 0..1")));
                }
                confidence[k] = x;
            }
        }
        Some(_) => return Err(bad("\"confidence\" is not an array of 21 numbers".into())),
    }
    for k in 0..NUM_KEYPOINTS {
        if !present[k] {
            confidence[k] = 0.0;
        }
    }
    if normalised {
        let Some((w, h)) = image_size.or(opts.image_size) else {
            return Err(bad(
                "normalized keypoints need the image size (\"image_size\", --image or --camera)"
                    .into(),
            ));
        };
        for p in &mut points {
            *p *= Vec2::new(w as f32, h as f32);
        }
    }
    Ok(Keypoints2d {
        hand: opts.hand.or(file_hand).unwrap_or_default(),
        points: order.to_mediapipe(&points),
        confidence: order.to_mediapipe(&confidence),
        image_size,
        format: "phrit".into(),
        from_detector: false,
        notes: Vec::new(),
    })
}

/// `phrit detect`'s JSON of one image: a `hands` array of phrit 2D keypoint objects (the
/// order, units and image size said once beside it); `--hand` picks one, else the first.
fn detection(
    m: &serde_json::Map<String, Value>,
    name: &str,
    opts: &Read2dOptions,
) -> Result<Keypoints2d, Keypoints2dError> {
    let hands = m
        .get("hands")
        .and_then(Value::as_array)
        .map_or(&[][..], Vec::as_slice);
    let side = |v: &Value| {
        v.get("hand")
            .and_then(Value::as_str)
            .map(str::to_ascii_lowercase)
    };
    let chosen = match opts.hand {
        Some(h) => hands.iter().find(|v| side(v).as_deref() == Some(h.name())),
        None => hands.first(),
    };
    let Some(Value::Object(hand)) = chosen else {
        let which = opts
            .hand
            .map_or("hand".to_string(), |h| format!("{h} hand"));
        return Err(no_hand(
            name,
            format!("no {which} among the {} detected hands", hands.len()),
        ));
    };
    let mut merged = hand.clone();
    for key in ["order", "units", "image_size"] {
        if let (Some(v), false) = (m.get(key), merged.contains_key(key)) {
            merged.insert(key.to_string(), v.clone());
        }
    }
    let mut kp = phrit(&merged, name, opts)?;
    kp.from_detector = m
        .get("detector")
        .and_then(Value::as_str)
        .is_some_and(crate::detector::json::is_these_networks);
    Ok(kp)
}

fn side_key(h: Hand) -> String {
    format!("hand_{}_keypoints_2d", h.name())
}

/// OpenPose's per-frame JSON: `people[i].hand_{right,left}_keypoints_2d`, 21 × (x, y, c).
fn openpose(
    m: &serde_json::Map<String, Value>,
    name: &str,
    opts: &Read2dOptions,
) -> Result<Keypoints2d, Keypoints2dError> {
    let Some(Value::Array(people)) = m.get("people") else {
        return Err(invalid(name, "\"people\" is not an array"));
    };
    let has = |p: &Value, h: Hand| {
        p.get(side_key(h))
            .and_then(Value::as_array)
            .is_some_and(|a| !a.is_empty())
    };
    let sides: Vec<Hand> = match opts.hand {
        Some(h) => vec![h],
        None => vec![Hand::Right, Hand::Left],
    };
    let persons: Vec<(usize, &Value)> = match opts.select {
        Some(i) => {
            let p = people.get(i).ok_or_else(|| {
                invalid(
                    name,
                    format!("no person {i} (the file has {})", people.len()),
                )
            })?;
            vec![(i, p)]
        }
        None => people.iter().enumerate().collect(),
    };
    // Of every hand present, the one with the most confident keypoints (the first on a tie):
    // a frame's other hand may be barely seen.
    let confident = |p: &Value, h: Hand| {
        p.get(side_key(h)).and_then(Value::as_array).map_or(0, |a| {
            a.chunks(3)
                .filter(|c| c.get(2).and_then(Value::as_f64).is_some_and(|v| v > 0.0))
                .count()
        })
    };
    let candidates: Vec<(usize, &Value, Hand, usize)> = persons
        .iter()
        .flat_map(|&(i, p)| {
            sides
                .iter()
                .filter(move |&&h| has(p, h))
                .map(move |&h| (i, p, h, confident(p, h)))
        })
        .collect();
    let best = candidates
        .iter()
        .enumerate()
        .max_by(|(ia, a), (ib, b)| a.3.cmp(&b.3).then(ib.cmp(ia)))
        .map(|(_, c)| *c);
    let mut notes = Vec::new();
    if let Some((i, _, h, n)) = best
        && candidates.len() > 1
    {
        let others: Vec<String> = candidates
            .iter()
            .filter(|c| (c.0, c.2) != (i, h))
            .map(|c| format!("person {}'s {} hand {}", c.0, c.2, c.3))
            .collect();
        notes.push(format!(
            "took person {i}'s {h} hand ({n} confident keypoints; {}): --hand and --select choose",
            others.join(", ")
        ));
    }
    let found = best.map(|(_, p, h, _)| (p, h));
    let Some((person, hand)) = found else {
        let which = opts
            .hand
            .map_or("hand".to_string(), |h| format!("{h} hand"));
        return Err(no_hand(
            name,
            format!("no person with 2D {which} keypoints (hand_*_keypoints_2d)"),
        ));
    };
    let key = side_key(hand);
    let flat = person
        .get(&key)
        .and_then(Value::as_array)
        .ok_or_else(|| invalid(name, format!("{key} is not an array")))?;
    if flat.len() != 3 * NUM_KEYPOINTS {
        return Err(invalid(
            name,
            format!("{key}: {} numbers, expected 63 (21 × x y c)", flat.len()),
        ));
    }
    let mut points = [Vec2::NAN; NUM_KEYPOINTS];
    let mut confidence = [0.0f32; NUM_KEYPOINTS];
    for k in 0..NUM_KEYPOINTS {
        let n =
            |i: usize, what: &str| number(&flat[3 * k + i], &format!("{key} keypoint {k} {what}"));
        let (x, y, c) = (
            n(0, "x").map_err(|e| invalid(name, e))?,
            n(1, "y").map_err(|e| invalid(name, e))?,
            n(2, "c").map_err(|e| invalid(name, e))?,
        );
        if c > 0.0 {
            points[k] = Vec2::new(x, y);
            confidence[k] = c.min(1.0);
        }
    }
    // ControlNet's OpenPose JSON (the Stable Diffusion editors') states the image as
    // `canvas_width` × `canvas_height` and may give coordinates as fractions of it.
    let side = |k: &str| {
        m.get(k)
            .and_then(Value::as_f64)
            .filter(|v| {
                v.fract() == 0.0 && (1.0..=f64::from(crate::files::MAX_IMAGE_SIDE)).contains(v)
            })
            .map(|v| v as u32)
    };
    let canvas = match (m.get("canvas_width"), m.get("canvas_height")) {
        (None, None) => None,
        _ => Some(side("canvas_width").zip(side("canvas_height")).ok_or_else(|| {
            invalid(
                name,
                "\"canvas_width\" and \"canvas_height\" must both be whole numbers of pixels",
            )
        })?),
    };
    if let Some(size) = canvas {
        notes.extend(super::canvas::to_pixels(&mut points, &mut confidence, size));
    }
    Ok(Keypoints2d {
        hand,
        points,
        confidence,
        image_size: canvas,
        format: "openpose".into(),
        from_detector: false,
        notes,
    })
}

/// Any other keypoint format with image keypoints (MediaPipe's landmarks, FreiHAND, …).
fn other_format(
    bytes: &[u8],
    name: &str,
    opts: &Read2dOptions,
) -> Result<Keypoints2d, Keypoints2dError> {
    let ro = ReadOptions {
        hand: opts.hand,
        image_size: opts.image_size,
        mirrored_image: opts.mirrored_image,
        ..ReadOptions::default()
    };
    let rec = formats::read_bytes(bytes, name, &ro)?;
    let track = match opts.hand {
        Some(h) => rec.track(h),
        None => rec.track(Hand::Right).or(rec.hands.first()),
    }
    .ok_or_else(|| no_hand(name, "no hand of the requested side".into()))?;
    let Some(image) = &track.image else {
        return Err(invalid(
            name,
            format!(
                "a {} file without 2D image keypoints",
                rec.format.info().name
            ),
        ));
    };
    if image.space == ImageSpace::Normalized {
        return Err(invalid(
            name,
            "image landmarks are normalised and the image size is unknown (give --image or --camera)",
        ));
    }
    let points = *image
        .points
        .first()
        .ok_or_else(|| invalid(name, "no frames"))?;
    let confidence = std::array::from_fn(|k| {
        if points[k].is_finite() {
            track.confidence.first().map_or(1.0, |c| c[k])
        } else {
            0.0
        }
    });
    Ok(Keypoints2d {
        hand: track.hand,
        points,
        confidence,
        image_size: opts.image_size,
        format: rec.format.info().name.to_string(),
        from_detector: false,
        notes: Vec::new(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file(points: &str, extra: &str) -> String {
        format!(
            r#"{{"order": "mediapipe", "units": "px", "hand": "right"{extra}, "keypoints": {points}}}"#
        )
    }

    fn grid() -> String {
        let pts: Vec<String> = (0..21)
            .map(|k| format!("[{}, {}]", 100 + 10 * (k % 5), 100 + 12 * (k / 5)))
            .collect();
        format!("[{}]", pts.join(", "))
    }

    fn camera() -> Camera {
        Camera::default_for(640, 480).unwrap()
    }

    #[test]
    fn phrit_files_read_and_check() {
        let text = file(&grid(), r#", "image_size": [640, 480]"#);
        let k = Keypoints2d::parse(text.as_bytes(), "k.json", &Read2dOptions::default()).unwrap();
        assert_eq!(k.points[3], Vec2::new(130.0, 100.0));
        assert_eq!(k.image_size, Some((640, 480)));
        let mut k = k;
        assert!(
            k.check("k.json", &camera(), "K.json", 0.0)
                .unwrap()
                .is_empty()
        );
        let back = Keypoints2d::parse(k.to_json().as_bytes(), "k2.json", &Read2dOptions::default())
            .unwrap();
        assert_eq!(back, k);
    }

    #[test]
    fn each_bad_input_says_what_is_wrong() {
        let cam = camera();
        let check = |text: &str| -> String {
            let e = match Keypoints2d::parse(text.as_bytes(), "k.json", &Read2dOptions::default()) {
                Err(e) => e.to_string(),
                Ok(mut k) => k
                    .check("k.json", &cam, "K.json", 0.3)
                    .map(|notes| {
                        if notes.is_empty() {
                            "ok".to_string()
                        } else {
                            notes.join("; ")
                        }
                    })
                    .unwrap_or_else(|e| e.to_string()),
            };
            // Every error names the keypoint file (notes are not errors).
            assert!(
                e == "ok" || e.contains("not used") || e.contains("k.json"),
                "{e}"
            );
            e
        };
        let conf: Vec<String> = (0..21)
            .map(|k| if k < 7 { "0.9" } else { "0.1" }.to_string())
            .collect();
        let few = file(
            &grid(),
            &format!(r#", "confidence": [{}]"#, conf.join(", ")),
        );
        assert!(check(&few).contains("only 7 of 21"), "{}", check(&few));
        // One keypoint far outside (a detector's extrapolation): dropped, said in a note.
        let outside = file(&grid().replacen("[100, 100]", "[900, 100]", 1), "");
        let e = check(&outside);
        assert!(
            e.contains("keypoint 0 (wrist)") && e.contains("outside the 640×480 image: not used"),
            "{e}"
        );
        // Most of them outside: too few left, said so.
        let mut far = grid();
        for x in ["100", "110", "120", "130", "140"] {
            far = far.replace(
                &format!("[{x}, "),
                &format!("[{}, ", x.parse::<i32>().unwrap() + 2000),
            );
        }
        let e = check(&file(&far, ""));
        assert!(
            e.starts_with("k.json: ") && e.contains("dropped outside the image"),
            "{e}"
        );
        let mismatch = file(&grid(), r#", "image_size": [1280, 720]"#);
        assert!(
            check(&mismatch).contains("1280×720"),
            "{}",
            check(&mismatch)
        );
        assert!(check(&file("[[1, 2]]", "")).contains("1 keypoints"));
        assert!(check(r#"{"keypoints": [[1, "a"]"#).starts_with("k.json: "));
        let nan = file(&grid().replacen("[100, 100]", "[1e999, 100]", 1), "");
        assert!(check(&nan).starts_with("k.json: "), "{}", check(&nan));
        let units = file(&grid(), "").replace("\"px\"", "\"mm\"");
        assert!(check(&units).contains("units"));
        let normal = file(&grid(), "").replace("\"px\"", "\"normalized\"");
        assert!(check(&normal).contains("image size"));
    }

    #[test]
    fn openpose_2d_arrays_read_with_their_confidence() {
        let flat: Vec<String> = (0..21)
            .map(|k| {
                format!(
                    "{}, {}, {}",
                    200 + k,
                    150 + k,
                    if k == 4 { 0.0 } else { 0.8 }
                )
            })
            .collect();
        let text = format!(
            r#"{{"version": 1.3, "people": [{{"hand_left_keypoints_2d": [], "hand_right_keypoints_2d": [{}]}}]}}"#,
            flat.join(", ")
        );
        let k = Keypoints2d::parse(text.as_bytes(), "op.json", &Read2dOptions::default()).unwrap();
        assert_eq!(k.hand, Hand::Right);
        assert_eq!(k.format, "openpose");
        assert_eq!(k.points[2], Vec2::new(202.0, 152.0));
        assert!(k.points[4].is_nan() && k.confidence[4] == 0.0);
        assert_eq!(k.confident(0.5), 20);
        let left = Read2dOptions {
            hand: Some(Hand::Left),
            ..Default::default()
        };
        assert!(Keypoints2d::parse(text.as_bytes(), "op.json", &left).is_err());
    }

    #[test]
    fn of_two_openpose_hands_the_better_seen_one_is_taken_and_said() {
        // The right hand with 5 confident keypoints, the left with 21.
        let hand = |confident: usize| -> String {
            (0..21)
                .map(|k| {
                    let c = if k < confident { 0.8 } else { 0.0 };
                    format!("{}, {}, {c}", 200 + k, 150 + k)
                })
                .collect::<Vec<_>>()
                .join(", ")
        };
        let text = format!(
            r#"{{"people": [{{"hand_right_keypoints_2d": [{}], "hand_left_keypoints_2d": [{}]}}]}}"#,
            hand(5),
            hand(21)
        );
        let k = Keypoints2d::parse(text.as_bytes(), "op.json", &Read2dOptions::default()).unwrap();
        assert_eq!(k.hand, Hand::Left);
        assert_eq!(k.confident(0.5), 21);
        assert!(
            k.notes.len() == 1
                && k.notes[0].contains("left hand (21")
                && k.notes[0].contains("right hand 5"),
            "{:?}",
            k.notes
        );
        // ControlNet's variant: fractions of the canvas, which is the image size.
        let unit: String = (0..21)
            .map(|k| format!("{}, {}, 0.9", 0.3 + 0.01 * k as f32, 0.4 + 0.01 * k as f32))
            .collect::<Vec<_>>()
            .join(", ");
        let cn = format!(
            r#"{{"people": [{{"hand_right_keypoints_2d": [{unit}]}}], "canvas_width": 512, "canvas_height": 768}}"#
        );
        let k = Keypoints2d::parse(cn.as_bytes(), "cn.json", &Read2dOptions::default()).unwrap();
        assert_eq!(k.image_size, Some((512, 768)));
        assert!((k.points[0] - Vec2::new(0.3 * 512.0, 0.4 * 768.0)).length() < 1e-3);
        assert!(
            k.notes.iter().any(|n| n.contains("512×768 canvas")),
            "{:?}",
            k.notes
        );
        // Against a camera of another size, refused, naming the file.
        let mut k = k;
        let e = k
            .check("cn.json", &camera(), "K.json", 0.3)
            .unwrap_err()
            .to_string();
        assert!(e.contains("512×768"), "{e}");
        // --hand still chooses.
        let right = Read2dOptions {
            hand: Some(Hand::Right),
            ..Default::default()
        };
        let k = Keypoints2d::parse(text.as_bytes(), "op.json", &right).unwrap();
        assert_eq!((k.hand, k.notes.len()), (Hand::Right, 0));
    }
}

//! Keypoint files: `read_keypoints` (any format the CLI reads) and `write_pose` (phrit pose
//! files and sequences).

use std::path::PathBuf;

use numpy::IntoPyArray;
use numpy::ndarray::{Array2, Array3};
use phrit::formats::{Format, ReadOptions, Recording, Track};
use phrit::pose_file::Units;
use phrit::skeleton::{KeypointOrder, NUM_KEYPOINTS};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyTuple};

use crate::convert::{
    f32_array, float_array, keypoint_frames, parse_hand, parse_order, parse_units,
};
use crate::errors::{Fail, input, io_fail};
use crate::signature::Signature;

/// `read_keypoints`' arguments.
struct ReadArgs {
    path: PathBuf,
    format: String,
    hand: Option<String>,
    units: Option<String>,
    mirrored_image: bool,
    min_confidence: f32,
    select: Option<String>,
    fill_gaps: bool,
    mediapipe_labels: Option<String>,
    strict: bool,
}

impl ReadArgs {
    const SIGNATURE: Signature = Signature {
        name: "read_keypoints",
        params: &[
            "path",
            "format",
            "hand",
            "units",
            "mirrored_image",
            "min_confidence",
            "select",
            "fill_gaps",
            "mediapipe_labels",
            "strict",
        ],
        required: 1,
    };

    /// Binds a call's arguments (defaults as in the text signature).
    fn bind(args: &Bound<'_, PyTuple>, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<Self> {
        let a = Self::SIGNATURE.bind(args, kwargs)?;
        Ok(ReadArgs {
            path: a.req("path")?,
            format: a.or("format", "auto".into())?,
            hand: a.or("hand", None)?,
            units: a.or("units", None)?,
            mirrored_image: a.or("mirrored_image", false)?,
            min_confidence: a.or("min_confidence", 0.0)?,
            select: a.or("select", None)?,
            fill_gaps: a.or("fill_gaps", true)?,
            mediapipe_labels: a.or("mediapipe_labels", None)?,
            strict: a.or("strict", false)?,
        })
    }

    /// The reader's options.
    fn options(self) -> PyResult<(PathBuf, ReadOptions)> {
        let opts = ReadOptions {
            format: match self.format.as_str() {
                "auto" => None,
                f => Some(
                    f.parse::<Format>()
                        .map_err(|e| input(format!("format: {e}")))?,
                ),
            },
            units: self.units.as_deref().map(parse_units).transpose()?,
            hand: self.hand.as_deref().map(parse_hand).transpose()?,
            mirrored_image: self.mirrored_image,
            min_confidence: self.min_confidence,
            fill_gaps: self.fill_gaps,
            select: self.select,
            mediapipe_labels: self
                .mediapipe_labels
                .as_deref()
                .map(|l| {
                    l.parse::<phrit::formats::MediapipeLabels>()
                        .map_err(|e| input(format!("mediapipe_labels: {e}")))
                })
                .transpose()?,
            strict: self.strict,
            ..ReadOptions::default()
        };
        Ok((self.path, opts))
    }
}

/// Reads a keypoint file (or folder of per-frame files) in any format the CLI reads
/// (`format="auto"` detects it): MediaPipe, OpenPose, FreiHAND, HO-3D, InterHand2.6M,
/// DexYCB, HaMeR, and phrit pose/sequence JSON, `.jsonl`, `.npy` and `.npz`.
///
/// Returns a dict: `format`, `fps` (or None), `times` (`(T,)` or None), `notes` (what the
/// reader assumed), `hands` (`{side: {"keypoints": (T, 21, 3), "confidence": (T, 21)}}`,
/// mediapipe order, metres), and, when the file holds one hand (or `hand` picks one), that
/// track's `hand`, `keypoints` and `confidence` at the top level. `mediapipe_labels`
/// (`"subject"` or `"mirrored"`) says how a MediaPipe file's handedness labels are meant
/// (`--mediapipe-labels`: Tasks results of 0.10.3 and older label as a mirrored view does).
/// `strict` refuses a hand whose skeleton does not look like a hand (a wrong joint order or
/// units) instead of reading it with a note (`--strict`).
#[pyfunction]
#[pyo3(signature = (*args, **kwargs))]
#[pyo3(
    text_signature = r#"(path, format="auto", hand=None, units=None, mirrored_image=False, min_confidence=0.0, select=None, fill_gaps=True, mediapipe_labels=None, strict=False)"#
)]
pub fn read_keypoints<'py>(
    args: &Bound<'py, PyTuple>,
    kwargs: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let py = args.py();
    let (path, opts) = ReadArgs::bind(args, kwargs)?.options()?;
    let rec = py.detach(|| phrit::formats::read(&path, &opts).map_err(Fail::from))?;
    recording_dict(py, &rec, opts.hand)
}

/// A recording as `read_keypoints` returns it; `hand` picks the track of a two-hand one for
/// the top-level `keypoints`.
pub fn recording_dict<'py>(
    py: Python<'py>,
    rec: &phrit::formats::Recording,
    hand: Option<phrit::Hand>,
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("format", rec.format.name())?;
    d.set_item("fps", rec.fps)?;
    match &rec.times {
        Some(t) => d.set_item("times", f32_array(py, t.clone()))?,
        None => d.set_item("times", py.None())?,
    }
    d.set_item("notes", rec.notes.clone())?;
    let hands = PyDict::new(py);
    for t in &rec.hands {
        hands.set_item(t.hand.name(), track_dict(py, t)?)?;
    }
    let chosen = match (rec.hands.as_slice(), hand) {
        ([one], _) => Some(one),
        (_, Some(h)) => rec.track(h),
        _ => None,
    };
    if let Some(t) = chosen {
        let td = track_dict(py, t)?;
        d.set_item("hand", t.hand.name())?;
        d.set_item("keypoints", td.get_item("keypoints")?)?;
        d.set_item("confidence", td.get_item("confidence")?)?;
    }
    d.set_item("hands", hands)?;
    d.set_item("frames", rec.frame_count())?;
    Ok(d)
}

/// A track as `{"keypoints": (T, 21, 3), "confidence": (T, 21)}` float32 arrays.
fn track_dict<'py>(py: Python<'py>, t: &Track) -> PyResult<Bound<'py, PyDict>> {
    let h = PyDict::new(py);
    let n = t.frames.len();
    let kp: Vec<f32> = t
        .frames
        .iter()
        .flatten()
        .flat_map(|p| p.to_array())
        .collect();
    h.set_item(
        "keypoints",
        Array3::from_shape_vec((n, NUM_KEYPOINTS, 3), kp)
            .map_err(|e| input(e.to_string()))?
            .into_pyarray(py),
    )?;
    let c: Vec<f32> = t.confidence.iter().flatten().copied().collect();
    h.set_item(
        "confidence",
        Array2::from_shape_vec((t.confidence.len(), NUM_KEYPOINTS), c)
            .map_err(|e| input(e.to_string()))?
            .into_pyarray(py),
    )?;
    Ok(h)
}

/// Writes keypoints (mediapipe order, metres) as a phrit file, atomically.
///
/// `(21, 3)`: a pose file in `order` and `units` (`.json`), or a one-frame `.npy`/`.npz`.
/// `(T, 21, 3)`: a sequence (`.json`, `.npz` or `.npy`; mediapipe order, metres) with
/// optional `fps` and `confidence` `(T, 21)`. Returns the files written.
#[pyfunction]
#[pyo3(signature = (path, keypoints, hand="right", order="mediapipe", units="m", fps=None, confidence=None))]
pub fn write_pose(
    path: PathBuf,
    keypoints: &Bound<'_, PyAny>,
    hand: &str,
    order: &str,
    units: &str,
    fps: Option<f32>,
    confidence: Option<&Bound<'_, PyAny>>,
) -> PyResult<Vec<PathBuf>> {
    let py = keypoints.py();
    let hand = parse_hand(hand)?;
    let file_order = parse_order(order)?;
    let file_units = parse_units(units)?;
    let (frames, batched) = keypoint_frames(keypoints, "mediapipe", "m")?;
    for (i, f) in frames.iter().enumerate() {
        if let Some(j) = f.iter().position(|p| !p.is_finite()) {
            return Err(input(format!("keypoints[{i}]: keypoint {j} is not finite")).into());
        }
    }
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let numpy_file = ext == "npz" || ext == "npy";
    if !batched && !numpy_file && confidence.is_none() && fps.is_none() {
        py.detach(|| phrit::pose_file::write(&path, &frames[0], hand, file_order, file_units))
            .map_err(|e| io_fail(&path, e))?;
        return Ok(vec![path]);
    }
    if file_order != KeypointOrder::Mediapipe || file_units != Units::M {
        return Err(
            input("sequences and NumPy files are written in mediapipe order and metres").into(),
        );
    }
    let mut track = Track::new(hand, frames);
    if let Some(c) = confidence.filter(|c| !c.is_none()) {
        let a = float_array(c, "confidence")?;
        let n = track.frames.len();
        if a.shape() != [n, NUM_KEYPOINTS] && !(n == 1 && a.shape() == [NUM_KEYPOINTS]) {
            return Err(input(format!(
                "confidence: expected shape ({n}, 21), got {:?}",
                a.shape()
            ))
            .into());
        }
        let v: Vec<f32> = a.iter().map(|&x| x as f32).collect();
        track.confidence = v
            .chunks_exact(NUM_KEYPOINTS)
            .map(|r| std::array::from_fn(|j| r[j]))
            .collect();
    }
    let mut rec = Recording::new(Format::Phrit);
    if let Some(f) = fps {
        if !(f > 0.0 && f.is_finite()) {
            return Err(input("fps must be a positive number").into());
        }
        rec.fps = Some(f);
    }
    rec.hands.push(track);
    Ok(py.detach(|| phrit::formats::write(&path, &rec, Format::Phrit).map_err(Fail::from))?)
}

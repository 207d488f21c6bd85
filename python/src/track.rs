//! `track` and `Model.fit_image`: a video's hands followed and fitted into a clip (or a
//! folder of another tool's 2D keypoints lifted to one), and a photo's hands detected and
//! fitted, through the crate's `fit::video` and `fit::photo`.

use std::path::PathBuf;

use phrit::camera::pinhole::Camera;
use phrit::detector::{DetectorOptions, TrackerOptions};
use phrit::fit::inputs::PRIOR_SAMPLES;
use phrit::fit::video::{KeypointFolder, lift_keypoint_folder};
use phrit::fit::{
    PhotoFitError, PhotoFitOptions, ShapePrior, VideoFitOptions, VideoFitter, fit_photo,
};
use phrit::formats::Format;
use phrit::motion::{CleanOptions, Smoothing};
use phrit::skeleton::Skeleton;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyTuple};

use crate::convert::{f32_array, vec3s_array};
use crate::detect::{detector, hand_dict, rgb_image};
use crate::errors::{Fail, Kind, Res, input, missing_or, other};
use crate::model::Model;
use crate::signature::Signature;

/// The camera: a `K.json` path, a dict with `fx`, `fy`, `cx`, `cy`, or `None` for the default
/// camera of a `size` image.
fn camera(obj: Option<&Bound<'_, PyAny>>, size: (u32, u32)) -> Res<Camera> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else {
        return Camera::default_for(size.0, size.1).map_err(other);
    };
    let c = if let Ok(path) = obj.extract::<PathBuf>() {
        Camera::load(&path).map_err(|e| Fail {
            kind: missing_or(&path, Kind::Input),
            msg: e.to_string(),
        })?
    } else {
        let get = |k: &str| -> Res<f32> {
            obj.get_item(k)
                .and_then(|v| v.extract::<f32>())
                .map_err(|_| input(format!("camera: expected a number \"{k}\"")))
        };
        Camera::new(
            get("fx")?,
            get("fy")?,
            get("cx")?,
            get("cy")?,
            size.0,
            size.1,
        )
        .map_err(|e| input(format!("camera: {e}")))?
    };
    c.check_size("camera", "the image", size)
        .map_err(|e| input(e.to_string()))?;
    Ok(c)
}

/// The clean-up `smooth` names ("offline", "one-euro" or "none").
fn clean_options(smooth: &str) -> Res<CleanOptions> {
    let mut o = CleanOptions::default();
    o.smoothing = match smooth {
        "offline" => o.smoothing,
        "one-euro" => Smoothing::OneEuro(Default::default()),
        "none" => Smoothing::None,
        s => {
            return Err(input(format!(
                "smooth: \"{s}\" is not one of \"offline\", \"one-euro\", \"none\""
            )));
        }
    };
    Ok(o)
}

/// Follows and fits the hands of the video at `video` (read through ffmpeg) as `phrit
/// track` does, and cleans them into a clip with one skeleton per hand.
///
/// Returns `read_keypoints`' dict of the clip (camera coordinates, metres: `fps`, `times`,
/// `hands` by side with `keypoints` `(T, 21, 3)` and `confidence` `(T, 21)`, `notes`), plus
/// `fitted` by side, `(T,)` booleans (the frames where the hand was seen and fitted). With
/// `out`, the clip is also written there as phrit's sequence file (`.json`, `.npz`).
/// `track`'s arguments.
struct TrackArgs<'py> {
    video: PathBuf,
    out: Option<PathBuf>,
    camera: Option<Bound<'py, PyAny>>,
    max_hands: usize,
    palm_interval: usize,
    min_confidence: f32,
    world: bool,
    smooth: String,
    frames: Option<usize>,
    boxes: Option<Vec<Vec<f32>>>,
    fps: f32,
    proportions: Option<Bound<'py, PyAny>>,
    each_frame_shape: bool,
    progress: Option<Bound<'py, PyAny>>,
}

impl<'py> TrackArgs<'py> {
    const SIGNATURE: Signature = Signature {
        name: "track",
        params: &[
            "video",
            "out",
            "camera",
            "max_hands",
            "palm_interval",
            "min_confidence",
            "world",
            "smooth",
            "frames",
            "boxes",
            "fps",
            "proportions",
            "each_frame_shape",
            "progress",
        ],
        required: 1,
    };

    /// Binds a call's arguments (defaults as in the text signature).
    fn bind(args: &Bound<'py, PyTuple>, kwargs: Option<&Bound<'py, PyDict>>) -> PyResult<Self> {
        let a = Self::SIGNATURE.bind(args, kwargs)?;
        Ok(TrackArgs {
            video: a.req("video")?,
            out: a.or("out", None)?,
            camera: a.or("camera", None)?,
            max_hands: a.or("max_hands", 2)?,
            palm_interval: a.or("palm_interval", 5)?,
            min_confidence: a.or("min_confidence", 0.3)?,
            world: a.or("world", true)?,
            smooth: a.or("smooth", "offline".into())?,
            frames: a.or("frames", None)?,
            boxes: a.or("boxes", None)?,
            fps: a.or("fps", 30.0)?,
            proportions: a.or("proportions", None)?,
            each_frame_shape: a.or("each_frame_shape", false)?,
            progress: a.or("progress", None)?,
        })
    }
}

/// `proportions=`: the hand's own keypoints in any pose (metres, MediaPipe order), `(21, 3)`
/// of a right hand or `(keypoints, "left"|"right")`; `None`: none given.
fn proportions(obj: Option<&Bound<'_, PyAny>>) -> Res<Option<Skeleton>> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else {
        return Ok(None);
    };
    let (points, hand) = match obj.extract::<(Bound<'_, PyAny>, String)>() {
        Ok((p, h)) => (p, crate::convert::parse_hand(&h)?),
        Err(_) => (obj.clone(), phrit::Hand::Right),
    };
    let bad = |e: Fail| input(format!("proportions: {}", e.msg));
    let (frames, batched) =
        crate::convert::keypoint_frames(&points, "mediapipe", "m").map_err(bad)?;
    if batched {
        return Err(input(
            "proportions: one hand's (21, 3) keypoints, not a batch",
        ));
    }
    let skeleton =
        Skeleton::new(frames[0], hand).map_err(|e| input(format!("proportions: {e}")))?;
    Ok(Some(skeleton))
}

/// `Model.fit_image`'s and `track`'s `proportions=`: one hand's (as [`proportions`] reads
/// it) or a list of `(keypoints, side)` pairs, at most one of each side; empty for `None`.
fn proportions_by_side(obj: Option<&Bound<'_, PyAny>>) -> Res<Vec<Skeleton>> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else {
        return Ok(Vec::new());
    };
    // A single `(keypoints, side)` pair is not a list of pairs: its side is no pair.
    let pairs = match obj.extract::<Vec<Bound<'_, PyAny>>>() {
        Ok(items)
            if !items.is_empty()
                && items
                    .iter()
                    .all(|i| i.extract::<(Bound<'_, PyAny>, String)>().is_ok()) =>
        {
            items
        }
        _ => return Ok(proportions(Some(obj))?.into_iter().collect()),
    };
    let mut out: Vec<Skeleton> = Vec::new();
    for pair in &pairs {
        let skeleton = proportions(Some(pair))?.expect("a pair is not None");
        if out.iter().any(|s| s.hand() == skeleton.hand()) {
            return Err(input(format!(
                "proportions: two of the {} hand; give at most one of each side",
                skeleton.hand()
            )));
        }
        out.push(skeleton);
    }
    Ok(out)
}

/// A keypoint folder's camera: a `K.json` path, a dict with `fx`, `fy`, `cx`, `cy`, `width`
/// and `height`, or `None` (the default camera of the size the files state).
fn folder_camera(obj: Option<&Bound<'_, PyAny>>) -> Res<Option<(Camera, String)>> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else {
        return Ok(None);
    };
    if let Ok(path) = obj.extract::<PathBuf>() {
        let c = Camera::load(&path).map_err(|e| Fail {
            kind: missing_or(&path, Kind::Input),
            msg: e.to_string(),
        })?;
        return Ok(Some((c, path.display().to_string())));
    }
    let get = |k: &str| -> Res<f32> {
        obj.get_item(k).and_then(|v| v.extract::<f32>()).map_err(|_| {
            input(format!(
                "camera: expected a number \"{k}\" (a keypoint folder's camera gives its image's width and height too)"
            ))
        })
    };
    let side = |k: &str| -> Res<u32> {
        let v = get(k)?;
        if v.fract() != 0.0 || v < 1.0 {
            return Err(input(format!(
                "camera: \"{k}\" must be a whole number of pixels"
            )));
        }
        Ok(v as u32)
    };
    let c = Camera::new(
        get("fx")?,
        get("fy")?,
        get("cx")?,
        get("cy")?,
        side("width")?,
        side("height")?,
    )
    .map_err(|e| input(format!("camera: {e}")))?;
    Ok(Some((c, "camera".to_string())))
}

/// Follows and fits the hands of the video at `video` (read through ffmpeg) as `phrit
/// track` does, and cleans them into a clip with one skeleton per hand.
///
/// Returns `read_keypoints`' dict of the clip (camera coordinates, metres: `fps`, `times`,
/// `hands` by side with `keypoints` `(T, 21, 3)` and `confidence` `(T, 21)`, `notes`), plus
/// `fitted` by side, `(T,)` booleans (the frames where the hand was seen and fitted). With
/// `out`, the clip is also written there as phrit's sequence file (`.json`, `.npz`).
/// `boxes`, `(x0, y0, x1, y1)` pixel boxes on the first frame (as `detect` takes them), finds
/// hands the palm detector misses there and follows them. `video` may also be a folder of
/// per-frame 2D keypoint files (OpenPose's, as `phrit track FOLDER` lifts them): `camera` then
/// gives the image's `width` and `height` too (else the files must state them), `fps` the rate.
/// `proportions`, the hand's own keypoints in any pose as `Model.fit_image` takes them (one
/// hand's, binding every frame's fit of either hand, or `(keypoints, side)` pairs, one of each
/// side, each binding its side's frames). Each side's frames are fitted with one shape, the
/// clip's own; `each_frame_shape=True` keeps each frame's own (`--each-frame-shape`).
/// `progress`, a callable, is called as `progress(stage, done, total)` after each frame
/// (`stage` `"frames"`, `total` the video's frame count or `None`) and each batch of the
/// clip's shape (`"shape"`, hands refitted of `total`); returning `False` stops the work with
/// `phrit.Error`. Ctrl-C (`KeyboardInterrupt`) stops it at the next frame or batch too.
#[pyfunction]
#[pyo3(signature = (*args, **kwargs))]
#[pyo3(
    text_signature = r#"(video, out=None, camera=None, max_hands=2, palm_interval=5, min_confidence=0.3, world=True, smooth="offline", frames=None, boxes=None, fps=30.0, proportions=None, each_frame_shape=False, progress=None)"#
)]
pub fn track<'py>(
    args: &Bound<'py, PyTuple>,
    kwargs: Option<&Bound<'py, PyDict>>,
) -> PyResult<Bound<'py, PyDict>> {
    let py = args.py();
    let TrackArgs {
        video,
        out,
        camera,
        max_hands,
        palm_interval,
        min_confidence,
        world,
        smooth,
        frames,
        boxes,
        fps,
        proportions,
        each_frame_shape,
        progress,
    } = TrackArgs::bind(args, kwargs)?;
    if let Some(p) = &progress
        && !p.is_callable()
    {
        return Err(input("progress must be a callable: progress(stage, done, total)").into());
    }
    let mut report = Report {
        progress: progress.map(Bound::unbind),
        raised: None,
    };
    let first_boxes = crate::detect::hand_boxes(boxes)?;
    let proportions = proportions_by_side(proportions.as_ref())?;
    if max_hands == 0 || palm_interval == 0 {
        return Err(input("max_hands and palm_interval must be at least 1").into());
    }
    let clean_opts = clean_options(&smooth)?;
    let name = video.display().to_string();
    let folder = video.is_dir();
    if folder && !first_boxes.is_empty() {
        return Err(input(format!(
            "{name}: boxes are for a video's first frame, not a keypoint folder"
        ))
        .into());
    }
    let source = if folder {
        Source::Folder(KeypointFolder {
            dir: video.clone(),
            camera: folder_camera(camera.as_ref())?,
            fps,
            frames,
        })
    } else {
        let reader = phrit::files::VideoReader::open(&video).map_err(|e| Fail {
            kind: missing_or(&video, Kind::Input),
            msg: e.to_string(),
        })?;
        let cam = self::camera(camera.as_ref(), reader.size)?;
        Source::Video(Box::new(reader), cam)
    };
    let result = py.detach(|| -> Res<_> {
        let t = phrit::Template::bundled().map_err(other)?;
        let options = VideoFitOptions {
            detector: DetectorOptions {
                max_hands,
                ..DetectorOptions::default()
            },
            tracker: TrackerOptions { palm_interval },
            min_confidence,
            world_prior: world,
            first_boxes,
            proportions,
            clip_shape: !each_frame_shape,
            ..VideoFitOptions::default()
        };
        let prior = ShapePrior::synthetic(&t.rest, PRIOR_SAMPLES);
        let mut fitter = match source {
            Source::Folder(f) => {
                lift_keypoint_folder(&f, &t.rest, prior, options, &mut |done, total| {
                    report.call("frames", done, Some(total))
                })
                .map_err(|e| match e {
                        phrit::fit::VideoFitError::Cancelled => cancelled(&name),
                        phrit::fit::VideoFitError::NoImageSize => input(format!(
                            "{name}: its files do not state the image's size: give camera= (a K.json, or a dict with width and height)"
                        )),
                        e => input(format!("{name}: {e}")),
                    })?
                    .0
            }
            Source::Video(mut reader, cam) => {
                let mut fitter = VideoFitter::new(detector()?, cam, &t.rest, prior, options);
                let limit = frames.unwrap_or(usize::MAX);
                let total = reader.frame_count.map(|n| n.min(limit));
                while fitter.frames().len() < limit {
                    let Some((frame, time)) =
                        reader.next_frame().map_err(|e| input(e.to_string()))?
                    else {
                        break;
                    };
                    fitter
                        .push(&frame, time as f32)
                        .map_err(|e| input(format!("{name}: {e}")))?;
                    if !report.call("frames", fitter.frames().len(), total) {
                        return Err(cancelled(&name));
                    }
                }
                fitter
            }
        };
        fitter
            .share_shape_with(&mut |done, total| report.call("shape", done, Some(total)))
            .map_err(|_| cancelled(&name))?;
        let raw = fitter.recording().map_err(|e| match e {
            phrit::fit::VideoFitError::NoHands if folder => input(format!("{name}: {e}")),
            phrit::fit::VideoFitError::NoHands => input(format!(
                "{name}: {e} (a hand the palm detector misses can be given with boxes=[(x0, y0, x1, y1)] on the first frame)"
            )),
            e => input(format!("{name}: {e}")),
        })?;
        let mut opts = clean_opts;
        if raw.frame_count() < 2 {
            opts.smoothing = Smoothing::None;
        }
        let (clip, _) = phrit::motion::clean(&raw, &opts)
            .map_err(|e| input(format!("{name}: clean-up: {e}")))?;
        if let Some(out) = &out {
            phrit::formats::write(out, &clip, Format::Phrit)?;
        }
        let fitted: Vec<(phrit::Hand, Vec<bool>)> = clip
            .hands
            .iter()
            .map(|t| {
                let seen = fitter
                    .frames()
                    .iter()
                    .map(|f| f.hands.iter().any(|h| h.fit.hand == t.hand))
                    .collect();
                (t.hand, seen)
            })
            .collect();
        Ok((clip, fitted))
    });
    if let Some(e) = report.raised {
        return Err(e);
    }
    let (clip, fitted) = result?;
    let d = crate::formats::recording_dict(py, &clip, None)?;
    let seen = PyDict::new(py);
    for (hand, v) in fitted {
        seen.set_item(hand.name(), numpy::PyArray1::from_vec(py, v))?;
    }
    d.set_item("fitted", seen)?;
    Ok(d)
}

/// `track`'s `progress` callable, and what it (or Ctrl-C) raised.
struct Report {
    progress: Option<Py<PyAny>>,
    raised: Option<PyErr>,
}

impl Report {
    /// Takes the interpreter for a moment: a pending signal (Ctrl-C) or an exception from
    /// `progress`, kept for the caller, or `False` returned from it stops the work (`false`).
    fn call(&mut self, stage: &str, done: usize, total: Option<usize>) -> bool {
        if self.raised.is_some() {
            return false;
        }
        Python::attach(|py| {
            let r = py.check_signals().and_then(|()| match &self.progress {
                Some(p) => p
                    .call1(py, (stage, done, total))
                    .map(|v| !v.bind(py).is(pyo3::types::PyBool::new(py, false))),
                None => Ok(true),
            });
            r.unwrap_or_else(|e| {
                self.raised = Some(e);
                false
            })
        })
    }
}

/// The error of a track stopped by its `progress`.
fn cancelled(name: &str) -> Fail {
    Fail {
        kind: Kind::Other,
        msg: format!("{name}: cancelled (progress returned False)"),
    }
}

/// Where `track`'s frames come from.
enum Source {
    /// A video, read through ffmpeg, and its camera.
    Video(Box<phrit::files::VideoReader>, Camera),
    /// A folder of 2D keypoint files.
    Folder(KeypointFolder),
}

/// `Model.fit_image`'s arguments.
pub struct FitImageArgs<'py> {
    image: Bound<'py, PyAny>,
    camera: Option<Bound<'py, PyAny>>,
    hand: Option<String>,
    min_confidence: f32,
    world: bool,
    resolution: usize,
    boxes: Option<Vec<Vec<f32>>>,
    proportions: Option<Bound<'py, PyAny>>,
}

impl<'py> FitImageArgs<'py> {
    const SIGNATURE: Signature = Signature {
        name: "Model.fit_image",
        params: &[
            "image",
            "camera",
            "hand",
            "min_confidence",
            "world",
            "resolution",
            "boxes",
            "proportions",
        ],
        required: 1,
    };

    /// Binds a call's arguments (defaults as in the text signature).
    pub fn bind(args: &Bound<'py, PyTuple>, kwargs: Option<&Bound<'py, PyDict>>) -> PyResult<Self> {
        let a = Self::SIGNATURE.bind(args, kwargs)?;
        Ok(FitImageArgs {
            image: a.req("image")?,
            camera: a.or("camera", None)?,
            hand: a.or("hand", None)?,
            min_confidence: a.or("min_confidence", 0.3)?,
            world: a.or("world", true)?,
            resolution: a.or("resolution", phrit::engine::DEFAULT_RESOLUTION)?,
            boxes: a.or("boxes", None)?,
            proportions: a.or("proportions", None)?,
        })
    }
}

/// `Model.fit_image`: every hand of the photo detected (or the hand in each of `boxes`, at
/// most two, as `detect` takes them) and fitted (one of each side), each a
/// dict of its detection (as `detect` gives it) with `keypoints3d` `(21, 3)` in camera
/// coordinates (metres, x right, y down, z forward), `bone_lengths` `(20,)`,
/// `reprojection_px` `(21,)`, `mean_reprojection_px` and `posed` (the model's surface).
pub fn fit_image<'py>(model: &Model, a: FitImageArgs<'py>) -> PyResult<Bound<'py, PyList>> {
    let py = a.image.py();
    let FitImageArgs {
        image,
        camera,
        hand,
        min_confidence,
        world,
        resolution,
        boxes,
        proportions,
    } = a;
    let boxes = crate::detect::hand_boxes(boxes)?;
    // Given, or a personal model's own.
    let mut proportions = proportions_by_side(proportions.as_ref())?;
    if proportions.is_empty()
        && let Some(dir) = model.model.as_ref().and_then(|m| m.dir.as_deref())
    {
        proportions.extend(phrit::personal::proportions(dir).map_err(|e| input(e.to_string()))?);
    }
    let image = &image;
    let resolution = Some(resolution);
    let hand = hand.as_deref();
    let camera = camera.as_ref();
    let img = rgb_image(image)?;
    let cam = self::camera(camera, img.dimensions())?;
    let hand = hand.map(crate::convert::parse_hand).transpose()?;
    let lbs = model.model.is_none();
    let found = py.detach(|| -> Res<_> {
        let t = &model.template;
        let prior = ShapePrior::synthetic(&t.rest, PRIOR_SAMPLES);
        let options = PhotoFitOptions {
            hand,
            boxes,
            min_confidence,
            world_prior: world,
            proportions,
            ..PhotoFitOptions::default()
        };
        let found = fit_photo(detector()?, &img, &cam, &t.rest, &prior, &options)
            .map_err(|e| match e {
                PhotoFitError::NoHand(_) => input(format!(
                    "image: {e} (a hand the palm detector misses can be given with boxes=[(x0, y0, x1, y1)])"
                )),
                e => input(format!("image: {e}")),
            })?;
        let posing = model.posing(resolution)?;
        let gamma = if lbs {
            Vec::new()
        } else {
            model.loaded("fit_image")?.gamma(None).map_err(other)?
        };
        found
            .into_iter()
            .map(|f| -> Res<_> {
                let skel = Skeleton::new(f.fit.keypoints, f.fit.hand)?;
                let mesh = posing.pose(&skel, &gamma)?;
                Ok((f, mesh))
            })
            .collect::<Res<Vec<_>>>()
    })?;
    let out = PyList::empty(py);
    for (f, mesh) in found {
        let d = hand_dict(py, &f.detected)?;
        d.set_item("keypoints3d", vec3s_array(py, &f.fit.keypoints))?;
        d.set_item("bone_lengths", f32_array(py, f.fit.bone_lengths.to_vec()))?;
        d.set_item(
            "reprojection_px",
            f32_array(py, f.fit.reprojection_px.to_vec()),
        )?;
        d.set_item("mean_reprojection_px", f.fit.mean_reprojection_px)?;
        d.set_item(
            "posed",
            Py::new(
                py,
                crate::posed::posed_from_meshes(py, &[mesh], f.fit.hand, false)?,
            )?,
        )?;
        out.append(d)?;
    }
    Ok(out)
}

//! `detect`: the hands in an image (NumPy, `(H, W, 3)` uint8 RGB), through the crate's
//! detector (MediaPipe's palm and landmark models on tract), networks loaded once per process.

use glam::Vec2;
use numpy::ndarray::Array2;
use numpy::{AllowTypeChange, IntoPyArray, PyArrayLikeDyn};
use phrit::detector::{DetectedHand, Detector, DetectorOptions, HandBox};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::convert::{f32_array, vec3s_array};
use crate::errors::{Res, input, other};

/// The bundled networks, loaded on first use.
pub fn detector() -> Res<&'static Detector> {
    Detector::shared().map_err(other)
}

/// An `(H, W, 3)` array of 0..255 as an RGB image.
pub fn rgb_image(obj: &Bound<'_, PyAny>) -> Res<image::RgbImage> {
    let a: PyArrayLikeDyn<'_, u8, AllowTypeChange> = obj
        .extract()
        .map_err(|e| input(format!("image: expected an (H, W, 3) uint8 array ({e})")))?;
    let a = a.as_array();
    let shape = a.shape().to_vec();
    let [h, w, 3] = shape[..] else {
        return Err(input(format!(
            "image: expected shape (H, W, 3) (RGB), got {shape:?}"
        )));
    };
    if w == 0 || h == 0 {
        return Err(input(format!("image: a {w}×{h} image has no pixels")));
    }
    let side = phrit::files::MAX_IMAGE_SIDE as usize;
    if w > side || h > side {
        return Err(input(format!(
            "image: {w}×{h} is too large (at most {side} px a side)"
        )));
    }
    let raw: Vec<u8> = a.iter().copied().collect();
    image::RgbImage::from_raw(w as u32, h as u32, raw).ok_or_else(|| input("image: bad size"))
}

/// The hands in `image`, an `(H, W, 3)` uint8 RGB array (unmirrored: `hand` is the subject's).
///
/// Returns one dict per hand: `hand` ("right" or "left"), `handedness` (the probability of
/// that side), `presence`, `palm_score`, `keypoints` `(21, 2)` pixels (MediaPipe order),
/// `depth` `(21,)` (relative to the wrist, pixels), `confidence` `(21,)` and `world`
/// `(21, 3)` metres (hand-centred, x right, y down, z away from the camera).
///
/// `boxes`, a list of `(x0, y0, x1, y1)` pixel boxes, one hand each: the landmark model then
/// looks in each box alone (for hands the palm detector misses), one dict per box, in order.
#[pyfunction]
#[pyo3(signature = (image, max_hands=2, min_detection=0.5, min_presence=0.5, boxes=None))]
pub fn detect<'py>(
    py: Python<'py>,
    image: &Bound<'py, PyAny>,
    max_hands: usize,
    min_detection: f32,
    min_presence: f32,
    boxes: Option<Vec<Vec<f32>>>,
) -> PyResult<Bound<'py, PyList>> {
    let img = rgb_image(image)?;
    let options = DetectorOptions {
        max_hands,
        min_detection,
        min_presence,
    };
    let boxes = hand_boxes(boxes)?;
    let hands = py.detach(|| -> Res<_> {
        let d = detector()?.with_options(options);
        if boxes.is_empty() {
            return d.detect(&img).map_err(other);
        }
        d.hand_in_each_box(&img, &boxes)
            .map_err(|e| input(format!("boxes: {e}")))
    })?;
    let out = PyList::empty(py);
    for h in &hands {
        out.append(hand_dict(py, h)?)?;
    }
    Ok(out)
}

/// `boxes=` as hand boxes: each `(x0, y0, x1, y1)` in pixels (none: an empty list).
pub fn hand_boxes(boxes: Option<Vec<Vec<f32>>>) -> Res<Vec<HandBox>> {
    boxes
        .unwrap_or_default()
        .iter()
        .map(|b| match b[..] {
            [x0, y0, x1, y1] => HandBox::new(Vec2::new(x0, y0), Vec2::new(x1, y1))
                .map_err(|e| input(format!("boxes: {e}"))),
            _ => Err(input(format!(
                "boxes: each box is (x0, y0, x1, y1), not {} numbers",
                b.len()
            ))),
        })
        .collect()
}

/// One detected hand as `detect` returns it.
pub fn hand_dict<'py>(py: Python<'py>, h: &DetectedHand) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("hand", h.hand.name())?;
    d.set_item("handedness", h.handedness)?;
    d.set_item("presence", h.presence)?;
    d.set_item("palm_score", h.palm_score)?;
    let pts: Vec<Vec2> = h.points().to_vec();
    let flat: Vec<f32> = pts.iter().flat_map(|p| p.to_array()).collect();
    let kp = Array2::from_shape_vec((pts.len(), 2), flat).expect("21 × 2 values");
    d.set_item("keypoints", kp.into_pyarray(py))?;
    d.set_item(
        "depth",
        f32_array(py, h.keypoints.iter().map(|p| p.z).collect()),
    )?;
    d.set_item("confidence", f32_array(py, h.confidence().to_vec()))?;
    d.set_item("world", vec3s_array(py, &h.world))?;
    Ok(d)
}

/// A PNG or JPEG photo as an `(H, W, 3)` uint8 RGB array, turned upright by its EXIF
/// orientation (as `phrit detect` reads it).
#[pyfunction]
pub fn read_image<'py>(py: Python<'py>, path: std::path::PathBuf) -> PyResult<Bound<'py, PyAny>> {
    let img = py.detach(|| {
        phrit::files::read_image(&path).map_err(|e| crate::errors::Fail {
            kind: crate::errors::missing_or(&path, crate::errors::Kind::Input),
            msg: e.to_string(),
        })
    })?;
    let (w, h) = img.dimensions();
    let a = numpy::ndarray::Array3::from_shape_vec((h as usize, w as usize, 3), img.into_raw())
        .expect("h × w × 3 bytes");
    Ok(a.into_pyarray(py).into_any())
}

//! The pinhole camera of a photo: intrinsics (`fx`, `fy`, `cx`, `cy` in pixels) and the image
//! size, read from a camera file or defaulted from the image size, with the projection that
//! the 2D fit, the overlay renderer and the tests share.
//!
//! Axes are OpenCV's: x right, y down, z forward (the camera looks along +z). Pixel
//! coordinates are continuous, with the origin at the top-left corner of the top-left pixel
//! (so that pixel's centre is at (0.5, 0.5)), x right, y down: the convention of
//! [`crate::formats::ImageSpace::Pixels`] and of MediaPipe's normalised landmarks times the
//! image size.

use std::path::Path;

use glam::{Mat4, Vec2, Vec3, Vec4};
use serde::Deserialize;

/// Largest camera file read (bytes).
pub const MAX_CAMERA_FILE_BYTES: u64 = 1 << 20;

/// Largest image side accepted (pixels).
pub const MAX_IMAGE_SIDE: u32 = 1 << 15;

/// The default focal length as a multiple of the image's longer side: 1 gives a field of view
/// of 2·atan(1/2) ≈ 53.1° across the longer side, a typical phone camera's.
pub const DEFAULT_FOCAL_PER_SIDE: f32 = 1.0;

/// Errors of reading or checking a camera.
#[derive(Debug, thiserror::Error)]
pub enum CameraError {
    /// The file could not be read, or its content is unusable.
    #[error(transparent)]
    File(#[from] crate::files::FileError),
    /// The intrinsics or the image size are impossible.
    #[error("impossible camera: {0}")]
    Impossible(String),
    /// The camera's image size is not that of the image or keypoint file it is used with.
    #[error(
        "{path}: the camera is for a {camera_w}×{camera_h} image, but {other} is {other_w}×{other_h}"
    )]
    SizeMismatch {
        /// The camera file (or "default camera").
        path: String,
        /// The camera's image width.
        camera_w: u32,
        /// The camera's image height.
        camera_h: u32,
        /// The other file.
        other: String,
        /// Its width.
        other_w: u32,
        /// Its height.
        other_h: u32,
    },
}

/// A pinhole camera without distortion (OpenCV axes).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Camera {
    /// Focal length along x (pixels).
    pub fx: f32,
    /// Focal length along y (pixels).
    pub fy: f32,
    /// Principal point x (pixels from the image's left edge).
    pub cx: f32,
    /// Principal point y (pixels from the image's top edge).
    pub cy: f32,
    /// Image width (pixels).
    pub width: u32,
    /// Image height (pixels).
    pub height: u32,
}

/// The camera file as written: six numbers (extra fields are ignored).
#[derive(Deserialize)]
struct CameraFile {
    fx: f64,
    fy: f64,
    cx: f64,
    cy: f64,
    width: f64,
    height: f64,
}

/// A JSON number as an image side: a positive whole number up to [`MAX_IMAGE_SIDE`].
pub(crate) fn image_side(v: f64, what: &str) -> Result<u32, String> {
    if !(v.is_finite() && v >= 1.0 && v <= MAX_IMAGE_SIDE as f64 && v.fract() == 0.0) {
        return Err(format!(
            "{what} {v} is not a whole number of pixels in 1..={MAX_IMAGE_SIDE}"
        ));
    }
    Ok(v as u32)
}

impl Camera {
    /// A camera from its intrinsics, checked: finite positive focal lengths, a principal point
    /// inside the image, sides of 1..=[`MAX_IMAGE_SIDE`] pixels.
    pub fn new(
        fx: f32,
        fy: f32,
        cx: f32,
        cy: f32,
        width: u32,
        height: u32,
    ) -> Result<Camera, CameraError> {
        Camera::checked(fx, fy, cx, cy, width, height).map_err(CameraError::Impossible)
    }

    /// [`Camera::new`], saying what is wrong.
    fn checked(
        fx: f32,
        fy: f32,
        cx: f32,
        cy: f32,
        width: u32,
        height: u32,
    ) -> Result<Camera, String> {
        for (name, v) in [("fx", fx), ("fy", fy), ("cx", cx), ("cy", cy)] {
            if !v.is_finite() {
                return Err(format!("{name} is not a finite number"));
            }
        }
        for (name, v) in [("width", width), ("height", height)] {
            if !(1..=MAX_IMAGE_SIDE).contains(&v) {
                return Err(format!("{name} {v} is not in 1..={MAX_IMAGE_SIDE} pixels"));
            }
        }
        if fx <= 0.0 || fy <= 0.0 {
            return Err(format!("focal lengths must be positive (fx {fx}, fy {fy})"));
        }
        // Far outside 0.01..100 × the image size, the "focal length" is in other units.
        let side = width.max(height) as f32;
        if fx.max(fy) > 100.0 * side || fx.min(fy) < 0.01 * side {
            return Err(format!(
                "focal lengths fx {fx}, fy {fy} are not plausible for a {width}×{height} image (pixels expected)"
            ));
        }
        if !(0.0..=width as f32).contains(&cx) || !(0.0..=height as f32).contains(&cy) {
            return Err(format!(
                "principal point ({cx}, {cy}) is outside the {width}×{height} image"
            ));
        }
        Ok(Camera {
            fx,
            fy,
            cx,
            cy,
            width,
            height,
        })
    }

    /// The default camera of a `width`×`height` image: focal length
    /// [`DEFAULT_FOCAL_PER_SIDE`] × the longer side (a ≈ 53° field of view across it), square
    /// pixels, the principal point at the image centre.
    pub fn default_for(width: u32, height: u32) -> Result<Camera, CameraError> {
        let f = DEFAULT_FOCAL_PER_SIDE * width.max(height) as f32;
        Camera::new(f, f, width as f32 / 2.0, height as f32 / 2.0, width, height)
    }

    /// Parses a camera file's text; `name` labels errors.
    pub fn parse(text: &str, name: &str) -> Result<Camera, CameraError> {
        let bad = |problem: String| {
            CameraError::File(crate::files::FileError::invalid(name.to_string(), problem))
        };
        let f: CameraFile = serde_json::from_str(text).map_err(|e| {
            bad(format!(
                "not a camera file ({e}); expected {{\"fx\", \"fy\", \"cx\", \"cy\", \"width\", \"height\"}}"
            ))
        })?;
        let width = image_side(f.width, "width").map_err(bad)?;
        let height = image_side(f.height, "height").map_err(bad)?;
        Camera::checked(
            f.fx as f32,
            f.fy as f32,
            f.cx as f32,
            f.cy as f32,
            width,
            height,
        )
        .map_err(bad)
    }

    /// Reads a camera file (at most [`MAX_CAMERA_FILE_BYTES`]).
    pub fn load(path: &Path) -> Result<Camera, CameraError> {
        let name = path.display().to_string();
        let io = |source| CameraError::File(crate::files::FileError::io(name.clone(), source));
        let len = std::fs::metadata(path).map_err(io)?.len();
        if len > MAX_CAMERA_FILE_BYTES {
            return Err(CameraError::File(crate::files::FileError::invalid(
                name,
                format!("{len} bytes; a camera file is at most {MAX_CAMERA_FILE_BYTES}"),
            )));
        }
        let bytes = std::fs::read(path).map_err(io)?;
        let text = std::str::from_utf8(&bytes).map_err(|_| {
            CameraError::File(crate::files::FileError::invalid(
                name.clone(),
                "not UTF-8 text",
            ))
        })?;
        Camera::parse(text, &name)
    }

    /// The camera file's JSON.
    pub fn to_json(&self) -> String {
        format!(
            "{{\"fx\": {}, \"fy\": {}, \"cx\": {}, \"cy\": {}, \"width\": {}, \"height\": {}}}",
            self.fx, self.fy, self.cx, self.cy, self.width, self.height
        )
    }

    /// Refuses an image (or keypoint file) of another size; `camera` and `other` name the
    /// two in the error.
    pub fn check_size(
        &self,
        camera: &str,
        other: &str,
        (w, h): (u32, u32),
    ) -> Result<(), CameraError> {
        if (w, h) != (self.width, self.height) {
            return Err(CameraError::SizeMismatch {
                path: camera.to_string(),
                camera_w: self.width,
                camera_h: self.height,
                other: other.to_string(),
                other_w: w,
                other_h: h,
            });
        }
        Ok(())
    }

    /// The pinhole projection `u = fx·x/z + cx`, `v = fy·y/z + cy` of a camera-space point;
    /// `None` at or behind the camera (`z ≤ 1 mm`).
    pub fn project(&self, p: Vec3) -> Option<Vec2> {
        (p.z > 1e-3)
            .then(|| Vec2::new(self.fx * p.x / p.z + self.cx, self.fy * p.y / p.z + self.cy))
    }

    /// Whether the camera-space point `p` is in front of the camera and projects inside the
    /// image (edges included).
    pub fn sees(&self, p: Vec3) -> bool {
        self.project(p).is_some_and(|q| {
            q.x >= 0.0 && q.y >= 0.0 && q.x <= self.width as f32 && q.y <= self.height as f32
        })
    }

    /// The camera-space point at depth `z` that projects to pixel `uv`.
    pub fn unproject(&self, uv: Vec2, z: f32) -> Vec3 {
        Vec3::new(
            (uv.x - self.cx) / self.fx * z,
            (uv.y - self.cy) / self.fy * z,
            z,
        )
    }

    /// The clip-space matrix of this camera for a rasteriser whose normalised device
    /// coordinates are x right, y up in [−1, 1] and depth in [0, 1] between `near` and `far`:
    /// `ndc_x = 2u/W − 1`, `ndc_y = 1 − 2v/H` for the pixel (u, v) that [`Camera::project`]
    /// gives, so a rendered point lands on exactly that pixel.
    pub fn clip_from_camera(&self, near: f32, far: f32) -> Mat4 {
        let (w, h) = (self.width as f32, self.height as f32);
        let a = far / (far - near);
        Mat4::from_cols(
            Vec4::new(2.0 * self.fx / w, 0.0, 0.0, 0.0),
            Vec4::new(0.0, -2.0 * self.fy / h, 0.0, 0.0),
            Vec4::new(2.0 * self.cx / w - 1.0, 1.0 - 2.0 * self.cy / h, a, 1.0),
            Vec4::new(0.0, 0.0, -a * near, 0.0),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_camera_sees_53_degrees_across_the_longer_side() {
        let c = Camera::default_for(640, 480).unwrap();
        let fov = 2.0 * (320.0f32 / c.fx).atan();
        assert!(
            (fov.to_degrees() - 53.13).abs() < 0.01,
            "{}",
            fov.to_degrees()
        );
        assert_eq!((c.cx, c.cy), (320.0, 240.0));
    }

    #[test]
    fn a_camera_sees_what_projects_into_its_image() {
        let c = Camera::new(500.0, 520.0, 300.0, 200.0, 640, 480).unwrap();
        assert!(c.sees(Vec3::new(0.0, 0.0, 0.5)));
        assert!(
            c.sees(c.unproject(Vec2::new(640.0, 480.0), 0.7)),
            "edges are inside"
        );
        assert!(!c.sees(Vec3::new(0.0, 0.0, -0.5)), "behind");
        assert!(
            !c.sees(c.unproject(Vec2::new(641.0, 100.0), 0.7)),
            "right of the image"
        );
        assert!(
            !c.sees(c.unproject(Vec2::new(100.0, -1.0), 0.7)),
            "above the image"
        );
    }

    #[test]
    fn projection_and_clip_matrix_agree() {
        let c = Camera::new(500.0, 520.0, 300.0, 200.0, 640, 480).unwrap();
        let m = c.clip_from_camera(0.01, 10.0);
        for p in [Vec3::new(0.1, -0.05, 0.6), Vec3::new(-0.2, 0.1, 1.3)] {
            let uv = c.project(p).unwrap();
            let clip = m * p.extend(1.0);
            let ndc = clip.truncate() / clip.w;
            let u = (ndc.x + 1.0) * 0.5 * 640.0;
            let v = (1.0 - ndc.y) * 0.5 * 480.0;
            assert!((u - uv.x).abs() < 1e-3 && (v - uv.y).abs() < 1e-3);
            assert!((0.0..=1.0).contains(&ndc.z));
            let back = c.unproject(uv, p.z);
            assert!(back.distance(p) < 1e-5);
        }
    }

    #[test]
    fn bad_camera_files_are_refused_with_the_problem() {
        let ok = r#"{"fx": 600, "fy": 600, "cx": 320, "cy": 240, "width": 640, "height": 480}"#;
        assert!(Camera::parse(ok, "k.json").is_ok());
        for (text, needle) in [
            (r#"{"fx": 600}"#, "missing field"),
            ("not json", "not a camera file"),
            (
                r#"{"fx": -1, "fy": 600, "cx": 320, "cy": 240, "width": 640, "height": 480}"#,
                "positive",
            ),
            (
                r#"{"fx": 600, "fy": 600, "cx": 900, "cy": 240, "width": 640, "height": 480}"#,
                "outside",
            ),
            (
                r#"{"fx": 600, "fy": 600, "cx": 320, "cy": 240, "width": 640.5, "height": 480}"#,
                "whole number",
            ),
            (
                r#"{"fx": 0.004, "fy": 0.004, "cx": 320, "cy": 240, "width": 640, "height": 480}"#,
                "plausible",
            ),
        ] {
            let e = Camera::parse(text, "k.json").unwrap_err().to_string();
            assert!(e.starts_with("k.json: ") && e.contains(needle), "{e}");
        }
    }
}

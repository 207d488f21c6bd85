//! Depth images and hand masks as a depth camera writes them: reading them (16-bit PNG,
//! NumPy `.npy`), their units, and writing them back.
//!
//! Conventions: depth is the camera-space `z` (OpenCV axes: x right, y down, z forward) in
//! metres after scaling, one value per pixel, row-major from the top-left corner; a value
//! that is zero, negative or not finite is "no reading". Integer images are in millimetres
//! unless told otherwise (`depth_scale` 0.001, as RealSense, Kinect and most datasets write
//! them), floating-point `.npy` arrays in metres.

use std::path::Path;

use super::pinhole::{Camera, MAX_IMAGE_SIDE};
use crate::formats::npy;

/// Depth values per metre of a millimetre image: the default scale of integer depth.
pub const MM_SCALE: f32 = 0.001;
/// The nearest and farthest a hand can plausibly be from a depth camera (m).
pub const DEPTH_RANGE_M: (f32, f32) = (0.1, 5.0);
/// Largest depth file read (bytes).
pub const MAX_DEPTH_FILE_BYTES: u64 = 128 << 20;

/// Errors of depth images and masks.
#[derive(Debug, thiserror::Error)]
pub enum DepthError {
    /// The file could not be read, or its content is unusable.
    #[error(transparent)]
    File(#[from] crate::files::FileError),
    /// No hand was found in the image.
    #[error("{path}: no hand-sized blob: {problem}")]
    NoHand {
        /// The depth image.
        path: String,
        /// What was found instead.
        problem: String,
    },
    /// The hand is implausibly near or far: the depth's units are probably wrong.
    #[error(
        "{path}: the hand would be {distance_m:.2} m from the camera; a hand is {:.1}-{:.0} m away (wrong depth units? --depth-scale is {scale} m per unit)",
        DEPTH_RANGE_M.0,
        DEPTH_RANGE_M.1
    )]
    Units {
        /// The depth image.
        path: String,
        /// The hand's median depth as read (m).
        distance_m: f32,
        /// The scale it was read with (m per stored unit).
        scale: f32,
    },
}

fn invalid(path: &str, problem: impl Into<String>) -> DepthError {
    DepthError::File(crate::files::FileError::invalid(path, problem))
}

/// A depth image: camera-space z per pixel (m), 0 where there is no reading.
#[derive(Clone, Debug, PartialEq)]
pub struct DepthImage {
    /// Width (pixels).
    pub width: u32,
    /// Height (pixels).
    pub height: u32,
    /// Depth per pixel (m), row-major from the top-left corner; 0 = no reading.
    pub metres: Vec<f32>,
    /// The scale the stored values were multiplied by (m per unit).
    pub scale: f32,
}

impl DepthImage {
    /// An image of `width`×`height` pixels with no readings.
    pub fn empty(width: u32, height: u32) -> DepthImage {
        DepthImage {
            width,
            height,
            metres: vec![0.0; width as usize * height as usize],
            scale: 1.0,
        }
    }

    /// The depth at pixel (x, y), if there is a reading.
    pub fn at(&self, x: u32, y: u32) -> Option<f32> {
        let z = *self
            .metres
            .get(y as usize * self.width as usize + x as usize)?;
        (z > 0.0).then_some(z)
    }

    /// Number of pixels with a reading.
    pub fn readings(&self) -> usize {
        self.metres.iter().filter(|&&z| z > 0.0).count()
    }

    /// Reads a 16-bit grayscale PNG or a 2D `.npy` array (H×W, or H×W×1). `depth_scale`
    /// (m per stored unit) defaults to [`MM_SCALE`] for integers and 1 for floats.
    pub fn load(path: &Path, depth_scale: Option<f32>) -> Result<DepthImage, DepthError> {
        let name = path.display().to_string();
        let bytes = read_limited(path, &name)?;
        DepthImage::parse(&bytes, &name, depth_scale)
    }

    /// Parses a depth file's bytes (PNG or `.npy`, told apart by their magic); `name` labels
    /// errors.
    pub fn parse(
        bytes: &[u8],
        name: &str,
        depth_scale: Option<f32>,
    ) -> Result<DepthImage, DepthError> {
        if let Some(s) = depth_scale
            && !(s.is_finite() && s > 0.0)
        {
            return Err(invalid(
                name,
                format!("the depth scale {s} is not a positive number"),
            ));
        }
        let (width, height, raw, integer) = if bytes.starts_with(b"\x93NUMPY") {
            parse_npy(bytes, name)?
        } else if bytes.starts_with(b"\x89PNG") {
            parse_png(bytes, name)?
        } else {
            return Err(invalid(
                name,
                "not a depth image: expected a 16-bit PNG or a .npy array",
            ));
        };
        let scale = depth_scale.unwrap_or(if integer { MM_SCALE } else { 1.0 });
        let metres = raw
            .into_iter()
            .map(|v| {
                let z = (v * scale as f64) as f32;
                if z.is_finite() && z > 0.0 { z } else { 0.0 }
            })
            .collect();
        Ok(DepthImage {
            width,
            height,
            metres,
            scale,
        })
    }

    /// The image as a 16-bit grayscale PNG of `value / scale` rounded (0 = no reading);
    /// depths beyond 65535 units are clamped.
    pub fn to_png16(&self, scale: f32) -> Vec<u8> {
        let raw: Vec<u16> = self
            .metres
            .iter()
            .map(|&z| {
                if z > 0.0 {
                    (z / scale).round().clamp(0.0, 65535.0) as u16
                } else {
                    0
                }
            })
            .collect();
        let img = image::ImageBuffer::<image::Luma<u16>, Vec<u16>>::from_raw(
            self.width,
            self.height,
            raw,
        )
        .unwrap_or_else(|| unreachable!("one value per pixel"));
        let mut out = Vec::new();
        image::DynamicImage::ImageLuma16(img)
            .write_to(&mut std::io::Cursor::new(&mut out), image::ImageFormat::Png)
            .unwrap_or_else(|_| unreachable!("PNG encoding into memory cannot fail"));
        out
    }

    /// The image as a float32 `.npy` array (H×W, metres, 0 = no reading).
    pub fn to_npy(&self) -> Vec<u8> {
        npy::write_f32(&[self.height as usize, self.width as usize], &self.metres)
    }

    /// A picture of the depth for people: near is bright, far dark, no reading black.
    pub fn to_rgb(&self) -> image::RgbImage {
        let valid: Vec<f32> = self.metres.iter().copied().filter(|&z| z > 0.0).collect();
        let lo = valid.iter().copied().fold(f32::INFINITY, f32::min);
        let hi = valid.iter().copied().fold(0.0f32, f32::max);
        let span = (hi - lo).max(1e-6);
        image::RgbImage::from_fn(self.width, self.height, |x, y| match self.at(x, y) {
            Some(z) => {
                let t = 1.0 - (z - lo) / span;
                let v = (40.0 + 200.0 * t) as u8;
                image::Rgb([v, v, (v as f32 * 0.85 + 30.0) as u8])
            }
            None => image::Rgb([0, 0, 0]),
        })
    }

    /// Refuses a camera of another size (the intrinsics belong to an image of one size).
    pub fn check_camera(
        &self,
        name: &str,
        camera: &Camera,
        camera_name: &str,
    ) -> Result<(), DepthError> {
        if (camera.width, camera.height) != (self.width, self.height) {
            return Err(invalid(
                name,
                format!(
                    "the depth image is {}×{} but the camera {camera_name} is for a {}×{} image",
                    self.width, self.height, camera.width, camera.height
                ),
            ));
        }
        Ok(())
    }
}

fn read_limited(path: &Path, name: &str) -> Result<Vec<u8>, DepthError> {
    let io = |source| DepthError::File(crate::files::FileError::io(name.to_string(), source));
    let len = std::fs::metadata(path).map_err(io)?.len();
    if len > MAX_DEPTH_FILE_BYTES {
        return Err(invalid(
            name,
            format!("{len} bytes; a depth image is at most {MAX_DEPTH_FILE_BYTES}"),
        ));
    }
    std::fs::read(path).map_err(io)
}

fn check_side(name: &str, w: usize, h: usize) -> Result<(u32, u32), DepthError> {
    let max = MAX_IMAGE_SIDE as usize;
    if w == 0 || h == 0 || w > max || h > max {
        return Err(invalid(
            name,
            format!("a {w}×{h} image; each side must be 1..={max} pixels"),
        ));
    }
    Ok((w as u32, h as u32))
}

/// A PNG's decoder with limits on its size and memory.
fn png_reader(bytes: &[u8]) -> image::ImageReader<std::io::Cursor<&[u8]>> {
    let mut r =
        image::ImageReader::with_format(std::io::Cursor::new(bytes), image::ImageFormat::Png);
    let mut limits = image::Limits::default();
    limits.max_image_width = Some(MAX_IMAGE_SIDE);
    limits.max_image_height = Some(MAX_IMAGE_SIDE);
    limits.max_alloc = Some(1 << 30);
    r.limits(limits);
    r
}

/// Width, height, values and whether they are integers.
type Raw = (u32, u32, Vec<f64>, bool);

fn parse_png(bytes: &[u8], name: &str) -> Result<Raw, DepthError> {
    let img = png_reader(bytes)
        .decode()
        .map_err(|e| invalid(name, format!("not a readable PNG ({e})")))?;
    let (w, h) = (img.width(), img.height());
    check_side(name, w as usize, h as usize)?;
    match img {
        image::DynamicImage::ImageLuma16(b) => Ok((
            w,
            h,
            b.into_raw().into_iter().map(f64::from).collect(),
            true,
        )),
        other => Err(invalid(
            name,
            format!(
                "a {:?} PNG cannot hold depth: save depth as a 16-bit grayscale PNG (or a .npy array)",
                other.color()
            ),
        )),
    }
}

fn parse_npy(bytes: &[u8], name: &str) -> Result<Raw, DepthError> {
    let (dtype, parsed) = npy::parse_typed(bytes).map_err(|e| invalid(name, e))?;
    let npy::Npy::Array(a) = parsed else {
        return Err(invalid(name, "an object array, not a depth image"));
    };
    let shape: Vec<usize> = match a.shape.as_slice() {
        [h, w] | [h, w, 1] | [1, h, w] => vec![*h, *w],
        s => {
            return Err(invalid(
                name,
                format!("an array of shape {s:?}; a depth image is H×W"),
            ));
        }
    };
    let (w, h) = check_side(name, shape[1], shape[0])?;
    if !matches!(dtype.kind, b'f' | b'u' | b'i') {
        return Err(invalid(
            name,
            format!(
                "a {} array; depth is a float or integer array",
                dtype.kind as char
            ),
        ));
    }
    Ok((w, h, a.data, dtype.kind != b'f'))
}

/// A hand mask: per pixel, whether it is the hand.
#[derive(Clone, Debug, PartialEq)]
pub struct Mask {
    /// Width (pixels).
    pub width: u32,
    /// Height (pixels).
    pub height: u32,
    /// Row-major, true on the hand.
    pub hand: Vec<bool>,
}

impl Mask {
    /// Reads a mask PNG of any pixel format: a pixel is the hand where it is not black
    /// (transparent counts as black).
    pub fn load(path: &Path) -> Result<Mask, DepthError> {
        let name = path.display().to_string();
        let bytes = read_limited(path, &name)?;
        Mask::parse(&bytes, &name)
    }

    /// Parses a mask PNG's bytes; `name` labels errors.
    pub fn parse(bytes: &[u8], name: &str) -> Result<Mask, DepthError> {
        let img = png_reader(bytes)
            .decode()
            .map_err(|e| invalid(name, format!("not a readable PNG mask ({e})")))?;
        let (w, h) = (img.width(), img.height());
        check_side(name, w as usize, h as usize)?;
        let rgba = img.to_rgba8();
        let hand = rgba
            .pixels()
            .map(|p| p.0[3] > 0 && (p.0[0] > 0 || p.0[1] > 0 || p.0[2] > 0))
            .collect();
        Ok(Mask {
            width: w,
            height: h,
            hand,
        })
    }
}

//! Depth images as fitting evidence: reading them (16-bit PNG, NumPy `.npy`), an optional
//! hand mask, and turning the hand's pixels into a point cloud seen from the camera
//! (back-projection, the crop to the hand, normals facing the camera).
//!
//! Conventions: depth is the camera-space `z` (OpenCV axes: x right, y down, z forward) in
//! metres after scaling, one value per pixel, row-major from the top-left corner; a value
//! that is zero, negative or not finite is "no reading". Integer images are in millimetres
//! unless told otherwise (`depth_scale` 0.001, as RealSense, Kinect and most datasets write
//! them), floating-point `.npy` arrays in metres.
//!
//! The crop ([`hand_points`]): with a mask, the masked readings; without one, the nearest
//! hand-sized blob (pixels joined where neighbouring depths differ by less than
//! [`BLOB_JUMP_M`]). Either way only the readings within [`CROP_RADIUS_M`] of the hand's
//! centre are kept (the field's usual 3D crop), so that a wrist, a body or a table behind the
//! hand does not join it.

use std::path::Path;

use glam::{Vec2, Vec3};

use super::camera::{Camera, MAX_IMAGE_SIDE};
use super::cloud::Cloud;
use super::options::FitError;
use crate::formats::npy;

/// Depth values per metre of a millimetre image: the default scale of integer depth.
pub const MM_SCALE: f32 = 0.001;
/// Neighbouring pixels whose depths differ by more than this (m) are not one surface.
pub const BLOB_JUMP_M: f32 = 0.01;
/// Readings farther than this from the hand's centre are not the hand (m).
pub const CROP_RADIUS_M: f32 = 0.13;
/// Fewest pixels of a blob that can be a hand.
pub const MIN_BLOB_PIXELS: usize = 200;
/// The nearest and farthest a hand can plausibly be from a depth camera (m).
pub const DEPTH_RANGE_M: (f32, f32) = (0.1, 5.0);
/// Largest depth file read (bytes).
pub const MAX_DEPTH_FILE_BYTES: u64 = 128 << 20;

/// Errors of depth images and masks.
#[derive(Debug, thiserror::Error)]
pub enum DepthError {
    /// The file could not be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The underlying error.
        source: std::io::Error,
    },
    /// The file is not a usable depth image or mask.
    #[error("{path}: {problem}")]
    Invalid {
        /// The file.
        path: String,
        /// What is wrong with it.
        problem: String,
    },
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
    DepthError::Invalid {
        path: path.to_string(),
        problem: problem.into(),
    }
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
    let io = |source| DepthError::Io {
        path: name.to_string(),
        source,
    };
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

/// The hand's part of a depth image, back-projected.
#[derive(Clone, Debug)]
pub struct HandPoints {
    /// Camera-space points (m).
    pub points: Vec<Vec3>,
    /// The pixel each point came from.
    pub pixels: Vec<[u32; 2]>,
    /// The hand's median depth (m).
    pub median_depth: f32,
}

/// Connected blobs of readings: the blob index of each pixel (`u32::MAX` for none) and each
/// blob's pixel count.
fn blobs(depth: &DepthImage, allowed: &dyn Fn(usize) -> bool) -> (Vec<u32>, Vec<usize>) {
    let (w, h) = (depth.width as usize, depth.height as usize);
    let mut label = vec![u32::MAX; w * h];
    let mut sizes = Vec::new();
    let mut stack = Vec::new();
    for start in 0..w * h {
        if label[start] != u32::MAX || depth.metres[start] <= 0.0 || !allowed(start) {
            continue;
        }
        let id = sizes.len() as u32;
        let mut n = 0;
        label[start] = id;
        stack.push(start);
        while let Some(k) = stack.pop() {
            n += 1;
            let z = depth.metres[k];
            let (x, y) = (k % w, k / w);
            let mut visit = |j: usize| {
                let zj = depth.metres[j];
                if label[j] == u32::MAX
                    && zj > 0.0
                    && allowed(j)
                    && (zj - z).abs() < BLOB_JUMP_M.max(0.02 * z)
                {
                    label[j] = id;
                    stack.push(j);
                }
            };
            if x > 0 {
                visit(k - 1);
            }
            if x + 1 < w {
                visit(k + 1);
            }
            if y > 0 {
                visit(k - w);
            }
            if y + 1 < h {
                visit(k + w);
            }
        }
        sizes.push(n);
    }
    (label, sizes)
}

fn median(mut v: Vec<f32>) -> f32 {
    if v.is_empty() {
        return 0.0;
    }
    let k = v.len() / 2;
    v.select_nth_unstable_by(k, f32::total_cmp);
    v[k]
}

/// The hand's readings, back-projected through `camera` (see the module doc for the crop).
/// `name` labels errors. Fails with [`DepthError::NoHand`] when nothing hand-sized is seen
/// and [`DepthError::Units`] when the hand is not [`DEPTH_RANGE_M`] from the camera.
pub fn hand_points(
    depth: &DepthImage,
    camera: &Camera,
    mask: Option<&Mask>,
    name: &str,
) -> Result<HandPoints, DepthError> {
    depth.check_camera(name, camera, "given")?;
    if let Some(m) = mask
        && (m.width, m.height) != (depth.width, depth.height)
    {
        return Err(invalid(
            name,
            format!(
                "the mask is {}×{} but the depth image is {}×{}",
                m.width, m.height, depth.width, depth.height
            ),
        ));
    }
    let w = depth.width as usize;
    let point = |k: usize| {
        let uv = Vec2::new((k % w) as f32 + 0.5, (k / w) as f32 + 0.5);
        camera.unproject(uv, depth.metres[k])
    };
    let readings = depth.readings();
    let allowed = |k: usize| mask.is_none_or(|m| m.hand[k]);
    let (label, sizes) = blobs(depth, &allowed);
    let no_hand = |problem: String| DepthError::NoHand {
        path: name.to_string(),
        problem,
    };
    // The seed: with a mask the largest masked blob, without one the nearest hand-sized one.
    let mut members: Vec<Vec<usize>> = vec![Vec::new(); sizes.len()];
    for (k, &l) in label.iter().enumerate() {
        if l != u32::MAX && sizes[l as usize] >= MIN_BLOB_PIXELS / 4 {
            members[l as usize].push(k);
        }
    }
    let median_z = |ks: &[usize]| median(ks.iter().map(|&k| depth.metres[k]).collect());
    let hand_sized = |ks: &[usize]| {
        if ks.len() < MIN_BLOB_PIXELS {
            return false;
        }
        let (lo, hi) = ks
            .iter()
            .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), &k| {
                let p = point(k);
                (lo.min(p), hi.max(p))
            });
        let size = (hi - lo).length();
        (0.03..1.0).contains(&size)
    };
    let seed = if mask.is_some() {
        (0..sizes.len()).max_by_key(|&i| members[i].len())
    } else {
        (0..sizes.len())
            .filter(|&i| hand_sized(&members[i]))
            .min_by(|&a, &b| median_z(&members[a]).total_cmp(&median_z(&members[b])))
    };
    // Wrong units show first as a blob at an impossible distance.
    let nearest_big = (0..sizes.len())
        .filter(|&i| members[i].len() >= MIN_BLOB_PIXELS)
        .min_by(|&a, &b| median_z(&members[a]).total_cmp(&median_z(&members[b])));
    if let Some(i) = seed.or(nearest_big) {
        let z = median_z(&members[i]);
        if !(DEPTH_RANGE_M.0..=DEPTH_RANGE_M.1).contains(&z) {
            return Err(DepthError::Units {
                path: name.to_string(),
                distance_m: z,
                scale: depth.scale,
            });
        }
    }
    let Some(seed) = seed.filter(|&i| members[i].len() >= MIN_BLOB_PIXELS / 4) else {
        let biggest = sizes.iter().copied().max().unwrap_or(0);
        return Err(no_hand(format!(
            "{readings} pixels have a reading{}, the largest blob has {biggest}; a hand needs at least {MIN_BLOB_PIXELS} pixels a few centimetres across",
            if mask.is_some() {
                " inside the mask"
            } else {
                ""
            }
        )));
    };
    let z_seed = median_z(&members[seed]);
    // The 3D crop: the readings near the hand's centre, the centre moved to their mean.
    let candidates: Vec<usize> = (0..depth.metres.len())
        .filter(|&k| depth.metres[k] > 0.0 && allowed(k))
        .collect();
    let mut centre =
        members[seed].iter().map(|&k| point(k)).sum::<Vec3>() / members[seed].len() as f32;
    let mut kept: Vec<usize> = Vec::new();
    for _ in 0..4 {
        kept = candidates
            .iter()
            .copied()
            .filter(|&k| point(k).distance(centre) < CROP_RADIUS_M)
            .collect();
        if kept.is_empty() {
            break;
        }
        centre = kept.iter().map(|&k| point(k)).sum::<Vec3>() / kept.len() as f32;
    }
    if kept.len() < MIN_BLOB_PIXELS {
        return Err(no_hand(format!(
            "only {} readings near the nearest blob (at {z_seed:.2} m); a hand needs at least {MIN_BLOB_PIXELS}",
            kept.len()
        )));
    }
    let median_depth = median_z(&kept);
    Ok(HandPoints {
        points: kept.iter().map(|&k| point(k)).collect(),
        pixels: kept
            .iter()
            .map(|&k| [(k % w) as u32, (k / w) as u32])
            .collect(),
        median_depth,
    })
}

/// The hand's readings as a point cloud for a fit: [`hand_points`], normals estimated from
/// neighbours and turned to face the camera (at the origin, the fit's
/// [`super::FitOptions::viewpoint`]).
pub fn depth_cloud(
    depth: &DepthImage,
    camera: &Camera,
    mask: Option<&Mask>,
    name: &str,
) -> Result<Cloud, FitError> {
    let hand = hand_points(depth, camera, mask, name)?;
    let mut cloud = Cloud::from_points(name, hand.points, None)?;
    cloud.orient_towards(Vec3::ZERO);
    Ok(cloud)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera() -> Camera {
        Camera::new(300.0, 300.0, 80.0, 60.0, 160, 120).unwrap()
    }

    /// A 6×8 cm plate 0.5 m away, and a wall behind it at 1.2 m.
    fn plate() -> DepthImage {
        let cam = camera();
        let mut d = DepthImage::empty(160, 120);
        for y in 0..120 {
            for x in 0..160 {
                let p = cam.unproject(Vec2::new(x as f32 + 0.5, y as f32 + 0.5), 0.5);
                d.metres[y * 160 + x] = if p.x.abs() < 0.03 && p.y.abs() < 0.04 {
                    0.5
                } else {
                    1.2
                };
            }
        }
        d
    }

    #[test]
    fn the_nearest_blob_is_cropped_from_the_wall_behind() {
        let h = hand_points(&plate(), &camera(), None, "plate").unwrap();
        assert!((h.median_depth - 0.5).abs() < 1e-6);
        assert!(h.points.iter().all(|p| (p.z - 0.5).abs() < 1e-6));
        // All of the plate: 6×8 cm at 0.6 px/mm.
        assert!(
            (h.points.len() as f32 - 36.0 * 48.0).abs() < 150.0,
            "{}",
            h.points.len()
        );
    }

    #[test]
    fn pngs_and_npys_round_trip_in_their_units() {
        let d = plate();
        let png = DepthImage::parse(&d.to_png16(MM_SCALE), "d.png", None).unwrap();
        assert_eq!(png.metres, d.metres);
        let npy = DepthImage::parse(&d.to_npy(), "d.npy", None).unwrap();
        assert_eq!(npy.metres, d.metres);
        // Read as metres, a millimetre image puts the hand 500 m away.
        let far = DepthImage::parse(&d.to_png16(MM_SCALE), "d.png", Some(1.0)).unwrap();
        let e = hand_points(&far, &camera(), None, "d.png").unwrap_err();
        assert!(matches!(e, DepthError::Units { .. }), "{e}");
        assert!(e.to_string().contains("500.00 m"), "{e}");
    }

    #[test]
    fn bad_depth_images_are_refused_with_the_reason() {
        let cases: Vec<(Vec<u8>, &str)> = vec![
            (b"hello".to_vec(), "expected a 16-bit PNG"),
            (npy::write_f32(&[4, 4, 3], &[1.0; 48]), "shape"),
        ];
        for (bytes, want) in cases {
            let e = DepthImage::parse(&bytes, "bad", None)
                .unwrap_err()
                .to_string();
            assert!(e.contains(want) && e.starts_with("bad:"), "{e}");
        }
        let mut rgb = Vec::new();
        image::DynamicImage::ImageRgb8(image::RgbImage::new(4, 4))
            .write_to(&mut std::io::Cursor::new(&mut rgb), image::ImageFormat::Png)
            .unwrap();
        let e = DepthImage::parse(&rgb, "rgb.png", None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("16-bit grayscale"), "{e}");
        // Nothing but a far wall and specks: no hand.
        let mut d = DepthImage::empty(160, 120);
        d.metres[50] = 0.4;
        let e = hand_points(&d, &camera(), None, "empty.png").unwrap_err();
        assert!(matches!(e, DepthError::NoHand { .. }), "{e}");
        // A camera of another size.
        let other = Camera::new(300.0, 300.0, 80.0, 60.0, 320, 240).unwrap();
        let e = hand_points(&plate(), &other, None, "d.png")
            .unwrap_err()
            .to_string();
        assert!(e.contains("160×120") && e.contains("320×240"), "{e}");
    }

    #[test]
    fn a_mask_chooses_the_hand() {
        let d = plate();
        // Mask only the wall's left part: the wall is then the "hand" (and is too far).
        let mask = Mask {
            width: 160,
            height: 120,
            hand: (0..160 * 120).map(|k| k % 160 < 20).collect(),
        };
        let e = hand_points(&d, &camera(), Some(&mask), "d.png");
        assert!(e.is_ok_and(|h| (h.median_depth - 1.2).abs() < 1e-6));
        let small = Mask {
            width: 10,
            height: 10,
            hand: vec![true; 100],
        };
        let e = hand_points(&d, &camera(), Some(&small), "d.png")
            .unwrap_err()
            .to_string();
        assert!(e.contains("mask is 10×10"), "{e}");
    }
}

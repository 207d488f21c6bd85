//! Image to network input, as MediaPipe's `ImageToTensorCalculator` makes it on the CPU: a
//! rotated rectangle of the image warped onto the tensor by OpenCV's bilinear warp
//! (coordinates on a 1/32-pixel grid, integer weights, an 8-bit result), letterboxed to keep
//! the rectangle's aspect ratio, then scaled to [0, 1].

use glam::Vec2;
use image::RgbImage;

/// A rotated rectangle in pixels (MediaPipe's `RotatedRect`): the centre, the size, and the
/// rotation in radians (clockwise on screen, as y points down).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PixelRect {
    /// The centre (px).
    pub center: Vec2,
    /// Width and height (px).
    pub size: Vec2,
    /// The rotation (radians).
    pub rotation: f32,
}

/// What a sample outside the image reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Border {
    /// Black (the palm detector's letterbox).
    Zero,
    /// The nearest edge pixel (the landmark model's crop).
    Replicate,
}

/// Letterbox padding as fractions of the tensor's width and height.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Padding {
    /// Left and right (each).
    pub horizontal: f32,
    /// Top and bottom (each).
    pub vertical: f32,
}

impl Padding {
    /// Maps a point in the padded tensor's unit square back into the rectangle's unit square
    /// (MediaPipe's letterbox removal).
    pub fn remove(&self, p: Vec2) -> Vec2 {
        Vec2::new(
            (p.x - self.horizontal) / (1.0 - 2.0 * self.horizontal),
            (p.y - self.vertical) / (1.0 - 2.0 * self.vertical),
        )
    }

    /// The scale [`Padding::remove`] applies to lengths along x.
    pub fn x_scale(&self) -> f32 {
        1.0 / (1.0 - 2.0 * self.horizontal)
    }

    /// The scale [`Padding::remove`] applies to lengths along y.
    pub fn y_scale(&self) -> f32 {
        1.0 / (1.0 - 2.0 * self.vertical)
    }
}

/// Grows `roi` to the tensor's aspect ratio (MediaPipe's `PadRoi` with `keep_aspect_ratio`)
/// and returns the padding that adds.
pub fn pad_to_aspect(roi: &mut PixelRect, tensor_width: usize, tensor_height: usize) -> Padding {
    let tensor_aspect = tensor_height as f32 / tensor_width as f32;
    let roi_aspect = roi.size.y / roi.size.x;
    if tensor_aspect > roi_aspect {
        let vertical = (1.0 - roi_aspect / tensor_aspect) / 2.0;
        roi.size.y = roi.size.x * tensor_aspect;
        Padding {
            horizontal: 0.0,
            vertical,
        }
    } else {
        let horizontal = (1.0 - tensor_aspect / roi_aspect) / 2.0;
        roi.size.x = roi.size.y / tensor_aspect;
        Padding {
            horizontal,
            vertical: 0.0,
        }
    }
}

/// Subdivisions of a pixel in OpenCV's warp (`INTER_TAB_SIZE`).
const TAB: i64 = 32;

/// Warps `roi` of `image` onto a `width` × `height` tensor, channels last (RGB), values in
/// [0, 1]: the rectangle's corners go to the tensor's corners, each tensor pixel reads the
/// image bilinearly where the rectangle maps it, as `cv::warpPerspective` does on 8-bit
/// images.
///
/// # Shapes
/// - returns `[height * width * 3]`
pub fn warp(
    image: &RgbImage,
    roi: &PixelRect,
    width: usize,
    height: usize,
    border: Border,
) -> Vec<f32> {
    let (iw, ih) = (image.width() as i64, image.height() as i64);
    let raw = image.as_raw();
    let (c, s) = (f64::from(roi.rotation).cos(), f64::from(roi.rotation).sin());
    let (rw, rh) = (f64::from(roi.size.x), f64::from(roi.size.y));
    let (cx, cy) = (f64::from(roi.center.x), f64::from(roi.center.y));
    // Tensor pixel (x, y) → image: centre + R · ((x/W − ½)·w, (y/H − ½)·h).
    let (ax, bx) = (c * rw / width as f64, -s * rh / height as f64);
    let (ay, by) = (s * rw / width as f64, c * rh / height as f64);
    let ox = cx - 0.5 * c * rw + 0.5 * s * rh;
    let oy = cy - 0.5 * s * rw - 0.5 * c * rh;
    let scale = 1.0f32 / 255.0;
    let mut out = vec![0f32; width * height * 3];
    let fetch = |x: i64, y: i64, ch: usize| -> i64 {
        let (x, y) = match border {
            Border::Replicate => (x.clamp(0, iw - 1), y.clamp(0, ih - 1)),
            Border::Zero => {
                if x < 0 || y < 0 || x >= iw || y >= ih {
                    return 0;
                }
                (x, y)
            }
        };
        i64::from(raw[((y * iw + x) * 3) as usize + ch])
    };
    for ty in 0..height {
        for tx in 0..width {
            let sx = ax * tx as f64 + bx * ty as f64 + ox;
            let sy = ay * tx as f64 + by * ty as f64 + oy;
            // On the 1/32 grid, rounded half to even as cvRound does.
            let gx = (sx * TAB as f64).round_ties_even() as i64;
            let gy = (sy * TAB as f64).round_ties_even() as i64;
            let (x0, y0) = (gx >> 5, gy >> 5);
            let (fx, fy) = (gx & (TAB - 1), gy & (TAB - 1));
            let o = (ty * width + tx) * 3;
            let outside = x0 >= iw || x0 + 1 < 0 || y0 >= ih || y0 + 1 < 0;
            if border == Border::Zero && outside {
                continue;
            }
            // Weights in units of 2^-15: (32 − fx)(32 − fy)·32 and so on, summing to 32768.
            let w00 = (TAB - fx) * (TAB - fy) * 32;
            let w01 = fx * (TAB - fy) * 32;
            let w10 = (TAB - fx) * fy * 32;
            let w11 = fx * fy * 32;
            for ch in 0..3 {
                let v = fetch(x0, y0, ch) * w00
                    + fetch(x0 + 1, y0, ch) * w01
                    + fetch(x0, y0 + 1, ch) * w10
                    + fetch(x0 + 1, y0 + 1, ch) * w11;
                let v = ((v + (1 << 14)) >> 15).clamp(0, 255);
                out[o + ch] = v as f32 * scale;
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_whole_image_unrotated_is_a_resize() {
        let image = RgbImage::from_fn(4, 4, |x, y| image::Rgb([(x * 60) as u8, (y * 60) as u8, 7]));
        let roi = PixelRect {
            center: Vec2::new(2.0, 2.0),
            size: Vec2::new(4.0, 4.0),
            rotation: 0.0,
        };
        let t = warp(&image, &roi, 4, 4, Border::Replicate);
        let unit = |v: u32| v as f32 * (1.0 / 255.0);
        // Pixel (x, y) of the tensor reads pixel (x, y) of the image (MediaPipe's half-pixel
        // convention: corners to corners, samples at integer coordinates).
        for y in 0..4 {
            for x in 0..4 {
                let o = (y * 4 + x) * 3;
                assert_eq!(t[o], unit(x as u32 * 60));
                assert_eq!(t[o + 1], unit(y as u32 * 60));
                assert_eq!(t[o + 2], unit(7));
            }
        }
    }

    #[test]
    fn a_quarter_turn_rotates_the_crop_and_zero_border_blacks_out() {
        let image = RgbImage::from_fn(3, 3, |x, y| image::Rgb([(10 * x + y) as u8, 0, 0]));
        let roi = PixelRect {
            center: Vec2::new(1.5, 1.5),
            size: Vec2::new(3.0, 3.0),
            rotation: std::f32::consts::FRAC_PI_2,
        };
        let t = warp(&image, &roi, 3, 3, Border::Zero);
        // Rotated a quarter turn clockwise: tensor (x, y) reads image (3 − y, x), which for
        // y = 0 lies outside (black), else pixel (3 − y, x).
        let at = |x: usize, y: usize| (t[(y * 3 + x) * 3] * 255.0).round() as u32;
        assert_eq!(at(0, 0), 0);
        assert_eq!(at(0, 1), 20);
        assert_eq!(at(2, 2), 12);
    }

    #[test]
    fn padding_keeps_the_aspect_and_removal_inverts_it() {
        let mut roi = PixelRect {
            center: Vec2::new(320.0, 240.0),
            size: Vec2::new(640.0, 480.0),
            rotation: 0.0,
        };
        let pad = pad_to_aspect(&mut roi, 192, 192);
        assert_eq!(roi.size, Vec2::new(640.0, 640.0));
        assert!((pad.vertical - 0.125).abs() < 1e-6 && pad.horizontal == 0.0);
        let p = pad.remove(Vec2::new(0.5, 0.125));
        assert!((p - Vec2::new(0.5, 0.0)).length() < 1e-6);
    }
}

//! The hand rectangle the landmark model reads (MediaPipe's `NormalizedRect`): where it comes
//! from (a palm, or the last frame's landmarks), how it is enlarged and shifted
//! (`RectTransformationCalculator`), and how overlapping ones are told apart
//! (`AssociationNormRectCalculator`).

use std::f32::consts::PI;

use glam::Vec2;

use super::tensor::PixelRect;
use crate::skeleton::NUM_KEYPOINTS;

/// A rotated rectangle in the image's unit square: centre and size as fractions of the
/// image's width and height, rotation in radians (clockwise on screen).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NormRect {
    /// The centre.
    pub center: Vec2,
    /// Width and height.
    pub size: Vec2,
    /// The rotation (radians).
    pub rotation: f32,
}

/// An angle in [−π, π).
pub fn normalize_radians(angle: f32) -> f32 {
    angle - 2.0 * PI * ((angle + PI) / (2.0 * PI)).floor()
}

impl NormRect {
    /// The rotation that turns the line from `from` to `to` (pixels) upright (MediaPipe's
    /// target angle of 90°).
    pub fn upright_rotation(from: Vec2, to: Vec2) -> f32 {
        normalize_radians(PI * 0.5 - (-(to.y - from.y)).atan2(to.x - from.x))
    }

    /// The rectangle shifted by `shift_y` of its height along its own up axis, squared on its
    /// longer side in pixels, and scaled `scale` times, in an image of `size` pixels.
    pub fn transformed(&self, size: (u32, u32), scale: f32, shift_y: f32) -> NormRect {
        let (iw, ih) = (size.0 as f32, size.1 as f32);
        let (w, h) = (self.size.x, self.size.y);
        let mut center = self.center;
        if self.rotation == 0.0 {
            center.y += h * shift_y;
        } else {
            center.x += -(ih * h * shift_y * self.rotation.sin()) / iw;
            center.y += (ih * h * shift_y * self.rotation.cos()) / ih;
        }
        let long = (w * iw).max(h * ih);
        NormRect {
            center,
            size: Vec2::new(long / iw * scale, long / ih * scale),
            rotation: self.rotation,
        }
    }

    /// The rectangle in pixels of an image of `size`.
    pub fn to_pixels(&self, size: (u32, u32)) -> PixelRect {
        let s = Vec2::new(size.0 as f32, size.1 as f32);
        PixelRect {
            center: self.center * s,
            size: self.size * s,
            rotation: self.rotation,
        }
    }

    /// Maps a point of the rectangle's unit square (x right, y down in the rectangle) into
    /// the image's unit square (MediaPipe's `LandmarkProjectionCalculator`).
    pub fn project(&self, p: Vec2) -> Vec2 {
        let (s, c) = self.rotation.sin_cos();
        let (x, y) = (p.x - 0.5, p.y - 0.5);
        Vec2::new(
            (c * x - s * y) * self.size.x + self.center.x,
            (s * x + c * y) * self.size.y + self.center.y,
        )
    }

    /// Intersection over union of the two rectangles' axis-aligned boxes (rotation left out,
    /// as MediaPipe's association does).
    pub fn iou(&self, other: &NormRect) -> f32 {
        let (a0, a1) = (self.center - self.size / 2.0, self.center + self.size / 2.0);
        let (b0, b1) = (
            other.center - other.size / 2.0,
            other.center + other.size / 2.0,
        );
        let lo = a0.max(b0);
        let hi = a1.min(b1);
        if hi.x <= lo.x || hi.y <= lo.y {
            return 0.0;
        }
        let inter = (hi - lo).x * (hi - lo).y;
        let union = self.size.x * self.size.y + other.size.x * other.size.y - inter;
        if union > 0.0 { inter / union } else { 0.0 }
    }

    /// The rectangle that holds a hand's palm and lower finger joints (of the 21 landmarks,
    /// in the image's unit square), turned upright along the line from the wrist to the
    /// knuckles, then shifted a tenth towards the fingers, squared and doubled: where the
    /// landmark model looks for the hand in the next frame (MediaPipe's
    /// `HandLandmarkLandmarksToRoi`).
    pub fn from_landmarks(all: &[Vec2; NUM_KEYPOINTS], size: (u32, u32)) -> NormRect {
        let (iw, ih) = (size.0 as f32, size.1 as f32);
        let px = |p: Vec2| Vec2::new(p.x * iw, p.y * ih);
        // MediaPipe's partial landmarks: the wrist, the thumb's lower three, and each
        // finger's knuckle and PIP joint.
        let landmarks = [0, 1, 2, 3, 5, 6, 9, 10, 13, 14, 17, 18].map(|k| all[k]);
        // The knuckles' point: the mean of the index and ring knuckles, averaged with the
        // middle knuckle.
        let mid = (all[5] + all[13]) / 2.0;
        let to = (mid + all[9]) / 2.0;
        let rotation = NormRect::upright_rotation(px(all[0]), px(to));
        let reverse = normalize_radians(-rotation);
        let (lo, hi) = landmarks.iter().fold(
            (Vec2::splat(f32::MAX), Vec2::splat(f32::MIN_POSITIVE)),
            |(lo, hi), p| (lo.min(*p), hi.max(*p)),
        );
        let aligned = (lo + hi) / 2.0;
        let (s, c) = reverse.sin_cos();
        let (mut plo, mut phi) = (Vec2::splat(f32::MAX), Vec2::splat(f32::MIN_POSITIVE));
        for p in landmarks {
            let o = Vec2::new((p.x - aligned.x) * iw, (p.y - aligned.y) * ih);
            let q = Vec2::new(o.x * c - o.y * s, o.x * s + o.y * c);
            plo = plo.min(q);
            phi = phi.max(q);
        }
        let pc = (plo + phi) / 2.0;
        let (s, c) = rotation.sin_cos();
        let center = Vec2::new(
            pc.x * c - pc.y * s + iw * aligned.x,
            pc.x * s + pc.y * c + ih * aligned.y,
        );
        NormRect {
            center: Vec2::new(center.x / iw, center.y / ih),
            size: Vec2::new((phi.x - plo.x) / iw, (phi.y - plo.y) / ih),
            rotation,
        }
        .transformed(size, 2.0, -0.1)
    }
}

/// Drops rectangles that overlap a later one by more than `threshold` (intersection over
/// union of their axis-aligned boxes): of two such, the later stays (MediaPipe's association).
/// Each rectangle carries `T` along.
pub fn associate<T>(rects: Vec<(NormRect, T)>, threshold: f32) -> Vec<(NormRect, T)> {
    let mut kept: Vec<(NormRect, T)> = Vec::new();
    for r in rects {
        kept.retain(|k| r.0.iou(&k.0) <= threshold);
        kept.push(r);
    }
    kept
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_upright_hand_needs_no_turn_and_a_sideways_one_a_quarter() {
        // Wrist below the knuckle (y down): already upright.
        let r = NormRect::upright_rotation(Vec2::new(0.0, 10.0), Vec2::new(0.0, 0.0));
        assert!(r.abs() < 1e-6);
        // Fingers pointing right: turned a quarter, clockwise on screen.
        let r = NormRect::upright_rotation(Vec2::ZERO, Vec2::new(10.0, 0.0));
        assert!((r - PI / 2.0).abs() < 1e-6);
        assert!((normalize_radians(3.0 * PI / 2.0) + PI / 2.0).abs() < 1e-5);
    }

    #[test]
    fn the_shift_follows_the_rotation_and_the_square_takes_the_long_side() {
        let r = NormRect {
            center: Vec2::splat(0.5),
            size: Vec2::new(0.1, 0.2),
            rotation: 0.0,
        };
        let t = r.transformed((200, 100), 2.0, -0.5);
        assert!((t.center - Vec2::new(0.5, 0.4)).length() < 1e-6);
        // Long side 0.1 × 200 = 20 px against 0.2 × 100 = 20 px: a 20 px square, doubled.
        assert!((t.size - Vec2::new(0.2, 0.4)).length() < 1e-6);
        let turned = NormRect {
            rotation: PI / 2.0,
            ..r
        }
        .transformed((100, 100), 1.0, -0.5);
        // Up is now +x in the image: the shift moves the centre right.
        assert!((turned.center - Vec2::new(0.6, 0.5)).length() < 1e-5);
    }

    #[test]
    fn projection_places_the_unit_square_on_the_rectangle() {
        let r = NormRect {
            center: Vec2::new(0.5, 0.5),
            size: Vec2::new(0.2, 0.2),
            rotation: PI / 2.0,
        };
        let p = r.project(Vec2::new(1.0, 0.5));
        assert!((p - Vec2::new(0.5, 0.6)).length() < 1e-6);
    }

    #[test]
    fn of_two_overlapping_rectangles_the_later_stays() {
        let a = NormRect {
            center: Vec2::splat(0.5),
            size: Vec2::splat(0.2),
            rotation: 0.0,
        };
        let b = NormRect {
            center: Vec2::new(0.51, 0.5),
            ..a
        };
        let c = NormRect {
            center: Vec2::new(0.1, 0.1),
            ..a
        };
        let kept = associate(vec![(a, 0), (c, 1), (b, 2)], 0.5);
        assert_eq!(kept, vec![(c, 1), (b, 2)]);
    }
}

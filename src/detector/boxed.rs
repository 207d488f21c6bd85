//! A hand where the user (or another detector) says it is: an axis-aligned box in the
//! photo's pixels, searched by the landmark model alone, for the hands MediaPipe's palm
//! detector misses (close-ups, grey images, hands in gloves or clasped together).
//!
//! The box's square crop is read at four quarter turns and the turn the landmark model finds
//! most present is kept; its landmarks then give the next crop, turned upright and framed as a
//! tracked hand's is ([`NormRect::from_landmarks`]), [`REFINE_PASSES`] times.

use glam::Vec2;
use image::RgbImage;

use super::{DetectError, DetectedHand, Detector, NormRect};

/// How much larger than the box's longer side its first square crop is.
pub const BOX_MARGIN: f32 = 1.5;

/// How many times the crop is taken again from the last landmarks.
pub const REFINE_PASSES: usize = 2;

/// An axis-aligned box around one hand, in the photo's pixels (x right, y down).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HandBox {
    /// The top-left corner.
    pub min: Vec2,
    /// The bottom-right corner.
    pub max: Vec2,
}

impl HandBox {
    /// Reads `X0,Y0,X1,Y1` (pixels, two opposite corners); the problem as text.
    pub fn parse(text: &str) -> Result<HandBox, String> {
        let v: Vec<f32> = text
            .split(',')
            .map(|s| s.trim().parse::<f32>())
            .collect::<Result<_, _>>()
            .map_err(|_| format!("a box is X0,Y0,X1,Y1 in pixels, not {text:?}"))?;
        let [x0, y0, x1, y1] = v[..] else {
            return Err(format!(
                "a box is four numbers X0,Y0,X1,Y1, not {} in {text:?}",
                v.len()
            ));
        };
        HandBox::new(Vec2::new(x0, y0), Vec2::new(x1, y1))
    }

    /// The box with corners `a` and `b` (either order); an error for a non-finite corner or a
    /// box with no area.
    pub fn new(a: Vec2, b: Vec2) -> Result<HandBox, String> {
        if !(a.is_finite() && b.is_finite()) {
            return Err(format!(
                "a box's corners must be finite numbers, not {a} and {b}"
            ));
        }
        let (min, max) = (a.min(b), a.max(b));
        if (max - min).min_element() < 1.0 {
            return Err(format!(
                "the box {},{},{},{} is less than a pixel wide or high",
                a.x, a.y, b.x, b.y
            ));
        }
        Ok(HandBox { min, max })
    }

    /// An error unless the box overlaps an image of `size` pixels.
    pub fn check_inside(&self, size: (u32, u32)) -> Result<(), String> {
        let (w, h) = (size.0 as f32, size.1 as f32);
        if self.max.x <= 0.0 || self.max.y <= 0.0 || self.min.x >= w || self.min.y >= h {
            return Err(format!(
                "the box {self} lies outside the {}×{} image",
                size.0, size.1
            ));
        }
        Ok(())
    }

    /// The square crop around the box, turned by `quarters` quarter turns, in the image's
    /// unit square.
    fn crop(&self, size: (u32, u32), quarters: u8) -> NormRect {
        let s = Vec2::new(size.0 as f32, size.1 as f32);
        let side = (self.max - self.min).max_element() * BOX_MARGIN;
        NormRect {
            center: (self.min + self.max) / 2.0 / s,
            size: Vec2::splat(side) / s,
            rotation: f32::from(quarters) * std::f32::consts::FRAC_PI_2,
        }
    }
}

impl std::fmt::Display for HandBox {
    /// `X0,Y0,X1,Y1`, as [`HandBox::parse`] reads it.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{},{},{},{}",
            self.min.x, self.min.y, self.max.x, self.max.y
        )
    }
}

impl Detector {
    /// The hand in `hand_box` of `image` (the landmark model alone, as the module says);
    /// `None` when it sees no hand there at any turn. The side is the landmark model's.
    pub fn hand_in_box(
        &self,
        image: &RgbImage,
        hand_box: &HandBox,
    ) -> Result<Option<DetectedHand>, DetectError> {
        let size = image.dimensions();
        hand_box.check_inside(size).map_err(DetectError::Image)?;
        let mut best: Option<DetectedHand> = None;
        for quarters in 0..4 {
            if let Some(h) = self.hand_in(image, &hand_box.crop(size, quarters))?
                && best.as_ref().is_none_or(|b| h.presence > b.presence)
            {
                best = Some(h);
            }
        }
        let s = Vec2::new(size.0 as f32, size.1 as f32);
        for _ in 0..REFINE_PASSES {
            let Some(last) = &best else { break };
            let unit = last.keypoints.map(|p| p.truncate() / s);
            match self.hand_in(image, &NormRect::from_landmarks(&unit, size))? {
                Some(h) => best = Some(h),
                None => break,
            }
        }
        Ok(best)
    }

    /// The hand in each of `boxes`, in order; a box where the landmark model sees no hand is
    /// an error naming it.
    pub fn hand_in_each_box(
        &self,
        image: &RgbImage,
        boxes: &[HandBox],
    ) -> Result<Vec<DetectedHand>, DetectError> {
        boxes
            .iter()
            .zip(self.hands_in_boxes(image, boxes)?)
            .map(|(b, h)| h.ok_or_else(|| DetectError::Image(format!("no hand in the box {b}"))))
            .collect()
    }

    /// The hand in each of `boxes` (`None` where the landmark model sees none), one core
    /// per box.
    pub fn hands_in_boxes(
        &self,
        image: &RgbImage,
        boxes: &[HandBox],
    ) -> Result<Vec<Option<DetectedHand>>, DetectError> {
        use rayon::prelude::*;
        boxes
            .par_iter()
            .map(|b| self.hand_in_box(image, b))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_box_is_read_from_its_corners_in_either_order() {
        let b = HandBox::parse("30, 40,10,20").unwrap();
        assert_eq!(b.min, Vec2::new(10.0, 20.0));
        assert_eq!(b.max, Vec2::new(30.0, 40.0));
        for bad in ["1,2,3", "a,b,c,d", "1,2,3,4,5", "5,5,5.5,9", "0,0,NaN,4"] {
            assert!(HandBox::parse(bad).is_err(), "{bad}");
        }
        assert_eq!(b.to_string(), "10,20,30,40");
        assert!(b.check_inside((20, 30)).is_ok());
        assert!(b.check_inside((10, 100)).is_err());
        // The first crop: 1.5 × the longer side, centred on the box.
        let c = b.crop((100, 50), 1);
        assert!((c.center - Vec2::new(0.2, 0.6)).length() < 1e-6);
        assert!((c.size - Vec2::new(0.3, 0.6)).length() < 1e-6);
        assert!((c.rotation - std::f32::consts::FRAC_PI_2).abs() < 1e-6);
    }
}

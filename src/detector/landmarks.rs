//! The landmark model's side of the pipeline, as MediaPipe's `HandLandmarkCpu` graph runs it:
//! its four outputs (21 landmarks in the crop, the hand's presence, its handedness, 21 world
//! landmarks) turned into image landmarks, metric world landmarks and the subject's hand.

use glam::{Vec2, Vec3};

use super::rect::NormRect;
use super::tensor::Padding;
use crate::hand::Hand;
use crate::skeleton::NUM_KEYPOINTS;

/// The landmark model's input side (px).
pub const LANDMARK_INPUT: usize = 224;

/// MediaPipe's scale of the landmarks' z against their x (`normalize_z`).
const NORMALIZE_Z: f32 = 0.4;

/// The landmark model's raw outputs for one crop.
#[derive(Clone, Debug, PartialEq)]
pub struct RawLandmarks {
    /// x, y, z of each landmark in crop pixels.
    pub landmarks: Vec<f32>,
    /// The probability that the crop holds a hand.
    pub presence: f32,
    /// The model's handedness output: the probability of the label MediaPipe calls "Left".
    pub handedness: f32,
    /// x, y, z of each landmark in metres, hand-centred, axes of the crop.
    pub world: Vec<f32>,
}

/// One hand's landmarks, mapped back to the image.
#[derive(Clone, Debug, PartialEq)]
pub struct HandLandmarks {
    /// The image landmarks in the image's unit square, z relative to the wrist in the same
    /// scale as x (MediaPipe's normalised landmarks).
    pub image: [Vec3; NUM_KEYPOINTS],
    /// World landmarks in metres, centred on the hand, x right, y down, z away from the camera.
    pub world: [Vec3; NUM_KEYPOINTS],
    /// The subject's hand.
    pub hand: Hand,
    /// The probability of that side, in [0.5, 1].
    pub handedness: f32,
    /// The probability that a hand is there at all.
    pub presence: f32,
}

impl RawLandmarks {
    /// The landmarks of a crop of `rect`, letterboxed by `pad`, in the image (MediaPipe's
    /// `TensorsToLandmarks`, letterbox removal, `LandmarkProjection` and
    /// `WorldLandmarkProjection`).
    ///
    /// The model's handedness assumes a mirrored (selfie) image, as MediaPipe's solutions
    /// document: its "Left" is the subject's right hand in an unmirrored photo. phrit reports
    /// the subject's hand of an unmirrored image.
    pub fn to_hand(&self, rect: &NormRect, pad: &Padding) -> HandLandmarks {
        let side = LANDMARK_INPUT as f32;
        let image = std::array::from_fn(|k| {
            let raw = Vec3::from_slice(&self.landmarks[3 * k..3 * k + 3]);
            let p = pad.remove(Vec2::new(raw.x / side, raw.y / side));
            let z = raw.z / side / NORMALIZE_Z * pad.x_scale();
            let q = rect.project(p);
            q.extend(z * rect.size.x)
        });
        let (s, c) = rect.rotation.sin_cos();
        let world = std::array::from_fn(|k| {
            let w = Vec3::from_slice(&self.world[3 * k..3 * k + 3]);
            Vec3::new(c * w.x - s * w.y, s * w.x + c * w.y, w.z)
        });
        let (hand, handedness) = if self.handedness > 0.5 {
            (Hand::Right, self.handedness)
        } else {
            (Hand::Left, 1.0 - self.handedness)
        };
        HandLandmarks {
            image,
            world,
            hand,
            handedness,
            presence: self.presence,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crop_landmarks_land_in_the_image_through_the_rectangle() {
        let mut landmarks = vec![0f32; 63];
        landmarks[0] = 112.0; // the wrist at the crop's centre
        landmarks[1] = 112.0;
        landmarks[3] = 224.0; // landmark 1 at the crop's right edge, middle
        landmarks[4] = 112.0;
        landmarks[5] = 22.4; // z = 0.1 × 224 × 0.4... in crop units
        let mut world = vec![0f32; 63];
        world[3] = 0.01;
        let raw = RawLandmarks {
            landmarks,
            presence: 0.9,
            handedness: 0.2,
            world,
        };
        let rect = NormRect {
            center: Vec2::new(0.5, 0.5),
            size: Vec2::new(0.2, 0.2),
            rotation: std::f32::consts::FRAC_PI_2,
        };
        let h = raw.to_hand(&rect, &Padding::default());
        assert!((h.image[0] - Vec3::new(0.5, 0.5, 0.0)).length() < 1e-6);
        // The crop's right is the image's down after a quarter turn clockwise.
        assert!((h.image[1].truncate() - Vec2::new(0.5, 0.6)).length() < 1e-6);
        assert!((h.image[1].z - 22.4 / 224.0 / 0.4 * 0.2).abs() < 1e-6);
        assert!((h.world[1] - Vec3::new(0.0, 0.01, 0.0)).length() < 1e-6);
        assert_eq!(h.hand, Hand::Left);
        assert!((h.handedness - 0.8).abs() < 1e-6);
    }
}

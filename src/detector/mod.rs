//! Seeing hands: MediaPipe's palm detector and hand-landmark model (Apache-2.0, bundled in
//! `assets/detector` as float32 TFLite files) run by tract, with MediaPipe's pipeline around them, step for
//! step as its `HandLandmarkTrackingCpu` graph runs it: the photo letterboxed onto the palm
//! detector's 192 × 192 input, anchors, box decoding and weighted non-maximum suppression, a
//! rotated square crop of each palm for the landmark model's 224 × 224 input, and its 21
//! image landmarks, 21 metric world landmarks, handedness and presence mapped back to the
//! photo. In a video, each hand's next crop comes from its last landmarks, and the palm
//! detector runs only while hands are missing.
//!
//! Handedness is the subject's hand in an unmirrored image (MediaPipe's legacy solution
//! labels assume a mirrored selfie view; phrit turns them round).

pub mod boxed;
pub mod error;
pub mod json;
pub mod landmarks;
pub mod networks;
pub mod palm;
pub mod rect;
pub mod tensor;
pub mod tracker;

use glam::{Vec2, Vec3};
use image::RgbImage;

pub use boxed::HandBox;
pub use error::DetectError;
use landmarks::LANDMARK_INPUT;
use networks::Networks;
use palm::{PALM_INPUT, Palm};
pub use rect::NormRect;
use tensor::{Border, PixelRect};
pub use tracker::{HandTracker, TrackedHand, TrackerOptions};

use crate::hand::Hand;
use crate::skeleton::NUM_KEYPOINTS;

/// How the detector decides what is a hand.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DetectorOptions {
    /// Most hands reported per image.
    pub max_hands: usize,
    /// Lowest palm detector score kept.
    pub min_detection: f32,
    /// Lowest landmark-model presence kept (and, in a video, the score under which a hand
    /// counts as lost).
    pub min_presence: f32,
}

impl Default for DetectorOptions {
    /// MediaPipe's defaults: two hands, 0.5 and 0.5.
    fn default() -> Self {
        DetectorOptions {
            max_hands: 2,
            min_detection: 0.5,
            min_presence: 0.5,
        }
    }
}

/// One hand found in an image.
#[derive(Clone, Debug, PartialEq)]
pub struct DetectedHand {
    /// The subject's hand (for an unmirrored image).
    pub hand: Hand,
    /// The probability of that side, in [0.5, 1] (below 0.5 where the side was given against
    /// the landmark model's).
    pub handedness: f32,
    /// The landmark model's probability that a hand is in its crop.
    pub presence: f32,
    /// The palm detector's score, when this frame's palm detector found the hand (not for a
    /// hand tracked from the last frame).
    pub palm_score: Option<f32>,
    /// The 21 landmarks (MediaPipe order) in pixels; z is depth relative to the wrist in the
    /// same scale as x (smaller is nearer the camera).
    pub keypoints: [Vec3; NUM_KEYPOINTS],
    /// The 21 world landmarks in metres: hand-centred, x right, y down, z away from the camera.
    pub world: [Vec3; NUM_KEYPOINTS],
    /// The crop the landmark model read, in the image's unit square.
    pub rect: NormRect,
    /// The image's size (px).
    pub image_size: (u32, u32),
}

impl DetectedHand {
    /// Each keypoint's confidence: the landmark model gives one presence score per hand, so
    /// each keypoint has it, halved for a keypoint outside the image.
    pub fn confidence(&self) -> [f32; NUM_KEYPOINTS] {
        let (w, h) = (self.image_size.0 as f32, self.image_size.1 as f32);
        self.keypoints.map(|p| {
            if p.x >= 0.0 && p.y >= 0.0 && p.x <= w && p.y <= h {
                self.presence
            } else {
                0.5 * self.presence
            }
        })
    }

    /// The 2D keypoints (px).
    pub fn points(&self) -> [Vec2; NUM_KEYPOINTS] {
        self.keypoints.map(|p| p.truncate())
    }
}

/// The detector: both networks loaded once (shared by its clones), and the options.
#[derive(Clone, Debug)]
pub struct Detector {
    networks: std::sync::Arc<Networks>,
    anchors: Vec<Vec2>,
    /// The thresholds and the number of hands.
    pub options: DetectorOptions,
}

/// Hand rectangles overlapping by more than this are one hand (MediaPipe's association).
const SAME_HAND_IOU: f32 = 0.5;

impl Detector {
    /// The bundled networks with the default options, loaded on first use and shared by the
    /// whole process (the studio's jobs, Python); the error as text, as it is kept.
    pub fn shared() -> Result<&'static Detector, String> {
        static SHARED: std::sync::OnceLock<Result<Detector, String>> = std::sync::OnceLock::new();
        SHARED
            .get_or_init(|| Detector::new(DetectorOptions::default()).map_err(|e| e.to_string()))
            .as_ref()
            .map_err(Clone::clone)
    }

    /// Loads the bundled networks (a fraction of a second).
    pub fn new(options: DetectorOptions) -> Result<Detector, DetectError> {
        Ok(Detector {
            networks: std::sync::Arc::new(Networks::bundled()?),
            anchors: palm::anchors(),
            options,
        })
    }

    /// The same networks with other options (cheap: the networks are shared).
    pub fn with_options(&self, options: DetectorOptions) -> Detector {
        Detector {
            options,
            ..self.clone()
        }
    }

    /// The palms in `image`, best first, at most [`DetectorOptions::max_hands`], in the
    /// image's unit square.
    pub fn palms(&self, image: &RgbImage) -> Result<Vec<Palm>, DetectError> {
        check_image(image)?;
        let (w, h) = image.dimensions();
        let mut roi = PixelRect {
            center: Vec2::new(w as f32 / 2.0, h as f32 / 2.0),
            size: Vec2::new(w as f32, h as f32),
            rotation: 0.0,
        };
        let pad = tensor::pad_to_aspect(&mut roi, PALM_INPUT, PALM_INPUT);
        let input = tensor::warp(image, &roi, PALM_INPUT, PALM_INPUT, Border::Zero);
        let (boxes, scores) = self.networks.palm(input)?;
        let found = palm::decode(&boxes, &scores, &self.anchors, self.options.min_detection);
        let mut palms: Vec<Palm> = palm::suppress(found)
            .iter()
            .map(|p| p.without_padding(&pad))
            .collect();
        palms.truncate(self.options.max_hands);
        Ok(palms)
    }

    /// The landmark model on the crop `rect` of `image`; `None` when it sees no hand there
    /// (presence under [`DetectorOptions::min_presence`]).
    pub fn hand_in(
        &self,
        image: &RgbImage,
        rect: &NormRect,
    ) -> Result<Option<DetectedHand>, DetectError> {
        check_image(image)?;
        let size = image.dimensions();
        let mut roi = rect.to_pixels(size);
        if !(roi.size.x > 0.0 && roi.size.y > 0.0 && roi.center.is_finite()) {
            return Ok(None);
        }
        let pad = tensor::pad_to_aspect(&mut roi, LANDMARK_INPUT, LANDMARK_INPUT);
        let input = tensor::warp(
            image,
            &roi,
            LANDMARK_INPUT,
            LANDMARK_INPUT,
            Border::Replicate,
        );
        let raw = self.networks.landmarks(input)?;
        if raw.presence < self.options.min_presence {
            return Ok(None);
        }
        let found = raw.to_hand(rect, &pad);
        let (w, h) = (size.0 as f32, size.1 as f32);
        Ok(Some(DetectedHand {
            hand: found.hand,
            handedness: found.handedness,
            presence: found.presence,
            palm_score: None,
            keypoints: found.image.map(|p| Vec3::new(p.x * w, p.y * h, p.z * w)),
            world: found.world,
            rect: *rect,
            image_size: size,
        }))
    }

    /// Every hand in a photo (MediaPipe's static-image mode): the palm detector, then the
    /// landmark model on each palm's crop.
    pub fn detect(&self, image: &RgbImage) -> Result<Vec<DetectedHand>, DetectError> {
        self.track(image, &[])
    }

    /// The hands in the next frame of a video, given the last frame's: each tracked hand is
    /// looked for where its landmarks were; the palm detector runs only while fewer than
    /// [`DetectorOptions::max_hands`] hands are tracked, and a palm where a tracked hand
    /// already is adds nothing (MediaPipe's tracking mode).
    pub fn track(
        &self,
        image: &RgbImage,
        previous: &[DetectedHand],
    ) -> Result<Vec<DetectedHand>, DetectError> {
        let search = previous.len() < self.options.max_hands;
        Ok(self
            .track_from(image, previous, search)?
            .into_iter()
            .map(|(hand, _)| hand)
            .collect())
    }

    /// [`Detector::track`] with the palm search asked for (`search_palms`) rather than
    /// decided, and with each hand the index in `previous` of the hand it was tracked from
    /// (`None` for a hand the palm detector found).
    pub fn track_from(
        &self,
        image: &RgbImage,
        previous: &[DetectedHand],
        search_palms: bool,
    ) -> Result<Vec<(DetectedHand, Option<usize>)>, DetectError> {
        check_image(image)?;
        let size = image.dimensions();
        let tracked: Vec<NormRect> = previous
            .iter()
            .map(|h| {
                let unit = h
                    .keypoints
                    .map(|p| Vec2::new(p.x / h.image_size.0 as f32, p.y / h.image_size.1 as f32));
                NormRect::from_landmarks(&unit, size)
            })
            .collect();
        // Each rectangle carries (palm score, index of the hand it tracks).
        type Origin = (Option<f32>, Option<usize>);
        let mut rects: Vec<(NormRect, Origin)> = Vec::new();
        if search_palms {
            for p in self.palms(image)? {
                rects.push((p.hand_rect(size), (Some(p.score), None)));
            }
        }
        rects.extend(
            tracked
                .into_iter()
                .enumerate()
                .map(|(i, r)| (r, (None, Some(i)))),
        );
        // The hands' landmark runs are independent: one per core.
        use rayon::prelude::*;
        let found: Vec<_> = rect::associate(rects, SAME_HAND_IOU)
            .into_par_iter()
            .map(|(rect, (score, from))| {
                Ok(self.hand_in(image, &rect)?.map(|mut hand| {
                    hand.palm_score = score;
                    (hand, from)
                }))
            })
            .collect::<Result<_, DetectError>>()?;
        Ok(found.into_iter().flatten().collect())
    }
}

/// Refuses an image with no pixels.
fn check_image(image: &RgbImage) -> Result<(), DetectError> {
    if image.width() == 0 || image.height() == 0 {
        return Err(DetectError::Image(format!(
            "a {}×{} image has no pixels to search",
            image.width(),
            image.height()
        )));
    }
    Ok(())
}

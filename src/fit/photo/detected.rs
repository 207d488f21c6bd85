//! A photo from its pixels: every hand the detector finds in it, at most one of each side (the
//! more present one), fitted to its landmarks with its world landmarks as the 3D prior
//! (`phrit fit --image`, the studio's *Open photo…* and Python's `Model.fit_image`); or the
//! hand in each box the user gives, where the palm detector misses it (`--box`).

use image::RgbImage;

use crate::camera::pinhole::Camera;
use crate::detector::{DetectError, DetectedHand, Detector, HandBox};
use crate::fit::error::ImageFitError;
use crate::fit::photo::image::{
    ImageFit, ImageFitOptions, ImageObservation, ShapePrior, fit_image,
};
use crate::hand::Hand;
use crate::skeleton::Skeleton;

/// How a photo's hands are fitted.
#[derive(Clone, Debug)]
pub struct PhotoFitOptions {
    /// Only this side (`None`: every hand, one of each side); with one box, the side of the
    /// hand in it.
    pub hand: Option<Hand>,
    /// Where the hands are, when the palm detector is not to look for them: at most two
    /// boxes, one hand each ([`Detector::hand_in_box`]); empty: the palm detector.
    pub boxes: Vec<HandBox>,
    /// Landmarks at or below this confidence are not fitted.
    pub min_confidence: f32,
    /// Whether the world landmarks bind the fit (else the 2D landmarks alone).
    pub world_prior: bool,
    /// The hands' own skeletons in any pose, when known (a personal model's, a clip's):
    /// each hand's fit is bound to the proportions of the one of its side, else of the first,
    /// mirrored ([`ImageObservation::proportions`]); empty: none.
    pub proportions: Vec<Skeleton>,
    /// The 2D fit.
    pub fit: ImageFitOptions,
}

impl Default for PhotoFitOptions {
    fn default() -> Self {
        PhotoFitOptions {
            hand: None,
            boxes: Vec::new(),
            min_confidence: crate::fit::photo::image::DEFAULT_MIN_CONFIDENCE,
            world_prior: true,
            proportions: Vec::new(),
            fit: ImageFitOptions::default(),
        }
    }
}

/// One hand of the photo: what the detector saw, and the fit.
#[derive(Clone, Debug)]
pub struct DetectedFit {
    /// The detection.
    pub detected: DetectedHand,
    /// The fit, in camera coordinates.
    pub fit: ImageFit,
}

/// Why a photo's hands could not be fitted.
#[derive(Debug, thiserror::Error)]
pub enum PhotoFitError {
    /// The detector failed.
    #[error(transparent)]
    Detect(#[from] DetectError),
    /// No hand (of the side asked for) was found.
    #[error("no {} found", .0.map_or("hand".to_string(), |h| format!("{h} hand")))]
    NoHand(Option<Hand>),
    /// The boxes asked for cannot be fitted as they are.
    #[error("{0}")]
    Boxes(String),
    /// A hand's fit failed.
    #[error("the {hand} hand: {error}")]
    Fit {
        /// The hand.
        hand: Hand,
        /// What went wrong.
        error: ImageFitError,
    },
}

/// The hands `detector` finds in `photo`, the more present one of each side (only
/// `side`'s, when given), best first; with `boxes`, the hand in each box instead
/// ([`hands_in_boxes`]).
pub fn detect_sides(
    detector: &Detector,
    photo: &RgbImage,
    side: Option<Hand>,
    boxes: &[HandBox],
) -> Result<Vec<DetectedHand>, PhotoFitError> {
    if !boxes.is_empty() {
        return hands_in_boxes(detector, photo, side, boxes);
    }
    let mut hands = detector.detect(photo)?;
    if let Some(side) = side {
        hands.retain(|h| h.hand == side);
    }
    hands.sort_by(|x, y| y.presence.total_cmp(&x.presence));
    let mut seen = Vec::new();
    hands.retain(|h| {
        let first = !seen.contains(&h.hand);
        seen.push(h.hand);
        first
    });
    if hands.is_empty() {
        return Err(PhotoFitError::NoHand(side));
    }
    Ok(hands)
}

/// The hand in each of `boxes` (one or two): its side the landmark model's, or `side` for a
/// single box; a box with no hand in it, or two hands of one side, is an error naming the
/// boxes.
pub fn hands_in_boxes(
    detector: &Detector,
    photo: &RgbImage,
    side: Option<Hand>,
    boxes: &[HandBox],
) -> Result<Vec<DetectedHand>, PhotoFitError> {
    if boxes.len() > 2 {
        return Err(PhotoFitError::Boxes(format!(
            "{} boxes: a photo's fit holds at most two hands, one of each side",
            boxes.len()
        )));
    }
    if side.is_some() && boxes.len() > 1 {
        return Err(PhotoFitError::Boxes(
            "one side was asked for with two boxes: each box's side is then the landmark model's (give one box to name its side)".into(),
        ));
    }
    let mut hands = Vec::new();
    for mut h in detector.hand_in_each_box(photo, boxes)? {
        if let Some(side) = side.filter(|s| *s != h.hand) {
            h.hand = side;
            h.handedness = 1.0 - h.handedness;
        }
        hands.push(h);
    }
    if let [a, b] = &hands[..]
        && a.hand == b.hand
    {
        return Err(PhotoFitError::Boxes(format!(
            "the boxes {} and {} both hold a {} hand, as the landmark model sees them: give one box and its side",
            boxes[0], boxes[1], a.hand
        )));
    }
    Ok(hands)
}

/// Detects and fits every hand of `photo` seen by `camera` (one of each side at most);
/// `template_rest` is the template's rest skeleton, `prior` the 2D fit's shape prior.
pub fn fit_photo(
    detector: &Detector,
    photo: &RgbImage,
    camera: &Camera,
    template_rest: &Skeleton,
    prior: &ShapePrior,
    options: &PhotoFitOptions,
) -> Result<Vec<DetectedFit>, PhotoFitError> {
    let hands = detect_sides(detector, photo, options.hand, &options.boxes)?;
    hands
        .into_iter()
        .map(|d| {
            let obs = ImageObservation::detected(&d, options.min_confidence, options.world_prior)
                .with_proportions_of(&options.proportions);
            let fit =
                fit_image(template_rest, camera, &obs, prior, &options.fit).map_err(|error| {
                    PhotoFitError::Fit {
                        hand: d.hand,
                        error,
                    }
                })?;
            Ok(DetectedFit { detected: d, fit })
        })
        .collect()
}

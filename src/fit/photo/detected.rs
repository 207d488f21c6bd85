//! A photo from its pixels: every hand the detector finds in it, at most one of each side (the
//! more present one), fitted to its landmarks with its world landmarks as the 3D prior
//! (`phrit fit --image`, the studio's *Open photo…* and Python's `Model.fit_image`).

use image::RgbImage;

use crate::camera::pinhole::Camera;
use crate::detector::{DetectError, DetectedHand, Detector};
use crate::fit::error::ImageFitError;
use crate::fit::photo::image::{
    ImageFit, ImageFitOptions, ImageObservation, ShapePrior, fit_image,
};
use crate::hand::Hand;
use crate::skeleton::Skeleton;

/// How a photo's hands are fitted.
#[derive(Clone, Debug)]
pub struct PhotoFitOptions {
    /// Only this side (`None`: every hand, one of each side).
    pub hand: Option<Hand>,
    /// Landmarks at or below this confidence are not fitted.
    pub min_confidence: f32,
    /// Whether the world landmarks bind the fit (else the 2D landmarks alone).
    pub world_prior: bool,
    /// The 2D fit.
    pub fit: ImageFitOptions,
}

impl Default for PhotoFitOptions {
    fn default() -> Self {
        PhotoFitOptions {
            hand: None,
            min_confidence: crate::fit::photo::image::DEFAULT_MIN_CONFIDENCE,
            world_prior: true,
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
/// `options.hand`'s, when given), best first.
pub fn detect_sides(
    detector: &Detector,
    photo: &RgbImage,
    side: Option<Hand>,
) -> Result<Vec<DetectedHand>, PhotoFitError> {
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
    let hands = detect_sides(detector, photo, options.hand)?;
    hands
        .into_iter()
        .map(|d| {
            let obs = ImageObservation::detected(&d, options.min_confidence, options.world_prior);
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

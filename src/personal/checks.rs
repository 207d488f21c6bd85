//! Is it a hand, of the side it was given as, and one hand: the checks a personal model's
//! scans pass before anything is refined.

use super::{
    PersonalError, PersonaliseOptions, ScanInput, Scores, Stage, as_right, fit_scan, score_posed,
};
use crate::engine::LoadedModel;
use crate::fit::Fitter;
use crate::hand::Hand;
use crate::skeleton::Skeleton;
use crate::template::Template;

/// Two scans whose fitted bone lengths differ by more than this on average (|ln ratio| over
/// the 20 bones) are taken for two hands.
pub const SAME_HAND_LOG_RATIO: f32 = 0.06;

/// A fit whose scan points lie farther than this from it on average (mm), or of which fewer
/// than [`MIN_INLIERS`] are within 5 mm, did not find a hand.
pub const MAX_FIT_V2S_MM: f32 = 3.0;

/// See [`MAX_FIT_V2S_MM`].
pub const MIN_INLIERS: f32 = 0.85;

/// A fit leaving the scan's points farther than this from it on average (mm) is also tried as
/// the other hand (a hand fitted as its mirror image ends about 2 mm off).
pub const SIDE_CHECK_MM: f32 = 1.2;

/// The other hand fitting to less than this fraction of the given side's distance means the
/// scan is of the other hand.
pub const OTHER_SIDE_RATIO: f32 = 0.6;

/// Mean |ln ratio| of two bone-length sets.
pub(super) fn length_difference(a: &[f32], b: &[f32]) -> f32 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x.max(1e-6) / y.max(1e-6)).ln().abs())
        .sum::<f32>()
        / a.len().max(1) as f32
}

/// A fit that ends far from its scan ([`SIDE_CHECK_MM`]) is tried as the other hand: when
/// that fits much better ([`OTHER_SIDE_RATIO`]), the scan is of the other hand; a fit that
/// ends very far ([`MAX_FIT_V2S_MM`], [`MIN_INLIERS`]) either way did not find a hand.
pub(super) fn check_looks_like_hand(
    fitter: &Fitter,
    model: &LoadedModel,
    template: &Template,
    canonical: &crate::model::infer::Canonical,
    scan: &ScanInput,
    scores: &Scores,
    opts: &PersonaliseOptions,
) -> Result<(), PersonalError> {
    let good = |s: &Scores| s.v2s_scan_to_fit_mm <= MAX_FIT_V2S_MM && s.inliers >= MIN_INLIERS;
    if scores.v2s_scan_to_fit_mm <= SIDE_CHECK_MM && good(scores) {
        return Ok(());
    }
    let other = scan.hand.opposite();
    let mut quiet = |_: Stage, _: f32| true;
    let stage = Stage::Fit { k: 0, n: 1 };
    let mirrored = match fit_scan(fitter, scan, None, other, opts, &mut quiet, stage) {
        Ok(r) => {
            let skel = Skeleton::new(r.keypoints.map(|p| other.mirror_point(p)), Hand::Right)?;
            let right = as_right(&scan.cloud, other)?;
            let gamma = r.gamma.unwrap_or_default();
            let cloud = right.as_ref().unwrap_or(&scan.cloud);
            let eye = scan.seen_from.map(|e| other.mirror_point(e));
            Some(
                score_posed(
                    &model.weights,
                    template,
                    canonical,
                    &skel,
                    &gamma,
                    cloud,
                    eye,
                )?
                .0,
            )
        }
        Err(PersonalError::Cancelled) => return Err(PersonalError::Cancelled),
        Err(_) => None,
    };
    let better =
        |s: &Scores| good(s) && s.v2s_scan_to_fit_mm < OTHER_SIDE_RATIO * scores.v2s_scan_to_fit_mm;
    if good(scores) && !mirrored.as_ref().is_some_and(better) {
        return Ok(());
    }
    let problem = if let Some(s) = mirrored.filter(better) {
        format!(
            "this looks like a {} hand, not a {} one (fitted as a {0} hand its points lie {:.1} mm from the surface, as given {:.1} mm); give its side",
            other.name(),
            scan.hand.name(),
            s.v2s_scan_to_fit_mm,
            scores.v2s_scan_to_fit_mm
        )
    } else {
        format!(
            "this does not look like a hand: the best fit leaves its points {:.1} mm from the surface on average and {:.0}% within 5 mm (a hand scan fits to under {MAX_FIT_V2S_MM} mm with {:.0}% or more)",
            scores.v2s_scan_to_fit_mm,
            scores.inliers * 100.0,
            MIN_INLIERS * 100.0
        )
    };
    Err(PersonalError::Scan {
        scan: scan.name.clone(),
        problem,
    })
}

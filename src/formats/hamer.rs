//! HaMeR (and 4D-Humans-style) hand predictions saved with NumPy: `pred_keypoints_3d` N×21×3
//! in metres, mediapipe order (HaMeR's `mano_to_openpose` map over smplx MANO joints plus tip
//! vertices), with the camera translation `pred_cam_t_full` (full image) or `pred_cam_t`
//! (the crop) N×3 and `is_right` (or `right`) N.
//!
//! HaMeR predicts every hand as a right hand, flipping the crop of a left one; its demo
//! negates x of a left hand's vertices before adding `pred_cam_t_full` (whose x was already
//! corrected). phrit does the same: left rows are mirrored (x ↦ −x) and then translated; with
//! only the crop's `pred_cam_t` the translation is mirrored along with them.
//!
//! The rows of one side, in order, form that side's track; when both sides are present
//! they must pair up (one left and one right row per frame, as for one image).

use glam::Vec3;

use super::error::{FormatError, invalid};
use super::npy::NdArray;
use super::phrit::frames_of;
use super::{Format, Input, ReadOptions, Recording, Track};
use crate::hand::Hand;

/// The key that marks a HaMeR file.
pub(crate) const KEY: &str = "pred_keypoints_3d";

/// Builds the recording from the named arrays (`get` looks one up).
pub(crate) fn from_arrays(
    get: &dyn Fn(&str) -> Option<NdArray>,
    input: &Input,
    opts: &ReadOptions,
) -> Result<Recording, FormatError> {
    let name = input.name;
    let kp = get(KEY).ok_or_else(|| invalid(name, "no \"pred_keypoints_3d\""))?;
    let rows = frames_of(&kp, "\"pred_keypoints_3d\"").map_err(|e| invalid(name, e))?;
    let n = rows.len();
    let mut rec = Recording::new(Format::Hamer);
    let (cam, full) = match (get("pred_cam_t_full"), get("pred_cam_t")) {
        (Some(t), _) => (Some(t), true),
        (None, Some(t)) => (Some(t), false),
        (None, None) => {
            rec.notes
                .push("no pred_cam_t: keypoints stay in MANO's frame (root-relative)".into());
            (None, false)
        }
    };
    let cam: Option<Vec<Vec3>> = match cam {
        Some(t) if t.data.len() == 3 * n => Some(
            t.data
                .chunks_exact(3)
                .map(|c| Vec3::new(c[0] as f32, c[1] as f32, c[2] as f32))
                .collect(),
        ),
        Some(t) => {
            return Err(invalid(
                name,
                format!(
                    "the camera translation has shape {:?}, expected {n}×3",
                    t.shape
                ),
            ));
        }
        None => None,
    };
    let sides: Vec<Hand> = match get("is_right").or_else(|| get("right")) {
        Some(r) if r.data.len() == n => r
            .data
            .iter()
            .map(|&v| if v > 0.5 { Hand::Right } else { Hand::Left })
            .collect(),
        Some(r) => {
            return Err(invalid(
                name,
                format!("\"is_right\" has {} values for {n} hands", r.data.len()),
            ));
        }
        None => {
            if opts.hand.is_none() {
                rec.notes
                    .push("no is_right: read as right hands (pass --hand)".into());
            }
            vec![opts.hand.unwrap_or(Hand::Right); n]
        }
    };
    let mut by_side: [Vec<[Vec3; 21]>; 2] = [Vec::new(), Vec::new()];
    for (i, row) in rows.iter().enumerate() {
        let left = sides[i] == Hand::Left;
        let t = cam.as_ref().map_or(Vec3::ZERO, |c| c[i]);
        let mirror = |p: Vec3| if left { Vec3::new(-p.x, p.y, p.z) } else { p };
        let pts = if full {
            row.map(|p| mirror(p) + t)
        } else {
            row.map(|p| mirror(p + t))
        };
        by_side[usize::from(left)].push(pts);
    }
    let [right, left] = by_side;
    if !right.is_empty() && !left.is_empty() && right.len() != left.len() {
        return Err(invalid(
            name,
            format!(
                "{} right and {} left hands: cannot pair them into frames",
                right.len(),
                left.len()
            ),
        ));
    }
    for (h, frames) in [(Hand::Right, right), (Hand::Left, left)] {
        if !frames.is_empty() {
            rec.hands.push(Track::new(h, frames));
        }
    }
    Ok(rec)
}

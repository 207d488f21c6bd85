//! DexYCB label files (`<subject>/<sequence>/<camera>/labels_XXXXXX.npz`): `joint_3d`
//! (1×21×3 float32, camera axes x right, y down, z forward, metres, mediapipe order:
//! `_MANO_JOINTS` in the toolkit's `dex_ycb.py`) and `joint_2d` (1×21×2 pixels), all −1 when
//! the frame has no hand. The side is `mano_sides` in the sequence's `meta.yml`.

use glam::{Vec2, Vec3};

use super::error::{FormatError, invalid};
use super::npz::{self, Npz};
use super::recording::{ImageSpace, ImageTrack};
use super::{Format, Input, ReadOptions, Recording, Track};
use crate::hand::Hand;
use crate::skeleton::NUM_KEYPOINTS;

/// True when an archive's members look like a DexYCB label.
pub(crate) fn looks_like(names: &[String]) -> bool {
    names.iter().any(|n| n == "joint_3d")
}

/// The side named in `meta.yml` (`mano_sides: [left]` or `mano_sides:\n- left`).
fn side_from_meta(text: &str) -> Option<Hand> {
    let at = text.find("mano_sides:")? + "mano_sides:".len();
    let rest = &text[at..];
    let word = rest
        .split(|c: char| !c.is_ascii_alphabetic())
        .find(|w| !w.is_empty())?;
    word.parse().ok()
}

fn meta_side(input: &Input) -> Option<Hand> {
    let seq = input.path?.parent()?.parent()?;
    let meta = seq.join("meta.yml");
    if std::fs::metadata(&meta).ok()?.len() > 1 << 20 {
        return None;
    }
    side_from_meta(&std::fs::read_to_string(meta).ok()?)
}

/// Reads one label file.
pub(crate) fn parse(input: &Input, opts: &ReadOptions) -> Result<Recording, FormatError> {
    let name = input.name;
    let z: Npz =
        npz::parse(input.bytes, super::MAX_RECORDING_BYTES).map_err(|e| invalid(name, e))?;
    let j3 = z
        .get("joint_3d")
        .ok_or_else(|| invalid(name, format!("no \"joint_3d\" (found {:?})", z.names())))?;
    if j3.squeezed_shape() != [21, 3] {
        return Err(invalid(
            name,
            format!("\"joint_3d\" has shape {:?}, expected 1×21×3", j3.shape),
        ));
    }
    let mut rec = Recording::new(Format::Dexycb);
    let hand = match (opts.hand, meta_side(input)) {
        (Some(h), _) => h,
        (None, Some(h)) => h,
        (None, None) => {
            rec.notes
                .push("no meta.yml beside the sequence: read as a right hand (pass --hand)".into());
            Hand::Right
        }
    };
    let absent = j3.data.iter().all(|&v| v == -1.0);
    let mut t = if absent {
        Track::missing(hand, 1)
    } else {
        let kp: [Vec3; NUM_KEYPOINTS] = std::array::from_fn(|j| {
            Vec3::new(
                j3.data[3 * j] as f32,
                j3.data[3 * j + 1] as f32,
                j3.data[3 * j + 2] as f32,
            )
        });
        Track::new(hand, vec![kp])
    };
    if let Some(j2) = z
        .get("joint_2d")
        .filter(|a| a.data.len() == 2 * NUM_KEYPOINTS)
    {
        let pts: [Vec2; NUM_KEYPOINTS] = std::array::from_fn(|j| {
            let p = Vec2::new(j2.data[2 * j] as f32, j2.data[2 * j + 1] as f32);
            if absent || p == Vec2::splat(-1.0) {
                Vec2::NAN
            } else {
                p
            }
        });
        t.image = Some(ImageTrack {
            space: ImageSpace::Pixels,
            points: vec![pts],
        });
    }
    rec.hands.push(t);
    Ok(rec)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_both_yaml_list_forms() {
        assert_eq!(
            side_from_meta("serials: [a]\nmano_sides:\n- left\nmano_calib: []"),
            Some(Hand::Left)
        );
        assert_eq!(side_from_meta("mano_sides: [right]\n"), Some(Hand::Right));
        assert_eq!(side_from_meta("nothing here"), None);
    }
}

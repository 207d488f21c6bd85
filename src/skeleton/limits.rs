//! Joint-angle plausibility: typical ranges of the finger joints (skeleton.md, "Useful
//! plausibility bounds") checked on a skeleton, with a message per joint that leaves its range.

use super::topology::{Finger, finger_bone};
use super::{NUM_KEYPOINTS, Skeleton};

/// Slack allowed beyond each range before a joint is flagged (rad, 5°).
pub const TOLERANCE: f32 = 5.0 * std::f32::consts::PI / 180.0;

/// A joint outside its typical range.
#[derive(Clone, Debug, PartialEq)]
pub struct LimitViolation {
    /// The joint's keypoint (mediapipe order).
    pub keypoint: usize,
    /// What is wrong, e.g. "index PIP flexion -25° (range 0°..110°)".
    pub message: String,
}

/// A range in degrees, `None` when not checked.
pub type Range = Option<(f32, f32)>;

/// The joint's name, flexion and abduction ranges (degrees) at the proximal end of finger
/// bone `level` (MCP, PIP, DIP; for the thumb: CMC, MCP, IP). `None`: not checked.
pub fn ranges(f: Finger, level: usize) -> (&'static str, Range, Range) {
    match (f, level) {
        (Finger::Thumb, 0) => ("CMC", None, None),
        (Finger::Thumb, 1) => ("MCP", Some((-30.0, 90.0)), Some((-25.0, 25.0))),
        (Finger::Thumb, _) => ("IP", Some((-15.0, 80.0)), None),
        (_, 0) => ("MCP", Some((-30.0, 90.0)), Some((-25.0, 25.0))),
        (_, 1) => ("PIP", Some((0.0, 110.0)), None),
        // Passive DIP hyperextension of 10-20° is common.
        (_, _) => ("DIP", Some((-20.0, 90.0)), None),
    }
}

/// Every joint of `s` outside its typical range (empty for a plausible hand).
pub fn violations(s: &Skeleton) -> Vec<LimitViolation> {
    let mut out = Vec::new();
    for f in Finger::ALL {
        for level in 0..3 {
            let b = finger_bone(f, level);
            let a = s.bone_angles(b);
            let (joint, flex, abd) = ranges(f, level);
            let keypoint = f.keypoint(level);
            debug_assert!(keypoint < NUM_KEYPOINTS);
            for (what, value, range) in [
                ("flexion", a.flexion, flex),
                ("abduction", a.abduction, abd),
            ] {
                let Some((lo, hi)) = range else { continue };
                let deg = value.to_degrees();
                if value < lo.to_radians() - TOLERANCE || value > hi.to_radians() + TOLERANCE {
                    out.push(LimitViolation {
                        keypoint,
                        message: format!(
                            "{} {joint} {what} {deg:.0}° (range {lo:.0}°..{hi:.0}°)",
                            f.name()
                        ),
                    });
                }
            }
        }
    }
    out
}

/// The same hand with every checked joint angle clamped into its range and slack (so that
/// [`violations`] finds nothing; bone lengths and the
/// palm kept; unchecked angles untouched). `None` when `keypoints` are not a valid skeleton.
pub fn clamp(
    keypoints: &[glam::Vec3; NUM_KEYPOINTS],
    hand: crate::Hand,
) -> Option<[glam::Vec3; NUM_KEYPOINTS]> {
    let s = Skeleton::new(*keypoints, hand).ok()?;
    let mut art = super::kinematics::Articulation::of(&s);
    let mut changed = false;
    for f in Finger::ALL {
        for level in 0..3 {
            let (_, flex, abd) = ranges(f, level);
            let a = &mut art.angles[f.index()][level];
            for (value, range) in [(&mut a.flexion, flex), (&mut a.abduction, abd)] {
                let Some((lo, hi)) = range else { continue };
                // A hair inside the slack, so that rebuilding the chain cannot round it out.
                let slack = TOLERANCE - 1e-4;
                let c = value.clamp(lo.to_radians() - slack, hi.to_radians() + slack);
                changed |= c != *value;
                *value = c;
            }
        }
    }
    if !changed {
        return Some(*keypoints);
    }
    Some(super::kinematics::forward(&s, &art, None))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::kinematics::NamedPose;

    #[test]
    fn presets_are_plausible_and_hyperextension_is_flagged() {
        let t = crate::Template::bundled().unwrap();
        for p in [
            NamedPose::Open,
            NamedPose::Fist,
            NamedPose::Pinch,
            NamedPose::Point,
        ] {
            let s = p.skeleton(&t.rest).unwrap();
            assert!(
                violations(&s).is_empty(),
                "{}: {:?}",
                p.name(),
                violations(&s)
            );
        }
        // Bend the index PIP backwards by 60°.
        let s = NamedPose::Open.skeleton(&t.rest).unwrap();
        let kp = *s.keypoints();
        let axis = s
            .bone_frame(crate::skeleton::topology::finger_bone(Finger::Index, 1))
            .y_axis;
        let bent = crate::skeleton::ik::rotate_about(
            &kp,
            6,
            glam::Quat::from_axis_angle(axis, -60f32.to_radians()),
        );
        let s2 = Skeleton::new(bent, s.hand()).unwrap();
        let v = violations(&s2);
        assert!(
            v.iter()
                .any(|v| v.keypoint == 6 && v.message.contains("PIP")),
            "{v:?}"
        );
        // Clamping brings it back into range, keeps the bone lengths and leaves the rest.
        let fixed = clamp(&bent, s.hand()).unwrap();
        let s3 = Skeleton::new(fixed, s.hand()).unwrap();
        assert!(violations(&s3).is_empty(), "{:?}", violations(&s3));
        for (a, b) in s3.bone_lengths().iter().zip(s2.bone_lengths()) {
            assert!((a - b).abs() < 1e-5);
        }
        assert!(
            fixed[12].distance(bent[12]) < 1e-5,
            "the middle finger moved"
        );
        assert_eq!(
            clamp(&kp, s.hand()).unwrap(),
            kp,
            "an in-range hand changed"
        );
    }
}

//! Joint naming schemes understood by the template importer.
//!
//! Names are normalised first: lower case; `-`, `.`, `:` and spaces become `_`; then common
//! side and rig prefixes/suffixes are stripped (`b_`, `r_`, `l_`, `left_`, `right_`, `hand_`,
//! `mixamorig_`, `_l`, `_r`, `_left`, `_right`). Two schemes are recognised:
//!
//! - **WebXR** (the bundled template): `wrist`, `thumb-metacarpal`, `thumb-phalanx-proximal`,
//!   `thumb-phalanx-distal`, `thumb-tip`, and for index/middle/ring/pinky
//!   `<finger>-finger-metacarpal`, `-phalanx-proximal`, `-phalanx-intermediate`,
//!   `-phalanx-distal`, `-tip`.
//! - **MANO-style**: `wrist` (or `root`), `<finger>1`..`<finger>3` for the three joints of
//!   each finger (`thumb1` is the CMC, `index1` the MCP), and optionally `<finger>4` or
//!   `<finger>_tip` for tips; `little` is accepted for `pinky`.

use crate::hand::Hand;
use crate::skeleton::Finger;

/// What a template joint stands for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointRole {
    /// The wrist (keypoint 0).
    Wrist,
    /// A finger metacarpal joint without a keypoint of its own; its weights go to the palm.
    Metacarpal(Finger),
    /// Joint `j` (0..3) of a finger: keypoint `finger.keypoint(j)`.
    Joint(Finger, usize),
    /// A fingertip joint (possibly inside the mesh, as in WebXR).
    Tip(Finger),
}

impl JointRole {
    /// The part that this joint's skin weights drive.
    pub fn part(self) -> usize {
        match self {
            JointRole::Wrist | JointRole::Metacarpal(_) => 0,
            JointRole::Joint(f, j) => 1 + 3 * f.index() + j,
            JointRole::Tip(f) => 3 + 3 * f.index(),
        }
    }
}

/// Normalises a joint name and reports a side when the name carries one.
pub fn normalize(name: &str) -> (String, Option<Hand>) {
    let mut s: String = name
        .chars()
        .map(|c| match c {
            '-' | '.' | ':' | ' ' => '_',
            c => c.to_ascii_lowercase(),
        })
        .collect();
    let mut side = None;
    loop {
        let before = s.len();
        for (prefix, hand) in [
            ("mixamorig_", None),
            ("b_", None),
            ("hand_", None),
            ("left_", Some(Hand::Left)),
            ("right_", Some(Hand::Right)),
            ("lefthand", Some(Hand::Left)),
            ("righthand", Some(Hand::Right)),
            ("l_", Some(Hand::Left)),
            ("r_", Some(Hand::Right)),
        ] {
            if let Some(rest) = s.strip_prefix(prefix) {
                s = rest.trim_start_matches('_').to_string();
                side = side.or(hand);
            }
        }
        for (suffix, hand) in [
            ("_left", Some(Hand::Left)),
            ("_right", Some(Hand::Right)),
            ("_l", Some(Hand::Left)),
            ("_r", Some(Hand::Right)),
        ] {
            if let Some(rest) = s.strip_suffix(suffix) {
                s = rest.to_string();
                side = side.or(hand);
            }
        }
        if s.len() == before {
            break;
        }
    }
    (s, side)
}

fn finger_from(word: &str) -> Option<Finger> {
    match word {
        "thumb" => Some(Finger::Thumb),
        "index" => Some(Finger::Index),
        "middle" => Some(Finger::Middle),
        "ring" => Some(Finger::Ring),
        "pinky" | "little" => Some(Finger::Pinky),
        _ => None,
    }
}

/// The role of a joint named `name` in either scheme, or `None` if it is not a hand joint.
pub fn role(name: &str) -> Option<JointRole> {
    let (s, _) = normalize(name);
    if matches!(s.as_str(), "wrist" | "root" | "hand") {
        return Some(JointRole::Wrist);
    }
    // WebXR: "<finger>[_finger]_<segment>".
    let parts: Vec<&str> = s.split('_').filter(|p| !p.is_empty()).collect();
    if let Some(&first) = parts.first()
        && let Some(f) = finger_from(first)
    {
        let rest: Vec<&str> = parts[1..]
            .iter()
            .copied()
            .filter(|&p| p != "finger")
            .collect();
        let webxr = match (f, rest.as_slice()) {
            (Finger::Thumb, ["metacarpal"]) => Some(JointRole::Joint(f, 0)),
            (Finger::Thumb, ["phalanx", "proximal"]) => Some(JointRole::Joint(f, 1)),
            (Finger::Thumb, ["phalanx", "distal"]) => Some(JointRole::Joint(f, 2)),
            (_, ["metacarpal"]) => Some(JointRole::Metacarpal(f)),
            (_, ["phalanx", "proximal"]) => Some(JointRole::Joint(f, 0)),
            (_, ["phalanx", "intermediate"]) => Some(JointRole::Joint(f, 1)),
            (_, ["phalanx", "distal"]) => Some(JointRole::Joint(f, 2)),
            (_, ["tip"]) | (_, ["end"]) => Some(JointRole::Tip(f)),
            (_, ["1"]) => Some(JointRole::Joint(f, 0)),
            (_, ["2"]) => Some(JointRole::Joint(f, 1)),
            (_, ["3"]) => Some(JointRole::Joint(f, 2)),
            (_, ["4"]) => Some(JointRole::Tip(f)),
            _ => None,
        };
        if webxr.is_some() {
            return webxr;
        }
    }
    // MANO-style without separator: "index1", "thumb3", "little4".
    let digits = s.trim_start_matches(|c: char| c.is_ascii_alphabetic());
    let word = &s[..s.len() - digits.len()];
    let f = finger_from(word)?;
    match digits {
        "1" => Some(JointRole::Joint(f, 0)),
        "2" => Some(JointRole::Joint(f, 1)),
        "3" => Some(JointRole::Joint(f, 2)),
        "4" => Some(JointRole::Tip(f)),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn webxr_names() {
        assert_eq!(role("wrist"), Some(JointRole::Wrist));
        assert_eq!(
            role("thumb-metacarpal"),
            Some(JointRole::Joint(Finger::Thumb, 0))
        );
        assert_eq!(
            role("index-finger-phalanx-intermediate"),
            Some(JointRole::Joint(Finger::Index, 1))
        );
        assert_eq!(
            role("pinky-finger-metacarpal"),
            Some(JointRole::Metacarpal(Finger::Pinky))
        );
        assert_eq!(role("ring-finger-tip"), Some(JointRole::Tip(Finger::Ring)));
        assert_eq!(
            role("b_r_middle-finger-phalanx-distal"),
            Some(JointRole::Joint(Finger::Middle, 2))
        );
    }

    #[test]
    fn mano_names() {
        assert_eq!(role("index1"), Some(JointRole::Joint(Finger::Index, 0)));
        assert_eq!(role("Thumb3"), Some(JointRole::Joint(Finger::Thumb, 2)));
        assert_eq!(role("little_2"), Some(JointRole::Joint(Finger::Pinky, 1)));
        assert_eq!(
            role("mixamorig:RightHandIndex4"),
            Some(JointRole::Tip(Finger::Index))
        );
        assert_eq!(role("middle_tip"), Some(JointRole::Tip(Finger::Middle)));
        assert_eq!(role("elbow"), None);
        assert_eq!(normalize("L_index1").1, Some(Hand::Left));
    }
}

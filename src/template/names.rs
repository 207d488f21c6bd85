//! Joint naming schemes understood by the template importer.
//!
//! Names are normalised first: camel case split (`LeftHandIndex1` → `left_hand_index1`), lower
//! case; `-`, `.`, `:` and spaces become `_`; then common side and rig prefixes/suffixes are
//! stripped (`b_`, `r_`, `l_`, `left_`, `right_`, `hand_`, `mixamorig_`, Rigify's `def_`,
//! `org_` and `f_`, `_l`, `_r`, `_left`, `_right`). These schemes are recognised:
//!
//! - **WebXR** (the bundled template): `wrist`, `thumb-metacarpal`, `thumb-phalanx-proximal`,
//!   `thumb-phalanx-distal`, `thumb-tip`, and for index/middle/ring/pinky
//!   `<finger>-finger-metacarpal`, `-phalanx-proximal`, `-phalanx-intermediate`,
//!   `-phalanx-distal`, `-tip`.
//! - **MANO-style**: `wrist` (or `root`), `<finger>1`..`<finger>3` for the three joints of
//!   each finger (`thumb1` is the CMC, `index1` the MCP), and optionally `<finger>4` or
//!   `<finger>_tip` for tips; `little` is accepted for `pinky`. Mixamo's
//!   `mixamorig:LeftHandIndex1` and Unreal's `index_01_l` (`index_04_leaf_l` a tip,
//!   `index_metacarpal_l` a metacarpal) and Blender Rigify's `f_index.01.L`, `thumb.01.L`
//!   (`palm.01.L`..`palm.04.L` the index to little metacarpals) are this scheme once
//!   normalised.
//! - **Humanoid** (glTF/VRM 1.0 names): `leftIndexProximal`, `-Intermediate`, `-Distal`, the
//!   thumb's `Metacarpal`, `Proximal`, `Distal`. VRM 0.x called the thumb's three bones
//!   `Proximal`, `Intermediate`, `Distal`; a reader of such names shifts them (the retargeter
//!   reads VRM files' own humanoid tables instead).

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
    let mut s = String::with_capacity(name.len() + 4);
    let mut previous_lower = false;
    for c in name.chars() {
        if c.is_ascii_uppercase() && previous_lower {
            s.push('_');
        }
        previous_lower = c.is_ascii_lowercase();
        s.push(match c {
            '-' | '.' | ':' | ' ' => '_',
            c => c.to_ascii_lowercase(),
        });
    }
    let mut side = None;
    loop {
        let before = s.len();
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
        for (prefix, hand) in [
            ("mixamorig_", None),
            ("def_", None),
            ("org_", None),
            ("f_", None),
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

/// The role of a joint named `name` in any scheme, or `None` if it is not a hand joint.
pub fn role(name: &str) -> Option<JointRole> {
    classify(name).map(|(role, _)| role)
}

/// The role of a joint named `name` and the side its name gives, if any.
pub fn classify(name: &str) -> Option<(JointRole, Option<Hand>)> {
    let (s, side) = normalize(name);
    role_of_normalized(&s).map(|r| (r, side))
}

fn role_of_normalized(s: &str) -> Option<JointRole> {
    if matches!(s, "wrist" | "root" | "hand") {
        return Some(JointRole::Wrist);
    }
    // Rigify's palm bones: the index to little metacarpals.
    if let Some(k) = s.strip_prefix("palm_0")
        && let Ok(k @ 1..=4) = k.parse::<usize>()
    {
        return Some(JointRole::Metacarpal(Finger::ALL[k]));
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
            (Finger::Thumb, ["proximal"]) => Some(JointRole::Joint(f, 1)),
            (Finger::Thumb, ["distal"]) => Some(JointRole::Joint(f, 2)),
            (_, ["metacarpal"]) => Some(JointRole::Metacarpal(f)),
            (_, ["phalanx", "proximal"]) | (_, ["proximal"]) => Some(JointRole::Joint(f, 0)),
            (_, ["phalanx", "intermediate"]) | (_, ["intermediate"]) => {
                Some(JointRole::Joint(f, 1))
            }
            (_, ["phalanx", "distal"]) | (_, ["distal"]) => Some(JointRole::Joint(f, 2)),
            (_, ["tip"]) | (_, ["end"]) => Some(JointRole::Tip(f)),
            (_, ["1" | "01"]) => Some(JointRole::Joint(f, 0)),
            (_, ["2" | "02"]) => Some(JointRole::Joint(f, 1)),
            (_, ["3" | "03"]) => Some(JointRole::Joint(f, 2)),
            (_, ["4" | "04"]) | (_, ["04", "leaf"]) => Some(JointRole::Tip(f)),
            _ => None,
        };
        if webxr.is_some() {
            return webxr;
        }
    }
    // MANO-style without separator: "index1", "thumb3", "little4".
    let digits = s.trim_start_matches(|c: char| c.is_ascii_alphabetic());
    let word = &s[..s.len() - digits.len()];
    if word.is_empty() {
        return None;
    }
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

    #[test]
    fn rig_names() {
        let right = |r| Some((r, Some(Hand::Right)));
        let left = |r| Some((r, Some(Hand::Left)));
        // Mixamo, with and without the colon three.js strips.
        assert_eq!(classify("mixamorig:LeftHand"), left(JointRole::Wrist));
        assert_eq!(
            classify("mixamorigRightHandThumb1"),
            right(JointRole::Joint(Finger::Thumb, 0))
        );
        // Unreal's mannequin.
        assert_eq!(
            classify("index_01_l"),
            left(JointRole::Joint(Finger::Index, 0))
        );
        assert_eq!(
            classify("pinky_metacarpal_r"),
            right(JointRole::Metacarpal(Finger::Pinky))
        );
        assert_eq!(
            classify("ring_04_leaf_r"),
            right(JointRole::Tip(Finger::Ring))
        );
        assert_eq!(classify("hand_r"), right(JointRole::Wrist));
        // Blender Rigify, metarig and generated deform bones.
        assert_eq!(
            classify("f_middle.03.L"),
            left(JointRole::Joint(Finger::Middle, 2))
        );
        assert_eq!(
            classify("DEF-thumb.02.R"),
            right(JointRole::Joint(Finger::Thumb, 1))
        );
        assert_eq!(
            classify("palm.04.L"),
            left(JointRole::Metacarpal(Finger::Pinky))
        );
        assert_eq!(classify("hand.L"), left(JointRole::Wrist));
        // Humanoid (VRM 1.0) names.
        assert_eq!(
            classify("rightThumbMetacarpal"),
            right(JointRole::Joint(Finger::Thumb, 0))
        );
        assert_eq!(
            classify("leftLittleIntermediate"),
            left(JointRole::Joint(Finger::Pinky, 1))
        );
        assert_eq!(classify("forearm.L"), None);
        assert_eq!(classify("spine_01"), None);
        assert_eq!(classify("r_handMeshNode"), None);
    }
}

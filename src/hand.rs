//! Handedness, and the mirror that maps a left hand into the right-hand space where all of
//! phrit's geometry is computed.
//!
//! Convention: a left hand is processed as its mirror image across the world's x = 0 plane
//! (x ↦ −x). Skeletons, the template and the model only ever see right hands ("hand space");
//! results are mirrored back, and triangle winding is flipped so normals still point outwards.

use glam::{Mat3, Vec3};
use serde::{Deserialize, Serialize};

/// Which hand a skeleton, pose file or mesh belongs to.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Hand {
    /// A right hand (the template's own side).
    #[default]
    Right,
    /// A left hand, handled as the x-mirror of a right hand.
    Left,
}

impl Hand {
    /// The reflection between world space and hand space: identity for right hands,
    /// `diag(-1, 1, 1)` for left hands. It is its own inverse.
    pub fn mirror(self) -> Mat3 {
        match self {
            Hand::Right => Mat3::IDENTITY,
            Hand::Left => Mat3::from_diagonal(Vec3::new(-1.0, 1.0, 1.0)),
        }
    }

    /// Maps a point or direction between world and hand space (the map is an involution).
    pub fn mirror_point(self, p: Vec3) -> Vec3 {
        match self {
            Hand::Right => p,
            Hand::Left => Vec3::new(-p.x, p.y, p.z),
        }
    }

    /// True when meshes in this hand need their triangle winding flipped after mirroring.
    pub fn flips_winding(self) -> bool {
        self == Hand::Left
    }

    /// The other hand.
    pub fn opposite(self) -> Hand {
        match self {
            Hand::Right => Hand::Left,
            Hand::Left => Hand::Right,
        }
    }

    /// Lower-case name, as used in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Hand::Right => "right",
            Hand::Left => "left",
        }
    }
}

impl std::fmt::Display for Hand {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Hand {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "right" | "r" => Ok(Hand::Right),
            "left" | "l" => Ok(Hand::Left),
            other => Err(format!(
                "unknown hand {other:?} (expected \"left\" or \"right\")"
            )),
        }
    }
}

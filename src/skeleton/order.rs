//! Named keypoint orders and the converters between them. Internally phrit always uses the
//! mediapipe order; every file format names its order explicitly.

use serde::{Deserialize, Serialize};

use super::topology::NUM_KEYPOINTS;

/// A keypoint ordering convention.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum KeypointOrder {
    /// Wrist, then each finger from its base joint to its tip, thumb first (also OpenPose,
    /// FreiHAND and MANO's usual 21-joint output).
    #[default]
    Mediapipe,
    /// Level by level: wrist, the five first joints, the five second joints, the five third
    /// joints, the five tips (thumb first within each level).
    Biomech,
    /// MANO's internal joint order: wrist, index, middle, pinky, ring, thumb (3 joints each),
    /// then the tips thumb, index, middle, ring, pinky.
    Mano,
}

/// `BIOMECH_FROM_MEDIAPIPE[i]` is the mediapipe index of biomech keypoint `i`.
const BIOMECH: [usize; NUM_KEYPOINTS] = [
    0, 1, 5, 9, 13, 17, 2, 6, 10, 14, 18, 3, 7, 11, 15, 19, 4, 8, 12, 16, 20,
];
/// `MANO[i]` is the mediapipe index of MANO-internal keypoint `i`.
const MANO: [usize; NUM_KEYPOINTS] = [
    0, 5, 6, 7, 9, 10, 11, 17, 18, 19, 13, 14, 15, 1, 2, 3, 4, 8, 12, 16, 20,
];
const IDENTITY: [usize; NUM_KEYPOINTS] = [
    0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19, 20,
];

impl KeypointOrder {
    /// All supported orders.
    pub const ALL: [KeypointOrder; 3] = [
        KeypointOrder::Mediapipe,
        KeypointOrder::Biomech,
        KeypointOrder::Mano,
    ];

    /// `map()[i]` is the mediapipe index of this order's keypoint `i`.
    pub fn map(self) -> &'static [usize; NUM_KEYPOINTS] {
        match self {
            KeypointOrder::Mediapipe => &IDENTITY,
            KeypointOrder::Biomech => &BIOMECH,
            KeypointOrder::Mano => &MANO,
        }
    }

    /// Reorders points given in this order into mediapipe order.
    pub fn to_mediapipe<T: Copy>(self, points: &[T; NUM_KEYPOINTS]) -> [T; NUM_KEYPOINTS] {
        let mut out = *points;
        for (i, &mp) in self.map().iter().enumerate() {
            out[mp] = points[i];
        }
        out
    }

    /// Reorders points given in mediapipe order into this order.
    pub fn from_mediapipe<T: Copy>(self, points: &[T; NUM_KEYPOINTS]) -> [T; NUM_KEYPOINTS] {
        std::array::from_fn(|i| points[self.map()[i]])
    }

    /// Converts points from this order into `to`.
    pub fn convert<T: Copy>(
        self,
        to: KeypointOrder,
        points: &[T; NUM_KEYPOINTS],
    ) -> [T; NUM_KEYPOINTS] {
        to.from_mediapipe(&self.to_mediapipe(points))
    }

    /// Lower-case name, as used in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            KeypointOrder::Mediapipe => "mediapipe",
            KeypointOrder::Biomech => "biomech",
            KeypointOrder::Mano => "mano",
        }
    }
}

impl std::str::FromStr for KeypointOrder {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        KeypointOrder::ALL
            .into_iter()
            .find(|o| o.name() == s.to_ascii_lowercase())
            .ok_or_else(|| {
                format!("unknown keypoint order {s:?} (expected mediapipe, biomech or mano)")
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn maps_are_permutations() {
        for o in KeypointOrder::ALL {
            let mut seen = [false; NUM_KEYPOINTS];
            for &i in o.map() {
                assert!(!seen[i], "{o:?} repeats {i}");
                seen[i] = true;
            }
        }
    }

    #[test]
    fn mano_thumb_tip_is_mediapipe_4() {
        let mp: [usize; NUM_KEYPOINTS] = std::array::from_fn(|i| i);
        let mano = KeypointOrder::Mano.from_mediapipe(&mp);
        assert_eq!(mano[16], 4);
        assert_eq!(mano[13], 1);
        assert_eq!(mano[7], 17);
        assert_eq!(KeypointOrder::Mano.to_mediapipe(&mano), mp);
    }
}

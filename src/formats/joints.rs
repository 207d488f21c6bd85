//! The joint layouts that files use, and how each maps onto phrit's 21 keypoints (mediapipe
//! order: wrist, then each finger base to tip, thumb first). [`crate::KeypointOrder`] holds
//! the three orders a phrit pose file may name; this covers every layout an importer meets,
//! including those with more or fewer than 21 joints.

use crate::skeleton::NUM_KEYPOINTS;
use crate::skeleton::topology::KEYPOINT_NAMES;

/// A joint layout found in keypoint files.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum JointOrder {
    /// MediaPipe's 21 landmarks: wrist, then thumb CMC, MCP, IP, tip, then index, middle, ring
    /// and pinky MCP, PIP, DIP, tip. OpenPose's hand, FreiHAND, DexYCB and HaMeR use the same
    /// order (manopth and HaMeR reorder MANO's joints into it).
    Mediapipe,
    /// phrit's level-by-level order ([`crate::KeypointOrder::Biomech`]).
    Biomech,
    /// MANO's 16 joints (wrist, index, middle, pinky, ring, thumb: 3 each) with the five tips
    /// appended thumb, index, middle, ring, pinky, as manopth (vertices 745, 317, 444, 556,
    /// 673) and smplx (744, 320, 443, 554, 671) take them. HO-3D's `handJoints3D` uses it.
    Mano,
    /// MANO's 16 joints without tips (smplx's `MANO` output): the tips cannot be inferred.
    Mano16,
    /// InterHand2.6M, per hand: thumb, index, middle, ring, pinky, each tip first (tip, DIP,
    /// PIP, MCP; thumb tip, IP, MCP, CMC), then the wrist last (index 20; 41 for the left).
    Interhand,
    /// OpenXR `XrHandJointEXT`, 26 joints: palm, wrist, thumb metacarpal, proximal, distal,
    /// tip, then per finger metacarpal, proximal, intermediate, distal, tip. The palm and the
    /// four finger metacarpals are dropped; the thumb metacarpal joint is the CMC.
    Openxr,
    /// WebXR `XRHand`, 25 joints: OpenXR's without the palm.
    Webxr,
}

impl JointOrder {
    /// Every layout.
    pub const ALL: [JointOrder; 7] = [
        JointOrder::Mediapipe,
        JointOrder::Biomech,
        JointOrder::Mano,
        JointOrder::Mano16,
        JointOrder::Interhand,
        JointOrder::Openxr,
        JointOrder::Webxr,
    ];

    /// Lower-case name.
    pub fn name(self) -> &'static str {
        match self {
            JointOrder::Mediapipe => "mediapipe",
            JointOrder::Biomech => "biomech",
            JointOrder::Mano => "mano",
            JointOrder::Mano16 => "mano16",
            JointOrder::Interhand => "interhand",
            JointOrder::Openxr => "openxr",
            JointOrder::Webxr => "webxr",
        }
    }

    /// How many joints a hand has in this layout.
    pub fn count(self) -> usize {
        match self {
            JointOrder::Mano16 => 16,
            JointOrder::Openxr => 26,
            JointOrder::Webxr => 25,
            _ => NUM_KEYPOINTS,
        }
    }

    /// `sources()[m]`: the index in this layout of mediapipe keypoint `m`, or `None` when the
    /// layout lacks some keypoints (MANO's 16 joints have no tips).
    pub fn sources(self) -> Option<[usize; NUM_KEYPOINTS]> {
        let mut out = [0usize; NUM_KEYPOINTS];
        match self {
            // phrit's own orders: the inverse of the pose files' map (MANO with tips is
            // `KeypointOrder::Mano`).
            JointOrder::Mediapipe | JointOrder::Biomech | JointOrder::Mano => {
                let order = match self {
                    JointOrder::Biomech => crate::KeypointOrder::Biomech,
                    JointOrder::Mano => crate::KeypointOrder::Mano,
                    _ => crate::KeypointOrder::Mediapipe,
                };
                for (i, &m) in order.map().iter().enumerate() {
                    out[m] = i;
                }
            }
            JointOrder::Mano16 => return None,
            JointOrder::Interhand => {
                out[0] = 20;
                for f in 0..5 {
                    for j in 0..4 {
                        out[1 + 4 * f + j] = 4 * f + (3 - j);
                    }
                }
            }
            JointOrder::Openxr | JointOrder::Webxr => {
                let palm = usize::from(self == JointOrder::Openxr);
                out[0] = palm; // wrist
                for j in 0..4 {
                    out[1 + j] = palm + 1 + j; // thumb metacarpal (CMC) .. tip
                }
                for f in 1..5 {
                    let metacarpal = palm + 5 + 5 * (f - 1);
                    for j in 0..4 {
                        out[1 + 4 * f + j] = metacarpal + 1 + j;
                    }
                }
            }
        }
        Some(out)
    }

    /// Picks phrit's 21 keypoints (mediapipe order) out of one hand's joints in this layout.
    pub fn to_mediapipe<T: Copy>(self, joints: &[T]) -> Result<[T; NUM_KEYPOINTS], String> {
        if joints.len() != self.count() {
            return Err(format!(
                "{} layout has {} joints, found {}",
                self.name(),
                self.count(),
                joints.len()
            ));
        }
        let Some(src) = self.sources() else {
            return Err(
                "MANO's 16 joints have no fingertips, and phrit needs all 21 keypoints: \
                 the tips cannot be inferred (append the tip vertices, as manopth or HaMeR do)"
                    .into(),
            );
        };
        Ok(std::array::from_fn(|m| joints[src[m]]))
    }

    /// Lays out mediapipe-order keypoints in this layout (only for 21-joint layouts).
    pub fn from_mediapipe<T: Copy>(
        self,
        points: &[T; NUM_KEYPOINTS],
    ) -> Option<[T; NUM_KEYPOINTS]> {
        if self.count() != NUM_KEYPOINTS {
            return None;
        }
        let src = self.sources()?;
        let mut out = *points;
        for (m, &i) in src.iter().enumerate() {
            out[i] = points[m];
        }
        Some(out)
    }
}

/// The name of mediapipe keypoint `m` (`"?"` when out of range).
pub fn keypoint_name(m: usize) -> &'static str {
    KEYPOINT_NAMES.get(m).copied().unwrap_or("?")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sources_are_distinct_and_in_range() {
        for o in JointOrder::ALL {
            let Some(src) = o.sources() else { continue };
            let mut seen = vec![false; o.count()];
            for &i in &src {
                assert!(i < o.count() && !seen[i], "{o:?} repeats or overruns {i}");
                seen[i] = true;
            }
        }
    }

    #[test]
    fn known_indices() {
        let ih = JointOrder::Interhand.sources().unwrap();
        assert_eq!((ih[0], ih[4], ih[1], ih[8], ih[20]), (20, 0, 3, 4, 16));
        let xr = JointOrder::Openxr.sources().unwrap();
        // wrist 1, thumb metacarpal 2, index proximal 7, little tip 25.
        assert_eq!((xr[0], xr[1], xr[5], xr[20]), (1, 2, 7, 25));
        let mano = JointOrder::Mano.sources().unwrap();
        assert_eq!((mano[1], mano[4], mano[5], mano[17]), (13, 16, 1, 7));
        let m: [usize; 21] = std::array::from_fn(|i| i);
        for o in [JointOrder::Biomech, JointOrder::Mano, JointOrder::Interhand] {
            let laid = o.from_mediapipe(&m).unwrap();
            assert_eq!(o.to_mediapipe(&laid).unwrap(), m);
        }
    }
}

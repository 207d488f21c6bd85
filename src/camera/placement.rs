//! Placing a hand in a camera's view at random, as the benchmarks' synthetic photos and depth
//! images are made: turned uniformly at random about its centre, that centre at a random
//! depth and image position, retried until every keypoint is in the picture.

use std::ops::Range;

use glam::{Quat, Vec2, Vec3};
use rand::Rng;
use rand_distr::{Distribution, Normal};

use super::pinhole::Camera;

/// Placements tried before giving up.
pub const TRIES: usize = 100;

/// A uniformly random rotation (a normalised 4D Gaussian).
pub fn random_rotation(rng: &mut impl Rng) -> Quat {
    let n = Normal::new(0.0f32, 1.0).unwrap_or_else(|_| unreachable!("σ = 1 is valid"));
    Quat::from_xyzw(n.sample(rng), n.sample(rng), n.sample(rng), n.sample(rng)).normalize()
}

/// A rigid placement: `p ↦ rotation · (p − centre) + translation`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    /// The turn about `centre`.
    pub rotation: Quat,
    /// The point turned about.
    pub centre: Vec3,
    /// Where `centre` goes (camera coordinates).
    pub translation: Vec3,
}

impl Placement {
    /// Where `p` goes.
    pub fn apply(&self, p: Vec3) -> Vec3 {
        self.rotation * (p - self.centre) + self.translation
    }
}

/// Where in the view a placement may put the centre: its depth (m) and its image position as
/// fractions of the image's width and height.
#[derive(Clone, Debug, PartialEq)]
pub struct ViewRange {
    /// Depth of the centre (m).
    pub depth: Range<f32>,
    /// Image position of the centre, as a fraction of the width and of the height.
    pub across: Range<f32>,
}

impl Camera {
    /// A random placement of `keypoints` about their centroid within `range` that puts every
    /// keypoint in front of the camera and inside the image (see [`Camera::sees`]), trying at
    /// most [`TRIES`] times; `None` if none did. Each try draws the rotation, the depth, then
    /// the image position's x and y from `rng`.
    pub fn place_in_view(
        &self,
        keypoints: &[Vec3],
        range: &ViewRange,
        rng: &mut impl Rng,
    ) -> Option<Placement> {
        let centre = keypoints.iter().copied().sum::<Vec3>() / keypoints.len().max(1) as f32;
        for _ in 0..TRIES {
            let rotation = random_rotation(rng);
            let z = rng.random_range(range.depth.clone());
            let uv = Vec2::new(
                self.width as f32 * rng.random_range(range.across.clone()),
                self.height as f32 * rng.random_range(range.across.clone()),
            );
            let placement = Placement {
                rotation,
                centre,
                translation: self.unproject(uv, z),
            };
            if keypoints.iter().all(|&p| self.sees(placement.apply(p))) {
                return Some(placement);
            }
        }
        None
    }
}

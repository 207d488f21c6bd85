//! The hand's own motion parameters, in which clips are smoothed: the wrist position, the
//! palm rotation (a unit quaternion) and each bone's unit direction in its parent's frame (a
//! palmar bone's parent is the palm). Rebuilding keypoints from them with fixed lengths
//! ([`compose`]) keeps every bone length exact, whatever a filter did to the parameters.
//!
//! Bone frames are twist-free: a bone's frame is its parent's turned by the shortest arc from
//! the parent's z axis onto the bone, so they follow the bones smoothly. Frames are proper
//! rotations in the file's own axes, for either hand (nothing here depends on the side).

use glam::{Quat, Vec3};

use super::Frame;
use super::clip::parent_bone;
use crate::skeleton::NUM_BONES;
use crate::skeleton::frames::palm_frame;
use crate::skeleton::topology::BONES;

/// Number of scalar channels of [`PoseParams::to_channels`].
pub const NUM_CHANNELS: usize = 3 + 4 + 3 * NUM_BONES;

/// One frame's motion parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseParams {
    /// The wrist (keypoint 0), metres.
    pub wrist: Vec3,
    /// `world_from_palm`: z along the middle palmar bone, y its cross with the index one.
    pub palm: Quat,
    /// Per bone, its unit direction in its parent's frame.
    pub dirs: [Vec3; NUM_BONES],
}

/// The groups of channels that move together, as `(start, len)`: the wrist, the palm
/// quaternion, then each bone's direction.
pub fn channel_groups() -> Vec<(usize, usize)> {
    let mut g = vec![(0, 3), (3, 4)];
    g.extend((0..NUM_BONES).map(|b| (7 + 3 * b, 3)));
    g
}

impl PoseParams {
    /// The parameters as scalars, the wrist divided by `scale` (a hand size) so that every
    /// channel is of order one.
    pub fn to_channels(&self, scale: f32) -> [f32; NUM_CHANNELS] {
        let mut c = [0.0; NUM_CHANNELS];
        c[0..3].copy_from_slice(&(self.wrist / scale).to_array());
        c[3..7].copy_from_slice(&self.palm.to_array());
        for b in 0..NUM_BONES {
            c[7 + 3 * b..10 + 3 * b].copy_from_slice(&self.dirs[b].to_array());
        }
        c
    }

    /// The inverse of [`to_channels`](Self::to_channels), renormalising the quaternion and
    /// directions (a filter's output is near, not on, the unit sphere). `fallback` supplies
    /// any part that cannot be normalised.
    pub fn from_channels(c: &[f32; NUM_CHANNELS], scale: f32, fallback: &PoseParams) -> Self {
        let v = |k: usize| Vec3::new(c[k], c[k + 1], c[k + 2]);
        let q = Quat::from_array([c[3], c[4], c[5], c[6]]);
        let palm = if q.length_squared() > 1e-12 {
            q.normalize()
        } else {
            fallback.palm
        };
        PoseParams {
            wrist: v(0) * scale,
            palm,
            dirs: std::array::from_fn(|b| v(7 + 3 * b).try_normalize().unwrap_or(fallback.dirs[b])),
        }
    }
}

/// The palm rotation of `frame`, or `None` when the index and middle palmar bones are
/// collinear.
fn palm_rotation(frame: &Frame) -> Option<Quat> {
    let m = palm_frame(frame[5] - frame[0], frame[9] - frame[0])?;
    Some(Quat::from_mat3(&m).normalize())
}

/// The parameters of `frame`; `previous` supplies the palm rotation when it is undefined,
/// and the quaternion's sign is chosen to agree with it (q and −q are the same rotation; a
/// filter must not average across the two).
pub fn decompose(frame: &Frame, previous: Option<&PoseParams>) -> PoseParams {
    let mut palm = palm_rotation(frame)
        .or(previous.map(|p| p.palm))
        .unwrap_or(Quat::IDENTITY);
    if let Some(p) = previous
        && palm.dot(p.palm) < 0.0
    {
        palm = -palm;
    }
    let mut frames = [Quat::IDENTITY; NUM_BONES];
    let mut dirs = [Vec3::Z; NUM_BONES];
    for (b, &(i, j)) in BONES.iter().enumerate() {
        let parent = parent_bone(b).map_or(palm, |p| frames[p]);
        let d = (frame[j] - frame[i])
            .try_normalize()
            .map_or(Vec3::Z, |d| (parent.inverse() * d).normalize());
        dirs[b] = d;
        frames[b] = (parent * Quat::from_rotation_arc(Vec3::Z, d)).normalize();
    }
    PoseParams {
        wrist: frame[0],
        palm,
        dirs,
    }
}

/// The keypoints of `params` with bone `lengths`.
pub fn compose(params: &PoseParams, lengths: &[f32; NUM_BONES]) -> Frame {
    let mut out = [params.wrist; 21];
    let mut frames = [Quat::IDENTITY; NUM_BONES];
    for (b, &(i, j)) in BONES.iter().enumerate() {
        let parent = parent_bone(b).map_or(params.palm, |p| frames[p]);
        let d = params.dirs[b].try_normalize().unwrap_or(Vec3::Z);
        frames[b] = (parent * Quat::from_rotation_arc(Vec3::Z, d)).normalize();
        out[j] = out[i] + frames[b] * Vec3::Z * lengths[b];
    }
    out
}

/// The parameters of every frame, with consistent quaternion signs.
pub fn decompose_clip(frames: &[Frame]) -> Vec<PoseParams> {
    let mut out: Vec<PoseParams> = Vec::with_capacity(frames.len());
    for f in frames {
        let p = decompose(f, out.last());
        out.push(p);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Template;
    use crate::motion::clip::clip_bone_lengths;
    use approx::assert_relative_eq;

    #[test]
    fn compose_inverts_decompose() {
        let rest = Template::bundled().expect("bundled template").rest;
        let kp = *rest.keypoints();
        let lengths = clip_bone_lengths(&[kp]);
        let p = decompose(&kp, None);
        let back = compose(&p, &lengths);
        for j in 0..21 {
            assert_relative_eq!(back[j], kp[j], epsilon = 1e-5);
        }
        let c = p.to_channels(0.1);
        let q = PoseParams::from_channels(&c, 0.1, &p);
        assert_relative_eq!(q.wrist, p.wrist, epsilon = 1e-6);
    }
}

//! Synthetic poses: a neutral open hand, the named poses, and random poses sampled within the
//! joint limits of skeleton.md, split so that test poses never appear in training.

use rand::Rng;
use rand_distr::{Distribution, Normal};
use serde::{Deserialize, Serialize};

use super::Split;
use crate::skeleton::kinematics::{Deltas, NamedPose};

/// Mean MCP+PIP flexion (degrees) from which a pose counts as flexed.
pub const FLEXED_MEAN_DEG: f32 = 45.0;

/// Named poses after the neutral one, in pose-index order (1..=10).
pub const NAMED: [NamedPose; 10] = [
    NamedPose::Open,
    NamedPose::Relaxed,
    NamedPose::Fist,
    NamedPose::Point,
    NamedPose::Pinch,
    NamedPose::Ok,
    NamedPose::Peace,
    NamedPose::Spread,
    NamedPose::Claw,
    NamedPose::ThumbsUp,
];

/// A pose of the synthetic set.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PoseSpec {
    /// Pose index (0 is the neutral open hand).
    pub index: usize,
    /// `neutral`, a preset name, or `random-N`.
    pub name: String,
    /// Which split the pose belongs to (the neutral pose belongs to both).
    pub split: Split,
    /// Joint-angle deltas from each identity's rest pose (degrees).
    pub deltas: Deltas,
}

impl PoseSpec {
    /// True for a substantially closed hand: the mean flexion change of the four fingers' MCP
    /// and PIP joints is at least 45°. These are the poses where LBS struggles.
    pub fn flexed(&self) -> bool {
        let sum: f32 = self.deltas[1..].iter().map(|d| d[0] + d[2]).sum();
        sum / 8.0 >= FLEXED_MEAN_DEG
    }
}

/// Whether pose `index` (≥ 1) is held out for testing: every seventh pose, starting at 6.
pub fn is_test_pose(index: usize) -> bool {
    index % 7 == 6
}

/// Random joint-angle deltas within the usual limits: a shared grasp level with per-finger
/// variation, DIP coupled to PIP, adduction as fingers close.
pub fn random_deltas(rng: &mut impl Rng) -> Deltas {
    let n = Normal::new(0.0f32, 1.0).unwrap_or_else(|_| unreachable!("σ = 1 is valid"));
    let grasp: f32 = rng.random::<f32>().powf(1.3);
    let mut d = [[0.0f32; 4]; 5];
    for (f, row) in d.iter_mut().enumerate().skip(1) {
        let g = (grasp + 0.18 * n.sample(rng)).clamp(0.0, 1.0);
        let mcp = -15.0 + 100.0 * g + 8.0 * n.sample(rng);
        let pip = (105.0 * (grasp + 0.2 * n.sample(rng)).clamp(0.0, 1.0)).clamp(0.0, 105.0);
        let dip = (0.65 * pip + 8.0 * n.sample(rng)).clamp(0.0, 85.0);
        let spread = [0.0, 8.0, 0.0, -6.0, -12.0][f] * (1.0 - g);
        let abd = (spread + 5.0 * n.sample(rng)).clamp(-15.0, 15.0);
        *row = [mcp.clamp(-25.0, 88.0), abd, pip, dip];
    }
    d[0] = [
        rng.random_range(-10.0..45.0),
        rng.random_range(-30.0..15.0),
        rng.random_range(-5.0..50.0),
        rng.random_range(-10.0..70.0),
    ];
    d
}

/// The pose list: neutral, the named poses, then random ones, `count` in all.
pub fn pose_specs(count: usize, rng: &mut impl Rng) -> Vec<PoseSpec> {
    (0..count)
        .map(|index| {
            let (name, deltas) = if index == 0 {
                ("neutral".to_string(), NamedPose::Flat.deltas())
            } else if index <= NAMED.len() {
                let p = NAMED[index - 1];
                (p.name().to_string(), p.deltas())
            } else {
                (format!("random-{index}"), random_deltas(rng))
            };
            let split = if index > 0 && is_test_pose(index) {
                Split::Test
            } else {
                Split::Train
            };
            PoseSpec {
                index,
                name,
                split,
                deltas,
            }
        })
        .collect()
}

//! Inverse kinematics for the studio's IK drag: FABRIK on a finger chain, root fixed at the
//! palm, bone lengths kept exactly, the chain kept in its flexion plane (PIP and DIP joints have
//! no abduction), and the joints beyond the dragged one carried along rigidly.

use glam::{Quat, Vec3};

use super::NUM_KEYPOINTS;
use super::topology::Finger;

/// The finger and joint index (0 = the joint at the palm end, 3 = the tip) of keypoint `k`.
pub fn finger_joint(k: usize) -> Option<(Finger, usize)> {
    (1..NUM_KEYPOINTS)
        .contains(&k)
        .then(|| (Finger::ALL[(k - 1) / 4], (k - 1) % 4))
}

/// Moves keypoint `k` towards `goal` by FABRIK over its chain back to the palm (wrist → MCP for
/// the first joint of a finger, else MCP → k). Bone lengths are preserved; the result is the
/// reachable point nearest the goal. The wrist (k = 0) translates the whole hand.
pub fn drag(kp: &[Vec3; NUM_KEYPOINTS], k: usize, goal: Vec3) -> [Vec3; NUM_KEYPOINTS] {
    let mut out = *kp;
    if !goal.is_finite() {
        return out;
    }
    let Some((f, j)) = finger_joint(k) else {
        let d = goal - kp[0];
        return kp.map(|p| p + d);
    };
    let chain: Vec<usize> = if j == 0 {
        vec![0, k]
    } else {
        (0..=j).map(|i| f.keypoint(i)).collect()
    };
    let lengths: Vec<f32> = chain
        .windows(2)
        .map(|w| kp[w[1]].distance(kp[w[0]]))
        .collect();
    let root = kp[chain[0]];
    let mut p: Vec<Vec3> = chain.iter().map(|&i| kp[i]).collect();
    // The chain's flexion plane: through the root, spanned by the root→goal direction and the
    // current bend (falls back to no constraint for a straight chain).
    let bend_normal = {
        let a = p[1] - p[0];
        let b = *p.last().unwrap_or(&root) - p[0];
        let n = a.cross(b);
        (n.length() > 1e-9 && p.len() > 2).then(|| n.normalize())
    };
    let reach: f32 = lengths.iter().sum();
    let to_goal = goal - root;
    if to_goal.length() >= reach * 0.9999 || p.len() == 2 {
        // Out of reach (or a single bone): stretch towards the goal.
        let dir = to_goal.try_normalize().unwrap_or(p[1] - p[0]);
        for i in 1..p.len() {
            p[i] = p[i - 1] + dir * lengths[i - 1];
        }
    } else {
        for _ in 0..200 {
            let last = p.len() - 1;
            p[last] = goal;
            for i in (0..last).rev() {
                let d = (p[i] - p[i + 1]).try_normalize().unwrap_or(Vec3::Z);
                p[i] = p[i + 1] + d * lengths[i];
            }
            p[0] = root;
            for i in 1..p.len() {
                let d = (p[i] - p[i - 1]).try_normalize().unwrap_or(Vec3::Z);
                p[i] = p[i - 1] + d * lengths[i - 1];
            }
            if let Some(n0) = bend_normal {
                // Keep the chain planar: project the inner joints onto the plane through the
                // root and goal whose normal is closest to the original bend normal.
                let axis = to_goal.normalize();
                let n = (n0 - axis * n0.dot(axis)).try_normalize().unwrap_or(n0);
                for q in p.iter_mut().take(last).skip(1) {
                    *q -= n * n.dot(*q - root);
                }
                for i in 1..p.len() {
                    let d = (p[i] - p[i - 1]).try_normalize().unwrap_or(Vec3::Z);
                    p[i] = p[i - 1] + d * lengths[i - 1];
                }
            }
            if p[last].distance(goal) < 1e-6 {
                break;
            }
        }
    }
    // Joints beyond k follow the last bone rigidly.
    let (a, b) = (chain[chain.len() - 2], k);
    let before = (kp[b] - kp[a]).normalize_or_zero();
    let after = (p[p.len() - 1] - p[p.len() - 2]).normalize_or_zero();
    let rot = Quat::from_rotation_arc(before, after);
    for (i, &c) in chain.iter().enumerate() {
        out[c] = p[i];
    }
    if j == 0 {
        // Moving the MCP carries the whole finger.
        for jj in 1..4 {
            let c = f.keypoint(jj);
            out[c] = out[k] + rot * (kp[c] - kp[k]);
        }
    } else {
        for jj in j + 1..4 {
            let c = f.keypoint(jj);
            out[c] = out[k] + rot * (kp[c] - kp[k]);
        }
    }
    out
}

/// Rotates the joints distal to keypoint `k` about `k` by `rotation` (forward kinematics: bone
/// lengths preserved). The wrist rotates the whole hand.
pub fn rotate_about(kp: &[Vec3; NUM_KEYPOINTS], k: usize, rotation: Quat) -> [Vec3; NUM_KEYPOINTS] {
    let mut out = *kp;
    let c = kp[k];
    let distal: Vec<usize> = match finger_joint(k) {
        None => (1..NUM_KEYPOINTS).collect(),
        Some((f, j)) => (j + 1..4).map(|i| f.keypoint(i)).collect(),
    };
    for i in distal {
        out[i] = c + rotation * (kp[i] - c);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::skeleton::topology::BONES;

    fn hand() -> [Vec3; NUM_KEYPOINTS] {
        let t = crate::Template::bundled().unwrap();
        crate::skeleton::kinematics::NamedPose::Relaxed.keypoints(&t.rest)
    }

    fn lengths(kp: &[Vec3; NUM_KEYPOINTS]) -> Vec<f32> {
        BONES.iter().map(|&(a, b)| kp[a].distance(kp[b])).collect()
    }

    #[test]
    fn ik_reaches_reachable_goals_and_keeps_bone_lengths() {
        let kp = hand();
        for k in [8usize, 7, 4, 12, 20, 5] {
            // Pull the joint a quarter of the way back towards its chain's root, and aside: a
            // goal the chain can reach.
            let (f, j) = finger_joint(k).unwrap();
            let root = if j == 0 { kp[0] } else { kp[f.keypoint(0)] };
            let goal = kp[k].lerp(root, 0.25) + Vec3::new(0.002, -0.003, 0.002);
            let out = drag(&kp, k, goal);
            if j == 0 {
                // A single palmar bone can only turn towards the goal.
                let dir = (out[k] - kp[0]).normalize();
                assert!(dir.dot((goal - kp[0]).normalize()) > 0.9999);
            } else {
                let miss = out[k].distance(goal);
                assert!(miss < 1e-3, "joint {k} missed by {miss}");
            }
            for (a, b) in lengths(&kp).iter().zip(lengths(&out)) {
                assert!((a - b).abs() < 1e-5);
            }
            // Palm and other fingers stay.
            assert_eq!(out[0], kp[0]);
            if k != 12 {
                assert_eq!(out[12], kp[12]);
            }
        }
    }

    #[test]
    fn unreachable_goals_stretch_and_bad_goals_do_nothing() {
        let kp = hand();
        let out = drag(&kp, 8, kp[5] + Vec3::new(0.0, 0.5, 0.0));
        for (a, b) in lengths(&kp).iter().zip(lengths(&out)) {
            assert!((a - b).abs() < 1e-5);
        }
        assert_eq!(drag(&kp, 8, Vec3::NAN), kp);
        let moved = drag(&kp, 0, kp[0] + Vec3::X);
        assert!((moved[20] - kp[20] - Vec3::X).length() < 1e-6);
    }

    #[test]
    fn rotation_keeps_lengths_and_moves_only_distal_joints() {
        let kp = hand();
        let out = rotate_about(&kp, 6, Quat::from_rotation_x(0.4));
        for (a, b) in lengths(&kp).iter().zip(lengths(&out)) {
            assert!((a - b).abs() < 1e-5);
        }
        assert_eq!(out[6], kp[6]);
        assert_eq!(out[5], kp[5]);
        assert_ne!(out[8], kp[8]);
    }
}

//! Inverse kinematics for the studio's IK drag: FABRIK on a finger chain, root fixed at the
//! palm, bone lengths kept exactly, the chain kept in its flexion plane (PIP and DIP joints have
//! no abduction), and the joints beyond the dragged one carried along rigidly; and, when joint
//! limits are on, a damped least-squares solve over the chain's joint angles inside their
//! ranges ([`drag_within_limits`]).

use glam::{Quat, Vec3};

use super::kinematics::{Articulation, forward};
use super::topology::Finger;
use super::{NUM_KEYPOINTS, Skeleton, limits};
use crate::Hand;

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

/// Moves finger joint `k` as close to `goal` as its chain allows with every joint angle
/// inside its range ([`limits::ranges`]): a damped least-squares solve over the flexion and
/// abduction of the joints between the palm and `k` (hinges keep no abduction; the thumb's
/// CMC is free), started from the better of the current pose and FABRIK's answer clamped to
/// the ranges. Bone lengths, the palm, the other fingers and the joints' angles beyond `k` are
/// kept. `None` for the wrist and the MCP joints (their chain is one palmar bone: use
/// [`drag`]), a non-finite goal or a degenerate skeleton.
pub fn drag_within_limits(
    kp: &[Vec3; NUM_KEYPOINTS],
    k: usize,
    goal: Vec3,
    hand: Hand,
) -> Option<[Vec3; NUM_KEYPOINTS]> {
    let (f, j) = finger_joint(k)?;
    if j == 0 || !goal.is_finite() {
        return None;
    }
    let s = Skeleton::new(*kp, hand).ok()?;
    // The free angles: (level, 0 = flexion | 1 = abduction, range in radians).
    let mut vars: Vec<(usize, usize, (f32, f32))> = Vec::new();
    for level in 0..j {
        let (_, flex, abd) = limits::ranges(f, level);
        for (which, range) in [(0, flex), (1, abd)] {
            match range {
                Some((lo, hi)) => vars.push((level, which, (lo.to_radians(), hi.to_radians()))),
                // Unchecked: free at the thumb's CMC, a hinge elsewhere.
                None if level == 0 => {
                    vars.push((level, which, (-std::f32::consts::PI, std::f32::consts::PI)))
                }
                None => {}
            }
        }
    }
    let get = |art: &Articulation, v: (usize, usize, (f32, f32))| {
        let a = art.angles[f.index()][v.0];
        if v.1 == 0 { a.flexion } else { a.abduction }
    };
    let set = |art: &mut Articulation, v: (usize, usize, (f32, f32)), x: f32| {
        let a = &mut art.angles[f.index()][v.0];
        if v.1 == 0 {
            a.flexion = x
        } else {
            a.abduction = x
        }
    };
    let base = Articulation::of(&s);
    let tip = |x: &[f32]| {
        let mut art = base;
        for (&v, &xi) in vars.iter().zip(x) {
            set(&mut art, v, xi);
        }
        forward(&s, &art, None)
    };
    let clamp_in = |x: &mut [f32]| {
        for (xi, v) in x.iter_mut().zip(&vars) {
            *xi = xi.clamp(v.2.0, v.2.1);
        }
    };
    let n = vars.len();
    // Damped least squares from `x`: (JᵀJ + λ·diag) Δ = Jᵀ r with the tip's Jacobian by central
    // differences, clamped into the ranges; only improvements are taken.
    let descend = |mut x: Vec<f32>| -> (Vec<f32>, f32) {
        let mut e = tip(&x)[k].distance_squared(goal);
        let mut lambda = 1e-4f32;
        for _ in 0..60 {
            if e < 1e-12 {
                break;
            }
            let r = goal - tip(&x)[k];
            let h = 1e-3f32;
            let jac: Vec<Vec3> = (0..n)
                .map(|i| {
                    let (mut a, mut b) = (x.clone(), x.clone());
                    a[i] += h;
                    b[i] -= h;
                    (tip(&a)[k] - tip(&b)[k]) / (2.0 * h)
                })
                .collect();
            let mut improved = false;
            for _ in 0..8 {
                let mut m = vec![vec![0.0f64; n]; n];
                for a in 0..n {
                    for b in 0..n {
                        m[a][b] = jac[a].dot(jac[b]) as f64;
                    }
                    m[a][a] += f64::from(lambda) * (1.0 + m[a][a]);
                }
                let rhs: Vec<f64> = jac.iter().map(|j| j.dot(r) as f64).collect();
                let Some(delta) = crate::linalg::solve(m, rhs) else {
                    break;
                };
                let mut trial: Vec<f32> =
                    x.iter().zip(&delta).map(|(a, d)| a + *d as f32).collect();
                clamp_in(&mut trial);
                let et = tip(&trial)[k].distance_squared(goal);
                if et < e {
                    (x, e) = (trial, et);
                    lambda = (lambda * 0.3).max(1e-7);
                    improved = true;
                    break;
                }
                lambda *= 10.0;
            }
            if !improved {
                break;
            }
        }
        (x, e)
    };
    // Three starts, each brought inside the ranges: the current pose, the current pose curled a
    // little (a straight finger is a singular start), and FABRIK's pose. The best answer wins.
    let mut best: Option<(Vec<f32>, f32)> = None;
    for (start, curl) in [(*kp, 0.0), (*kp, 0.3), (drag(kp, k, goal), 0.0)] {
        let Ok(st) = Skeleton::new(start, hand) else {
            continue;
        };
        let art = Articulation::of(&st);
        let mut x: Vec<f32> = vars
            .iter()
            .map(|&v| get(&art, v) + if v.1 == 0 && v.0 > 0 { curl } else { 0.0 })
            .collect();
        clamp_in(&mut x);
        let (x, e) = descend(x);
        if best.as_ref().is_none_or(|b| e < b.1) {
            best = Some((x, e));
        }
    }
    let (x, _) = best?;
    let solved = tip(&x);
    let mut out = *kp;
    for level in 1..4 {
        out[f.keypoint(level)] = solved[f.keypoint(level)];
    }
    out.iter().all(|p| p.is_finite()).then_some(out)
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
    fn limited_ik_curls_a_straight_finger_instead_of_bending_it_backwards() {
        let t = crate::Template::bundled().unwrap();
        let kp = crate::skeleton::kinematics::NamedPose::Open.keypoints(&t.rest);
        // Pull the index tip a quarter of the way towards the wrist.
        let goal = kp[8].lerp(kp[0], 0.25);
        let out = drag_within_limits(&kp, 8, goal, Hand::Right).unwrap();
        let s = Skeleton::new(out, Hand::Right).unwrap();
        assert!(
            limits::violations(&s).is_empty(),
            "{:?}",
            limits::violations(&s)
        );
        // Nearer the goal than FABRIK clamped into the ranges afterwards.
        let clamped = limits::clamp(&drag(&kp, 8, goal), Hand::Right).unwrap();
        assert!(
            out[8].distance(goal) < clamped[8].distance(goal) - 1e-3,
            "{} vs {}",
            out[8].distance(goal),
            clamped[8].distance(goal)
        );
        // It curls: PIP flexes.
        let a = Articulation::of(&s).angles[Finger::Index.index()];
        assert!(a[1].flexion > 0.3, "{a:?}");
        for (x, y) in lengths(&kp).iter().zip(lengths(&out)) {
            assert!((x - y).abs() < 1e-5);
        }
        for k in (0..=4).chain(9..21) {
            assert_eq!(out[k], kp[k]);
        }
        assert_eq!(out[5], kp[5]);
    }

    #[test]
    fn limited_ik_reaches_goals_inside_the_ranges() {
        let kp = hand();
        for hand_side in [Hand::Right, Hand::Left] {
            let kp = kp.map(|p| hand_side.mirror_point(p));
            let s = Skeleton::new(kp, hand_side).unwrap();
            for (f, level, k) in [
                (Finger::Index, 1, 8),
                (Finger::Ring, 0, 15),
                (Finger::Thumb, 1, 4),
            ] {
                let mut art = Articulation::of(&s);
                art.angles[f.index()][level].flexion += 0.35;
                let goal = forward(&s, &art, None)[k];
                let out = drag_within_limits(&kp, k, goal, hand_side).unwrap();
                let miss = out[k].distance(goal);
                assert!(
                    miss < 2e-4,
                    "{hand_side:?} {f:?}: joint {k} missed by {miss}"
                );
            }
        }
        assert!(drag_within_limits(&kp, 5, kp[5], Hand::Right).is_none());
        assert!(drag_within_limits(&kp, 8, Vec3::NAN, Hand::Right).is_none());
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

//! The retargeting itself: per frame, each finger bone's local rotation on the rig so that the
//! rig's bone directions follow the clip's, with the twist from the palm's frame.
//!
//! Both hands, the clip's and the rig's, are read in hand space ([`Skeleton`]: left hands
//! mirrored) and compared in their palm frames. With `P` a palm frame and `B_b` bone `b`'s
//! frame (skeleton.md's HALO-style frames, z along the bone), the rig's rest skeleton is built
//! from its bones' rest positions, and at frame t:
//!
//! - the rig's palm turns with the clip's palm since the first frame:
//!   `P_rig(t) = P_rig · P_clip(0)ᵀ · P_clip(t)` (or stays, without the wrist);
//! - bone b's frame is the clip's carried into the rig's palm,
//!   `B_rig,b(t) = P_rig(t) · P_clip(t)ᵀ · B_clip,b(t)`, so the rotation from rest is
//!   `Δ_b = B_rig,b(t) · B_rest,bᵀ` in hand space and `M Δ_b M` in the scene (`M` the mirror);
//! - the node's world rotation is `M Δ_b M · R_rest,b` (its rest world rotation, whatever the
//!   rig's bone axes and roll are), and its local rotation that over its parent's posed world
//!   rotation. Translations stay the rig's: its bone lengths are kept.

use glam::{Mat3, Mat4, Quat, Vec3};

use super::RetargetError;
use super::map::HandBones;
use super::rig::Rig;
use crate::animate::Clip;
use crate::hand::Hand;
use crate::skeleton::topology::finger_bone;
use crate::skeleton::{Finger, NUM_KEYPOINTS, Skeleton, limits};

/// Palm length the rig's rest skeleton is scaled to (m): frames do not depend on scale, and
/// [`Skeleton::new`] wants a hand-sized one.
const REST_PALM_M: f32 = 0.08;
/// A fingertip the rig lacks sits this fraction of the distal bone's parent's length on.
const TIP_FRACTION: f32 = 0.8;
/// Bone axes within this angle (rad, 10°) of one local axis count as the rig's convention.
const AXIS_AGREEMENT: f32 = 0.1745;

/// One hand of the rig at rest, ready to be driven.
#[derive(Clone, Debug)]
pub struct RigHand {
    /// Its bones.
    pub bones: HandBones,
    /// Its rest skeleton (scaled to an 8 cm palm; only its frames are used).
    pub rest: Skeleton,
    /// Per finger, the fingertip in the distal bone's node space (the rig's own tip node,
    /// else an estimate along the bone).
    pub tip_in_distal: [Vec3; 5],
    /// Per finger bone (`[finger][level]`), whether the bone before it in the chain (the
    /// wrist for the first) carries it in the node tree. Where not (a flat hierarchy, such as
    /// WebXR's), the bone's translation is animated too.
    pub carried: [[bool; 3]; 5],
    /// Per finger, a fingertip node its distal bone does not carry (in a flat hierarchy),
    /// which is then moved with the distal bone.
    pub loose_tips: [Option<usize>; 5],
}

/// A node's local rotation (and, where its parent does not carry it, translation) in every
/// frame.
#[derive(Clone, Debug)]
pub struct NodeTrack {
    /// The node.
    pub node: usize,
    /// Its local rotation per frame (sign-continuous, for linear interpolation).
    pub rotations: Vec<Quat>,
    /// Its local translation per frame, for a bone its parent does not carry.
    pub translations: Option<Vec<Vec3>>,
}

/// The node origins of a hand's joints in `world` (keypoint order), fingertips from
/// `tip_in_distal`.
pub fn joint_points(world: &[Mat4], h: &HandBones, tip_in_distal: &[Vec3; 5]) -> [Vec3; 21] {
    let at = |n: usize| world[n].transform_point3(Vec3::ZERO);
    let mut p = [Vec3::ZERO; NUM_KEYPOINTS];
    p[0] = at(h.wrist);
    for f in Finger::ALL {
        for level in 0..3 {
            p[f.keypoint(level)] = at(h.fingers[f.index()][level]);
        }
        p[f.keypoint(3)] =
            world[h.fingers[f.index()][2]].transform_point3(tip_in_distal[f.index()]);
    }
    p
}

/// World rotations of every node with local rotations `local(i)` (uniform scales assumed).
pub(super) fn world_rotations(rig: &Rig, local: impl Fn(usize) -> Quat) -> Vec<Quat> {
    let mut out: Vec<Option<Quat>> = vec![None; rig.nodes.len()];
    for i in 0..rig.nodes.len() {
        for n in rig.path_to(i) {
            if out[n].is_none() {
                let parent = rig.nodes[n]
                    .parent
                    .and_then(|p| out[p])
                    .unwrap_or(Quat::IDENTITY);
                out[n] = Some((parent * local(n)).normalize());
            }
        }
    }
    out.into_iter()
        .map(|q| q.unwrap_or(Quat::IDENTITY))
        .collect()
}

impl RigHand {
    /// The rest skeleton of `bones` in `rig`.
    pub fn new(rig: &Rig, bones: &HandBones) -> Result<RigHand, RetargetError> {
        let world = rig.rest_world();
        let at = |n: usize| world[n].transform_point3(Vec3::ZERO);
        // The rig's bone axis convention: the local direction from each bone to the next.
        let mut axes = Vec::new();
        for chain in &bones.fingers {
            for k in 0..2 {
                let d = world[chain[k]]
                    .inverse()
                    .transform_vector3(at(chain[k + 1]) - at(chain[k]));
                if let Some(d) = d.try_normalize() {
                    axes.push(d);
                }
            }
        }
        let common = axes
            .iter()
            .copied()
            .sum::<Vec3>()
            .try_normalize()
            .filter(|c| axes.iter().all(|a| a.angle_between(*c) < AXIS_AGREEMENT));
        let tip_in_distal = std::array::from_fn(|f| {
            let chain = bones.fingers[f];
            let inv = world[chain[2]].inverse();
            if let Some(t) = bones.tips[f] {
                return inv.transform_point3(at(t));
            }
            let before = at(chain[2]) - at(chain[1]);
            let length = before.length() * TIP_FRACTION;
            match common {
                // Along the rig's own bone axis (whatever the distal bone's rest bend).
                Some(axis) => {
                    let scale = world[chain[2]].transform_vector3(axis).length().max(1e-12);
                    axis * (length / scale)
                }
                // Straight on from the bone before.
                None => inv.transform_vector3(before.normalize_or_zero() * length),
            }
        });
        let points = joint_points(&world, bones, &tip_in_distal);
        let palm = (points[Finger::Middle.keypoint(0)] - points[0]).length();
        if !(palm.is_finite() && palm > 0.0) {
            return Err(RetargetError::RigSkeleton {
                hand: bones.hand,
                problem: "its wrist and middle-finger bones are at one point".into(),
            });
        }
        let scaled = points.map(|p| (p - points[0]) * (REST_PALM_M / palm));
        let rest = Skeleton::new(scaled, bones.hand).map_err(|e| RetargetError::RigSkeleton {
            hand: bones.hand,
            problem: e.to_string(),
        })?;
        let carried = bones.fingers.map(|c| {
            [
                rig.is_ancestor(bones.wrist, c[0]),
                rig.is_ancestor(c[0], c[1]),
                rig.is_ancestor(c[1], c[2]),
            ]
        });
        let loose_tips = std::array::from_fn(|f| {
            bones.tips[f].filter(|&t| !rig.is_ancestor(bones.fingers[f][2], t))
        });
        Ok(RigHand {
            bones: bones.clone(),
            rest,
            tip_in_distal,
            carried,
            loose_tips,
        })
    }
}

/// How a clip drives the rig.
#[derive(Clone, Copy, Debug)]
pub struct SolveOptions {
    /// Turn the rig's wrist as the clip's palm turns (relative to the clip's first frame).
    pub wrist: bool,
    /// Clamp the joint angles into their typical ranges (and the 5° slack) first
    /// ([`limits::clamp`]).
    pub limits: bool,
    /// Keep contacts: where the clip's thumb tip nearly touches a fingertip (a pinch), move the
    /// rig's thumb tip to the same place relative to that fingertip, in palm lengths.
    pub contacts: bool,
}

/// A thumb tip closer than this to a fingertip (in palm lengths) is in contact, fully at 0
/// and fading out towards this gap.
pub const CONTACT_GAP: f32 = 0.35;

/// The clip's pose on the rig's proportions, in the rig's rest palm (hand space): the rig's
/// palm and bone lengths, each finger bone along the clip's direction carried into the rig's
/// palm frame; then, as asked, the thumb moved to keep a pinch ([`SolveOptions::contacts`])
/// and the angles clamped ([`SolveOptions::limits`]). Also returns how many angles were out of
/// range.
pub fn rig_pose(hand: &RigHand, clip: &Skeleton, opts: SolveOptions) -> (Skeleton, usize) {
    let rest = &hand.rest;
    let carry = rest.palm_rotation() * clip.palm_rotation().transpose();
    let lengths = rest.bone_lengths();
    let q = clip.hand_points();
    let mut kp = *rest.hand_points();
    for f in Finger::ALL {
        for level in 0..3 {
            let (a, b) = (f.keypoint(level), f.keypoint(level + 1));
            let d = carry * (q[b] - q[a]).normalize_or_zero();
            kp[b] = kp[a] + d * lengths[finger_bone(f, level)];
        }
    }
    if opts.contacts {
        let palm = |p: &[Vec3; 21]| (p[Finger::Middle.keypoint(0)] - p[0]).length().max(1e-9);
        let (clip_palm, rig_palm) = (palm(q), palm(&kp));
        let thumb = Finger::Thumb.keypoint(3);
        let nearest = Finger::ALL[1..]
            .iter()
            .map(|f| {
                (
                    f.keypoint(3),
                    (q[thumb] - q[f.keypoint(3)]).length() / clip_palm,
                )
            })
            .min_by(|a, b| a.1.total_cmp(&b.1));
        if let Some((tip, gap)) = nearest
            && gap < CONTACT_GAP
        {
            let offset = carry * (q[thumb] - q[tip]) * (rig_palm / clip_palm);
            // Full contact up to half the gap, fading out to none at CONTACT_GAP.
            let w = (2.0 - 2.0 * gap / CONTACT_GAP).clamp(0.0, 1.0);
            let drag = |kp: &[Vec3; 21], k: usize, goal: Vec3| {
                crate::skeleton::ik::drag_within_limits(kp, k, goal, Hand::Right)
                    .unwrap_or_else(|| crate::skeleton::ik::drag(kp, k, goal))
            };
            // The thumb goes to the fingertip, the fingertip meets it where the thumb falls
            // short, and the thumb closes what is left.
            kp = drag(&kp, thumb, kp[thumb].lerp(kp[tip] + offset, w));
            kp = drag(&kp, tip, kp[tip].lerp(kp[thumb] - offset, w));
            kp = drag(&kp, thumb, kp[thumb].lerp(kp[tip] + offset, w));
        }
    }
    let Ok(mut pose) = Skeleton::new(kp, Hand::Right) else {
        return (rest.clone(), 0);
    };
    let mut clamped = 0;
    if opts.limits {
        clamped = limits::violations(&pose).len();
        if let Some(s) = limits::clamp(pose.keypoints(), Hand::Right)
            .and_then(|k| Skeleton::new(k, Hand::Right).ok())
        {
            pose = s;
        }
    }
    (pose, clamped)
}

/// The local rotations of `hand`'s nodes (the wrist first, when it turns, then the fingers)
/// in every frame of `clip`, and how many joint angles were out of range (and clamped).
pub fn solve(
    rig: &Rig,
    hand: &RigHand,
    clip: &Clip,
    opts: SolveOptions,
) -> Result<(Vec<NodeTrack>, usize), RetargetError> {
    let h = &hand.bones;
    let rest_world = world_rotations(rig, |i| rig.nodes[i].rotation);
    let rest_matrices = rig.rest_world();
    let rest_pos: Vec<Vec3> = rest_matrices
        .iter()
        .map(|m| m.transform_point3(Vec3::ZERO))
        .collect();
    let mirror = h.hand.mirror();
    let to_scene = |d: Mat3| Quat::from_mat3(&(mirror * d * mirror)).normalize();
    let mut nodes: Vec<(usize, bool)> = Vec::with_capacity(16);
    if opts.wrist {
        nodes.push((h.wrist, false));
    }
    for (f, chain) in h.fingers.iter().enumerate() {
        for (level, &n) in chain.iter().enumerate() {
            nodes.push((n, !hand.carried[f][level]));
        }
    }
    nodes.extend(hand.loose_tips.iter().flatten().map(|&t| (t, true)));
    let mut tracks: Vec<NodeTrack> = nodes
        .iter()
        .map(|&(node, moves)| NodeTrack {
            node,
            rotations: Vec::with_capacity(clip.frames.len()),
            translations: moves.then(Vec::new),
        })
        .collect();
    let p_rig = hand.rest.palm_rotation();
    let p_clip0 = clip.frames[0].palm_rotation();
    let mut clamped = 0;
    for s in &clip.frames {
        let (pose, n) = rig_pose(hand, s, opts);
        clamped += n;
        let p_clip = s.palm_rotation();
        let p_rig_t = if opts.wrist {
            p_rig * p_clip0.transpose() * p_clip
        } else {
            p_rig
        };
        // Target world rotations (and their change from rest) of the driven nodes.
        let wrist_delta = to_scene(p_rig_t * p_rig.transpose());
        let mut target: Vec<(usize, Quat)> = Vec::with_capacity(16);
        if opts.wrist {
            target.push((h.wrist, wrist_delta * rest_world[h.wrist]));
        }
        let mut delta = [[Quat::IDENTITY; 3]; 5];
        for f in Finger::ALL {
            for (level, d) in delta[f.index()].iter_mut().enumerate() {
                let b = finger_bone(f, level);
                *d = to_scene(
                    p_rig_t
                        * p_rig.transpose()
                        * pose.bone_frame(b)
                        * hand.rest.bone_frame(b).transpose(),
                );
                let node = h.fingers[f.index()][level];
                target.push((node, *d * rest_world[node]));
            }
            if let Some(t) = hand.loose_tips[f.index()] {
                target.push((t, delta[f.index()][2] * rest_world[t]));
            }
        }
        // Local rotations over each node's posed parent, parents first.
        let mut local: Vec<Quat> = rig.nodes.iter().map(|n| n.rotation).collect();
        let mut order = target.clone();
        order.sort_by_key(|(n, _)| rig.path_to(*n).len());
        for (node, world) in order {
            // The parent's posed world rotation: its path's local rotations, root first.
            let parent = rig.nodes[node].parent.map_or(Quat::IDENTITY, |p| {
                rig.path_to(p)
                    .iter()
                    .fold(Quat::IDENTITY, |q, &i| (q * local[i]).normalize())
            });
            local[node] = (parent.inverse() * world).normalize();
        }
        // Where the tree does not carry a bone, its head is placed: the wrist's, then each
        // bone's rest offset turned with the bone before it.
        let mut moved: Vec<(usize, Vec3)> = Vec::new();
        for (f, chain) in h.fingers.iter().enumerate() {
            let mut before = (h.wrist, wrist_delta);
            let mut head = rest_pos[h.wrist];
            for (level, &n) in chain.iter().enumerate() {
                head += before.1 * (rest_pos[n] - rest_pos[before.0]);
                if !hand.carried[f][level] {
                    moved.push((n, head));
                }
                before = (n, delta[f][level]);
            }
            if let Some(t) = hand.loose_tips[f] {
                moved.push((t, head + before.1 * (rest_pos[t] - rest_pos[before.0])));
            }
        }
        let mut translation: Vec<Vec3> = rig.nodes.iter().map(|n| n.translation).collect();
        moved.sort_by_key(|(n, _)| rig.path_to(*n).len());
        for (n, head) in moved {
            let parent = rig.nodes[n].parent.map_or(Mat4::IDENTITY, |p| {
                rig.path_to(p).iter().fold(Mat4::IDENTITY, |m, &i| {
                    let r = &rig.nodes[i];
                    m * Mat4::from_scale_rotation_translation(r.scale, local[i], translation[i])
                })
            });
            translation[n] = parent.inverse().transform_point3(head);
        }
        for t in &mut tracks {
            let mut q = local[t.node];
            if let Some(prev) = t.rotations.last()
                && prev.dot(q) < 0.0
            {
                q = -q;
            }
            t.rotations.push(q);
            if let Some(tr) = &mut t.translations {
                tr.push(translation[t.node]);
            }
        }
    }
    Ok((tracks, clamped))
}

/// How closely a posed rig follows a clip: per finger bone and frame, the angle between the
/// rig's bone direction and the clip's, each in its own palm frame.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Agreement {
    /// Median angle over bones and frames (degrees).
    pub median_deg: f32,
    /// Worst angle (degrees).
    pub worst_deg: f32,
    /// Per frame, the thumb-index fingertip gap over the palm length: the clip's.
    pub clip_pinch: Vec<f32>,
    /// The same gap on the rig.
    pub rig_pinch: Vec<f32>,
    /// Per frame, the mean fingertip distance from the wrist over the palm length (small in
    /// a fist): the clip's.
    pub clip_reach: Vec<f32>,
    /// The same on the rig.
    pub rig_reach: Vec<f32>,
}

/// Measures how the rig posed by `local(frame, node)` (local rotation and translation; scales
/// at rest) follows `clip`.
pub fn agreement(
    rig: &Rig,
    hand: &RigHand,
    clip: &Clip,
    local: impl Fn(usize, usize) -> (Quat, Vec3),
) -> Agreement {
    let h = &hand.bones;
    let mut angles = Vec::new();
    let (mut clip_pinch, mut rig_pinch, mut clip_reach, mut rig_reach) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    for (frame, s) in clip.frames.iter().enumerate() {
        let world = rig.world(|i| {
            let (r, t) = local(frame, i);
            Mat4::from_scale_rotation_translation(rig.nodes[i].scale, r, t)
        });
        let p = joint_points(&world, h, &hand.tip_in_distal).map(|p| h.hand.mirror_point(p));
        let q = s.hand_points();
        let frame_of = |p: &[Vec3; 21]| {
            crate::skeleton::frames::palm_frame(
                p[Finger::Index.keypoint(0)] - p[0],
                p[Finger::Middle.keypoint(0)] - p[0],
            )
            .unwrap_or(Mat3::IDENTITY)
        };
        let (fr, fc) = (frame_of(&p), frame_of(q));
        for f in Finger::ALL {
            for level in 0..3 {
                let (a, b) = (f.keypoint(level), f.keypoint(level + 1));
                let dr = fr.transpose() * (p[b] - p[a]).normalize_or_zero();
                let dc = fc.transpose() * (q[b] - q[a]).normalize_or_zero();
                angles.push(dr.angle_between(dc).to_degrees());
            }
        }
        let gaps = |p: &[Vec3; 21]| {
            let palm = (p[Finger::Middle.keypoint(0)] - p[0]).length().max(1e-9);
            let pinch = (p[Finger::Thumb.keypoint(3)] - p[Finger::Index.keypoint(3)]).length();
            let reach = Finger::ALL
                .iter()
                .map(|f| (p[f.keypoint(3)] - p[0]).length())
                .sum::<f32>()
                / 5.0;
            (pinch / palm, reach / palm)
        };
        let (cp, cr) = gaps(q);
        let (rp, rr) = gaps(&p);
        clip_pinch.push(cp);
        rig_pinch.push(rp);
        clip_reach.push(cr);
        rig_reach.push(rr);
    }
    let worst = angles.iter().copied().fold(0.0f32, f32::max);
    let median = crate::motion::clip::median(&mut angles).unwrap_or(0.0);
    Agreement {
        median_deg: median,
        worst_deg: worst,
        clip_pinch,
        rig_pinch,
        clip_reach,
        rig_reach,
    }
}

/// The clip's side a rig hand is driven by: its own side where the clip has it, else the
/// other (mirrored).
pub fn source_side(clip_hands: &[Hand], rig_hand: Hand) -> Option<Hand> {
    if clip_hands.contains(&rig_hand) {
        Some(rig_hand)
    } else {
        clip_hands.first().copied()
    }
}

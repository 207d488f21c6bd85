//! The 16-part skeleton of a skinned export: one joint per part, placed at the part's proximal
//! joint (the wrist for the palm) and oriented like the part's LCS, so that rotating a joint in
//! Blender bends the finger at its knuckle. Five unweighted leaf joints mark the fingertips, so
//! bones have tails. Joints carry MANO-style names (`wrist`, `thumb1`, ..., `pinky3`, tips
//! `thumb4`, ..., `pinky4`), so a skinned export imports again as a template.

use glam::Affine3A;

use crate::skeleton::topology::{BONES, part_bone, part_finger};
use crate::skeleton::{Finger, NUM_PARTS, Skeleton};
use crate::template::{PartWeights, Template};

/// A skeleton and per-vertex weights for a skinned glTF. The bind pose is the exported pose.
#[derive(Clone, Debug)]
pub struct ExportSkin {
    /// Joint names, MANO-style (see `joint_name`).
    pub names: Vec<String>,
    /// Parent of each joint (`None` for the root).
    pub parents: Vec<Option<usize>>,
    /// `world_from_joint` of each joint in the exported pose (rigid).
    pub world_from_joint: Vec<Affine3A>,
    /// Per render vertex, up to four joint indices.
    pub joints: Vec<[u16; 4]>,
    /// Per render vertex, the matching weights (summing to 1).
    pub weights: Vec<[f32; 4]>,
}

/// The MANO-style name of part `p`'s joint: `wrist` for the palm, else `<finger><level + 1>`.
pub fn joint_name(p: usize) -> String {
    match part_finger(p) {
        None => "wrist".into(),
        Some((f, level)) => format!("{}{}", f.name(), level + 1),
    }
}

/// The parent part of part `p` in the export hierarchy.
pub fn part_parent(p: usize) -> Option<usize> {
    match part_finger(p) {
        None => None,
        Some((_, 0)) => Some(0),
        Some(_) => Some(p - 1),
    }
}

/// Builds the export skin of `template` posed on `skeleton`, with the template's part weights
/// reduced to the four largest per vertex and renormalised.
pub fn skin_for(template: &Template, skeleton: &Skeleton) -> ExportSkin {
    let weights: Vec<PartWeights> = template
        .render_to_geometry
        .iter()
        .map(|&g| template.weights[g as usize])
        .collect();
    skin_from_weights(&weights, skeleton)
}

/// Builds an export skin for any mesh from its per-vertex part weights.
pub fn skin_from_weights(vertex_weights: &[PartWeights], skeleton: &Skeleton) -> ExportSkin {
    let (names, parents) = joint_hierarchy();
    let (joints, weights) = vertex_weights.iter().map(top4).unzip();
    ExportSkin {
        names,
        parents,
        world_from_joint: joint_transforms(skeleton),
        joints,
        weights,
    }
}

/// The export joints' names and parents: the 16 parts (`wrist`, `thumb1`, ..., MANO-style),
/// then the five fingertip leaves `thumb4`, ..., `pinky4`.
pub fn joint_hierarchy() -> (Vec<String>, Vec<Option<usize>>) {
    let mut names: Vec<String> = (0..NUM_PARTS).map(joint_name).collect();
    let mut parents: Vec<Option<usize>> = (0..NUM_PARTS).map(part_parent).collect();
    for f in Finger::ALL {
        names.push(format!("{}4", f.name()));
        parents.push(Some(3 + 3 * f.index()));
    }
    (names, parents)
}

/// Joint `k`'s transform in its parent's space (`parent_from_joint`), from every joint's
/// `world_from_joint`; the root's is its world transform.
pub fn parent_from_joint(world: &[Affine3A], parents: &[Option<usize>], k: usize) -> Affine3A {
    match parents[k] {
        Some(p) => world[p].inverse() * world[k],
        None => world[k],
    }
}

/// `world_from_joint` of the 21 export joints of `skeleton`: each part's LCS rotation at its
/// proximal keypoint (the wrist for the palm), then each distal part's rotation at its tip.
pub fn joint_transforms(skeleton: &Skeleton) -> Vec<Affine3A> {
    let mut world_from_joint: Vec<Affine3A> = (0..NUM_PARTS)
        .map(|p| {
            let lcs = skeleton.world_from_lcs(p);
            let proximal = if p == 0 { 0 } else { BONES[part_bone(p)].0 };
            Affine3A::from_mat3_translation(lcs.matrix3.into(), skeleton.keypoints()[proximal])
        })
        .collect();
    for f in Finger::ALL {
        let lcs = skeleton.world_from_lcs(3 + 3 * f.index());
        world_from_joint.push(Affine3A::from_mat3_translation(
            lcs.matrix3.into(),
            skeleton.keypoints()[f.keypoint(3)],
        ));
    }
    world_from_joint
}

/// The keypoint at each export joint (the joint's origin), in [`joint_hierarchy`] order.
pub fn joint_keypoints() -> [usize; NUM_PARTS + 5] {
    let mut k = [0; NUM_PARTS + 5];
    for (p, slot) in k.iter_mut().enumerate().take(NUM_PARTS).skip(1) {
        *slot = BONES[part_bone(p)].0;
    }
    for f in Finger::ALL {
        k[NUM_PARTS + f.index()] = f.keypoint(3);
    }
    k
}

/// The four largest weights and their parts, renormalised so that they sum to 1 in f32 (the
/// largest absorbs the rounding). Unused slots are joint 0 with weight 0.
pub fn top4(w: &[f32; NUM_PARTS]) -> ([u16; 4], [f32; 4]) {
    let mut order: Vec<usize> = (0..NUM_PARTS).collect();
    order.sort_by(|&a, &b| w[b].total_cmp(&w[a]));
    let mut joints = [0u16; 4];
    let mut weights = [0.0f32; 4];
    for k in 0..4 {
        if w[order[k]] > 0.0 {
            joints[k] = order[k] as u16;
            weights[k] = w[order[k]];
        }
    }
    let sum: f32 = weights.iter().sum();
    if sum <= 0.0 {
        return ([0; 4], [1.0, 0.0, 0.0, 0.0]);
    }
    weights.iter_mut().for_each(|v| *v /= sum);
    weights[0] = 1.0 - weights[1..].iter().sum::<f32>();
    (joints, weights)
}

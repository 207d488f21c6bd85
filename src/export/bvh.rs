//! BVH (Biovision hierarchy) motion of the 21-keypoint skeleton, for motion-capture tools.
//!
//! Conventions, exactly:
//! - Joints are the 21 keypoints, named as in [`KEYPOINT_NAMES`], each a child of the keypoint
//!   its bone starts at (the wrist is the root); each fingertip joint ends in an `End Site` a
//!   quarter of its bone's length further on.
//! - The rest pose (all rotations zero) is the `bind` skeleton given to [`encode`], usually the
//!   template's rest pose with the clip's bone lengths; `OFFSET`s are its keypoints' offsets
//!   from their parents, in metres, in the clip's own axes (no axis change). The root's
//!   `OFFSET` is its rest position.
//! - Rotations are Euler angles in degrees, channel order `Zrotation Xrotation Yrotation`
//!   (the rotation matrix is `Rz · Rx · Ry`), each joint's relative to its parent's. A joint's
//!   rotation is that of the hand part its bone starts (the palm at the wrist), relative to the
//!   part's rest frame, so it carries the bone's twist as PHRIT's local frames define it.
//! - The root and the five joints that start the fingers (`thumb_cmc`, `index_mcp`, ...) also
//!   carry `Xposition Yposition Zposition` (the root's absolute, the others' in the wrist's
//!   rotated frame), because the palm is not rigid: its five palmar bones move apart and
//!   together. With them every keypoint is exact, not only the bone directions.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::Path;

use glam::{EulerRot, Mat3, Quat, Vec3};

use super::{AtomicFile, ExportError};
use crate::skeleton::Skeleton;
use crate::skeleton::topology::{BONES, KEYPOINT_NAMES, NUM_KEYPOINTS};

/// The parent keypoint of each keypoint (`None` for the wrist).
pub fn parent(j: usize) -> Option<usize> {
    BONES.iter().find(|&&(_, c)| c == j).map(|&(p, _)| p)
}

/// Whether keypoint `j` carries position channels: the root and the joints that start the
/// fingers (the children of the wrist).
pub fn has_position(j: usize) -> bool {
    j == 0 || parent(j) == Some(0)
}

/// Keypoints in the file's order (depth first, children in keypoint order).
pub fn file_order() -> Vec<usize> {
    fn visit(j: usize, out: &mut Vec<usize>) {
        out.push(j);
        for c in 0..NUM_KEYPOINTS {
            if parent(c) == Some(j) {
                visit(c, out);
            }
        }
    }
    let mut out = Vec::with_capacity(NUM_KEYPOINTS);
    visit(0, &mut out);
    out
}

/// The world rotation of every keypoint's joint in `s`, in keypoint order: the rotation of
/// the part whose bone starts there (the palm at the wrist), or of the distal part at a tip.
fn joint_rotations(s: &Skeleton) -> [Mat3; NUM_KEYPOINTS] {
    let world = super::skin::joint_transforms(s);
    let mut out = [Mat3::IDENTITY; NUM_KEYPOINTS];
    for (k, &j) in super::skin::joint_keypoints().iter().enumerate() {
        out[j] = Mat3::from(world[k].matrix3);
    }
    out
}

/// Every frame's channel values in file order: per joint, the positions (metres) if it has
/// them, then `Z X Y` rotations (degrees).
pub fn channel_rows(bind: &Skeleton, frames: &[Skeleton]) -> Vec<Vec<f32>> {
    let order = file_order();
    let rest = joint_rotations(bind);
    frames
        .iter()
        .map(|s| {
            let p = s.keypoints();
            // World rotation from the rest pose to this frame, per joint.
            let now = joint_rotations(s);
            let g: Vec<Quat> = (0..NUM_KEYPOINTS)
                .map(|j| Quat::from_mat3(&(now[j] * rest[j].transpose())).normalize())
                .collect();
            let mut row = Vec::with_capacity(6 * 6 + 3 * 15);
            for &j in &order {
                let local = match parent(j) {
                    Some(q) => g[q].inverse() * g[j],
                    None => g[j],
                };
                if has_position(j) {
                    let t = match parent(j) {
                        Some(q) => g[q].inverse() * (p[j] - p[q]),
                        None => p[j],
                    };
                    row.extend(t.to_array());
                }
                let (z, x, y) = local.normalize().to_euler(EulerRot::ZXY);
                row.extend([z.to_degrees(), x.to_degrees(), y.to_degrees()]);
            }
            row
        })
        .collect()
}

/// A joint of a BVH hierarchy, for [`encode_hierarchy`].
#[derive(Clone, Debug, PartialEq)]
pub struct BvhJoint {
    /// The joint's name.
    pub name: String,
    /// Its parent's index in the joint list (`None` for the root, which must come first).
    pub parent: Option<usize>,
    /// Its rest offset from the parent (the root's: its rest position).
    pub offset: Vec3,
    /// Whether it carries `Xposition Yposition Zposition` before its rotations.
    pub positions: bool,
    /// The offset of its `End Site`, for a joint without children.
    pub end_site: Option<Vec3>,
}

/// The BVH text of a hierarchy: `joints` in depth-first file order (each parent before its
/// children), `rows` the channel values of each frame in that order (positions first where
/// a joint has them, then `Zrotation Xrotation Yrotation` in degrees).
pub fn encode_hierarchy(joints: &[BvhJoint], rows: &[Vec<f32>], frame_time: f32) -> String {
    let mut out = String::from("HIERARCHY\n");
    fn joint(out: &mut String, joints: &[BvhJoint], j: usize, depth: usize) {
        let pad = "\t".repeat(depth);
        let kind = if depth == 0 { "ROOT" } else { "JOINT" };
        let o = joints[j].offset;
        let _ = writeln!(out, "{pad}{kind} {}\n{pad}{{", joints[j].name);
        let _ = writeln!(out, "{pad}\tOFFSET {:.6} {:.6} {:.6}", o.x, o.y, o.z);
        if joints[j].positions {
            let _ = writeln!(
                out,
                "{pad}\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"
            );
        } else {
            let _ = writeln!(out, "{pad}\tCHANNELS 3 Zrotation Xrotation Yrotation");
        }
        let children: Vec<usize> = (0..joints.len())
            .filter(|&c| joints[c].parent == Some(j))
            .collect();
        for &c in &children {
            joint(out, joints, c, depth + 1);
        }
        if children.is_empty()
            && let Some(t) = joints[j].end_site
        {
            let _ = writeln!(
                out,
                "{pad}\tEnd Site\n{pad}\t{{\n{pad}\t\tOFFSET {:.6} {:.6} {:.6}\n{pad}\t}}",
                t.x, t.y, t.z
            );
        }
        let _ = writeln!(out, "{pad}}}");
    }
    if !joints.is_empty() {
        joint(&mut out, joints, 0, 0);
    }
    let _ = writeln!(
        out,
        "MOTION\nFrames: {}\nFrame Time: {:.7}",
        rows.len(),
        frame_time
    );
    for row in rows {
        let line: Vec<String> = row.iter().map(|v| format!("{v:.6}")).collect();
        out.push_str(&line.join(" "));
        out.push('\n');
    }
    out
}

/// The BVH text of `frames`, with `bind` as the rest pose and `frame_time` seconds a frame.
pub fn encode(bind: &Skeleton, frames: &[Skeleton], frame_time: f32) -> String {
    let rest = bind.keypoints();
    let order = file_order();
    let index_of = |j: usize| order.iter().position(|&k| k == j);
    let joints: Vec<BvhJoint> = order
        .iter()
        .map(|&j| {
            let offset = match parent(j) {
                Some(q) => rest[j] - rest[q],
                None => rest[j],
            };
            let leaf = (0..NUM_KEYPOINTS).all(|c| parent(c) != Some(j));
            BvhJoint {
                name: KEYPOINT_NAMES[j].to_string(),
                parent: parent(j).and_then(index_of),
                offset,
                positions: has_position(j),
                end_site: leaf.then_some(offset * 0.25),
            }
        })
        .collect();
    encode_hierarchy(&joints, &channel_rows(bind, frames), frame_time)
}

/// Writes BVH `text` to `path` atomically.
pub fn write_text(path: &Path, text: &str) -> Result<(), ExportError> {
    let io = super::cannot_write(path);
    let mut file = AtomicFile::create(path).map_err(&io)?;
    file.write_all(text.as_bytes()).map_err(&io)?;
    file.commit().map_err(&io)
}

/// Writes [`encode`]'s text to `path` atomically.
pub fn write(
    path: &Path,
    bind: &Skeleton,
    frames: &[Skeleton],
    frame_time: f32,
) -> Result<(), ExportError> {
    if frames.is_empty() {
        return Err(ExportError::BadMesh("a BVH clip needs frames".into()));
    }
    if !(frame_time.is_finite() && frame_time > 0.0) {
        return Err(ExportError::BadMesh(format!(
            "the frame time must be positive, not {frame_time}"
        )));
    }
    write_text(path, &encode(bind, frames, frame_time))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Template;
    use crate::skeleton::kinematics::NamedPose;

    /// Forward kinematics of one channel row, as a BVH reader does it.
    fn forward(rest: &[Vec3; NUM_KEYPOINTS], row: &[f32]) -> [Vec3; NUM_KEYPOINTS] {
        let mut world_rot = [Quat::IDENTITY; NUM_KEYPOINTS];
        let mut pos = [Vec3::ZERO; NUM_KEYPOINTS];
        let mut at = 0;
        for j in file_order() {
            let mut t = match parent(j) {
                Some(q) => rest[j] - rest[q],
                None => rest[j],
            };
            if has_position(j) {
                t = Vec3::new(row[at], row[at + 1], row[at + 2]);
                at += 3;
            }
            let (z, x, y) = (row[at], row[at + 1], row[at + 2]);
            at += 3;
            let local = Quat::from_euler(
                EulerRot::ZXY,
                z.to_radians(),
                x.to_radians(),
                y.to_radians(),
            );
            match parent(j) {
                Some(q) => {
                    pos[j] = pos[q] + world_rot[q] * t;
                    world_rot[j] = world_rot[q] * local;
                }
                None => {
                    pos[j] = t;
                    world_rot[j] = local;
                }
            }
        }
        pos
    }

    #[test]
    fn euler_order_is_z_then_x_then_y() {
        let q =
            Quat::from_rotation_z(0.3) * Quat::from_rotation_x(-0.5) * Quat::from_rotation_y(1.1);
        let (z, x, y) = q.to_euler(EulerRot::ZXY);
        assert!((z - 0.3).abs() < 1e-5 && (x + 0.5).abs() < 1e-5 && (y - 1.1).abs() < 1e-5);
    }

    #[test]
    fn channels_reproduce_every_keypoint_for_both_hands() {
        let t = Template::bundled().expect("bundled template");
        for hand in [crate::Hand::Right, crate::Hand::Left] {
            let mirror = |s: &Skeleton| {
                Skeleton::new(s.keypoints().map(|p| hand.mirror_point(p)), hand).expect("skeleton")
            };
            let bind = mirror(&t.rest);
            let frames: Vec<Skeleton> = [NamedPose::Fist, NamedPose::Spread, NamedPose::Ok]
                .iter()
                .map(|p| mirror(&p.skeleton(&t.rest).expect("preset")))
                .collect();
            let rest = bind.keypoints();
            for (s, row) in frames.iter().zip(channel_rows(&bind, &frames)) {
                let got = forward(rest, &row);
                for (j, (a, b)) in got.iter().zip(s.keypoints()).enumerate() {
                    assert!(
                        (*a - b).length() < 1e-5,
                        "{hand} keypoint {j}: {a} from the channels, {b} in the pose"
                    );
                }
            }
        }
    }

    #[test]
    fn the_file_has_21_joints_and_one_row_per_frame() {
        let t = Template::bundled().expect("bundled template");
        let text = encode(&t.rest, &[t.rest.clone(), t.rest.clone()], 1.0 / 30.0);
        assert_eq!(
            text.matches("JOINT ").count() + text.matches("ROOT ").count(),
            21
        );
        assert_eq!(text.matches("End Site").count(), 5);
        let motion = text.split("MOTION\n").nth(1).expect("motion");
        let rows: Vec<&str> = motion.lines().skip(2).collect();
        assert_eq!(rows.len(), 2);
        assert_eq!(rows[0].split(' ').count(), 6 * 6 + 3 * 15);
    }
}

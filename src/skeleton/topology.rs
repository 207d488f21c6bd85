//! The fixed structure of a hand skeleton: 21 keypoints (mediapipe order), 20 bones and the
//! 16 parts, with their names and index arithmetic.

/// Number of keypoints in a skeleton.
pub const NUM_KEYPOINTS: usize = 21;
/// Number of bones: 5 palmar (metacarpal) bones and 3 finger bones per finger.
pub const NUM_BONES: usize = 20;
/// Number of rigid parts: the palm and the 15 finger bones.
pub const NUM_PARTS: usize = 16;
/// Keypoint index of the wrist.
pub const WRIST: usize = 0;

/// Keypoint names in mediapipe order.
pub const KEYPOINT_NAMES: [&str; NUM_KEYPOINTS] = [
    "wrist",
    "thumb_cmc",
    "thumb_mcp",
    "thumb_ip",
    "thumb_tip",
    "index_mcp",
    "index_pip",
    "index_dip",
    "index_tip",
    "middle_mcp",
    "middle_pip",
    "middle_dip",
    "middle_tip",
    "ring_mcp",
    "ring_pip",
    "ring_dip",
    "ring_tip",
    "pinky_mcp",
    "pinky_pip",
    "pinky_dip",
    "pinky_tip",
];

/// Part names: the palm, then three bones per finger, thumb first, proximal to distal.
pub const PART_NAMES: [&str; NUM_PARTS] = [
    "palm", "thumb0", "thumb1", "thumb2", "index0", "index1", "index2", "middle0", "middle1",
    "middle2", "ring0", "ring1", "ring2", "pinky0", "pinky1", "pinky2",
];

/// The five digits, thumb first.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Finger {
    /// The thumb (keypoints 1-4).
    Thumb,
    /// The index finger (5-8).
    Index,
    /// The middle finger (9-12).
    Middle,
    /// The ring finger (13-16).
    Ring,
    /// The little finger (17-20).
    Pinky,
}

impl Finger {
    /// All fingers, thumb first.
    pub const ALL: [Finger; 5] = [
        Finger::Thumb,
        Finger::Index,
        Finger::Middle,
        Finger::Ring,
        Finger::Pinky,
    ];

    /// 0 for the thumb up to 4 for the pinky.
    pub fn index(self) -> usize {
        self as usize
    }

    /// Lower-case name.
    pub fn name(self) -> &'static str {
        ["thumb", "index", "middle", "ring", "pinky"][self.index()]
    }

    /// Keypoint index of the finger's `joint`-th point: 0 is the joint at the distal end of
    /// the palmar bone (CMC for the thumb, MCP otherwise), 3 is the tip.
    pub fn keypoint(self, joint: usize) -> usize {
        1 + 4 * self.index() + joint
    }
}

/// Bone `b` runs from keypoint `BONES[b].0` (parent) to `BONES[b].1` (child).
/// Bones 0-4 are the palmar bones (thumb..pinky); bone `5 + 3 f + l` is level `l` of finger `f`.
pub const BONES: [(usize, usize); NUM_BONES] = [
    (0, 1),
    (0, 5),
    (0, 9),
    (0, 13),
    (0, 17),
    (1, 2),
    (2, 3),
    (3, 4),
    (5, 6),
    (6, 7),
    (7, 8),
    (9, 10),
    (10, 11),
    (11, 12),
    (13, 14),
    (14, 15),
    (15, 16),
    (17, 18),
    (18, 19),
    (19, 20),
];

/// Index of the palmar bone of finger `f`.
pub fn palmar_bone(f: Finger) -> usize {
    f.index()
}

/// Index of the bone at `level` (0..3) of finger `f`.
pub fn finger_bone(f: Finger, level: usize) -> usize {
    5 + 3 * f.index() + level
}

/// The bone whose frame and origin define part `p`: the middle palmar bone for the palm,
/// otherwise the part's own finger bone.
pub fn part_bone(p: usize) -> usize {
    if p == 0 {
        palmar_bone(Finger::Middle)
    } else {
        p + 4
    }
}

/// The part a bone belongs to: 0 (the palm) for the five palmar bones, `b - 4` otherwise.
pub fn bone_part(b: usize) -> usize {
    if b < 5 { 0 } else { b - 4 }
}

/// Human-readable bone name such as `"index1"` or `"palmar_thumb"`.
pub fn bone_name(b: usize) -> String {
    if b < 5 {
        format!("palmar_{}", Finger::ALL[b].name())
    } else {
        PART_NAMES[b - 4].to_string()
    }
}

/// Finger and level of part `p` (1..16); `None` for the palm.
pub fn part_finger(p: usize) -> Option<(Finger, usize)> {
    (1..NUM_PARTS)
        .contains(&p)
        .then(|| (Finger::ALL[(p - 1) / 3], (p - 1) % 3))
}

/// Length of part `p`'s local pose θ_p: 17 for the palm, 4 for level-0 and level-1 finger
/// bones, 2 for level-2 bones.
pub fn theta_dim(p: usize) -> usize {
    match part_finger(p) {
        None => 17,
        Some((_, 2)) => 2,
        Some(_) => 4,
    }
}

//! Which of a rig's nodes are the hand's bones: found from the VRM humanoid table, from the
//! naming conventions people use (see [`crate::template::names`]: Mixamo, Unreal, Rigify,
//! WebXR, glTF/VRM humanoid names, numbered names whose first finger bones may be metacarpals),
//! from the hierarchy where names say nothing, or read from a map file.
//!
//! A map file (`--map`) is JSON: per side, the wrist and each finger's three bones, proximal
//! first (the thumb's first bone is the one that starts at the CMC joint), with an optional
//! fourth entry naming the fingertip's node:
//!
//! ```json
//! {"right": {"wrist": "hand_r", "thumb": ["thumb_01_r", "thumb_02_r", "thumb_03_r"],
//!            "index": ["index_01_r", "index_02_r", "index_03_r"], "middle": [...],
//!            "ring": [...], "pinky": [...]}}
//! ```

use std::collections::BTreeMap;

use glam::Vec3;
use serde::{Deserialize, Serialize};

use super::RetargetError;
use super::rig::{Rig, VrmVersion};
use crate::hand::Hand;
use crate::skeleton::Finger;
use crate::template::names::{self, JointRole};

/// One hand's bones in a rig.
#[derive(Clone, Debug, PartialEq)]
pub struct HandBones {
    /// Which hand.
    pub hand: Hand,
    /// The wrist's node (the hand bone).
    pub wrist: usize,
    /// Per finger (thumb first), its three bones' nodes, proximal first.
    pub fingers: [[usize; 3]; 5],
    /// Per finger, a node at the fingertip, where the rig has one.
    pub tips: [Option<usize>; 5],
}

/// The hands found in a rig, and how.
#[derive(Clone, Debug, PartialEq)]
pub struct BoneMap {
    /// The hands, right first.
    pub hands: Vec<HandBones>,
    /// How they were found: `VRM 1.0 humanoid`, `names (Mixamo)`, `hierarchy`, `map file`...
    pub found_by: String,
}

impl BoneMap {
    /// The bones of `hand`, if the rig has that hand.
    pub fn hand(&self, hand: Hand) -> Option<&HandBones> {
        self.hands.iter().find(|h| h.hand == hand)
    }

    /// The map as a map file's JSON (node names), for showing and editing.
    pub fn to_file(&self, rig: &Rig) -> MapFile {
        let side = |h: &HandBones| {
            let name = |n: usize| rig.nodes[n].name.clone();
            let finger = |f: usize| {
                let mut v: Vec<String> = h.fingers[f].iter().map(|&n| name(n)).collect();
                v.extend(h.tips[f].map(name));
                v
            };
            HandEntry {
                wrist: name(h.wrist),
                thumb: finger(0),
                index: finger(1),
                middle: finger(2),
                ring: finger(3),
                pinky: finger(4),
            }
        };
        MapFile {
            right: self.hand(Hand::Right).map(side),
            left: self.hand(Hand::Left).map(side),
        }
    }
}

/// A map file: per side, node names.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MapFile {
    /// The right hand's bones.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub right: Option<HandEntry>,
    /// The left hand's bones.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub left: Option<HandEntry>,
}

/// One hand of a map file.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HandEntry {
    /// The wrist (hand) bone.
    pub wrist: String,
    /// The thumb's bones (3, or 4 with a tip node).
    pub thumb: Vec<String>,
    /// The index finger's bones.
    pub index: Vec<String>,
    /// The middle finger's bones.
    pub middle: Vec<String>,
    /// The ring finger's bones.
    pub ring: Vec<String>,
    /// The little finger's bones.
    pub pinky: Vec<String>,
}

/// Reads a map file's text against `rig`; `name` labels errors.
pub fn from_map_file(rig: &Rig, text: &str, name: &str) -> Result<BoneMap, RetargetError> {
    let file: MapFile = serde_json::from_str(text)
        .map_err(|e| RetargetError::invalid(name, format!("not a bone map: {e}")))?;
    let mut hands = Vec::new();
    for (hand, entry) in [(Hand::Right, &file.right), (Hand::Left, &file.left)] {
        let Some(e) = entry else { continue };
        let node = |n: &str| {
            rig.node_named(n).ok_or_else(|| {
                RetargetError::invalid(
                    name,
                    format!(
                        "{hand} hand: {} has no node named {n:?} (or several)",
                        rig.name
                    ),
                )
            })
        };
        let mut fingers = [[0usize; 3]; 5];
        let mut tips = [None; 5];
        for (f, list) in [&e.thumb, &e.index, &e.middle, &e.ring, &e.pinky]
            .into_iter()
            .enumerate()
        {
            if !(3..=4).contains(&list.len()) {
                return Err(RetargetError::invalid(
                    name,
                    format!(
                        "{hand} {}: give 3 bones (and optionally a tip node), not {}",
                        Finger::ALL[f].name(),
                        list.len()
                    ),
                ));
            }
            for (k, n) in list.iter().take(3).enumerate() {
                fingers[f][k] = node(n)?;
            }
            tips[f] = list.get(3).map(|n| node(n)).transpose()?;
        }
        hands.push(HandBones {
            hand,
            wrist: node(&e.wrist)?,
            fingers,
            tips,
        });
    }
    if hands.is_empty() {
        return Err(RetargetError::invalid(
            name,
            "the map names no hand (give \"right\" and/or \"left\")",
        ));
    }
    Ok(BoneMap {
        hands,
        found_by: "map file".into(),
    })
}

/// Finds the rig's hands: the VRM humanoid table, else the bones' names, else the hierarchy.
pub fn find(rig: &Rig) -> Result<BoneMap, RetargetError> {
    if let Some(map) = from_humanoid(rig) {
        return Ok(map);
    }
    if let Some(map) = from_names(rig) {
        return Ok(map);
    }
    if let Some(map) = from_hierarchy(rig) {
        return Ok(map);
    }
    Err(RetargetError::NoFingers {
        rig: rig.name.clone(),
        detail: no_fingers_detail(rig),
    })
}

fn no_fingers_detail(rig: &Rig) -> String {
    let hands: Vec<&str> = rig
        .nodes
        .iter()
        .filter(|n| names::classify(&n.name).is_some_and(|(r, _)| r == JointRole::Wrist))
        .map(|n| n.name.as_str())
        .collect();
    if let Some(h) = &rig.humanoid
        && (h.bones.contains_key("leftHand") || h.bones.contains_key("rightHand"))
    {
        return "its VRM humanoid has hand bones but no finger bones".into();
    }
    if hands.is_empty() {
        format!(
            "no node of its {} is named like a hand or finger bone, and none has five finger \
             chains below it; name the bones with --map MAP.json",
            rig.nodes.len()
        )
    } else {
        format!(
            "it has hand bones ({}) but no finger bones below them; name them with --map MAP.json",
            hands.join(", ")
        )
    }
}

const VRM_FINGERS: [&str; 5] = ["Thumb", "Index", "Middle", "Ring", "Little"];

fn from_humanoid(rig: &Rig) -> Option<BoneMap> {
    let h = rig.humanoid.as_ref()?;
    let mut hands = Vec::new();
    for (hand, side) in [(Hand::Right, "right"), (Hand::Left, "left")] {
        let get = |b: &str| h.bones.get(&format!("{side}{b}")).copied();
        let Some(wrist) = get("Hand") else { continue };
        let mut fingers = [[0usize; 3]; 5];
        let mut ok = true;
        for (f, finger) in VRM_FINGERS.iter().enumerate() {
            let levels: [&str; 3] = match (f, h.version) {
                (0, VrmVersion::V1) => ["Metacarpal", "Proximal", "Distal"],
                _ => ["Proximal", "Intermediate", "Distal"],
            };
            for (k, level) in levels.iter().enumerate() {
                match get(&format!("{finger}{level}")) {
                    Some(n) => fingers[f][k] = n,
                    None => ok = false,
                }
            }
        }
        if ok {
            let tips = fingers.map(|chain| only_child(rig, chain[2]));
            hands.push(HandBones {
                hand,
                wrist,
                fingers,
                tips,
            });
        }
    }
    (!hands.is_empty()).then(|| BoneMap {
        hands,
        found_by: match h.version {
            VrmVersion::V0 => "VRM 0.x humanoid".into(),
            VrmVersion::V1 => "VRM 1.0 humanoid".into(),
        },
    })
}

/// A node's only child, where it has exactly one (a fingertip's end node).
fn only_child(rig: &Rig, n: usize) -> Option<usize> {
    let c = rig.children(n);
    (c.len() == 1).then(|| c[0])
}

/// How much a node's name marks it as the one to drive: Rigify's deform bones first, its
/// mechanism and original copies last.
fn name_rank(name: &str) -> u8 {
    let n = name.to_ascii_lowercase();
    if n.starts_with("def") {
        0
    } else if n.starts_with("org") || n.starts_with("mch") || n.contains("ik") {
        2
    } else {
        1
    }
}

fn convention(rig: &Rig, hand: &HandBones) -> &'static str {
    let n = &rig.nodes[hand.fingers[1][0]].name;
    let lower = n.to_ascii_lowercase();
    if lower.starts_with("mixamorig") {
        "Mixamo"
    } else if lower.contains("_01_") || lower.ends_with("_01") {
        "Unreal"
    } else if lower.contains(".01.") || lower.starts_with("def-") || lower.starts_with("f_") {
        "Rigify"
    } else if lower.contains("phalanx") {
        "WebXR"
    } else if lower.contains("proximal") {
        "humanoid"
    } else {
        "generic"
    }
}

fn from_names(rig: &Rig) -> Option<BoneMap> {
    let world = rig.rest_world();
    let at = |n: usize| world[n].transform_point3(Vec3::ZERO);
    let classified: Vec<(usize, JointRole, Option<bool>, String)> = rig
        .nodes
        .iter()
        .enumerate()
        .filter_map(|(i, n)| {
            let (role, side) = names::classify(&n.name)?;
            let (norm, _) = names::normalize(&n.name);
            (norm != "root").then(|| (i, role, side.map(|s| s == Hand::Right), norm))
        })
        .collect();
    // VRM 0.x humanoid names: the thumb's Proximal, Intermediate, Distal start at the CMC.
    let vrm0 = |right: Option<bool>| {
        classified
            .iter()
            .any(|(_, _, s, norm)| *s == right && norm == "thumb_intermediate")
    };
    // (side, role) -> the best-ranked node; a name without a side is either side's.
    let mut found: BTreeMap<(Option<bool>, String), (u8, usize)> = BTreeMap::new();
    for (i, role, right, norm) in &classified {
        let role = if norm == "thumb_proximal" && vrm0(*right) {
            JointRole::Joint(Finger::Thumb, 0)
        } else {
            *role
        };
        let key = (*right, format!("{role:?}"));
        let rank = name_rank(&rig.nodes[*i].name);
        match found.get(&key) {
            Some(&(r, _)) if r <= rank => {}
            _ => {
                found.insert(key, (rank, *i));
            }
        }
    }
    let mut hands = Vec::new();
    for hand in [Hand::Right, Hand::Left] {
        let right = Some(hand == Hand::Right);
        let get = |role: JointRole| {
            found
                .get(&(right, format!("{role:?}")))
                .or_else(|| found.get(&(None, format!("{role:?}"))))
                .map(|&(_, n)| n)
        };
        let mut fingers = [[0usize; 3]; 5];
        let mut ok = true;
        for f in Finger::ALL {
            for (k, slot) in fingers[f.index()].iter_mut().enumerate() {
                match get(JointRole::Joint(f, k)) {
                    Some(n) => *slot = n,
                    None => ok = false,
                }
            }
        }
        if !ok {
            continue;
        }
        // The wrist: the hand-named node (above the fingers where the hierarchy is a tree of
        // bones; a flat one, as WebXR's, keeps them side by side), else their common ancestor.
        let first = fingers.map(|c| c[0]);
        let wrist = match get(JointRole::Wrist) {
            Some(w) => w,
            None => common_ancestor(rig, &first)?,
        };
        let mut tips: [Option<usize>; 5] = std::array::from_fn(|f| {
            get(JointRole::Tip(Finger::ALL[f])).or_else(|| only_child(rig, fingers[f][2]))
        });
        // Numbered names (`Index1` … `Index4`) mean phalanges one to three and the tip in
        // Mixamo's rigs, but the metacarpal and phalanges one to three in others (Quaternius'):
        // where the first sits by the wrist, it is the metacarpal, and each bone moves up one.
        for f in 1..5 {
            if let Some(t) = tips[f] {
                let chain = [fingers[f][0], fingers[f][1], fingers[f][2], t];
                if starts_with_metacarpal(&at, wrist, &chain) {
                    fingers[f] = [chain[1], chain[2], chain[3]];
                    tips[f] = only_child(rig, chain[3]);
                }
            }
        }
        hands.push(HandBones {
            hand,
            wrist,
            fingers,
            tips,
        });
    }
    // Names without a side serve one hand only: keep the side its geometry says.
    if hands.len() == 2 && hands[0].fingers == hands[1].fingers {
        let mut h = hands.remove(0);
        h.hand = chirality(rig, &h).unwrap_or(Hand::Right);
        hands = vec![h];
    }
    let label = hands.first().map(|h| convention(rig, h))?;
    Some(BoneMap {
        hands,
        found_by: format!("names ({label})"),
    })
}

fn common_ancestor(rig: &Rig, nodes: &[usize]) -> Option<usize> {
    let first = rig.path_to(*nodes.first()?);
    let mut depth = first.len();
    for &n in &nodes[1..] {
        let p = rig.path_to(n);
        depth = depth.min(first.iter().zip(&p).take_while(|(a, b)| a == b).count());
    }
    depth.checked_sub(1).map(|d| first[d])
}

/// Which hand the bones' rest positions form: the fingers' rest curl says which side is the
/// palm, and a right hand's thumb is on the side `finger direction × palm-ward` points to.
/// `None` when the fingers are straight or the palm degenerate.
pub fn chirality(rig: &Rig, h: &HandBones) -> Option<Hand> {
    let world = rig.rest_world();
    let at = |n: usize| world[n].transform_point3(Vec3::ZERO);
    let w = at(h.wrist);
    let along = (at(h.fingers[2][0]) - w).try_normalize()?;
    // Palm-ward: where the fingers bend to, from the first bone to the second.
    let mut palmward = Vec3::ZERO;
    for chain in &h.fingers[1..] {
        let (a, b, c) = (at(chain[0]), at(chain[1]), at(chain[2]));
        let (d1, d2) = ((b - a).normalize_or_zero(), (c - b).normalize_or_zero());
        palmward += d2 - d1 * d1.dot(d2);
    }
    let palmward = (palmward - along * along.dot(palmward)).try_normalize()?;
    let thumb = at(h.fingers[0][1]) - at(h.fingers[2][0]);
    let side = along.cross(palmward).dot(thumb);
    (side.abs() > 1e-9).then_some(if side > 0.0 { Hand::Right } else { Hand::Left })
}

/// The chain of single children from `n` down (n first), to a leaf or a branching node.
fn chain(rig: &Rig, n: usize) -> Vec<usize> {
    let mut out = vec![n];
    let mut at = n;
    loop {
        let c = rig.children(at);
        if c.len() != 1 || out.len() > 8 {
            break;
        }
        at = c[0];
        out.push(at);
    }
    out
}

/// How near the wrist (as a fraction of the finger chain's length) a chain's first node sits
/// when it is a metacarpal: a finger's first phalanx starts at the knuckle, about a palm's
/// length away.
const METACARPAL_NEAR_WRIST: f32 = 0.35;

/// Whether a finger's chain of nodes (four or more, from its first bone) starts with a
/// metacarpal: its first node closer to `wrist` than [`METACARPAL_NEAR_WRIST`] of the chain's
/// length (`at`: a node's rest position).
fn starts_with_metacarpal(at: &dyn Fn(usize) -> Vec3, wrist: usize, chain: &[usize]) -> bool {
    let length: f32 = chain
        .windows(2)
        .map(|p| (at(p[1]) - at(p[0])).length())
        .sum();
    chain.len() >= 4 && (at(chain[0]) - at(wrist)).length() < METACARPAL_NEAR_WRIST * length
}

/// Fingers by hierarchy: a node with exactly five chains of three or more single-child nodes
/// starting at its children or grandchildren. A chain that starts with a metacarpal
/// ([`starts_with_metacarpal`]) skips it; a fourth node after the three bones is the
/// fingertip.
fn from_hierarchy(rig: &Rig) -> Option<BoneMap> {
    let world = rig.rest_world();
    let at = |n: usize| world[n].transform_point3(Vec3::ZERO);
    let mut hands = Vec::new();
    for w in 0..rig.nodes.len() {
        let mut starts = Vec::new();
        for c in rig.children(w) {
            if chain(rig, c).len() >= 3 {
                starts.push(c);
            } else if rig.children(c).len() > 1 {
                starts.extend(
                    rig.children(c)
                        .into_iter()
                        .filter(|&g| chain(rig, g).len() >= 3),
                );
            }
        }
        if starts.len() != 5 {
            continue;
        }
        let wp = at(w);
        let chains: Vec<Vec<usize>> = starts
            .iter()
            .map(|&c| {
                let mut ch = chain(rig, c);
                if starts_with_metacarpal(&at, w, &ch) {
                    ch.remove(0);
                }
                ch
            })
            .collect();
        // The thumb's first bone points furthest from the others' mean direction.
        let dirs: Vec<Vec3> = chains
            .iter()
            .map(|c| (at(c[1]) - wp).normalize_or_zero())
            .collect();
        let mean = dirs.iter().copied().sum::<Vec3>().normalize_or_zero();
        let thumb = (0..5).min_by(|&a, &b| dirs[a].dot(mean).total_cmp(&dirs[b].dot(mean)))?;
        let thumb_at = at(chains[thumb][0]);
        let mut rest: Vec<usize> = (0..5).filter(|&k| k != thumb).collect();
        rest.sort_by(|&a, &b| {
            (at(chains[a][0]) - thumb_at)
                .length()
                .total_cmp(&(at(chains[b][0]) - thumb_at).length())
        });
        let order = [thumb, rest[0], rest[1], rest[2], rest[3]];
        if order.iter().any(|&k| chains[k].len() < 3) {
            continue;
        }
        let fingers = order.map(|k| [chains[k][0], chains[k][1], chains[k][2]]);
        let tips = order.map(|k| chains[k].get(3).copied());
        let mut h = HandBones {
            hand: Hand::Right,
            wrist: w,
            fingers,
            tips,
        };
        h.hand = chirality(rig, &h)?;
        hands.push(h);
    }
    hands.sort_by_key(|h| h.hand == Hand::Left);
    hands.dedup_by_key(|h| h.hand);
    (!hands.is_empty()).then(|| BoneMap {
        hands,
        found_by: "hierarchy".into(),
    })
}

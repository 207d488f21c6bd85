//! Retargeting a keypoint clip onto a character's own rigged hand: the rig's hand bones found
//! by the conventions people name them with ([`map`]), each finger bone's local rotation per
//! frame so that the rig's bone directions follow the clip's, honouring the rig's bind pose,
//! bone axes and lengths ([`solve`]), and the character's file written back with the
//! animation added, or BVH with its bone names ([`mod@write`]). See docs/retarget.md.

pub mod map;
pub mod rig;
pub mod solve;
pub mod write;

use crate::animate::Clip;
use crate::hand::Hand;
pub use map::{BoneMap, HandBones, MapFile};
pub use rig::Rig;
pub use solve::{Agreement, NodeTrack, RigHand, SolveOptions};

/// Why retargeting failed.
#[derive(Debug, thiserror::Error)]
pub enum RetargetError {
    /// A file could not be read or written, or is not what it should be.
    #[error(transparent)]
    File(#[from] crate::files::FileError),
    /// The rig has no finger bones that could be found.
    #[error("{rig}: no finger bones found: {detail}")]
    NoFingers {
        /// The rig.
        rig: String,
        /// What was found instead.
        detail: String,
    },
    /// A hand was asked for that the rig does not have.
    #[error("{rig}: the rig has no {hand} hand (it has: {found})")]
    NoHand {
        /// The rig.
        rig: String,
        /// The hand asked for.
        hand: Hand,
        /// The hands it has.
        found: String,
    },
    /// The rig's rest hand is not a usable skeleton.
    #[error("the rig's {hand} hand at rest: {problem}")]
    RigSkeleton {
        /// The hand.
        hand: Hand,
        /// What is wrong.
        problem: String,
    },
    /// The clip is unusable.
    #[error("the clip: {0}")]
    Clip(String),
}

impl RetargetError {
    /// Unusable content of the file at `path`.
    pub fn invalid(path: &str, problem: impl Into<String>) -> RetargetError {
        RetargetError::File(crate::files::FileError::invalid(path, problem))
    }
}

/// Which of the rig's hands to drive.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum HandChoice {
    /// The clip's hands that the rig has (a one-hand clip on a rig with only the other hand
    /// drives that one, mirrored).
    #[default]
    Auto,
    /// One hand.
    One(Hand),
    /// Both of the rig's hands (a one-hand clip drives the other mirrored).
    Both,
}

/// How [`retarget`] works.
#[derive(Clone, Copy, Debug)]
pub struct RetargetOptions {
    /// Which rig hands to drive.
    pub hands: HandChoice,
    /// The solve's options (wrist, joint limits).
    pub solve: SolveOptions,
}

impl Default for RetargetOptions {
    fn default() -> RetargetOptions {
        RetargetOptions {
            hands: HandChoice::Auto,
            solve: SolveOptions {
                wrist: true,
                limits: false,
                contacts: true,
            },
        }
    }
}

/// One driven hand.
#[derive(Clone, Debug)]
pub struct Driven {
    /// The rig's hand.
    pub rig: RigHand,
    /// The clip's hand that drives it (the other side: mirrored).
    pub source: Hand,
    /// How closely the result follows the clip.
    pub agreement: Agreement,
}

/// A retargeted clip.
#[derive(Clone, Debug)]
pub struct Retargeted {
    /// Per driven node, its local rotations.
    pub tracks: Vec<NodeTrack>,
    /// Frame times (seconds).
    pub times: Vec<f32>,
    /// The hands driven.
    pub hands: Vec<Driven>,
    /// Joint angles clamped into their ranges (with [`SolveOptions::limits`]).
    pub clamped: usize,
    /// What the caller should tell the user.
    pub notes: Vec<String>,
}

/// Retargets `clips` (one per hand, sharing their times) onto `rig`'s hands in `map`.
pub fn retarget(
    rig: &Rig,
    map: &BoneMap,
    clips: &[Clip],
    opts: &RetargetOptions,
) -> Result<Retargeted, RetargetError> {
    let first = clips
        .first()
        .ok_or_else(|| RetargetError::Clip("no hands".into()))?;
    if clips.iter().any(|c| c.times != first.times) {
        return Err(RetargetError::Clip(
            "its hands have different frame times".into(),
        ));
    }
    let clip_hands: Vec<Hand> = clips.iter().map(|c| c.hand).collect();
    let found = || {
        map.hands
            .iter()
            .map(|h| h.hand.name())
            .collect::<Vec<_>>()
            .join(", ")
    };
    let wanted: Vec<Hand> = match opts.hands {
        HandChoice::One(h) => vec![h],
        HandChoice::Both => vec![Hand::Right, Hand::Left],
        HandChoice::Auto => {
            let own: Vec<Hand> = clip_hands
                .iter()
                .copied()
                .filter(|h| map.hand(*h).is_some())
                .collect();
            if own.is_empty() {
                map.hands.iter().map(|h| h.hand).take(1).collect()
            } else {
                own
            }
        }
    };
    let mut notes = Vec::new();
    let own_animations = rig.animation_count();
    if own_animations > 0 {
        notes.push(format!(
            "the character has {own_animations} animation(s) of its own; phrit's is written \
             after them, as \"{}\" (Blender's importer makes the first one active)",
            write::ANIMATION_NAME
        ));
    }
    let mut tracks = Vec::new();
    let mut hands = Vec::new();
    let mut clamped = 0;
    for hand in wanted {
        let bones = map.hand(hand).ok_or_else(|| RetargetError::NoHand {
            rig: rig.name.clone(),
            hand,
            found: found(),
        })?;
        let source = solve::source_side(&clip_hands, hand)
            .ok_or_else(|| RetargetError::Clip("no hands".into()))?;
        if source != hand {
            notes.push(format!(
                "the rig's {hand} hand follows the clip's {source} hand, mirrored"
            ));
        }
        let clip = clips
            .iter()
            .find(|c| c.hand == source)
            .ok_or_else(|| RetargetError::Clip("no hands".into()))?;
        let rig_hand = RigHand::new(rig, bones)?;
        if rig_hand.carried.iter().flatten().any(|c| !c) {
            notes.push(format!(
                "the {hand} hand's bones do not carry each other in this rig's node tree (a flat \
                 hierarchy), so their translations are animated too"
            ));
        }
        let (mut t, n) = solve::solve(rig, &rig_hand, clip, opts.solve)?;
        clamped += n;
        let local = |frame: usize, node: usize| {
            let rest = &rig.nodes[node];
            t.iter()
                .find(|tr| tr.node == node)
                .map_or((rest.rotation, rest.translation), |tr| {
                    let at = tr
                        .translations
                        .as_ref()
                        .map_or(rest.translation, |v| v[frame]);
                    (tr.rotations[frame], at)
                })
        };
        let agreement = solve::agreement(rig, &rig_hand, clip, local);
        tracks.append(&mut t);
        hands.push(Driven {
            rig: rig_hand,
            source,
            agreement,
        });
    }
    Ok(Retargeted {
        tracks,
        times: first.times.clone(),
        hands,
        clamped,
        notes,
    })
}

//! The plausibility check every reader's output goes through: each hand's skeleton as read,
//! before anything is fitted or posed to it, against what hands are: bone lengths relative to
//! the palm (wrist to middle knuckle), the palm's own size where the units are metric, and the
//! knuckles' order across the palm. A file read in the wrong joint order, or in the wrong
//! units, fails here with the joints named; the caller warns, or with
//! [`super::ReadOptions::strict`] refuses.

use glam::Vec3;

use super::Track;
use crate::skeleton::topology::{BONES, KEYPOINT_NAMES, NUM_BONES};
use crate::skeleton::{Finger, NUM_KEYPOINTS};

/// Range of each bone's length over the palm length (wrist to middle knuckle), from the
/// wrist's bones out: loose bounds, a good way outside any adult's or child's hand, so that only
/// a misread file leaves them.
fn ratio_range(b: usize) -> (f32, f32) {
    let (start, end) = BONES[b];
    match (start, end) {
        // The thumb's palmar bone (wrist to CMC) can be very short in rigs and detectors.
        (0, 1) => (0.0, 0.8),
        (0, _) => (0.5, 1.35),
        // The thumb: CMC→MCP, MCP→IP, IP→tip.
        (1, 2) => (0.15, 0.9),
        (2, 3) | (3, 4) => (0.1, 0.65),
        // Finger bones: proximal, middle, distal phalanges.
        _ => match (end - 1) % 4 {
            1 => (0.2, 0.85),
            2 => (0.1, 0.6),
            _ => (0.07, 0.5),
        },
    }
}

/// Palm lengths (wrist to middle knuckle, m) a metric file's hands lie within.
pub const PALM_M: (f32, f32) = (0.04, 0.16);

/// What looks wrong with `track`'s skeleton, each naming its joints (empty for a hand).
/// `metric`: the keypoints are in metres (the palm's size is checked too).
pub fn problems(track: &Track, metric: bool) -> Vec<String> {
    let frames: Vec<&[Vec3; NUM_KEYPOINTS]> = track
        .frames
        .iter()
        .filter(|f| f.iter().all(|p| p.is_finite()))
        .collect();
    if frames.is_empty() {
        return Vec::new();
    }
    let length = |b: usize| {
        let (i, j) = BONES[b];
        let mut l: Vec<f32> = frames.iter().map(|f| (f[j] - f[i]).length()).collect();
        l.sort_by(f32::total_cmp);
        l[l.len() / 2]
    };
    let lengths: Vec<f32> = (0..NUM_BONES).map(length).collect();
    let palm_bone = BONES
        .iter()
        .position(|&(s, e)| s == 0 && e == Finger::Middle.keypoint(0))
        .unwrap_or(0);
    let palm = lengths[palm_bone];
    let mut out = Vec::new();
    if !palm.is_finite() || palm <= 0.0 {
        out.push("the wrist and the middle knuckle are at one point".into());
        return out;
    }
    // A bone of no length is the skeleton's to refuse, with its own message.
    if lengths.iter().any(|&l| l < 1e-3 * palm) {
        return out;
    }
    if metric && !(PALM_M.0..=PALM_M.1).contains(&palm) {
        out.push(format!(
            "wrist to middle knuckle {:.1} cm (hands: {:.0}-{:.0} cm; wrong units?)",
            palm * 100.0,
            PALM_M.0 * 100.0,
            PALM_M.1 * 100.0
        ));
    }
    for (b, &l) in lengths.iter().enumerate() {
        let (lo, hi) = ratio_range(b);
        let r = l / palm;
        if !(lo..=hi).contains(&r) {
            let (i, j) = BONES[b];
            out.push(format!(
                "{} to {} is {:.2} palm lengths ({:.1} cm; a hand's: {lo:.2}-{hi:.2})",
                KEYPOINT_NAMES[i],
                KEYPOINT_NAMES[j],
                r,
                l * 100.0
            ));
        }
    }
    // The knuckles in order across the palm, index to pinky, in most frames.
    let knuckles =
        [Finger::Index, Finger::Middle, Finger::Ring, Finger::Pinky].map(|f| f.keypoint(0));
    let disordered = frames
        .iter()
        .filter(|f| {
            let across = (f[knuckles[0]] - f[knuckles[3]]).normalize_or_zero();
            let at: Vec<f32> = knuckles
                .iter()
                .map(|&k| (f[k] - f[0]).dot(across))
                .collect();
            !at.windows(2).all(|w| w[0] > w[1])
        })
        .count();
    if 2 * disordered > frames.len() {
        out.push(format!(
            "the knuckles ({}) are not in order across the palm in {disordered} of {} frames",
            knuckles.map(|k| KEYPOINT_NAMES[k]).join(", "),
            frames.len()
        ));
    }
    out
}

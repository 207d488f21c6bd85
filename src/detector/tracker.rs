//! Hands followed through a video with their identity: each hand found keeps an id while
//! the landmark model can follow it from its last crop, its side is the vote of all its
//! frames (a single frame's handedness can flip), and the palm detector runs only when a
//! hand may be missing, at an interval.

use image::RgbImage;

use super::{DetectError, DetectedHand, Detector, HandBox};
use crate::hand::Hand;

/// How often the tracker looks for new hands.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TrackerOptions {
    /// While fewer than [`super::DetectorOptions::max_hands`] hands are followed, the palm
    /// detector runs on every `palm_interval`-th frame (1: every frame, as MediaPipe does);
    /// it always runs while no hand is followed and on the frame after one was lost.
    pub palm_interval: usize,
}

impl Default for TrackerOptions {
    /// Every 5th frame (a sixth of a second at 30 fps for a hand coming into view).
    fn default() -> Self {
        TrackerOptions { palm_interval: 5 }
    }
}

/// One hand in one frame, with its identity.
#[derive(Clone, Debug, PartialEq)]
pub struct TrackedHand {
    /// The hand's id: the same while it is followed, a new one after it was lost.
    pub id: usize,
    /// The detection; its `hand` and `handedness` are the track's vote, not this frame's.
    pub detected: DetectedHand,
}

/// A hand being followed: its last detection and its handedness vote.
#[derive(Clone, Debug)]
struct Followed {
    id: usize,
    last: DetectedHand,
    /// The sum over its frames of the probability of right less that of left.
    vote: f32,
}

/// Follows hands through the frames of one video, in order.
#[derive(Clone, Debug)]
pub struct HandTracker {
    detector: Detector,
    options: TrackerOptions,
    followed: Vec<Followed>,
    next_id: usize,
    /// Frames since the palm detector last ran (`None` before the first frame).
    since_search: Option<usize>,
    lost_last_frame: bool,
}

impl HandTracker {
    /// A tracker that has seen no frame yet.
    pub fn new(detector: Detector, options: TrackerOptions) -> HandTracker {
        HandTracker {
            detector,
            options,
            followed: Vec::new(),
            next_id: 0,
            since_search: None,
            lost_last_frame: false,
        }
    }

    /// Whether the palm detector runs on the next frame.
    fn search_next(&self) -> bool {
        if self.followed.len() >= self.detector.options.max_hands {
            return false;
        }
        match self.since_search {
            None => true,
            Some(n) => {
                self.followed.is_empty()
                    || self.lost_last_frame
                    || n + 1 >= self.options.palm_interval.max(1)
            }
        }
    }

    /// Follows the hand in each of `boxes` of `image` from the next frame on (the landmark
    /// model alone, [`Detector::hand_in_box`]), for hands the palm detector misses: `image`
    /// is the frame the boxes were drawn on, which [`HandTracker::next`] is then given. A box
    /// with no hand in it is an error naming it.
    pub fn seed(&mut self, image: &RgbImage, boxes: &[HandBox]) -> Result<(), DetectError> {
        for hand in self.detector.hand_in_each_box(image, boxes)? {
            self.followed.push(Followed {
                id: self.next_id,
                vote: signed_vote(&hand),
                last: hand,
            });
            self.next_id += 1;
        }
        Ok(())
    }

    /// The hands in the next frame, each with its id and its track's side.
    pub fn next(&mut self, image: &RgbImage) -> Result<Vec<TrackedHand>, DetectError> {
        let search = self.search_next();
        let previous: Vec<DetectedHand> = self.followed.iter().map(|f| f.last.clone()).collect();
        let found = self.detector.track_from(image, &previous, search)?;
        self.since_search = Some(match (search, self.since_search) {
            (true, _) | (_, None) => 0,
            (false, Some(n)) => n + 1,
        });
        let mut followed = Vec::new();
        for (hand, from) in found {
            let this = signed_vote(&hand);
            let f = match from.map(|i| &self.followed[i]) {
                Some(old) => Followed {
                    id: old.id,
                    vote: old.vote + this,
                    last: hand,
                },
                None => {
                    self.next_id += 1;
                    Followed {
                        id: self.next_id - 1,
                        vote: this,
                        last: hand,
                    }
                }
            };
            followed.push(f);
        }
        self.lost_last_frame = followed.len() < self.followed.len()
            || self
                .followed
                .iter()
                .any(|old| !followed.iter().any(|f| f.id == old.id));
        self.followed = followed;
        Ok(self.sides())
    }

    /// The followed hands with their sides: each the sign of its vote, except that two
    /// hands never share a side while both are followed (the weaker vote takes the other).
    fn sides(&self) -> Vec<TrackedHand> {
        let mut order: Vec<usize> = (0..self.followed.len()).collect();
        order.sort_by(|&a, &b| {
            self.followed[b]
                .vote
                .abs()
                .total_cmp(&self.followed[a].vote.abs())
        });
        let mut taken: Vec<Hand> = Vec::new();
        let mut out = vec![None; self.followed.len()];
        for i in order {
            let f = &self.followed[i];
            let mut side = if f.vote >= 0.0 {
                Hand::Right
            } else {
                Hand::Left
            };
            if taken.contains(&side) && taken.len() < 2 {
                side = side.opposite();
            }
            taken.push(side);
            let mut detected = f.last.clone();
            if detected.hand != side {
                detected.handedness = 1.0 - detected.handedness;
                detected.hand = side;
            }
            out[i] = Some(TrackedHand { id: f.id, detected });
        }
        out.into_iter().flatten().collect()
    }
}

/// One frame's handedness as a signed vote: P(right) − P(left).
fn signed_vote(hand: &DetectedHand) -> f32 {
    let p = hand.handedness.clamp(0.0, 1.0);
    match hand.hand {
        Hand::Right => 2.0 * p - 1.0,
        Hand::Left => 1.0 - 2.0 * p,
    }
}

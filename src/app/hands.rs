//! The scene's hands in the studio: the Pose section's hands row (which hand the gizmos,
//! sliders and presets act on; *Add left hand*, *Add right hand*, *Remove hand*), switching
//! the edited hand (the row, a click on the other hand, `H`), and reading every hand of a
//! keypoint file's first frame. The pair itself is plain data in [`crate::studio::hands`].

use std::path::Path;

use eframe::egui;
use glam::Vec3;

use super::Studio;
use crate::formats::{self, ReadOptions, Recording, Track};
use crate::hand::Hand;
use crate::skeleton::NUM_KEYPOINTS;

/// The first frame of every hand in a keypoint file, right hand first.
pub(super) struct FilePoses {
    /// Each hand's side and keypoints.
    pub(super) poses: Vec<(Hand, [Vec3; NUM_KEYPOINTS])>,
    /// How many frames the file holds.
    pub(super) frames: usize,
}

/// Every hand of keypoint file `path` (any format `phrit formats` lists) as read: the
/// recording and one track per side that has frames, the right hand first.
pub(super) fn read_hands(path: &Path) -> Result<(Recording, Vec<Track>), String> {
    let rec = formats::read(path, &ReadOptions::default()).map_err(|e| e.to_string())?;
    let mut tracks: Vec<Track> = rec
        .hands
        .iter()
        .filter(|t| !t.frames.is_empty())
        .cloned()
        .collect();
    tracks.sort_by_key(|t| t.hand != Hand::Right);
    tracks.dedup_by_key(|t| t.hand);
    if tracks.is_empty() {
        return Err(format!("{}: the file holds no hand", path.display()));
    }
    Ok((rec, tracks))
}

/// Reads the first frame of each hand in keypoint file `path` ([`read_hands`]): one or two
/// hands.
pub(super) fn read_poses(path: &Path) -> Result<FilePoses, String> {
    let (rec, tracks) = read_hands(path)?;
    Ok(FilePoses {
        poses: tracks.iter().map(|t| (t.hand, t.frames[0])).collect(),
        frames: rec.frame_count(),
    })
}

impl Studio {
    /// Makes the other hand the edited one (not an edit: undo skips it). Refused while a fit
    /// runs, since the fit's result goes to the hand it started on.
    pub(super) fn switch_hand(&mut self) {
        if self.fit.is_some() {
            return self.set_status(
                "a fit is running: the edited hand stays until it ends",
                true,
            );
        }
        if self.session.switch_hand() {
            self.tool.selected = None;
            self.dirty = true;
            self.set_status(format!("editing the {} hand", self.session.hand), false);
        }
    }

    /// Makes the hand of `side` the edited one.
    pub(super) fn edit_hand(&mut self, side: Hand) {
        if self.session.hand != side && self.session.has_hand(side) {
            self.switch_hand();
        }
    }

    /// Adds a hand of `side` beside the edited one and edits it, as one edit; frames both.
    pub(super) fn add_hand(&mut self, side: Hand) {
        if self.fit.is_some() {
            return self.set_status("a fit is running: add the hand when it ends", true);
        }
        let mut added = false;
        self.edit(|s| added = s.add_hand(side).is_some());
        if added {
            self.tool.selected = None;
            self.frame_scene();
            self.set_status(format!("added a {side} hand (editing it)"), false);
        }
    }

    /// Removes the edited hand, as one edit; the other one is then edited.
    pub(super) fn remove_hand(&mut self) {
        if self.fit.is_some() {
            return self.set_status("a fit is running: remove the hand when it ends", true);
        }
        let mut removed = None;
        self.edit(|s| removed = s.remove_hand());
        if let Some(side) = removed {
            self.tool.selected = None;
            self.set_status(
                format!(
                    "removed the {side} hand (editing the {} hand)",
                    self.session.hand
                ),
                false,
            );
        }
    }

    /// The hands row of the Pose section: one button per hand of the scene (the edited one
    /// selected), then adding the missing side or removing the edited hand.
    pub(super) fn hands_row(&mut self, ui: &mut egui::Ui) {
        ui.horizontal_wrapped(|ui| {
            ui.label("Editing");
            for side in [Hand::Right, Hand::Left] {
                if self.session.has_hand(side)
                    && ui
                        .selectable_label(self.session.hand == side, format!("{side} hand"))
                        .on_hover_text("the hand the gizmos, sliders and presets act on (H)")
                        .clicked()
                {
                    self.edit_hand(side);
                }
            }
        });
        ui.horizontal(|ui| {
            for side in [Hand::Left, Hand::Right] {
                if !self.session.has_hand(side) && ui.button(format!("Add {side} hand")).clicked() {
                    self.add_hand(side);
                }
            }
            if self.session.other.is_some() && ui.button("Remove hand").clicked() {
                self.remove_hand();
            }
        });
    }
}

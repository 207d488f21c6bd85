//! The right panel's Overlays section and the state it edits: which of the skeleton, the
//! keypoint labels, the parts' LCS triads and the clip's onion skin are drawn over the viewport. [`super::overlays`]
//! paints them; the View menu toggles the same flags.

use eframe::egui;

use crate::skeleton::NUM_PARTS;
use crate::skeleton::topology::PART_NAMES;

/// Which overlays are drawn over the viewport.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(super) struct Overlays {
    /// Bones and keypoint handles (also whether handles can be picked).
    pub(super) skeleton: bool,
    /// Each keypoint's index and name next to its handle.
    pub(super) labels: bool,
    /// Per part, whether its LCS triad is drawn.
    pub(super) lcs: [bool; NUM_PARTS],
    /// With a clip: the previous and next keyframes' skeletons as faint ghosts.
    pub(super) onion: bool,
}

impl Default for Overlays {
    fn default() -> Self {
        Overlays {
            skeleton: true,
            labels: false,
            lcs: [false; NUM_PARTS],
            onion: true,
        }
    }
}

impl Overlays {
    /// The Overlays section: skeleton and label toggles, then one check box per part's LCS.
    pub(super) fn ui(&mut self, ui: &mut egui::Ui) {
        let Self {
            skeleton,
            labels,
            lcs,
            onion,
        } = self;
        ui.heading("Overlays");
        ui.checkbox(skeleton, "skeleton");
        ui.checkbox(labels, "keypoint labels");
        ui.checkbox(onion, "onion skin (clip keyframes)");
        ui.horizontal(|ui| {
            if ui.button("all LCS").clicked() {
                *lcs = [true; NUM_PARTS];
            }
            if ui.button("none").clicked() {
                *lcs = [false; NUM_PARTS];
            }
        });
        egui::Grid::new("lcs").num_columns(2).show(ui, |ui| {
            for (p, name) in PART_NAMES.iter().enumerate() {
                ui.checkbox(&mut lcs[p], *name);
                if p % 2 == 1 {
                    ui.end_row();
                }
            }
        });
    }
}

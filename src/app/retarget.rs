//! *File › Retarget onto a character…*: a window with the character's bone map as found (per
//! hand: the wrist and each finger's bones), the retargeting options and *Write…*, which
//! writes the timeline's clip (or, without one, the current pose) onto the character as
//! `phrit retarget` does: its own file with the animation added, or BVH.

use eframe::egui;

use super::Studio;
use super::photo_window::{file_label, pick};
use crate::retarget::{HandChoice, RetargetOptions, SolveOptions};
use crate::studio::retarget::Character;

/// The window's state.
#[derive(Clone, Debug)]
pub(super) struct RetargetWindow {
    /// Whether the window is shown.
    pub(super) open: bool,
    /// The character, once one is opened.
    pub(super) character: Option<Character>,
    /// Turn the wrist with the clip's palm.
    pub(super) wrist: bool,
    /// Keep pinches closed on the character's proportions.
    pub(super) contacts: bool,
    /// Clamp joint angles into their ranges.
    pub(super) limits: bool,
    /// Drive both of the character's hands.
    pub(super) both: bool,
    /// The last error, shown until the next try.
    pub(super) error: Option<String>,
}

impl Default for RetargetWindow {
    fn default() -> Self {
        RetargetWindow {
            open: false,
            character: None,
            wrist: true,
            contacts: true,
            limits: false,
            both: false,
            error: None,
        }
    }
}

impl RetargetWindow {
    /// The options the check boxes say.
    pub(super) fn options(&self) -> RetargetOptions {
        RetargetOptions {
            hands: if self.both {
                HandChoice::Both
            } else {
                HandChoice::Auto
            },
            solve: SolveOptions {
                wrist: self.wrist,
                limits: self.limits,
                contacts: self.contacts,
            },
        }
    }

    /// Opens the character at `path` (an error is kept for the window).
    pub(super) fn open_character(&mut self, path: &std::path::Path) {
        match Character::open(path) {
            Ok(c) => {
                self.character = Some(c);
                self.error = None;
            }
            Err(e) => self.error = Some(e.to_string()),
        }
        self.open = true;
    }

    /// Shows the window (when open); true when *Write…* is pressed.
    fn show(&mut self, ctx: &egui::Context) -> bool {
        let mut open = self.open;
        let mut write = false;
        egui::Window::new("Retarget onto a character")
            .open(&mut open)
            .default_width(420.0)
            .show(ctx, |ui| write = self.ui(ui));
        self.open &= open;
        write
    }

    fn ui(&mut self, ui: &mut egui::Ui) -> bool {
        ui.horizontal(|ui| {
            if ui.button("Character…").clicked()
                && let Some(p) = pick("rigged character", &["glb", "vrm", "gltf"])
            {
                self.open_character(&p);
            }
            ui.label(file_label(
                self.character.as_ref().map(|c| c.path.as_path()),
                "(none)",
            ));
        });
        if let Some(c) = &self.character {
            ui.label(format!("Bones found by {}:", c.map.found_by));
            egui::Grid::new("bone map").striped(true).show(ui, |ui| {
                for (hand, part, nodes) in c.rows() {
                    ui.label(hand);
                    ui.label(part);
                    ui.label(nodes);
                    ui.end_row();
                }
            });
        }
        ui.checkbox(&mut self.wrist, "turn the wrist with the palm");
        ui.checkbox(&mut self.contacts, "keep pinches closed (contacts)");
        ui.checkbox(&mut self.limits, "clamp joints to their ranges");
        ui.checkbox(&mut self.both, "drive both hands");
        if let Some(e) = &self.error {
            ui.colored_label(ui.visuals().error_fg_color, e);
        }
        ui.add_enabled(self.character.is_some(), egui::Button::new("Write…"))
            .clicked()
    }
}

impl Studio {
    /// Opens the retarget window on the character at `path` (as *Character…* does).
    pub fn open_character(&mut self, path: &std::path::Path) {
        self.retarget.open_character(path);
    }

    /// The retarget window, and writing when asked.
    pub(super) fn retarget_window(&mut self, ctx: &egui::Context) {
        if !self.retarget.show(ctx) {
            return;
        }
        let Some(c) = &self.retarget.character else {
            return;
        };
        let ext = c
            .path
            .extension()
            .and_then(|e| e.to_str())
            .unwrap_or("glb")
            .to_ascii_lowercase();
        let Some(out) = rfd::FileDialog::new()
            .add_filter("character", &[ext.as_str()])
            .add_filter("BVH", &["bvh"])
            .set_file_name(format!("retargeted.{ext}"))
            .save_file()
        else {
            return;
        };
        self.retarget_to(&out);
    }

    /// Writes the timeline's clip (without one, the current pose) onto the opened character.
    pub fn retarget_to(&mut self, out: &std::path::Path) {
        let Some(c) = &self.retarget.character else {
            return self.set_status("retarget: open a character first", true);
        };
        let (frames, fps) = match &self.session.timeline {
            Some(t) => (t.sample(), t.fps),
            None => (vec![self.session.keypoints], 30.0),
        };
        let opts = self.retarget.options();
        match c.write(self.session.hand, &frames, fps, &opts, out) {
            Ok(w) => {
                self.retarget.error = None;
                let notes = w.result.notes.join("; ");
                let line = if notes.is_empty() {
                    w.line
                } else {
                    format!("{} ({notes})", w.line)
                };
                self.set_status(line, false);
            }
            Err(e) => {
                self.retarget.error = Some(e.to_string());
                self.set_status(format!("retarget: {e}"), true);
            }
        }
    }
}

//! The *Fit to photo* window (File › Fit to photo…) and the state it edits: the photo, its 2D
//! keypoint file, an optional camera file (else the default camera of the photo's size), the
//! hand and MediaPipe's mirrored-image flag, the *Fit* button and the last error. It only
//! collects the files; [`super::photo`] reads and fits them.

use std::path::{Path, PathBuf};

use eframe::egui;

use crate::fit::inputs::PhotoFiles;
use crate::hand::Hand;

/// Which hand the photo shows.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(super) enum HandChoice {
    /// The side the keypoint file says (the default).
    #[default]
    FromFile,
    /// A left hand (picks it from a two-hand file).
    Left,
    /// A right hand.
    Right,
}

/// The window's state.
#[derive(Clone, Debug, Default)]
pub(super) struct PhotoWindow {
    /// Whether the window is shown.
    pub(super) open: bool,
    /// The photo (PNG or JPEG).
    pub(super) photo: Option<PathBuf>,
    /// The 2D keypoint file.
    pub(super) keypoints: Option<PathBuf>,
    /// The camera file; `None` for the default camera.
    pub(super) camera: Option<PathBuf>,
    /// Which hand.
    pub(super) hand: HandChoice,
    /// MediaPipe's result of a mirrored (selfie) image.
    pub(super) mirrored: bool,
    /// The last fit's error, shown until the next try.
    pub(super) error: Option<String>,
}

/// A file's name for a label, or `none`.
pub(super) fn file_label(p: Option<&Path>, none: &str) -> String {
    p.and_then(|p| p.file_name())
        .map_or_else(|| none.to_string(), |n| n.to_string_lossy().to_string())
}

/// A file dialog for one of `exts`, titled by `what`.
pub(super) fn pick(what: &str, exts: &[&str]) -> Option<PathBuf> {
    rfd::FileDialog::new()
        .set_title(what)
        .add_filter(what, exts)
        .add_filter("all files", &["*"])
        .pick_file()
}

impl PhotoWindow {
    /// The files to fit, once a photo and a keypoint file are chosen.
    pub(super) fn files(&self) -> Option<PhotoFiles> {
        Some(PhotoFiles {
            keypoints: self.keypoints.clone()?,
            camera: self.camera.clone(),
            image: Some(self.photo.clone()?),
            hand: match self.hand {
                HandChoice::FromFile => None,
                HandChoice::Left => Some(Hand::Left),
                HandChoice::Right => Some(Hand::Right),
            },
            mirrored_image: self.mirrored,
            min_confidence: crate::fit::inputs::DEFAULT_MIN_CONFIDENCE,
        })
    }

    /// Shows the window (when open); `busy` says a fit is running. Returns the files when
    /// *Fit* is pressed.
    pub(super) fn show(&mut self, ctx: &egui::Context, busy: bool) -> Option<PhotoFiles> {
        let mut open = self.open;
        let mut fit = None;
        egui::Window::new("Fit to photo")
            .open(&mut open)
            .resizable(false)
            .show(ctx, |ui| fit = self.ui(ui, busy));
        self.open &= open;
        fit
    }

    /// The window's content.
    fn ui(&mut self, ui: &mut egui::Ui, busy: bool) -> Option<PhotoFiles> {
        let Self {
            open: _,
            photo,
            keypoints,
            camera,
            hand,
            mirrored,
            error,
        } = self;
        egui::Grid::new("photo files")
            .num_columns(2)
            .show(ui, |ui| {
                if ui.button("Photo…").clicked()
                    && let Some(p) = pick("photo", &["png", "jpg", "jpeg"])
                {
                    *photo = Some(p);
                }
                ui.label(file_label(photo.as_deref(), "(none)"));
                ui.end_row();
                if ui.button("2D keypoints…").clicked()
                    && let Some(p) = pick("2D keypoints", &["json"])
                {
                    *keypoints = Some(p);
                }
                ui.label(file_label(keypoints.as_deref(), "(none)"));
                ui.end_row();
                if ui.button("Camera…").clicked()
                    && let Some(p) = pick("camera", &["json"])
                {
                    *camera = Some(p);
                }
                ui.horizontal(|ui| {
                    ui.label(file_label(
                        camera.as_deref(),
                        "default camera (f = the photo's longer side)",
                    ));
                    if camera.is_some() && ui.button("use the default camera").clicked() {
                        *camera = None;
                    }
                });
                ui.end_row();
            });
        ui.horizontal(|ui| {
            ui.label("Hand:");
            ui.radio_value(hand, HandChoice::FromFile, "as in the file");
            ui.radio_value(hand, HandChoice::Left, "left");
            ui.radio_value(hand, HandChoice::Right, "right");
        });
        ui.checkbox(mirrored, "mirrored image (MediaPipe selfie)");
        if let Some(e) = error {
            ui.colored_label(egui::Color32::from_rgb(230, 90, 80), e.as_str());
        }
        let ready = photo.is_some() && keypoints.is_some() && !busy;
        let label = if busy { "Fitting…" } else { "Fit" };
        let clicked = ui.add_enabled(ready, egui::Button::new(label)).clicked();
        clicked.then(|| self.files()).flatten()
    }
}

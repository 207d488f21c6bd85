//! The *Fit to depth* window (File › Fit to depth…) and the state it edits: the depth image
//! (16-bit PNG or `.npy`), its camera file (required), an optional mask, an optional depth
//! scale, the *Fit* button and the last error. It only collects the files; [`super::photo`]
//! reads them and starts the fit.

use std::path::PathBuf;

use eframe::egui;

use super::photo_window::{file_label, pick};
use crate::fit::inputs::DepthFiles;

/// The window's state.
#[derive(Clone, Debug)]
pub(super) struct DepthWindow {
    /// Whether the window is shown.
    pub(super) open: bool,
    /// The depth image.
    pub(super) depth: Option<PathBuf>,
    /// The depth camera's file.
    pub(super) camera: Option<PathBuf>,
    /// A mask of the hand's pixels.
    pub(super) mask: Option<PathBuf>,
    /// Whether [`Self::scale`] overrides the file's depth units.
    pub(super) set_scale: bool,
    /// Metres per stored depth unit.
    pub(super) scale: f32,
    /// The last try's error, shown until the next one.
    pub(super) error: Option<String>,
}

impl Default for DepthWindow {
    fn default() -> Self {
        DepthWindow {
            open: false,
            depth: None,
            camera: None,
            mask: None,
            set_scale: false,
            scale: 0.001,
            error: None,
        }
    }
}

impl DepthWindow {
    /// The files to fit, once a depth image and a camera are chosen.
    pub(super) fn files(&self) -> Option<DepthFiles> {
        Some(DepthFiles {
            depth: self.depth.clone()?,
            camera: self.camera.clone()?,
            mask: self.mask.clone(),
            depth_scale: self.set_scale.then_some(self.scale),
        })
    }

    /// Shows the window (when open); `busy` says a fit is running. Returns the files when
    /// *Fit* is pressed.
    pub(super) fn show(&mut self, ctx: &egui::Context, busy: bool) -> Option<DepthFiles> {
        let mut open = self.open;
        let mut fit = None;
        egui::Window::new("Fit to depth")
            .open(&mut open)
            .resizable(false)
            .show(ctx, |ui| fit = self.ui(ui, busy));
        self.open &= open;
        fit
    }

    /// The window's content.
    fn ui(&mut self, ui: &mut egui::Ui, busy: bool) -> Option<DepthFiles> {
        let Self {
            open: _,
            depth,
            camera,
            mask,
            set_scale,
            scale,
            error,
        } = self;
        egui::Grid::new("depth files")
            .num_columns(2)
            .show(ui, |ui| {
                if ui.button("Depth image…").clicked()
                    && let Some(p) = pick("depth image", &["png", "npy"])
                {
                    *depth = Some(p);
                }
                ui.label(file_label(depth.as_deref(), "(none)"));
                ui.end_row();
                if ui.button("Camera…").clicked()
                    && let Some(p) = pick("camera", &["json"])
                {
                    *camera = Some(p);
                }
                ui.label(file_label(camera.as_deref(), "(none: needed)"));
                ui.end_row();
                if ui.button("Mask…").clicked()
                    && let Some(p) = pick("mask", &["png"])
                {
                    *mask = Some(p);
                }
                ui.horizontal(|ui| {
                    ui.label(file_label(mask.as_deref(), "no mask (the nearest blob)"));
                    if mask.is_some() && ui.button("no mask").clicked() {
                        *mask = None;
                    }
                });
                ui.end_row();
            });
        ui.horizontal(|ui| {
            ui.checkbox(set_scale, "depth scale");
            let l = ui.label("m per unit");
            ui.add_enabled(
                *set_scale,
                egui::DragValue::new(scale)
                    .range(1e-6..=10.0)
                    .speed(1e-5)
                    .max_decimals(6),
            )
            .labelled_by(l.id);
        });
        ui.label("The edited hand's side is fitted; only the side the camera sees counts.");
        if let Some(e) = error {
            ui.colored_label(egui::Color32::from_rgb(230, 90, 80), e.as_str());
        }
        let ready = depth.is_some() && camera.is_some() && !busy;
        let label = if busy { "Fitting…" } else { "Fit" };
        let clicked = ui.add_enabled(ready, egui::Button::new(label)).clicked();
        clicked.then(|| self.files()).flatten()
    }
}

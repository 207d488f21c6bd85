//! The right panel's Photo section, shown while a photo (or a depth image's picture) is loaded:
//! which picture, whether the view looks through its camera, *Photo view* to return to it,
//! the picture's opacity and *Close photo*.

use eframe::egui;

use super::Studio;
use crate::studio::BackdropKind;

impl Studio {
    /// The Photo section (nothing without a picture).
    pub(super) fn photo_panel(&mut self, ui: &mut egui::Ui) {
        let seen = self.in_photo_view();
        let Some(b) = &mut self.backdrop else { return };
        ui.heading("Photo");
        let kind = match b.kind {
            BackdropKind::Photo => "photo",
            BackdropKind::Depth => "depth image",
        };
        let file = std::path::Path::new(&b.name)
            .file_name()
            .map_or_else(|| b.name.clone(), |n| n.to_string_lossy().to_string());
        ui.label(format!(
            "{file} ({kind}, {}×{})",
            b.camera.width, b.camera.height
        ));
        ui.add(egui::Slider::new(&mut b.opacity, 0.0..=1.0).text("photo opacity"));
        let mut view = false;
        let mut close = false;
        ui.horizontal(|ui| {
            view = ui
                .add_enabled(!seen, egui::Button::new("Photo view (P)"))
                .clicked();
            close = ui.button("Close photo").clicked();
        });
        if !seen {
            ui.label("(orbit view: the photo is hidden)");
        }
        if view {
            self.photo_view();
        }
        if close {
            self.close_photo();
        }
        ui.separator();
    }
}

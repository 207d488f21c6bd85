//! The right panel's Export section and the settings it edits: the mesh resolution, whether the
//! glTF is skinned, whether the texture goes along. The export itself (a save dialog, then
//! [`crate::export`]) is `Studio::export_dialog` in [`super::files`].

use eframe::egui;

/// How `Export mesh…` exports the posed hand.
#[derive(Clone, Debug, PartialEq, Eq)]
pub(super) struct ExportSettings {
    /// The marching-cubes resolution (`None`: the template's own mesh).
    pub(super) resolution: Option<usize>,
    /// Write skin weights and joints (glTF only).
    pub(super) skinned: bool,
    /// Embed the chosen texture.
    pub(super) texture: bool,
}

impl Default for ExportSettings {
    fn default() -> Self {
        ExportSettings {
            resolution: Some(crate::engine::DEFAULT_RESOLUTION),
            skinned: true,
            texture: true,
        }
    }
}

impl ExportSettings {
    /// The Export section; returns whether `Export mesh…` was clicked.
    pub(super) fn ui(&mut self, ui: &mut egui::Ui) -> bool {
        let Self {
            resolution,
            skinned,
            texture,
        } = self;
        ui.heading("Export");
        let res_text = |r: Option<usize>| r.map_or("template".to_string(), |r| format!("{r}³"));
        egui::ComboBox::from_label("resolution")
            .selected_text(res_text(*resolution))
            .show_ui(ui, |ui| {
                for r in [Some(64), Some(128), Some(160), Some(256), None] {
                    ui.selectable_value(resolution, r, res_text(r));
                }
            });
        ui.checkbox(skinned, "skinned (glTF)");
        ui.checkbox(texture, "include texture");
        ui.button("Export mesh…").clicked()
    }
}

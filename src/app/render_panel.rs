//! The right panel's Render section: the render mode (with the heat map's legend and mean
//! distance in the error mode), the scan points toggle, the texture, wireframe and grid.

use eframe::egui;

use super::Studio;
use crate::studio::RenderMode;

impl Studio {
    /// The Render section.
    pub(super) fn render_panel(&mut self, ui: &mut egui::Ui) {
        ui.heading("Render");
        for (m, name) in [
            (RenderMode::Shaded, "shaded"),
            (RenderMode::Textured, "textured"),
            (RenderMode::Parts, "part colours"),
            (RenderMode::Normals, "normals"),
            (RenderMode::Error, "error vs scan"),
        ] {
            ui.radio_value(&mut self.render_mode, m, name);
        }
        if self.render_mode == RenderMode::Error {
            if self.scan.is_none() {
                ui.label("(load a scan: File › Fit to scan…)");
            } else {
                ui.label(format!(
                    "blue 0 mm … red ≥ {} mm",
                    crate::studio::fitjob::HEAT_MAX_MM
                ));
                if let Some(h) = &self.heat {
                    let mean = h.iter().sum::<f32>() / h.len().max(1) as f32;
                    ui.label(format!("mean distance {mean:.2} mm"));
                }
            }
        }
        if self.scan.is_some() {
            ui.checkbox(&mut self.show_scan, "scan points");
        }
        ui.label("Texture");
        if self.texture.picker(ui) {
            self.render_mode = RenderMode::Textured;
        }
        ui.checkbox(&mut self.wireframe, "wireframe");
        ui.checkbox(&mut self.grid, "ground grid");
    }
}

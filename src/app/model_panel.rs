//! The left panel's Model section: PHRIT or the LBS baseline, the model's vertex counts, and
//! the GPU engine switch.

use eframe::egui;

use super::Studio;
use crate::studio::Mode;

impl Studio {
    /// The Model section.
    pub(super) fn model_panel(&mut self, ui: &mut egui::Ui) {
        ui.heading("Model");
        let has_model = self.poser.model.is_some();
        ui.horizontal(|ui| {
            let before = self.mode;
            ui.add_enabled_ui(has_model, |ui| {
                ui.selectable_value(&mut self.mode, Mode::Phrit, "PHRIT");
            });
            ui.selectable_value(&mut self.mode, Mode::Lbs, "LBS");
            if self.mode != before {
                self.dirty = true;
            }
        });
        if let (Some((full, drag)), Some(m)) = (self.poser.vertex_counts(), &self.poser.model) {
            ui.label(format!(
                "{}: {full} vertices ({drag} while dragging)",
                m.source
            ));
            let mut gpu = self.poser.gpu_on();
            if ui
                .checkbox(&mut gpu, "GPU engine (wgpu compute)")
                .on_hover_text("Run the DeformNets on the GPU; the CPU engine otherwise")
                .changed()
            {
                match self.poser.set_gpu(gpu) {
                    Ok(Some(a)) => self.set_status(format!("GPU engine on {a}"), false),
                    Ok(None) => self.set_status("CPU engine", false),
                    Err(e) => self.set_status(format!("GPU engine: {e}"), true),
                }
                self.dirty = true;
            }
        }
    }
}

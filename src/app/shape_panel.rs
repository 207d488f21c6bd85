//! The left panel's Shape section: the shape-space sliders (one undo step per gesture), reset
//! and random shapes, the training identity to start from (PHRIT only), and the bone-length
//! buttons that scale the hand or the fingers about their bases.

use eframe::egui;

use super::Studio;
use crate::studio::Mode;

impl Studio {
    /// The Shape section.
    pub(super) fn shape_panel(&mut self, ui: &mut egui::Ui) {
        ui.heading("Shape");
        if self.mode == Mode::Phrit && !self.shape_space.directions.is_empty() {
            self.shape_sliders(ui);
        } else {
            ui.label("(shape sliders need the PHRIT model)");
        }
        self.bone_lengths(ui);
    }

    /// The sliders, Reset and Random, and the training-identity box.
    fn shape_sliders(&mut self, ui: &mut egui::Ui) {
        for k in 0..self.session.shape.len() {
            let pct = 100.0 * self.shape_space.explained[k];
            let mut v = self.session.shape[k];
            let r = ui.add(
                egui::Slider::new(&mut v, -3.0..=3.0)
                    .text(format!("PC{} ({pct:.0} %)", k + 1))
                    .suffix(" σ"),
            );
            if r.changed() {
                // One undo step per slider gesture.
                if r.drag_started() || !r.dragged() {
                    self.history.record(self.session.clone());
                }
                self.session.shape[k] = v;
                self.dirty = true;
            }
        }
        ui.horizontal(|ui| {
            if ui.button("Reset").clicked() {
                let n = self.session.shape.len();
                self.edit(|s| {
                    s.shape = vec![0.0; n];
                    s.identity = None;
                    s.code = None;
                });
            }
            if ui.button("Random").clicked() {
                let seed = self.frames.count.wrapping_mul(0x9e37_79b9) ^ 0x5bd1;
                let n = self.session.shape.len();
                let r: Vec<f32> = (0..n)
                    .map(|i| {
                        let x = ((seed + i as u64 * 7919) as f32 * 0.618_034).fract();
                        (x - 0.5) * 3.0
                    })
                    .collect();
                self.edit(|s| s.shape = r);
            }
        });
        let n_ids = self
            .poser
            .model
            .as_ref()
            .map_or(0, |m| m.weights.codes.len());
        let current = self.session.identity;
        egui::ComboBox::from_label("training identity")
            .selected_text(current.map_or("mean".into(), |i| format!("#{i}")))
            .show_ui(ui, |ui| {
                if ui.selectable_label(current.is_none(), "mean").clicked() {
                    self.edit(|s| {
                        s.identity = None;
                        s.code = None;
                    });
                }
                for i in 0..n_ids {
                    if ui
                        .selectable_label(current == Some(i), format!("#{i}"))
                        .clicked()
                    {
                        self.edit(|s| {
                            s.identity = Some(i);
                            s.code = None;
                        });
                    }
                }
            });
    }

    /// Bone lengths: the whole hand about the wrist, or each finger about its base, ±5 %.
    fn bone_lengths(&mut self, ui: &mut egui::Ui) {
        ui.label("Bone lengths");
        ui.horizontal(|ui| {
            for (label, f) in [("hand −5 %", 0.95f32), ("hand +5 %", 1.05)] {
                if ui.button(label).clicked() {
                    self.edit(|s| {
                        let w = s.keypoints[0];
                        s.keypoints = s.keypoints.map(|p| w + (p - w) * f);
                    });
                }
            }
        });
        ui.horizontal(|ui| {
            for (label, f) in [("fingers −5 %", 0.95f32), ("fingers +5 %", 1.05)] {
                if ui.button(label).clicked() {
                    self.edit(|s| {
                        for finger in crate::skeleton::Finger::ALL {
                            let base = s.keypoints[finger.keypoint(0)];
                            for j in 1..4 {
                                let k = finger.keypoint(j);
                                s.keypoints[k] = base + (s.keypoints[k] - base) * f;
                            }
                        }
                    });
                }
            }
        });
    }
}

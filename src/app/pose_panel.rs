//! The left panel's Pose section: the named presets, the hands row ([`super::hands`]),
//! mirroring, the drag modes and the joint
//! limits switch of [`super::interact::Tool`], the selected keypoint's coordinates, and the
//! joints outside their typical ranges.

use eframe::egui;
use egui::Color32;

use super::Studio;
use crate::skeleton::kinematics::NamedPose;
use crate::skeleton::limits;
use crate::skeleton::topology::KEYPOINT_NAMES;
use crate::studio::EditMode;

/// The colour of the joint-limit warnings.
const WARNING: Color32 = Color32::from_rgb(240, 150, 60);

impl Studio {
    /// The Pose section.
    pub(super) fn pose_panel(&mut self, ui: &mut egui::Ui) {
        ui.heading("Pose");
        ui.horizontal_wrapped(|ui| {
            for p in NamedPose::ALL {
                if ui.button(p.name()).clicked() {
                    self.apply_preset(p);
                }
            }
        });
        self.hands_row(ui);
        if ui
            .button("Mirror")
            .on_hover_text("mirror the scene left/right (every hand)")
            .clicked()
        {
            self.mirror();
        }
        ui.label("Drag mode");
        ui.horizontal_wrapped(|ui| {
            for (m, name) in [
                (EditMode::Auto, "auto"),
                (EditMode::Ik, "IK"),
                (EditMode::Rotate, "rotate"),
                (EditMode::Free, "free"),
                (EditMode::WholeHand, "whole hand"),
            ] {
                ui.selectable_value(&mut self.tool.edit_mode, m, name);
            }
        });
        ui.small(
            "auto: IK for fingertips, rotate for joints, whole hand for the wrist. \
             Hold X/Y/Z to lock a free drag.",
        );
        ui.checkbox(
            &mut self.tool.clamp_limits,
            "keep joints in range (IK, rotate)",
        );
        if let Some(k) = self.tool.selected {
            ui.separator();
            self.keypoint_editor(ui, k);
        }
        if let Some(s) = self.skeleton() {
            let v = limits::violations(&s);
            if !v.is_empty() {
                ui.separator();
                ui.colored_label(WARNING, "Implausible joints:");
                for x in v {
                    ui.colored_label(WARNING, x.message);
                }
            }
        }
    }

    /// Keypoint `k`'s name and x, y, z in millimetres, editable.
    fn keypoint_editor(&mut self, ui: &mut egui::Ui, k: usize) {
        ui.label(format!("Keypoint {k}: {}", KEYPOINT_NAMES[k]));
        let mut p = self.session.keypoints[k] * 1000.0;
        let mut changed = false;
        // One row per axis: a single row would widen the panel and move the viewport.
        egui::Grid::new("keypoint xyz")
            .num_columns(2)
            .show(ui, |ui| {
                for (c, name) in [(&mut p.x, "x"), (&mut p.y, "y"), (&mut p.z, "z")] {
                    let label = ui.label(name);
                    changed |= ui
                        .add(egui::DragValue::new(c).speed(0.5).suffix(" mm"))
                        .labelled_by(label.id)
                        .changed();
                    ui.end_row();
                }
            });
        if changed && p.is_finite() {
            self.edit(|s| s.keypoints[k] = p / 1000.0);
        }
    }
}

//! The central panel, the viewport's frame: take the mouse ([`super::interact`]; a click on the
//! other hand makes it the edited one), pose the meshes if the session changed, write the
//! probe, upload a changed texture, build the frame's vertices ([`super::scene`]), render them
//! ([`super::viewport`]) over the photo view's picture ([`super::photo`]), show the image, and
//! paint the overlays on top ([`super::overlays`]).

use eframe::egui;

use super::viewport::Scene;
use super::{Studio, overlays, scene};

impl Studio {
    /// The viewport, filling the central panel.
    pub(super) fn central(&mut self, ui: &mut egui::Ui) {
        let rect = ui.available_rect_before_wrap();
        let response = ui.allocate_rect(rect, egui::Sense::click_and_drag());
        self.view_rect = Some(rect);
        if !self.hand_box_input(ui, &response, rect) {
            self.dirty |= self.tool.interact(
                ui,
                &response,
                rect,
                self.overlays.skeleton,
                &mut self.session,
                &mut self.history,
            );
        }
        if std::mem::take(&mut self.tool.clicked_other) {
            self.switch_hand();
        }
        self.update_mesh();
        if self.automation.probing() {
            let json = self.probe_json(ui.ctx(), rect);
            self.automation.write_probe(json);
        }
        if self.texture.dirty {
            let img = self.texture.current();
            if let Some(v) = &mut self.viewport {
                v.set_texture(&img);
            }
            self.texture.dirty = false;
        }
        let ppp = ui.ctx().pixels_per_point();
        let px = [
            (rect.width() * ppp).round().max(1.0) as u32,
            (rect.height() * ppp).round().max(1.0) as u32,
        ];
        self.refresh_heat();
        let aspect = rect.width() / rect.height().max(1.0);
        let backdrop = self.prepare_backdrop(aspect);
        let (vertices, triangles) = scene::scene_mesh(
            self.mesh.as_ref(),
            self.other_posed(),
            self.render_mode,
            self.heat.as_deref(),
        );
        let meshes: Vec<_> = self.mesh.iter().chain(self.other_posed()).collect();
        let lines = scene::line_vertices(
            &meshes,
            self.session.camera.target,
            // A floor under the hand would cross the photo.
            self.grid && backdrop.is_none(),
            self.wireframe,
        );
        let cam = self.session.camera;
        let mode = self.render_mode.shader_index();
        if let Some(v) = &mut self.viewport {
            v.render(
                px,
                &Scene {
                    vertices: &vertices,
                    triangles: &triangles,
                    lines: &lines,
                    clip_from_world: cam.clip_from_world(aspect),
                    eye: cam.eye(),
                    mode,
                    background: [0.035, 0.04, 0.05],
                    backdrop,
                },
            );
            if let Some(id) = v.texture_id {
                egui::Image::new((id, rect.size())).paint_at(ui, rect);
            }
        }
        let scan = self
            .scan
            .as_ref()
            .filter(|_| self.show_scan)
            .map(|s| s.dots.as_slice());
        overlays::paint(
            ui.painter(),
            rect,
            &self.session,
            &self.overlays,
            &self.tool,
            scan,
        );
        self.paint_photo_marks(ui.painter(), rect);
        self.paint_hand_box(ui.painter());
    }
}

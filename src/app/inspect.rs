//! Read-only views of the studio, for tests (egui_kittest reads them through
//! `Harness::state`) and for the probe file of [`super::automation`]: the session, the mesh
//! shown and a checksum of it, the status, the modes, the selection, whether a fit runs, the
//! photo behind the viewport, where the handles and the viewport were drawn, and the
//! viewport's last render.

use eframe::egui;
use egui::Pos2;

use super::Studio;
use super::overlays::to_screen;
use super::viewport::Viewport;
use crate::skeleton::{NUM_KEYPOINTS, NUM_PARTS};
use crate::studio::{Mode, PosedHand, RenderMode, Session};

impl Studio {
    /// The session being edited: pose, hand, shape, camera.
    pub fn session(&self) -> &Session {
        &self.session
    }

    /// The mesh on screen (`None` before the first frame or when posing failed).
    pub fn mesh(&self) -> Option<&PosedHand> {
        self.mesh.as_ref()
    }

    /// The other hand's mesh on screen, when the scene has two hands.
    pub fn other_mesh(&self) -> Option<&PosedHand> {
        self.other_posed()
    }

    /// Whether the shown mesh is up to date with the session.
    pub fn mesh_ready(&self) -> bool {
        self.mesh.is_some() && !self.dirty
    }

    /// The status-bar message and whether it is an error.
    pub fn status(&self) -> Option<(&str, bool)> {
        self.status.as_ref().map(|(t, e)| (t.as_str(), *e))
    }

    /// The model in use (PHRIT or the LBS fallback).
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// The viewport's render mode.
    pub fn render_mode(&self) -> RenderMode {
        self.render_mode
    }

    /// Which parts' LCS triads are shown.
    pub fn lcs_shown(&self) -> [bool; NUM_PARTS] {
        self.overlays.lcs
    }

    /// The selected keypoint.
    pub fn selected(&self) -> Option<usize> {
        self.tool.selected
    }

    /// Whether undo and redo are possible.
    pub fn can_undo_redo(&self) -> (bool, bool) {
        self.history.can()
    }

    /// Where keypoint `k`'s handle was drawn in the last frame, in window points (`None` before
    /// the first frame or behind the camera).
    pub fn handle_pos(&self, k: usize) -> Option<Pos2> {
        to_screen(
            &self.session.camera,
            *self.session.keypoints.get(k)?,
            self.view_rect?,
        )
    }

    /// A number that changes whenever the shown mesh does (`None` without a mesh).
    pub fn mesh_checksum(&self) -> Option<f64> {
        let m = self.mesh.as_ref()?;
        Some(
            m.mesh
                .positions
                .iter()
                .enumerate()
                .map(|(i, p)| {
                    (i % 7 + 1) as f64 * (p.x as f64 + 2.0 * p.y as f64 + 3.0 * p.z as f64)
                })
                .sum(),
        )
    }

    /// Whether a fit (to a scan, a depth image or a photo) or a photo or video being opened
    /// is running.
    pub fn fitting(&self) -> bool {
        self.fit.is_some()
            || self.photo_fit.is_some()
            || self.personal.is_some()
            || self.seeing_busy()
    }

    /// The photo (or depth picture) behind the viewport, if any.
    pub fn backdrop(&self) -> Option<&crate::studio::Backdrop> {
        self.backdrop.as_ref()
    }

    /// The viewport's rectangle in window points, as last drawn.
    pub fn viewport_rect(&self) -> Option<egui::Rect> {
        self.view_rect
    }

    /// The viewport's last render, read back from the GPU (`None` without a wgpu device).
    pub fn viewport_image(&self) -> Option<image::RgbaImage> {
        self.viewport.as_ref().and_then(Viewport::read_image)
    }

    /// What the probe file says: the viewport (drawn in `rect`) and each keypoint handle in
    /// window pixels, the keypoint being dragged, whether the mesh is up to date, and a
    /// checksum of the mesh shown.
    pub(super) fn probe_json(&self, ctx: &egui::Context, rect: egui::Rect) -> String {
        let ppp = ctx.pixels_per_point();
        let handles: Vec<Option<[f32; 2]>> = (0..NUM_KEYPOINTS)
            .map(|k| self.handle_pos(k).map(|h| [h.x * ppp, h.y * ppp]))
            .collect();
        serde_json::json!({
            "viewport": [rect.left() * ppp, rect.top() * ppp, rect.width() * ppp, rect.height() * ppp],
            "handles": handles,
            "dragging": self.tool.dragging(),
            "mesh_ready": self.mesh_ready(),
            // Changes whenever the shown mesh does.
            "mesh_checksum": self.mesh_checksum(),
        })
        .to_string()
    }
}

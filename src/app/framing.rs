//! Camera moves the menus and shortcuts ask for: framing the hands, the edited hand or the
//! selected finger, the start-up view, and the standard palm, back and side views. The
//! mouse's orbit, pan and zoom are in [`super::interact`].

use glam::Vec3;

use super::Studio;
use crate::camera::view::{StandardView, palm_axes};
use crate::skeleton::ik;

impl Studio {
    /// Frames the box around `pts`, with 1 cm to spare, in the viewport as last drawn (a
    /// square one before the first frame).
    pub(super) fn frame_points(&mut self, pts: &[Vec3]) {
        let lo = pts.iter().fold(Vec3::INFINITY, |a, &p| a.min(p));
        let hi = pts.iter().fold(Vec3::NEG_INFINITY, |a, &p| a.max(p));
        let pad = Vec3::splat(0.01);
        let aspect = self
            .view_rect
            .map_or(1.0, |r| r.width() / r.height().max(1.0));
        self.session.camera.fit(lo - pad, hi + pad, aspect);
    }

    /// Frames every hand of the scene: the meshes shown, or the keypoints of a hand not yet
    /// posed.
    pub(super) fn frame_scene(&mut self) {
        let mut pts: Vec<Vec3> = match &self.mesh {
            Some(m) => m.mesh.positions.clone(),
            None => self.session.keypoints.to_vec(),
        };
        if let Some(o) = &self.session.other {
            match self.other_posed() {
                Some(m) => pts.extend(&m.mesh.positions),
                None => pts.extend(o.keypoints),
            }
        }
        self.frame_points(&pts);
    }

    /// Frames the selected keypoint's finger (the edited hand without a selection).
    pub(super) fn frame_selected(&mut self) {
        let Some(k) = self.tool.selected else {
            let pts: Vec<Vec3> = match &self.mesh {
                Some(m) => m.mesh.positions.clone(),
                None => self.session.keypoints.to_vec(),
            };
            return self.frame_points(&pts);
        };
        let pts: Vec<Vec3> = match ik::finger_joint(k) {
            Some((f, _)) => (0..4)
                .map(|j| self.session.keypoints[f.keypoint(j)])
                .collect(),
            None => self.session.keypoints.to_vec(),
        };
        self.frame_points(&pts);
    }

    /// The start-up view: the back of the hand from a little above and the thumb side.
    pub(super) fn home_view(&mut self) {
        self.standard_view(StandardView::ThreeQuarter);
    }

    /// Turns the camera to one of the standard views of the edited hand.
    pub(super) fn standard_view(&mut self, view: StandardView) {
        let Some(s) = self.skeleton() else { return };
        let (dorsal, lateral) = palm_axes(&s);
        view.apply(&mut self.session.camera, dorsal, lateral, s.hand());
    }
}

//! From the session to the mesh shown: the session's skeleton, its shape code γ (`None` in LBS
//! mode), and re-posing the mesh once a frame when the session changed (at the coarse level
//! of detail while a drag, a fit or playback runs, refined when it ends).

use super::Studio;
use crate::skeleton::Skeleton;
use crate::studio::Mode;

impl Studio {
    /// The session's skeleton (`None` when the keypoints are not a valid hand).
    pub(super) fn skeleton(&self) -> Option<Skeleton> {
        Skeleton::new(self.session.keypoints, self.session.hand).ok()
    }

    /// The shape code for the current session (`None` in LBS mode).
    pub(super) fn gamma(&self) -> Option<Vec<f32>> {
        if self.mode == Mode::Lbs {
            return None;
        }
        let model = self.poser.model.as_ref()?;
        let base = self.session.code.as_ref().or_else(|| {
            self.session
                .identity
                .and_then(|i| model.weights.codes.get(i))
        });
        Some(
            self.shape_space
                .code(&self.session.shape, base.map(Vec::as_slice)),
        )
    }

    /// Re-poses the mesh if the session changed (coarse while dragging).
    pub(super) fn update_mesh(&mut self) {
        let coarse = self.tool.dragging().is_some() || self.fit.is_some() || self.player.playing;
        // A coarse mesh left from a drag, a fit or playback is refined once they end.
        let refine = !coarse && self.mesh.as_ref().is_some_and(|m| m.coarse);
        if !self.dirty && !refine {
            return;
        }
        let gamma = self.gamma();
        match self.poser.pose(
            &self.session.keypoints,
            self.session.hand,
            gamma.as_deref(),
            coarse,
        ) {
            Ok(m) => {
                self.mesh = Some(m);
                self.heat = None;
                if let Some((text, true)) = &self.status
                    && text.starts_with("pose:")
                {
                    self.status = None;
                }
            }
            Err(e) => self.set_status(format!("pose: {e}"), true),
        }
        self.dirty = false;
    }
}

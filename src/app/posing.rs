//! From the session to the meshes shown: the edited hand's skeleton, a hand's shape code γ
//! (empty without a model; the mode says whether it is used), and re-posing the meshes once a frame when the session changed (at
//! the coarse level of detail while a drag, a fit or playback runs, refined when it ends): the
//! edited hand's when it is marked dirty, the other hand's when its pose, shape or the model
//! changed since it was posed.

use glam::Vec3;

use super::Studio;
use crate::hand::Hand;
use crate::skeleton::{NUM_KEYPOINTS, Skeleton};
use crate::studio::{Mode, PosedHand};

/// What the other hand's mesh was posed from: re-posed when this changes.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct PosedFrom {
    keypoints: [Vec3; NUM_KEYPOINTS],
    hand: Hand,
    gamma: Vec<f32>,
    mode: Mode,
}

/// What the other hand's mesh was last posed from, and the mesh (`None` when posing failed).
pub(super) type OtherMesh = Option<(PosedFrom, Option<PosedHand>)>;

impl Studio {
    /// The session's skeleton (`None` when the keypoints are not a valid hand).
    pub(super) fn skeleton(&self) -> Option<Skeleton> {
        Skeleton::new(self.session.keypoints, self.session.hand).ok()
    }

    /// The edited hand's shape code (empty without a model).
    pub(super) fn gamma(&self) -> Vec<f32> {
        let s = &self.session;
        self.gamma_of(&s.shape, s.identity, s.code.as_deref())
    }

    /// The other hand's shape code (empty without a model or without another hand).
    pub(super) fn other_gamma(&self) -> Vec<f32> {
        let Some(o) = self.session.other.as_ref() else {
            return Vec::new();
        };
        self.gamma_of(&o.shape, o.identity, o.code.as_deref())
    }

    /// The other hand's mesh on screen.
    pub(super) fn other_posed(&self) -> Option<&PosedHand> {
        self.other_mesh.as_ref().and_then(|(_, m)| m.as_ref())
    }

    /// The shape code for slider values `shape` on the base `code`, else training identity
    /// `identity`, else the mean (empty without a model).
    fn gamma_of(&self, shape: &[f32], identity: Option<usize>, code: Option<&[f32]>) -> Vec<f32> {
        let Some(model) = self.poser.model.as_ref() else {
            return Vec::new();
        };
        let base = code.or_else(|| {
            identity
                .and_then(|i| model.weights.codes.get(i))
                .map(Vec::as_slice)
        });
        self.shape_space.code(shape, base)
    }

    /// Re-poses the meshes if the session changed (coarse while dragging).
    pub(super) fn update_mesh(&mut self) {
        let coarse = self.tool.dragging().is_some() || self.fit.is_some() || self.player.playing;
        self.update_other_mesh(coarse);
        // A coarse mesh left from a drag, a fit or playback is refined once they end.
        let refine = !coarse && self.mesh.as_ref().is_some_and(|m| m.coarse);
        if !self.dirty && !refine {
            return;
        }
        let gamma = self.gamma();
        match self.poser.pose(
            &self.session.keypoints,
            self.session.hand,
            self.mode,
            &gamma,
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

    /// Re-poses the other hand's mesh if its pose, shape or the model changed since it was
    /// posed, or refines a coarse one; drops it when there is no other hand.
    fn update_other_mesh(&mut self, coarse: bool) {
        let Some(o) = &self.session.other else {
            self.other_mesh = None;
            return;
        };
        let from = PosedFrom {
            keypoints: o.keypoints,
            hand: o.hand,
            gamma: self.other_gamma(),
            mode: self.mode,
        };
        let refine = !coarse
            && self
                .other_mesh
                .as_ref()
                .is_some_and(|(_, m)| m.as_ref().is_some_and(|m| m.coarse));
        if !refine && self.other_mesh.as_ref().is_some_and(|(f, _)| *f == from) {
            return;
        }
        match self
            .poser
            .pose(&from.keypoints, from.hand, from.mode, &from.gamma, coarse)
        {
            Ok(m) => self.other_mesh = Some((from, Some(m))),
            Err(e) => {
                self.set_status(format!("pose ({} hand): {e}", from.hand), true);
                self.other_mesh = Some((from, None));
            }
        }
    }
}

//! Edits of the session as the panels, menus and shortcuts ask for them: the undoable-edit
//! wrapper, undo and redo, mirroring, the named presets, and the status message. Mouse drags
//! are in [`super::interact`]; fits in [`super::jobs`].

use super::Studio;
use crate::skeleton::kinematics::NamedPose;
use crate::studio::Session;

impl Studio {
    /// Records the current session for undo, then applies `edit`.
    pub(super) fn edit(&mut self, edit: impl FnOnce(&mut Session)) {
        let before = self.session.clone();
        edit(&mut self.session);
        if self.session != before {
            self.history.record(before);
            self.dirty = true;
        }
    }

    /// Shows `text` in the status bar (red when `error`).
    pub(super) fn set_status(&mut self, text: impl Into<String>, error: bool) {
        self.status = Some((text.into(), error));
    }

    /// Steps back to the session before the last edit.
    pub(super) fn undo(&mut self) {
        if let Some(s) = self.history.undo(&self.session) {
            self.session = s;
            self.dirty = true;
        }
    }

    /// Steps forward again after an undo.
    pub(super) fn redo(&mut self) {
        if let Some(s) = self.history.redo(&self.session) {
            self.session = s;
            self.dirty = true;
        }
    }

    /// Mirrors the scene left/right (every hand's keypoints, clip keyframes and side, and the
    /// camera), as one edit.
    pub(super) fn mirror(&mut self) {
        self.edit(Session::mirror_scene);
    }

    /// Poses the edited hand as preset `p` (mirrored for a left hand), as one edit. With two
    /// hands the preset keeps the hand's wrist where it is, so the hands stay apart.
    pub(super) fn apply_preset(&mut self, p: NamedPose) {
        let rest = self.poser.template.rest.clone();
        let hand = self.session.hand;
        let mut kp = p.keypoints(&rest).map(|q| hand.mirror_point(q));
        if self.session.other.is_some() {
            let shift = self.session.keypoints[0] - kp[0];
            kp = kp.map(|q| q + shift);
        }
        self.edit(|s| s.keypoints = kp);
    }
}

//! The session autosave: where it lives (`$XDG_STATE_HOME/phrit` or `~/.local/state/phrit`),
//! reading it back at start-up, and writing it at most every 2 s while the session changes and
//! once more on exit. Knows nothing of the UI beyond asking egui for a later repaint.

use std::path::PathBuf;
use std::time::{Duration, Instant};

use eframe::egui;

use crate::export;
use crate::studio::Session;

/// What the studio autosaves (and restores after a crash or restart).
#[derive(serde::Serialize, serde::Deserialize)]
pub(super) struct Autosave {
    /// The pose, hand, shape and camera.
    pub(super) session: Session,
    /// The recent-files list, newest first.
    pub(super) recent: Vec<PathBuf>,
}

/// Where the session is autosaved: `$XDG_STATE_HOME/phrit` or `~/.local/state/phrit`.
fn autosave_path() -> Option<PathBuf> {
    let base = std::env::var_os("XDG_STATE_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".local/state")))?;
    Some(base.join("phrit").join("studio-session.json"))
}

/// The autosaved session, if `enabled` and one can be read.
pub(super) fn restore(enabled: bool) -> Option<Autosave> {
    enabled
        .then(autosave_path)
        .flatten()
        .and_then(|p| std::fs::read(p).ok())
        .and_then(|b| serde_json::from_slice(&b).ok())
}

/// When the session was last written, and what.
pub(super) struct Autosaver {
    /// Whether the session is written at all (see `StudioOptions::no_autosave`).
    enabled: bool,
    /// What was last written.
    saved: Option<(Session, Vec<PathBuf>)>,
    /// When a write was last due.
    last: Instant,
}

impl Autosaver {
    /// An autosaver that writes only when `enabled`.
    pub(super) fn new(enabled: bool) -> Self {
        Autosaver {
            enabled,
            saved: None,
            last: Instant::now(),
        }
    }

    /// Writes the session (pose, shape, view) and recent files every 2 s when they changed.
    /// Saves the session at most every 2 s while it changes; a pending save wakes the app up
    /// by itself, so an edit is on disk 2 s later even if nothing else happens.
    pub(super) fn tick(
        &mut self,
        ctx: &egui::Context,
        session: &Session,
        recent: &[PathBuf],
        dragging: bool,
    ) {
        let current = (session.clone(), recent.to_vec());
        if self.saved.as_ref() == Some(&current) {
            return;
        }
        let wait = 2.0 - self.last.elapsed().as_secs_f32();
        if wait > 0.0 || dragging {
            ctx.request_repaint_after(Duration::from_secs_f32(wait.max(0.1)));
            return;
        }
        self.write(session, recent);
    }

    /// Writes the session to the autosave file now (when it changed).
    pub(super) fn write(&mut self, session: &Session, recent: &[PathBuf]) {
        let current = (session.clone(), recent.to_vec());
        if self.saved.as_ref() == Some(&current) {
            return;
        }
        self.last = Instant::now();
        let Some(path) = autosave_path().filter(|_| self.enabled) else {
            return;
        };
        let a = Autosave {
            session: current.0.clone(),
            recent: current.1.clone(),
        };
        if let Ok(text) = serde_json::to_vec_pretty(&a)
            && path
                .parent()
                .is_some_and(|d| std::fs::create_dir_all(d).is_ok())
            && export::write_atomic(&path, &text).is_ok()
        {
            self.saved = Some(current);
        }
    }
}

//! Long work off the UI thread: fitting the hand to a scan or to a depth image's points
//! ([`FitJob`] runs it; this file starts it, applies its progress live, makes its result one
//! undoable edit, and cancels it), and the per-vertex distance to the scan behind the error
//! heat map. The photo fit is [`super::photo`].

use std::path::{Path, PathBuf};
use std::sync::Arc;

use eframe::egui;
use glam::Vec3;

use super::Studio;
use crate::fit::{Cloud, FitOptions};
use crate::studio::fitjob::{FitJob, FitMessage};
use crate::studio::{Mode, RenderMode, Session};

/// A scan (or a depth image's points) loaded for fitting.
pub(super) struct LoadedScan {
    /// The points.
    pub(super) cloud: Arc<Cloud>,
    /// The file they came from.
    pub(super) path: PathBuf,
    /// A subsample of the points, drawn as dots.
    pub(super) dots: Vec<Vec3>,
    /// Where the points were seen from when they show one side of the hand (a depth
    /// camera's centre), for [`FitOptions::viewpoint`].
    pub(super) viewpoint: Option<Vec3>,
}

impl LoadedScan {
    /// `cloud` from `path`, with a subsample of about 4,000 dots.
    pub(super) fn new(cloud: Cloud, path: &Path, viewpoint: Option<Vec3>) -> LoadedScan {
        let step = (cloud.points.len() / 4000).max(1);
        let dots: Vec<Vec3> = cloud.points.iter().step_by(step).copied().collect();
        LoadedScan {
            cloud: Arc::new(cloud),
            path: path.to_path_buf(),
            dots,
            viewpoint,
        }
    }
}

impl Studio {
    /// Loads a scan (PLY/OBJ) and fits the hand to it in the background.
    pub(super) fn fit_to_scan(&mut self, path: &Path, ctx: &egui::Context) {
        match Cloud::load(path, 1.0) {
            Ok(cloud) => {
                let scan = LoadedScan::new(cloud, path, None);
                self.frame_points(&scan.dots);
                self.scan = Some(scan);
                self.show_scan = true;
                self.start_fit(ctx);
            }
            Err(e) => self.set_status(format!("fit: {e}"), true),
        }
    }

    /// Starts a fit of the current hand to the loaded scan, from the current pose when it
    /// already lies near the scan, else from scratch.
    pub(super) fn start_fit(&mut self, ctx: &egui::Context) {
        self.start_fit_from(ctx, self.session.clone());
    }

    /// [`Self::start_fit`], with `before` the session that undo (and a cancel) return to.
    pub(super) fn start_fit_from(&mut self, ctx: &egui::Context, before: Session) {
        let Some(LoadedScan {
            cloud,
            path,
            viewpoint,
            ..
        }) = &self.scan
        else {
            return;
        };
        if let Some((job, _, _)) = &self.fit {
            job.cancel();
        }
        let near = self.mesh.as_ref().is_some_and(|m| {
            let d = crate::studio::fitjob::distances_mm(&m.mesh.positions, cloud);
            d.iter().sum::<f32>() / d.len().max(1) as f32 <= 10.0
        });
        let opts = FitOptions {
            hand: self.session.hand,
            keypoints: near.then_some(self.session.keypoints),
            ..viewpoint.map_or_else(FitOptions::default, FitOptions::seen_from)
        };
        let model = match self.mode {
            Mode::Phrit => self.poser.model.clone(),
            Mode::Lbs => None,
        };
        let ctx2 = ctx.clone();
        let job = FitJob::start(
            cloud.clone(),
            self.poser.template.clone(),
            model,
            crate::engine::DRAG_RESOLUTION,
            opts,
            Box::new(move || ctx2.request_repaint()),
        );
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().to_string())
            .unwrap_or_default();
        self.fit = Some((job, before, format!("fitting {name}…")));
    }

    /// Forgets the scan (File › Close scan), leaving the error mode for the shaded one.
    pub(super) fn close_scan(&mut self) {
        self.scan = None;
        self.heat = None;
        if self.render_mode == RenderMode::Error {
            self.render_mode = RenderMode::Shaded;
        }
    }

    /// Applies the fit thread's messages: live keypoints and γ while it runs; at the end, the
    /// result as one undoable edit (or the session before the fit, when cancelled or failed).
    pub(super) fn poll_fit(&mut self) {
        let Some((job, _, _)) = &self.fit else { return };
        for msg in job.poll() {
            match msg {
                FitMessage::Progress {
                    stage,
                    step,
                    steps,
                    energy,
                    keypoints,
                    gamma,
                } => {
                    self.session.keypoints = keypoints;
                    if !gamma.is_empty() {
                        self.session.code = Some(gamma);
                        self.session.shape = vec![0.0; self.session.shape.len()];
                    }
                    self.dirty = true;
                    if let Some((_, _, line)) = &mut self.fit {
                        *line = format!("{stage} {}/{steps} · energy {energy:.3}", step + 1);
                    }
                }
                FitMessage::Done(result) => {
                    let Some((_, before, _)) = self.fit.take() else {
                        return;
                    };
                    match result {
                        Ok(r) => {
                            self.session.keypoints = r.keypoints;
                            if let Some(g) = r.gamma {
                                self.session.code = Some(g);
                                self.session.shape = vec![0.0; self.session.shape.len()];
                            }
                            self.history.record(before);
                            // A depth image shows one side: the unseen back's distance to it
                            // would read as error.
                            let one_sided =
                                self.scan.as_ref().is_some_and(|s| s.viewpoint.is_some());
                            if !one_sided {
                                self.render_mode = RenderMode::Error;
                            }
                            self.show_scan = false;
                            self.set_status(
                                format!(
                                    "fitted in {:.1} s ({} steps from {}); undo returns to the pose before",
                                    r.seconds, r.iterations, r.hypothesis
                                ),
                                false,
                            );
                        }
                        Err(e) => {
                            self.session = before;
                            match e {
                                None => self.set_status("fit cancelled", false),
                                Some(e) => self.set_status(format!("fit: {e}"), true),
                            }
                        }
                    }
                    self.dirty = true;
                    return;
                }
            }
        }
    }

    /// In the error mode, computes the mesh's distance to the scan once per posed mesh.
    pub(super) fn refresh_heat(&mut self) {
        if self.render_mode == RenderMode::Error
            && self.heat.is_none()
            && let (Some(scan), Some(m)) = (&self.scan, &self.mesh)
        {
            self.heat = Some(crate::studio::fitjob::distances_mm(
                &m.mesh.positions,
                &scan.cloud,
            ));
        }
    }
}

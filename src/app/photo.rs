//! The photo view's behaviour: *Fit to photo* (the 2D fit on a [`PhotoFitJob`], its result one
//! undoable edit of the edited hand, in the photo's camera coordinates), *Fit to depth* (the
//! depth image's points on the scan fit's [`super::jobs`] path, seen from the camera), the
//! picture behind the viewport ([`Backdrop`]), entering the view through its camera and
//! closing it. The windows that collect the files are [`super::photo_window`] and
//! [`super::depth_window`]; the right panel's Photo section is [`super::photo_panel`].

use eframe::egui;
use glam::Vec3;

use super::Studio;
use super::jobs::LoadedScan;
use super::viewport::BackdropDraw;
use crate::camera::orbit::letterbox;
use crate::fit::inputs::{DepthFiles, PhotoFiles, read_depth_input};
use crate::skeleton::NUM_KEYPOINTS;
use crate::studio::photojob::PhotoFitJob;
use crate::studio::{Backdrop, BackdropKind};

impl Studio {
    /// Shows the Fit to photo and Fit to depth windows and starts the fit they ask for.
    pub(super) fn photo_windows(&mut self, ctx: &egui::Context) {
        let busy = self.fit.is_some() || self.photo_fit.is_some();
        if let Some(files) = self.photo_window.show(ctx, busy) {
            self.fit_to_photo(&files, ctx);
        }
        if let Some(files) = self.depth_window.show(ctx, busy) {
            self.fit_to_depth(&files, ctx);
        }
    }

    /// Fits the edited hand to a photo's 2D keypoints in the background (as File › Fit to
    /// photo… does); the result is applied on a later frame, when the fit ends.
    pub fn fit_to_photo(&mut self, files: &PhotoFiles, ctx: &egui::Context) {
        if self.fit.is_some() || self.photo_fit.is_some() {
            return self.set_status("a fit is running: fit the photo when it ends", true);
        }
        self.photo_window.error = None;
        let proportions = match self.proportions() {
            Ok(p) => p,
            Err(e) => return self.set_status(e, true),
        };
        let ctx2 = ctx.clone();
        self.photo_fit = Some(PhotoFitJob::start(
            files.clone(),
            self.poser.template.rest.clone(),
            proportions,
            Box::new(move || ctx2.request_repaint()),
        ));
        let name = super::photo_window::file_label(Some(&files.keypoints), "");
        self.set_status(format!("fitting the photo's keypoints ({name})…"), false);
    }

    /// Applies a finished photo fit: the photo becomes the backdrop, the fitted pose the
    /// edited hand's (of the fitted side) as one undoable edit, and the view looks through the
    /// photo's camera. An error goes to the window and the status bar, the session untouched.
    pub(super) fn poll_photo_fit(&mut self) {
        let Some(result) = self.photo_fit.as_ref().and_then(PhotoFitJob::poll) else {
            return;
        };
        let Some(job) = self.photo_fit.take() else {
            return;
        };
        let (input, fit) = match result {
            Ok(r) => r,
            Err(e) => {
                self.photo_window.error = Some(e.clone());
                return self.set_status(format!("fit to photo: {e}"), true);
            }
        };
        let picture = input.photo.clone().unwrap_or_else(|| {
            image::RgbImage::from_pixel(
                input.camera.width,
                input.camera.height,
                image::Rgb([60, 60, 60]),
            )
        });
        let name = job
            .files
            .image
            .as_deref()
            .map_or_else(|| input.keypoints_name.clone(), |p| p.display().to_string());
        let mut backdrop = Backdrop::new(picture, input.camera, name, BackdropKind::Photo);
        let weights = input.keypoints.weights(input.min_confidence);
        backdrop.keypoints = (0..NUM_KEYPOINTS)
            .filter(|&k| weights[k] > 0.0)
            .map(|k| input.keypoints.points[k])
            .collect();
        let view = backdrop.view(mean_depth(&fit.keypoints));
        self.set_backdrop(backdrop);
        let before = self.session.clone();
        if self.session.hand != fit.hand && !self.session.switch_hand() {
            // One hand in the scene: it becomes the photo's side.
            self.session.hand = fit.hand;
        }
        self.session.keypoints = fit.keypoints;
        self.session.camera = view;
        self.tool.selected = None;
        self.history.record(before);
        self.dirty = true;
        self.photo_window.open = false;
        self.set_status(
            format!(
                "fitted the {} hand to {} ({} keypoints{}) in {:.2} s: mean reprojection {:.1} px; undo returns to the pose before",
                fit.hand,
                input.keypoints_name,
                weights.iter().filter(|w| **w > 0.0).count(),
                input
                    .notes
                    .iter()
                    .map(|n| format!("; {n}"))
                    .collect::<String>(),
                fit.seconds,
                fit.mean_reprojection_px
            ),
            false,
        );
    }

    /// Fits the edited hand to a depth image's points in the background (as File › Fit to
    /// depth… does): the depth's picture becomes the backdrop and the view looks through its
    /// camera while the fit runs; undo (or a cancel) returns to the session before.
    pub fn fit_to_depth(&mut self, files: &DepthFiles, ctx: &egui::Context) {
        if self.fit.is_some() || self.photo_fit.is_some() {
            return self.set_status("a fit is running: fit the depth image when it ends", true);
        }
        let input = match read_depth_input(files) {
            Ok(i) => i,
            Err(e) => {
                self.depth_window.error = Some(e.to_string());
                return self.set_status(format!("fit to depth: {e}"), true);
            }
        };
        self.depth_window.error = None;
        self.depth_window.open = false;
        let name = files.depth.display().to_string();
        let backdrop = Backdrop::new(
            input.depth.to_rgb(),
            input.camera,
            name,
            BackdropKind::Depth,
        );
        let depth = input.cloud.points.iter().map(|p| p.z).sum::<f32>()
            / input.cloud.points.len().max(1) as f32;
        let before = self.session.clone();
        self.session.camera = backdrop.view(depth);
        self.set_backdrop(backdrop);
        self.scan = Some(LoadedScan::new(input.cloud, &files.depth, Some(Vec3::ZERO)));
        self.show_scan = true;
        self.start_fit_from(ctx, before);
    }

    /// Puts `backdrop` behind the viewport (uploaded on the next frame).
    pub(super) fn set_backdrop(&mut self, backdrop: Backdrop) {
        self.backdrop = Some(backdrop);
        self.backdrop_uploaded = false;
    }

    /// Looks through the picture's camera again (View › Photo view, `P`); not an edit.
    pub(super) fn photo_view(&mut self) {
        match &self.backdrop {
            Some(b) => self.session.camera = b.view(mean_depth(&self.session.keypoints)),
            None => self.set_status("no photo: File › Fit to photo… or Fit to depth…", true),
        }
    }

    /// Whether the viewport looks through the picture's camera, with the picture behind.
    pub fn in_photo_view(&self) -> bool {
        self.backdrop
            .as_ref()
            .is_some_and(|b| b.seen_by(&self.session.camera))
    }

    /// Removes the picture (File › Close photo); the view stays where it is, as an orbit view.
    pub(super) fn close_photo(&mut self) {
        self.backdrop = None;
        self.backdrop_uploaded = false;
        self.session.camera.lens = None;
    }

    /// Before the frame's render: uploads a new picture once, drops a lens whose picture is
    /// gone (after Close photo, or an undo to another photo's view), and says how to draw the
    /// picture in a viewport of `aspect` when looking through its camera.
    pub(super) fn prepare_backdrop(&mut self, aspect: f32) -> Option<BackdropDraw> {
        if !self.backdrop_uploaded {
            if let Some(v) = &mut self.viewport {
                v.set_backdrop(self.backdrop.as_ref().map(|b| &b.image));
            }
            self.backdrop_uploaded = true;
        }
        if self.session.camera.lens.is_some() && !self.in_photo_view() {
            self.session.camera.lens = None;
        }
        let b = self.backdrop.as_ref().filter(|_| self.in_photo_view())?;
        Some(BackdropDraw {
            half: letterbox(b.camera.width as f32 / b.camera.height as f32, aspect),
            opacity: b.opacity,
        })
    }

    /// Paints the photo view's marks over the viewport drawn in `rect`: the fitted 2D
    /// keypoints (green) in the photo view, and a line saying how to get back to it.
    pub(super) fn paint_photo_marks(&self, painter: &egui::Painter, rect: egui::Rect) {
        let Some(b) = &self.backdrop else { return };
        let text = if self.in_photo_view() {
            let (w, h) = (b.camera.width as f32, b.camera.height as f32);
            let (origin, size) = photo_frame(b, rect);
            for (i, p) in b.keypoints.iter().enumerate() {
                let s = origin + egui::vec2(p.x / w * size.x, p.y / h * size.y);
                let c = b.confidence.get(i).copied().unwrap_or(1.0);
                painter.circle_stroke(s, 3.0, egui::Stroke::new(1.5, confidence_colour(c)));
            }
            "photo view: orbiting leaves it, P returns"
        } else {
            "P: back to the photo view"
        };
        painter.text(
            rect.left_top() + egui::vec2(8.0, 8.0),
            egui::Align2::LEFT_TOP,
            text,
            egui::FontId::proportional(13.0),
            egui::Color32::from_gray(200),
        );
    }
}

/// Where the photo view draws `b`'s picture in a viewport of `rect`, letterboxed: its top-left
/// corner and size (window points).
pub(super) fn photo_frame(b: &Backdrop, rect: egui::Rect) -> (egui::Pos2, egui::Vec2) {
    let (w, h) = (b.camera.width as f32, b.camera.height as f32);
    let half = letterbox(w / h, rect.width() / rect.height().max(1.0));
    let size = egui::vec2(half.x * rect.width(), half.y * rect.height());
    (rect.center() - size / 2.0, size)
}

/// A keypoint mark's colour: green when fully confident, through yellow to red at 0.5 and
/// below (the detector's presence; a keypoint outside the picture has half).
pub(super) fn confidence_colour(c: f32) -> egui::Color32 {
    let t = ((c - 0.5) / 0.5).clamp(0.0, 1.0);
    let r = (230.0 * (1.0 - t) + 40.0 * t) as u8;
    let g = (60.0 * (1.0 - t) + 220.0 * t) as u8;
    egui::Color32::from_rgb(r, g, 60)
}

/// The mean depth (camera z) of `keypoints`.
pub(super) fn mean_depth(keypoints: &[Vec3; NUM_KEYPOINTS]) -> f32 {
    keypoints.iter().map(|p| p.z).sum::<f32>() / NUM_KEYPOINTS as f32
}

//! *File › Find a hand in a box…*: for a hand the palm detector misses, the user drags a box
//! around it on the photo (in the photo view); the landmark model looks in the box alone
//! ([`crate::detector::Detector::hand_in_box`]) on a [`DetectPhotoJob`], and the hand found
//! replaces the scene's hand of its side, the other hand kept (one edit). On a video the box
//! is drawn on its first frame and the video is tracked again with the hand in it followed
//! from there (with the box drawn before, if any: two hands at most). Esc, or leaving the
//! photo view, puts the box away.

use eframe::egui;
use glam::Vec2;

use super::Studio;
use super::photo::photo_frame;
use crate::detector::HandBox;
use crate::studio::photojob::{DetectPhotoJob, DetectedPhoto, PhotoSource};

/// Why there is nothing to draw a box on.
const NOT_BOXABLE: &str = "find a hand in a box: open a photo or a video first (File › Open photo… or Open video…; not a depth picture)";

/// The most boxes a video is tracked with (one per side).
const MAX_VIDEO_BOXES: usize = 2;

/// The box tool: whether the next drag on the photo draws a box, and the drag's start.
#[derive(Debug, Default)]
pub(super) struct BoxTool {
    /// Whether a drag on the photo draws a box (set by the menu item).
    pub(super) armed: bool,
    /// Where the drag began (window points).
    start: Option<egui::Pos2>,
    /// Where the pointer is now, while dragging.
    end: Option<egui::Pos2>,
}

impl Studio {
    /// Arms the box tool (File › Find a hand in a box…): the photo view must be showing a
    /// photo or a video (whose first frame it then shows).
    pub(super) fn arm_hand_box(&mut self) {
        if !self.boxable() {
            return self.set_status(NOT_BOXABLE, true);
        }
        if self.video.as_ref().is_some_and(|v| !v.on_first_frame()) {
            self.seek(0);
            self.follow_video_frame();
        }
        if !self.in_photo_view() {
            self.photo_view();
        }
        self.hand_box = BoxTool {
            armed: true,
            ..BoxTool::default()
        };
        self.set_status("drag a box around a hand on the photo (Esc: cancel)", false);
    }

    /// Whether a photo or a video's frame is shown that a box can be drawn on (not a depth
    /// picture).
    pub(super) fn boxable(&self) -> bool {
        let keypoints_only = self.video.as_ref().is_some_and(|v| v.video.from_keypoints);
        !keypoints_only
            && self
                .backdrop
                .as_ref()
                .is_some_and(|b| b.kind == crate::studio::BackdropKind::Photo)
    }

    /// While the box tool is armed, takes the viewport's drag (`response` over `rect`) and
    /// returns true; on release the box goes to [`Studio::find_hand_in_box`].
    pub(super) fn hand_box_input(
        &mut self,
        ui: &egui::Ui,
        response: &egui::Response,
        rect: egui::Rect,
    ) -> bool {
        if !self.hand_box.armed {
            return false;
        }
        if ui.input(|i| i.key_pressed(egui::Key::Escape)) || !self.in_photo_view() {
            self.hand_box = BoxTool::default();
            self.set_status("no box drawn", false);
            return true;
        }
        let pointer = response.interact_pointer_pos();
        if response.drag_started() {
            self.hand_box.start = pointer;
        }
        if response.dragged() {
            self.hand_box.end = pointer.or(self.hand_box.end);
        }
        if response.drag_stopped() {
            let (start, end) = (self.hand_box.start, pointer.or(self.hand_box.end));
            self.hand_box = BoxTool::default();
            let (Some(a), Some(b), Some(photo)) = (start, end, &self.backdrop) else {
                return true;
            };
            let (origin, size) = photo_frame(photo, rect);
            let (w, h) = (photo.camera.width as f32, photo.camera.height as f32);
            let px = |p: egui::Pos2| {
                let t = (p - origin) / size;
                Vec2::new(t.x * w, t.y * h)
            };
            let found = HandBox::new(px(a), px(b));
            match found {
                Ok(hand_box) => self.find_hand_in_box(hand_box, ui.ctx()),
                Err(e) => self.set_status(format!("find a hand in a box: {e}"), true),
            }
        }
        true
    }

    /// Draws the box being dragged.
    pub(super) fn paint_hand_box(&self, painter: &egui::Painter) {
        if let (Some(a), Some(b)) = (self.hand_box.start, self.hand_box.end) {
            painter.rect_stroke(
                egui::Rect::from_two_pos(a, b),
                0.0,
                egui::Stroke::new(1.5, egui::Color32::from_rgb(255, 200, 40)),
                egui::StrokeKind::Middle,
            );
        }
    }

    /// Looks for a hand in `hand_box` (the shown photo's pixels) in the background; the hand
    /// found replaces the scene's hand of its side when it ends.
    pub fn find_hand_in_box(&mut self, hand_box: HandBox, ctx: &egui::Context) {
        let Some(b) = self.backdrop.as_ref().filter(|_| self.boxable()) else {
            return self.set_status(NOT_BOXABLE, true);
        };
        if self.fitting() {
            return self.set_status("busy: find the hand when the running job ends", true);
        }
        if let Some(v) = &self.video {
            if !v.on_first_frame() {
                return self.set_status(
                    "find a hand in a box: draw it on the video's first frame",
                    true,
                );
            }
            let mut boxes = v.video.boxes.clone();
            boxes.push(hand_box);
            let drop = boxes.len().saturating_sub(MAX_VIDEO_BOXES);
            boxes.drain(..drop);
            let path = v.video.path.clone();
            return self.track_video(&path, boxes, ctx);
        }
        let proportions = match self.proportions() {
            Ok(p) => p.into_iter().collect(),
            Err(e) => return self.set_status(e, true),
        };
        let ctx2 = ctx.clone();
        self.detect_job = Some(DetectPhotoJob::start(
            PhotoSource::Boxed {
                image: b.image.clone(),
                camera: b.camera,
                name: b.name.clone(),
                boxes: vec![hand_box],
            },
            self.poser.template.rest.clone(),
            proportions,
            Box::new(move || ctx2.request_repaint()),
        ));
        self.set_status(format!("finding the hand in the box {hand_box}…"), false);
    }

    /// The hand found in a box joins the scene: it replaces the hand of its side, the other
    /// hand kept (one edit); its landmarks are marked on the photo.
    pub(super) fn apply_boxed(&mut self, found: DetectedPhoto) {
        let Some(f) = found.hands.first() else {
            return self.set_status("no hand in the box", true);
        };
        let side = f.fit.hand;
        let mut poses = vec![(side, f.fit.keypoints)];
        // The other side's hand stays where it came from this photo (its landmarks are
        // marked on it), not where it is a hand of the scene from before the photo.
        let s = &self.session;
        let from_photo = self
            .backdrop
            .as_ref()
            .is_some_and(|b| !b.keypoints.is_empty());
        if from_photo && s.hand != side {
            poses.push((s.hand, s.keypoints));
        } else if let Some(o) = s.other.as_ref().filter(|o| from_photo && o.hand != side) {
            poses.push((o.hand, o.keypoints));
        }
        if let Some(b) = &mut self.backdrop {
            keep_marks_of(b, poses.get(1).map(|p| &p.1));
            b.keypoints.extend(f.detected.points());
            b.confidence.extend(f.detected.confidence());
        }
        let presence = f.detected.presence;
        let px = f.fit.mean_reprojection_px;
        self.edit(|s| {
            s.set_poses(&poses);
            s.timeline = None;
        });
        self.tool.selected = None;
        self.set_status(
            format!(
                "{}: found and fitted the {side} hand in the box (presence {presence:.2}, {px:.1} px); undo returns to the scene before",
                found.name
            ),
            false,
        );
    }
}

/// Keeps of the photo's marks (21 per hand) only the hand's whose marks lie nearest `kept`'s
/// projection (none when no hand is kept).
fn keep_marks_of(
    b: &mut crate::studio::Backdrop,
    kept: Option<&[glam::Vec3; crate::skeleton::NUM_KEYPOINTS]>,
) {
    let n = crate::skeleton::NUM_KEYPOINTS;
    let chunk = kept.and_then(|k| {
        let projected: Vec<Option<Vec2>> = k.iter().map(|p| b.camera.project(*p)).collect();
        let cost = |c: &[Vec2]| {
            c.iter()
                .zip(&projected)
                .filter_map(|(m, p)| p.map(|p| m.distance(p)))
                .sum::<f32>()
        };
        (0..b.keypoints.len() / n).min_by(|&i, &j| {
            cost(&b.keypoints[i * n..(i + 1) * n])
                .total_cmp(&cost(&b.keypoints[j * n..(j + 1) * n]))
        })
    });
    let (points, confidence) = match chunk {
        Some(i) => (
            b.keypoints[i * n..(i + 1) * n].to_vec(),
            b.confidence
                .get(i * n..(i + 1) * n)
                .map(<[f32]>::to_vec)
                .unwrap_or_default(),
        ),
        None => (Vec::new(), Vec::new()),
    };
    b.keypoints = points;
    b.confidence = confidence;
}

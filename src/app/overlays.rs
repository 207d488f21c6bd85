//! What egui paints over the viewport's image, without depth: the scan's points, the skeleton
//! (bones and keypoint handles, coloured by selection, hover and joint limits; the other
//! hand's bones faint, without handles), keypoint labels and the parts' LCS triads. Which of them are drawn is [`Overlays`]; the renderer's own lines
//! (grid, wireframe) are in [`super::scene`].

use eframe::egui;
use egui::{Color32, Pos2, Stroke};
use glam::{Vec2, Vec3};

use super::interact::Tool;
use super::overlays_panel::Overlays;
use crate::camera::OrbitCamera;
use crate::skeleton::topology::{BONES, KEYPOINT_NAMES};
use crate::skeleton::{NUM_PARTS, Skeleton, limits};
use crate::studio::Session;

/// Window position of world point `p` in a viewport drawn in `rect` (`None` behind the
/// camera).
pub(super) fn to_screen(camera: &OrbitCamera, p: Vec3, rect: egui::Rect) -> Option<Pos2> {
    let s = camera.project(p, Vec2::new(rect.width(), rect.height()))?;
    Some(Pos2::new(rect.left() + s.x, rect.top() + s.y))
}

/// Paints the scan's points (`scan`, when shown), then the overlays `shown` asks for, over the
/// viewport drawn in `rect`; `tool` gives the selected and hovered handles.
pub(super) fn paint(
    painter: &egui::Painter,
    rect: egui::Rect,
    session: &Session,
    shown: &Overlays,
    tool: &Tool,
    scan: Option<&[Vec3]>,
) {
    let to_screen = |p: Vec3| to_screen(&session.camera, p, rect);
    if let Some(dots) = scan {
        let c = Color32::from_rgba_unmultiplied(120, 200, 255, 150);
        for &p in dots {
            if let Some(s) = to_screen(p) {
                painter.circle_filled(s, 1.3, c);
            }
        }
    }
    if let (true, Some(t)) = (shown.onion, &session.timeline) {
        let (before, after) = t.neighbours();
        for (key, colour) in [
            (before, Color32::from_rgba_unmultiplied(255, 150, 90, 90)),
            (after, Color32::from_rgba_unmultiplied(110, 200, 255, 90)),
        ] {
            let Some(ghost) = key.and_then(|k| t.keys.get(&k)) else {
                continue;
            };
            for &(a, b) in &BONES {
                if let (Some(pa), Some(pb)) = (to_screen(ghost[a]), to_screen(ghost[b])) {
                    painter.line_segment([pa, pb], Stroke::new(3.0, colour));
                }
            }
        }
    }
    if let (true, Some(o)) = (shown.skeleton, &session.other) {
        // The other hand's bones, faint and without handles: a click on it edits it.
        let c = Color32::from_rgba_unmultiplied(200, 200, 215, 110);
        for &(a, b) in &BONES {
            if let (Some(pa), Some(pb)) = (to_screen(o.keypoints[a]), to_screen(o.keypoints[b])) {
                painter.line_segment([pa, pb], Stroke::new(1.5, c));
            }
        }
    }
    let kp = &session.keypoints;
    let skeleton = Skeleton::new(session.keypoints, session.hand).ok();
    let bad: Vec<usize> = skeleton
        .as_ref()
        .map(|s| limits::violations(s).iter().map(|v| v.keypoint).collect())
        .unwrap_or_default();
    if shown.skeleton {
        for &(a, b) in &BONES {
            if let (Some(pa), Some(pb)) = (to_screen(kp[a]), to_screen(kp[b])) {
                painter.line_segment([pa, pb], Stroke::new(2.0, Color32::from_rgb(230, 230, 240)));
            }
        }
        for (i, &p) in kp.iter().enumerate() {
            let Some(s) = to_screen(p) else { continue };
            let (r, fill) = if tool.selected == Some(i) {
                (7.0, Color32::from_rgb(255, 210, 40))
            } else if tool.hover == Some(i) {
                (7.0, Color32::from_rgb(120, 220, 255))
            } else if bad.contains(&i) {
                (6.0, Color32::from_rgb(240, 120, 40))
            } else {
                (5.0, Color32::from_rgb(60, 140, 255))
            };
            painter.circle(s, r, fill, Stroke::new(1.0, Color32::BLACK));
            if shown.labels {
                painter.text(
                    s + egui::vec2(8.0, -8.0),
                    egui::Align2::LEFT_BOTTOM,
                    format!("{i} {}", KEYPOINT_NAMES[i]),
                    egui::FontId::proportional(11.0),
                    Color32::WHITE,
                );
            }
        }
    }
    if let Some(s) = skeleton {
        let m = s.hand().mirror();
        for p in (0..NUM_PARTS).filter(|&p| shown.lcs[p]) {
            let l = s.lcs(p);
            let o = s.hand().mirror_point(l.origin);
            for (axis, col) in [
                (l.rotation.x_axis, Color32::RED),
                (l.rotation.y_axis, Color32::GREEN),
                (l.rotation.z_axis, Color32::from_rgb(60, 120, 255)),
            ] {
                if let (Some(a), Some(b)) = (to_screen(o), to_screen(o + m * axis * 0.015)) {
                    painter.line_segment([a, b], Stroke::new(2.0, col));
                }
            }
        }
    }
}

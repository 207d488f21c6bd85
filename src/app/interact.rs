//! Mouse input in the viewport, apart from drawing: picking a keypoint handle, the drag state
//! machine (press → drag → release, one undo step per drag), the gizmo modes that turn a drag
//! into new keypoints (IK, rotate, free with an axis lock, whole hand), the camera's orbit,
//! pan and zoom when no handle is grabbed, and a click on the other hand (which the central
//! panel turns into editing that hand).

use eframe::egui;
use egui::Pos2;
use glam::{Quat, Vec2, Vec3};

use crate::skeleton::topology::BONES;
use crate::skeleton::{NUM_KEYPOINTS, ik, limits};
use crate::studio::{EditMode, History, Session};

/// A keypoint drag in progress.
struct Drag {
    keypoint: usize,
    mode: EditMode,
    before: Session,
    start: [Vec3; NUM_KEYPOINTS],
    grab: Vec2,
    /// Offset from the grab position to the keypoint's projection.
    offset: Vec2,
}

/// The viewport's editing tool: the drag mode and its options, and the selected, hovered and
/// dragged keypoints.
pub(super) struct Tool {
    /// What a keypoint drag does (`Auto` picks per keypoint, see [`gizmo_mode`]).
    pub(super) edit_mode: EditMode,
    /// The world axis (0, 1, 2 for x, y, z) a free drag is held to, while X, Y or Z is down.
    pub(super) axis_lock: Option<usize>,
    /// Whether IK and rotate drags keep the joints inside their typical ranges.
    pub(super) clamp_limits: bool,
    /// The selected keypoint.
    pub(super) selected: Option<usize>,
    /// The keypoint under the pointer (or being dragged).
    pub(super) hover: Option<usize>,
    /// The drag in progress.
    drag: Option<Drag>,
    /// Set when a click lands on the other hand (not on a handle); the viewport takes it.
    pub(super) clicked_other: bool,
}

impl Default for Tool {
    fn default() -> Self {
        Tool {
            edit_mode: EditMode::Auto,
            axis_lock: None,
            clamp_limits: true,
            selected: None,
            hover: None,
            drag: None,
            clicked_other: false,
        }
    }
}

/// The mode a drag of keypoint `k` uses: `Auto` is IK for fingertips, whole hand for the wrist
/// and rotate for the other joints.
fn gizmo_mode(edit_mode: EditMode, k: usize) -> EditMode {
    let tip = matches!(k, 4 | 8 | 12 | 16 | 20);
    match edit_mode {
        EditMode::Auto if tip => EditMode::Ik,
        EditMode::Auto if k == 0 => EditMode::WholeHand,
        EditMode::Auto => EditMode::Rotate,
        m => m,
    }
}

/// The keypoint whose handle is within 10 points of window position `pos` in a viewport drawn
/// in `rect`, the nearest to the camera first.
fn pick(session: &Session, pos: Pos2, rect: egui::Rect) -> Option<usize> {
    let size = Vec2::new(rect.width(), rect.height());
    let local = Vec2::new(pos.x - rect.left(), pos.y - rect.top());
    let cam = &session.camera;
    session
        .keypoints
        .iter()
        .enumerate()
        .filter_map(|(i, &p)| {
            let s = cam.project(p, size)?;
            let d = s.distance(local);
            (d < 10.0).then_some((i, d, cam.eye().distance(p)))
        })
        .min_by(|a, b| (a.1 + a.2 * 10.0).total_cmp(&(b.1 + b.2 * 10.0)))
        .map(|(i, _, _)| i)
}

/// How near (points) a click must land to one of the other hand's bones to pick that hand.
const HAND_PICK: f32 = 15.0;

/// Whether window position `pos` lands on the other hand, as drawn in a viewport in `rect`:
/// within [`HAND_PICK`] of one of its bones, or inside its palm (the wrist, thumb base and four
/// finger roots).
pub(super) fn on_other_hand(session: &Session, pos: Pos2, rect: egui::Rect) -> bool {
    let Some(o) = &session.other else {
        return false;
    };
    let size = Vec2::new(rect.width(), rect.height());
    let at = Vec2::new(pos.x - rect.left(), pos.y - rect.top());
    let screen: Vec<Option<Vec2>> = o
        .keypoints
        .iter()
        .map(|&p| session.camera.project(p, size))
        .collect();
    let near_bone = BONES.iter().any(|&(a, b)| match (screen[a], screen[b]) {
        (Some(a), Some(b)) => {
            let ab = b - a;
            let t = ((at - a).dot(ab) / ab.length_squared().max(1e-9)).clamp(0.0, 1.0);
            (a + ab * t).distance(at) < HAND_PICK
        }
        _ => false,
    });
    let palm: Option<Vec<Vec2>> = [0, 2, 5, 9, 13, 17].iter().map(|&k| screen[k]).collect();
    near_bone || palm.is_some_and(|poly| inside(&poly, at))
}

/// Whether `p` is inside polygon `poly` (even-odd rule).
fn inside(poly: &[Vec2], p: Vec2) -> bool {
    let mut inside = false;
    for i in 0..poly.len() {
        let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
        if (a.y > p.y) != (b.y > p.y) && p.x < a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x) {
            inside = !inside;
        }
    }
    inside
}

impl Tool {
    /// The keypoint being dragged.
    pub(super) fn dragging(&self) -> Option<usize> {
        self.drag.as_ref().map(|d| d.keypoint)
    }

    /// Mouse interaction in the viewport: picking (only when `pickable`, i.e. the handles are
    /// drawn), keypoint drags, orbit, pan, zoom. Edits `session` (a finished drag recorded in
    /// `history`) and returns whether the mesh must be posed again.
    pub(super) fn interact(
        &mut self,
        ui: &egui::Ui,
        response: &egui::Response,
        rect: egui::Rect,
        pickable: bool,
        session: &mut Session,
        history: &mut History,
    ) -> bool {
        let mut dirty = false;
        let size = Vec2::new(rect.width(), rect.height());
        let pick_at = |s: &Session, p: Pos2| if pickable { pick(s, p, rect) } else { None };
        let pointer = response.hover_pos();
        self.hover = if self.drag.is_none() {
            pointer.and_then(|p| pick_at(session, p))
        } else {
            self.dragging()
        };
        if response.hovered() {
            let scroll = ui.input(|i| i.smooth_scroll_delta.y);
            if scroll != 0.0 {
                session.camera.zoom(scroll / 50.0);
            }
        }
        // A drag starts only once the pointer has moved past egui's threshold: pick the
        // keypoint under the press, not under the pointer by then (handles can be a few pixels
        // apart).
        let pressed = if response.drag_started_by(egui::PointerButton::Primary) {
            let origin = ui.input(|i| i.pointer.press_origin());
            match origin.and_then(|o| pick_at(session, o)) {
                Some(k) => origin.map(|o| (k, o)),
                None => self.hover.zip(response.interact_pointer_pos()),
            }
        } else {
            None
        };
        if let Some((k, p)) = pressed {
            self.hover = Some(k);
            let local = Vec2::new(p.x - rect.left(), p.y - rect.top());
            let proj = session
                .camera
                .project(session.keypoints[k], size)
                .unwrap_or(local);
            self.selected = Some(k);
            self.drag = Some(Drag {
                keypoint: k,
                mode: gizmo_mode(self.edit_mode, k),
                before: session.clone(),
                start: session.keypoints,
                grab: local,
                offset: proj - local,
            });
        }
        if let Some(d) = &self.drag {
            if let Some(p) = response.interact_pointer_pos()
                && response.dragged()
            {
                let local = Vec2::new(p.x - rect.left(), p.y - rect.top());
                let new = self.drag_to(d, session, local, size);
                if let Some(kp) = new
                    && kp.iter().all(|p| p.is_finite())
                    && kp != session.keypoints
                {
                    session.keypoints = kp;
                    dirty = true;
                }
            }
            if response.drag_stopped() || !ui.input(|i| i.pointer.primary_down()) {
                let d = self.drag.take().expect("checked above");
                if d.before != *session {
                    history.record(d.before);
                }
                dirty = true; // refine at full resolution
            }
            return dirty;
        }
        if response.dragged_by(egui::PointerButton::Primary) {
            let d = response.drag_delta();
            session.camera.orbit(Vec2::new(d.x, d.y));
        }
        if response.dragged_by(egui::PointerButton::Secondary)
            || response.dragged_by(egui::PointerButton::Middle)
        {
            let d = response.drag_delta();
            session.camera.pan(Vec2::new(d.x, d.y), rect.height());
        }
        if response.clicked() {
            self.selected = self.hover;
            if self.hover.is_none()
                && let Some(p) = response.interact_pointer_pos()
            {
                self.clicked_other = on_other_hand(session, p, rect);
            }
        }
        dirty
    }

    /// The keypoints drag `d` asks for with the pointer at `local` (viewport points), by its
    /// gizmo mode (`None` when the pointer's ray misses the view plane).
    fn drag_to(
        &self,
        d: &Drag,
        session: &Session,
        local: Vec2,
        size: Vec2,
    ) -> Option<[Vec3; NUM_KEYPOINTS]> {
        let cam = session.camera;
        let k = d.keypoint;
        let anchor = d.start[k];
        let goal = cam.unproject_on_view_plane(local + d.offset, size, anchor);
        let new = match (d.mode, goal) {
            (_, None) => None,
            (EditMode::Free | EditMode::Auto, Some(g)) => {
                let mut kp = d.start;
                let g = match self.axis_lock {
                    Some(a) => {
                        let axis = Vec3::AXES[a];
                        anchor + axis * (g - anchor).dot(axis)
                    }
                    None => g,
                };
                kp[k] = g;
                Some(kp)
            }
            (EditMode::Ik, Some(g)) => Some(
                self.clamp_limits
                    .then(|| ik::drag_within_limits(&d.start, k, g, session.hand))
                    .flatten()
                    .unwrap_or_else(|| ik::drag(&d.start, k, g)),
            ),
            (EditMode::WholeHand, Some(g)) => Some(d.start.map(|q| q + (g - anchor))),
            (EditMode::Rotate, Some(_)) => {
                let c = cam.project(anchor, size).unwrap_or(d.grab);
                let a0 = (d.grab - c).to_angle();
                let a1 = (local - c).to_angle();
                let view = (cam.target - cam.eye()).normalize_or_zero();
                let rot = Quat::from_axis_angle(view, -(a1 - a0));
                Some(ik::rotate_about(&d.start, k, rot))
            }
        };
        // IK and rotate keep the joints in their ranges when asked to.
        match (d.mode, new) {
            (EditMode::Ik | EditMode::Rotate, Some(kp))
                if self.clamp_limits && ik::finger_joint(k).is_some() =>
            {
                Some(limits::clamp(&kp, session.hand).unwrap_or(kp))
            }
            (_, new) => new,
        }
    }
}

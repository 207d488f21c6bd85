//! The menu bar: File (poses, sequences, fitting to scans, photos and depth images, closing
//! the photo, export, animation, retargeting onto a character, render, texture, quit), Edit (undo, redo, mirror; add,
//! switch and remove hands) and View (framing, the photo view, standard views, display
//! toggles). Each item only asks for a file where needed and calls the studio's action; the
//! actions live with their concern.

use eframe::egui;

use super::Studio;
use crate::camera::view::StandardView;

impl Studio {
    /// The menu bar.
    pub(super) fn menu(&mut self, ui: &mut egui::Ui) {
        egui::MenuBar::new().ui(ui, |ui| {
            ui.menu_button("File", |ui| self.file_menu(ui));
            ui.menu_button("Edit", |ui| {
                let (u, r) = self.history.can();
                if ui
                    .add_enabled(u, egui::Button::new("Undo (Ctrl+Z)"))
                    .clicked()
                {
                    self.undo();
                }
                if ui
                    .add_enabled(r, egui::Button::new("Redo (Ctrl+Shift+Z)"))
                    .clicked()
                {
                    self.redo();
                }
                if ui.button("Mirror left/right").clicked() {
                    self.mirror();
                }
                ui.separator();
                for side in [crate::Hand::Left, crate::Hand::Right] {
                    let missing = !self.session.has_hand(side);
                    if ui
                        .add_enabled(missing, egui::Button::new(format!("Add {side} hand")))
                        .clicked()
                    {
                        ui.close();
                        self.add_hand(side);
                    }
                }
                let two = self.session.other.is_some();
                if ui
                    .add_enabled(two, egui::Button::new("Switch hand (H)"))
                    .clicked()
                {
                    ui.close();
                    self.switch_hand();
                }
                if ui
                    .add_enabled(two, egui::Button::new("Remove hand"))
                    .clicked()
                {
                    ui.close();
                    self.remove_hand();
                }
            });
            ui.menu_button("View", |ui| {
                if ui.button("Frame hands (F)").clicked() {
                    self.frame_scene();
                }
                if ui.button("Frame selected (Shift+F)").clicked() {
                    self.frame_selected();
                }
                let photo = self.backdrop.is_some();
                if ui
                    .add_enabled(photo, egui::Button::new("Photo view (P)"))
                    .clicked()
                {
                    self.photo_view();
                }
                for (view, key) in [
                    (StandardView::Palm, "1"),
                    (StandardView::Back, "2"),
                    (StandardView::Side, "3"),
                ] {
                    if ui.button(format!("{} view ({key})", view.name())).clicked() {
                        self.standard_view(view);
                    }
                }
                ui.checkbox(&mut self.wireframe, "Wireframe");
                ui.checkbox(&mut self.grid, "Ground grid");
                ui.checkbox(&mut self.overlays.skeleton, "Skeleton");
                ui.checkbox(&mut self.overlays.labels, "Keypoint labels");
                ui.checkbox(&mut self.losses.shown, "Training losses");
            });
        });
    }

    /// The File menu's items.
    fn file_menu(&mut self, ui: &mut egui::Ui) {
        self.open_items(ui);
        if self.scan.is_some() {
            self.scan_items(ui);
        }
        self.save_items(ui);
        ui.separator();
        if ui.button("Quit").clicked() {
            ui.ctx().send_viewport_cmd(egui::ViewportCommand::Close);
        }
    }

    /// The File menu's items that open a pose, clip, scan, photo, video or depth image.
    fn open_items(&mut self, ui: &mut egui::Ui) {
        if ui.button("Open pose…").clicked() {
            ui.close();
            // Any format `phrit formats` lists; detected from the content.
            if let Some(p) = rfd::FileDialog::new()
                .add_filter("keypoints", &["json", "jsonl", "npy", "npz", "pkl"])
                .add_filter("all files", &["*"])
                .pick_file()
            {
                self.load_pose(&p);
            }
        }
        if ui.button("Open sequence…").clicked() {
            ui.close();
            self.open_sequence_dialog();
        }
        ui.menu_button("Open recent", |ui| {
            let recent = self.recent.0.clone();
            if recent.is_empty() {
                ui.label("(none)");
            }
            for p in recent {
                if ui.button(p.display().to_string()).clicked() {
                    ui.close();
                    self.load_pose(&p);
                }
            }
        });
        if ui.button("Fit to scan…").clicked() {
            ui.close();
            if let Some(p) = rfd::FileDialog::new()
                .add_filter("scan", &["ply", "obj"])
                .pick_file()
            {
                let ctx = ui.ctx().clone();
                self.fit_to_scan(&p, &ctx);
            }
        }
        if ui
            .add_enabled(!self.fitting(), egui::Button::new("Open photo…"))
            .on_hover_text("find and fit every hand of a photo, seen through its camera")
            .clicked()
        {
            ui.close();
            if let Some(p) = rfd::FileDialog::new()
                .add_filter("photo", &["png", "jpg", "jpeg"])
                .pick_file()
            {
                let ctx = ui.ctx().clone();
                self.open_photo(&p, &ctx);
            }
        }
        if ui
            .add_enabled(!self.fitting(), egui::Button::new("Open video…"))
            .on_hover_text("track and fit the hands of a video into a clip on the timeline")
            .clicked()
        {
            ui.close();
            if let Some(p) = rfd::FileDialog::new()
                .add_filter("video", &["mp4", "mov", "avi", "mkv", "webm"])
                .pick_file()
            {
                let ctx = ui.ctx().clone();
                self.open_video(&p, &ctx);
            }
        }
        if ui
            .add_enabled(!self.fitting(), egui::Button::new("Open keypoint folder…"))
            .on_hover_text("lift another tool's per-frame 2D keypoint files (OpenPose, MediaPipe, phrit detect) to a clip")
            .clicked()
        {
            ui.close();
            if let Some(dir) = rfd::FileDialog::new()
                .set_title("A folder of per-frame 2D keypoint files")
                .pick_folder()
            {
                let camera = rfd::FileDialog::new()
                    .set_title("Its camera (K.json); cancel for the default camera of the size its files state")
                    .add_filter("camera", &["json"])
                    .pick_file();
                let ctx = ui.ctx().clone();
                self.open_keypoint_folder(&dir, camera.as_deref(), &ctx);
            }
        }
        if self.boxable()
            && ui
                .add_enabled(!self.fitting(), egui::Button::new("Find a hand in a box…"))
                .on_hover_text("drag a box around a hand the detector missed, on the photo (a video: on its first frame)")
                .clicked()
        {
            ui.close();
            self.arm_hand_box();
        }
        if self.has_video() && ui.button("Re-detect frame").clicked() {
            ui.close();
            let ctx = ui.ctx().clone();
            self.redetect_frame(&ctx);
        }
        if ui.button("Fit to photo…").clicked() {
            ui.close();
            self.photo_window.open = true;
        }
        if ui.button("Fit to depth…").clicked() {
            ui.close();
            self.depth_window.open = true;
        }
        if self.backdrop.is_some() && ui.button("Close photo").clicked() {
            ui.close();
            self.close_photo();
        }
    }

    /// The File menu's items for the open scan.
    fn scan_items(&mut self, ui: &mut egui::Ui) {
        if ui.button("Fit again").clicked() {
            ui.close();
            let ctx = ui.ctx().clone();
            self.start_fit(&ctx);
        }
        if ui
            .add_enabled(
                !self.fitting() && self.poser.model.is_some(),
                egui::Button::new("Make a personal hand from this scan…"),
            )
            .on_hover_text(
                "refine the model's surface to this scan's hand (about a minute) and write it as a model folder",
            )
            .clicked()
        {
            ui.close();
            if let Some(p) = rfd::FileDialog::new()
                .set_title("Folder for the personal hand")
                .set_file_name("myhand")
                .save_file()
            {
                let ctx = ui.ctx().clone();
                self.make_personal_hand(&p, &ctx);
            }
        }
        if ui.button("Close scan").clicked() {
            ui.close();
            self.close_scan();
        }
    }

    /// The File menu's items that save or export.
    fn save_items(&mut self, ui: &mut egui::Ui) {
        if ui.button("Save pose…").clicked() {
            ui.close();
            if let Some(p) = rfd::FileDialog::new()
                .add_filter("pose", &["json"])
                .set_file_name("pose.json")
                .save_file()
            {
                self.save_pose(&p);
            }
        }
        let clip = self.session.timeline.is_some();
        if ui
            .add_enabled(clip, egui::Button::new("Save sequence…"))
            .clicked()
        {
            ui.close();
            self.save_sequence_dialog();
        }
        ui.separator();
        if ui
            .add_enabled(clip, egui::Button::new("Export animation…"))
            .clicked()
        {
            ui.close();
            self.export_animation_dialog();
        }
        if ui.button("Retarget onto a character…").clicked() {
            ui.close();
            self.retarget.open = true;
            if self.retarget.character.is_none()
                && let Some(p) =
                    super::photo_window::pick("rigged character", &["glb", "vrm", "gltf"])
            {
                self.retarget.open_character(&p);
            }
        }
        if ui.button("Export mesh…").clicked() {
            ui.close();
            self.export_dialog();
        }
        if ui.button("Save render as PNG…").clicked() {
            ui.close();
            if let Some(p) = rfd::FileDialog::new()
                .add_filter("PNG", &["png"])
                .set_file_name("render.png")
                .save_file()
            {
                self.save_render(&p);
            }
        }
        if ui.button("Load texture…").clicked() {
            ui.close();
            if let Some(p) = rfd::FileDialog::new()
                .add_filter("image", &["png", "jpg", "jpeg"])
                .pick_file()
            {
                self.load_texture(&p);
            }
        }
    }
}

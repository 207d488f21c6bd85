//! Files the studio reads and writes on the user's request: pose files (open, save), the mesh
//! export (with the Export section's settings), the render as PNG, and a texture image. Each
//! reports in the status bar and adds what it touched to the recent files.

use std::path::{Path, PathBuf};

use super::Studio;
use super::viewport::Viewport;
use crate::export::{self, ExportMesh, Texture};
use crate::studio::{Mode, RenderMode};

impl Studio {
    /// Opens keypoint file `path` (any format `phrit formats` lists), as one edit.
    pub(super) fn load_pose(&mut self, path: &Path) {
        match crate::formats::read_first_pose(path, Some(self.session.hand)) {
            Ok(first) => {
                let f = first.pose;
                let hand = f.hand.unwrap_or(self.session.hand);
                self.edit(|s| {
                    s.keypoints = f.keypoints;
                    s.hand = hand;
                });
                self.recent.add(path.to_path_buf());
                let mut status = format!("opened {}", path.display());
                if first.frames > 1 || first.hands > 1 {
                    status += &format!(
                        " (the first frame of {} and the {hand} hand of {}: one pose is edited)",
                        first.frames, first.hands
                    );
                }
                self.set_status(status, false);
            }
            Err(e) => self.set_status(e.to_string(), true),
        }
    }

    /// Saves the pose to `path` (MediaPipe order, metres).
    pub(super) fn save_pose(&mut self, path: &Path) {
        let r = crate::pose_file::write(
            path,
            &self.session.keypoints,
            self.session.hand,
            crate::skeleton::KeypointOrder::Mediapipe,
            crate::pose_file::Units::M,
        );
        match r {
            Ok(()) => {
                self.recent.add(path.to_path_buf());
                self.set_status(format!("saved {}", path.display()), false);
            }
            Err(e) => self.set_status(format!("{}: cannot write: {e}", path.display()), true),
        }
    }

    /// Exports the posed mesh (full resolution or the chosen one) to `path`.
    pub(super) fn export_mesh(&mut self, path: &Path) {
        let result = (|| -> Result<Vec<PathBuf>, String> {
            let skel = self.skeleton().ok_or("the pose is not a valid hand")?;
            let hand = self.session.hand;
            let (mesh, weights) = match self.gamma() {
                Some(g) => {
                    self.poser
                        .pose_at(&self.session.keypoints, hand, &g, self.export.resolution)?
                }
                None => {
                    let m = self
                        .poser
                        .pose(&self.session.keypoints, hand, None, false)?;
                    (m.mesh, m.weights)
                }
            };
            let skin = self.export.skinned.then(|| match self.mode {
                Mode::Lbs => export::skin_for(&self.poser.template, &skel),
                Mode::Phrit => export::skin_from_weights(&weights, &skel),
            });
            let texture = if self.export.texture {
                let mut bytes = Vec::new();
                self.texture
                    .current()
                    .write_to(
                        &mut std::io::Cursor::new(&mut bytes),
                        image::ImageFormat::Png,
                    )
                    .map_err(|e| e.to_string())?;
                Some(Texture::from_bytes(bytes)?)
            } else {
                None
            };
            export::export(
                path,
                &ExportMesh {
                    mesh: &mesh,
                    skin: skin.as_ref(),
                    texture: texture.as_ref(),
                },
            )
            .map_err(|e| e.to_string())
        })();
        match result {
            Ok(files) => {
                self.recent.add(path.to_path_buf());
                self.set_status(
                    format!("exported {} file(s) to {}", files.len(), path.display()),
                    false,
                );
            }
            Err(e) => self.set_status(format!("{}: export failed: {e}", path.display()), true),
        }
    }

    /// Asks where to export the posed mesh (rfd save dialog), then exports it.
    pub(super) fn export_dialog(&mut self) {
        if let Some(p) = rfd::FileDialog::new()
            .add_filter("glTF binary", &["glb"])
            .add_filter("glTF", &["gltf"])
            .add_filter("Wavefront OBJ", &["obj"])
            .set_file_name("hand.glb")
            .save_file()
        {
            self.export_mesh(&p);
        }
    }

    /// Saves the viewport's last render to `path` as PNG.
    pub(super) fn save_render(&mut self, path: &Path) {
        let Some(img) = self.viewport.as_ref().and_then(Viewport::read_image) else {
            return self.set_status("no render to save", true);
        };
        let mut bytes = Vec::new();
        let r = img
            .write_to(
                &mut std::io::Cursor::new(&mut bytes),
                image::ImageFormat::Png,
            )
            .map_err(|e| e.to_string())
            .and_then(|()| export::write_atomic(path, &bytes).map_err(|e| e.to_string()));
        match r {
            Ok(()) => self.set_status(format!("saved render {}", path.display()), false),
            Err(e) => self.set_status(format!("{}: {e}", path.display()), true),
        }
    }

    /// Loads image `path` as the texture and switches to the textured mode.
    pub(super) fn load_texture(&mut self, path: &Path) {
        match image::open(path) {
            Ok(img) => {
                self.texture.set_custom(img.to_rgba8());
                self.render_mode = RenderMode::Textured;
                self.set_status(format!("texture {}", path.display()), false);
            }
            Err(e) => self.set_status(format!("{}: not an image: {e}", path.display()), true),
        }
    }
}

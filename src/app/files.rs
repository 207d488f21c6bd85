//! Files the studio reads and writes on the user's request: pose files (open, save; one hand
//! or two), the mesh export (every hand, with the Export section's settings), the render as
//! PNG, and a texture image. Each reports in the status bar and adds what it touched to the
//! recent files.

use std::path::{Path, PathBuf};

use glam::Vec3;

use super::viewport::Viewport;
use super::{Studio, hands};
use crate::export::{self, ExportMesh, ExportSkin, Texture};
use crate::formats::{self, Format, Recording, Track};
use crate::hand::Hand;
use crate::skeleton::{NUM_KEYPOINTS, Skeleton};
use crate::studio::RenderMode;
use crate::template::RenderMesh;

impl Studio {
    /// Opens keypoint file `path` (any format `phrit formats` lists), as one edit: its first
    /// frame's hands (one or two) become the scene's.
    pub fn load_pose(&mut self, path: &Path) {
        let file = match hands::read_poses(path) {
            Ok(f) => f,
            Err(e) => return self.set_status(e, true),
        };
        let mut ok = false;
        self.edit(|s| ok = s.set_poses(&file.poses).is_some());
        if !ok {
            return self.set_status(format!("{}: cannot open these hands", path.display()), true);
        }
        self.tool.selected = None;
        self.recent.add(path.to_path_buf());
        let sides: Vec<&str> = file.poses.iter().map(|(h, _)| h.name()).collect();
        let mut status = format!("opened {} ({} hand)", path.display(), sides.join(" and "));
        if file.frames > 1 {
            status += &format!(
                ": the first frame of {} (File › Open sequence… opens them all)",
                file.frames
            );
        }
        self.set_status(status, false);
    }

    /// Saves the pose to `path` (MediaPipe order, metres): phrit's pose file for one hand, a
    /// one-frame phrit sequence with both hands for two.
    pub fn save_pose(&mut self, path: &Path) {
        let r = if self.session.other.is_some() {
            let mut rec = Recording::new(Format::Phrit);
            let mut hands = self.session.hands();
            hands.sort_by_key(|(h, _)| *h != Hand::Right);
            rec.hands = hands
                .into_iter()
                .map(|(h, k)| Track::new(h, vec![k]))
                .collect();
            formats::write(path, &rec, Format::Phrit)
                .map(|_| ())
                .map_err(|e| e.to_string())
        } else {
            crate::pose_file::write(
                path,
                &self.session.keypoints,
                self.session.hand,
                crate::skeleton::KeypointOrder::Mediapipe,
                crate::pose_file::Units::M,
            )
            .map_err(|e| format!("{}: cannot write: {e}", path.display()))
        };
        match r {
            Ok(()) => {
                self.recent.add(path.to_path_buf());
                self.set_status(format!("saved {}", path.display()), false);
            }
            Err(e) => self.set_status(e, true),
        }
    }

    /// One hand's export: its mesh (full resolution or the chosen one) and, when asked, its
    /// skin.
    fn export_hand(
        &self,
        keypoints: &[Vec3; NUM_KEYPOINTS],
        hand: Hand,
        gamma: &[f32],
    ) -> Result<(RenderMesh, Option<ExportSkin>), String> {
        let skel = Skeleton::new(*keypoints, hand)
            .map_err(|e| format!("the {hand} hand's pose is not a valid hand: {e}"))?;
        let (mesh, weights) = self
            .poser
            .pose_at(keypoints, hand, self.mode, gamma, self.export.resolution)
            .map_err(|e| e.to_string())?;
        let skin = self
            .export
            .skinned
            .then(|| export::skin_from_weights(&weights, &skel));
        Ok((mesh, skin))
    }

    /// Exports the posed hands to `path`: one hand as one mesh, two as one file with a mesh
    /// (and skin) per hand, the right hand first.
    pub fn export_mesh(&mut self, path: &Path) {
        let result = (|| -> Result<Vec<PathBuf>, String> {
            let s = &self.session;
            let mut hands = vec![self.export_hand(&s.keypoints, s.hand, &self.gamma())?];
            let mut sides = vec![s.hand];
            if let Some(o) = &s.other {
                hands.push(self.export_hand(&o.keypoints, o.hand, &self.other_gamma())?);
                sides.push(o.hand);
            }
            let texture = if self.export.texture {
                let mut bytes = Vec::new();
                self.texture
                    .current()
                    .write_to(
                        &mut std::io::Cursor::new(&mut bytes),
                        image::ImageFormat::Png,
                    )
                    .map_err(|e| e.to_string())?;
                Some(Texture::from_bytes(bytes).map_err(|e| e.to_string())?)
            } else {
                None
            };
            let mut items: Vec<(ExportMesh, Hand)> = hands
                .iter()
                .zip(&sides)
                .map(|((mesh, skin), side)| {
                    let e = ExportMesh {
                        mesh,
                        skin: skin.as_ref(),
                        texture: texture.as_ref(),
                    };
                    (e, *side)
                })
                .collect();
            items.sort_by_key(|(_, side)| *side != Hand::Right);
            export::export_hands(path, &items).map_err(|e| e.to_string())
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
            .add_filter("USD", &["usda", "usdc", "usdz"])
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

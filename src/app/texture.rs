//! The textured render mode's texture: which one is chosen (skin, UV checker or a loaded
//! image), the loaded image, and whether the viewport's GPU copy is stale. The render panel
//! picks it, `File › Load texture…` loads it, the export embeds it.

use eframe::egui;

use crate::studio::state::{checker_texture, skin_texture};

/// Which texture the textured mode shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum TextureChoice {
    /// The procedural skin texture.
    Skin,
    /// A UV checker, to inspect the parametrisation.
    Checker,
    /// The image loaded with `File › Load texture…`.
    Custom,
}

/// The texture state: the choice, the loaded image, and whether the GPU needs a new upload.
pub(super) struct Textures {
    /// The texture shown.
    pub(super) choice: TextureChoice,
    /// The loaded image, once one is loaded.
    pub(super) custom: Option<image::RgbaImage>,
    /// Whether the viewport still shows another texture than [`Textures::current`].
    pub(super) dirty: bool,
}

impl Default for Textures {
    fn default() -> Self {
        Textures {
            choice: TextureChoice::Skin,
            custom: None,
            dirty: true,
        }
    }
}

impl Textures {
    /// The chosen texture as an image (the skin when no image is loaded).
    pub(super) fn current(&self) -> image::RgbaImage {
        match self.choice {
            TextureChoice::Checker => checker_texture(512),
            TextureChoice::Custom => self.custom.clone().unwrap_or_else(|| skin_texture(512)),
            TextureChoice::Skin => skin_texture(512),
        }
    }

    /// Takes a loaded image and shows it.
    pub(super) fn set_custom(&mut self, img: image::RgbaImage) {
        self.custom = Some(img);
        self.choice = TextureChoice::Custom;
        self.dirty = true;
    }

    /// The row of texture buttons; returns whether the choice changed (then marked stale).
    pub(super) fn picker(&mut self, ui: &mut egui::Ui) -> bool {
        let before = self.choice;
        ui.horizontal(|ui| {
            ui.selectable_value(&mut self.choice, TextureChoice::Skin, "skin");
            ui.selectable_value(&mut self.choice, TextureChoice::Checker, "UV checker");
            if self.custom.is_some() {
                ui.selectable_value(&mut self.choice, TextureChoice::Custom, "loaded");
            }
        });
        let changed = self.choice != before;
        if changed {
            self.dirty = true;
        }
        changed
    }
}

//! The keyboard: undo (Ctrl+Z) and redo (Ctrl+Shift+Z, Ctrl+Y) always; framing (F,
//! Shift+F), the photo view (P), the standard views (1, 2, 3), switching the edited hand (H),
//! clearing the selection (Esc) and the free drag's axis lock (hold X, Y or Z) only while no
//! text field has the keyboard.

use eframe::egui;

use super::Studio;

impl Studio {
    /// Applies this frame's shortcuts (before the panels, so they win over widgets).
    pub(super) fn shortcuts(&mut self, ctx: &egui::Context) {
        use egui::{Key, KeyboardShortcut, Modifiers};
        let redo = ctx.input_mut(|i| {
            i.consume_shortcut(&KeyboardShortcut::new(
                Modifiers::COMMAND | Modifiers::SHIFT,
                Key::Z,
            )) || i.consume_shortcut(&KeyboardShortcut::new(Modifiers::COMMAND, Key::Y))
        });
        if redo {
            self.redo();
        }
        if ctx.input_mut(|i| i.consume_shortcut(&KeyboardShortcut::new(Modifiers::COMMAND, Key::Z)))
        {
            self.undo();
        }
        if ctx.egui_wants_keyboard_input() {
            return;
        }
        let pressed = |k| ctx.input(|i| i.key_pressed(k));
        if pressed(Key::F) {
            if ctx.input(|i| i.modifiers.shift) {
                self.frame_selected();
            } else {
                self.frame_scene();
            }
        }
        if pressed(Key::P) {
            self.photo_view();
        }
        if pressed(Key::Num1) {
            self.standard_view(crate::camera::view::StandardView::Palm);
        }
        if pressed(Key::Num2) {
            self.standard_view(crate::camera::view::StandardView::Back);
        }
        if pressed(Key::Num3) {
            self.standard_view(crate::camera::view::StandardView::Side);
        }
        if pressed(Key::H) {
            self.switch_hand();
        }
        if pressed(Key::Escape) {
            self.tool.selected = None;
        }
        // Hold X, Y or Z to constrain a free drag to that world axis.
        self.tool.axis_lock = [Key::X, Key::Y, Key::Z]
            .iter()
            .position(|&k| ctx.input(|i| i.key_down(k)));
    }
}

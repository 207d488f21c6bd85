//! The bottom status bar (frame rate, inference time, the engine in use, the running fit with
//! its Cancel button, the last message) and the frame clock whose rate it shows.

use std::time::Instant;

use eframe::egui;
use egui::Color32;

use crate::studio::PosedHand;

/// Counts frames and smooths their duration.
#[derive(Debug, Default)]
pub(super) struct FrameClock {
    /// Frames drawn so far (the current one included).
    pub(super) count: u64,
    /// Exponentially smoothed frame time (ms).
    ms: f64,
    /// When the previous frame started.
    last: Option<Instant>,
}

impl FrameClock {
    /// Starts a frame: counts it and folds the time since the previous one into the average.
    pub(super) fn tick(&mut self) {
        let now = Instant::now();
        if let Some(t) = self.last {
            let ms = now.duration_since(t).as_secs_f64() * 1e3;
            self.ms = 0.9 * self.ms + 0.1 * ms;
        }
        self.last = Some(now);
        self.count += 1;
    }

    /// Frames per second (0 before the second frame).
    pub(super) fn fps(&self) -> f64 {
        if self.ms > 0.0 { 1000.0 / self.ms } else { 0.0 }
    }
}

/// What the status bar shows this frame.
pub(super) struct StatusLine<'a> {
    /// Frames per second.
    pub(super) fps: f64,
    /// The mesh on screen, for its inference time and size.
    pub(super) mesh: Option<&'a PosedHand>,
    /// The engine in use ("PHRIT (GPU)", "PHRIT" or "LBS").
    pub(super) engine: &'static str,
    /// The running fit's progress line.
    pub(super) fit: Option<&'a str>,
    /// The last message and whether it is an error.
    pub(super) status: Option<(&'a str, bool)>,
}

impl StatusLine<'_> {
    /// The bar; returns whether `Cancel fit` was clicked.
    pub(super) fn ui(&self, ui: &mut egui::Ui) -> bool {
        let Self {
            fps,
            mesh,
            engine,
            fit,
            status,
        } = self;
        let mut cancel = false;
        ui.horizontal(|ui| {
            ui.label(format!("{fps:.0} fps"));
            if let Some(m) = mesh {
                ui.label(format!(
                    "inference {:.1} ms{} · {} vertices",
                    m.ms,
                    if m.coarse { " (drag LOD)" } else { "" },
                    m.mesh.positions.len()
                ));
            }
            ui.label(*engine);
            if let Some(line) = fit {
                ui.spinner();
                ui.label(*line);
                cancel = ui.button("Cancel fit").clicked();
            }
            if let Some((text, error)) = status {
                let c = if *error {
                    Color32::from_rgb(255, 120, 100)
                } else {
                    Color32::from_rgb(150, 220, 150)
                };
                ui.colored_label(c, *text);
            }
        });
        cancel
    }
}

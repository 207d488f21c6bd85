//! Scripted runs, for tests and batch use: the start-up fit (`--fit`, `--fit-photo`,
//! `--fit-depth`), the window screenshot
//! (`--screenshot`, `--exit-after-screenshot`) and the `PHRIT_STUDIO_PROBE` file that tells a
//! test driving the mouse where the keypoint handles are. What the probe says is
//! `Studio::probe_json` in [`super::inspect`]; this file only times and writes things.

use std::path::PathBuf;
use std::sync::mpsc;

use eframe::egui;

use crate::export;
use crate::fit::inputs::{DepthFiles, PhotoFiles};

/// A fit asked for on the command line.
pub(super) enum PendingFit {
    /// A scan (`--fit`).
    Scan(PathBuf),
    /// A photo's 2D keypoints (`--fit-photo`).
    Photo(PhotoFiles),
    /// A depth image (`--fit-depth`).
    Depth(DepthFiles),
}

/// The scripted steps still to do, and the probe file.
pub(super) struct Automation {
    /// Save a screenshot of the window here once the hand is shown.
    screenshot: Option<PathBuf>,
    /// Close after the screenshot is written.
    exit_after_screenshot: bool,
    /// The screenshot being encoded and written, once requested.
    screenshot_rx: Option<mpsc::Receiver<Result<PathBuf, String>>>,
    /// A fit to start once the window is up.
    pending_fit: Option<PendingFit>,
    /// `PHRIT_STUDIO_PROBE`: where to write the keypoint handles' window positions (for tests
    /// that drive the mouse), and what was last written.
    probe: Option<(PathBuf, String)>,
}

impl Automation {
    /// The steps asked for on the command line, and the probe when `PHRIT_STUDIO_PROBE` is set.
    pub(super) fn new(
        screenshot: Option<PathBuf>,
        exit_after_screenshot: bool,
        fit: Option<PendingFit>,
    ) -> Self {
        Automation {
            screenshot,
            exit_after_screenshot,
            screenshot_rx: None,
            pending_fit: fit,
            probe: std::env::var_os("PHRIT_STUDIO_PROBE")
                .map(|p| (PathBuf::from(p), String::new())),
        }
    }

    /// The fit to start now: the command line's, on the second frame.
    pub(super) fn take_pending_fit(&mut self, frame: u64) -> Option<PendingFit> {
        if frame == 2 {
            self.pending_fit.take()
        } else {
            None
        }
    }

    /// When the screenshot has been written (or failed): the status line to show (an error is
    /// also printed). Closes the window then when `--exit-after-screenshot` asked for it.
    pub(super) fn poll_screenshot(&mut self, ctx: &egui::Context) -> Option<(String, bool)> {
        let rx = self.screenshot_rx.as_ref()?;
        let r = rx.try_recv().ok()?;
        self.screenshot_rx = None;
        let status = match r {
            Ok(p) => (format!("screenshot {}", p.display()), false),
            Err(e) => {
                eprintln!("error: {e}");
                (e, true)
            }
        };
        if self.exit_after_screenshot {
            ctx.send_viewport_cmd(egui::ViewportCommand::Close);
        }
        Some(status)
    }

    /// `--screenshot`: once `ready` (the hand drawn for a few frames, no fit running), captures
    /// the window and writes it as PNG in the background; keeps frames coming until then.
    pub(super) fn capture(&mut self, ctx: &egui::Context, ready: bool) {
        if ready && let Some(path) = self.screenshot.take() {
            let (tx, rx) = mpsc::channel();
            self.screenshot_rx = Some(rx);
            let ctx2 = ctx.clone();
            ctx.request_screenshot(move |img| {
                let [w, h] = img.size;
                let rgba: Vec<u8> = img.pixels.iter().flat_map(|c| c.to_array()).collect();
                let r = image::RgbaImage::from_raw(w as u32, h as u32, rgba)
                    .ok_or_else(|| "screenshot has the wrong size".to_string())
                    .and_then(|im| {
                        let mut bytes = Vec::new();
                        im.write_to(
                            &mut std::io::Cursor::new(&mut bytes),
                            image::ImageFormat::Png,
                        )
                        .map_err(|e| e.to_string())?;
                        export::write_atomic(&path, &bytes)
                            .map_err(|e| format!("{}: cannot write: {e}", path.display()))?;
                        Ok(path)
                    });
                let _ = tx.send(r);
                ctx2.request_repaint();
            });
        }
        if self.screenshot.is_some() || self.screenshot_rx.is_some() {
            ctx.request_repaint();
        }
    }

    /// Whether a probe file is asked for.
    pub(super) fn probing(&self) -> bool {
        self.probe.is_some()
    }

    /// Writes `json` to the probe file when it differs from what was last written.
    pub(super) fn write_probe(&mut self, json: String) {
        if let Some((path, last)) = &mut self.probe
            && *last != json
            && export::write_atomic(path, json.as_bytes()).is_ok()
        {
            *last = json;
        }
    }
}

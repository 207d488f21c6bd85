//! PHRIT Studio, the desktop viewer and editor (eframe + wgpu). The UI state lives in plain
//! structs ([`crate::studio`]); the 3D view is rendered by [`viewport`] into its own texture;
//! meshes come from [`crate::studio::Poser`]. Errors show in the status bar and never discard
//! the session.
//!
//! This file holds the [`Studio`] struct and the frame loop, which only lays the panels out and
//! routes to them; each panel, area or job is its own file below. A new panel is a new file
//! and one line in the frame loop (`impl eframe::App for Studio`).

// --- Panels and areas (one `ui` each)
mod central;
mod depth_window;
mod export_panel;
mod loss_window;
mod menu;
mod model_panel;
mod overlays_panel;
mod photo_panel;
mod photo_window;
mod pose_panel;
mod render_panel;
mod shape_panel;
mod status_bar;
mod timeline_panel;

// --- The viewport: rendering, what it draws, and mouse input
mod backdrop_pass;
mod interact;
mod overlays;
mod scene;
pub mod viewport;

// --- Studio behaviour behind the panels
mod automation;
mod autosave;
mod display;
mod edit;
mod files;
mod framing;
mod hand_box;
mod hands;
mod inspect;
mod jobs;
mod personal;
mod photo;
mod posing;
mod retarget;
mod seeing;
mod shortcuts;
mod startup;
mod texture;

// --- Exports
pub use loss_window::parse_losses;

use std::path::PathBuf;

use eframe::egui;

use crate::fit::inputs::{DepthFiles, PhotoFiles};
use crate::studio::fitjob::FitJob;
use crate::studio::photojob::PhotoFitJob;
use crate::studio::state::RecentFiles;
use crate::studio::{Backdrop, History, Mode, PosedHand, Poser, RenderMode, Session, ShapeSpace};
use automation::Automation;
use autosave::Autosaver;
use depth_window::DepthWindow;
use export_panel::ExportSettings;
use interact::Tool;
use jobs::LoadedScan;
use loss_window::LossWindow;
use overlays_panel::Overlays;
use photo_window::PhotoWindow;
use status_bar::FrameClock;
use texture::Textures;
use timeline_panel::Player;
use viewport::Viewport;

/// How the studio starts.
#[derive(Clone, Debug, Default)]
pub struct StudioOptions {
    /// A pose file to open.
    pub keypoints: Option<PathBuf>,
    /// A named preset to start from.
    pub preset: Option<String>,
    /// A model folder (default: the bundled model).
    pub model: Option<PathBuf>,
    /// Start in LBS mode.
    pub lbs: bool,
    /// Save a screenshot of the window here once the hand is shown.
    pub screenshot: Option<PathBuf>,
    /// Close after the screenshot is written.
    pub exit_after_screenshot: bool,
    /// A scan to fit at start-up (the screenshot then waits for the fit).
    pub fit: Option<PathBuf>,
    /// The window's inner size in points (default 1280 × 800).
    pub size: Option<(f32, f32)>,
    /// Neither restore nor write the autosaved session (tests, throwaway sessions).
    pub no_autosave: bool,
    /// A keypoint sequence to open as the clip on the timeline.
    pub sequence: Option<PathBuf>,
    /// A photo to fit at start-up, as File › Fit to photo… does (the screenshot then waits).
    pub fit_photo: Option<PhotoFiles>,
    /// A depth image to fit at start-up, as File › Fit to depth… does.
    pub fit_depth: Option<DepthFiles>,
}

/// Why the studio could not run.
#[derive(Debug, thiserror::Error)]
pub enum StudioError {
    /// No display server can be reached; the message says what to do instead.
    #[error("{}", display::NO_DISPLAY)]
    NoDisplay,
    /// The window, its renderer or the studio itself could not be started.
    #[error(transparent)]
    Window(#[from] eframe::Error),
}

/// Opens the studio window and runs until it is closed. Without a display (no X11 or Wayland
/// session) it fails at once with one line saying what to do instead.
pub fn run(opts: StudioOptions) -> Result<(), StudioError> {
    if display::missing() {
        return Err(StudioError::NoDisplay);
    }
    let native = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_inner_size(opts.size.map_or([1280.0, 800.0], |(w, h)| [w, h]))
            .with_title("PHRIT Studio"),
        renderer: eframe::Renderer::Wgpu,
        ..Default::default()
    };
    eframe::run_native(
        "PHRIT Studio",
        native,
        Box::new(move |cc| Ok(Box::new(Studio::new(cc, opts)?))),
    )
    .map_err(display::explain)
}

/// The studio application.
pub struct Studio {
    // --- The model and the session
    /// The template, the model (if any) and the engine that poses them.
    poser: Poser,
    /// The shape sliders' directions, from the model's training codes.
    shape_space: ShapeSpace,
    /// What is being edited: pose, hand, shape, camera.
    session: Session,
    /// Undo and redo.
    history: History,
    /// PHRIT or the LBS baseline.
    mode: Mode,
    /// Files opened or written lately (File › Open recent).
    recent: RecentFiles,
    /// The status-bar message and whether it is an error.
    status: Option<(String, bool)>,
    /// The edited hand's mesh shown.
    mesh: Option<PosedHand>,
    /// The other hand's mesh shown, and what it was posed from.
    other_mesh: posing::OtherMesh,
    /// Whether the session changed since the mesh was posed.
    dirty: bool,

    // --- The viewport
    /// The renderer (`None` without a wgpu device).
    viewport: Option<Viewport>,
    /// The viewport's rectangle in the last frame (points).
    view_rect: Option<egui::Rect>,
    /// How the mesh is shaded.
    render_mode: RenderMode,
    /// Whether the mesh's edges are drawn.
    wireframe: bool,
    /// Whether the ground grid is drawn.
    grid: bool,
    /// The textured mode's texture.
    texture: Textures,
    /// Which overlays are painted.
    overlays: Overlays,
    /// The mouse's editing tool: drag mode, selection, the drag in progress.
    tool: Tool,

    // --- Other panels' state
    /// The Export section's settings.
    export: ExportSettings,
    /// The training-loss plot.
    losses: LossWindow,
    /// Frame count and rate.
    frames: FrameClock,
    /// The timeline's playback and settings.
    player: Player,

    // --- Fitting (see `jobs` and `photo`)
    /// The scan (or depth image's points) loaded for fitting.
    scan: Option<LoadedScan>,
    /// Whether the scan's points are drawn.
    show_scan: bool,
    /// The fit in progress, the session before it (undo target) and its last progress line.
    fit: Option<(FitJob, Session, String)>,
    /// Per-vertex distance to the scan (mm) of the current mesh, for the heat map.
    heat: Option<Vec<f32>>,
    /// The photo fit in progress.
    photo_fit: Option<PhotoFitJob>,
    /// File › Make a personal hand… in progress, the session before it and its status line.
    personal: Option<(crate::studio::personaljob::PersonalJob, Session, String)>,
    /// File › Open photo… (or Re-detect frame) in progress.
    detect_job: Option<crate::studio::photojob::DetectPhotoJob>,
    /// File › Open video… in progress.
    video_job: Option<crate::studio::videojob::VideoJob>,
    /// File › Find a hand in a box…: the box being drawn.
    hand_box: hand_box::BoxTool,
    /// The tracked video's frames behind the clip.
    video: Option<seeing::VideoBackdrop>,
    /// The photo (or depth picture) behind the viewport in the photo view.
    backdrop: Option<Backdrop>,
    /// Whether the viewport has the backdrop's picture (uploaded once per picture).
    backdrop_uploaded: bool,
    /// The Fit to photo window.
    photo_window: PhotoWindow,
    /// The Fit to depth window.
    depth_window: DepthWindow,
    /// The Retarget onto a character window.
    retarget: retarget::RetargetWindow,

    // --- Around the UI
    /// The scripted steps (start-up fit, screenshot) and the probe file.
    automation: Automation,
    /// The session autosave.
    autosave: Autosaver,
}

impl eframe::App for Studio {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let ctx = ui.ctx().clone();
        self.frames.tick();
        self.shortcuts(&ctx);
        self.poll_fit();
        self.poll_photo_fit();
        self.poll_personal();
        self.poll_seeing(&ctx);
        self.play_timeline(&ctx);
        egui::Panel::top("menu").show(ui, |ui| self.menu(ui));
        egui::Panel::bottom("status").show(ui, |ui| self.status_bar(ui));
        egui::Panel::bottom("timeline").show(ui, |ui| self.timeline_panel(ui));
        egui::Panel::left("controls")
            .default_size(270.0)
            .show(ui, |ui| self.left_panel(ui));
        egui::Panel::right("view")
            .default_size(230.0)
            .show(ui, |ui| self.right_panel(ui));
        egui::CentralPanel::default()
            .frame(egui::Frame::NONE)
            .show(ui, |ui| self.central(ui));
        self.photo_windows(&ctx);
        self.retarget_window(&ctx);
        self.key_edits();
        self.automate(&ctx);
        self.autosave.tick(
            &ctx,
            &self.session,
            &self.recent.0,
            self.tool.dragging().is_some(),
        );
    }

    fn on_exit(&mut self) {
        self.autosave.write(&self.session, &self.recent.0);
    }
}

impl Studio {
    /// The left panel: the model, the pose and the shape, one section each.
    fn left_panel(&mut self, ui: &mut egui::Ui) {
        egui::ScrollArea::vertical().show(ui, |ui| {
            self.model_panel(ui);
            ui.separator();
            self.pose_panel(ui);
            ui.separator();
            self.shape_panel(ui);
        });
    }

    /// The right panel: the photo (when one is loaded), render settings, overlays, export, and
    /// the loss plot when shown.
    fn right_panel(&mut self, ui: &mut egui::Ui) {
        egui::ScrollArea::vertical().show(ui, |ui| {
            self.photo_panel(ui);
            self.render_panel(ui);
            ui.separator();
            self.overlays.ui(ui);
            ui.separator();
            if self.export.ui(ui) {
                self.export_dialog();
            }
            if self.losses.shown {
                ui.separator();
                self.losses.ui(ui);
            }
        });
    }

    /// The bottom bar; its `Cancel fit` cancels the running fit.
    fn status_bar(&mut self, ui: &mut egui::Ui) {
        let cancel = status_bar::StatusLine {
            fps: self.frames.fps(),
            mesh: self.mesh.as_ref(),
            engine: match (self.mode, self.poser.gpu_on()) {
                (Mode::Phrit, true) => "PHRIT (GPU)",
                (Mode::Phrit, false) => "PHRIT",
                (Mode::Lbs, _) => "LBS",
            },
            fit: self
                .fit
                .as_ref()
                .map(|(_, _, line)| line.as_str())
                .or(self.personal.as_ref().map(|(_, _, line)| line.as_str())),
            status: self.status.as_ref().map(|(t, e)| (t.as_str(), *e)),
        }
        .ui(ui);
        if cancel && let Some((job, _, _)) = &self.fit {
            job.cancel();
        }
        if cancel && let Some((job, _, _)) = &self.personal {
            job.cancel();
        }
    }

    /// After the panels: the scripted steps (`--fit`, `--fit-photo`, `--fit-depth` on the
    /// second frame, `--screenshot` once the hand is drawn and no fit runs).
    fn automate(&mut self, ctx: &egui::Context) {
        if let Some(status) = self.automation.poll_screenshot(ctx) {
            self.status = Some(status);
        }
        if let Some(fit) = self.automation.take_pending_fit(self.frames.count) {
            match fit {
                automation::PendingFit::Scan(p) => self.fit_to_scan(&p, ctx),
                automation::PendingFit::Photo(f) => self.fit_to_photo(&f, ctx),
                automation::PendingFit::Depth(f) => self.fit_to_depth(&f, ctx),
            }
        }
        let ready =
            self.frames.count >= 5 && self.fit.is_none() && self.photo_fit.is_none() && !self.dirty;
        self.automation.capture(ctx, ready);
    }
}

//! PHRIT Studio, the desktop viewer and editor (eframe + wgpu). The UI state lives in plain
//! structs ([`crate::studio`]); the 3D view is rendered by [`viewport`] into its own texture;
//! meshes come from [`crate::studio::Poser`]. Errors show in the status bar and never discard
//! the session.

pub mod viewport;

use std::path::{Path, PathBuf};
use std::sync::mpsc;

use eframe::egui;
use egui::{Color32, Pos2, Stroke};
use glam::{Quat, Vec2, Vec3};

use crate::export::{self, ExportMesh, Texture};
use crate::fit::{Cloud, FitOptions};
use crate::hand::Hand;
use crate::skeleton::kinematics::NamedPose;
use crate::skeleton::topology::{BONES, KEYPOINT_NAMES, PART_NAMES};
use crate::skeleton::{NUM_KEYPOINTS, NUM_PARTS, Skeleton, ik, limits};
use crate::studio::fitjob::{FitJob, FitMessage};
use crate::studio::state::{RecentFiles, checker_texture, part_palette, skin_texture};
use crate::studio::{
    EditMode, History, Mode, OrbitCamera, PosedHand, Poser, RenderMode, Session, ShapeSpace,
};
use viewport::{Scene, Vertex, Viewport};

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
}

/// Opens the studio window and runs until it is closed.
pub fn run(opts: StudioOptions) -> Result<(), String> {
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
    .map_err(|e| e.to_string())
}

/// Which texture the textured mode shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum TextureChoice {
    Skin,
    Checker,
    Custom,
}

/// An in-progress keypoint drag.
struct Drag {
    keypoint: usize,
    mode: EditMode,
    before: Session,
    start: [Vec3; NUM_KEYPOINTS],
    grab: Vec2,
    /// Offset from the grab position to the keypoint's projection.
    offset: Vec2,
}

/// The studio application.
pub struct Studio {
    poser: Poser,
    shape_space: ShapeSpace,
    session: Session,
    history: History,
    mode: Mode,
    render_mode: RenderMode,
    edit_mode: EditMode,
    axis_lock: Option<usize>,
    wireframe: bool,
    grid: bool,
    skeleton: bool,
    labels: bool,
    lcs: [bool; NUM_PARTS],
    selected: Option<usize>,
    hover: Option<usize>,
    drag: Option<Drag>,
    mesh: Option<PosedHand>,
    dirty: bool,
    viewport: Option<Viewport>,
    status: Option<(String, bool)>,
    frame_ms: f64,
    last_frame: Option<std::time::Instant>,
    texture: TextureChoice,
    custom_texture: Option<image::RgbaImage>,
    texture_dirty: bool,
    recent: RecentFiles,
    losses: Option<(Vec<String>, Vec<Vec<f64>>)>,
    export_resolution: Option<usize>,
    export_skinned: bool,
    export_texture: bool,
    screenshot: Option<PathBuf>,
    exit_after_screenshot: bool,
    frames: u64,
    screenshot_rx: Option<mpsc::Receiver<Result<PathBuf, String>>>,
    show_plot: bool,
    autosaved: Option<(Session, Vec<PathBuf>)>,
    last_autosave: std::time::Instant,
    /// The scan loaded for fitting, its file and a subsample of it drawn as dots.
    scan: Option<(std::sync::Arc<Cloud>, PathBuf, Vec<Vec3>)>,
    show_scan: bool,
    /// The fit in progress, the session before it (undo target) and its last progress line.
    fit: Option<(FitJob, Session, String)>,
    /// Per-vertex distance to the scan (mm) of the current mesh, for the heat map.
    heat: Option<Vec<f32>>,
    /// A scan to fit once the window is up.
    pending_fit: Option<PathBuf>,
    /// Whether IK and rotate drags keep the joints inside their typical ranges.
    clamp_limits: bool,
    /// `PHRIT_STUDIO_PROBE`: where to write the keypoint handles' window positions (for tests
    /// that drive the mouse), and what was last written.
    probe: Option<(PathBuf, String)>,
    /// Whether the session is autosaved (see [`StudioOptions::no_autosave`]).
    autosave: bool,
    /// The viewport's rectangle in the last frame (points).
    view_rect: Option<egui::Rect>,
}

/// What the studio autosaves (and restores after a crash or restart).
#[derive(serde::Serialize, serde::Deserialize)]
struct Autosave {
    session: Session,
    recent: Vec<PathBuf>,
}

/// Where the session is autosaved: `$XDG_STATE_HOME/phrit` or `~/.local/state/phrit`.
fn autosave_path() -> Option<PathBuf> {
    let base = std::env::var_os("XDG_STATE_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".local/state")))?;
    Some(base.join("phrit").join("studio-session.json"))
}

impl Studio {
    /// Builds the studio: template, model (falls back to LBS with a message), first pose.
    pub fn new(cc: &eframe::CreationContext, opts: StudioOptions) -> Result<Studio, String> {
        let template = crate::Template::bundled().map_err(|e| e.to_string())?;
        let mut status = None;
        let model = if opts.lbs {
            None
        } else {
            match crate::engine::LoadedModel::open(opts.model.as_deref()) {
                Ok(m) => Some(m),
                Err(e) => {
                    status = Some((format!("model not loaded, using LBS: {e}"), true));
                    None
                }
            }
        };
        let poser = match Poser::new(template.clone(), model.clone()) {
            Ok(p) => p,
            Err(e) => {
                status = Some((format!("model not usable, using LBS: {e}"), true));
                Poser::new(template, None).map_err(|e| e.to_string())?
            }
        };
        let shape_space = poser
            .model
            .as_ref()
            .map(|m| ShapeSpace::from_codes(&m.weights.codes, 10))
            .unwrap_or_default();
        let losses = poser
            .model
            .as_ref()
            .and_then(|m| m.losses_csv())
            .and_then(|t| parse_losses(&t));
        let rest = poser.template.rest.clone();
        let mut session = Session {
            keypoints: *rest.keypoints(),
            hand: Hand::Right,
            shape: vec![0.0; shape_space.directions.len()],
            identity: None,
            code: None,
            camera: OrbitCamera::default(),
        };
        if let Some(name) = &opts.preset {
            match NamedPose::from_name(name) {
                Some(p) => session.keypoints = p.keypoints(&rest),
                None => status = Some((format!("unknown preset {name:?}"), true)),
            }
        }
        let mut recent = RecentFiles::default();
        // Restore the autosaved session when starting without a pose.
        let restored: Option<Autosave> = (!opts.no_autosave)
            .then(autosave_path)
            .flatten()
            .and_then(|p| std::fs::read(p).ok())
            .and_then(|b| serde_json::from_slice(&b).ok());
        let mut was_restored = false;
        if let Some(a) = restored {
            recent.0 = a.recent;
            let fits = a.session.shape.len() == session.shape.len()
                && a.session.keypoints.iter().all(|p| p.is_finite());
            if opts.keypoints.is_none() && opts.preset.is_none() && fits {
                session = a.session;
                was_restored = true;
                status = status.or(Some(("restored the autosaved session".into(), false)));
            }
        }
        if let Some(path) = &opts.keypoints {
            match crate::pose_file::read(path) {
                Ok(f) => {
                    session.keypoints = f.keypoints;
                    session.hand = f.hand.unwrap_or(Hand::Right);
                    recent.add(path.clone());
                }
                Err(e) => status = Some((e.to_string(), true)),
            }
        }
        let viewport = cc.wgpu_render_state.as_ref().map(Viewport::new);
        if viewport.is_none() {
            status = Some(("no wgpu device: the viewport is disabled".into(), true));
        }
        let mode = if poser.model.is_some() {
            Mode::Phrit
        } else {
            Mode::Lbs
        };
        let mut s = Studio {
            poser,
            shape_space,
            session,
            history: History::default(),
            mode,
            render_mode: RenderMode::Shaded,
            edit_mode: EditMode::Auto,
            axis_lock: None,
            wireframe: false,
            grid: true,
            skeleton: true,
            labels: false,
            lcs: [false; NUM_PARTS],
            selected: None,
            hover: None,
            drag: None,
            mesh: None,
            dirty: true,
            viewport,
            status,
            frame_ms: 0.0,
            last_frame: None,
            texture: TextureChoice::Skin,
            custom_texture: None,
            texture_dirty: true,
            recent,
            losses,
            export_resolution: Some(crate::engine::DEFAULT_RESOLUTION),
            export_skinned: true,
            export_texture: true,
            screenshot: opts.screenshot,
            exit_after_screenshot: opts.exit_after_screenshot,
            pending_fit: opts.fit,
            clamp_limits: true,
            probe: std::env::var_os("PHRIT_STUDIO_PROBE")
                .map(|p| (PathBuf::from(p), String::new())),
            frames: 0,
            screenshot_rx: None,
            show_plot: false,
            autosaved: None,
            last_autosave: std::time::Instant::now(),
            scan: None,
            show_scan: true,
            fit: None,
            heat: None,
            autosave: !opts.no_autosave,
            view_rect: None,
        };
        if !was_restored {
            s.home_view();
            s.frame_hand();
        }
        Ok(s)
    }

    /// The session being edited: pose, hand, shape, camera.
    pub fn session(&self) -> &Session {
        &self.session
    }

    /// The mesh on screen (`None` before the first frame or when posing failed).
    pub fn mesh(&self) -> Option<&PosedHand> {
        self.mesh.as_ref()
    }

    /// Whether the shown mesh is up to date with the session.
    pub fn mesh_ready(&self) -> bool {
        self.mesh.is_some() && !self.dirty
    }

    /// The status-bar message and whether it is an error.
    pub fn status(&self) -> Option<(&str, bool)> {
        self.status.as_ref().map(|(t, e)| (t.as_str(), *e))
    }

    /// The model in use (PHRIT or the LBS fallback).
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// The viewport's render mode.
    pub fn render_mode(&self) -> RenderMode {
        self.render_mode
    }

    /// Which parts' LCS triads are shown.
    pub fn lcs_shown(&self) -> [bool; NUM_PARTS] {
        self.lcs
    }

    /// The selected keypoint.
    pub fn selected(&self) -> Option<usize> {
        self.selected
    }

    /// Whether undo and redo are possible.
    pub fn can_undo_redo(&self) -> (bool, bool) {
        self.history.can()
    }

    /// Where keypoint `k`'s handle was drawn in the last frame, in window points (`None` before
    /// the first frame or behind the camera).
    pub fn handle_pos(&self, k: usize) -> Option<Pos2> {
        self.to_screen(*self.session.keypoints.get(k)?, self.view_rect?)
    }

    /// A number that changes whenever the shown mesh does (`None` without a mesh).
    pub fn mesh_checksum(&self) -> Option<f64> {
        let m = self.mesh.as_ref()?;
        Some(
            m.mesh
                .positions
                .iter()
                .enumerate()
                .map(|(i, p)| {
                    (i % 7 + 1) as f64 * (p.x as f64 + 2.0 * p.y as f64 + 3.0 * p.z as f64)
                })
                .sum(),
        )
    }

    /// Window position of world point `p` in a viewport drawn in `rect` (`None` behind the
    /// camera).
    fn to_screen(&self, p: Vec3, rect: egui::Rect) -> Option<Pos2> {
        let s = self
            .session
            .camera
            .project(p, Vec2::new(rect.width(), rect.height()))?;
        Some(Pos2::new(rect.left() + s.x, rect.top() + s.y))
    }

    /// The viewport's rectangle in window points, as last drawn.
    pub fn viewport_rect(&self) -> Option<egui::Rect> {
        self.view_rect
    }

    /// The viewport's last render, read back from the GPU (`None` without a wgpu device).
    pub fn viewport_image(&self) -> Option<image::RgbaImage> {
        self.viewport.as_ref().and_then(Viewport::read_image)
    }

    /// The shape code for the current session (`None` in LBS mode).
    fn gamma(&self) -> Option<Vec<f32>> {
        if self.mode == Mode::Lbs {
            return None;
        }
        let model = self.poser.model.as_ref()?;
        let base = self.session.code.as_ref().or_else(|| {
            self.session
                .identity
                .and_then(|i| model.weights.codes.get(i))
        });
        Some(
            self.shape_space
                .code(&self.session.shape, base.map(Vec::as_slice)),
        )
    }

    /// Records the current session for undo, then applies `edit`.
    fn edit(&mut self, edit: impl FnOnce(&mut Session)) {
        let before = self.session.clone();
        edit(&mut self.session);
        if self.session != before {
            self.history.record(before);
            self.dirty = true;
        }
    }

    fn set_status(&mut self, text: impl Into<String>, error: bool) {
        self.status = Some((text.into(), error));
    }

    fn skeleton(&self) -> Option<Skeleton> {
        Skeleton::new(self.session.keypoints, self.session.hand).ok()
    }

    fn frame_points(&mut self, pts: &[Vec3]) {
        let lo = pts.iter().fold(Vec3::INFINITY, |a, &p| a.min(p));
        let hi = pts.iter().fold(Vec3::NEG_INFINITY, |a, &p| a.max(p));
        let pad = Vec3::splat(0.01);
        self.session.camera.frame(lo - pad, hi + pad);
    }

    fn frame_hand(&mut self) {
        let pts: Vec<Vec3> = match &self.mesh {
            Some(m) => m.mesh.positions.clone(),
            None => self.session.keypoints.to_vec(),
        };
        self.frame_points(&pts);
    }

    fn frame_selected(&mut self) {
        let Some(k) = self.selected else {
            return self.frame_hand();
        };
        let pts: Vec<Vec3> = match ik::finger_joint(k) {
            Some((f, _)) => (0..4)
                .map(|j| self.session.keypoints[f.keypoint(j)])
                .collect(),
            None => self.session.keypoints.to_vec(),
        };
        self.frame_points(&pts);
    }

    /// The start-up view: the back of the hand from a little above and the thumb side.
    fn home_view(&mut self) {
        self.standard_view("back");
        let cam = &mut self.session.camera;
        cam.yaw += if self.session.hand == Hand::Left {
            -0.5
        } else {
            0.5
        };
        cam.pitch = (cam.pitch + 0.35).clamp(-1.55, 1.55);
    }

    /// Standard views: the palm, the back of the hand, or the thumb side.
    fn standard_view(&mut self, which: &str) {
        let Some(s) = self.skeleton() else { return };
        let m = s.hand().mirror();
        let r = s.palm_rotation();
        let (dorsal, lateral) = (m * r.y_axis, m * r.x_axis);
        match which {
            "palm" => self.session.camera.look_along(dorsal),
            "back" => self.session.camera.look_along(-dorsal),
            _ => self.session.camera.look_along(-lateral),
        }
    }

    /// Re-poses the mesh if the session changed (coarse while dragging).
    fn update_mesh(&mut self) {
        if !self.dirty {
            return;
        }
        let coarse = self.drag.is_some() || self.fit.is_some();
        let gamma = self.gamma();
        match self.poser.pose(
            &self.session.keypoints,
            self.session.hand,
            gamma.as_deref(),
            coarse,
        ) {
            Ok(m) => {
                self.mesh = Some(m);
                self.heat = None;
                if let Some((text, true)) = &self.status
                    && text.starts_with("pose:")
                {
                    self.status = None;
                }
            }
            Err(e) => self.set_status(format!("pose: {e}"), true),
        }
        self.dirty = false;
    }

    fn load_pose(&mut self, path: &Path) {
        match crate::pose_file::read(path) {
            Ok(f) => {
                let hand = f.hand.unwrap_or(self.session.hand);
                self.edit(|s| {
                    s.keypoints = f.keypoints;
                    s.hand = hand;
                });
                self.recent.add(path.to_path_buf());
                self.set_status(format!("opened {}", path.display()), false);
            }
            Err(e) => self.set_status(e.to_string(), true),
        }
    }

    fn save_pose(&mut self, path: &Path) {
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

    fn current_texture(&self) -> image::RgbaImage {
        match self.texture {
            TextureChoice::Checker => checker_texture(512),
            TextureChoice::Custom => self
                .custom_texture
                .clone()
                .unwrap_or_else(|| skin_texture(512)),
            TextureChoice::Skin => skin_texture(512),
        }
    }

    /// Exports the posed mesh (full resolution or the chosen one) to `path`.
    fn export_mesh(&mut self, path: &Path) {
        let result = (|| -> Result<Vec<PathBuf>, String> {
            let skel = self.skeleton().ok_or("the pose is not a valid hand")?;
            let hand = self.session.hand;
            let (mesh, weights) = match self.gamma() {
                Some(g) => {
                    self.poser
                        .pose_at(&self.session.keypoints, hand, &g, self.export_resolution)?
                }
                None => {
                    let m = self
                        .poser
                        .pose(&self.session.keypoints, hand, None, false)?;
                    (m.mesh, m.weights)
                }
            };
            let skin = self.export_skinned.then(|| match self.mode {
                Mode::Lbs => export::skin_for(&self.poser.template, &skel),
                Mode::Phrit => export::skin_from_weights(&weights, &skel),
            });
            let texture = if self.export_texture {
                let mut bytes = Vec::new();
                self.current_texture()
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
    fn export_dialog(&mut self) {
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

    fn save_render(&mut self, path: &Path) {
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

    fn load_texture(&mut self, path: &Path) {
        match image::open(path) {
            Ok(img) => {
                self.custom_texture = Some(img.to_rgba8());
                self.texture = TextureChoice::Custom;
                self.texture_dirty = true;
                self.render_mode = RenderMode::Textured;
                self.set_status(format!("texture {}", path.display()), false);
            }
            Err(e) => self.set_status(format!("{}: not an image: {e}", path.display()), true),
        }
    }

    /// Loads a scan (PLY/OBJ) and fits the hand to it in the background.
    fn fit_to_scan(&mut self, path: &Path, ctx: &egui::Context) {
        match Cloud::load(path, 1.0) {
            Ok(cloud) => {
                let step = (cloud.points.len() / 4000).max(1);
                let dots: Vec<Vec3> = cloud.points.iter().step_by(step).copied().collect();
                self.frame_points(&dots);
                self.scan = Some((std::sync::Arc::new(cloud), path.to_path_buf(), dots));
                self.show_scan = true;
                self.start_fit(ctx);
            }
            Err(e) => self.set_status(format!("fit: {e}"), true),
        }
    }

    /// Starts a fit of the current hand to the loaded scan, from the current pose when it
    /// already lies near the scan, else from scratch.
    fn start_fit(&mut self, ctx: &egui::Context) {
        let Some((cloud, path, _)) = &self.scan else {
            return;
        };
        if let Some((job, _, _)) = &self.fit {
            job.cancel();
        }
        let near = self.mesh.as_ref().is_some_and(|m| {
            let d = crate::studio::fitjob::distances_mm(&m.mesh.positions, cloud);
            d.iter().sum::<f32>() / d.len().max(1) as f32 <= 10.0
        });
        let opts = FitOptions {
            hand: self.session.hand,
            keypoints: near.then_some(self.session.keypoints),
            ..Default::default()
        };
        let model = match self.mode {
            Mode::Phrit => self.poser.model.clone(),
            Mode::Lbs => None,
        };
        let ctx2 = ctx.clone();
        let job = FitJob::start(
            cloud.clone(),
            self.poser.template.clone(),
            model,
            crate::engine::DRAG_RESOLUTION,
            opts,
            Box::new(move || ctx2.request_repaint()),
        );
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().to_string())
            .unwrap_or_default();
        self.fit = Some((job, self.session.clone(), format!("fitting {name}…")));
    }

    /// Applies the fit thread's messages: live keypoints and γ while it runs; at the end, the
    /// result as one undoable edit (or the session before the fit, when cancelled or failed).
    fn poll_fit(&mut self) {
        let Some((job, _, _)) = &self.fit else { return };
        for msg in job.poll() {
            match msg {
                FitMessage::Progress {
                    stage,
                    step,
                    steps,
                    energy,
                    keypoints,
                    gamma,
                } => {
                    self.session.keypoints = keypoints;
                    if !gamma.is_empty() {
                        self.session.code = Some(gamma);
                        self.session.shape = vec![0.0; self.session.shape.len()];
                    }
                    self.dirty = true;
                    if let Some((_, _, line)) = &mut self.fit {
                        *line = format!("{stage} {}/{steps} · energy {energy:.3}", step + 1);
                    }
                }
                FitMessage::Done(result) => {
                    let Some((_, before, _)) = self.fit.take() else {
                        return;
                    };
                    match result {
                        Ok(r) => {
                            self.session.keypoints = r.keypoints;
                            if let Some(g) = r.gamma {
                                self.session.code = Some(g);
                                self.session.shape = vec![0.0; self.session.shape.len()];
                            }
                            self.history.record(before);
                            self.render_mode = RenderMode::Error;
                            self.show_scan = false;
                            self.set_status(
                                format!(
                                    "fitted in {:.1} s ({} steps from {}); undo returns to the pose before",
                                    r.seconds, r.iterations, r.hypothesis
                                ),
                                false,
                            );
                        }
                        Err(e) => {
                            self.session = before;
                            match e {
                                None => self.set_status("fit cancelled", false),
                                Some(e) => self.set_status(format!("fit: {e}"), true),
                            }
                        }
                    }
                    self.dirty = true;
                    return;
                }
            }
        }
    }

    fn undo(&mut self) {
        if let Some(s) = self.history.undo(&self.session) {
            self.session = s;
            self.dirty = true;
        }
    }

    fn redo(&mut self) {
        if let Some(s) = self.history.redo(&self.session) {
            self.session = s;
            self.dirty = true;
        }
    }

    fn mirror(&mut self) {
        self.edit(|s| {
            s.keypoints = s.keypoints.map(|p| Vec3::new(-p.x, p.y, p.z));
            s.hand = match s.hand {
                Hand::Left => Hand::Right,
                Hand::Right => Hand::Left,
            };
            s.camera.target.x = -s.camera.target.x;
            s.camera.yaw = -s.camera.yaw;
        });
    }

    fn apply_preset(&mut self, p: NamedPose) {
        let rest = self.poser.template.rest.clone();
        let hand = self.session.hand;
        let kp = p.keypoints(&rest).map(|q| hand.mirror_point(q));
        self.edit(|s| s.keypoints = kp);
    }

    fn shortcuts(&mut self, ctx: &egui::Context) {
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
                self.frame_hand();
            }
        }
        if pressed(Key::Num1) {
            self.standard_view("palm");
        }
        if pressed(Key::Num2) {
            self.standard_view("back");
        }
        if pressed(Key::Num3) {
            self.standard_view("side");
        }
        if pressed(Key::Escape) {
            self.selected = None;
        }
        // Hold X, Y or Z to constrain a free drag to that world axis.
        self.axis_lock = [Key::X, Key::Y, Key::Z]
            .iter()
            .position(|&k| ctx.input(|i| i.key_down(k)));
    }

    fn menu(&mut self, ui: &mut egui::Ui) {
        egui::MenuBar::new().ui(ui, |ui| {
            ui.menu_button("File", |ui| {
                if ui.button("Open pose…").clicked() {
                    ui.close();
                    if let Some(p) = rfd::FileDialog::new()
                        .add_filter("pose", &["json"])
                        .pick_file()
                    {
                        self.load_pose(&p);
                    }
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
                if self.scan.is_some() {
                    if ui.button("Fit again").clicked() {
                        ui.close();
                        let ctx = ui.ctx().clone();
                        self.start_fit(&ctx);
                    }
                    if ui.button("Close scan").clicked() {
                        ui.close();
                        self.scan = None;
                        self.heat = None;
                        if self.render_mode == RenderMode::Error {
                            self.render_mode = RenderMode::Shaded;
                        }
                    }
                }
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
                ui.separator();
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
                ui.separator();
                if ui.button("Quit").clicked() {
                    ui.ctx().send_viewport_cmd(egui::ViewportCommand::Close);
                }
            });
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
            });
            ui.menu_button("View", |ui| {
                if ui.button("Frame hand (F)").clicked() {
                    self.frame_hand();
                }
                if ui.button("Frame selected (Shift+F)").clicked() {
                    self.frame_selected();
                }
                for (name, key) in [("palm", "1"), ("back", "2"), ("side", "3")] {
                    if ui.button(format!("{name} view ({key})")).clicked() {
                        self.standard_view(name);
                    }
                }
                ui.checkbox(&mut self.wireframe, "Wireframe");
                ui.checkbox(&mut self.grid, "Ground grid");
                ui.checkbox(&mut self.skeleton, "Skeleton");
                ui.checkbox(&mut self.labels, "Keypoint labels");
                ui.checkbox(&mut self.show_plot, "Training losses");
            });
        });
    }

    fn left_panel(&mut self, ui: &mut egui::Ui) {
        egui::ScrollArea::vertical().show(ui, |ui| {
            ui.heading("Model");
            let has_model = self.poser.model.is_some();
            ui.horizontal(|ui| {
                let before = self.mode;
                ui.add_enabled_ui(has_model, |ui| {
                    ui.selectable_value(&mut self.mode, Mode::Phrit, "PHRIT");
                });
                ui.selectable_value(&mut self.mode, Mode::Lbs, "LBS");
                if self.mode != before {
                    self.dirty = true;
                }
            });
            if let (Some((full, drag)), Some(m)) = (self.poser.vertex_counts(), &self.poser.model) {
                ui.label(format!(
                    "{}: {full} vertices ({drag} while dragging)",
                    m.source
                ));
                let mut gpu = self.poser.gpu_on();
                if ui
                    .checkbox(&mut gpu, "GPU engine (wgpu compute)")
                    .on_hover_text("Run the DeformNets on the GPU; the CPU engine otherwise")
                    .changed()
                {
                    match self.poser.set_gpu(gpu) {
                        Ok(Some(a)) => self.set_status(format!("GPU engine on {a}"), false),
                        Ok(None) => self.set_status("CPU engine", false),
                        Err(e) => self.set_status(format!("GPU engine: {e}"), true),
                    }
                    self.dirty = true;
                }
            }
            ui.separator();
            ui.heading("Pose");
            ui.horizontal_wrapped(|ui| {
                for p in NamedPose::ALL {
                    if ui.button(p.name()).clicked() {
                        self.apply_preset(p);
                    }
                }
            });
            ui.horizontal(|ui| {
                if ui.button("Mirror").clicked() {
                    self.mirror();
                }
                ui.label(format!("{} hand", self.session.hand.name()));
            });
            ui.label("Drag mode");
            ui.horizontal_wrapped(|ui| {
                for (m, name) in [
                    (EditMode::Auto, "auto"),
                    (EditMode::Ik, "IK"),
                    (EditMode::Rotate, "rotate"),
                    (EditMode::Free, "free"),
                    (EditMode::WholeHand, "whole hand"),
                ] {
                    ui.selectable_value(&mut self.edit_mode, m, name);
                }
            });
            ui.small(
                "auto: IK for fingertips, rotate for joints, whole hand for the wrist. \
                 Hold X/Y/Z to lock a free drag.",
            );
            ui.checkbox(&mut self.clamp_limits, "keep joints in range (IK, rotate)");
            if let Some(k) = self.selected {
                ui.separator();
                ui.label(format!("Keypoint {k}: {}", KEYPOINT_NAMES[k]));
                let mut p = self.session.keypoints[k] * 1000.0;
                let mut changed = false;
                // One row per axis: a single row would widen the panel and move the viewport.
                egui::Grid::new("keypoint xyz")
                    .num_columns(2)
                    .show(ui, |ui| {
                        for (c, name) in [(&mut p.x, "x"), (&mut p.y, "y"), (&mut p.z, "z")] {
                            let label = ui.label(name);
                            changed |= ui
                                .add(egui::DragValue::new(c).speed(0.5).suffix(" mm"))
                                .labelled_by(label.id)
                                .changed();
                            ui.end_row();
                        }
                    });
                if changed && p.is_finite() {
                    self.edit(|s| s.keypoints[k] = p / 1000.0);
                }
            }
            if let Some(s) = self.skeleton() {
                let v = limits::violations(&s);
                if !v.is_empty() {
                    ui.separator();
                    ui.colored_label(Color32::from_rgb(240, 150, 60), "Implausible joints:");
                    for x in v {
                        ui.colored_label(Color32::from_rgb(240, 150, 60), x.message);
                    }
                }
            }
            ui.separator();
            ui.heading("Shape");
            if self.mode == Mode::Phrit && !self.shape_space.directions.is_empty() {
                for k in 0..self.session.shape.len() {
                    let pct = 100.0 * self.shape_space.explained[k];
                    let mut v = self.session.shape[k];
                    let r = ui.add(
                        egui::Slider::new(&mut v, -3.0..=3.0)
                            .text(format!("PC{} ({pct:.0} %)", k + 1))
                            .suffix(" σ"),
                    );
                    if r.changed() {
                        // One undo step per slider gesture.
                        if r.drag_started() || !r.dragged() {
                            self.history.record(self.session.clone());
                        }
                        self.session.shape[k] = v;
                        self.dirty = true;
                    }
                }
                ui.horizontal(|ui| {
                    if ui.button("Reset").clicked() {
                        let n = self.session.shape.len();
                        self.edit(|s| {
                            s.shape = vec![0.0; n];
                            s.identity = None;
                            s.code = None;
                        });
                    }
                    if ui.button("Random").clicked() {
                        let seed = self.frames.wrapping_mul(0x9e37_79b9) ^ 0x5bd1;
                        let n = self.session.shape.len();
                        let r: Vec<f32> = (0..n)
                            .map(|i| {
                                let x = ((seed + i as u64 * 7919) as f32 * 0.618_034).fract();
                                (x - 0.5) * 3.0
                            })
                            .collect();
                        self.edit(|s| s.shape = r);
                    }
                });
                let n_ids = self
                    .poser
                    .model
                    .as_ref()
                    .map_or(0, |m| m.weights.codes.len());
                let current = self.session.identity;
                egui::ComboBox::from_label("training identity")
                    .selected_text(current.map_or("mean".into(), |i| format!("#{i}")))
                    .show_ui(ui, |ui| {
                        if ui.selectable_label(current.is_none(), "mean").clicked() {
                            self.edit(|s| {
                                s.identity = None;
                                s.code = None;
                            });
                        }
                        for i in 0..n_ids {
                            if ui
                                .selectable_label(current == Some(i), format!("#{i}"))
                                .clicked()
                            {
                                self.edit(|s| {
                                    s.identity = Some(i);
                                    s.code = None;
                                });
                            }
                        }
                    });
            } else {
                ui.label("(shape sliders need the PHRIT model)");
            }
            ui.label("Bone lengths");
            ui.horizontal(|ui| {
                for (label, f) in [("hand −5 %", 0.95f32), ("hand +5 %", 1.05)] {
                    if ui.button(label).clicked() {
                        self.edit(|s| {
                            let w = s.keypoints[0];
                            s.keypoints = s.keypoints.map(|p| w + (p - w) * f);
                        });
                    }
                }
            });
            ui.horizontal(|ui| {
                for (label, f) in [("fingers −5 %", 0.95f32), ("fingers +5 %", 1.05)] {
                    if ui.button(label).clicked() {
                        self.edit(|s| {
                            for finger in crate::skeleton::Finger::ALL {
                                let base = s.keypoints[finger.keypoint(0)];
                                for j in 1..4 {
                                    let k = finger.keypoint(j);
                                    s.keypoints[k] = base + (s.keypoints[k] - base) * f;
                                }
                            }
                        });
                    }
                }
            });
        });
    }

    fn right_panel(&mut self, ui: &mut egui::Ui) {
        egui::ScrollArea::vertical().show(ui, |ui| {
            ui.heading("Render");
            for (m, name) in [
                (RenderMode::Shaded, "shaded"),
                (RenderMode::Textured, "textured"),
                (RenderMode::Parts, "part colours"),
                (RenderMode::Normals, "normals"),
                (RenderMode::Error, "error vs scan"),
            ] {
                ui.radio_value(&mut self.render_mode, m, name);
            }
            if self.render_mode == RenderMode::Error {
                if self.scan.is_none() {
                    ui.label("(load a scan: File › Fit to scan…)");
                } else {
                    ui.label(format!(
                        "blue 0 mm … red ≥ {} mm",
                        crate::studio::fitjob::HEAT_MAX_MM
                    ));
                    if let Some(h) = &self.heat {
                        let mean = h.iter().sum::<f32>() / h.len().max(1) as f32;
                        ui.label(format!("mean distance {mean:.2} mm"));
                    }
                }
            }
            if self.scan.is_some() {
                ui.checkbox(&mut self.show_scan, "scan points");
            }
            ui.label("Texture");
            let before = self.texture;
            ui.horizontal(|ui| {
                ui.selectable_value(&mut self.texture, TextureChoice::Skin, "skin");
                ui.selectable_value(&mut self.texture, TextureChoice::Checker, "UV checker");
                if self.custom_texture.is_some() {
                    ui.selectable_value(&mut self.texture, TextureChoice::Custom, "loaded");
                }
            });
            if self.texture != before {
                self.texture_dirty = true;
                self.render_mode = RenderMode::Textured;
            }
            ui.checkbox(&mut self.wireframe, "wireframe");
            ui.checkbox(&mut self.grid, "ground grid");
            ui.separator();
            ui.heading("Overlays");
            ui.checkbox(&mut self.skeleton, "skeleton");
            ui.checkbox(&mut self.labels, "keypoint labels");
            ui.horizontal(|ui| {
                if ui.button("all LCS").clicked() {
                    self.lcs = [true; NUM_PARTS];
                }
                if ui.button("none").clicked() {
                    self.lcs = [false; NUM_PARTS];
                }
            });
            egui::Grid::new("lcs").num_columns(2).show(ui, |ui| {
                for (p, name) in PART_NAMES.iter().enumerate() {
                    ui.checkbox(&mut self.lcs[p], *name);
                    if p % 2 == 1 {
                        ui.end_row();
                    }
                }
            });
            ui.separator();
            ui.heading("Export");
            let res_text = |r: Option<usize>| r.map_or("template".to_string(), |r| format!("{r}³"));
            egui::ComboBox::from_label("resolution")
                .selected_text(res_text(self.export_resolution))
                .show_ui(ui, |ui| {
                    for r in [Some(64), Some(128), Some(160), Some(256), None] {
                        ui.selectable_value(&mut self.export_resolution, r, res_text(r));
                    }
                });
            ui.checkbox(&mut self.export_skinned, "skinned (glTF)");
            ui.checkbox(&mut self.export_texture, "include texture");
            if ui.button("Export mesh…").clicked() {
                self.export_dialog();
            }
            if self.show_plot {
                ui.separator();
                self.loss_plot(ui);
            }
        });
    }

    fn loss_plot(&self, ui: &mut egui::Ui) {
        ui.heading("Training losses (log10)");
        let Some((names, rows)) = &self.losses else {
            ui.label("(the model has no loss log)");
            return;
        };
        egui_plot::Plot::new("losses")
            .height(220.0)
            .legend(egui_plot::Legend::default())
            .show(ui, |plot| {
                for (c, name) in names.iter().enumerate().skip(1) {
                    if name == "lr" {
                        continue;
                    }
                    let pts: Vec<[f64; 2]> = rows
                        .iter()
                        .filter(|r| r.len() > c && r[c] > 0.0)
                        .map(|r| [r[0], r[c].log10()])
                        .collect();
                    plot.line(egui_plot::Line::new(name.clone(), pts));
                }
            });
    }

    /// Builds GPU vertices for the current mesh and render mode.
    fn vertices(&self) -> Vec<Vertex> {
        let Some(m) = &self.mesh else {
            return Vec::new();
        };
        let palette = part_palette();
        m.mesh
            .positions
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let color = match (self.render_mode, m.weights.get(i)) {
                    (RenderMode::Error, _) => self
                        .heat
                        .as_ref()
                        .and_then(|h| h.get(i))
                        .map_or([0.8, 0.6, 0.5], |&d| crate::studio::fitjob::heat_colour(d)),
                    (RenderMode::Parts, Some(w)) => {
                        let mut c = [0.0f32; 3];
                        for (wp, pc) in w.iter().zip(&palette) {
                            for k in 0..3 {
                                c[k] += wp * pc[k];
                            }
                        }
                        c
                    }
                    _ => [0.8, 0.6, 0.5],
                };
                Vertex {
                    position: p.to_array(),
                    normal: m.mesh.normals.get(i).copied().unwrap_or(Vec3::Y).to_array(),
                    color,
                    uv: m.mesh.uvs.get(i).copied().unwrap_or_default().to_array(),
                }
            })
            .collect()
    }

    fn lines(&self) -> Vec<Vertex> {
        let mut out = Vec::new();
        let mut line = |a: Vec3, b: Vec3, c: [f32; 3]| {
            for p in [a, b] {
                out.push(Vertex {
                    position: p.to_array(),
                    color: c,
                    ..Default::default()
                });
            }
        };
        if self.grid {
            // The floor lies just below the hand as shown (the view's up is world −y).
            let y = self
                .mesh
                .as_ref()
                .map(|m| {
                    m.mesh
                        .positions
                        .iter()
                        .map(|p| p.y)
                        .fold(f32::NEG_INFINITY, f32::max)
                })
                .unwrap_or(0.0)
                + 0.005;
            let c = self.session.camera.target;
            let (n, step) = (20, 0.02);
            for i in -n..=n {
                let t = i as f32 * step;
                let col = if i == 0 { [0.45; 3] } else { [0.28; 3] };
                let half = n as f32 * step;
                line(
                    Vec3::new(c.x + t, y, c.z - half),
                    Vec3::new(c.x + t, y, c.z + half),
                    col,
                );
                line(
                    Vec3::new(c.x - half, y, c.z + t),
                    Vec3::new(c.x + half, y, c.z + t),
                    col,
                );
            }
        }
        if self.wireframe
            && let Some(m) = &self.mesh
        {
            for t in &m.mesh.triangles {
                for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                    if a < b {
                        line(
                            m.mesh.positions[a as usize],
                            m.mesh.positions[b as usize],
                            [0.1, 0.1, 0.12],
                        );
                    }
                }
            }
        }
        out
    }

    /// Skeleton, labels and LCS triads, painted over the viewport image.
    fn overlays(&self, painter: &egui::Painter, rect: egui::Rect) {
        let to_screen = |p: Vec3| self.to_screen(p, rect);
        if self.show_scan
            && let Some((_, _, dots)) = &self.scan
        {
            let c = Color32::from_rgba_unmultiplied(120, 200, 255, 150);
            for &p in dots {
                if let Some(s) = to_screen(p) {
                    painter.circle_filled(s, 1.3, c);
                }
            }
        }
        let kp = &self.session.keypoints;
        let bad: Vec<usize> = self
            .skeleton()
            .map(|s| limits::violations(&s).iter().map(|v| v.keypoint).collect())
            .unwrap_or_default();
        if self.skeleton {
            for &(a, b) in &BONES {
                if let (Some(pa), Some(pb)) = (to_screen(kp[a]), to_screen(kp[b])) {
                    painter
                        .line_segment([pa, pb], Stroke::new(2.0, Color32::from_rgb(230, 230, 240)));
                }
            }
            for (i, &p) in kp.iter().enumerate() {
                let Some(s) = to_screen(p) else { continue };
                let (r, fill) = if self.selected == Some(i) {
                    (7.0, Color32::from_rgb(255, 210, 40))
                } else if self.hover == Some(i) {
                    (7.0, Color32::from_rgb(120, 220, 255))
                } else if bad.contains(&i) {
                    (6.0, Color32::from_rgb(240, 120, 40))
                } else {
                    (5.0, Color32::from_rgb(60, 140, 255))
                };
                painter.circle(s, r, fill, Stroke::new(1.0, Color32::BLACK));
                if self.labels {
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
        if let Some(s) = self.skeleton() {
            let m = s.hand().mirror();
            for p in (0..NUM_PARTS).filter(|&p| self.lcs[p]) {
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

    /// Writes the probe file (see `probe`) when what it would say changed: the viewport and
    /// each keypoint handle in window pixels, the keypoint being dragged, whether the mesh is
    /// up to date, and a checksum of the mesh shown.
    fn write_probe(&mut self, ctx: &egui::Context, rect: egui::Rect) {
        if self.probe.is_none() {
            return;
        }
        let ppp = ctx.pixels_per_point();
        let handles: Vec<Option<[f32; 2]>> = (0..NUM_KEYPOINTS)
            .map(|k| self.handle_pos(k).map(|h| [h.x * ppp, h.y * ppp]))
            .collect();
        let json = serde_json::json!({
            "viewport": [rect.left() * ppp, rect.top() * ppp, rect.width() * ppp, rect.height() * ppp],
            "handles": handles,
            "dragging": self.drag.as_ref().map(|d| d.keypoint),
            "mesh_ready": self.mesh_ready(),
            // Changes whenever the shown mesh does.
            "mesh_checksum": self.mesh_checksum(),
        })
        .to_string();
        if let Some((path, last)) = &mut self.probe
            && *last != json
            && crate::export::write_atomic(path, json.as_bytes()).is_ok()
        {
            *last = json;
        }
    }

    fn pick(&self, pos: Pos2, rect: egui::Rect) -> Option<usize> {
        if !self.skeleton {
            return None;
        }
        let size = Vec2::new(rect.width(), rect.height());
        let local = Vec2::new(pos.x - rect.left(), pos.y - rect.top());
        let cam = &self.session.camera;
        self.session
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

    /// Mouse interaction in the viewport: picking, keypoint drags, orbit, pan, zoom.
    fn interact(&mut self, ui: &egui::Ui, response: &egui::Response, rect: egui::Rect) {
        let size = Vec2::new(rect.width(), rect.height());
        let pointer = response.hover_pos();
        self.hover = if self.drag.is_none() {
            pointer.and_then(|p| self.pick(p, rect))
        } else {
            self.drag.as_ref().map(|d| d.keypoint)
        };
        if response.hovered() {
            let scroll = ui.input(|i| i.smooth_scroll_delta.y);
            if scroll != 0.0 {
                self.session.camera.zoom(scroll / 50.0);
            }
        }
        // A drag starts only once the pointer has moved past egui's threshold: pick the
        // keypoint under the press, not under the pointer by then (handles can be a few pixels
        // apart).
        let pressed = if response.drag_started_by(egui::PointerButton::Primary) {
            let origin = ui.input(|i| i.pointer.press_origin());
            match origin.and_then(|o| self.pick(o, rect)) {
                Some(k) => origin.map(|o| (k, o)),
                None => self.hover.zip(response.interact_pointer_pos()),
            }
        } else {
            None
        };
        if let Some((k, p)) = pressed {
            self.hover = Some(k);
            let local = Vec2::new(p.x - rect.left(), p.y - rect.top());
            let proj = self
                .session
                .camera
                .project(self.session.keypoints[k], size)
                .unwrap_or(local);
            let tip = matches!(k, 4 | 8 | 12 | 16 | 20);
            let mode = match self.edit_mode {
                EditMode::Auto if tip => EditMode::Ik,
                EditMode::Auto if k == 0 => EditMode::WholeHand,
                EditMode::Auto => EditMode::Rotate,
                m => m,
            };
            self.selected = Some(k);
            self.drag = Some(Drag {
                keypoint: k,
                mode,
                before: self.session.clone(),
                start: self.session.keypoints,
                grab: local,
                offset: proj - local,
            });
        }
        if let Some(d) = &self.drag {
            if let Some(p) = response.interact_pointer_pos()
                && response.dragged()
            {
                let local = Vec2::new(p.x - rect.left(), p.y - rect.top());
                let cam = self.session.camera;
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
                            .then(|| ik::drag_within_limits(&d.start, k, g, self.session.hand))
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
                let new = match (d.mode, new) {
                    (EditMode::Ik | EditMode::Rotate, Some(kp))
                        if self.clamp_limits && ik::finger_joint(k).is_some() =>
                    {
                        Some(limits::clamp(&kp, self.session.hand).unwrap_or(kp))
                    }
                    (_, new) => new,
                };
                if let Some(kp) = new
                    && kp.iter().all(|p| p.is_finite())
                    && kp != self.session.keypoints
                {
                    self.session.keypoints = kp;
                    self.dirty = true;
                }
            }
            if response.drag_stopped() || !ui.input(|i| i.pointer.primary_down()) {
                let d = self.drag.take().expect("checked above");
                if d.before != self.session {
                    self.history.record(d.before);
                }
                self.dirty = true; // refine at full resolution
            }
            return;
        }
        if response.dragged_by(egui::PointerButton::Primary) {
            let d = response.drag_delta();
            self.session.camera.orbit(Vec2::new(d.x, d.y));
        }
        if response.dragged_by(egui::PointerButton::Secondary)
            || response.dragged_by(egui::PointerButton::Middle)
        {
            let d = response.drag_delta();
            self.session.camera.pan(Vec2::new(d.x, d.y), rect.height());
        }
        if response.clicked() {
            self.selected = self.hover;
        }
    }

    fn central(&mut self, ui: &mut egui::Ui) {
        let rect = ui.available_rect_before_wrap();
        let response = ui.allocate_rect(rect, egui::Sense::click_and_drag());
        self.view_rect = Some(rect);
        self.interact(ui, &response, rect);
        self.update_mesh();
        self.write_probe(ui.ctx(), rect);
        if self.texture_dirty {
            let img = self.current_texture();
            if let Some(v) = &mut self.viewport {
                v.set_texture(&img);
            }
            self.texture_dirty = false;
        }
        let ppp = ui.ctx().pixels_per_point();
        let px = [
            (rect.width() * ppp).round().max(1.0) as u32,
            (rect.height() * ppp).round().max(1.0) as u32,
        ];
        if self.render_mode == RenderMode::Error
            && self.heat.is_none()
            && let (Some((cloud, _, _)), Some(m)) = (&self.scan, &self.mesh)
        {
            self.heat = Some(crate::studio::fitjob::distances_mm(
                &m.mesh.positions,
                cloud,
            ));
        }
        let vertices = self.vertices();
        let lines = self.lines();
        let triangles: Vec<[u32; 3]> = self
            .mesh
            .as_ref()
            .map(|m| m.mesh.triangles.clone())
            .unwrap_or_default();
        let cam = self.session.camera;
        let mode = self.render_mode.shader_index();
        if let Some(v) = &mut self.viewport {
            v.render(
                px,
                &Scene {
                    vertices: &vertices,
                    triangles: &triangles,
                    lines: &lines,
                    clip_from_world: cam.clip_from_world(rect.width() / rect.height().max(1.0)),
                    eye: cam.eye(),
                    mode,
                    background: [0.035, 0.04, 0.05],
                },
            );
            if let Some(id) = v.texture_id {
                egui::Image::new((id, rect.size())).paint_at(ui, rect);
            }
        }
        self.overlays(ui.painter(), rect);
    }

    fn status_bar(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            let fps = if self.frame_ms > 0.0 {
                1000.0 / self.frame_ms
            } else {
                0.0
            };
            ui.label(format!("{fps:.0} fps"));
            if let Some(m) = &self.mesh {
                ui.label(format!(
                    "inference {:.1} ms{} · {} vertices",
                    m.ms,
                    if m.coarse { " (drag LOD)" } else { "" },
                    m.mesh.positions.len()
                ));
            }
            ui.label(match (self.mode, self.poser.gpu_on()) {
                (Mode::Phrit, true) => "PHRIT (GPU)",
                (Mode::Phrit, false) => "PHRIT",
                (Mode::Lbs, _) => "LBS",
            });
            let mut cancel = false;
            if let Some((_, _, line)) = &self.fit {
                ui.spinner();
                ui.label(line.as_str());
                cancel = ui.button("Cancel fit").clicked();
            }
            if cancel && let Some((job, _, _)) = &self.fit {
                job.cancel();
            }
            if let Some((text, error)) = &self.status {
                let c = if *error {
                    Color32::from_rgb(255, 120, 100)
                } else {
                    Color32::from_rgb(150, 220, 150)
                };
                ui.colored_label(c, text);
            }
        });
    }

    /// Writes the session (pose, shape, view) and recent files every 2 s when they changed.
    /// Saves the session at most every 2 s while it changes; a pending save wakes the app up
    /// by itself, so an edit is on disk 2 s later even if nothing else happens.
    fn autosave(&mut self, ctx: &egui::Context) {
        let current = (self.session.clone(), self.recent.0.clone());
        if self.autosaved.as_ref() == Some(&current) {
            return;
        }
        let wait = 2.0 - self.last_autosave.elapsed().as_secs_f32();
        if wait > 0.0 || self.drag.is_some() {
            ctx.request_repaint_after(std::time::Duration::from_secs_f32(wait.max(0.1)));
            return;
        }
        self.write_autosave();
    }

    /// Writes the session to the autosave file now (when it changed).
    fn write_autosave(&mut self) {
        let current = (self.session.clone(), self.recent.0.clone());
        if self.autosaved.as_ref() == Some(&current) {
            return;
        }
        self.last_autosave = std::time::Instant::now();
        let Some(path) = autosave_path().filter(|_| self.autosave) else {
            return;
        };
        let a = Autosave {
            session: current.0.clone(),
            recent: current.1.clone(),
        };
        if let Ok(text) = serde_json::to_vec_pretty(&a)
            && path
                .parent()
                .is_some_and(|d| std::fs::create_dir_all(d).is_ok())
            && export::write_atomic(&path, &text).is_ok()
        {
            self.autosaved = Some(current);
        }
    }

    /// `--screenshot`: once the hand has been drawn for a few frames, capture the window.
    fn automation(&mut self, ctx: &egui::Context) {
        if let Some(rx) = &self.screenshot_rx
            && let Ok(r) = rx.try_recv()
        {
            self.screenshot_rx = None;
            match r {
                Ok(p) => self.set_status(format!("screenshot {}", p.display()), false),
                Err(e) => {
                    eprintln!("error: {e}");
                    self.set_status(e, true);
                }
            }
            if self.exit_after_screenshot {
                ctx.send_viewport_cmd(egui::ViewportCommand::Close);
            }
        }
        if self.frames == 2
            && let Some(p) = self.pending_fit.take()
        {
            self.fit_to_scan(&p, ctx);
        }
        if self.frames >= 5
            && self.fit.is_none()
            && !self.dirty
            && let Some(path) = self.screenshot.take()
        {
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
}

impl eframe::App for Studio {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        let ctx = ui.ctx().clone();
        let now = std::time::Instant::now();
        if let Some(t) = self.last_frame {
            let ms = now.duration_since(t).as_secs_f64() * 1e3;
            self.frame_ms = 0.9 * self.frame_ms + 0.1 * ms;
        }
        self.last_frame = Some(now);
        self.frames += 1;
        self.shortcuts(&ctx);
        self.poll_fit();
        egui::Panel::top("menu").show(ui, |ui| self.menu(ui));
        egui::Panel::bottom("status").show(ui, |ui| self.status_bar(ui));
        egui::Panel::left("controls")
            .default_size(270.0)
            .show(ui, |ui| self.left_panel(ui));
        egui::Panel::right("view")
            .default_size(230.0)
            .show(ui, |ui| self.right_panel(ui));
        egui::CentralPanel::default()
            .frame(egui::Frame::NONE)
            .show(ui, |ui| self.central(ui));
        self.automation(&ctx);
        self.autosave(&ctx);
    }

    fn on_exit(&mut self) {
        self.write_autosave();
    }
}

/// Parses a `losses.csv` (header row, then numbers) into column names and rows.
pub fn parse_losses(text: &str) -> Option<(Vec<String>, Vec<Vec<f64>>)> {
    let mut lines = text.lines();
    let names: Vec<String> = lines
        .next()?
        .split(',')
        .map(|s| s.trim().to_string())
        .collect();
    let rows: Vec<Vec<f64>> = lines
        .filter_map(|l| {
            l.split(',')
                .map(|v| v.trim().parse::<f64>().ok())
                .collect::<Option<Vec<f64>>>()
        })
        .filter(|r| r.len() == names.len())
        .collect();
    (!rows.is_empty()).then_some((names, rows))
}

//! Building the studio: the template, the model (falling back to LBS with a message), the first
//! session (a pose file, a preset, or the autosaved session), the viewport's GPU resources and
//! the start-up view. Every failure short of a missing template becomes a status message.

use super::automation::{Automation, PendingFit};
use super::autosave::{self, Autosave, Autosaver};
use super::loss_window::{LossWindow, parse_losses};
use super::viewport::Viewport;
use super::{Studio, StudioOptions, hands};
use crate::camera::OrbitCamera;
use crate::hand::Hand;
use crate::skeleton::kinematics::NamedPose;
use crate::studio::state::RecentFiles;
use crate::studio::{History, Mode, Poser, RenderMode, Session, ShapeSpace};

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
            timeline: None,
            other: None,
        };
        if let Some(name) = &opts.preset {
            match NamedPose::from_name(name) {
                Some(p) => session.keypoints = p.keypoints(&rest),
                None => status = Some((format!("unknown preset {name:?}"), true)),
            }
        }
        let mut recent = RecentFiles::default();
        // Restore the autosaved session when starting without a pose.
        let restored: Option<Autosave> = autosave::restore(!opts.no_autosave);
        let mut was_restored = false;
        if let Some(a) = restored {
            recent.0 = a.recent;
            let other_fits = a.session.other.as_ref().is_none_or(|o| {
                o.shape.len() == session.shape.len()
                    && o.hand != a.session.hand
                    && o.keypoints.iter().all(|p| p.is_finite())
            });
            let fits = a.session.shape.len() == session.shape.len()
                && a.session.keypoints.iter().all(|p| p.is_finite())
                && other_fits;
            if opts.keypoints.is_none() && opts.preset.is_none() && fits {
                session = a.session;
                was_restored = true;
                status = status.or(Some(("restored the autosaved session".into(), false)));
            }
        }
        if let Some(path) = &opts.keypoints {
            match hands::read_poses(path) {
                Ok(file) => {
                    session.hand = file.poses[0].0;
                    session.set_poses(&file.poses);
                    recent.add(path.clone());
                }
                Err(e) => status = Some((e, true)),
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
            recent,
            status,
            mesh: None,
            other_mesh: None,
            dirty: true,
            viewport,
            view_rect: None,
            render_mode: RenderMode::Shaded,
            wireframe: false,
            grid: true,
            texture: Default::default(),
            overlays: Default::default(),
            tool: Default::default(),
            export: Default::default(),
            losses: LossWindow::new(losses),
            frames: Default::default(),
            player: Default::default(),
            scan: None,
            show_scan: true,
            fit: None,
            heat: None,
            photo_fit: None,
            personal: None,
            detect_job: None,
            hand_box: Default::default(),
            video_job: None,
            video: None,
            backdrop: None,
            backdrop_uploaded: true,
            photo_window: Default::default(),
            depth_window: Default::default(),
            retarget: Default::default(),
            automation: Automation::new(
                opts.screenshot,
                opts.exit_after_screenshot,
                pending_fit(opts.fit, opts.fit_photo, opts.fit_depth),
            ),
            autosave: Autosaver::new(!opts.no_autosave),
        };
        // A personal model's own texture (baked from coloured scans), shown textured.
        if let Some(t) = s.poser.model.as_ref().and_then(|m| m.texture_file()) {
            s.load_texture(&t);
        }
        if let Some(p) = &opts.sequence {
            s.open_sequence(p);
            s.history = History::default();
        }
        if !was_restored {
            s.home_view();
            s.frame_scene();
        }
        Ok(s)
    }
}

/// The command line's start-up fit: a scan, else a photo, else a depth image.
fn pending_fit(
    scan: Option<std::path::PathBuf>,
    photo: Option<crate::fit::inputs::PhotoFiles>,
    depth: Option<crate::fit::inputs::DepthFiles>,
) -> Option<PendingFit> {
    scan.map(PendingFit::Scan)
        .or(photo.map(PendingFit::Photo))
        .or(depth.map(PendingFit::Depth))
}

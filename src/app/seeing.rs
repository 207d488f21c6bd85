//! *File › Open photo…* and *File › Open video…*: the studio finds the hands itself. A photo's
//! hands are detected and fitted on a [`DetectPhotoJob`] and land as the scene's hands, seen
//! through the photo's camera with the detected landmarks marked by confidence; a video is
//! tracked on a [`VideoJob`] (progress and Cancel in a small window) into a clip on the
//! timeline, with the video's frame behind the hand at each playhead position. *Re-detect
//! frame* runs the detector and the fit again on the frame under the playhead and keys the
//! result there. *File › Open keypoint folder…* lifts another tool's per-frame 2D keypoints
//! to a clip on the same job, its keypoints marked on a plain picture of the camera's size.

use std::path::Path;
use std::sync::Arc;

use eframe::egui;
use image::RgbImage;

use super::Studio;
use super::photo::mean_depth;
use crate::skeleton::Skeleton;
use crate::studio::photojob::{DetectPhotoJob, DetectedPhoto, PhotoSource};
use crate::studio::videojob::{JobProgress, TrackedVideo, VideoJob};
use crate::studio::{Backdrop, BackdropKind};

/// The plain picture a keypoint folder's clip is seen on (it has no frames).
const KEYPOINTS_BACKGROUND: [u8; 3] = [48, 52, 58];

/// A tracked video's frames and detections, shown behind the clip.
pub(super) struct VideoBackdrop {
    /// The video.
    pub(super) video: TrackedVideo,
    /// The frame the backdrop shows now.
    shown: Option<usize>,
}

impl VideoBackdrop {
    /// Whether the backdrop shows the video's first frame (where a box seeds the tracker).
    pub(super) fn on_first_frame(&self) -> bool {
        self.shown == Some(0)
    }
}

impl Studio {
    /// Whether a photo or video is being opened.
    pub(super) fn seeing_busy(&self) -> bool {
        self.detect_job.is_some() || self.video_job.is_some()
    }

    /// The hand's own skeleton when the studio's model is a personal one: its proportions
    /// bind the fits to photos and videos (`phrit fit --model MYHAND` does the same). A
    /// personal model whose report cannot be read is an error (the fit is not started), as
    /// in the CLI.
    pub(super) fn proportions(&self) -> Result<Option<crate::skeleton::Skeleton>, String> {
        let Some(dir) = self.poser.model.as_ref().and_then(|m| m.dir.as_deref()) else {
            return Ok(None);
        };
        crate::personal::proportions(dir).map_err(|e| format!("the hand's proportions: {e}"))
    }

    /// Detects and fits every hand of the photo at `path` in the background (File › Open
    /// photo…); the hands replace the scene's when it ends.
    pub fn open_photo(&mut self, path: &Path, ctx: &egui::Context) {
        if self.fitting() {
            return self.set_status("busy: open the photo when the running job ends", true);
        }
        let proportions = match self.proportions() {
            Ok(p) => p.into_iter().collect(),
            Err(e) => return self.set_status(e, true),
        };
        let ctx2 = ctx.clone();
        self.detect_job = Some(DetectPhotoJob::start(
            PhotoSource::File(path.to_path_buf()),
            self.poser.template.rest.clone(),
            proportions,
            Box::new(move || ctx2.request_repaint()),
        ));
        self.set_status(format!("finding the hands in {}…", path.display()), false);
    }

    /// Tracks the video at `path` into a clip in the background (File › Open video…).
    pub fn open_video(&mut self, path: &Path, ctx: &egui::Context) {
        self.track_video(path, Vec::new(), ctx);
    }

    /// Lifts the folder `dir` of another tool's per-frame 2D keypoint files (OpenPose's,
    /// `phrit detect`'s, MediaPipe's) to a clip in the background (File › Open keypoint
    /// folder…), seen by the camera file `camera` (else the default camera of the size the
    /// files state), at 30 frames a second (the files hold no times), as `phrit track FOLDER`
    /// does.
    pub fn open_keypoint_folder(&mut self, dir: &Path, camera: Option<&Path>, ctx: &egui::Context) {
        if self.fitting() {
            return self.set_status("busy: open the folder when the running job ends", true);
        }
        let camera = match camera.map(crate::camera::pinhole::Camera::load).transpose() {
            Ok(c) => c.zip(camera.map(|p| p.display().to_string())),
            Err(e) => return self.set_status(format!("open keypoint folder: {e}"), true),
        };
        let folder = crate::fit::video::KeypointFolder {
            dir: dir.to_path_buf(),
            camera,
            fps: 30.0,
            frames: None,
        };
        let proportions = match self.proportions() {
            Ok(p) => p,
            Err(e) => return self.set_status(e, true),
        };
        let ctx2 = ctx.clone();
        self.video_job = Some(VideoJob::start_folder(
            folder,
            self.poser.template.rest.clone(),
            proportions,
            Arc::new(move || ctx2.request_repaint()),
        ));
        self.set_status(
            format!("lifting the 2D keypoints of {} to 3D…", dir.display()),
            false,
        );
    }

    /// Tracks the video at `path` in the background, the hands in `boxes` (on its first
    /// frame) followed from there.
    pub(super) fn track_video(
        &mut self,
        path: &Path,
        boxes: Vec<crate::detector::HandBox>,
        ctx: &egui::Context,
    ) {
        if self.fitting() {
            return self.set_status("busy: open the video when the running job ends", true);
        }
        let proportions = match self.proportions() {
            Ok(p) => p,
            Err(e) => return self.set_status(e, true),
        };
        let ctx2 = ctx.clone();
        let boxed = !boxes.is_empty();
        match VideoJob::start(
            path.to_path_buf(),
            self.poser.template.rest.clone(),
            proportions,
            boxes,
            Arc::new(move || ctx2.request_repaint()),
        ) {
            Ok(job) => {
                self.video_job = Some(job);
                let from = if boxed { " from the box" } else { "" };
                self.set_status(
                    format!("tracking the hands of {}{from}…", path.display()),
                    false,
                );
            }
            Err(e) => self.set_status(format!("open video: {e}"), true),
        }
    }

    /// Runs the detector and the fit again on the video frame under the playhead; the hands
    /// found are keyed there (one edit).
    pub(super) fn redetect_frame(&mut self, ctx: &egui::Context) {
        let Some(v) = &self.video else {
            return self.set_status("no video: File › Open video…", true);
        };
        let frame = self
            .session
            .timeline
            .as_ref()
            .map_or(0, |t| t.current_frame());
        let Some(image) = v.video.frames.get(frame) else {
            return self.set_status(format!("frame {frame} is not kept in memory"), true);
        };
        if self.fitting() {
            return self.set_status("busy: re-detect when the running job ends", true);
        }
        // The hands' own proportions: a personal model's, else each side's clip's (the
        // frame keyed into a clip of one skeleton keeps it).
        let proportions: Vec<Skeleton> = match self.proportions() {
            Ok(Some(p)) => vec![p],
            Ok(None) => self.clip_skeletons(frame),
            Err(e) => return self.set_status(e, true),
        };
        let ctx2 = ctx.clone();
        self.detect_job = Some(DetectPhotoJob::start(
            PhotoSource::Frame {
                image: image.clone(),
                camera: v.video.camera,
                name: v.video.name.clone(),
                frame,
            },
            self.poser.template.rest.clone(),
            proportions,
            Box::new(move || ctx2.request_repaint()),
        ));
        self.set_status(format!("finding the hands in frame {frame}…"), false);
    }

    /// The skeleton of each side's clip at `frame` (the main hand's first), where it is a
    /// valid hand.
    fn clip_skeletons(&self, frame: usize) -> Vec<Skeleton> {
        let s = self.session();
        let main = s.timeline.as_ref().map(|t| (s.hand, t));
        let other = s
            .other
            .as_ref()
            .and_then(|o| o.timeline.as_ref().map(|t| (o.hand, t)));
        main.into_iter()
            .chain(other)
            .filter_map(|(hand, t)| Skeleton::new(t.pose_at(frame as f32)?, hand).ok())
            .collect()
    }

    /// Applies a finished photo or video job; an error goes to the status bar, the session
    /// untouched.
    pub(super) fn poll_seeing(&mut self, ctx: &egui::Context) {
        if let Some(result) = self.detect_job.as_ref().and_then(DetectPhotoJob::poll) {
            self.detect_job = None;
            match result {
                Ok(found) if found.frame.is_some() => self.key_detected_frame(found),
                Ok(found) if found.boxed => self.apply_boxed(found),
                Ok(found) => self.apply_photo(found),
                Err(e) => self.set_status(format!("open photo: {e}"), true),
            }
        }
        if let Some(result) = self.video_job.as_ref().and_then(VideoJob::poll) {
            self.video_job = None;
            match result {
                Ok(video) => self.apply_video(video),
                Err(e) => self.set_status(format!("open: {e}"), true),
            }
        }
        if let Some(job) = &self.video_job {
            let progress = job.progress();
            let mut cancel = false;
            let title = match job.path.is_dir() {
                true => "Open keypoint folder",
                false => "Open video",
            };
            egui::Window::new(title)
                .collapsible(false)
                .resizable(false)
                .show(ctx, |ui| {
                    ui.label(job.path.display().to_string());
                    let bar = match progress {
                        JobProgress::Frames(done, Some(n)) if n > 0 => {
                            egui::ProgressBar::new(done as f32 / n as f32)
                                .text(format!("{done} of {n} frames"))
                        }
                        JobProgress::Frames(done, _) => {
                            egui::ProgressBar::new(0.0).text(format!("{done} frames"))
                        }
                        JobProgress::Shape(done, n) => {
                            egui::ProgressBar::new(done as f32 / n.max(1) as f32)
                                .text(format!("one shape for the clip: {done} of {n} hands"))
                        }
                    };
                    ui.add(bar);
                    cancel = ui.button("Cancel").clicked();
                });
            if cancel {
                job.cancel();
            }
        }
        self.follow_video_frame();
    }

    /// The photo's hands become the scene's, seen through its camera (one edit).
    fn apply_photo(&mut self, found: DetectedPhoto) {
        if found.hands.is_empty() {
            // Shown all the same, for a box to be drawn on it; the hands stay as they were.
            let backdrop = Backdrop::new(
                found.photo,
                found.camera,
                found.name.clone(),
                BackdropKind::Photo,
            );
            let view = backdrop.view(0.5);
            self.video = None;
            self.set_backdrop(backdrop);
            self.edit(|s| s.camera = view);
            return self.set_status(
                format!(
                    "{}: the palm detector found no hand: File › Find a hand in a box… and drag a box around one",
                    found.name
                ),
                true,
            );
        }
        let mut backdrop = Backdrop::new(
            found.photo,
            found.camera,
            found.name.clone(),
            BackdropKind::Photo,
        );
        for h in &found.hands {
            backdrop.keypoints.extend(h.detected.points());
            backdrop.confidence.extend(h.detected.confidence());
        }
        let poses: Vec<_> = found
            .hands
            .iter()
            .map(|h| (h.fit.hand, h.fit.keypoints))
            .collect();
        let depth = mean_depth(&poses[0].1);
        let view = backdrop.view(depth);
        self.video = None;
        self.set_backdrop(backdrop);
        self.edit(|s| {
            s.set_poses(&poses);
            s.timeline = None;
            s.camera = view;
        });
        self.tool.selected = None;
        let hands: Vec<String> = found
            .hands
            .iter()
            .map(|h| {
                format!(
                    "{} (presence {:.2}, {:.1} px)",
                    h.fit.hand, h.detected.presence, h.fit.mean_reprojection_px
                )
            })
            .collect();
        self.set_status(
            format!(
                "{}: found and fitted the {} hand{}; undo returns to the scene before",
                found.name,
                hands.join(" and "),
                if hands.len() > 1 { "s" } else { "" }
            ),
            false,
        );
    }

    /// A re-detected frame's hands keyed at that frame of their clips (one edit).
    fn key_detected_frame(&mut self, found: DetectedPhoto) {
        let frame = found.frame.unwrap_or(0);
        let poses: Vec<_> = found
            .hands
            .iter()
            .map(|h| (h.fit.hand, h.fit.keypoints))
            .collect();
        let mut keyed = Vec::new();
        self.edit(|s| {
            for (hand, kp) in &poses {
                let timeline = if s.hand == *hand {
                    s.timeline.as_mut()
                } else {
                    s.other
                        .as_mut()
                        .filter(|o| o.hand == *hand)
                        .and_then(|o| o.timeline.as_mut())
                };
                if let Some(t) = timeline {
                    t.set_key(frame, *kp);
                    keyed.push(hand.name());
                }
            }
            // The main hand shows its clip at the playhead (else the pose shown before would
            // be keyed back over the new key), and the other hand follows.
            if let Some(pose) = s
                .timeline
                .as_ref()
                .and_then(|t| t.pose_at(t.current_frame() as f32))
            {
                s.keypoints = pose;
            }
            s.follow_playhead();
        });
        if let (Some(v), Some(b)) = (&mut self.video, &mut self.backdrop) {
            b.keypoints.clear();
            b.confidence.clear();
            for h in &found.hands {
                b.keypoints.extend(h.detected.points());
                b.confidence.extend(h.detected.confidence());
            }
            v.shown = Some(frame);
        }
        if keyed.is_empty() {
            self.set_status(
                format!("frame {frame}: the hands found have no clip to key"),
                true,
            );
        } else {
            self.set_status(
                format!(
                    "frame {frame}: re-detected and keyed the {} hand",
                    keyed.join(" and ")
                ),
                false,
            );
        }
    }

    /// A tracked video becomes the scene's clip, its first frame behind the hands; one in
    /// which no hand was found is shown all the same (its first frame, the hands as they
    /// were), for a box to be drawn on it.
    fn apply_video(&mut self, video: TrackedVideo) {
        // A keypoint folder has no frames: its keypoints are drawn on a plain picture.
        let first = match (video.frames.first(), video.from_keypoints) {
            (Some(f), _) => f.clone(),
            (None, true) => RgbImage::from_pixel(
                video.camera.width,
                video.camera.height,
                image::Rgb(KEYPOINTS_BACKGROUND),
            ),
            (None, false) => {
                return self.set_status(format!("{}: no frames kept", video.name), true);
            }
        };
        if video.clip.hands.is_empty() {
            let backdrop =
                Backdrop::new(first, video.camera, video.name.clone(), BackdropKind::Photo);
            let view = backdrop.view(0.5);
            let status = format!(
                "{}: the palm detector found no hand in any frame: File › Find a hand in a box… and drag a box around one on the first frame",
                video.name
            );
            self.set_backdrop(backdrop);
            self.edit(|s| s.camera = view);
            self.video = Some(VideoBackdrop {
                video,
                shown: Some(0),
            });
            return self.set_status(status, true);
        }
        let depth = video
            .clip
            .hands
            .first()
            .map_or(0.5, |t| mean_depth(&t.frames[0]));
        let backdrop = Backdrop::new(first, video.camera, video.name.clone(), BackdropKind::Photo);
        let view = backdrop.view(depth);
        self.load_clip(&video.clip, video.fps);
        self.session.camera = view;
        self.set_backdrop(backdrop);
        let frames = video.clip.frame_count();
        let kept = video.frames.len();
        let sides: Vec<&str> = video.clip.hands.iter().map(|t| t.hand.name()).collect();
        let status = format!(
            "tracked {}: {frames} frames at {:.3} fps ({} hand){}",
            video.name,
            video.fps,
            sides.join(" and "),
            if kept < frames {
                format!("; frames after {kept} are not shown (memory)")
            } else {
                String::new()
            }
        );
        self.video = Some(VideoBackdrop { video, shown: None });
        self.set_status(status, false);
    }

    /// Shows the video frame under the playhead behind the hands, with that frame's detected
    /// landmarks.
    pub(super) fn follow_video_frame(&mut self) {
        let (Some(v), Some(b)) = (&mut self.video, &mut self.backdrop) else {
            return;
        };
        if b.name != v.video.name {
            // Another picture replaced the video's (Fit to photo…, Open photo…).
            self.video = None;
            return;
        }
        let frame = self
            .session
            .timeline
            .as_ref()
            .map_or(0, |t| t.current_frame());
        if v.shown == Some(frame) {
            return;
        }
        match v.video.frames.get(frame) {
            Some(image) => {
                b.image = image.clone();
                self.backdrop_uploaded = false;
            }
            // A keypoint folder's picture stays; a video's frames past those kept are not shown.
            None if v.video.from_keypoints => {}
            None => return,
        }
        b.keypoints.clear();
        b.confidence.clear();
        for (_, per_frame) in &v.video.seen {
            if let Some(Some(points)) = per_frame.get(frame) {
                for (p, c) in points {
                    b.keypoints.push(*p);
                    b.confidence.push(*c);
                }
            }
        }
        v.shown = Some(frame);
    }

    /// Whether a tracked video's frames are behind the clip (for the menu; not a keypoint
    /// folder's clip).
    pub(super) fn has_video(&self) -> bool {
        self.video.as_ref().is_some_and(|v| !v.video.from_keypoints)
    }
}

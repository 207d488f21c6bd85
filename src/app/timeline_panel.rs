//! The timeline at the bottom of the window and what it drives: the clip in the session
//! ([`crate::studio::Timeline`]), playback (play/pause, loop, speed, at the drag level of
//! detail while playing), the scrub bar with keyframe ticks, keyframe insert/delete/move,
//! the clean-up of a loaded clip (smoothing strength, applied as it changes), and the clip's
//! files: open and save a sequence, export the animation (`phrit animate`'s formats) on a
//! background thread. Any edit of the pose at a frame sets a keyframe there.

use std::path::{Path, PathBuf};
use std::sync::mpsc::{Receiver, channel};

use eframe::egui;

use super::Studio;
use crate::animate::{Clip, Summary, Target};
use crate::formats::{self, Format, Recording, Track};
use crate::hand::Hand;
use crate::motion::{self, CleanOptions, Frame, OfflineOptions, OneEuroOptions, Smoothing};
use crate::posing::Posing;
use crate::studio::timeline::DEFAULT_FPS;
use crate::studio::{Mode, Timeline};

/// The clean-up the timeline applies to a loaded clip.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum CleanUp {
    /// The clip as read.
    Off,
    /// One skeleton per clip, no smoothing.
    Skeleton,
    /// The offline zero-lag smoother (strength: its sigma in seconds).
    Offline,
    /// The online One-Euro filter (strength: 1 / its minimum cutoff in Hz).
    OneEuro,
}

/// Playback and the timeline's settings (not part of the undoable session).
pub(super) struct Player {
    /// Whether the clip is playing.
    pub(super) playing: bool,
    /// Whether playback wraps at the end.
    pub(super) looping: bool,
    /// Playback speed (1 = the clip's fps).
    pub(super) speed: f32,
    /// The loaded clip as read, per hand, which the clean-up smooths.
    sources: Vec<(Hand, Vec<Frame>)>,
    /// The clean-up applied to `sources`.
    pub(super) clean: CleanUp,
    /// Its strength (see [`CleanUp`]).
    pub(super) strength: f32,
    /// Export the animation as morph targets (glTF) rather than a skin.
    pub(super) morph: bool,
    /// The export running in the background: its destination and its result.
    export: Option<(PathBuf, Receiver<Result<Summary, String>>)>,
}

impl Default for Player {
    fn default() -> Self {
        Player {
            playing: false,
            looping: true,
            speed: 1.0,
            sources: Vec::new(),
            clean: CleanUp::Off,
            strength: 0.2,
            morph: false,
            export: None,
        }
    }
}

impl Studio {
    /// The timeline panel (a "New clip" button when there is none).
    pub(super) fn timeline_panel(&mut self, ui: &mut egui::Ui) {
        let Some(t) = self.session.timeline.clone() else {
            ui.horizontal(|ui| {
                ui.label("No clip.");
                if ui
                    .button("New clip")
                    .on_hover_text("a 2-second clip whose first keyframe is this pose")
                    .clicked()
                {
                    let pose = self.session.keypoints;
                    self.edit(|s| s.timeline = Some(Timeline::new(pose, 61, DEFAULT_FPS)));
                }
                if ui.button("Open sequence…").clicked() {
                    self.open_sequence_dialog();
                }
            });
            return;
        };
        let frame = t.current_frame();
        ui.horizontal(|ui| {
            if ui.button("First").on_hover_text("first frame").clicked() {
                self.seek(0);
            }
            let label = if self.player.playing { "Pause" } else { "Play" };
            if ui.button(label).clicked() {
                self.toggle_play();
            }
            ui.checkbox(&mut self.player.looping, "loop");
            ui.add(
                egui::Slider::new(&mut self.player.speed, 0.1..=4.0)
                    .text("speed")
                    .logarithmic(true),
            );
            ui.separator();
            ui.label(format!("frame {frame} / {}", t.frames - 1));
            ui.label(format!("{:.2} s", frame as f32 / t.fps));
            let mut fps = t.fps;
            let mut frames = t.frames;
            let l = ui.label("fps");
            ui.add(egui::DragValue::new(&mut fps).range(1.0..=240.0))
                .labelled_by(l.id);
            let l = ui.label("frames");
            ui.add(egui::DragValue::new(&mut frames).range(1..=100_000))
                .labelled_by(l.id);
            if fps != t.fps || frames != t.frames {
                self.edit(|s| {
                    if let Some(t) = &mut s.timeline {
                        t.fps = fps;
                        t.frames = frames.max(t.keys.keys().next_back().map_or(1, |k| k + 1));
                        t.playhead = t.playhead.min((t.frames - 1) as f32);
                    }
                });
            }
            ui.separator();
            let on_key = t.keys.contains_key(&frame);
            if ui
                .add_enabled(!on_key, egui::Button::new("Set key"))
                .on_hover_text("set a keyframe here with this pose")
                .clicked()
            {
                let pose = self.session.keypoints;
                self.edit(|s| {
                    if let Some(t) = &mut s.timeline {
                        t.set_key(frame, pose);
                    }
                });
            }
            if ui
                .add_enabled(on_key && t.keys.len() > 1, egui::Button::new("Delete key"))
                .clicked()
            {
                self.delete_key(frame);
            }
            for (text, to) in [
                ("Move key <", frame.checked_sub(1)),
                ("Move key >", Some(frame + 1)),
            ] {
                let ok = on_key && to.is_some_and(|f| f < t.frames);
                if ui
                    .add_enabled(ok, egui::Button::new(text))
                    .on_hover_text("move this keyframe one frame")
                    .clicked()
                    && let Some(to) = to
                {
                    self.edit(|s| {
                        if let Some(t) = &mut s.timeline
                            && t.move_key(frame, to)
                        {
                            t.playhead = to as f32;
                        }
                    });
                }
            }
            let (before, after) = t.neighbours();
            if ui
                .add_enabled(before.is_some(), egui::Button::new("< Prev key"))
                .clicked()
                && let Some(k) = before
            {
                self.seek(k);
            }
            if ui
                .add_enabled(after.is_some(), egui::Button::new("Next key >"))
                .clicked()
                && let Some(k) = after
            {
                self.seek(k);
            }
        });
        self.scrub_bar(ui, &t);
        ui.horizontal(|ui| self.clean_up_row(ui));
    }

    /// The scrub bar: a slider over the frames with a tick per keyframe below it.
    fn scrub_bar(&mut self, ui: &mut egui::Ui, t: &Timeline) {
        let mut f = t.current_frame();
        let r = ui
            .scope(|ui| {
                ui.spacing_mut().slider_width = (ui.available_width() - 60.0).max(100.0);
                ui.add(
                    egui::Slider::new(&mut f, 0..=t.frames - 1)
                        .show_value(false)
                        .text("frame"),
                )
            })
            .inner;
        if r.changed() {
            self.seek(f);
        }
        let rect = r.rect;
        let painter = ui.painter();
        let last = (t.frames - 1).max(1) as f32;
        for &k in t.keys.keys() {
            let x = rect.left() + 6.0 + (rect.width() - 12.0) * k as f32 / last;
            painter.line_segment(
                [
                    egui::pos2(x, rect.bottom() - 3.0),
                    egui::pos2(x, rect.bottom() + 3.0),
                ],
                egui::Stroke::new(2.0, egui::Color32::from_rgb(255, 200, 60)),
            );
        }
    }

    /// The clean-up controls, applied to the loaded clip as they change.
    fn clean_up_row(&mut self, ui: &mut egui::Ui) {
        let before = (self.player.clean, self.player.strength);
        egui::ComboBox::from_label("clean-up")
            .selected_text(match self.player.clean {
                CleanUp::Off => "off",
                CleanUp::Skeleton => "one skeleton",
                CleanUp::Offline => "offline smoothing",
                CleanUp::OneEuro => "One-Euro",
            })
            .show_ui(ui, |ui| {
                let c = &mut self.player.clean;
                ui.selectable_value(c, CleanUp::Off, "off");
                ui.selectable_value(c, CleanUp::Skeleton, "one skeleton");
                ui.selectable_value(c, CleanUp::Offline, "offline smoothing");
                ui.selectable_value(c, CleanUp::OneEuro, "One-Euro");
            });
        let enabled = matches!(self.player.clean, CleanUp::Offline | CleanUp::OneEuro);
        ui.add_enabled(
            enabled,
            egui::Slider::new(&mut self.player.strength, 0.02..=1.0)
                .text("strength")
                .logarithmic(true),
        );
        if (self.player.clean, self.player.strength) != before {
            self.apply_clean_up();
        }
        ui.separator();
        ui.checkbox(&mut self.player.morph, "export as morph targets");
        if ui.button("Export animation…").clicked() {
            self.export_animation_dialog();
        }
        if let Some((p, _)) = &self.player.export {
            ui.spinner();
            ui.label(format!("exporting {}", p.display()));
        }
        if ui.button("Close clip").clicked() {
            self.player.playing = false;
            self.player.sources.clear();
            self.edit(|s| {
                s.timeline = None;
                if let Some(o) = &mut s.other {
                    o.timeline = None;
                }
            });
        }
    }

    /// Moves the playhead to `frame` and shows its pose (not an edit: undo skips it).
    pub fn seek(&mut self, frame: usize) {
        self.player.playing = false;
        if let Some(t) = &mut self.session.timeline {
            t.playhead = frame.min(t.frames - 1) as f32;
            if let Some(p) = t.pose_at(t.playhead) {
                self.session.keypoints = p;
                self.dirty = true;
            }
        }
    }

    /// Play or pause (pausing lands on a whole frame and re-poses at full resolution).
    pub(super) fn toggle_play(&mut self) {
        if self.player.playing {
            self.player.playing = false;
            let f = self.session.timeline.as_ref().map(Timeline::current_frame);
            if let Some(f) = f {
                self.seek(f);
            }
        } else if let Some(t) = &mut self.session.timeline {
            if t.current_frame() + 1 >= t.frames && !self.player.looping {
                t.playhead = 0.0;
            }
            self.player.playing = true;
        }
    }

    /// Deletes the keyframe at `frame`, as one edit.
    pub(super) fn delete_key(&mut self, frame: usize) {
        self.edit(|s| {
            if let Some(t) = &mut s.timeline
                && t.delete_key(frame)
                && let Some(p) = t.pose_at(t.playhead)
            {
                s.keypoints = p;
            }
        });
    }

    /// Once a frame, before the panels: advances playback by the frame's time.
    /// The other hand's clip, if any, follows the edited clip's playhead.
    pub(super) fn play_timeline(&mut self, ctx: &egui::Context) {
        self.poll_animation_export();
        self.session.follow_playhead();
        if !self.player.playing {
            return;
        }
        let dt = ctx.input(|i| i.stable_dt).clamp(0.0, 0.1);
        let (speed, looping) = (self.player.speed, self.player.looping);
        let Some(t) = &mut self.session.timeline else {
            self.player.playing = false;
            return;
        };
        let going = t.advance(dt, speed, looping);
        if let Some(p) = t.pose_at(t.playhead) {
            self.session.keypoints = p;
            self.dirty = true;
        }
        self.session.follow_playhead();
        if going {
            ctx.request_repaint();
        } else {
            self.toggle_play();
        }
    }

    /// Once a frame, after the panels: an edit of the pose (a drag, a preset, a fit, typed
    /// numbers) sets a keyframe at the playhead's frame, and pauses playback.
    pub(super) fn key_edits(&mut self) {
        let Some(t) = &self.session.timeline else {
            return;
        };
        let f = t.current_frame();
        let expected = if self.player.playing {
            t.pose_at(t.playhead)
        } else {
            t.pose_at(f as f32)
        };
        if expected == Some(self.session.keypoints) {
            return;
        }
        self.player.playing = false;
        let pose = self.session.keypoints;
        if let Some(t) = &mut self.session.timeline {
            t.playhead = f as f32;
            t.set_key(f, pose);
        }
    }

    /// File › Open sequence…
    pub(super) fn open_sequence_dialog(&mut self) {
        if let Some(p) = rfd::FileDialog::new()
            .add_filter("keypoint sequence", &["json", "jsonl", "npy", "npz", "pkl"])
            .add_filter("all files", &["*"])
            .pick_file()
        {
            self.open_sequence(&p);
        }
    }

    /// Opens a keypoint sequence (any format `phrit formats` lists) as the clip, one keyframe
    /// per frame, as one edit. Every hand of the file gets its clip (the session's hand stays
    /// edited when the file has it); the scene's other hands are replaced.
    pub(super) fn open_sequence(&mut self, path: &Path) {
        // Read as every command reads a clip: the right hand first, and a file without
        // timing at 30 fps (said in the status line).
        let clip = match motion::read_clip(path, &motion::ClipOptions::default()) {
            Ok(c) => c,
            Err(e) => return self.set_status(e.to_string(), true),
        };
        let fps = clip.fps();
        let assumed = match clip.timing {
            motion::Timing::Assumed => ", assumed: the file gives no timing",
            _ => "",
        };
        let (rec, tracks) = (&clip.recording, &clip.recording.hands);
        self.load_clip(rec, fps);
        self.recent.add(path.to_path_buf());
        let sides: Vec<&str> = tracks.iter().map(|t| t.hand.name()).collect();
        let status = format!(
            "opened clip {}: {} frames at {fps:.3} fps{assumed} ({} hand)",
            path.display(),
            rec.frame_count(),
            sides.join(" and ")
        );
        self.set_status(status, false);
    }

    /// Makes every hand of `rec` (at `fps`) the scene's clip, one keyframe per frame, as one
    /// edit (the scene's other hands are replaced; the session's hand stays edited when `rec`
    /// has it); the clean-up starts from these frames.
    pub(super) fn load_clip(&mut self, rec: &crate::formats::Recording, fps: f32) {
        let tracks = &rec.hands;
        let poses: Vec<(Hand, Frame)> = tracks.iter().map(|t| (t.hand, t.frames[0])).collect();
        self.player = Player {
            sources: tracks.iter().map(|t| (t.hand, t.frames.clone())).collect(),
            ..Player::default()
        };
        self.edit(|s| {
            s.set_poses(&poses);
            for t in tracks {
                let clip = Some(Timeline::from_frames(&t.frames, fps));
                match &mut s.other {
                    Some(o) if o.hand == t.hand => o.timeline = clip,
                    _ => s.timeline = clip,
                }
            }
        });
        self.tool.selected = None;
    }

    /// The loaded clip of `hand` as read (its timeline sampled when nothing was loaded).
    fn source_of(&mut self, hand: Hand, timeline: &Timeline) -> Vec<Frame> {
        if let Some((_, f)) = self.player.sources.iter().find(|(h, _)| *h == hand) {
            return f.clone();
        }
        let f = timeline.sample();
        self.player.sources.push((hand, f.clone()));
        f
    }

    /// Re-cleans the loaded clip (every hand's) with the current clean-up settings, as one
    /// edit.
    fn apply_clean_up(&mut self) {
        let Some(t) = self.session.timeline.clone() else {
            return;
        };
        let other = self
            .session
            .other
            .as_ref()
            .and_then(|o| Some((o.hand, o.timeline.clone()?)));
        let edited = match self.clean_clip(self.session.hand, &t) {
            Ok(c) => c,
            Err(e) => return self.set_status(format!("clean-up: {e}"), true),
        };
        let other = match other.map(|(h, t)| self.clean_clip(h, &t)).transpose() {
            Ok(c) => c,
            Err(e) => return self.set_status(format!("clean-up: {e}"), true),
        };
        self.replace_clip(edited, other);
    }

    /// `hand`'s loaded clip cleaned with the current settings, on `timeline`'s fps and
    /// playhead.
    fn clean_clip(&mut self, hand: Hand, timeline: &Timeline) -> Result<Timeline, String> {
        let source = self.source_of(hand, timeline);
        let fps = timeline.fps;
        let times: Vec<f32> = (0..source.len()).map(|f| f as f32 / fps).collect();
        let smoothing = match self.player.clean {
            CleanUp::Off => None,
            CleanUp::Skeleton => Some(Smoothing::None),
            CleanUp::Offline => Some(Smoothing::Offline(OfflineOptions {
                sigma_s: self.player.strength,
                ..OfflineOptions::default()
            })),
            CleanUp::OneEuro => Some(Smoothing::OneEuro(OneEuroOptions {
                min_cutoff_hz: 1.0 / self.player.strength.max(1e-3),
                ..OneEuroOptions::default()
            })),
        };
        let frames = match smoothing {
            None => source,
            Some(smoothing) => {
                let valid = vec![[true; 21]; source.len()];
                let opts = CleanOptions {
                    smoothing,
                    ..CleanOptions::default()
                };
                motion::clean::clean_frames(&source, &valid, Some(&times), &opts)
                    .map_err(|e| e.to_string())?
                    .frames
            }
        };
        Ok(Timeline {
            playhead: timeline.playhead,
            ..Timeline::from_frames(&frames, fps)
        })
    }

    /// Replaces the edited hand's clip (keys and all) and, when given, the other hand's,
    /// showing the playhead's pose, as one edit.
    fn replace_clip(&mut self, timeline: Timeline, other: Option<Timeline>) {
        let pose = timeline.pose_at(timeline.playhead);
        self.edit(|s| {
            s.timeline = Some(timeline);
            if let Some(p) = pose {
                s.keypoints = p;
            }
            if let (Some(o), Some(t)) = (&mut s.other, other) {
                o.timeline = Some(t);
            }
            s.follow_playhead();
        });
    }

    /// File › Save sequence…: the clip, every frame, as a phrit sequence.
    pub(super) fn save_sequence_dialog(&mut self) {
        if let Some(p) = rfd::FileDialog::new()
            .add_filter("phrit sequence", &["json", "jsonl", "npz", "npy"])
            .set_file_name("clip.json")
            .save_file()
        {
            self.save_sequence(&p);
        }
    }

    /// Writes the clip to `path` (every frame sampled from the keyframes): both hands when
    /// both have clips of the same length, else the edited hand's.
    pub fn save_sequence(&mut self, path: &Path) {
        let Some(t) = &self.session.timeline else {
            return self.set_status("there is no clip to save", true);
        };
        let mut rec = Recording::new(Format::Phrit);
        rec.fps = Some(t.fps);
        rec.hands = vec![Track::new(self.session.hand, t.sample())];
        if let Some(o) = &self.session.other
            && let Some(ot) = o.timeline.as_ref().filter(|ot| ot.frames == t.frames)
        {
            rec.hands.push(Track::new(o.hand, ot.sample()));
            rec.hands.sort_by_key(|t| t.hand != Hand::Right);
        }
        match formats::write(path, &rec, Format::Phrit) {
            Ok(_) => {
                self.recent.add(path.to_path_buf());
                self.set_status(
                    format!("saved clip {}: {} frames", path.display(), t.frames),
                    false,
                );
            }
            Err(e) => self.set_status(e.to_string(), true),
        }
    }

    /// File › Export animation…
    pub(super) fn export_animation_dialog(&mut self) {
        if let Some(p) = rfd::FileDialog::new()
            .add_filter("glTF", &["glb", "gltf"])
            .add_filter("USD", &["usda", "usdc", "usdz"])
            .add_filter("BVH", &["bvh"])
            .add_filter("point cache", &["pc2"])
            .set_file_name("clip.glb")
            .save_file()
        {
            self.export_animation(&p);
        }
    }

    /// Exports the clip as `phrit animate` would (the same formats, this shape code, the
    /// Export section's resolution), on a background thread.
    pub fn export_animation(&mut self, path: &Path) {
        if self.player.export.is_some() {
            return self.set_status("an animation export is already running", true);
        }
        let result = (|| -> Result<(Clip, Posing, Target), String> {
            let t = self
                .session
                .timeline
                .as_ref()
                .ok_or("there is no clip to export")?;
            let target = Target::from_path(path, self.player.morph).ok_or_else(|| {
                crate::animate::AnimateError::UnknownFormat {
                    path: path.to_path_buf(),
                }
                .to_string()
            })?;
            let frames = t.sample();
            let times: Vec<f32> = (0..frames.len()).map(|f| f as f32 / t.fps).collect();
            let clip = Clip::new(self.session.hand, &frames, &times).map_err(|e| e.to_string())?;
            let posing = match (self.mode, self.poser.model.as_ref()) {
                (Mode::Phrit, Some(model)) => {
                    Posing::phrit(model, &self.poser.template, self.export.resolution)
                        .map_err(|e| e.to_string())?
                }
                _ => Posing::lbs(&self.poser.template),
            };
            Ok((clip, posing, target))
        })();
        let (clip, posing, target) = match result {
            Ok(r) => r,
            Err(e) => return self.set_status(e, true),
        };
        let gamma = self.gamma();
        let dest = path.to_path_buf();
        let (tx, rx) = channel();
        std::thread::spawn(move || {
            let r = crate::animate::export(&dest, target, &clip, &posing, &gamma, &|_| {})
                .map_err(|e| format!("{}: {e}", dest.display()));
            let _ = tx.send(r);
        });
        self.player.export = Some((path.to_path_buf(), rx));
        let whose = if self.session.other.is_some() {
            format!(" (the {} hand's clip)", self.session.hand)
        } else {
            String::new()
        };
        self.set_status(
            format!("exporting the animation to {}{whose}…", path.display()),
            false,
        );
    }

    /// Reports a finished background export in the status bar.
    fn poll_animation_export(&mut self) {
        let Some((path, rx)) = &self.player.export else {
            return;
        };
        let done = match rx.try_recv() {
            Ok(r) => Some(r),
            Err(std::sync::mpsc::TryRecvError::Empty) => None,
            Err(std::sync::mpsc::TryRecvError::Disconnected) => {
                Some(Err(format!("{}: the export stopped", path.display())))
            }
        };
        if let Some(r) = done {
            let path = path.clone();
            self.player.export = None;
            match r {
                Ok(s) => {
                    self.recent.add(path.clone());
                    self.set_status(
                        format!(
                            "exported {}: {} frames, {:.2} MB",
                            path.display(),
                            s.frames,
                            s.bytes as f64 / 1e6
                        ),
                        false,
                    );
                }
                Err(e) => self.set_status(e, true),
            }
        }
    }

    /// Whether a background animation export is running (for tests).
    pub fn exporting_animation(&self) -> bool {
        self.player.export.is_some()
    }
}

//! PHRIT Studio's UI driven headlessly by egui_kittest on a wgpu device (Mesa's lavapipe on a
//! machine without a GPU): the panels and their controls, preset buttons, menus, check boxes,
//! the shape sliders, undo/redo from the keyboard and the Edit menu, and a mouse drag in the
//! viewport that moves a fingertip and re-poses the mesh. Every run also checks that each
//! input widget has an accessible name (egui_kittest's default).

#![cfg(feature = "gui")]

use eframe::egui::{self, Key, Modifiers, accesskit::Role};
use egui_kittest::Harness;
use egui_kittest::kittest::Queryable;
use glam::Vec3;
use phrit::app::{Studio, StudioOptions};
use phrit::skeleton::kinematics::NamedPose;
use phrit::skeleton::topology::BONES;
use phrit::studio::{Mode, RenderMode};

/// The studio in a 1280 × 800 harness, settled. No autosave: tests leave no state behind.
fn studio(opts: StudioOptions) -> Harness<'static, Studio> {
    let mut h = Harness::builder()
        .with_size(egui::vec2(1280.0, 800.0))
        .wgpu()
        .build_eframe(move |cc| {
            Studio::new(
                cc,
                StudioOptions {
                    no_autosave: true,
                    ..opts
                },
            )
            .expect("the studio starts")
        });
    h.run();
    h
}

/// A number that changes whenever the shown mesh does.
fn mesh_sum(h: &Harness<'_, Studio>) -> f64 {
    h.state().mesh_checksum().expect("a mesh is shown")
}

fn keypoints(h: &Harness<'_, Studio>) -> [Vec3; 21] {
    h.state().session().keypoints
}

fn max_distance(a: &[Vec3; 21], b: &[Vec3; 21]) -> f32 {
    a.iter()
        .zip(b)
        .map(|(p, q)| p.distance(*q))
        .fold(0.0, f32::max)
}

fn bone_lengths(kp: &[Vec3; 21]) -> Vec<f32> {
    BONES.iter().map(|&(a, b)| kp[a].distance(kp[b])).collect()
}

#[test]
fn panels_presets_toggles_and_undo_redo() {
    let mut h = studio(StudioOptions::default());
    let rest = phrit::Template::bundled().unwrap().rest;
    assert_eq!(h.state().mode(), Mode::Phrit, "{:?}", h.state().status());
    assert!(h.state().mesh_ready());
    // The panels and their sections.
    for heading in ["Model", "Pose", "Shape", "Render", "Overlays", "Export"] {
        h.get_by_label(heading);
    }
    for menu in ["File", "Edit", "View"] {
        h.get_by_label(menu);
    }
    for p in NamedPose::ALL {
        h.get_by_label(p.name());
    }
    assert_eq!(
        h.get_all_by_role(Role::Slider).count(),
        10,
        "one slider per principal direction of γ"
    );
    assert_eq!(h.state().can_undo_redo(), (false, false));

    // A preset button poses the hand; the mesh follows.
    let before = mesh_sum(&h);
    h.get_by_label("fist").click();
    h.run();
    let fist = NamedPose::Fist.keypoints(&rest);
    assert!(max_distance(&keypoints(&h), &fist) < 1e-6);
    assert!(h.state().mesh_ready());
    let after = mesh_sum(&h);
    assert!((after - before).abs() > 1e-3, "{before} vs {after}");

    // Undo and redo from the keyboard, then from the Edit menu.
    h.key_press_modifiers(Modifiers::COMMAND, Key::Z);
    h.run();
    assert!(max_distance(&keypoints(&h), rest.keypoints()) < 1e-6);
    assert!(
        (mesh_sum(&h) - before).abs() < 1e-6,
        "undo restores the mesh"
    );
    assert_eq!(h.state().can_undo_redo(), (false, true));
    h.key_press_modifiers(Modifiers::COMMAND | Modifiers::SHIFT, Key::Z);
    h.run();
    assert!(max_distance(&keypoints(&h), &fist) < 1e-6);
    h.get_by_label("Edit").click();
    h.run();
    h.get_by_label("Undo (Ctrl+Z)").click();
    h.run();
    assert!(max_distance(&keypoints(&h), rest.keypoints()) < 1e-6);

    // Mirror makes a left hand, and back.
    h.get_by_label("Mirror").click();
    h.run();
    assert_eq!(h.state().session().hand, phrit::Hand::Left);
    h.get_by_label("left hand");
    h.key_press_modifiers(Modifiers::COMMAND, Key::Z);
    h.run();
    assert_eq!(h.state().session().hand, phrit::Hand::Right);

    // Overlays: all LCS triads on, then off; render modes by radio button.
    h.get_by_label("all LCS").click();
    h.run();
    assert_eq!(h.state().lcs_shown(), [true; 16]);
    h.get_by_label("none").click();
    h.run();
    assert_eq!(h.state().lcs_shown(), [false; 16]);
    h.get_by_label("thumb1").click();
    h.run();
    assert!(h.state().lcs_shown().iter().filter(|&&b| b).count() == 1);
    h.get_by_label("part colours").click();
    h.run();
    assert_eq!(h.state().render_mode(), RenderMode::Parts);
    h.get_by_label("error vs scan").click();
    h.run();
    h.get_by_label("(load a scan: File › Fit to scan…)");
    h.get_by_label("UV checker").click();
    h.run();
    assert_eq!(h.state().render_mode(), RenderMode::Textured);

    // The LBS switch re-poses with the baseline and hides the sliders.
    h.get_by_label("LBS").click();
    h.run();
    assert_eq!(h.state().mode(), Mode::Lbs);
    assert_eq!(h.query_all_by_role(Role::Slider).count(), 0);
    h.get_by_label("(shape sliders need the PHRIT model)");

    // The viewport drew the hand: many pixels differ from the background.
    let img = h.state().viewport_image().expect("a viewport render");
    let bg = img.get_pixel(2, 2).0;
    let hand = img
        .pixels()
        .filter(|p| p.0.iter().zip(bg).any(|(a, b)| a.abs_diff(b) > 40))
        .count();
    assert!(
        hand > (img.width() * img.height()) as usize / 50,
        "{hand} hand pixels of {}×{}",
        img.width(),
        img.height()
    );
}

#[test]
fn a_shape_slider_reshapes_the_hand_in_one_undo_step() {
    let mut h = studio(StudioOptions {
        preset: Some("relaxed".into()),
        ..Default::default()
    });
    let before = mesh_sum(&h);
    let pose = keypoints(&h);
    let slider =
        h.get_by(|n| n.role() == Role::Slider && n.label().is_some_and(|l| l.starts_with("PC1 ")));
    slider.set_value_accesskit(2.5);
    h.run();
    assert_eq!(h.state().session().shape[0], 2.5);
    assert!(h.state().session().shape[1..].iter().all(|&v| v == 0.0));
    assert_eq!(keypoints(&h), pose, "shape leaves the skeleton alone");
    let reshaped = mesh_sum(&h);
    assert!((reshaped - before).abs() > 1e-3, "{before} vs {reshaped}");
    // One undo step returns the mean shape.
    h.key_press_modifiers(Modifiers::COMMAND, Key::Z);
    h.run();
    assert_eq!(h.state().session().shape[0], 0.0);
    assert!((mesh_sum(&h) - before).abs() < 1e-6);
    // Random gives a new identity; Reset returns the mean.
    h.get_by_label("Random").click();
    h.run();
    assert!(h.state().session().shape.iter().any(|&v| v != 0.0));
    h.get_by_label("Reset").click();
    h.run();
    assert!(h.state().session().shape.iter().all(|&v| v == 0.0));
    assert!((mesh_sum(&h) - before).abs() < 1e-6);
}

#[test]
fn dragging_a_fingertip_moves_its_finger_and_reposes_the_mesh() {
    let mut h = studio(StudioOptions {
        preset: Some("open".into()),
        ..Default::default()
    });
    let start_kp = keypoints(&h);
    let start_mesh = mesh_sum(&h);
    let tip = 8; // index fingertip: an IK drag in the default mode
    let view = h.state().viewport_rect();
    h.get_by_label("keep joints in range (IK, rotate)").click();
    h.run();
    let from = h.state().handle_pos(tip).expect("the handle is on screen");
    h.hover_at(from);
    h.run();
    h.drag_at(from);
    h.step();
    // 40 px towards the wrist: IK curls the finger (inside its joint ranges).
    let wrist = h.state().handle_pos(0).unwrap();
    let delta = (wrist - from).normalized() * 40.0;
    for i in 1..=6 {
        h.hover_at(from + delta * (i as f32 / 6.0));
        h.step();
    }
    // While dragging, the mesh follows at the drag level of detail.
    let dragging = h.state().mesh().expect("a mesh");
    assert!(dragging.coarse, "the drag LOD while the button is down");
    h.drop_at(from + delta);
    h.run();
    let kp = keypoints(&h);
    let sk = phrit::Skeleton::new(kp, phrit::Hand::Right).unwrap();
    for v in phrit::skeleton::limits::violations(&sk) {
        eprintln!("VIOL {}", v.message);
    }
    let art = phrit::skeleton::kinematics::Articulation::of(&sk);
    eprintln!("ANGLES {:?}", art.angles[1]);
    let sk0 = phrit::Skeleton::new(start_kp, phrit::Hand::Right).unwrap();
    eprintln!(
        "ANGLES0 {:?}",
        phrit::skeleton::kinematics::Articulation::of(&sk0).angles[1]
    );
    assert_eq!(h.state().selected(), Some(tip));
    // The fingertip followed the mouse, its finger came along, the rest stayed.
    let to = h.state().handle_pos(tip).unwrap();
    // (IK keeps the joints in range, so the tip may stop a little short of the pointer.)
    let along = (to - from).dot(delta.normalized());
    assert!(
        along > 34.0 && (to - (from + delta)).length() < 6.0,
        "{from:?} → {to:?}, aimed at {:?}; viewport {view:?} → {:?}",
        from + delta,
        h.state().viewport_rect()
    );
    assert_eq!(
        h.state().viewport_rect(),
        view,
        "selecting a keypoint leaves the viewport where it is"
    );
    assert!(kp[tip].distance(start_kp[tip]) > 0.005);
    for (a, b) in bone_lengths(&kp).iter().zip(bone_lengths(&start_kp)) {
        assert!((a - b).abs() < 1e-4, "IK keeps bone lengths: {a} vs {b}");
    }
    for k in (0..21).filter(|k| !(5..=8).contains(k)) {
        assert!(kp[k].distance(start_kp[k]) < 1e-6, "keypoint {k} moved");
    }
    // After release the mesh is refined at full resolution and differs from the start.
    assert!(h.state().mesh_ready());
    assert!(!h.state().mesh().unwrap().coarse);
    assert!((mesh_sum(&h) - start_mesh).abs() > 1e-3);
    // The whole drag is one undo step.
    h.key_press_modifiers(Modifiers::COMMAND, Key::Z);
    h.run();
    assert!(max_distance(&keypoints(&h), &start_kp) < 1e-6);
    assert!((mesh_sum(&h) - start_mesh).abs() < 1e-6);
}

#[test]
fn numeric_editing_moves_the_selected_keypoint() {
    let mut h = studio(StudioOptions {
        lbs: true,
        ..Default::default()
    });
    assert_eq!(h.state().mode(), Mode::Lbs);
    // Select the wrist by clicking its handle, then type its x coordinate.
    let wrist = h.state().handle_pos(0).unwrap();
    h.hover_at(wrist);
    h.run();
    h.event(egui::Event::PointerButton {
        pos: wrist,
        button: egui::PointerButton::Primary,
        pressed: true,
        modifiers: Modifiers::NONE,
    });
    h.step();
    h.event(egui::Event::PointerButton {
        pos: wrist,
        button: egui::PointerButton::Primary,
        pressed: false,
        modifiers: Modifiers::NONE,
    });
    h.run();
    assert_eq!(h.state().selected(), Some(0));
    h.get_by_label("Keypoint 0: wrist");
    let before = keypoints(&h);
    let x = h.get_by(|n| n.role() == Role::SpinButton && n.label().as_deref() == Some("x"));
    x.set_value_accesskit(12.0);
    h.run();
    let after = keypoints(&h);
    assert!((after[0].x - 0.012).abs() < 1e-6, "{}", after[0].x);
    assert_eq!(after[0].y, before[0].y);
    assert_eq!(after[1..], before[1..]);
    h.key_press_modifiers(Modifiers::COMMAND, Key::Z);
    h.run();
    assert_eq!(keypoints(&h), before);
}

/// Moves the timeline's scrub bar to `frame`.
fn scrub_to(h: &mut Harness<'static, Studio>, frame: f64) {
    h.get_by(|n| n.role() == Role::Slider && n.label().is_some_and(|l| l == "frame"))
        .set_value_accesskit(frame);
    h.run();
}

#[test]
fn the_timeline_keys_edits_interpolates_plays_and_undoes() {
    let mut h = studio(StudioOptions {
        preset: Some("spread".into()),
        ..Default::default()
    });
    let rest = phrit::Template::bundled().unwrap().rest;
    let spread = NamedPose::Spread.keypoints(&rest);
    let fist = NamedPose::Fist.keypoints(&rest);
    h.get_by_label("New clip").click();
    h.run();
    let t = h.state().session().timeline.clone().expect("a clip");
    assert_eq!((t.frames, t.keys.len()), (61, 1));
    // Scrub to frame 30 and pose there: an edit at a frame sets a keyframe there.
    scrub_to(&mut h, 30.0);
    assert_eq!(
        h.state()
            .session()
            .timeline
            .as_ref()
            .unwrap()
            .current_frame(),
        30
    );
    h.get_by_label("fist").click();
    h.run();
    let keys: Vec<usize> = h
        .state()
        .session()
        .timeline
        .as_ref()
        .unwrap()
        .keys
        .keys()
        .copied()
        .collect();
    assert_eq!(keys, vec![0, 30]);
    // Scrubbing shows each frame's pose: the keys exactly, and in between an interpolation
    // that keeps bone lengths (and is not the straight-line average).
    scrub_to(&mut h, 0.0);
    assert!(max_distance(&keypoints(&h), &spread) < 1e-6);
    scrub_to(&mut h, 15.0);
    let mid = keypoints(&h);
    for (a, b) in bone_lengths(&mid).iter().zip(bone_lengths(&spread)) {
        assert!((a - b).abs() < 1e-5, "{a} vs {b}");
    }
    assert!(max_distance(&mid, &spread) > 1e-3 && max_distance(&mid, &fist) > 1e-3);
    let straight: [Vec3; 21] = std::array::from_fn(|k| (spread[k] + fist[k]) * 0.5);
    assert!(max_distance(&mid, &straight) > 1e-3);
    assert!(h.state().mesh_ready());
    // Play advances the playhead; pause lands on a whole frame.
    h.get_by_label("Play").click();
    for _ in 0..10 {
        h.step();
    }
    let playhead = h.state().session().timeline.as_ref().unwrap().playhead;
    assert!(playhead > 15.0, "playing moved the playhead to {playhead}");
    h.get_by_label("Pause").click();
    h.run();
    let t = h.state().session().timeline.clone().unwrap();
    assert_eq!(t.playhead, t.current_frame() as f32);
    assert_eq!(t.keys.len(), 2, "playback sets no keys");
    // Delete the key at 30, then undo it.
    scrub_to(&mut h, 30.0);
    h.get_by_label("Delete key").click();
    h.run();
    assert_eq!(h.state().session().timeline.as_ref().unwrap().keys.len(), 1);
    assert!(
        max_distance(&keypoints(&h), &spread) < 1e-6,
        "one key holds everywhere"
    );
    h.key_press_modifiers(Modifiers::COMMAND, Key::Z);
    h.run();
    assert_eq!(h.state().session().timeline.as_ref().unwrap().keys.len(), 2);
    assert!(max_distance(&keypoints(&h), &fist) < 1e-6);
}

#[test]
fn a_sequence_opens_on_the_timeline_and_saves_and_exports() {
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("clip.json");
    let rec = phrit::motion::synthetic_clip(3, 24).unwrap();
    phrit::formats::write(&seq, &rec, phrit::formats::Format::Phrit).unwrap();
    let mut h = studio(StudioOptions {
        sequence: Some(seq.clone()),
        lbs: true,
        ..Default::default()
    });
    let t = h
        .state()
        .session()
        .timeline
        .clone()
        .expect("the clip is open");
    assert_eq!((t.frames, t.keys.len(), t.fps), (24, 24, 30.0));
    scrub_to(&mut h, 10.0);
    assert!(max_distance(&keypoints(&h), &rec.hands[0].frames[10]) < 1e-6);
    // Export the animation (as File › Export animation… does), then save the clip.
    h.state_mut().export_animation(&dir.path().join("clip.bvh"));
    for _ in 0..200 {
        h.run();
        if !h.state().exporting_animation() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    assert!(!h.state().exporting_animation(), "the export finished");
    assert_eq!(
        h.state().status().map(|s| s.1),
        Some(false),
        "{:?}",
        h.state().status()
    );
    let bvh = std::fs::read_to_string(dir.path().join("clip.bvh")).unwrap();
    assert!(bvh.contains("Frames: 24"));
    h.state_mut().save_sequence(&dir.path().join("again.json"));
    let back = phrit::formats::read(&dir.path().join("again.json"), &Default::default()).unwrap();
    assert_eq!(back.hands[0].frames.len(), 24);
    assert!(max_distance(&back.hands[0].frames[5], &rec.hands[0].frames[5]) < 1e-5);
}

/// Where world point `p` is drawn in the viewport (window points).
fn on_screen(h: &Harness<'_, Studio>, p: Vec3) -> egui::Pos2 {
    let rect = h.state().viewport_rect().expect("the viewport was drawn");
    let s = h
        .state()
        .session()
        .camera
        .project(p, glam::Vec2::new(rect.width(), rect.height()))
        .expect("in front of the camera");
    rect.min + egui::vec2(s.x, s.y)
}

#[test]
fn two_hands_add_pick_pose_export_and_remove() {
    let dir = tempfile::tempdir().unwrap();
    let mut h = studio(StudioOptions {
        preset: Some("open".into()),
        ..Default::default()
    });
    let right = keypoints(&h);
    let one_hand = mesh_sum(&h);
    assert!(h.state().session().other.is_none());
    h.get_by_label("Add left hand").click();
    h.run();
    let s = h.state().session().clone();
    assert_eq!(s.hand, phrit::Hand::Left, "the new hand is edited");
    assert_eq!(
        s.other.as_ref().map(|o| (o.hand, o.keypoints)),
        Some((phrit::Hand::Right, right))
    );
    phrit::Skeleton::new(s.keypoints, phrit::Hand::Left).expect("a valid left hand");
    assert!(h.state().mesh_ready());
    assert!(h.state().other_mesh().is_some(), "both hands are shown");
    assert!(
        (mesh_sum(&h) - one_hand).abs() > 1e-3,
        "the edited mesh is the left one"
    );
    // Both hands are in the picture: the viewport has hand pixels around each wrist.
    let img = h.state().viewport_image().expect("a viewport render");
    let bg = img.get_pixel(2, 2).0;
    let rect = h.state().viewport_rect().unwrap();
    let lit = |p: egui::Pos2| {
        let scale = img.width() as f32 / rect.width();
        let (x, y) = ((p.x - rect.left()) * scale, (p.y - rect.top()) * scale);
        let mut n = 0;
        for dy in -6..=6 {
            for dx in -6..=6 {
                let (px, py) = ((x as i32 + dx) as u32, (y as i32 + dy) as u32);
                if px < img.width()
                    && py < img.height()
                    && img
                        .get_pixel(px, py)
                        .0
                        .iter()
                        .zip(bg)
                        .any(|(a, b)| a.abs_diff(b) > 40)
                {
                    n += 1;
                }
            }
        }
        n
    };
    let middle_root = |k: &[Vec3; 21]| (k[0] + k[9]) / 2.0;
    assert!(
        lit(on_screen(&h, middle_root(&s.keypoints))) > 100,
        "the left hand is drawn"
    );
    assert!(
        lit(on_screen(&h, middle_root(&right))) > 100,
        "the right hand is drawn"
    );

    // A preset acts on the edited (left) hand only.
    h.get_by_label("fist").click();
    h.run();
    let left_fist = keypoints(&h);
    assert!(max_distance(&left_fist, &s.keypoints) > 0.02);
    assert_eq!(h.state().session().other.as_ref().unwrap().keypoints, right);
    assert!(
        (left_fist[0] - s.keypoints[0]).length() < 1e-6,
        "the preset keeps the wrist where it is"
    );

    // A click on the other hand's palm makes it the edited one.
    let palm = on_screen(&h, middle_root(&right));
    h.hover_at(palm);
    h.run();
    h.drag_at(palm); // press …
    h.step();
    h.drop_at(palm); // … and release in place: a click
    h.run();
    assert_eq!(
        h.state().session().hand,
        phrit::Hand::Right,
        "{:?}",
        h.state().status()
    );
    assert_eq!(keypoints(&h), right);
    // The hands row (and H) switches back.
    h.get_by_label("left hand").click();
    h.run();
    assert_eq!(h.state().session().hand, phrit::Hand::Left);
    h.key_press(Key::H);
    h.run();
    assert_eq!(h.state().session().hand, phrit::Hand::Right);

    // Export writes both hands into one file: a glTF with two meshes and two skins.
    h.state_mut().export_mesh(&dir.path().join("hands.glb"));
    h.run();
    assert_eq!(
        h.state().status().map(|s| s.1),
        Some(false),
        "{:?}",
        h.state().status()
    );
    let (doc, _, _) = gltf::import(dir.path().join("hands.glb")).unwrap();
    let names: Vec<_> = doc
        .meshes()
        .map(|m| m.name().unwrap_or("").to_string())
        .collect();
    assert_eq!(names.len(), 2, "{names:?}");
    assert_eq!(doc.skins().count(), 2);
    // And the pose file holds both, which opens as both again.
    h.state_mut().save_pose(&dir.path().join("hands.json"));
    let rec = phrit::formats::read(&dir.path().join("hands.json"), &Default::default()).unwrap();
    assert_eq!(rec.hands.len(), 2);
    assert_eq!(rec.track(phrit::Hand::Left).unwrap().frames[0], left_fist);

    // Remove the edited (right) hand: the left one is left, as the edited hand.
    h.get_by_label("Remove hand").click();
    h.run();
    let s = h.state().session().clone();
    assert_eq!((s.hand, s.other.is_none()), (phrit::Hand::Left, true));
    assert!(h.state().other_mesh().is_none());
    // Undo brings it back; opening the two-hand pose file restores both hands.
    h.key_press_modifiers(Modifiers::COMMAND, Key::Z);
    h.run();
    assert!(h.state().session().other.is_some());
    h.get_by_label("Remove hand").click();
    h.run();
    h.state_mut().load_pose(&dir.path().join("hands.json"));
    h.run();
    let s = h.state().session().clone();
    assert_eq!(s.hand, phrit::Hand::Left, "the edited side stays edited");
    assert_eq!(s.keypoints, left_fist);
    assert_eq!(
        s.other.as_ref().map(|o| (o.hand, o.keypoints)),
        Some((phrit::Hand::Right, right))
    );
}

#[test]
fn a_two_hand_clip_plays_both_hands() {
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("two.json");
    let mut rec = phrit::motion::synthetic_clip(3, 12).unwrap();
    let left: Vec<[Vec3; 21]> = rec.hands[0]
        .frames
        .iter()
        .map(|k| k.map(|p| Vec3::new(-p.x - 0.25, p.y, p.z)))
        .collect();
    rec.hands
        .push(phrit::formats::Track::new(phrit::Hand::Left, left.clone()));
    phrit::formats::write(&seq, &rec, phrit::formats::Format::Phrit).unwrap();
    let mut h = studio(StudioOptions {
        sequence: Some(seq.clone()),
        lbs: true,
        ..Default::default()
    });
    let s = h.state().session().clone();
    assert_eq!(s.hand, phrit::Hand::Right, "{:?}", h.state().status());
    let other = s.other.as_ref().expect("both hands are open");
    assert_eq!(other.hand, phrit::Hand::Left);
    assert_eq!(other.timeline.as_ref().map(|t| t.frames), Some(12));
    scrub_to(&mut h, 7.0);
    assert!(max_distance(&keypoints(&h), &rec.hands[0].frames[7]) < 1e-6);
    let o = h.state().session().other.clone().unwrap();
    assert!(
        max_distance(&o.keypoints, &left[7]) < 1e-6,
        "the left hand follows the playhead"
    );
    // Saving the clip writes both hands.
    h.state_mut().save_sequence(&dir.path().join("again.json"));
    let back = phrit::formats::read(&dir.path().join("again.json"), &Default::default()).unwrap();
    assert_eq!(back.hands.len(), 2);
    assert!(max_distance(&back.track(phrit::Hand::Left).unwrap().frames[4], &left[4]) < 1e-5);
}

#[test]
fn the_clip_is_retargeted_onto_a_character_from_its_window() {
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("clip.json");
    let rec = phrit::motion::synthetic_clip(5, 12).unwrap();
    phrit::formats::write(&seq, &rec, phrit::formats::Format::Phrit).unwrap();
    let mut h = studio(StudioOptions {
        sequence: Some(seq),
        lbs: true,
        ..Default::default()
    });
    let rigs = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/rigs");
    h.state_mut()
        .open_character(&rigs.join("VRMC_vrm_expressions_isBinary_Overridden.vrm"));
    h.run();
    // A character without finger bones: the window says so, and nothing can be written.
    h.get_by_label_contains("no finger bones found");
    h.state_mut()
        .open_character(&rigs.join("rigify_human_metarig.glb"));
    h.run();
    // The bone map as found, per hand: the wrist and each finger's bones.
    h.get_by_label("Bones found by names (Rigify):");
    h.get_by_label("f_index.01.R, f_index.02.R, f_index.03.R");
    h.get_by_label("thumb.01.L, thumb.02.L, thumb.03.L");
    let out = dir.path().join("character.glb");
    h.state_mut().retarget_to(&out);
    h.run();
    let status = h.state().status().expect("a status line");
    assert!(
        !status.1 && status.0.contains("retargeted 12 frame(s)"),
        "{status:?}"
    );
    let rig = phrit::retarget::Rig::open(&out).expect("the written character");
    assert_eq!(rig.json["animations"].as_array().map(Vec::len), Some(1));
    // A binary character is not written as JSON glTF: an error, no file.
    h.state_mut()
        .retarget_to(&dir.path().join("character.gltf"));
    h.run();
    assert_eq!(h.state().status().map(|s| s.1), Some(true));
    assert!(!dir.path().join("character.gltf").exists());
}

//! The generic skinned-glTF template importer: round trips, left hands, naming schemes and
//! errors for files that are not usable hands.

use crate::common;

use phrit::export::{self, ExportMesh};
use phrit::template::{ImportOptions, TemplateError, import_gltf, import_gltf_slice};
use phrit::{Hand, lbs};

fn edit_glb_json(bytes: &[u8], f: impl Fn(String) -> String) -> Vec<u8> {
    let glb = gltf::binary::Glb::from_slice(bytes).unwrap();
    let json = f(String::from_utf8(glb.json.to_vec()).unwrap());
    gltf::binary::Glb {
        header: glb.header,
        json: json.into_bytes().into(),
        bin: glb.bin,
    }
    .to_vec()
    .unwrap()
}

#[test]
fn skinned_export_imports_again_as_a_mano_style_template() {
    let t = common::template();
    let mesh = lbs::rest_mesh(&t, Hand::Right);
    let skin = export::skin_for(&t, &t.rest);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("rest.glb");
    export::export(
        &path,
        &ExportMesh {
            mesh: &mesh,
            skin: Some(&skin),
            texture: None,
        },
    )
    .unwrap();

    let back = import_gltf(&path, &ImportOptions::default()).unwrap();
    assert_eq!(back.render.positions.len(), 1360);
    assert_eq!(back.geometry.positions.len(), 1159);
    assert!(back.geometry.is_watertight());
    for (i, (a, b)) in back
        .rest
        .keypoints()
        .iter()
        .zip(t.rest.keypoints())
        .enumerate()
    {
        let tol = 1e-5;
        assert!(a.distance(*b) < tol, "keypoint {i}: {a} vs {b}");
    }
    for (a, b) in back.weights.iter().zip(&t.weights) {
        for (x, y) in a.iter().zip(b) {
            assert!((x - y).abs() < 1e-5);
        }
    }
}

#[test]
fn left_hand_files_are_mirrored_into_right_hands() {
    let bytes = std::fs::read(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/assets/template/generic-hand-left.glb"
    ))
    .unwrap();
    let left = import_gltf_slice(
        &bytes,
        "left.glb",
        &ImportOptions {
            hand: Some(Hand::Left),
        },
    )
    .unwrap();
    let right = common::template();
    assert!(left.geometry.is_watertight());
    for (a, b) in left
        .rest
        .bone_lengths()
        .iter()
        .zip(right.rest.bone_lengths())
    {
        // The left file is a separate rig: its index MCP sits 3.4 mm further out.
        assert!((a - b).abs() < 0.004, "bone lengths {a} vs {b}");
    }
    // Mirrored into right-hand space, the skeleton's angles match the right template's.
    for p in 0..16 {
        for (a, b) in left.rest.theta(p).iter().zip(right.rest.theta(p)) {
            assert!((a - b).abs() < 0.05, "part {p}: {a} vs {b}");
        }
    }
}

#[test]
fn missing_joints_are_named() {
    let bytes = phrit::template::BUNDLED_GLB;
    let edited = edit_glb_json(bytes, |j| {
        j.replace("\"index-finger-phalanx-intermediate\"", "\"forearm-twist\"")
            .replace("\"thumb-phalanx-distal\"", "\"thumb-something\"")
    });
    let e = import_gltf_slice(&edited, "custom.glb", &ImportOptions::default()).unwrap_err();
    assert!(matches!(e, TemplateError::MissingJoints { .. }));
    let msg = e.to_string();
    assert!(msg.starts_with("custom.glb: not a hand"), "{msg}");
    assert!(
        msg.contains("thumb_ip") && msg.contains("index_pip"),
        "{msg}"
    );
}

#[test]
fn prefixed_webxr_names_are_accepted() {
    let edited = edit_glb_json(phrit::template::BUNDLED_GLB, |j| {
        let mut j = j;
        for name in [
            "wrist",
            "thumb-metacarpal",
            "index-finger-phalanx-proximal",
            "pinky-finger-tip",
        ] {
            j = j.replace(&format!("\"{name}\""), &format!("\"b_r_{name}\""));
        }
        j
    });
    let t = import_gltf_slice(&edited, "prefixed.glb", &ImportOptions::default()).unwrap();
    assert_eq!(t.rest.keypoints(), common::template().rest.keypoints());
}

#[test]
fn unusable_files_give_clear_errors() {
    let opts = ImportOptions::default();
    let e = import_gltf_slice(b"definitely not gltf", "junk.glb", &opts).unwrap_err();
    assert!(
        matches!(e, TemplateError::Gltf { .. }) && e.to_string().starts_with("junk.glb: "),
        "{e}"
    );
    let bytes = phrit::template::BUNDLED_GLB;
    let e = import_gltf_slice(&bytes[..bytes.len() / 2], "half.glb", &opts).unwrap_err();
    assert!(e.to_string().starts_with("half.glb: "), "{e}");

    // A static mesh has no skin.
    let t = common::template();
    let mesh = lbs::rest_mesh(&t, Hand::Right);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("static.glb");
    export::export(
        &path,
        &ExportMesh {
            mesh: &mesh,
            skin: None,
            texture: None,
        },
    )
    .unwrap();
    let e = import_gltf(&path, &opts).unwrap_err();
    assert!(e.to_string().contains("no skinned mesh"), "{e}");

    // Every vertex skinned to the palm: not a hand.
    let mut skin = export::skin_for(&t, &t.rest);
    skin.joints.iter_mut().for_each(|j| *j = [0; 4]);
    skin.weights
        .iter_mut()
        .for_each(|w| *w = [1.0, 0.0, 0.0, 0.0]);
    let path = dir.path().join("blob.glb");
    export::export(
        &path,
        &ExportMesh {
            mesh: &mesh,
            skin: Some(&skin),
            texture: None,
        },
    )
    .unwrap();
    let e = import_gltf(&path, &opts).unwrap_err();
    assert!(
        e.to_string()
            .contains("not a hand: no vertex is mainly skinned to part thumb0"),
        "{e}"
    );

    // Joints collapsed onto one point: the skeleton is invalid.
    let mut skin = export::skin_for(&t, &t.rest);
    skin.world_from_joint
        .iter_mut()
        .for_each(|m| m.translation = glam::Vec3A::ZERO);
    let path = dir.path().join("collapsed.glb");
    export::export(
        &path,
        &ExportMesh {
            mesh: &mesh,
            skin: Some(&skin),
            texture: None,
        },
    )
    .unwrap();
    let e = import_gltf(&path, &opts).unwrap_err();
    assert!(e.to_string().contains("not a hand"), "{e}");

    let e = import_gltf(std::path::Path::new("/nonexistent.glb"), &opts).unwrap_err();
    assert!(
        e.to_string().starts_with("/nonexistent.glb: cannot read"),
        "{e}"
    );
}

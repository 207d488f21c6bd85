//! Pose files: the accepted forms, units, orders, and errors that name the problem.

use crate::common;

use glam::Vec3;
use phrit::Hand;
use phrit::pose_file::{self, Units};
use phrit::skeleton::KeypointOrder;

fn rest() -> [Vec3; 21] {
    *common::template().rest.keypoints()
}

fn rows(kp: &[Vec3; 21], scale: f32) -> String {
    let r: Vec<String> = kp
        .iter()
        .map(|p| format!("[{}, {}, {}]", p.x * scale, p.y * scale, p.z * scale))
        .collect();
    format!("[{}]", r.join(","))
}

#[test]
fn object_and_bare_array_forms() {
    let kp = rest();
    let bare = pose_file::parse(&rows(&kp, 1.0), "bare").unwrap();
    assert_eq!(bare.keypoints, kp);
    assert_eq!(bare.hand, None);
    let text = format!(
        r#"{{"order": "mediapipe", "units": "mm", "hand": "left", "keypoints": {}}}"#,
        rows(&kp, 1000.0)
    );
    let f = pose_file::parse(&text, "mm").unwrap();
    assert_eq!(f.hand, Some(Hand::Left));
    for (a, b) in f.keypoints.iter().zip(&kp) {
        assert!(a.distance(*b) < 1e-7);
    }
    let text = format!(r#"{{"units": "cm", "keypoints": {}}}"#, rows(&kp, 100.0));
    let f = pose_file::parse(&text, "cm").unwrap();
    assert!(f.keypoints[8].distance(kp[8]) < 1e-7);
}

#[test]
fn orders_and_units_round_trip_through_files() {
    let kp = rest();
    let dir = tempfile::tempdir().unwrap();
    for order in KeypointOrder::ALL {
        for units in [Units::M, Units::Cm, Units::Mm] {
            let path = dir
                .path()
                .join(format!("{}-{}.json", order.name(), units.name()));
            pose_file::write(&path, &kp, Hand::Right, order, units).unwrap();
            let f = pose_file::read(&path).unwrap();
            assert_eq!(f.hand, Some(Hand::Right));
            for (a, b) in f.keypoints.iter().zip(&kp) {
                assert!(a.distance(*b) < 1e-7, "{order:?} {units:?}");
            }
        }
    }
    // A biomech file lists the five first joints right after the wrist.
    let text = pose_file::to_json(&kp, Hand::Right, KeypointOrder::Biomech, Units::M);
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let second = v["keypoints"][2][0].as_f64().unwrap() as f32;
    assert_eq!(second, kp[5].x);
}

#[test]
fn bad_files_name_the_problem() {
    let kp = rest();
    let cases: Vec<(String, &str)> = vec![
        ("{not json".into(), "not valid JSON"),
        ("42".into(), "expected an object"),
        (r#"{"order": "mediapipe"}"#.into(), "missing \"keypoints\""),
        (
            r#"{"keypoints": [[0,0,0]]}"#.into(),
            "expected 21 keypoints, found 1",
        ),
        (
            format!(r#"{{"keypoints": {}, "unit": "m"}}"#, rows(&kp, 1.0)),
            "unknown key \"unit\"",
        ),
        (
            format!(r#"{{"keypoints": {}, "units": "ft"}}"#, rows(&kp, 1.0)),
            "unknown units \"ft\"",
        ),
        (
            format!(
                r#"{{"keypoints": {}, "order": "openpose2"}}"#,
                rows(&kp, 1.0)
            ),
            "unknown keypoint order",
        ),
        (
            format!(r#"{{"keypoints": {}, "hand": "both"}}"#, rows(&kp, 1.0)),
            "unknown hand",
        ),
        (
            format!(r#"{{"keypoints": {}, "units": 3}}"#, rows(&kp, 1.0)),
            "\"units\" must be a string",
        ),
        (r#"{"keypoints": "abc"}"#.into(), "must be an array"),
        (
            rows(&kp, 1.0).replacen("[", "[[1, 2],", 1),
            "expected 21 keypoints",
        ),
        (
            format!("[{}]", vec!["[1, 2]"; 21].join(",")),
            "keypoint 0 has 2 coordinates",
        ),
        (
            format!("[{}]", vec!["[1, \"x\", 2]"; 21].join(",")),
            "keypoint 0 coordinate 1 is not a number",
        ),
        (
            format!("[{}]", vec!["[1, 1e39, 2]"; 21].join(",")),
            "out of range",
        ),
        (
            format!("[{}]", vec!["7"; 21].join(",")),
            "keypoint 0 is not an [x, y, z] array",
        ),
    ];
    for (text, expected) in cases {
        let e = pose_file::parse(&text, "bad.json").unwrap_err().to_string();
        assert!(e.starts_with("bad.json: "), "{e}");
        assert!(
            e.contains(expected),
            "{text:?}: got {e:?}, expected {expected:?}"
        );
    }
    let e = pose_file::read(std::path::Path::new("/nonexistent/pose.json")).unwrap_err();
    assert!(
        e.to_string()
            .contains("/nonexistent/pose.json: cannot read")
    );
}

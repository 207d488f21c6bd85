//! Skeleton properties: invariance, orthonormal right-handed frames, continuity, mirroring,
//! order round-trips, forward kinematics, and typed errors on degenerate input.

use crate::common::*;
use approx::assert_relative_eq;
use glam::{Mat3, Vec3};
use phrit::Hand;
use phrit::skeleton::kinematics::{Articulation, NamedPose, forward};
use phrit::skeleton::topology::{NUM_PARTS, theta_dim};
use phrit::skeleton::{
    KeypointOrder, NUM_KEYPOINTS, Skeleton, SkeletonError, keypoints_from_slice,
};
use proptest::prelude::*;

fn assert_theta_close(a: &Skeleton, b: &Skeleton, eps: f32) {
    for p in 0..NUM_PARTS {
        let (ta, tb) = (a.theta(p), b.theta(p));
        assert_eq!(ta.len(), theta_dim(p));
        for (x, y) in ta.iter().zip(&tb) {
            assert!((x - y).abs() < eps, "part {p}: θ {ta:?} vs {tb:?}");
        }
    }
}

fn rotation_angle(a: Mat3, b: Mat3) -> f32 {
    let r = a.transpose() * b;
    ((r.x_axis.x + r.y_axis.y + r.z_axis.z - 1.0) * 0.5)
        .clamp(-1.0, 1.0)
        .acos()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn theta_and_lengths_are_rigid_invariant(d in angle_deltas(), f in length_factors(), m in rigid()) {
        let t = template();
        let kp = hand_keypoints(&t.rest, &d, &f);
        let a = Skeleton::new(kp, Hand::Right).unwrap();
        let b = Skeleton::new(moved(&kp, m), Hand::Right).unwrap();
        assert_theta_close(&a, &b, 2e-4);
        for (la, lb) in a.bone_lengths().iter().zip(b.bone_lengths()) {
            prop_assert!((la - lb).abs() < 1e-5);
        }
        prop_assert_eq!(a.bone_features().local.len(), NUM_PARTS);
    }

    #[test]
    fn every_lcs_is_orthonormal_and_right_handed(d in angle_deltas(), f in length_factors(), m in rigid(), left in any::<bool>()) {
        let t = template();
        let kp = moved(&hand_keypoints(&t.rest, &d, &f), m);
        let (kp, hand) = if left { (mirrored(&kp), Hand::Left) } else { (kp, Hand::Right) };
        let s = Skeleton::new(kp, hand).unwrap();
        for p in 0..NUM_PARTS {
            for r in [s.lcs(p).rotation, Mat3::from(s.world_from_lcs(p).matrix3)] {
                let rtr = r.transpose() * r;
                prop_assert!(rtr.abs_diff_eq(Mat3::IDENTITY, 1e-5), "part {p} not orthonormal");
                prop_assert!((r.determinant() - 1.0).abs() < 1e-5, "part {p} not right-handed");
            }
            prop_assert!(s.theta(p).iter().all(|v| v.is_finite()));
        }
    }

    #[test]
    fn mirroring_is_consistent(d in angle_deltas(), f in length_factors(), m in rigid()) {
        let t = template();
        let kp = moved(&hand_keypoints(&t.rest, &d, &f), m);
        let right = Skeleton::new(kp, Hand::Right).unwrap();
        let left = Skeleton::new(mirrored(&kp), Hand::Left).unwrap();
        assert_theta_close(&right, &left, 1e-6);
        let mirror = Hand::Left.mirror();
        for p in 0..NUM_PARTS {
            let (r, l) = (right.world_from_lcs(p), left.world_from_lcs(p));
            prop_assert!(Mat3::from(l.matrix3).abs_diff_eq(mirror * Mat3::from(r.matrix3) * mirror, 1e-6));
            prop_assert!(Vec3::from(l.translation).abs_diff_eq(mirror * Vec3::from(r.translation), 1e-6));
        }
        // A mirrored hand given as a right hand is still a valid skeleton, with different θ.
        prop_assert!(Skeleton::new(mirrored(&kp), Hand::Right).is_ok());
    }

    #[test]
    fn orders_round_trip(points in prop::array::uniform21(prop::array::uniform3(-1.0f32..1.0))) {
        let pts: [Vec3; NUM_KEYPOINTS] = points.map(Vec3::from);
        for a in KeypointOrder::ALL {
            for b in KeypointOrder::ALL {
                let there = a.convert(b, &pts);
                prop_assert_eq!(b.convert(a, &there), pts);
            }
            prop_assert_eq!(a.to_mediapipe(&a.from_mediapipe(&pts)), pts);
        }
    }

    #[test]
    fn forward_kinematics_inverts_the_angles(d in angle_deltas()) {
        let t = template();
        let art = articulate(&t.rest, &d);
        let s = Skeleton::new(forward(&t.rest, &art, None), Hand::Right).unwrap();
        let back = Articulation::of(&s);
        for f in 0..5 {
            for l in 0..3 {
                let (x, y) = (art.angles[f][l], back.angles[f][l]);
                prop_assert!((x.flexion - y.flexion).abs() < 1e-4 && (x.abduction - y.abduction).abs() < 1e-4,
                    "finger {f} level {l}: {x:?} vs {y:?}");
            }
        }
    }

    #[test]
    fn arbitrary_points_never_panic(points in prop::array::uniform21(prop::array::uniform3(prop::num::f32::ANY))) {
        if let Ok(s) = Skeleton::new(points.map(Vec3::from), Hand::Right) {
            for p in 0..NUM_PARTS {
                prop_assert!(s.theta(p).iter().all(|v| v.is_finite()));
                prop_assert!(s.world_from_lcs(p).is_finite());
            }
        }
    }
}

#[test]
fn frames_are_continuous_along_a_smooth_path() {
    let t = template();
    let rest = Articulation::of(&t.rest);
    let fist = NamedPose::Fist.articulation(&rest);
    let steps = 400;
    let mut prev: Option<Skeleton> = None;
    for k in 0..=steps {
        let s = k as f32 / steps as f32;
        let mut art = rest;
        for f in 0..5 {
            for l in 0..3 {
                let (a, b) = (rest.angles[f][l], fist.angles[f][l]);
                art.angles[f][l].flexion = a.flexion + s * (b.flexion - a.flexion);
                art.angles[f][l].abduction = a.abduction + s * (b.abduction - a.abduction);
            }
        }
        // Also rotate the whole hand through a full turn.
        let q = glam::Quat::from_axis_angle(Vec3::new(0.3, 1.0, 0.2).normalize(), 6.2 * s);
        let kp = forward(&t.rest, &art, None).map(|p| q * p);
        let skel = Skeleton::new(kp, Hand::Right).unwrap();
        if let Some(p) = &prev {
            for part in 0..NUM_PARTS {
                let jump = rotation_angle(p.lcs(part).rotation, skel.lcs(part).rotation);
                assert!(
                    jump < 0.05,
                    "part {part} frame jumps {jump} rad at step {k}"
                );
            }
        }
        prev = Some(skel);
    }
}

#[test]
fn rest_skeleton_has_expected_layout() {
    let t = template();
    let s = &t.rest;
    // The palm frame: z along the middle palmar bone, x towards the thumb.
    let kp = s.hand_points();
    let palm = s.palm_rotation();
    assert_relative_eq!(palm.z_axis, (kp[9] - kp[0]).normalize(), epsilon = 1e-6);
    assert!(
        palm.x_axis.dot(kp[1] - kp[17]) > 0.0,
        "x points towards the thumb"
    );
    // LCS origins at bone midpoints; finger LCS z along the bone.
    for p in 1..NUM_PARTS {
        let lcs = s.lcs(p);
        let b = p + 4;
        let (i, j) = phrit::skeleton::topology::BONES[b];
        assert_relative_eq!(lcs.origin, 0.5 * (kp[i] + kp[j]), epsilon = 1e-6);
        assert_relative_eq!(
            lcs.rotation.z_axis,
            (kp[j] - kp[i]).normalize(),
            epsilon = 1e-5
        );
    }
    // Natural spreads are positive, as in Hand-BMC.
    assert!(s.spread().iter().all(|&a| a > 0.0), "{:?}", s.spread());
    // Fist flexes every finger towards the palm (positive flexion).
    let fist = NamedPose::Fist.skeleton(s).unwrap();
    for f in 1..5 {
        assert!(fist.bone_angles(5 + 3 * f).flexion > 1.0);
    }
}

#[test]
fn degenerate_input_gives_typed_errors() {
    let t = template();
    let kp = *t.rest.keypoints();
    let err = |k: [Vec3; NUM_KEYPOINTS]| Skeleton::new(k, Hand::Right).unwrap_err();

    let mut k = kp;
    k[7] = f32::NAN * Vec3::ONE;
    assert!(matches!(err(k), SkeletonError::NonFinite { index: 7, .. }));
    k[7] = Vec3::new(f32::INFINITY, 0.0, 0.0);
    assert!(matches!(err(k), SkeletonError::NonFinite { index: 7, .. }));

    let mut k = kp;
    k[7] = k[6];
    assert!(matches!(err(k), SkeletonError::ZeroLengthBone { ref bone, .. } if bone == "index1"));

    // Index MCP on the line of the middle palmar bone: the palm plane is undefined.
    let mut k = kp;
    k[5] = k[0] + (k[9] - k[0]) * 0.9;
    assert!(matches!(err(k), SkeletonError::CollinearPalmarBones { .. }));

    // All points on one line.
    let line: [Vec3; NUM_KEYPOINTS] =
        std::array::from_fn(|i| Vec3::X * (0.01 * i as f32 + 0.05 * (i > 0) as i32 as f32));
    assert!(Skeleton::new(line, Hand::Right).is_err());

    for scale in [1e-6f32, 1e6] {
        let k = kp.map(|p| p * scale);
        assert!(
            matches!(err(k), SkeletonError::AbsurdScale { .. }),
            "scale {scale}"
        );
    }
    // A palm folded flat on itself around the middle finger: the ring palmar bone along the
    // index one makes the two planes beside the middle bone cancel.
    let mut k = kp;
    k[13] = k[0] + (k[5] - k[0]) * 0.95;
    assert!(
        matches!(err(k), SkeletonError::FoldedPalm { finger: "middle" }),
        "{:?}",
        err(k)
    );

    assert!(matches!(
        keypoints_from_slice(&kp[..20]),
        Err(SkeletonError::WrongCount { found: 20 })
    ));
    assert!(keypoints_from_slice(&kp).is_ok());
    // Messages name the problem.
    let mut k = kp;
    k[3] = k[2];
    assert!(err(k).to_string().contains("thumb1"));
}

/// `parent_from_bone` (what `phrit skeleton --angles` exports) is the bone's frame in its
/// parent's: it carries the parent's z axis onto the bone's direction, whose angles are the
/// bone's flexion and abduction, and composes back to the bone frame.
#[test]
fn parent_from_bone_matches_the_bone_angles() {
    use phrit::skeleton::frames::joint_angles;
    use phrit::skeleton::topology::BONES;
    let t = phrit::Template::bundled().unwrap();
    for pose in NamedPose::ALL {
        let s = pose.skeleton(&t.rest).unwrap();
        for (b, &(start, _)) in BONES.iter().enumerate() {
            let q = s.parent_from_bone(b);
            assert_relative_eq!(q.length(), 1.0, epsilon = 1e-5);
            let parent = BONES
                .iter()
                .position(|&(_, end)| end == start)
                .map_or(s.palm_rotation(), |p| s.bone_frame(p));
            let back = parent * Mat3::from_quat(q);
            for (x, y) in back
                .to_cols_array()
                .iter()
                .zip(s.bone_frame(b).to_cols_array())
            {
                assert_relative_eq!(*x, y, epsilon = 1e-4);
            }
            if b >= 5 {
                let a = joint_angles(q * Vec3::Z);
                let want = s.bone_angles(b);
                assert_relative_eq!(a.flexion, want.flexion, epsilon = 1e-4);
                assert_relative_eq!(a.abduction, want.abduction, epsilon = 1e-4);
            }
        }
    }
}

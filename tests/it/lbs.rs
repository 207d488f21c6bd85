//! The LBS baseline: identity on the rest pose, fingertips on the posed surface, mirroring.

use crate::common::*;
use phrit::Hand;
use phrit::geometry::TriMesh;
use phrit::lbs;
use phrit::mesh;
use phrit::skeleton::Skeleton;
use phrit::skeleton::kinematics::NamedPose;
use proptest::prelude::*;

fn posed_geometry(t: &phrit::Template, s: &Skeleton) -> TriMesh {
    mesh::geometry_view(t, &lbs::pose_geometry(t, s), s.hand())
}

fn max_tip_distance(t: &phrit::Template, s: &Skeleton) -> f32 {
    let geo = posed_geometry(t, s);
    tips()
        .iter()
        .map(|&i| geo.distance_to(s.keypoints()[i]))
        .fold(0.0, f32::max)
}

#[test]
fn rest_pose_is_the_identity() {
    let t = template();
    let posed = lbs::pose_geometry(&t, &t.rest);
    for (a, b) in posed.iter().zip(&t.geometry.positions) {
        assert!(a.distance(*b) < 1e-6, "{a} vs {b}");
    }
}

#[test]
fn fingertips_stay_on_the_surface_for_sample_poses() {
    let t = template();
    assert!(max_tip_distance(&t, &t.rest) < 1e-4);
    for pose in [
        NamedPose::Flat,
        NamedPose::Fist,
        NamedPose::Pinch,
        NamedPose::Point,
        NamedPose::Spread,
        NamedPose::Ok,
        NamedPose::Claw,
    ] {
        let s = pose.skeleton(&t.rest).unwrap();
        let d = max_tip_distance(&t, &s);
        assert!(
            d < 0.003,
            "{}: a fingertip is {:.2} mm off the surface",
            pose.name(),
            d * 1e3
        );
        let m = lbs::pose(&t, &s);
        assert!(m.positions.iter().chain(&m.normals).all(|v| v.is_finite()));
    }
}

#[test]
fn left_hand_is_the_mirror_of_the_right() {
    let t = template();
    let right = NamedPose::Pinch.skeleton(&t.rest).unwrap();
    let left = Skeleton::new(mirrored(right.keypoints()), Hand::Left).unwrap();
    let (r, l) = (lbs::pose(&t, &right), lbs::pose(&t, &left));
    for (a, b) in r.positions.iter().zip(&l.positions) {
        assert!(Hand::Left.mirror_point(*a).distance(*b) < 1e-6);
    }
    for (a, b) in r.normals.iter().zip(&l.normals) {
        assert!(
            Hand::Left.mirror_point(*a).distance(*b) < 1e-5,
            "normals mirror too"
        );
    }
    // Winding is flipped so that the left hand's normals still point outwards: the signed
    // volume stays positive.
    let vol = |m: &phrit::template::RenderMesh| -> f32 {
        m.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| m.positions[i as usize]);
                a.dot(b.cross(c)) / 6.0
            })
            .sum()
    };
    assert!(vol(&r) > 0.0 && vol(&l) > 0.0);
    assert!((vol(&r) - vol(&l)).abs() < 1e-9);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    /// Tips stay on the surface for random poses, proportions (±25% per bone), rigid motions and
    /// both hands: parts scale along their bones to the target lengths.
    #[test]
    fn fingertips_follow_random_skeletons(d in angle_deltas(), f in length_factors(), m in rigid(), left in any::<bool>()) {
        let t = template();
        let kp = moved(&hand_keypoints(&t.rest, &d, &f), m);
        let (kp, hand) = if left { (mirrored(&kp), Hand::Left) } else { (kp, Hand::Right) };
        let s = Skeleton::new(kp, hand).unwrap();
        let dist = max_tip_distance(&t, &s);
        prop_assert!(dist < 0.003, "tip {:.2} mm off", dist * 1e3);
    }
}

//! Degenerate skeletons, 10,000 random ones per case: zero-length, collinear and coincident
//! bones, NaN and infinite values, 1e-6 to 1e6 scales, mirrored hands given as right, fingers
//! bent beyond their limits and random clouds of keypoints. Each must end in a typed error or
//! in finite frames, θ and meshes, for the skeleton, LBS and PHRIT inference alike.
//!
//! Cases are generated from seeds (ChaCha8), so a failure names a reproducible seed.

use glam::Vec3;
use phrit::engine::{Engine, LoadedModel};
use phrit::skeleton::frames::JointAngles;
use phrit::skeleton::kinematics::{Articulation, forward};
use phrit::skeleton::topology::BONES;
use phrit::skeleton::{NUM_KEYPOINTS, NUM_PARTS, Skeleton};
use phrit::{Hand, Template, lbs};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

const CASES: u64 = 10_000;

struct Fixture {
    t: Template,
    engine: Engine,
    gamma: Vec<f32>,
}

fn fixture() -> Fixture {
    fixture_of(&LoadedModel::bundled().unwrap())
}

fn fixture_of(model: &LoadedModel) -> Fixture {
    let t = Template::bundled().unwrap();
    let engine = Engine::new(
        model.weights.clone(),
        &t.rest,
        model.canonical(&t, 16).unwrap(),
    )
    .unwrap();
    let gamma = model.gamma(None).unwrap();
    Fixture { t, engine, gamma }
}

/// Returns whether the skeleton was accepted; panics (with the seed) on a non-finite output.
fn check(f: &Fixture, kp: [Vec3; NUM_KEYPOINTS], hand: Hand, what: &str, seed: u64) -> bool {
    let Ok(s) = Skeleton::new(kp, hand) else {
        return false;
    };
    for p in 0..NUM_PARTS {
        assert!(
            s.theta(p).iter().all(|v| v.is_finite()),
            "{what} seed {seed}: θ_{p} not finite"
        );
        let w = s.world_from_lcs(p);
        assert!(w.is_finite(), "{what} seed {seed}: LCS {p} not finite");
    }
    let v = lbs::pose_geometry(&f.t, &s);
    assert!(
        v.iter().all(|p| p.is_finite()),
        "{what} seed {seed}: LBS vertex not finite"
    );
    if let Ok(posed) = f.engine.pose(&s, &f.gamma) {
        assert!(
            posed.positions.iter().all(|p| p.is_finite()),
            "{what} seed {seed}: PHRIT vertex not finite"
        );
    }
    true
}

fn sweep(
    what: &str,
    make: impl Fn(&Fixture, &mut ChaCha8Rng) -> ([Vec3; NUM_KEYPOINTS], Hand) + Sync,
) -> u64 {
    sweep_on(&fixture(), CASES, what, make)
}

fn sweep_on(
    f: &Fixture,
    cases: u64,
    what: &str,
    make: impl Fn(&Fixture, &mut ChaCha8Rng) -> ([Vec3; NUM_KEYPOINTS], Hand) + Sync,
) -> u64 {
    (0..cases)
        .into_par_iter()
        .map(|seed| {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            let (kp, hand) = make(f, &mut rng);
            check(f, kp, hand, what, seed) as u64
        })
        .sum()
}

fn rest(f: &Fixture) -> [Vec3; NUM_KEYPOINTS] {
    *f.t.rest.keypoints()
}

#[test]
fn zero_length_bones_are_typed_errors() {
    let accepted = sweep("zero-length", |f, rng| {
        let mut kp = rest(f);
        let (i, j) = BONES[rng.random_range(0..BONES.len())];
        kp[j] = kp[i] + Vec3::new(rng.random(), rng.random(), rng.random()) * 1e-6;
        (kp, Hand::Right)
    });
    assert_eq!(accepted, 0);
}

#[test]
fn coincident_keypoints_never_give_non_finite_output() {
    sweep("coincident", |f, rng| {
        let mut kp = rest(f);
        let a = rng.random_range(0..NUM_KEYPOINTS);
        let b = rng.random_range(0..NUM_KEYPOINTS);
        kp[b] = kp[a];
        (kp, Hand::Right)
    });
}

#[test]
fn collinear_palmar_bones_never_give_non_finite_output() {
    let accepted = sweep("collinear", |f, rng| {
        let mut kp = rest(f);
        // Put finger k+1's base on the line from the wrist through finger k's.
        let k = rng.random_range(0..4usize);
        let (a, b) = (k * 4 + 1, (k + 1) * 4 + 1);
        let t = rng.random_range(0.5f32..1.5);
        let shift = kp[0] + (kp[a] - kp[0]) * t - kp[b];
        for p in &mut kp[b..b + 4] {
            *p += shift;
        }
        (kp, Hand::Right)
    });
    assert_eq!(
        accepted, 0,
        "exactly collinear palmar bones must be rejected"
    );
}

#[test]
fn non_finite_values_are_typed_errors() {
    let accepted = sweep("non-finite", |f, rng| {
        let mut kp = rest(f);
        let i = rng.random_range(0..NUM_KEYPOINTS);
        let v = [f32::NAN, f32::INFINITY, f32::NEG_INFINITY][rng.random_range(0..3)];
        match rng.random_range(0..3) {
            0 => kp[i].x = v,
            1 => kp[i].y = v,
            _ => kp[i].z = v,
        }
        (kp, Hand::Right)
    });
    assert_eq!(accepted, 0);
}

#[test]
fn any_scale_from_1e_minus_6_to_1e6_ends_in_an_error_or_a_finite_mesh() {
    let accepted = sweep("scale", |f, rng| {
        let e: f32 = rng.random_range(-6.0..6.0);
        let s = 10f32.powf(e);
        (rest(f).map(|p| p * s), Hand::Right)
    });
    assert!(accepted > 0, "hand-sized scales must be accepted");
    let f = fixture();
    for s in [1e-6f32, 1e6] {
        assert!(!check(&f, rest(&f).map(|p| p * s), Hand::Right, "scale", 0));
    }
}

fn random_articulation(rng: &mut ChaCha8Rng, range: f32) -> Articulation {
    Articulation {
        angles: std::array::from_fn(|_| {
            std::array::from_fn(|_| JointAngles {
                flexion: rng.random_range(-range..range),
                abduction: rng.random_range(-range..range),
            })
        }),
    }
}

#[test]
fn mirrored_hands_given_as_the_other_hand_give_finite_meshes() {
    let accepted = sweep("mirrored", |f, rng| {
        let art = random_articulation(rng, 0.8);
        let kp = forward(&f.t.rest, &art, None);
        let hand = if rng.random() {
            Hand::Right
        } else {
            Hand::Left
        };
        // A right hand's keypoints mirrored, declared as `hand` anyway.
        (kp.map(|p| Vec3::new(-p.x, p.y, p.z)), hand)
    });
    assert!(
        accepted > CASES / 2,
        "only {accepted} mirrored hands accepted"
    );
}

#[test]
fn fingers_bent_beyond_their_limits_give_finite_meshes() {
    let accepted = sweep("beyond limits", |f, rng| {
        let art = random_articulation(rng, std::f32::consts::PI);
        (forward(&f.t.rest, &art, None), Hand::Right)
    });
    assert!(accepted > CASES / 2, "only {accepted} bent hands accepted");
}

#[test]
fn random_keypoint_clouds_end_in_errors_or_finite_meshes() {
    sweep("random", |_, rng| {
        let kp = std::array::from_fn(|_| {
            Vec3::new(rng.random(), rng.random(), rng.random()) * 0.2 - 0.1
        });
        (kp, Hand::Right)
    });
}

#[test]
fn a_personal_model_passes_the_sweeps_too() {
    // The model `phrit personalise` made of a hand beyond the training set: its own shape
    // code through the same DeformNets, its own canonical surface.
    let (dir, _) = crate::personal::made();
    let f = fixture_of(&LoadedModel::from_dir(&dir.path().join("myhand")).unwrap());
    for p in phrit::skeleton::kinematics::NamedPose::ALL {
        let kp = forward(
            &f.t.rest,
            &p.articulation(&Articulation::of(&f.t.rest)),
            None,
        );
        assert!(
            check(&f, kp, Hand::Right, p.name(), 0),
            "{} refused",
            p.name()
        );
    }
    let bent = sweep_on(&f, CASES / 10, "personal, beyond limits", |f, rng| {
        let art = random_articulation(rng, std::f32::consts::PI);
        (forward(&f.t.rest, &art, None), Hand::Right)
    });
    assert!(bent > CASES / 20, "only {bent} bent hands accepted");
    sweep_on(&f, CASES / 10, "personal, random", |_, rng| {
        let kp = std::array::from_fn(|_| {
            Vec3::new(rng.random(), rng.random(), rng.random()) * 0.2 - 0.1
        });
        (kp, Hand::Right)
    });
}

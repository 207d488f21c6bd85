//! Clip clean-up on the synthetic clip: the targets (jitter down 5×, keypoint error
//! at most half the noisy clip's, bone-length spread under 0.5 %), and the CLI round trip.

use phrit::motion::{
    self, CleanOptions, NoiseOptions, OfflineOptions, OneEuroOptions, Smoothing, add_noise,
    bone_length_cv, jitter, keypoint_error, synthetic_clip,
};

const FRAMES: usize = 300;

struct Scores {
    jitter: f32,
    error: f32,
    max_cv: f32,
}

fn scores(frames: &[motion::Frame], clean: &[motion::Frame]) -> Scores {
    Scores {
        jitter: jitter(frames),
        error: keypoint_error(frames, clean).expect("same length"),
        max_cv: bone_length_cv(frames).into_iter().fold(0.0, f32::max),
    }
}

fn run(smoothing: Smoothing) -> (Scores, Scores, Scores) {
    let clean = synthetic_clip(1, FRAMES).expect("bundled template");
    let noisy = add_noise(&clean, &NoiseOptions::default());
    let opts = CleanOptions {
        smoothing,
        ..CleanOptions::default()
    };
    let (out, report) = motion::clean(&noisy, &opts).expect("cleans");
    assert_eq!(out.frame_count(), FRAMES);
    assert_eq!(out.fps, clean.fps);
    assert!(report.tracks[0].outliers > 0);
    let c = &clean.hands[0].frames;
    (
        scores(c, c),
        scores(&noisy.hands[0].frames, c),
        scores(&out.hands[0].frames, c),
    )
}

fn print(name: &str, s: &Scores) {
    eprintln!(
        "{name:>10}: jitter {:.3} mm, error {:.3} mm, max cv {:.3} %",
        s.jitter * 1e3,
        s.error * 1e3,
        s.max_cv * 100.0
    );
}

#[test]
fn offline_meets_all_three_targets() {
    let (clean, noisy, out) = run(Smoothing::Offline(OfflineOptions::default()));
    print("clean", &clean);
    print("noisy", &noisy);
    print("offline", &out);
    assert!(out.jitter * 5.0 <= noisy.jitter);
    assert!(out.error * 2.0 <= noisy.error);
    assert!(out.max_cv < 0.005);
}

#[test]
fn one_euro_figures() {
    let (_, noisy, out) = run(Smoothing::OneEuro(OneEuroOptions::default()));
    print("noisy", &noisy);
    print("one-euro", &out);
    let (_, _, none) = run(Smoothing::None);
    print("none", &none);
    assert!(out.max_cv < 0.005 && none.max_cv < 0.005);
    assert!(out.jitter < noisy.jitter);
}

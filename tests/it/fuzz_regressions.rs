//! Replays the fuzz corpora through the same entry points the fuzz targets use
//! (`phrit::fuzzing`): every seed in `fuzz/corpus/<target>/` must load, and every input in
//! `fuzz/regressions/<target>/` (inputs that once crashed, hung or over-allocated) must end in
//! a result, quickly.

use std::path::Path;
use std::time::{Duration, Instant};

use phrit::fuzzing::{TARGETS, run};

fn files(dir: &Path) -> Vec<std::path::PathBuf> {
    let mut v: Vec<_> = std::fs::read_dir(dir)
        .map(|d| {
            d.flatten()
                .map(|e| e.path())
                .filter(|p| p.is_file())
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

/// Generous: this runs in the unoptimised test build.
const PER_INPUT: Duration = Duration::from_secs(10);

#[test]
fn every_seed_loads() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus");
    for target in TARGETS {
        let seeds = files(&root.join(target));
        assert!(
            !seeds.is_empty(),
            "{target}: no seeds in fuzz/corpus/{target}"
        );
        for path in seeds {
            let data = std::fs::read(&path).unwrap();
            let start = Instant::now();
            assert_eq!(
                run(target, &data),
                Some(true),
                "{target}: seed {} was rejected",
                path.display()
            );
            assert!(start.elapsed() < PER_INPUT, "{}: too slow", path.display());
        }
    }
}

#[test]
fn every_regression_input_ends_in_a_result() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/regressions");
    for target in TARGETS {
        for path in files(&root.join(target)) {
            let data = std::fs::read(&path).unwrap();
            let start = Instant::now();
            assert!(run(target, &data).is_some());
            assert!(start.elapsed() < PER_INPUT, "{}: too slow", path.display());
        }
    }
}

#[test]
fn truncations_and_bit_flips_of_every_seed_end_in_a_result() {
    // A cheap, deterministic stand-in for the fuzzer that runs everywhere.
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("fuzz/corpus");
    for target in TARGETS {
        for path in files(&root.join(target)) {
            let data = std::fs::read(&path).unwrap();
            let step = (data.len() / 40).max(1);
            for cut in (0..data.len()).step_by(step) {
                assert!(run(target, &data[..cut]).is_some());
                let mut flipped = data.clone();
                flipped[cut] ^= 0x5a;
                assert!(run(target, &flipped).is_some());
            }
        }
    }
}

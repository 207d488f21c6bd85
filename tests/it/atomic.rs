//! Nothing is lost when a writer dies: `phrit pose` killed with SIGKILL at random moments while
//! it writes over an existing export leaves either the previous file, intact, or the complete
//! new one, and no partial or temporary file beside it.

use crate::common;

use std::time::Duration;

use rand::{Rng, SeedableRng};

fn files_in(dir: &std::path::Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().to_string())
        .collect();
    v.sort();
    v
}

#[test]
fn a_killed_export_leaves_the_previous_file_or_the_complete_new_one() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("hand.glb");
    let export = |preset: &str, extra: &[&str]| {
        let mut c = common::phrit_command();
        c.args(["pose", "--preset", preset, "--out"])
            .arg(&out)
            .args(extra)
            .env("XDG_CACHE_HOME", dir.path().join("cache"));
        c
    };
    assert!(export("fist", &["--lbs"]).status().unwrap().success());
    let old = std::fs::read(&out).unwrap();
    // The complete new file, for comparison (this also fills the canonical-mesh cache, so the
    // killed runs below spend their time posing and writing).
    let full = dir.path().join("full.glb");
    let status = common::phrit_command()
        .args(["pose", "--preset", "ok", "--skinned", "--out"])
        .arg(&full)
        .env("XDG_CACHE_HOME", dir.path().join("cache"))
        .status()
        .unwrap();
    assert!(status.success());
    let new = std::fs::read(&full).unwrap();
    std::fs::remove_file(&full).unwrap();
    assert_ne!(old, new);

    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(12);
    let (mut saw_old, mut saw_new) = (0, 0);
    for _ in 0..12 {
        std::fs::write(&out, &old).unwrap();
        let mut child = export("ok", &["--skinned"]).spawn().unwrap();
        std::thread::sleep(Duration::from_millis(rng.random_range(0..1500)));
        let _ = child.kill(); // SIGKILL
        let _ = child.wait();
        let now = std::fs::read(&out).unwrap();
        if now == old {
            saw_old += 1;
        } else {
            assert_eq!(now, new, "the destination holds neither file");
            saw_new += 1;
        }
        assert_eq!(
            files_in(dir.path()),
            vec!["cache".to_string(), "hand.glb".to_string()],
            "something was left beside the export"
        );
    }
    eprintln!("killed runs: {saw_old} left the old file, {saw_new} finished");
}

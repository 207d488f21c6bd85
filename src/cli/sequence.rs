//! `phrit sequence`: inspect a keypoint sequence, clean it up, or write the synthetic test
//! clip (see docs/motion.md).

use std::path::Path;

use anyhow::{Context, Result, bail};
use phrit::Hand;
use phrit::formats::{self, Format, ReadOptions, Recording, Track};
use phrit::motion::clean::REFILLED_CONFIDENCE;
use phrit::motion::{self, NoiseOptions};
use phrit::skeleton::topology::bone_name;
use serde_json::json;

use super::SequenceCommand;

/// Runs one `phrit sequence` subcommand.
pub(super) fn run(command: SequenceCommand) -> Result<()> {
    match command {
        SequenceCommand::Info {
            seq,
            json,
            compare,
            hand,
        } => info(&seq, json, compare.as_deref(), hand),
        SequenceCommand::Clean {
            seq,
            out,
            smooth,
            hand,
        } => {
            let opts = smooth.options();
            let rec = read(&seq, hand)?;
            let (cleaned, report) =
                motion::clean(&rec, &opts).with_context(|| format!("{}", seq.display()))?;
            formats::write(&out, &cleaned, Format::Phrit)?;
            println!(
                "wrote {}: {} frames{}",
                out.display(),
                cleaned.frame_count(),
                fps_text(&cleaned)
            );
            for t in &report.tracks {
                let max = |v: &[f32]| v.iter().copied().fold(0.0f32, f32::max) * 100.0;
                println!(
                    "{} hand: {} outlier keypoints refilled; jitter {:.3} → {:.3} mm; largest \
                     bone-length spread {:.3} % → {:.3} %",
                    t.hand,
                    t.outliers,
                    t.jitter.0 * 1e3,
                    t.jitter.1 * 1e3,
                    max(&t.cv_before),
                    max(&t.cv_after)
                );
            }
            Ok(())
        }
        SequenceCommand::Demo {
            out,
            clean_out,
            frames,
            seed,
            noise_mm,
            outliers,
            outlier_mm,
        } => {
            if !(noise_mm.is_finite() && noise_mm >= 0.0) {
                bail!("--noise-mm must be a number ≥ 0, not {noise_mm}");
            }
            if !(0.0..=1.0).contains(&outliers) {
                bail!("--outliers must be a fraction in [0, 1], not {outliers}");
            }
            if !(outlier_mm.is_finite() && outlier_mm >= 0.0) {
                bail!("--outlier-mm must be a number ≥ 0, not {outlier_mm}");
            }
            if frames == 0 {
                bail!("--frames must be at least 1");
            }
            let clean = motion::synthetic_clip(seed, frames)?;
            let noisy = motion::add_noise(
                &clean,
                &NoiseOptions {
                    sigma_m: noise_mm * 1e-3,
                    outlier_fraction: outliers,
                    outlier_m: outlier_mm * 1e-3,
                    seed,
                },
            );
            formats::write(&out, &noisy, Format::Phrit)?;
            if let Some(c) = &clean_out {
                formats::write(c, &clean, Format::Phrit)?;
            }
            Ok(())
        }
    }
}

/// Reads a sequence, keeping only `hand` when given.
fn read(path: &Path, hand: Option<Hand>) -> Result<Recording> {
    let opts = ReadOptions {
        hand,
        ..ReadOptions::default()
    };
    Ok(formats::read(path, &opts)?)
}

fn fps_text(rec: &Recording) -> String {
    match rec.fps {
        Some(f) => format!(" at {f} fps"),
        None => String::new(),
    }
}

/// What `phrit sequence info` reports for one hand.
fn track_json(t: &Track, reference: Option<&Track>) -> Result<serde_json::Value> {
    let cv = motion::bone_length_cv(&t.frames);
    let lengths = motion::metrics::mean_bone_lengths(&t.frames);
    let filled = t.confidence.iter().flatten().filter(|&&c| c <= 0.0).count();
    let refilled = t
        .confidence
        .iter()
        .flatten()
        .filter(|&&c| c > 0.0 && c <= REFILLED_CONFIDENCE)
        .count();
    let bones: Vec<_> = (0..cv.len())
        .map(|b| {
            json!({
                "name": bone_name(b),
                "length_mm": lengths[b] * 1e3,
                "cv_percent": cv[b] * 100.0,
            })
        })
        .collect();
    let error = match reference {
        Some(r) => Some(
            motion::keypoint_error(&t.frames, &r.frames)
                .with_context(|| format!("the {} hand: the clips differ in frame count", t.hand))?
                * 1e3,
        ),
        None => None,
    };
    Ok(json!({
        "hand": t.hand.name(),
        "filled_keypoints": filled,
        "refilled_keypoints": refilled,
        "jitter_mm": motion::jitter(&t.frames) * 1e3,
        "max_bone_cv_percent": cv.iter().copied().fold(0.0f32, f32::max) * 100.0,
        "keypoint_error_mm": error,
        "bones": bones,
    }))
}

/// `phrit sequence info`.
fn info(path: &Path, as_json: bool, compare: Option<&Path>, hand: Option<Hand>) -> Result<()> {
    let rec = read(path, hand)?;
    let reference = compare.map(|c| read(c, hand)).transpose()?;
    let mut hands = Vec::new();
    for t in &rec.hands {
        let r = match &reference {
            Some(r) => Some(r.track(t.hand).with_context(|| {
                format!(
                    "{}: no {} hand to compare with",
                    compare.unwrap_or(path).display(),
                    t.hand
                )
            })?),
            None => None,
        };
        hands.push(track_json(t, r)?);
    }
    let report = json!({
        "path": path.display().to_string(),
        "format": rec.format.name(),
        "frames": rec.frame_count(),
        "fps": rec.fps,
        "compared_with": compare.map(|c| c.display().to_string()),
        "hands": hands,
        "notes": rec.notes,
    });
    if as_json {
        println!("{}", serde_json::to_string_pretty(&report)?);
        return Ok(());
    }
    println!(
        "{}: {}, {} frames{}",
        path.display(),
        rec.format.name(),
        rec.frame_count(),
        fps_text(&rec)
    );
    for h in &hands {
        println!(
            "{} hand: {} filled keypoints ({} refilled by `phrit sequence clean`), jitter {:.3} mm, largest bone-length spread {:.3} %{}",
            h["hand"].as_str().unwrap_or("?"),
            h["filled_keypoints"],
            h["refilled_keypoints"],
            h["jitter_mm"].as_f64().unwrap_or(f64::NAN),
            h["max_bone_cv_percent"].as_f64().unwrap_or(f64::NAN),
            match h["keypoint_error_mm"].as_f64() {
                Some(e) => format!(", keypoint error {e:.3} mm"),
                None => String::new(),
            }
        );
        println!("  {:<16} {:>10} {:>8}", "bone", "length mm", "cv %");
        for b in h["bones"].as_array().into_iter().flatten() {
            println!(
                "  {:<16} {:>10.2} {:>8.3}",
                b["name"].as_str().unwrap_or("?"),
                b["length_mm"].as_f64().unwrap_or(f64::NAN),
                b["cv_percent"].as_f64().unwrap_or(f64::NAN)
            );
        }
    }
    for n in &rec.notes {
        println!("note: {n}");
    }
    Ok(())
}

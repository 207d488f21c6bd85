//! `phrit formats` (what can be read) and `phrit convert` (read anything, write phrit's own or
//! another tool's layout, to see exactly what was read).

use std::path::Path;

use anyhow::{Context, Result, bail};
use phrit::formats::{self, Format, Recording};
use phrit::skeleton::topology::{BONES, KEYPOINT_NAMES, NUM_BONES, bone_name};
use phrit::{Hand, Skeleton};
use serde_json::json;

use super::common::{JOINT_CONVENTION, read_recording};
use super::{ConvertTo, KeypointArgs};

/// `phrit formats`: every format with its layout, joint order, units, axes and handedness.
pub fn list_formats(json: bool) -> Result<()> {
    if json {
        let list: Vec<_> = Format::ALL
            .iter()
            .map(|f| {
                let i = f.info();
                json!({
                    "name": i.name,
                    "title": i.title,
                    "layout": i.layout,
                    "order": i.order,
                    "units": i.units,
                    "axes": i.axes,
                    "handedness": i.handedness,
                    "variants": i.variants,
                    "writable": i.writable,
                })
            })
            .collect();
        println!("{}", serde_json::to_string_pretty(&list)?);
        return Ok(());
    }
    for f in Format::ALL {
        let i = f.info();
        println!(
            "{:<10} {}{}",
            i.name,
            i.title,
            if i.writable { " (read and write)" } else { "" }
        );
        for (key, value) in [
            ("layout", i.layout),
            ("order", i.order),
            ("units", i.units),
            ("axes", i.axes),
            ("hands", i.handedness),
            ("variants", i.variants),
        ] {
            println!("  {key:<9} {value}");
        }
    }
    println!("\n`--format NAME` forces one; otherwise the format is detected from the content.");
    Ok(())
}

/// `phrit convert`: one frame (`--frame`) or the whole clip, one hand (`--hand`) or all.
pub fn convert(
    input: &Path,
    out: &Path,
    to: ConvertTo,
    hand: Option<Hand>,
    args: &KeypointArgs,
) -> Result<()> {
    if let ConvertTo::Keypoints(f) = to
        && !f.info().writable
    {
        let names: Vec<&str> = Format::writable().map(Format::name).collect();
        bail!("--to {f}: phrit writes only {}", names.join(", "));
    }
    let mut rec = read_recording(input, &args.options(hand))?;
    if let Some(h) = hand
        && rec.hands.len() > 1
    {
        rec.hands.retain(|t| t.hand == h);
    }
    if let Some(n) = args.frame {
        rec = one_frame(rec, n, input)?;
    }
    let to = match to {
        ConvertTo::Keypoints(f) => f,
        ConvertTo::AnglesCsv => return angles_csv(&rec, input, out),
    };
    let written = formats::write(out, &rec, to)?;
    let hands: Vec<&str> = rec.hands.iter().map(|t| t.hand.name()).collect();
    eprintln!(
        "{}: {} as {} → {} ({} frame(s), {} hand)",
        input.display(),
        rec.format,
        to,
        written.first().unwrap_or(&out.to_path_buf()).display(),
        rec.frame_count(),
        hands.join(" and ")
    );
    Ok(())
}

/// The recording cut down to frame `n`.
fn one_frame(mut rec: Recording, n: usize, input: &Path) -> Result<Recording> {
    let frames = rec.frame_count();
    if n >= frames {
        bail!(
            "{}: --frame {n}: the file has {frames} frame(s)",
            input.display()
        );
    }
    for t in &mut rec.hands {
        t.frames = vec![t.frames[n]];
        t.confidence = vec![t.confidence[n]];
        if let Some(img) = &mut t.image {
            img.points = vec![img.points[n]];
        }
    }
    rec.times = rec.times.map(|t| vec![t[n]]);
    Ok(rec)
}

/// Joint angles of every frame and hand as CSV, one row per (frame, hand, bone), in `phrit
/// skeleton --angles`'s convention (the first line, a comment, states it).
fn angles_csv(rec: &Recording, input: &Path, out: &Path) -> Result<()> {
    use std::fmt::Write;
    let mut text = format!("# {JOINT_CONVENTION}\n");
    text += "frame,t,hand,bone,joint,flexion,abduction,qx,qy,qz,qw\n";
    for track in &rec.hands {
        for (i, kp) in track.frames.iter().enumerate() {
            let s = Skeleton::new(*kp, track.hand)
                .with_context(|| format!("{}, frame {i}, {} hand", input.display(), track.hand))?;
            let t = rec.time(i).map_or(String::new(), |t| format!("{t}"));
            for b in 0..NUM_BONES {
                let a = s.bone_angles(b);
                let q = s.parent_from_bone(b);
                writeln!(
                    text,
                    "{i},{t},{},{},{},{},{},{},{},{},{}",
                    track.hand,
                    bone_name(b),
                    KEYPOINT_NAMES[BONES[b].0],
                    a.flexion,
                    a.abduction,
                    q.x,
                    q.y,
                    q.z,
                    q.w
                )?;
            }
        }
    }
    phrit::export::write_atomic(out, text.as_bytes())
        .with_context(|| format!("{}: cannot write", out.display()))?;
    eprintln!(
        "{}: joint angles of {} frame(s) → {}",
        input.display(),
        rec.frame_count(),
        out.display()
    );
    Ok(())
}

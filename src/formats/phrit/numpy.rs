//! phrit's NumPy files: `.npy` T×21×3 and `.npz` with `keypoints`, `confidence`, `fps`, `t`.

use glam::Vec3;

use super::note_default_hand;
use crate::formats::error::{FormatError, invalid};
use crate::formats::npy::{self, NdArray, Npy};
use crate::formats::{Format, Input, ReadOptions, Recording, Track, npz};
use crate::skeleton::NUM_KEYPOINTS;

/// `T×21×3` (or `21×3`) keypoints as frames.
pub(crate) fn frames_of(a: &NdArray, what: &str) -> Result<Vec<[Vec3; NUM_KEYPOINTS]>, String> {
    let s = a.squeezed_shape();
    let t = match s {
        [21, 3] => 1,
        [t, 21, 3] => *t,
        _ => return Err(format!("{what} has shape {:?}, expected T×21×3", a.shape)),
    };
    Ok((0..t)
        .map(|i| {
            std::array::from_fn(|j| {
                let o = (i * NUM_KEYPOINTS + j) * 3;
                Vec3::new(a.data[o] as f32, a.data[o + 1] as f32, a.data[o + 2] as f32)
            })
        })
        .collect())
}

pub(super) fn parse_npy(input: &Input, opts: &ReadOptions) -> Result<Recording, FormatError> {
    let a = match npy::parse(input.bytes).map_err(|e| invalid(input.name, e))? {
        Npy::Array(a) => a,
        Npy::Object(_) => {
            return Err(invalid(
                input.name,
                "an object array (a saved dict), not T×21×3 keypoints",
            ));
        }
    };
    let frames = frames_of(&a, "the array").map_err(|e| invalid(input.name, e))?;
    let mut rec = Recording::new(Format::Phrit);
    note_default_hand(&mut rec, None, opts);
    rec.hands
        .push(Track::new(opts.hand.unwrap_or_default(), frames));
    Ok(rec)
}

pub(super) fn parse_npz(input: &Input, opts: &ReadOptions) -> Result<Recording, FormatError> {
    let z = npz::parse(input.bytes, crate::formats::MAX_RECORDING_BYTES)
        .map_err(|e| invalid(input.name, e))?;
    let kp = z.get("keypoints").ok_or_else(|| {
        invalid(
            input.name,
            format!("no \"keypoints\" array (found {:?})", z.names()),
        )
    })?;
    let frames = frames_of(kp, "\"keypoints\"").map_err(|e| invalid(input.name, e))?;
    let n = frames.len();
    let mut t = Track::new(opts.hand.unwrap_or_default(), frames);
    if let Some(c) = z.get("confidence") {
        if c.data.len() != n * NUM_KEYPOINTS {
            return Err(invalid(
                input.name,
                format!("\"confidence\" has shape {:?}, expected {n}×21", c.shape),
            ));
        }
        t.confidence = c
            .data
            .chunks_exact(NUM_KEYPOINTS)
            .map(|r| std::array::from_fn(|j| r[j] as f32))
            .collect();
    }
    let mut rec = Recording::new(Format::Phrit);
    if let Some(f) = z.get("fps") {
        rec.fps = Some(
            f.scalar()
                .filter(|f| *f > 0.0)
                .ok_or_else(|| invalid(input.name, "\"fps\" must be one positive number"))?
                as f32,
        );
    }
    if let Some(ts) = z.get("t") {
        rec.times = Some(ts.data.iter().map(|&x| x as f32).collect());
    }
    note_default_hand(&mut rec, None, opts);
    rec.hands.push(t);
    Ok(rec)
}

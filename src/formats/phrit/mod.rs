//! phrit's own files: the pose JSON (one frame), the sequence JSON (issue 17: `frames`, or
//! `hands` for two), JSON Lines and JSON arrays of poses, and NumPy `.npy` / `.npz`.

mod frame;
mod numpy;
mod sequence;
mod write;

pub(crate) use numpy::frames_of;
pub(crate) use write::to_json;

use crate::formats::error::{FormatError, invalid};
use crate::formats::{Input, ReadOptions, Recording, json, npz};
use crate::hand::Hand;

/// Reads any phrit file.
pub(crate) fn parse(input: &Input, opts: &ReadOptions) -> Result<Recording, FormatError> {
    if input.bytes.starts_with(b"\x93NUMPY") {
        return numpy::parse_npy(input, opts);
    }
    if npz::is_zip(input.bytes) {
        return numpy::parse_npz(input, opts);
    }
    let value = json::parse_any(input.bytes).map_err(|e| invalid(input.name, e))?;
    sequence::parse_json(&value, input.name, opts)
}

pub(super) fn note_default_hand(rec: &mut Recording, declared: Option<Hand>, opts: &ReadOptions) {
    if declared.is_none() && opts.hand.is_none() {
        rec.notes.push("no hand given: read as a right hand".into());
    }
}

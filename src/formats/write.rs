//! Writing a [`Recording`] for `phrit convert --to`: phrit (a pose file for one frame of one
//! hand, else a sequence JSON; `.npz`/`.npy` by extension), MediaPipe results, OpenPose files
//! (a folder of per-frame files for a sequence) and InterHand2.6M joint JSON. All writes are
//! atomic.

use std::path::{Path, PathBuf};

use super::error::FormatError;
use super::{Format, Recording, interhand, mediapipe, npy, npz, openpose, phrit};
use crate::files::{write_all_atomic, write_atomic};

/// Writes `rec` as `to` at `path`, returning the files written. An OpenPose sequence goes to
/// the folder `path` (created), one `<folder>_<frame:012>_keypoints.json` per frame.
pub fn write(path: &Path, rec: &Recording, to: Format) -> Result<Vec<PathBuf>, FormatError> {
    let name = path.display().to_string();
    let unwritable = |problem: &str| FormatError::Unwritable {
        path: name.clone(),
        format: to.name(),
        problem: problem.into(),
    };
    if rec.hands.is_empty() || rec.frame_count() == 0 {
        return Err(unwritable("the recording has no frames"));
    }
    let werr = |source| FormatError::File(crate::files::FileError::write(&name, source));
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let bytes = match to {
        Format::Phrit if ext == "npz" || ext == "npy" => {
            if rec.hands.len() > 1 {
                return Err(unwritable("NumPy files hold one hand; write JSON for two"));
            }
            let t = &rec.hands[0];
            let n = t.len();
            let kp: Vec<f32> = t
                .frames
                .iter()
                .flat_map(|f| f.iter().flat_map(|p| p.to_array()))
                .collect();
            if ext == "npy" {
                npy::write_f32(&[n, 21, 3], &kp)
            } else {
                let conf: Vec<f32> = t.confidence.iter().flatten().copied().collect();
                let mut arrays = vec![
                    ("keypoints", vec![n, 21, 3], kp),
                    ("confidence", vec![n, 21], conf),
                ];
                if let Some(f) = rec.fps {
                    arrays.push(("fps", vec![], vec![f]));
                }
                if let Some(ts) = &rec.times {
                    arrays.push(("t", vec![n], ts.clone()));
                }
                npz::write_f32(&arrays).map_err(|e| unwritable(&e))?
            }
        }
        Format::Phrit => phrit::to_json(rec).into_bytes(),
        Format::Mediapipe => mediapipe::to_json(rec).into_bytes(),
        Format::Interhand => interhand::to_json(rec).into_bytes(),
        Format::Openpose if rec.frame_count() == 1 => openpose::to_json(rec, 0).into_bytes(),
        Format::Openpose => {
            std::fs::create_dir_all(path).map_err(werr)?;
            let stem = path
                .file_name()
                .and_then(|n| n.to_str())
                .unwrap_or("frames")
                .to_string();
            let files: Vec<(PathBuf, Vec<u8>)> = (0..rec.frame_count())
                .map(|f| {
                    (
                        path.join(format!("{stem}_{f:012}_keypoints.json")),
                        openpose::to_json(rec, f).into_bytes(),
                    )
                })
                .collect();
            let refs: Vec<(&Path, &[u8])> = files
                .iter()
                .map(|(p, b)| (p.as_path(), b.as_slice()))
                .collect();
            write_all_atomic(&refs).map_err(werr)?;
            return Ok(files.into_iter().map(|(p, _)| p).collect());
        }
        _ => {
            let names: Vec<&str> = Format::writable().map(Format::name).collect();
            return Err(unwritable(&format!(
                "phrit writes only {}",
                names.join(", ")
            )));
        }
    };
    write_atomic(path, &bytes).map_err(werr)?;
    Ok(vec![path.to_path_buf()])
}

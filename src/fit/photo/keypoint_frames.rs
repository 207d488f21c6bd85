//! A folder of per-frame 2D keypoint files (OpenPose's `*_keypoints.json` of a video, one
//! `phrit detect` or MediaPipe result per frame) read as a sequence of frames: the files in
//! frame order (the last number in each name, as [`crate::formats`] orders a folder), each
//! frame's hands one of each side, for [`crate::fit::video::VideoFitter::push_keypoints`] to
//! lift to 3D.

use std::path::{Path, PathBuf};

use crate::camera::pinhole::Camera;
use crate::fit::error::Keypoints2dError;
use crate::fit::photo::keypoints2d::{Keypoints2d, MIN_CONFIDENT, Read2dOptions};
use crate::hand::Hand;

/// One frame of a keypoint folder.
#[derive(Clone, Debug)]
pub struct KeypointFrame {
    /// Its file.
    pub path: PathBuf,
    /// Its hands (at most one of each side; none where the file holds no hand).
    pub hands: Vec<Keypoints2d>,
}

/// Reads the 2D keypoint files of `dir` (those whose extension a keypoint file has; others
/// are passed over) in frame order, the first `limit` of them, each file's right and left
/// hand (`opts.hand` names one side only); a file without a hand of a side is a frame
/// without it. Errors name the file.
pub fn read_keypoint_folder(
    dir: &Path,
    opts: &Read2dOptions,
    limit: Option<usize>,
) -> Result<Vec<KeypointFrame>, Keypoints2dError> {
    let name = dir.display().to_string();
    let mut files = crate::formats::folder_files(dir, &name)?;
    files.truncate(limit.unwrap_or(usize::MAX));
    let sides = match opts.hand {
        Some(h) => vec![h],
        None => vec![Hand::Right, Hand::Left],
    };
    let mut frames = Vec::with_capacity(files.len());
    for path in files {
        let mut hands = Vec::new();
        for &side in &sides {
            let side_opts = Read2dOptions {
                hand: Some(side),
                ..opts.clone()
            };
            match Keypoints2d::load(&path, &side_opts) {
                Ok(kp) => hands.push(kp),
                Err(Keypoints2dError::NoHand { .. }) => {}
                Err(e) => return Err(e),
            }
        }
        frames.push(KeypointFrame { path, hands });
    }
    if frames.is_empty() {
        return Err(Keypoints2dError::File(crate::files::FileError::invalid(
            &name,
            "no 2D keypoint files (.json, .jsonl, .npz, .npy, .pkl) in the folder",
        )));
    }
    Ok(frames)
}

/// Checks every frame's hands against `camera` (file `camera_name`), as
/// [`Keypoints2d::check`] does a photo's: a hand with fewer than [`MIN_CONFIDENT`] confident
/// keypoints is taken as not seen in that frame (as a video's lost hand); returns the notes.
pub fn check_keypoint_frames(
    frames: &mut [KeypointFrame],
    camera: &Camera,
    camera_name: &str,
    min_confidence: f32,
) -> Result<Vec<String>, Keypoints2dError> {
    let mut notes = Vec::new();
    let mut unseen = 0;
    for f in frames.iter_mut() {
        let name = f.path.display().to_string();
        let before = f.hands.len();
        f.hands
            .retain(|h| h.confident(min_confidence) >= MIN_CONFIDENT);
        unseen += before - f.hands.len();
        for h in &mut f.hands {
            let dropped = h.check(&name, camera, camera_name, min_confidence)?;
            notes.extend(dropped.into_iter().map(|n| format!("{name}: {n}")));
        }
    }
    if unseen > 0 {
        notes.push(format!(
            "{unseen} hands with fewer than {MIN_CONFIDENT} confident keypoints were taken as not seen"
        ));
    }
    Ok(notes)
}

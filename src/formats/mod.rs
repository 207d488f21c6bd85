//! Keypoint files from detectors and datasets, read into one [`Recording`]: mediapipe-order
//! keypoints in metres, each hand on its true side, with per-joint confidence and, where the
//! format has them, 2D image keypoints. Unlike [`crate::pose_file`] (phrit's own one-pose
//! JSON), this covers sequences, two hands and other tools' layouts, orders, units and axes.
//!
//! - [`detect`] / [`detect_path`] recognise a format from content; [`read`] reads a file or a
//!   folder of per-frame files; [`write()`] writes phrit, MediaPipe, OpenPose or InterHand2.6M.
//! - [`Format::ALL`] with [`Format::info`] describes every format as data ([`markdown_table`]).
//! - [`JointOrder`] maps every joint layout met onto phrit's 21 keypoints.
//! - Missing joints get confidence 0 and are filled in time ([`fill_gaps`]); a single frame
//!   that cannot be filled is an error naming the frame and joint.
//!
//! Axes are kept as each format defines them (all right-handed, so a left hand stays a left
//! hand), except HO-3D's OpenGL camera, turned into the x-right, y-down, z-forward camera that
//! FreiHAND, DexYCB, HaMeR and OpenPose use.

mod detect;
mod dexycb;
mod error;
mod fill;
mod folder;
mod format;
mod freihand;
mod hamer;
mod ho3d;
mod interhand;
mod joints;
mod json;
mod mediapipe;
pub mod npy;
pub mod npz;
mod openpose;
mod phrit;
pub mod pickle;
pub mod plausible;
mod recording;
mod units;
mod write;

use std::path::Path;

pub use detect::detect;
pub use error::FormatError;
pub use fill::fill_gaps;
pub use folder::MAX_FOLDER_FILES;
pub(crate) use folder::candidates as folder_files;
pub use folder::detect_path;
pub use format::{Format, FormatInfo, markdown_table};
pub use joints::JointOrder;
pub use mediapipe::Labels as MediapipeLabels;
pub use recording::{ImageSpace, ImageTrack, Recording, Track, mean_rate};
pub use units::{guess as guess_units, hand_size};
pub use write::write;

use crate::hand::Hand;
use crate::pose_file::Units;

/// Largest single file read (a sequence; per-frame files in a folder are held to
/// [`crate::pose_file::MAX_POSE_FILE_BYTES`], and a folder to this in all).
pub const MAX_RECORDING_BYTES: u64 = 256 << 20;

/// How to read a keypoint file.
#[derive(Clone, Debug, PartialEq)]
pub struct ReadOptions {
    /// The format; `None` detects it from the content.
    pub format: Option<Format>,
    /// Units for formats that do not fix them (OpenPose); `None` guesses from the hand size.
    pub units: Option<Units>,
    /// The side for files that do not say; for files with both hands, keeps only this one.
    pub hand: Option<Hand>,
    /// MediaPipe: the image was mirrored (selfie) before detection. Default `false`: the
    /// Tasks API's labels are then the subject's own.
    pub mirrored_image: bool,
    /// Joints with a lower confidence count as missing (zero confidence always does).
    pub min_confidence: f32,
    /// Fill missing joints by interpolating in time (default `true`).
    pub fill_gaps: bool,
    /// Which part of a multi-part file: InterHand2.6M's capture id, OpenPose's person index.
    pub select: Option<String>,
    /// Image size in pixels `(width, height)`, to turn normalised image keypoints to pixels.
    pub image_size: Option<(u32, u32)>,
    /// MediaPipe: how the file's handedness labels are meant; `None`: by its API (the Tasks
    /// API's are the subject's, the legacy Solutions API's are a mirrored view's).
    pub mediapipe_labels: Option<mediapipe::Labels>,
    /// Refuse a hand whose skeleton does not look like a hand ([`plausible::problems`])
    /// instead of reading it with a note.
    pub strict: bool,
}

impl Default for ReadOptions {
    fn default() -> Self {
        ReadOptions {
            format: None,
            units: None,
            hand: None,
            mirrored_image: false,
            min_confidence: 0.0,
            fill_gaps: true,
            select: None,
            image_size: None,
            mediapipe_labels: None,
            strict: false,
        }
    }
}

/// A file's bytes, its name for errors, and its path when on disk (for sibling files).
pub(crate) struct Input<'a> {
    name: &'a str,
    path: Option<&'a Path>,
    bytes: &'a [u8],
}

/// Reads a keypoint file, or a folder of per-frame files, into a [`Recording`].
pub fn read(path: &Path, opts: &ReadOptions) -> Result<Recording, FormatError> {
    let name = path.display().to_string();
    let io = |source| FormatError::File(crate::files::FileError::io(name.clone(), source));
    let meta = std::fs::metadata(path).map_err(io)?;
    let rec = if meta.is_dir() {
        folder::read(path, &name, opts)?
    } else {
        let bytes = read_bounded(path, &name, meta.len())?;
        let input = Input {
            name: &name,
            path: Some(path),
            bytes: &bytes,
        };
        let format = resolve(&input, opts)?;
        parse_raw(&input, format, opts)?
    };
    fill::finish(rec, opts, &name)
}

/// The bytes of file `path` (`len` long, by its metadata), refused above
/// [`MAX_RECORDING_BYTES`] before anything is read.
pub(crate) fn read_bounded(path: &Path, name: &str, len: u64) -> Result<Vec<u8>, FormatError> {
    if len > MAX_RECORDING_BYTES {
        return Err(FormatError::TooLarge {
            path: name.to_string(),
            len,
            limit: MAX_RECORDING_BYTES,
        });
    }
    std::fs::read(path)
        .map_err(|source| FormatError::File(crate::files::FileError::io(name.to_string(), source)))
}

/// Reads keypoints from bytes (no sibling files are consulted); `name` labels errors and
/// breaks detection ties.
pub fn read_bytes(bytes: &[u8], name: &str, opts: &ReadOptions) -> Result<Recording, FormatError> {
    if bytes.len() as u64 > MAX_RECORDING_BYTES {
        return Err(FormatError::TooLarge {
            path: name.into(),
            len: bytes.len() as u64,
            limit: MAX_RECORDING_BYTES,
        });
    }
    let input = Input {
        name,
        path: None,
        bytes,
    };
    let format = resolve(&input, opts)?;
    let rec = parse_raw(&input, format, opts)?;
    fill::finish(rec, opts, name)
}

fn resolve(input: &Input, opts: &ReadOptions) -> Result<Format, FormatError> {
    opts.format
        .or_else(|| detect(Path::new(input.name), input.bytes))
        .ok_or_else(|| FormatError::Unrecognised {
            path: input.name.to_string(),
            known: Format::names(),
        })
}

/// Parses one file as `format`, before thresholds and gap filling.
pub(crate) fn parse_raw(
    input: &Input,
    format: Format,
    opts: &ReadOptions,
) -> Result<Recording, FormatError> {
    let mut rec = match format {
        Format::Phrit => phrit::parse(input, opts)?,
        Format::Mediapipe => mediapipe::parse(input, opts)?,
        Format::Openpose => openpose::parse(input, opts)?,
        Format::Freihand => freihand::parse(input, opts)?,
        Format::Ho3d | Format::Hamer => pickled(input, format, opts)?,
        Format::Interhand => interhand::parse(input, opts)?,
        Format::Dexycb => dexycb::parse(input, opts)?,
    };
    if opts.units.is_some() && format != Format::Openpose {
        rec.notes
            .push(format!("--units ignored: {format} files fix their units"));
    }
    Ok(rec)
}

/// HO-3D and HaMeR: a pickle, an object `.npy` holding a pickled dict, or (HaMeR) an `.npz`
/// or plain `.npy` array.
fn pickled(input: &Input, format: Format, opts: &ReadOptions) -> Result<Recording, FormatError> {
    let bad = |e: String| error::invalid(input.name, e);
    if format == Format::Hamer && npz::is_zip(input.bytes) {
        let z = npz::parse(input.bytes, MAX_RECORDING_BYTES).map_err(bad)?;
        return hamer::from_arrays(&|k| z.get(k).cloned(), input, opts);
    }
    let pickle_bytes = if input.bytes.starts_with(b"\x93NUMPY") {
        match npy::parse(input.bytes).map_err(bad)? {
            npy::Npy::Object(p) => p,
            npy::Npy::Array(a) if format == Format::Hamer => {
                return hamer::from_arrays(&|k| (k == hamer::KEY).then(|| a.clone()), input, opts);
            }
            npy::Npy::Array(_) => return Err(bad("a plain array, not a saved dict".into())),
        }
    } else {
        input.bytes.to_vec()
    };
    let p = pickle::Pickle::parse(&pickle_bytes)
        .map_err(|e| bad(format!("not a readable pickle: {e}")))?;
    match format {
        Format::Ho3d => ho3d::parse_pickle(&p, input.name, opts),
        _ => hamer::from_arrays(
            &|k| p.get(p.root(), k).and_then(|id| p.array(id)),
            input,
            opts,
        ),
    }
}

/// One pose out of a keypoint file in any format, for tools that hold one hand: the first
/// frame of `hand`'s track (or of the only track, or of the right hand of a two-hand file).
#[derive(Clone, Debug, PartialEq)]
pub struct FirstPose {
    /// The pose, with the side its track says.
    pub pose: crate::pose_file::PoseFile,
    /// Frames in the file.
    pub frames: usize,
    /// Hands in the file.
    pub hands: usize,
    /// What the reader assumed ([`Recording::notes`]).
    pub notes: Vec<String>,
}

/// Reads the first pose of a keypoint file in any format (see [`FirstPose`]); `hand` is the
/// side for files that do not say, and picks the hand of a two-hand file.
pub fn read_first_pose(path: &Path, hand: Option<Hand>) -> Result<FirstPose, FormatError> {
    let opts = ReadOptions {
        hand,
        ..ReadOptions::default()
    };
    let rec = read(path, &opts)?;
    let want = hand.unwrap_or(Hand::Right);
    let track = rec
        .track(want)
        .or_else(|| rec.hands.first())
        .filter(|t| !t.frames.is_empty())
        .ok_or_else(|| error::invalid(&path.display().to_string(), "the file holds no hand"))?;
    Ok(FirstPose {
        pose: crate::pose_file::PoseFile {
            keypoints: track.frames[0],
            hand: Some(track.hand),
        },
        frames: track.frames.len(),
        hands: rec.hands.len(),
        notes: rec.notes.clone(),
    })
}

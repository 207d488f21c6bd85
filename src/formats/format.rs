//! The formats phrit reads, and what each one fixes (layout, joint order, units, axes,
//! handedness), as data: `phrit formats` lists it and `docs/formats-import.md` is made from it.

/// A keypoint file format.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Format {
    /// phrit's own pose file, sequence JSON, JSON Lines, `.npy` and `.npz`.
    Phrit,
    /// MediaPipe Hand Landmarker results saved as JSON.
    Mediapipe,
    /// OpenPose `--write_json` output (hand keypoints).
    Openpose,
    /// FreiHAND `*_xyz.json`.
    Freihand,
    /// HO-3D / H2O-3D annotation pickles (`meta/*.pkl`).
    Ho3d,
    /// InterHand2.6M `*_joint_3d.json`.
    Interhand,
    /// DexYCB label files (`labels_*.npz`).
    Dexycb,
    /// HaMeR / 4D-Humans predictions saved as `.npz` or `.npy`.
    Hamer,
}

/// What a format fixes, for listings and the docs table.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FormatInfo {
    /// The name used on the command line (`--format`, `--to`).
    pub name: &'static str,
    /// Its full title.
    pub title: &'static str,
    /// The file layout.
    pub layout: &'static str,
    /// The joint order.
    pub order: &'static str,
    /// The length units.
    pub units: &'static str,
    /// The axes, and how phrit reads them.
    pub axes: &'static str,
    /// Where the hand's side comes from.
    pub handedness: &'static str,
    /// The variants phrit reads.
    pub variants: &'static str,
    /// True when `phrit convert --to NAME` can write it.
    pub writable: bool,
}

const INFO: [FormatInfo; 8] = [
    FormatInfo {
        name: "phrit",
        title: "phrit pose / sequence",
        layout: "JSON `{order, units, hand, keypoints}` (one frame) or `{order, units, hand, fps, frames: [{t, keypoints, confidence}]}`; two hands as `hands: {right: [...], left: [...]}`; `.jsonl` one pose per line; `.npy` T×21×3; `.npz` `keypoints` T×21×3, `confidence` T×21, `fps`",
        order: "`order`: mediapipe (default), biomech or mano",
        units: "`units`: m (default), cm or mm; `.npy`/`.npz`: m",
        axes: "as written (right-handed)",
        handedness: "`hand` key; else `--hand`, else right",
        variants: "pose JSON, bare 21×3 array, sequence JSON (one or two hands), JSON Lines, .npy (float32/64), .npz (stored or deflated)",
        writable: true,
    },
    FormatInfo {
        name: "mediapipe",
        title: "MediaPipe Hand Landmarker",
        layout: "JSON result object, or a list of them (one per frame, optional `timestampMs`); MediaPipe's protobuf text result",
        order: "mediapipe",
        units: "world landmarks: m; image landmarks: normalised [0, 1] (pixels with `--image-size`)",
        axes: "world: origin at the hand's centre, x right, y down, z away from the camera",
        handedness: "label per hand: the subject's side for an unmirrored image (Tasks API); `--mirrored-image` for selfie input inverts labels and x; legacy `multi_handedness` assumes a mirrored image",
        variants: "JavaScript (`landmarks`, `worldLandmarks`, `handedness`/`handednesses`), Python dicts (`hand_landmarks`, `hand_world_landmarks`, `handedness`), legacy Solutions (`multi_hand_*`), protobuf text `LandmarksDetectionResult` (`classifications`, `landmarks`, `world_landmarks`, as MediaPipe's tests hold them: read in `cargo test` from two of them, `tests/data/formats`)",
        writable: true,
    },
    FormatInfo {
        name: "openpose",
        title: "OpenPose",
        layout: "JSON `people[]` with `hand_{left,right}_keypoints_3d` (x y z c flat), one file per frame; a folder of `*_keypoints.json` is a sequence (sorted by frame number)",
        order: "mediapipe (OpenPose's hand is the same order)",
        units: "not fixed (the calibration's, usually mm): `--units`, else guessed from hand size",
        axes: "the camera whose extrinsic matrix is the identity (x right, y down, z forward)",
        handedness: "the key (`hand_left_*`/`hand_right_*`)",
        variants: "3D keypoints (2D kept as image pixels; a 2D-only file, as OpenPose writes without `--3d`, is refused here and read by `fit --keypoints2d`, and a folder of them lifted to a clip by `phrit track FOLDER --camera K.json`: both tried in `cargo test` on a real nine-frame output, `tests/data/formats`); first person with hands, or `--select N`",
        writable: true,
    },
    FormatInfo {
        name: "freihand",
        title: "FreiHAND",
        layout: "`*_xyz.json`: N×21×3 (one frame per image); a sibling `*_K.json` gives image pixels",
        order: "mediapipe",
        units: "m",
        axes: "camera (x right, y down, z forward)",
        handedness: "right hands only (`--hand` overrides)",
        variants: "training and evaluation xyz files",
        writable: false,
    },
    FormatInfo {
        name: "ho3d",
        title: "HO-3D / H2O-3D",
        layout: "`meta/*.pkl` dict (one frame); a folder of them is a sequence",
        order: "mano (MANO joints, tips appended thumb..pinky)",
        units: "m",
        axes: "OpenGL camera (y up, hand along −z), read as camera x right, y down, z forward (y, z negated)",
        handedness: "HO-3D: right, or the `side` the file states (\"left\" / \"right\", as some exporters write it); H2O-3D: `rightHandJoints3D`/`leftHandJoints3D`",
        variants: "Python 2 and 3 pickles (protocols 0-5) of numpy 1 or 2 arrays; `camMat` gives image pixels",
        writable: false,
    },
    FormatInfo {
        name: "interhand",
        title: "InterHand2.6M",
        layout: "`*_joint_3d.json`: {capture: {frame: {world_coord: 42×3, joint_valid, hand_type}}}",
        order: "interhand (right 0-20, left 21-41; per hand tip-first, wrist last)",
        units: "mm",
        axes: "the capture's world coordinates",
        handedness: "joint index (0-20 right, 21-41 left); `hand_type` marks an absent hand",
        variants: "v1.0 (`world_coord`, `joint_valid` as numbers or booleans, as the released files hold them: read in `cargo test` from a real file, `tests/data/formats`) and the first release (J×3 lists); one capture per recording (`--select ID`)",
        writable: true,
    },
    FormatInfo {
        name: "dexycb",
        title: "DexYCB",
        layout: "`labels_*.npz` with `joint_3d` 1×21×3 (`joint_2d` kept as image pixels); a folder is a sequence",
        order: "mediapipe",
        units: "m",
        axes: "camera (x right, y down, z forward)",
        handedness: "`mano_sides` in the sequence's `meta.yml`, else `--hand`, else right",
        variants: "label files (a real one with its `meta.yml` is read in `cargo test`, `tests/data/formats`); all −1 marks a frame without a hand",
        writable: false,
    },
    FormatInfo {
        name: "hamer",
        title: "HaMeR / 4D-Humans",
        layout: "`.npz`/`.npy` (a saved dict) with `pred_keypoints_3d` N×21×3, optional `pred_cam_t_full` N×3, or the crops' `pred_cam_t` N×3 with HaMeR's batch fields `box_center` N×2, `box_size` N, `img_size` N×2 (in the file or in `STEM_batch.npz` beside it), and `is_right` N (or the batch's `right`)",
        order: "mediapipe (HaMeR's OpenPose order)",
        units: "m",
        axes: "the camera of HaMeR's demo (x right, y down, z forward; focal length 5000/256 × the image's longer side, principal point at the image's centre) once `pred_cam_t_full` is added, which phrit computes from `pred_cam_t` and the boxes as the demo does; with `pred_cam_t` alone, each hand in its own crop's camera (said in a note: not the image's)",
        handedness: "`is_right` or the batch's `right` (left rows are predicted mirrored: x negated back); else `--hand`",
        variants: "rows of one side in order form its track; one left and one right row make one two-hand frame; a demo's `X_out.npz` with its `X_batch.npz` (a real pair is read in `cargo test`, `tests/data/formats`: its hands land on the demo's own meshes within 0.01 mm)",
        writable: false,
    },
];

impl Format {
    /// Every format, in the order of the docs table.
    pub const ALL: [Format; 8] = [
        Format::Phrit,
        Format::Mediapipe,
        Format::Openpose,
        Format::Freihand,
        Format::Ho3d,
        Format::Interhand,
        Format::Dexycb,
        Format::Hamer,
    ];

    /// The facts about this format.
    pub fn info(self) -> &'static FormatInfo {
        &INFO[self as usize]
    }

    /// The command-line name.
    pub fn name(self) -> &'static str {
        self.info().name
    }

    /// The formats `phrit convert --to` can write.
    pub fn writable() -> impl Iterator<Item = Format> {
        Format::ALL.into_iter().filter(|f| f.info().writable)
    }

    /// All names, comma-separated (for messages).
    pub fn names() -> String {
        Format::ALL.map(Format::name).join(", ")
    }
}

impl std::fmt::Display for Format {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Format {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let s = s.to_ascii_lowercase();
        Format::ALL
            .into_iter()
            .find(|f| f.name() == s)
            .ok_or_else(|| format!("unknown format {s:?} (expected one of {})", Format::names()))
    }
}

/// The docs table: one Markdown row per format.
pub fn markdown_table() -> String {
    let mut out = String::from(
        "| format | file layout | joint order | units | axes | handedness | variants read | writes |\n\
         | --- | --- | --- | --- | --- | --- | --- | --- |\n",
    );
    for f in Format::ALL {
        let i = f.info();
        out += &format!(
            "| **{}** ({}) | {} | {} | {} | {} | {} | {} | {} |\n",
            i.name,
            i.title,
            i.layout,
            i.order,
            i.units,
            i.axes,
            i.handedness,
            i.variants,
            if i.writable { "yes" } else { "no" }
        );
    }
    out
}

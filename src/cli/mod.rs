//! Command-line interface definitions and dispatch.

mod animate;
mod commands;
mod common;
mod convert;
mod data;
mod depth;
mod fit;
mod fit2d;
mod render;
mod sequence;

#[cfg(test)]
mod doc_commands;

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};
use phrit::Hand;
use phrit::formats::Format;
use phrit::pose_file::Units;
use phrit::skeleton::KeypointOrder;

pub use commands::run;

/// What `--model` means, said once for every command that takes it.
const MODEL_HELP: &str = "MODEL: every --model takes a model folder written by `phrit train`, or \
`bundled`. Left out, a command uses the bundled model (`phrit data render` then draws only the LBS \
panels).";

/// PHRIT: a parametric hand model with an implicit template.
#[derive(Debug, Parser)]
#[command(name = "phrit", version, about, long_about = None, after_help = MODEL_HELP)]
pub struct Cli {
    /// What to do (no command: open the studio).
    #[command(subcommand)]
    pub command: Option<Command>,
}

/// How `--keypoints` files are read: any format `phrit formats` lists, detected from the
/// content unless `--format` says; `--frame` picks one frame of a sequence.
#[derive(Debug, Args, Clone, Default)]
pub struct KeypointArgs {
    #[command(flatten)]
    pub read: ReadArgs,
    /// Which frame of a sequence to use (default: the first).
    #[arg(long, value_name = "N")]
    pub frame: Option<usize>,
}

/// How a keypoint file in any format is read.
#[derive(Debug, Args, Clone, Default)]
pub struct ReadArgs {
    /// The keypoint file's format (default: detected from its content; see `phrit formats`).
    #[arg(long, value_name = "NAME")]
    pub format: Option<Format>,
    /// Units of the keypoints, for formats that do not fix them (OpenPose 3D); default:
    /// guessed from the hand's size, with a note saying so.
    #[arg(long, value_name = "m|cm|mm", value_parser = parse_units)]
    pub units: Option<Units>,
    /// MediaPipe: the image was mirrored (selfie view) before detection, so its handedness
    /// labels are swapped.
    #[arg(long)]
    pub mirrored_image: bool,
    /// Joints with a lower confidence count as missing and are filled in time (sequences) or
    /// refused (single frames).
    #[arg(long, value_name = "C", default_value_t = 0.0)]
    pub min_confidence: f32,
    /// Which part of a file with several: an InterHand2.6M capture id, an OpenPose person
    /// index.
    #[arg(long, value_name = "ID")]
    pub select: Option<String>,
}

/// How a clip is cleaned up before use: outliers refilled, one skeleton per clip, then a
/// smoother in joint-rotation space (see docs/motion.md).
#[derive(Debug, Args, Clone)]
pub struct SmoothArgs {
    /// The smoother: none, the online One-Euro filter or the offline zero-lag one.
    #[arg(long, default_value = "offline", value_parser = ["none", "one-euro", "offline"])]
    pub smooth: String,
    /// One-Euro: cutoff frequency at rest (Hz).
    #[arg(long, default_value_t = 2.0, value_name = "HZ")]
    pub min_cutoff: f32,
    /// One-Euro: how fast the cutoff rises with speed.
    #[arg(long, default_value_t = 1.0)]
    pub beta: f32,
    /// Offline: standard deviation of the smoother's Gaussian weights (seconds).
    #[arg(long, default_value_t = 0.2, value_name = "SECONDS")]
    pub sigma: f32,
    /// Keep outlier keypoints (no rejection against the temporal median).
    #[arg(long)]
    pub keep_outliers: bool,
}

/// Options of `phrit animate`.
#[derive(Debug, Args)]
pub struct AnimateArgs {
    /// The clip: a keypoint sequence in any format `phrit formats` lists.
    #[arg(long, value_name = "SEQ")]
    pub sequence: PathBuf,
    /// Output: .glb or .gltf (skinned, or morph targets with --mode morph), .bvh, or .pc2
    /// (with an .obj of the first frame beside it).
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// glTF only: `skin` animates the 16-part skeleton (small, editable); `morph` stores
    /// PHRIT's exact surface of every frame as morph targets.
    #[arg(long, default_value = "skin", value_parser = ["skin", "morph"])]
    pub mode: String,
    /// Frame rate (default: the file's, else 30); replaces the file's timestamps.
    #[arg(long, value_name = "N")]
    pub fps: Option<f32>,
    /// The hand: picks one from a two-hand file (without it, both are animated: one skinned
    /// glTF with both hands, or for morph, BVH and PC2 one file per hand, `NAME-right.EXT` and
    /// `NAME-left.EXT`), or overrides the side a one-hand file declares.
    #[arg(long, value_name = "left|right")]
    pub hand: Option<Hand>,
    /// Use the LBS baseline instead of the PHRIT model.
    #[arg(long)]
    pub lbs: bool,
    /// The model: a `phrit train` folder or `bundled` (the default; see `phrit --help`).
    #[arg(long, value_name = "MODEL_DIR", conflicts_with = "lbs")]
    pub model: Option<PathBuf>,
    /// The shape code of training identity N (default: the mean code), for every frame.
    #[arg(long, value_name = "N", conflicts_with = "lbs")]
    pub identity: Option<usize>,
    /// A shape code from a JSON array of floats, for every frame.
    #[arg(long, value_name = "FILE", conflicts_with_all = ["identity", "lbs"])]
    pub shape_code: Option<PathBuf>,
    /// Marching-cubes resolution of the canonical mesh.
    #[arg(long, default_value_t = phrit::engine::DEFAULT_RESOLUTION, value_name = "R")]
    pub resolution: usize,
    /// Deform the template mesh itself (fewer vertices: small morph and PC2 files).
    #[arg(long, conflicts_with_all = ["lbs", "resolution"])]
    pub template_resolution: bool,
    /// Print a JSON summary (frames, fps, files, bytes, seconds).
    #[arg(long)]
    pub json: bool,
    #[command(flatten)]
    pub smooth: SmoothArgs,
    #[command(flatten)]
    pub template: TemplateArgs,
    #[command(flatten)]
    pub read: ReadArgs,
}

/// `m`, `cm` or `mm`.
fn parse_units(s: &str) -> Result<Units, String> {
    match s {
        "m" => Ok(Units::M),
        "cm" => Ok(Units::Cm),
        "mm" => Ok(Units::Mm),
        _ => Err(format!("unknown units {s:?} (expected m, cm or mm)")),
    }
}

/// What `phrit convert --to` writes: keypoints in a format, or joint angles as CSV.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ConvertTo {
    /// Keypoints, in one of the writable formats.
    Keypoints(Format),
    /// Per frame, hand and joint: flexion, abduction and the quaternion (`phrit skeleton
    /// --angles`'s convention), one row each.
    AnglesCsv,
}

impl std::str::FromStr for ConvertTo {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "angles-csv" => Ok(ConvertTo::AnglesCsv),
            _ => s.parse().map(ConvertTo::Keypoints),
        }
    }
}

/// Options shared by commands that use a template.
#[derive(Debug, Args, Clone)]
pub struct TemplateArgs {
    /// A skinned glTF/GLB hand to use instead of the bundled WebXR template (WebXR- or
    /// MANO-style joint names).
    #[arg(long, value_name = "FILE")]
    pub template: Option<PathBuf>,
    /// Which hand the --template file holds (default: from its joint names, else right).
    #[arg(long, value_name = "left|right")]
    pub template_hand: Option<Hand>,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Open PHRIT Studio, the desktop viewer and editor (also: `phrit` with no command).
    Studio(StudioArgs),
    /// Write the template's rest keypoints as a pose file.
    Template {
        /// Output pose file (.json).
        #[arg(long, value_name = "FILE")]
        out: PathBuf,
        /// Hand to write (left is the mirror image).
        #[arg(long, default_value = "right", value_name = "left|right")]
        hand: Hand,
        /// Keypoint order of the file.
        #[arg(
            long,
            default_value = "mediapipe",
            value_name = "mediapipe|biomech|mano"
        )]
        order: KeypointOrder,
        /// Units of the file.
        #[arg(long, default_value = "m", value_parser = ["m", "cm", "mm"])]
        units: String,
        /// Write a named preset pose instead of the rest pose (see `phrit presets`).
        #[arg(long, value_name = "NAME")]
        preset: Option<String>,
        #[command(flatten)]
        template: TemplateArgs,
    },
    /// Print the skeleton's part LCS, local poses θ and bone lengths as JSON.
    Skeleton {
        /// Input keypoints: a pose file, or any format `phrit formats` lists.
        #[arg(long, value_name = "FILE")]
        keypoints: PathBuf,
        /// The hand: picks one from a two-hand file, or overrides the side a file declares.
        #[arg(long, value_name = "left|right")]
        hand: Option<Hand>,
        /// Also write the JSON to this file.
        #[arg(long, value_name = "FILE")]
        out: Option<PathBuf>,
        /// Add, per joint, flexion and abduction in the parent frame and the rotation as a
        /// quaternion (for retargeting; the convention is in the output).
        #[arg(long)]
        angles: bool,
        #[command(flatten)]
        input: KeypointArgs,
    },
    /// Pose the hand and write the mesh (.glb, .gltf or .obj).
    Pose {
        /// Input keypoints: a pose file, or any format `phrit formats` lists (or use --preset).
        #[arg(long, value_name = "FILE", required_unless_present = "preset")]
        keypoints: Option<PathBuf>,
        /// A named preset pose on the template's skeleton instead of a pose file.
        #[arg(long, value_name = "NAME", conflicts_with = "keypoints")]
        preset: Option<String>,
        /// Output mesh: .glb, .gltf or .obj (with .mtl).
        #[arg(long, value_name = "FILE")]
        out: PathBuf,
        /// The hand: picks one from a two-hand file, or overrides the side a file declares.
        #[arg(long, value_name = "left|right")]
        hand: Option<Hand>,
        /// Use the LBS baseline instead of the PHRIT model.
        #[arg(long)]
        lbs: bool,
        /// The model: a `phrit train` folder or `bundled` (the default; see `phrit --help`).
        #[arg(long, value_name = "MODEL_DIR", conflicts_with = "lbs")]
        model: Option<PathBuf>,
        /// The shape code of training identity N (default: the mean code).
        #[arg(long, value_name = "N", conflicts_with = "lbs")]
        identity: Option<usize>,
        /// A shape code from a JSON array of floats.
        #[arg(
            long,
            value_name = "FILE",
            conflicts_with_all = ["identity", "lbs"]
        )]
        shape_code: Option<PathBuf>,
        /// Marching-cubes resolution of the canonical mesh (extracted once, then cached).
        #[arg(long, default_value_t = phrit::engine::DEFAULT_RESOLUTION, value_name = "R")]
        resolution: usize,
        /// Deform the template mesh itself instead of RefNet's surface (the paper's "Ours-low").
        #[arg(long, conflicts_with_all = ["lbs", "resolution"])]
        template_resolution: bool,
        /// Run the DeformNets on the GPU (wgpu compute); falls back to the CPU engine, with a
        /// warning, when no adapter is found.
        #[arg(long, conflicts_with = "lbs")]
        gpu: bool,
        /// Write a skinned glTF with the 16-part skeleton (joints, inverse bind matrices,
        /// weights).
        #[arg(long)]
        skinned: bool,
        /// Base-colour texture (PNG or JPEG) to embed or copy.
        #[arg(long, value_name = "FILE")]
        texture: Option<PathBuf>,
        #[command(flatten)]
        template: TemplateArgs,
        #[command(flatten)]
        input: KeypointArgs,
    },
    /// Render a pose or a clip as the studio's viewport shows it, offscreen: a PNG, a folder of
    /// PNG frames, an animated GIF or an MP4 (through ffmpeg).
    Render(render::RenderArgs),
    /// List the named preset poses.
    Presets,
    /// List the keypoint file formats phrit reads (and writes), with their joint orders,
    /// units, axes and handedness rules.
    Formats {
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Read a keypoint file in any format and write it as phrit's own pose or sequence file
    /// (or as MediaPipe, OpenPose or InterHand2.6M), to see exactly what was read.
    Convert {
        /// Input keypoints (a file, or a folder of per-frame files).
        #[arg(value_name = "IN")]
        input: PathBuf,
        /// Output file (.json; .npy/.npz for phrit arrays; an OpenPose sequence is a folder).
        #[arg(long, value_name = "FILE")]
        out: PathBuf,
        /// Output: keypoints in a format, or `angles-csv` (joint angles per frame).
        #[arg(
            long,
            default_value = "phrit",
            value_name = "phrit|mediapipe|openpose|interhand|angles-csv"
        )]
        to: ConvertTo,
        /// Keep only this hand (of a two-hand file), or the side for files that do not say.
        #[arg(long, value_name = "left|right")]
        hand: Option<Hand>,
        #[command(flatten)]
        read: KeypointArgs,
    },
    /// Train a PHRIT model on a dataset (resumable).
    Train(TrainArgs),
    /// Evaluate a model and the LBS baseline on held-out scans (IoU, Chamfer-L1, normal
    /// consistency, V2V and V2S both ways), skeleton-only and with γ fitted per identity.
    Eval {
        /// The model: a `phrit train` folder or `bundled` (the default; see `phrit --help`).
        #[arg(long, value_name = "MODEL_DIR")]
        model: Option<PathBuf>,
        /// Dataset folder.
        #[arg(long, value_name = "DIR")]
        data: PathBuf,
        /// Which split to score (its non-neutral scans).
        #[arg(long, default_value = "test", value_name = "train|test")]
        split: String,
        /// Marching-cubes resolution of the canonical mesh.
        #[arg(long, default_value_t = 128)]
        resolution: usize,
        /// Adam steps fitting γ on each identity's neutral scan.
        #[arg(long, default_value_t = 100)]
        fit_steps: usize,
        /// Score at most this many scans (evenly spread).
        #[arg(long)]
        max_scans: Option<usize>,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Fit the hand to a point cloud or scan (PLY points or mesh, OBJ mesh), a depth image, or
    /// 2D keypoints in a photo with its camera, and write the fitted mesh, its pose file and
    /// shape code.
    Fit(FitArgs),
    /// Fit 2D keypoints of synthetic photos (known camera, pixel noise) and score the 3D hands
    /// recovered: PA-MPJPE, root-relative error, reprojection, depth (docs/fitting.md).
    EvalFit2d {
        /// Number of synthetic views.
        #[arg(long, default_value_t = 40, value_name = "N")]
        views: usize,
        /// Pixel noise added to each keypoint coordinate (standard deviation, px).
        #[arg(long, default_value_t = 2.0, value_name = "PX")]
        noise_px: f32,
        /// Random seed of the views.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Print the report as JSON (with every view's scores).
        #[arg(long)]
        json: bool,
    },
    /// Fit PHRIT and the LBS template to depth images rendered from held-out synthetic scans
    /// and score both on the visible surface and the keypoints (docs/fitting.md).
    EvalFitDepth {
        /// Number of held-out scans rendered (evenly spread over the test split).
        #[arg(long, default_value_t = 24, value_name = "N")]
        scans: usize,
        /// Depth noise at 0.5 m (standard deviation, mm; it grows with the depth squared).
        #[arg(long, default_value_t = 1.0, value_name = "MM")]
        noise_mm: f32,
        /// Random seed of the placements and the noise.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// The model: a `phrit train` folder or `bundled` (the default; see `phrit --help`).
        #[arg(long, value_name = "MODEL_DIR")]
        model: Option<PathBuf>,
        /// Gradient steps per fit.
        #[arg(long, default_value_t = 150, value_name = "N")]
        iterations: usize,
        /// Canonical-mesh resolution the fit deforms.
        #[arg(long, default_value_t = phrit::engine::DRAG_RESOLUTION, value_name = "R")]
        fit_resolution: usize,
        /// Canonical-mesh resolution scored.
        #[arg(long, default_value_t = 128, value_name = "R")]
        resolution: usize,
        /// Also write each view's depth PNG, camera and true pose into this folder.
        #[arg(long, value_name = "DIR")]
        save: Option<PathBuf>,
        /// Print the report as JSON (with every view's scores).
        #[arg(long)]
        json: bool,
    },
    /// Fit PHRIT and the LBS template to held-out scans and score both (Table 3, docs/fitting.md).
    EvalFit {
        /// Dataset folder (`phrit data synth`); without it the default synthetic set's scans
        /// are generated on the fly (the same scans `phrit data synth` writes by default).
        #[arg(long, value_name = "DIR")]
        data: Option<PathBuf>,
        /// The model: a `phrit train` folder or `bundled` (the default; see `phrit --help`).
        #[arg(long, value_name = "MODEL_DIR")]
        model: Option<PathBuf>,
        /// Split to fit.
        #[arg(long, default_value = "test")]
        split: String,
        /// At most this many scans (evenly spread).
        #[arg(long, value_name = "N")]
        max_scans: Option<usize>,
        /// Only this scan (an id such as i36-p41, of any split; repeat for more, fitted in
        /// the order given): to look again at the worst scans of a run.
        #[arg(long = "scan", value_name = "ID", conflicts_with = "max_scans")]
        scans: Vec<String>,
        /// Gradient steps per fit.
        #[arg(long, default_value_t = 150, value_name = "N")]
        iterations: usize,
        /// Canonical-mesh resolution the fit deforms.
        #[arg(long, default_value_t = phrit::engine::DRAG_RESOLUTION, value_name = "R")]
        fit_resolution: usize,
        /// Canonical-mesh resolution scored.
        #[arg(long, default_value_t = 128, value_name = "R")]
        resolution: usize,
        /// Make each scan harder first: seen from one side only (a random camera 0.5 m away,
        /// given to the fit), 10 % outliers added, or 10 holes cut.
        #[arg(long, default_value = "full", value_parser = ["full", "partial", "outliers", "holes"])]
        cloud: String,
        /// Fraction of the worst-fitting scan points ignored at each step (as `phrit fit --trim`).
        #[arg(long, default_value_t = phrit::fit::FitOptions::default().trim, value_name = "F")]
        trim: f32,
        /// Also draw the first scan's cloud and its PHRIT fit side by side into this PNG.
        #[arg(long, value_name = "PNG")]
        figure: Option<PathBuf>,
        /// Start every fit from the scan's true keypoints (as `phrit fit --keypoints` from a
        /// perfect detector) instead of finding the hand's orientation, scale and pose.
        #[arg(long)]
        given_keypoints: bool,
        /// Print the report as JSON.
        #[arg(long)]
        json: bool,
    },
    /// Time the fast engine against the training framework and LBS (docs/performance.md).
    Bench {
        /// The model: a `phrit train` folder or `bundled` (the default; see `phrit --help`).
        #[arg(long, value_name = "MODEL_DIR")]
        model: Option<PathBuf>,
        /// Marching-cubes resolutions to report.
        #[arg(long, value_delimiter = ',', default_value = "64,128,256")]
        resolutions: Vec<usize>,
        /// Frames timed per measurement (the median is reported).
        #[arg(long, default_value_t = 20)]
        frames: usize,
        /// Frames of the animate measurement (a morph-target GLB at the default resolution);
        /// 0 skips it.
        #[arg(long, default_value_t = 1000, value_name = "N")]
        animate_frames: usize,
        /// Whole fits timed per kind in the fitting measurement (PHRIT and LBS without
        /// keypoints, PHRIT from keypoints, on a fixed synthetic scan); 0 skips it.
        #[arg(long, default_value_t = 1, value_name = "N")]
        fit_runs: usize,
        /// Print JSON (one object per resolution).
        #[arg(long)]
        json: bool,
        /// Also write the JSON here.
        #[arg(long, value_name = "FILE")]
        out: Option<PathBuf>,
    },
    /// Synthetic and real scan datasets.
    Data {
        /// What to do with data.
        #[command(subcommand)]
        command: DataCommand,
    },
    /// Animate a keypoint clip: a skinned or morph-target glTF, BVH, or a PC2 point cache (see
    /// docs/motion.md).
    Animate(AnimateArgs),
    /// Keypoint sequences: inspect, clean up (one skeleton per clip, smoothing), and the
    /// synthetic test clip (see docs/motion.md).
    Sequence {
        /// What to do with a sequence.
        #[command(subcommand)]
        command: SequenceCommand,
    },
}

/// Options of `phrit studio`.
#[derive(Debug, Args, Default)]
pub struct StudioArgs {
    /// A pose file to open.
    #[arg(long, value_name = "FILE")]
    pub keypoints: Option<PathBuf>,
    /// Start from a named preset pose.
    #[arg(long, value_name = "NAME")]
    pub preset: Option<String>,
    /// The model: a `phrit train` folder or `bundled` (the default; see `phrit --help`).
    #[arg(long, value_name = "MODEL_DIR")]
    pub model: Option<PathBuf>,
    /// Start with the LBS baseline.
    #[arg(long)]
    pub lbs: bool,
    /// Save a PNG screenshot of the window once the hand is shown.
    #[arg(long, value_name = "FILE")]
    pub screenshot: Option<PathBuf>,
    /// Close the window after writing --screenshot.
    #[arg(long, requires = "screenshot")]
    pub exit_after_screenshot: bool,
    /// Fit the hand to this scan (PLY/OBJ) at start-up, as File › Fit to scan… does.
    #[arg(long, value_name = "SCAN")]
    pub fit: Option<PathBuf>,
    /// The window's inner size in points, e.g. 1600x1000 (default 1280x800).
    #[arg(long, value_name = "WxH", value_parser = parse_size)]
    pub size: Option<(f32, f32)>,
    /// Neither restore nor write the autosaved session.
    #[arg(long)]
    pub no_autosave: bool,
    /// A keypoint sequence (any format `phrit formats` lists) to open as the clip on the
    /// timeline.
    #[arg(long, value_name = "SEQ")]
    pub sequence: Option<PathBuf>,
    /// Fit the hand to this photo (PNG/JPEG) at start-up, as File › Fit to photo… does: its
    /// 2D keypoints are --keypoints2d, its camera --camera (default: from the photo's size).
    #[arg(long, value_name = "PHOTO", requires = "keypoints2d", conflicts_with_all = ["fit", "fit_depth"])]
    pub fit_photo: Option<PathBuf>,
    /// The 2D keypoint file of --fit-photo.
    #[arg(long, value_name = "FILE", requires = "fit_photo")]
    pub keypoints2d: Option<PathBuf>,
    /// Fit the hand to this depth image (16-bit PNG or .npy) at start-up, as File › Fit to
    /// depth… does, with its camera --camera.
    #[arg(
        long,
        value_name = "DEPTH",
        requires = "camera",
        conflicts_with = "fit"
    )]
    pub fit_depth: Option<PathBuf>,
    /// The camera file of --fit-photo or --fit-depth.
    #[arg(long, value_name = "K.json")]
    pub camera: Option<PathBuf>,
}

/// Parses `X,Y,Z` (three finite numbers) for a point.
fn parse_point(s: &str) -> Result<glam::Vec3, String> {
    let v: Vec<f32> = s
        .split(',')
        .map(|c| c.trim().parse::<f32>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("{s:?}: expected X,Y,Z, e.g. 0,0,-0.5"))?;
    match v.as_slice() {
        [x, y, z] if v.iter().all(|c| c.is_finite()) => Ok(glam::Vec3::new(*x, *y, *z)),
        _ => Err(format!("{s:?}: expected three finite numbers X,Y,Z")),
    }
}

/// Parses `WxH` (64 to 16384 each) for `--size`.
fn parse_size(s: &str) -> Result<(f32, f32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("{s:?}: expected WIDTHxHEIGHT, e.g. 1280x800"))?;
    let side = |v: &str| -> Result<f32, String> {
        match v.trim().parse::<u32>() {
            Ok(n) if (64..=16384).contains(&n) => Ok(n as f32),
            _ => Err(format!(
                "{s:?}: each side must be a whole number from 64 to 16384"
            )),
        }
    };
    Ok((side(w)?, side(h)?))
}

/// Options of `phrit train`.
#[derive(Debug, Args)]
pub struct TrainArgs {
    /// Dataset folder (see `phrit data synth`).
    #[arg(long, value_name = "DIR")]
    pub data: PathBuf,
    /// Model folder: config, weights, optimiser state, loss log.
    #[arg(long, value_name = "MODEL_DIR")]
    pub out: PathBuf,
    /// Total optimisation steps (7,200 take about 2 hours on 2 cores).
    #[arg(long, default_value_t = 7_200)]
    pub steps: usize,
    /// Continue from the folder's last checkpoint.
    #[arg(long)]
    pub resume: bool,
    /// Steps between checkpoints.
    #[arg(long, default_value_t = 100)]
    pub checkpoint_every: usize,
    /// Ablation: drop E_norm (w_n = 0).
    #[arg(long)]
    pub no_norm_loss: bool,
    /// Ablation: a holistic DeformNet with the same total depth.
    #[arg(long)]
    pub no_skip: bool,
    /// Ablation E_mano+: the registration upsampled ×10 through barycentric coordinates,
    /// summed as in Eq. 2 (×10 the weight of E_mano).
    #[arg(long)]
    pub dense_mano: bool,
    /// E_mano+ averaged over its points instead (the weight of E_mano).
    #[arg(long, conflicts_with = "dense_mano")]
    pub dense_mano_mean: bool,
    /// Supervise E_mano with the template posed by LBS on each scan's keypoints (approximate,
    /// like the paper's MANO registrations) instead of the exact synthetic registrations.
    #[arg(long)]
    pub lbs_registration: bool,
}

/// The options of `phrit fit`.
#[derive(Debug, Args)]
pub struct FitArgs {
    /// The scan: a PLY point cloud (normals optional) or a PLY/OBJ mesh.
    #[arg(
        long,
        value_name = "FILE",
        required_unless_present_any = ["keypoints2d", "depth"],
        conflicts_with_all = ["keypoints2d", "depth"]
    )]
    pub points: Option<PathBuf>,
    /// With --points: the scan shows one side of the hand only, as seen from this point
    /// (x,y,z in the scan's units, e.g. a depth camera's centre): the unseen back goes free.
    #[arg(long, value_name = "X,Y,Z", requires = "points", value_parser = parse_point)]
    pub seen_from: Option<glam::Vec3>,
    /// Fit to a depth image instead: a 16-bit PNG (millimetres) or a .npy array (floats in
    /// metres, integers in millimetres); needs --camera. Only the side the camera sees is
    /// fitted.
    #[arg(long, value_name = "FILE", conflicts_with = "keypoints2d")]
    pub depth: Option<PathBuf>,
    /// With --depth: the hand's pixels (a PNG, the hand not black); without it, the nearest
    /// hand-sized blob.
    #[arg(long, value_name = "PNG", requires = "depth")]
    pub mask: Option<PathBuf>,
    /// With --depth: metres per stored depth unit (default 0.001 for integer images, 1 for
    /// float arrays).
    #[arg(long, value_name = "S", requires = "depth")]
    pub depth_scale: Option<f32>,
    /// Fit to a photo instead: its 2D keypoints in pixels (phrit's 2D JSON, OpenPose's
    /// hand_*_keypoints_2d, MediaPipe's image landmarks; see docs/formats.md).
    #[arg(long, value_name = "FILE")]
    pub keypoints2d: Option<PathBuf>,
    /// With --keypoints2d or --depth: the pinhole camera, {"fx", "fy", "cx", "cy", "width",
    /// "height"} (for a photo, by default: focal length = the image's longer side, a 53°
    /// field of view, principal point at the centre; a depth image needs its own).
    #[arg(long, value_name = "K.json")]
    pub camera: Option<PathBuf>,
    /// With --keypoints2d: the photo (PNG or JPEG), for its size and the overlay.
    #[arg(long, value_name = "IMAGE", requires = "keypoints2d")]
    pub image: Option<PathBuf>,
    /// With --image or --depth: write the fitted hand drawn over the photo (or the depth
    /// image) here (PNG).
    #[arg(long, value_name = "PNG")]
    pub overlay: Option<PathBuf>,
    /// Where the pose file goes (default: NAME.pose.json beside the mesh); with --keypoints2d
    /// it is in the camera's coordinates (x right, y down, z forward, metres).
    #[arg(long, value_name = "FILE")]
    pub pose_out: Option<PathBuf>,
    /// With --keypoints2d: 2D keypoints of lower confidence are not used (at least 8 must
    /// remain).
    #[arg(long, default_value_t = 0.3, value_name = "C")]
    pub min_confidence: f32,
    /// With --keypoints2d, MediaPipe results: the image was mirrored (selfie view) before
    /// detection, so its handedness labels are swapped.
    #[arg(long)]
    pub mirrored_image: bool,
    /// Output mesh (.glb, .gltf or .obj); the pose file and shape code are written beside
    /// it as NAME.pose.json and NAME.gamma.json.
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
    /// Initial keypoints (a pose file); without them the fit finds the hand's orientation
    /// and scale itself. With --keypoints2d: 3D keypoints of the hand in any frame
    /// (MediaPipe's world landmarks, a known skeleton), whose bone lengths and angles then
    /// bind the fit and give the depth.
    #[arg(long, value_name = "FILE")]
    pub keypoints: Option<PathBuf>,
    /// Which hand the scan shows (default right; with --keypoints2d, the file's).
    #[arg(long, value_name = "left|right")]
    pub hand: Option<Hand>,
    /// Fit the LBS template instead of PHRIT (the baseline).
    #[arg(long)]
    pub lbs: bool,
    /// The model: a `phrit train` folder or `bundled` (the default; see `phrit --help`).
    #[arg(long, value_name = "MODEL_DIR", conflicts_with = "lbs")]
    pub model: Option<PathBuf>,
    /// Units of the scan's coordinates.
    #[arg(long, default_value = "m", value_parser = ["m", "cm", "mm"])]
    pub units: String,
    /// Gradient steps of the main fit.
    #[arg(long, default_value_t = 150, value_name = "N")]
    pub iterations: usize,
    /// Stop after this many seconds, whatever the step.
    #[arg(long, default_value_t = 300.0, value_name = "S")]
    pub time_limit: f32,
    /// Fraction of the scan's worst-fitting points ignored at each step (outliers).
    #[arg(long, default_value_t = phrit::fit::FitOptions::default().trim, value_name = "F")]
    pub trim: f32,
    /// Canonical-mesh resolution the fit deforms (the output uses --resolution).
    #[arg(long, default_value_t = phrit::engine::DRAG_RESOLUTION, value_name = "R")]
    pub fit_resolution: usize,
    /// Canonical-mesh resolution of the written mesh.
    #[arg(long, default_value_t = phrit::engine::DEFAULT_RESOLUTION, value_name = "R")]
    pub resolution: usize,
    /// Write a skinned glTF.
    #[arg(long)]
    pub skinned: bool,
    /// Print the summary as JSON.
    #[arg(long)]
    pub json: bool,
}

/// The `data` subcommands.
#[derive(Debug, Subcommand)]
pub enum DataCommand {
    /// Generate a synthetic scan set.
    Synth {
        /// Output folder.
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// Number of identities (about 31:9 train:test).
        #[arg(long, default_value_t = 40)]
        identities: usize,
        /// Number of poses (neutral, ten named poses, then random ones).
        #[arg(long, default_value_t = 60)]
        poses: usize,
        /// Random seed; the same seed gives byte-identical output.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// Surface points per scan.
        #[arg(long, default_value_t = 100_000)]
        points: usize,
        /// Scanner noise along the normals, standard deviation in mm.
        #[arg(long, default_value_t = 0.0)]
        noise_mm: f32,
        /// Occlusion holes per scan.
        #[arg(long, default_value_t = 0)]
        holes: usize,
        /// Loop subdivision levels of the template (3: about 74k vertices).
        #[arg(long, default_value_t = 3)]
        levels: usize,
        /// Keep every scan in the hand's own frame instead of a random placement.
        #[arg(long)]
        no_placement: bool,
    },
    /// List the scans of a dataset.
    List {
        /// Dataset folder.
        dir: PathBuf,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// Export a scan's ground-truth mesh (and its keypoints) for a look.
    Show {
        /// Dataset folder.
        dir: PathBuf,
        /// Scan id (see `phrit data list`).
        scan: String,
        /// Output mesh (.glb, .gltf or .obj).
        #[arg(long, value_name = "FILE")]
        out: PathBuf,
        /// Also write the scan's keypoints as a pose file.
        #[arg(long, value_name = "FILE")]
        keypoints_out: Option<PathBuf>,
    },
    /// Write a scan's point cloud with normals and part labels as PLY.
    ExportScan {
        /// Dataset folder.
        dir: PathBuf,
        /// Scan id.
        scan: String,
        /// Output PLY.
        #[arg(long, value_name = "FILE")]
        out: PathBuf,
    },
    /// Report the dataset's accuracy floor: LBS error against the ground truth and the
    /// template's distance from the canonical ground truth.
    Stats {
        /// Dataset folder.
        #[arg(long, value_name = "DIR")]
        data: PathBuf,
        /// Print JSON.
        #[arg(long)]
        json: bool,
        /// Measure at most this many scans (evenly spread).
        #[arg(long)]
        max_scans: Option<usize>,
    },
    /// Render a scan's ground truth next to the LBS baseline and their difference (PNG); with
    /// `--model`, also the PHRIT reconstruction, its difference, the canonical mesh and the
    /// reconstruction textured through dense correspondence.
    Render {
        /// Dataset folder.
        dir: PathBuf,
        /// Scan id.
        scan: String,
        /// Output PNG.
        #[arg(long, value_name = "FILE")]
        out: PathBuf,
        /// Size of each panel in pixels.
        #[arg(long, default_value_t = 400)]
        size: u32,
        /// Add the PHRIT panels, from this model: a folder written by `phrit train`, or
        /// `bundled` (left out: LBS panels only; see MODEL in `phrit --help`).
        #[arg(long, value_name = "MODEL_DIR")]
        model: Option<PathBuf>,
        /// Texture for the textured panel (PNG/JPEG; a UV checker when absent).
        #[arg(long, value_name = "FILE")]
        texture: Option<PathBuf>,
        /// Marching-cubes resolution of the canonical mesh.
        #[arg(long, default_value_t = 128)]
        resolution: usize,
        /// Adam steps fitting γ on the identity's neutral scan (0: the mean code).
        #[arg(long, default_value_t = 30)]
        fit_steps: usize,
    },
}

/// `phrit sequence` subcommands.
#[derive(Debug, Subcommand)]
pub enum SequenceCommand {
    /// Print a sequence's frames, fps, filled keypoints, jitter and per-bone length spread.
    Info {
        /// The sequence: any format `phrit` reads (see docs/formats-import.md).
        seq: PathBuf,
        /// Print JSON.
        #[arg(long)]
        json: bool,
        /// Also report the mean keypoint error against this clip (same frames).
        #[arg(long, value_name = "CLEAN")]
        compare: Option<PathBuf>,
        /// Keep only this hand of a two-hand file.
        #[arg(long, value_name = "left|right")]
        hand: Option<Hand>,
    },
    /// Clean a sequence up: outliers refilled, one skeleton per clip, smoothing; writes a phrit
    /// sequence with the same frames and fps.
    Clean {
        /// The sequence: any format `phrit` reads.
        seq: PathBuf,
        /// Output sequence (.json, or .npz / .npy).
        #[arg(long, value_name = "OUT.json")]
        out: PathBuf,
        #[command(flatten)]
        smooth: SmoothArgs,
        /// Keep only this hand of a two-hand file.
        #[arg(long, value_name = "left|right")]
        hand: Option<Hand>,
    },
    /// Write the synthetic test clip: the template's right hand moving between presets at
    /// 30 fps, with detector-like noise.
    Demo {
        /// Output sequence (with noise).
        #[arg(long, value_name = "FILE")]
        out: PathBuf,
        /// Also write the clip without noise here.
        #[arg(long, value_name = "FILE")]
        clean_out: Option<PathBuf>,
        /// Number of frames.
        #[arg(long, default_value_t = 300)]
        frames: usize,
        /// Seed of the motion and the noise.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Gaussian noise on each coordinate: standard deviation in millimetres.
        #[arg(long, default_value_t = 3.0, value_name = "MM")]
        noise_mm: f32,
        /// Fraction of frames with one outlier keypoint.
        #[arg(long, default_value_t = 0.02, value_name = "FRACTION")]
        outliers: f32,
        /// Distance of an outlier keypoint from its place (millimetres).
        #[arg(long, default_value_t = 20.0, value_name = "MM")]
        outlier_mm: f32,
    },
}

//! The command line: the [`Cli`] parser, the [`Command`] enum (one variant per command,
//! wrapping that command's arguments) and the dispatch to each command's file, which holds
//! its arguments and its `run`. Flags several commands share are declared once in `args`.

mod animate;
mod args;
mod bench;
mod common;
mod convert;
mod data;
mod detect;
mod eval;
mod eval_fit;
mod eval_fit2d;
mod eval_fit_depth;
mod eval_photos;
mod fit;
mod fit2d;
mod fit_depth;
mod fit_photo;
mod formats;
mod personalise;
mod pose;
mod render;
mod render_out;
mod retarget;
mod sequence;
mod skeleton;
mod studio;
mod template;
mod track;
mod train;

#[cfg(test)]
mod doc_commands;

use anyhow::Result;
use clap::{Parser, Subcommand};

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

/// The subcommands.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Open PHRIT Studio, the desktop viewer and editor (also: `phrit` with no command).
    Studio(studio::StudioArgs),
    /// Write the template's rest keypoints as a pose file.
    Template(template::TemplateCommandArgs),
    /// Print the skeleton's part LCS, local poses θ and bone lengths as JSON.
    Skeleton(skeleton::SkeletonArgs),
    /// Pose the hand and write the mesh (.glb, .gltf or .obj).
    Pose(pose::PoseArgs),
    /// Render a pose or a clip as the studio's viewport shows it, offscreen: a PNG, a folder of
    /// PNG frames, an animated GIF or an MP4 (through ffmpeg).
    Render(render::RenderArgs),
    /// List the named preset poses.
    Presets,
    /// List the keypoint file formats phrit reads (and writes), with their joint orders,
    /// units, axes and handedness rules.
    Formats(formats::FormatsArgs),
    /// Read a keypoint file in any format and write it as phrit's own pose or sequence file
    /// (or as MediaPipe, OpenPose or InterHand2.6M), to see exactly what was read.
    Convert(convert::ConvertArgs),
    /// Train a PHRIT model on a dataset (resumable).
    Train(train::TrainArgs),
    /// Evaluate a model and the LBS baseline on held-out scans (IoU, Chamfer-L1, normal
    /// consistency, V2V and V2S both ways), skeleton-only and with γ fitted per identity.
    Eval(eval::EvalArgs),
    /// Find the hands in a photo, a folder of photos or a video (MediaPipe's palm detector and
    /// landmark model, bundled) and write their 2D keypoints, world landmarks and handedness as
    /// phrit's 2D keypoint JSON (see docs/seeing.md).
    Detect(detect::DetectArgs),
    /// Follow and fit the hands of a video frame by frame, clean them up into a clip and write
    /// it as a sequence, a glTF/BVH/PC2 animation or the video with the hands drawn over it
    /// (see docs/seeing.md).
    Track(track::TrackArgs),
    /// Fit the hand to a point cloud or scan (PLY points or mesh, OBJ mesh), a depth image, or
    /// 2D keypoints in a photo with its camera, and write the fitted mesh, its pose file and
    /// shape code.
    Fit(fit::FitArgs),
    /// Fit 2D keypoints of synthetic photos (known camera, pixel noise) and score the 3D hands
    /// recovered: PA-MPJPE, root-relative error, reprojection, depth (docs/fitting.md).
    EvalFit2d(eval_fit2d::EvalFit2dArgs),
    /// Detect and fit the hands of real photos with 3D truth (a folder's truth.json) and
    /// score every way of recovering them: the detector's world landmarks, the fit from the
    /// pixels, the fit from the true 2D keypoints (docs/seeing.md).
    EvalPhotos(eval_photos::EvalPhotosArgs),
    /// Fit PHRIT and the LBS template to depth images rendered from held-out synthetic scans
    /// and score both on the visible surface and the keypoints (docs/fitting.md).
    EvalFitDepth(eval_fit_depth::EvalFitDepthArgs),
    /// Fit PHRIT and the LBS template to held-out scans and score both (Table 3, docs/fitting.md).
    EvalFit(eval_fit::EvalFitArgs),
    /// Make a personal model from scans of one hand: a model folder whose canonical surface is
    /// refined to this hand, for --model everywhere (see docs/model.md).
    Personalise(personalise::PersonaliseArgs),
    /// Time the fast engine against the training framework and LBS (docs/performance.md).
    Bench(bench::BenchArgs),
    /// Synthetic and real scan datasets.
    Data {
        /// What to do with data.
        #[command(subcommand)]
        command: data::DataCommand,
    },
    /// Animate a keypoint clip: a skinned or morph-target glTF, BVH, or a PC2 point cache (see
    /// docs/motion.md).
    Animate(animate::AnimateArgs),
    /// Retarget a keypoint clip (or one pose) onto a character's own rigged hand (Mixamo,
    /// Unreal, Rigify, VRM, WebXR names, or by hierarchy): the character's glTF/VRM with the
    /// animation added, and BVH with its bone names (see docs/retarget.md).
    Retarget(retarget::RetargetArgs),
    /// Keypoint sequences: inspect, clean up (one skeleton per clip, smoothing), and the
    /// synthetic test clip (see docs/motion.md).
    Sequence {
        /// What to do with a sequence.
        #[command(subcommand)]
        command: sequence::SequenceCommand,
    },
}

/// Runs one parsed command line (no command: the studio).
pub fn run(cli: Cli) -> Result<()> {
    let command = cli
        .command
        .unwrap_or(Command::Studio(studio::StudioArgs::default()));
    match command {
        Command::Studio(a) => studio::run(a),
        Command::Template(a) => template::run(&a),
        Command::Skeleton(a) => skeleton::run(&a),
        Command::Pose(a) => pose::run(&a),
        Command::Render(a) => render::run(&a),
        Command::Presets => {
            for p in phrit::skeleton::kinematics::NamedPose::ALL {
                println!("{}", p.name());
            }
            Ok(())
        }
        Command::Formats(a) => formats::run(&a),
        Command::Convert(a) => convert::run(&a),
        Command::Retarget(a) => retarget::run(&a),
        Command::Train(a) => train::run(&a),
        Command::Eval(a) => eval::run(&a),
        Command::Detect(a) => detect::run(&a),
        Command::Track(a) => track::run(&a),
        Command::Personalise(a) => personalise::run(&a),
        Command::Fit(a) => match (&a.keypoints2d, &a.depth, &a.image) {
            (Some(_), _, _) => fit2d::run(&a),
            (None, Some(_), _) => fit_depth::run(&a),
            (None, None, Some(_)) => fit_photo::run(&a),
            (None, None, None) => fit::run(&a),
        },
        Command::EvalFit2d(a) => eval_fit2d::run(&a),
        Command::EvalPhotos(a) => eval_photos::run(&a),
        Command::EvalFitDepth(a) => eval_fit_depth::run(&a),
        Command::EvalFit(a) => eval_fit::run(&a),
        Command::Bench(a) => bench::run(&a),
        Command::Data { command } => data::run(command),
        Command::Animate(a) => animate::run(&a),
        Command::Sequence { command } => sequence::run(command),
    }
}

//! `phrit eval-photos DIR`: every way of recovering a hand from one real photo, scored against
//! the photo set's 3D truth ([`phrit::fit::photo::photo_eval`]).

use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::Args;
use phrit::Template;
use phrit::detector::{Detector, DetectorOptions};
use phrit::fit::inputs::PRIOR_SAMPLES;
use phrit::fit::photo::image::{DEFAULT_MIN_CONFIDENCE, ShapePrior};
use phrit::fit::photo::image_eval::{EvalSummary, Given3d, evaluate};
use phrit::fit::photo::photo_eval::{
    PhotoEvalReport, evaluate_photos, read_photo_set, real_pose_views,
};
use phrit::fit::video::clip_eval::{ClipMethod, evaluate_clips, real_hand_clips};
use serde_json::json;

use super::args::PhotoPriorArgs;

/// Options of `phrit eval-photos`.
#[derive(Debug, Args)]
pub struct EvalPhotosArgs {
    /// The photo set: a folder with `truth.json` (each image's camera and its hands' 21
    /// keypoints in camera coordinates, metres) and the images it names.
    #[arg(value_name = "DIR")]
    pub dir: PathBuf,
    /// Also fit each real hand seen again from N random views (640×480, f = 600 px) with
    /// pixel noise: real poses and proportions, many views (0: none).
    #[arg(long, default_value_t = 8, value_name = "N")]
    pub views: usize,
    /// Pixel noise of those views (standard deviation per coordinate, px).
    #[arg(long, default_value_t = 2.0, value_name = "PX")]
    pub noise_px: f32,
    /// Random seed of those views (and of the clips).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Also lift each real hand moving through a clip of N frames (its own proportions, the
    /// synthetic clip's poses and motion, the same camera and noise) as `phrit track FOLDER`
    /// does, each frame of the clean clip scored (0: none).
    #[arg(long, default_value_t = 0, value_name = "N")]
    pub clip_frames: usize,
    /// Fit the clips' keypoints as the detector's landmarks are fitted (at its noise, see
    /// `--detector-pixel-sigma`; no world landmarks), not as a keypoint file's.
    #[arg(long)]
    pub clip_as_detector: bool,
    /// The 2D fit's priors.
    #[command(flatten)]
    pub prior: PhotoPriorArgs,
    /// Print the report as JSON (with every hand's scores).
    #[arg(long)]
    pub json: bool,
}

/// Runs `phrit eval-photos`.
pub(super) fn run(a: &EvalPhotosArgs) -> Result<()> {
    let photos = read_photo_set(&a.dir)?;
    if photos.iter().all(|p| p.hands.is_empty()) {
        bail!(
            "{}: no hand with 3D truth",
            a.dir.join("truth.json").display()
        );
    }
    let detector = Detector::new(DetectorOptions::default())?;
    let t = Template::bundled()?;
    let prior = ShapePrior::synthetic(&t.rest, PRIOR_SAMPLES);
    if !(a.noise_px >= 0.0 && a.noise_px.is_finite()) {
        bail!("--noise-px must be a non-negative number");
    }
    let opts = a.prior.options()?;
    let report = evaluate_photos(
        &detector,
        &photos,
        &t.rest,
        &prior,
        &opts,
        DEFAULT_MIN_CONFIDENCE,
    )?;
    let views = real_pose_views(&photos, a.views, a.noise_px, a.seed);
    let seen_again = match views.is_empty() {
        true => None,
        false => Some((
            evaluate(&t.rest, &views, &prior, &opts, Given3d::Nothing)?,
            evaluate(&t.rest, &views, &prior, &opts, Given3d::Keypoints)?,
            evaluate(&t.rest, &views, &prior, &opts, Given3d::Proportions)?,
        )),
    };
    let clips = match a.clip_frames {
        0 => None,
        n => {
            let clips = real_hand_clips(&photos, &t.rest, n, a.noise_px, a.seed)?;
            let scores = ClipMethod::ALL
                .iter()
                .map(|m| evaluate_clips(&t.rest, &clips, &prior, &opts, *m, a.clip_as_detector))
                .collect::<Result<Vec<_>, _>>()?;
            Some(scores)
        }
    };
    if a.json {
        let doc = json!({
            "photos": report,
            "synergy_sigma": a.prior.synergy_sigma,
            "thumb_sigma": a.prior.thumb_sigma,
            "views": seen_again.as_ref().map(|(plain, given, own)| json!({
                "per_hand": a.views, "noise_px": a.noise_px, "seed": a.seed,
                "keypoints_2d_only": plain, "bone_lengths_given": given,
                "proportions_given": own,
            })),
            "clips": clips.as_ref().map(|methods| json!({
                "frames_per_clip": a.clip_frames, "noise_px": a.noise_px, "seed": a.seed,
                "as_detector": a.clip_as_detector,
                "methods": methods,
            })),
        });
        println!("{}", serde_json::to_string_pretty(&doc)?);
    } else {
        print_report(&report);
        if let Some((plain, given, own)) = &seen_again {
            println!(
                "the same {} hands seen again from {} random views each (640×480, f = 600 px, {} px noise, seed {}):",
                report.hands, a.views, a.noise_px, a.seed
            );
            print_views("true 2D keypoints", plain);
            print_views("true 2D + true bone lengths", given);
            print_views("true 2D + the hand's own proportions", own);
        }
        if let Some(methods) = &clips {
            println!(
                "the same {} hands moving through clips of {} frames (640×480, f = 600 px, {} px noise, seed {}), lifted as `phrit track FOLDER` does{}, each frame of the clean clip:",
                report.hands,
                a.clip_frames,
                a.noise_px,
                a.seed,
                if a.clip_as_detector {
                    " (at the detector's noise)"
                } else {
                    ""
                }
            );
            println!(
                "  {:<44} {:>6} {:>9} {:>7} {:>9} {:>8} {:>7} {:>9} {:>8}",
                "method",
                "frames",
                "PA-MPJPE",
                "worst",
                "root-rel",
                "depth",
                "worst",
                "within 5%",
                "reproj"
            );
            for m in methods {
                println!(
                    "  {:<44} {:>6} {:>9.2} {:>7.1} {:>9.1} {:>7.1}% {:>6.1}% {:>9} {:>5.2} px",
                    m.method,
                    m.frames,
                    m.pa_mpjpe_mm,
                    m.worst_pa_mpjpe_mm,
                    m.root_relative_mm,
                    m.wrist_depth_error * 100.0,
                    m.worst_wrist_depth_error * 100.0,
                    m.frames_depth_within_5pct,
                    m.reprojection_px
                );
            }
        }
    }
    Ok(())
}

/// One row of the seen-again report.
fn print_views(label: &str, s: &EvalSummary) {
    println!(
        "  {label:<44} {:>5} {:>9.2} {:>7.2} {:>9.1} {:>7.1}% {:>6.1}%",
        s.views,
        s.pa_mpjpe_mm,
        s.worst_pa_mpjpe_mm,
        s.root_relative_mm,
        s.depth_error * 100.0,
        s.worst_depth_error * 100.0
    );
}

/// The text report: the hands, then one row per method.
fn print_report(r: &PhotoEvalReport) {
    println!(
        "{} photos, {} hands with 3D truth; the detector found {} of them ({} with the right side) in {} detections",
        r.photos, r.hands, r.detected, r.right_side, r.detections
    );
    for h in &r.per_hand {
        println!(
            "  {:<18} {:<6} {}",
            h.image,
            h.hand,
            match (&h.detected_as, h.detection_px) {
                (Some(side), Some(px)) => format!(
                    "detected as {side}, landmarks {px:.1} px from the truth (median), world landmarks' joint angles {} rad from it (RMS)",
                    h.world_angle_rms_rad
                        .map_or("-".into(), |a| format!("{a:.2}"))
                ),
                _ => "missed".to_string(),
            }
        );
        println!(
            "  {:<25} in a box: {}",
            "",
            match (&h.boxed_as, h.boxed_px) {
                (Some(side), Some(px)) =>
                    format!("seen as {side}, landmarks {px:.1} px from the truth (median)"),
                _ => "no hand seen".to_string(),
            }
        );
    }
    println!(
        "  {:<44} {:>5} {:>9} {:>7} {:>9} {:>8} {:>7}",
        "method", "hands", "PA-MPJPE", "worst", "root-rel", "wrist z", "worst"
    );
    let opt = |v: Option<f32>, scale: f32, unit: &str| {
        v.map_or("-".to_string(), |v| format!("{:.1}{unit}", v * scale))
    };
    for m in &r.methods {
        println!(
            "  {:<44} {:>5} {:>9.2} {:>7.2} {:>9} {:>8} {:>7}",
            m.method,
            m.hands,
            m.pa_mpjpe_mm,
            m.worst_pa_mpjpe_mm,
            opt(m.root_relative_mm, 1.0, ""),
            opt(m.wrist_depth_error, 100.0, "%"),
            opt(m.worst_wrist_depth_error, 100.0, "%"),
        );
    }
    println!(
        "the fit from the true 2D keypoints in its energy (sums of squared residuals, in σ): at the fit, at the truth (the fit bound to the true 3D keypoints) and refined from the truth"
    );
    println!(
        "  {:<26} {:<8} {:>8} {:>7} {:>7} {:>6} {:>6} {:>7} {:>6}",
        "hand", "where", "PA-MPJPE", "energy", "reproj", "shape", "pose", "synergy", "thumb"
    );
    for h in &r.per_hand {
        let e = &h.energy;
        let label = format!("{} {}", h.image, h.hand);
        let label: String = label.chars().take(26).collect();
        for (i, (place, pa, t)) in [
            ("fit", e.fit_pa_mpjpe_mm, Some(e.fit)),
            ("truth", e.truth_pa_mpjpe_mm, Some(e.truth)),
            ("refined", e.refined_pa_mpjpe_mm, None),
        ]
        .into_iter()
        .enumerate()
        {
            let energy = t.map_or(e.refined_energy, |t| t.total());
            let terms = t.map_or(String::new(), |t| {
                format!(
                    " {:>7.1} {:>6.1} {:>6.1} {:>7.1} {:>6.1}",
                    t.reprojection, t.shape, t.pose, t.synergy, t.thumb
                )
            });
            println!(
                "  {:<26} {place:<8} {pa:>8.1} {energy:>7.1}{terms}",
                if i == 0 { label.as_str() } else { "" }
            );
        }
    }
}

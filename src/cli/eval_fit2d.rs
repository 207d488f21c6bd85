//! `phrit eval-fit2d`: the 2D-keypoint fit on synthetic photos (known camera, pixel noise),
//! the 3D hands recovered scored without and with the bone lengths given.

use anyhow::{Result, bail};
use clap::Args;
use phrit::Template;
use phrit::fit::inputs::PRIOR_SAMPLES;
use phrit::fit::photo::image::ShapePrior;
use phrit::fit::photo::image_eval::{EvalSummary, Given3d, evaluate, synthetic_views};
use serde_json::json;

use super::args::PhotoPriorArgs;

/// Options of `phrit eval-fit2d`.
#[derive(Debug, Args)]
pub struct EvalFit2dArgs {
    /// Number of synthetic views.
    #[arg(long, default_value_t = 40, value_name = "N")]
    pub views: usize,
    /// Pixel noise added to each keypoint coordinate (standard deviation, px).
    #[arg(long, default_value_t = 2.0, value_name = "PX")]
    pub noise_px: f32,
    /// Random seed of the views.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The 2D fit's priors.
    #[command(flatten)]
    pub prior: PhotoPriorArgs,
    /// Print the report as JSON (with every view's scores).
    #[arg(long)]
    pub json: bool,
}

/// One row of the text report.
fn print_row(label: &str, s: &EvalSummary) {
    println!(
        "  {label:<22} {:>8.2} {:>8.2} {:>8.2} {:>8.2} {:>8.2} {:>8.2} {:>7.1}% {:>7.1}% {:>6.0}",
        s.pa_mpjpe_mm,
        s.worst_pa_mpjpe_mm,
        s.root_relative_mm,
        s.worst_root_relative_mm,
        s.reprojection_px,
        s.worst_reprojection_px,
        s.depth_error * 100.0,
        s.worst_depth_error * 100.0,
        s.ms
    );
}

/// Runs `phrit eval-fit2d`: the 2D fit on synthetic views, without and with the bone lengths
/// given.
pub(super) fn run(a: &EvalFit2dArgs) -> Result<()> {
    let (views, noise_px, seed, json) = (a.views, a.noise_px, a.seed, a.json);
    if !(noise_px >= 0.0 && noise_px.is_finite()) {
        bail!("--noise-px must be a non-negative number");
    }
    let t = Template::bundled()?;
    let prior = ShapePrior::synthetic(&t.rest, PRIOR_SAMPLES);
    let set = synthetic_views(&t.rest, views, noise_px, seed)?;
    let opts = a.prior.options()?;
    let plain = evaluate(&t.rest, &set, &prior, &opts, Given3d::Nothing)?;
    let given = evaluate(&t.rest, &set, &prior, &opts, Given3d::Keypoints)?;
    let own = evaluate(&t.rest, &set, &prior, &opts, Given3d::Proportions)?;
    if json {
        let report = json!({
            "views": set.len(),
            "noise_px": noise_px,
            "seed": seed,
            "synergy_sigma": a.prior.synergy_sigma,
            "thumb_sigma": a.prior.thumb_sigma,
            "keypoints_2d_only": plain,
            "bone_lengths_given": given,
            "proportions_given": own,
        });
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!(
            "{} synthetic views, {noise_px} px noise (σ per coordinate), seed {seed}; errors in mm, depth error of the mean keypoint depth",
            set.len()
        );
        println!(
            "  {:<22} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>8} {:>6}",
            "input",
            "PA-MPJPE",
            "worst",
            "root-rel",
            "worst",
            "reproj",
            "worst",
            "depth",
            "worst",
            "ms"
        );
        print_row("2D keypoints", &plain);
        print_row("2D + bone lengths", &given);
        print_row("2D + own proportions", &own);
    }
    Ok(())
}

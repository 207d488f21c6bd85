//! `phrit fit --depth`: a hand from one depth image and its camera, fitted to the side the
//! camera sees.

use anyhow::{Result, bail};
use glam::Vec3;
use phrit::fit::inputs::{DepthFiles, DepthInput, read_depth_input};

use super::fit::{Evidence, FitArgs, check_cloud_args, fit_cloud};

/// Runs `phrit fit --depth FILE --camera K.json [--mask M.png] [--depth-scale S]`.
pub(super) fn run(a: &FitArgs) -> Result<()> {
    let Some(path) = a.depth.clone() else {
        bail!("--depth is needed");
    };
    check_cloud_args(a)?;
    let Some(camera_path) = &a.camera else {
        bail!(
            "{}: --depth needs --camera K.json, the depth camera's intrinsics {{\"fx\", \"fy\", \"cx\", \"cy\", \"width\", \"height\"}}",
            path.display()
        );
    };
    if a.image.is_some() {
        bail!("--image goes with --keypoints2d; --depth draws its overlay on the depth image");
    }
    if a.units != "m" {
        bail!("--units is for --points; give a depth image's units with --depth-scale");
    }
    if a.proportions.is_some() {
        bail!("--proportions goes with --keypoints2d or --image (a photo's fit), not --depth");
    }
    // Everything is read and checked before anything is written.
    let DepthInput {
        depth,
        camera,
        cloud,
    } = read_depth_input(&DepthFiles {
        depth: path.clone(),
        camera: camera_path.clone(),
        mask: a.mask.clone(),
        depth_scale: a.depth_scale,
    })?;
    let evidence = Evidence {
        path,
        viewpoint: Some(Vec3::ZERO),
        picture: Some((depth.to_rgb(), camera)),
    };
    fit_cloud(a, &cloud, evidence)
}

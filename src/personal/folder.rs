//! The personal model's folders: the work folder a run resumes from, the output it may
//! replace, and the files written into them (each atomically; the folder renamed into place).

use std::path::{Path, PathBuf};

use super::{PERSONAL_FILE, PersonalError, PersonalReport, Refinement, folder_err};
use crate::hand::Hand;
use crate::skeleton::Skeleton;
use crate::train::{TrainConfig, TrainState};

/// The work folder of a run writing `out`: `out.partial`.
pub fn work_folder(out: &Path) -> PathBuf {
    let mut name = out.file_name().unwrap_or_default().to_os_string();
    name.push(".partial");
    out.with_file_name(name)
}

/// Checks that `out` can be written: absent, or an earlier personal model (replaced).
pub fn check_out(out: &Path) -> Result<(), PersonalError> {
    if !out.exists() {
        return Ok(());
    }
    if !out.is_dir() {
        return Err(folder_err(out, "exists and is not a folder"));
    }
    let empty = std::fs::read_dir(out)
        .map_err(|e| folder_err(out, e))?
        .next()
        .is_none();
    if empty || out.join(PERSONAL_FILE).is_file() {
        Ok(())
    } else {
        Err(folder_err(
            out,
            "exists and is not a personal model (no personal.json); choose another folder",
        ))
    }
}

/// A personal model folder's hand skeleton: its first scan's, as it was carried into
/// canonical space (the given keypoints, else the fit's), with its side; `None` for a folder
/// that is not a personal model (no `personal.json`). A photo fit takes its proportions
/// ([`crate::fit::photo::image::ImageObservation::proportions`]).
pub fn proportions(dir: &Path) -> Result<Option<Skeleton>, PersonalError> {
    let path = dir.join(PERSONAL_FILE);
    if !path.is_file() {
        return Ok(None);
    }
    let text = std::fs::read(&path).map_err(|e| folder_err(&path, e))?;
    let report: PersonalReport = serde_json::from_slice(&text).map_err(|e| folder_err(&path, e))?;
    let Some(scan) = report.scans.first() else {
        return Err(folder_err(&path, "lists no scans"));
    };
    let points = if scan.carried.is_empty() {
        &scan.keypoints
    } else {
        &scan.carried
    };
    let points: Vec<glam::Vec3> = points.iter().map(|p| glam::Vec3::from(*p)).collect();
    let hand: Hand = scan
        .hand
        .parse()
        .map_err(|e| folder_err(&path, format!("scan {}: {e}", scan.name)))?;
    let keypoints = crate::skeleton::keypoints_from_slice(&points)
        .map_err(|e| folder_err(&path, format!("scan {}: {e}", scan.name)))?;
    let skeleton = Skeleton::new(keypoints, hand)
        .map_err(|e| folder_err(&path, format!("scan {}: {e}", scan.name)))?;
    Ok(Some(skeleton))
}

/// Writes the model's files into `dir` (each atomically): `config.json`,
/// `model.safetensors`, `state.json`.
pub(super) fn write_model(
    dir: &Path,
    model: &crate::model::Phrit,
    config: &TrainConfig,
    state: &TrainState,
) -> Result<(), PersonalError> {
    let md = crate::train::ModelDir(dir.to_path_buf());
    crate::train::save_weights(model, &md.weights())?;
    let state = TrainState {
        step: state.step,
        last: state.last,
        identities: vec![0],
    };
    for (path, value) in [
        (md.config(), serde_json::to_vec_pretty(config)),
        (md.state(), serde_json::to_vec_pretty(&state)),
    ] {
        let text = value.map_err(|e| folder_err(&path, e))?;
        crate::files::write_atomic(&path, &text).map_err(|e| folder_err(&path, e))?;
    }
    Ok(())
}

/// Saves the refinement's network, optimiser state and step (the step last: the commit).
pub(super) fn save_refinement(
    r: &Refinement,
    net: &Path,
    optim: &Path,
    step: &Path,
) -> Result<(), PersonalError> {
    use burn::store::{ModuleSnapshot, SafetensorsStore};
    let tmp = net.with_extension("safetensors.tmp");
    let mut store = SafetensorsStore::from_file(&tmp).overwrite(true);
    r.inference()
        .save_into(&mut store)
        .map_err(|e| folder_err(&tmp, e))?;
    std::fs::rename(&tmp, net).map_err(|e| folder_err(net, e))?;
    let bytes = r
        .optim
        .to_record()
        .into_bytes()
        .map_err(|e| folder_err(optim, format!("{e:?}")))?;
    crate::files::write_atomic(optim, &bytes).map_err(|e| folder_err(optim, e))?;
    crate::files::write_atomic(step, r.step.to_string().as_bytes()).map_err(|e| folder_err(step, e))
}

/// Moves the finished model from the work folder `work` to `out` (replacing an earlier
/// personal model there), leaving out the work files.
pub fn finish(work: &Path, out: &Path) -> Result<(), PersonalError> {
    check_out(out)?;
    for name in [
        "fits.json",
        "refnet.safetensors",
        "refnet-optimizer.bin",
        "refnet-step.json",
    ] {
        let _ = std::fs::remove_file(work.join(name));
    }
    if out.exists() {
        std::fs::remove_dir_all(out).map_err(|e| folder_err(out, e))?;
    }
    std::fs::rename(work, out).map_err(|e| folder_err(out, e))
}

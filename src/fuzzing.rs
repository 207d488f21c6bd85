//! Entry points shared by the `cargo fuzz` targets (`fuzz/`) and the regression replay of the
//! normal test suite (`tests/it/fuzz_regressions.rs`): each feeds arbitrary bytes to one of the
//! loaders. Every input must end in `Ok` or a typed error; a panic, a hang or a runaway
//! allocation is a bug.

use std::path::Path;

use crate::data::{disk, ply};
use crate::engine::Weights;
use crate::fit::{Camera, DepthImage, Keypoints2d, Mask, Read2dOptions};
use crate::formats::{self, Format, ReadOptions, pickle::Pickle};
use crate::pose_file;
use crate::skeleton::Skeleton;
use crate::template::{ImportOptions, import_gltf_slice};

/// The fuzz targets, by name (each has a folder of seeds and one of regressions in `fuzz/`).
pub const TARGETS: [&str; 14] = [
    "pose_json",
    "obj",
    "gltf",
    "ply",
    "safetensors",
    "dataset",
    "keypoint_json",
    "numpy",
    "pickle",
    "keypoints2d",
    "camera",
    "depth",
    "image",
    "rig",
];

/// Runs target `name` on `data`: `Some(true)` when the input was accepted, `Some(false)` when
/// it was rejected with an error, `None` for an unknown target.
pub fn run(name: &str, data: &[u8]) -> Option<bool> {
    Some(match name {
        "pose_json" => pose_json(data),
        "obj" => obj(data),
        "gltf" => gltf(data),
        "ply" => ply(data),
        "safetensors" => safetensors(data),
        "dataset" => dataset(data),
        "keypoint_json" => keypoint_json(data),
        "numpy" => numpy(data),
        "pickle" => pickle(data),
        "keypoints2d" => keypoints2d(data),
        "camera" => camera(data),
        "depth" => depth(data),
        "image" => image(data),
        "rig" => rig(data),
        _ => return None,
    })
}

/// A character's rig (GLB/VRM or JSON glTF): its hand bones found, a fist retargeted onto it and
/// the file written back with the animation.
pub fn rig(data: &[u8]) -> bool {
    use crate::retarget::{self, Rig};
    let Ok(rig) = Rig::from_bytes(data, "fuzz.glb") else {
        return false;
    };
    let Ok(map) = retarget::map::find(&rig) else {
        return false;
    };
    let Ok(t) = crate::Template::bundled() else {
        return false;
    };
    let Ok(fist) = crate::skeleton::kinematics::NamedPose::Fist.skeleton(&t.rest) else {
        return false;
    };
    let Ok(clip) = crate::animate::Clip::new(crate::Hand::Right, &[*fist.keypoints()], &[0.0])
    else {
        return false;
    };
    match retarget::retarget(&rig, &map, &[clip], &Default::default()) {
        Ok(r) => retarget::write::with_animation(&rig, &r.tracks, &r.times).is_ok(),
        Err(_) => false,
    }
}

/// A pose file, then the skeleton it describes (so degenerate hands are exercised too).
pub fn pose_json(data: &[u8]) -> bool {
    let Ok(text) = std::str::from_utf8(data) else {
        return false;
    };
    match pose_file::parse(text, "fuzz.json") {
        Ok(f) => Skeleton::new(f.keypoints, f.hand.unwrap_or_default()).is_ok(),
        Err(_) => false,
    }
}

/// An OBJ mesh.
pub fn obj(data: &[u8]) -> bool {
    disk::parse_obj(data, "fuzz.obj").is_ok()
}

/// A glTF/GLB template import.
pub fn gltf(data: &[u8]) -> bool {
    import_gltf_slice(data, "fuzz.glb", &ImportOptions::default()).is_ok()
}

/// A PLY point cloud or mesh.
pub fn ply(data: &[u8]) -> bool {
    ply::parse(data, "fuzz.ply").is_ok()
}

/// A model: a little-endian `u16` length, that many bytes of `config.json`, then the
/// `model.safetensors` bytes.
pub fn safetensors(data: &[u8]) -> bool {
    if data.len() < 2 {
        return false;
    }
    let n = u16::from_le_bytes([data[0], data[1]]) as usize;
    let rest = &data[2..];
    if n > rest.len() {
        return false;
    }
    let (config, weights) = rest.split_at(n);
    Weights::from_bytes(
        config,
        Path::new("fuzz/config.json"),
        weights,
        Path::new("fuzz/model.safetensors"),
    )
    .is_ok()
}

/// Packs a model's config and weights into one [`safetensors()`] fuzz input.
pub fn pack_model(config: &[u8], weights: &[u8]) -> Option<Vec<u8>> {
    let n = u16::try_from(config.len()).ok()?;
    let mut v = n.to_le_bytes().to_vec();
    v.extend_from_slice(config);
    v.extend_from_slice(weights);
    Some(v)
}

/// A dataset index (`dataset.json`).
pub fn dataset(data: &[u8]) -> bool {
    let Ok(text) = std::str::from_utf8(data) else {
        return false;
    };
    disk::parse_index(text, "fuzz/dataset.json").is_ok()
}

/// A keypoint file of any JSON format (MediaPipe, OpenPose, FreiHAND, InterHand2.6M, phrit),
/// detected from its content and read into a recording.
pub fn keypoint_json(data: &[u8]) -> bool {
    formats::read_bytes(data, "fuzz.json", &ReadOptions::default()).is_ok()
}

/// A NumPy keypoint file (`.npy` or `.npz`: phrit, DexYCB, HaMeR), detected from its content.
pub fn numpy(data: &[u8]) -> bool {
    formats::read_bytes(data, "fuzz.npy", &ReadOptions::default()).is_ok()
}

/// A pickle, unpickled and then read as an HO-3D annotation.
pub fn pickle(data: &[u8]) -> bool {
    if Pickle::parse(data).is_err() {
        return false;
    }
    let opts = ReadOptions {
        format: Some(Format::Ho3d),
        ..ReadOptions::default()
    };
    formats::read_bytes(data, "fuzz.pkl", &opts).is_ok()
}

/// A 2D keypoint file (phrit's 2D JSON, OpenPose 2D, MediaPipe image landmarks) for a
/// 640×480 image, then the 2D fit's checks against that image's default camera.
pub fn keypoints2d(data: &[u8]) -> bool {
    let opts = Read2dOptions {
        image_size: Some((640, 480)),
        ..Read2dOptions::default()
    };
    let Ok(mut k) = Keypoints2d::parse(data, "fuzz.json", &opts) else {
        return false;
    };
    let Ok(cam) = Camera::default_for(640, 480) else {
        return false;
    };
    k.check("fuzz.json", &cam, "default camera", 0.3).is_ok()
}

/// A camera file (pinhole intrinsics and image size).
pub fn camera(data: &[u8]) -> bool {
    let Ok(text) = std::str::from_utf8(data) else {
        return false;
    };
    Camera::parse(text, "fuzz/K.json").is_ok()
}

/// A depth image (16-bit PNG or `.npy`) read in its default units, then the crop to the hand
/// through the default camera of its size; the same bytes as a mask PNG.
pub fn depth(data: &[u8]) -> bool {
    let _ = Mask::parse(data, "fuzz-mask.png");
    let Ok(d) = DepthImage::parse(data, "fuzz-depth", None) else {
        return false;
    };
    let Ok(cam) = Camera::default_for(d.width, d.height) else {
        return false;
    };
    crate::fit::depth::crop::hand_points(&d, &cam, None, "fuzz-depth").is_ok()
}

/// Most pixels the `image` target decodes: a few hundred bytes of JPEG can state a
/// 5632 × 10016 image, inside the reader's limits, whose decoding alone passes the fuzzer's
/// one-second budget under AddressSanitizer; larger images have their header read only.
pub const FUZZ_IMAGE_PIXELS: u64 = 4 << 20;

/// A photo (PNG or JPEG) decoded upright, as `phrit detect` and the photo fit read it (its
/// header only above [`FUZZ_IMAGE_PIXELS`]).
pub fn image(data: &[u8]) -> bool {
    let header = image::ImageReader::new(std::io::Cursor::new(data))
        .with_guessed_format()
        .ok()
        .and_then(|r| r.into_dimensions().ok());
    match header {
        Some((w, h)) if u64::from(w) * u64::from(h) > FUZZ_IMAGE_PIXELS => false,
        _ => crate::files::decode_image(data, "fuzz.jpg").is_ok(),
    }
}

//! The animation of a skinned glTF: per frame, every export joint's local rotation and
//! translation (its parent's `joint_from_world` times its own `world_from_joint`), sampled at
//! the clip's frame times with linear interpolation (slerp for rotations).

use glam::{Affine3A, Quat, Vec3};
use gltf_json as json;
use json::validation::Checked::Valid;

use super::ExportError;
use super::buffer::{BufferBuilder, accessor};
use super::skin::ExportSkin;

/// Per-frame poses of a skin's joints, for [`super::export_animated`].
#[derive(Clone, Debug, Default)]
pub struct JointAnimation {
    /// Frame times in seconds, strictly increasing.
    pub times: Vec<f32>,
    /// Per frame, `world_from_joint` of every joint of the skin (see
    /// [`super::skin::joint_transforms`]).
    pub world_from_joint: Vec<Vec<Affine3A>>,
}

impl JointAnimation {
    /// Checks the shapes against a skin with `joints` joints.
    pub fn check(&self, joints: usize) -> Result<(), ExportError> {
        let bad = |m: String| Err(ExportError::BadMesh(m));
        if self.times.is_empty() {
            return bad("the animation has no frames".into());
        }
        if self.world_from_joint.len() != self.times.len() {
            return bad(format!(
                "the animation has {} times but {} poses",
                self.times.len(),
                self.world_from_joint.len()
            ));
        }
        if let Some(f) = self.world_from_joint.iter().position(|p| p.len() != joints) {
            return bad(format!("frame {f}: expected {joints} joint transforms"));
        }
        super::check_times(&self.times).map_err(ExportError::BadMesh)?;
        for (f, pose) in self.world_from_joint.iter().enumerate() {
            if pose.iter().any(|a| !a.is_finite()) {
                return bad(format!("frame {f}: a joint transform is not finite"));
            }
        }
        Ok(())
    }
}

/// The local (parent-relative) rotation and translation of joint `k` in every frame, with
/// the quaternions' signs made continuous so that interpolation takes the short way.
pub(super) fn local_tracks(
    skin: &ExportSkin,
    anim: &JointAnimation,
    k: usize,
) -> (Vec<Vec3>, Vec<Quat>) {
    let mut translations = Vec::with_capacity(anim.times.len());
    let mut rotations: Vec<Quat> = Vec::with_capacity(anim.times.len());
    for pose in &anim.world_from_joint {
        let local = super::skin::parent_from_joint(pose, &skin.parents, k);
        let (_, mut q, t) = local.to_scale_rotation_translation();
        q = q.normalize();
        if let Some(prev) = rotations.last()
            && prev.dot(q) < 0.0
        {
            q = -q;
        }
        translations.push(t);
        rotations.push(q);
    }
    (translations, rotations)
}

/// Builds the animation (two channels per joint) into `root` and `buf`; joint `k` is node
/// `first + k`.
pub(super) fn channels(
    root: &mut json::Root,
    buf: &mut BufferBuilder,
    skin: &ExportSkin,
    anim: &JointAnimation,
    first: u32,
) -> Result<json::Animation, ExportError> {
    use json::accessor::{ComponentType as C, Type as T};
    anim.check(skin.names.len())?;
    let n = anim.times.len();
    let lo = anim.times[0];
    let hi = anim.times[n - 1];
    let v = buf.push(bytemuck::cast_slice(&anim.times), None);
    let input = root.push(accessor(
        v,
        n,
        C::F32,
        T::Scalar,
        Some((vec![lo], vec![hi])),
    ));
    let mut samplers = Vec::new();
    let mut channels = Vec::new();
    for k in 0..skin.names.len() {
        let (translations, rotations) = local_tracks(skin, anim, k);
        let v = buf.push(bytemuck::cast_slice(&translations), None);
        let t_out = root.push(accessor(v, n, C::F32, T::Vec3, None));
        let quats: Vec<[f32; 4]> = rotations.iter().map(|q| q.to_array()).collect();
        let v = buf.push(bytemuck::cast_slice(&quats), None);
        let r_out = root.push(accessor(v, n, C::F32, T::Vec4, None));
        let node = json::Index::new(first + k as u32);
        for (output, path) in [
            (t_out, json::animation::Property::Translation),
            (r_out, json::animation::Property::Rotation),
        ] {
            samplers.push(json::animation::Sampler {
                extensions: None,
                extras: Default::default(),
                input,
                interpolation: Valid(json::animation::Interpolation::Linear),
                output,
            });
            channels.push(json::animation::Channel {
                sampler: json::Index::new(samplers.len() as u32 - 1),
                target: json::animation::Target {
                    extensions: None,
                    extras: Default::default(),
                    node,
                    path: Valid(path),
                },
                extensions: None,
                extras: Default::default(),
            });
        }
    }
    Ok(json::Animation {
        extensions: None,
        extras: Default::default(),
        channels,
        name: Some("clip".into()),
        samplers,
    })
}

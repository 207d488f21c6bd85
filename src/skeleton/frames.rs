//! The geometry of local frames: the global palm frame, HALO-style joint and bone frames, and
//! the flexion / abduction angles that link them (skeleton.md, "Finger bone frames" and
//! "Angles"). All frames are rotation matrices whose columns are the frame's x, y, z axes
//! expressed in hand space, so `p_in_hand = hand_from_frame * p_in_frame`.

use glam::{Mat3, Vec3};

/// Flexion and abduction of a bone, in radians, measured in its parent frame.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct JointAngles {
    /// Signed angle of the bone's projection onto the parent's xz plane from the parent's
    /// z axis, positive towards +x (towards the palm for finger bones).
    pub flexion: f32,
    /// Signed angle between that projection and the bone, positive towards +y.
    pub abduction: f32,
}

/// Angles of unit direction `l` (in parent-frame coordinates), with atan2 so that they stay
/// accurate near 0 and π. A direction along ±y has an undefined flexion; atan2(0, 0) = 0 keeps
/// it finite.
pub fn joint_angles(l: Vec3) -> JointAngles {
    let p_len = (l.x * l.x + l.z * l.z).sqrt();
    JointAngles {
        flexion: l.x.atan2(l.z),
        abduction: l.y.atan2(p_len),
    }
}

/// The unit direction with the given angles: the inverse of [`joint_angles`].
pub fn direction_from_angles(a: JointAngles) -> Vec3 {
    let (sf, cf) = a.flexion.sin_cos();
    let (sa, ca) = a.abduction.sin_cos();
    Vec3::new(ca * sf, sa, ca * cf)
}

/// The frame of a bone with angles `a` relative to `parent`: the parent rotated by the flexion
/// about its y axis, then by the abduction about the flexion-rotated x axis. Its z axis is the
/// bone direction exactly, and the construction has no twist freedom.
pub fn child_frame(parent: Mat3, a: JointAngles) -> Mat3 {
    // Rotating by −abduction about x tilts z towards +y, matching the sign of `abduction`.
    parent * Mat3::from_rotation_y(a.flexion) * Mat3::from_rotation_x(-a.abduction)
}

/// The global palm frame: z along the middle palmar bone, y along the dorsal palm normal
/// `normalize(m_middle × m_index)` (the back of a right hand), x = y × z (towards the thumb).
/// Returns `None` when the two bones are collinear.
pub fn palm_frame(m_index: Vec3, m_middle: Vec3) -> Option<Mat3> {
    let z = m_middle.try_normalize()?;
    let y = m_middle.cross(m_index).try_normalize()?;
    let x = y.cross(z);
    Some(Mat3::from_cols(x, y, z))
}

/// The joint frame at the distal end of a palmar bone with unit direction `m`, given the
/// finger-plane normal `n` (unit, perpendicular to `m`, pointing palm-wards):
/// z = m, y = normalize(z × n), x = y × z (= n).
pub fn knuckle_frame(m: Vec3, n: Vec3) -> Mat3 {
    let z = m;
    let y = z.cross(n).normalize();
    let x = y.cross(z);
    Mat3::from_cols(x, y, z)
}

/// Signed angle from `a` to `b` about `axis` (atan2 form, in −π..π).
pub fn signed_angle(a: Vec3, b: Vec3, axis: Vec3) -> f32 {
    a.cross(b).dot(axis).atan2(a.dot(b))
}

/// Re-orthonormalises a rotation built from many products (Gram-Schmidt on z, then y), so that
/// long kinematic chains stay orthonormal to f32 precision.
pub fn orthonormalize(m: Mat3) -> Mat3 {
    let z = m.z_axis.normalize();
    let y = (m.y_axis - z * m.y_axis.dot(z)).normalize();
    let x = y.cross(z);
    Mat3::from_cols(x, y, z)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn angles_round_trip_and_child_z_is_bone() {
        for &(f, a) in &[
            (0.3f32, 0.1f32),
            (-0.5, -0.2),
            (1.5, 0.4),
            (2.5, -0.6),
            (0.0, 0.0),
        ] {
            let ang = JointAngles {
                flexion: f,
                abduction: a,
            };
            let d = direction_from_angles(ang);
            let back = joint_angles(d);
            assert_relative_eq!(back.flexion, f, epsilon = 1e-5);
            assert_relative_eq!(back.abduction, a, epsilon = 1e-5);
            let parent = Mat3::from_rotation_z(0.7) * Mat3::from_rotation_x(0.2);
            let child = child_frame(parent, ang);
            assert_relative_eq!(child.z_axis, parent * d, epsilon = 1e-5);
        }
    }

    #[test]
    fn signed_angle_signs() {
        let s = signed_angle(Vec3::X, Vec3::Y, Vec3::Z);
        assert_relative_eq!(s, std::f32::consts::FRAC_PI_2, epsilon = 1e-6);
        assert!(signed_angle(Vec3::Y, Vec3::X, Vec3::Z) < 0.0);
    }
}

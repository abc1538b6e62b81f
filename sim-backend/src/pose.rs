//! Rigid poses and the few 3×3 rotation helpers the kinematics needs.
//!
//! Rotations are plain row-major `[[f64; 3]; 3]` matrices that map tool-frame
//! coordinates to base-frame coordinates: column `j` of `rotation` is the tool
//! frame's axis `j` (x, y, z) expressed in the base frame. Everything is in
//! metres and radians. No allocation anywhere.

/// A 3×3 row-major matrix.
pub type Mat3 = [[f64; 3]; 3];

/// The 3×3 identity matrix.
pub const IDENTITY3: Mat3 = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]];

/// A rigid pose: rotation matrix (row-major 3×3) and translation, base frame, metres.
///
/// `rotation` maps tool coordinates to base coordinates (its columns are the tool
/// axes in the base frame), `translation` is the tool origin in the base frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// Orientation: columns are the tool x, y and z axes in the base frame.
    pub rotation: Mat3,
    /// Position of the tool origin in the base frame, metres.
    pub translation: [f64; 3],
}

impl Default for Pose {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Pose {
    /// The identity pose (tool frame = base frame).
    pub const IDENTITY: Pose = Pose {
        rotation: IDENTITY3,
        translation: [0.0; 3],
    };

    /// A pose from its rotation and translation.
    pub const fn new(rotation: Mat3, translation: [f64; 3]) -> Self {
        Self {
            rotation,
            translation,
        }
    }

    /// True when all twelve numbers are finite.
    pub fn is_finite(&self) -> bool {
        self.translation.iter().all(|v| v.is_finite())
            && self.rotation.iter().flatten().all(|v| v.is_finite())
    }

    /// True when `rotation` is a proper rotation within `tol`: every entry of
    /// `RᵀR − I` is at most `tol` in magnitude and the determinant is positive.
    /// False for any non-finite entry.
    pub fn is_rotation(&self, tol: f64) -> bool {
        let r = &self.rotation;
        for i in 0..3 {
            for j in 0..3 {
                let dot = r[0][i] * r[0][j] + r[1][i] * r[1][j] + r[2][i] * r[2][j];
                let expected = if i == j { 1.0 } else { 0.0 };
                // Written so that NaN fails the test.
                let close = (dot - expected).abs() <= tol;
                if !close {
                    return false;
                }
            }
        }
        det3(r) > 0.0
    }

    /// The tool z axis (third column of `rotation`) in the base frame.
    pub fn z_axis(&self) -> [f64; 3] {
        column(&self.rotation, 2)
    }

    /// Euclidean distance between the two translations, metres.
    pub fn position_error(&self, other: &Pose) -> f64 {
        let d = sub3(&self.translation, &other.translation);
        norm3(&d)
    }

    /// Angle of the relative rotation `selfᵀ · other`, radians, in `[0, π]`.
    ///
    /// Computed from the Frobenius norm of the difference
    /// (`‖R₁ − R₂‖ = 2√2 · sin(θ/2)`), which stays accurate for tiny angles.
    pub fn rotation_error(&self, other: &Pose) -> f64 {
        let mut sum = 0.0;
        for i in 0..3 {
            for j in 0..3 {
                let d = self.rotation[i][j] - other.rotation[i][j];
                sum += d * d;
            }
        }
        let half_sine = (sum.sqrt() / (2.0 * core::f64::consts::SQRT_2)).min(1.0);
        2.0 * half_sine.asin()
    }
}

impl From<Pose> for nalgebra::Isometry3<f64> {
    fn from(pose: Pose) -> Self {
        let r = &pose.rotation;
        let m = nalgebra::Matrix3::new(
            r[0][0], r[0][1], r[0][2], r[1][0], r[1][1], r[1][2], r[2][0], r[2][1], r[2][2],
        );
        let rotation = nalgebra::UnitQuaternion::from_matrix(&m);
        let [x, y, z] = pose.translation;
        nalgebra::Isometry3::from_parts(nalgebra::Translation3::new(x, y, z), rotation)
    }
}

impl From<nalgebra::Isometry3<f64>> for Pose {
    fn from(iso: nalgebra::Isometry3<f64>) -> Self {
        let m = iso.rotation.to_rotation_matrix();
        let m = m.matrix();
        let mut rotation = IDENTITY3;
        for (i, row) in rotation.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                *v = m[(i, j)];
            }
        }
        let t = iso.translation.vector;
        Pose::new(rotation, [t.x, t.y, t.z])
    }
}

/// Matrix product `a · b`.
pub(crate) fn mul3(a: &Mat3, b: &Mat3) -> Mat3 {
    let mut out = [[0.0; 3]; 3];
    for (i, row) in out.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
        }
    }
    out
}

/// Matrix product `aᵀ · b`.
pub(crate) fn mul3_transpose_left(a: &Mat3, b: &Mat3) -> Mat3 {
    let mut out = [[0.0; 3]; 3];
    for (i, row) in out.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v = a[0][i] * b[0][j] + a[1][i] * b[1][j] + a[2][i] * b[2][j];
        }
    }
    out
}

/// Column `j` of `m`.
pub(crate) fn column(m: &Mat3, j: usize) -> [f64; 3] {
    [m[0][j], m[1][j], m[2][j]]
}

/// Determinant of `m`.
pub(crate) fn det3(m: &Mat3) -> f64 {
    m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
}

/// `a − b`.
pub(crate) fn sub3(a: &[f64; 3], b: &[f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// Euclidean norm.
pub(crate) fn norm3(v: &[f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
}

/// Rotation about z by `angle` radians.
#[cfg(test)]
pub(crate) fn rot_z(angle: f64) -> Mat3 {
    let (s, c) = angle.sin_cos();
    [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
}

/// Rotation about x by `angle` radians.
#[cfg(test)]
pub(crate) fn rot_x(angle: f64) -> Mat3 {
    let (s, c) = angle.sin_cos();
    [[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn identity_is_a_rotation_and_has_zero_error_to_itself() {
        let p = Pose::IDENTITY;
        assert!(p.is_rotation(1e-12));
        assert_eq!(p.rotation_error(&p), 0.0);
        assert_eq!(p.position_error(&p), 0.0);
    }

    #[test]
    fn rotation_error_is_the_relative_angle() {
        let a = Pose::new(rot_z(0.3), [0.0; 3]);
        let b = Pose::new(rot_z(0.3 + 1e-7), [0.0; 3]);
        assert!((a.rotation_error(&b) - 1e-7).abs() < 1e-15);
        let c = Pose::new(mul3(&rot_x(2.0), &rot_z(0.1)), [0.0; 3]);
        let d = Pose::new(mul3(&rot_x(2.0), &rot_z(0.1 + 1.5)), [0.0; 3]);
        assert!((c.rotation_error(&d) - 1.5).abs() < 1e-12);
    }

    #[test]
    fn reflections_and_nan_are_not_rotations() {
        let mut p = Pose::IDENTITY;
        p.rotation[2][2] = -1.0;
        assert!(!p.is_rotation(1e-6));
        p.rotation[2][2] = f64::NAN;
        assert!(!p.is_rotation(1e-6));
        assert!(!p.is_finite());
    }

    #[test]
    fn nalgebra_round_trip() {
        let p = Pose::new(mul3(&rot_x(0.7), &rot_z(-1.2)), [0.1, -0.2, 0.3]);
        let iso: nalgebra::Isometry3<f64> = p.into();
        let back = Pose::from(iso);
        assert!(p.rotation_error(&back) < 1e-14);
        assert!(p.position_error(&back) < 1e-15);
    }

    #[test]
    fn transpose_product_matches_explicit_transpose() {
        let a = mul3(&rot_x(0.4), &rot_z(1.1));
        let b = mul3(&rot_z(-0.3), &rot_x(2.2));
        let mut at = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                at[i][j] = a[j][i];
            }
        }
        let x = mul3(&at, &b);
        let y = mul3_transpose_left(&a, &b);
        for i in 0..3 {
            for j in 0..3 {
                assert!((x[i][j] - y[i][j]).abs() < 1e-15);
            }
        }
    }
}

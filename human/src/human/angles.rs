//! Step 5 of §2.3.1, first half: aligned direction paths back to an angular
//! representation, the data PCA works on.
//!
//! The paper converts each direction to its spherical angles `(φ, θ)`. Angles
//! about a fixed pole have a seam (φ jumps by 2π) and a singularity at the
//! poles, which linear PCA cannot cross. This module measures the two angles
//! about the *mean* direction instead: for mean direction `m` (of one link at one
//! sample) with a tangent basis `e₁ = normalise(ẑ × m)`, `e₂ = m × e₁` (east and
//! north of `m`; `x̂` takes `ẑ`'s place when `m` is within 0.1 rad of vertical),
//! a direction `û` at angle `θ` from `m` becomes the pair
//! `θ · (t · e₁, t · e₂) / |t|` with `t = û − (û · m) m` — the azimuthal
//! equidistant projection (logarithm map) of the sphere about `m`. Near `m` the
//! pair is the offsets in azimuth (times cos elevation) and elevation, the
//! paper's angles; its length is exactly the eq. 2 angle to the mean; it has no
//! seam short of the antipode. The choice of basis per sample is a fixed
//! orthogonal change of coordinates, so PCA's variances do not depend on it.

use super::HumanError;
use super::directions::{DirectionPath, angle_between};
use nalgebra::Vector3;

/// The tangent bases about a mean path, and the maps between direction paths and
/// angle vectors (2 angles per link per sample, sample-major, radians).
#[derive(Debug, Clone, PartialEq)]
pub struct AngleFrame {
    base: DirectionPath,
    e1: Vec<Vector3<f64>>,
    e2: Vec<Vector3<f64>>,
}

impl AngleFrame {
    /// The frame about `base` (usually the aligned mean).
    pub fn new(base: DirectionPath) -> Self {
        let (e1, e2) = base
            .as_slice()
            .iter()
            .map(|m| {
                let helper = if m.z.abs() < 0.995 {
                    Vector3::z()
                } else {
                    Vector3::x()
                };
                let e1 = helper.cross(m).normalize();
                (e1, m.cross(&e1))
            })
            .unzip();
        Self { base, e1, e2 }
    }

    /// The mean path the angles are measured about.
    pub fn base(&self) -> &DirectionPath {
        &self.base
    }

    /// Length of an angle vector: `2 · samples · links`.
    pub fn dim(&self) -> usize {
        2 * self.base.as_slice().len()
    }

    /// The angles of `path` (same samples and links as the base).
    pub fn to_angles(&self, path: &DirectionPath) -> Result<Vec<f64>, HumanError> {
        if path.samples() != self.base.samples() || path.links() != self.base.links() {
            return Err(HumanError::Mismatch {
                what: "direction vectors of the path (samples × links)",
                expected: self.base.as_slice().len(),
                got: path.as_slice().len(),
            });
        }
        let mut out = Vec::with_capacity(self.dim());
        for (k, u) in path.as_slice().iter().enumerate() {
            let m = self.base.as_slice()[k];
            let t = u - m * u.dot(&m);
            let n = t.norm();
            let (a, b) = if n > 0.0 {
                let theta = angle_between(u, &m);
                (
                    theta * t.dot(&self.e1[k]) / n,
                    theta * t.dot(&self.e2[k]) / n,
                )
            } else {
                (0.0, 0.0)
            };
            out.push(a);
            out.push(b);
        }
        Ok(out)
    }

    /// The direction path of angle vector `angles` (the exponential map about the
    /// base).
    pub fn from_angles(&self, angles: &[f64]) -> Result<DirectionPath, HumanError> {
        if angles.len() != self.dim() {
            return Err(HumanError::Mismatch {
                what: "angles (2 per link per sample)",
                expected: self.dim(),
                got: angles.len(),
            });
        }
        if let Some((k, v)) = angles.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(HumanError::NotFinite {
                what: "angle",
                index: k,
                value: *v,
            });
        }
        let dirs = self
            .base
            .as_slice()
            .iter()
            .enumerate()
            .map(|(k, m)| {
                let (a, b) = (angles[2 * k], angles[2 * k + 1]);
                let theta = a.hypot(b);
                if theta > 0.0 {
                    m * theta.cos() + (self.e1[k] * a + self.e2[k] * b) * (theta.sin() / theta)
                } else {
                    *m
                }
            })
            .collect();
        DirectionPath::new(self.base.samples(), self.base.links(), dirs)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Rotation3;

    fn path(dirs: &[[f64; 3]], links: usize) -> DirectionPath {
        let v = dirs
            .iter()
            .map(|d| Vector3::new(d[0], d[1], d[2]))
            .collect();
        DirectionPath::new(dirs.len() / links, links, v).unwrap()
    }

    #[test]
    fn round_trip_and_lengths_are_angles() {
        // Includes a vertical mean direction (the helper switch).
        let base = path(
            &[
                [1.0, 0.0, 0.0],
                [0.0, 0.0, 1.0],
                [0.0, 1.0, 0.2],
                [0.3, -0.5, 0.8],
            ],
            2,
        );
        let frame = AngleFrame::new(base.clone());
        let other = base
            .map(|i, j, u| Rotation3::new(Vector3::new(0.3, -0.2 * i as f64, 0.1 * j as f64)) * u);
        let a = frame.to_angles(&other).unwrap();
        assert_eq!(a.len(), frame.dim());
        for k in 0..4 {
            let len = a[2 * k].hypot(a[2 * k + 1]);
            let want = angle_between(&base.as_slice()[k], &other.as_slice()[k]);
            assert!((len - want).abs() < 1e-12);
        }
        let back = frame.from_angles(&a).unwrap();
        for (u, v) in back.as_slice().iter().zip(other.as_slice()) {
            assert!((u - v).norm() < 1e-12);
        }
        assert!(frame.to_angles(&base).unwrap().iter().all(|v| *v == 0.0));
    }

    #[test]
    fn east_and_north_near_the_equator() {
        let frame = AngleFrame::new(path(&[[1.0, 0.0, 0.0]], 1));
        // 0.1 rad east (toward +y) and 0.1 rad north (toward +z).
        let east = path(&[[0.1_f64.cos(), 0.1_f64.sin(), 0.0]], 1);
        let a = frame.to_angles(&east).unwrap();
        assert!((a[0] - 0.1).abs() < 1e-12 && a[1].abs() < 1e-12, "{a:?}");
        let north = path(&[[0.1_f64.cos(), 0.0, 0.1_f64.sin()]], 1);
        let a = frame.to_angles(&north).unwrap();
        assert!(a[0].abs() < 1e-12 && (a[1] - 0.1).abs() < 1e-12, "{a:?}");
        assert!(frame.from_angles(&[0.0]).is_err());
        assert!(frame.from_angles(&[f64::NAN, 0.0]).is_err());
    }
}

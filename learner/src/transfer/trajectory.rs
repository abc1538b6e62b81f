//! The robot's trajectory representation (§3.2.1, eq. 6-9): an end-effector
//! path in the table plane, `N` way points (default 20) described by the first
//! `m` DCT coefficients per axis (default 5), zero-padded on decoding.
//!
//! Coefficients are relative to an origin in the table plane (the workspace
//! centre), so the null trajectory, all coefficients zero, holds the marker
//! still over the middle of the workspace: a reachable, visible place to start
//! the paper's search from (a null path at the robot's base would be neither).
//!
//! A parameter vector `θ` holds the `m` x-coefficients, then the `m`
//! y-coefficients. Metres. Because the DCT is orthonormal, [`TrajectorySpec::encode`]
//! (the first `m` coefficients of eq. 6) is the least-squares fit of a path
//! by `m` cosines.

use mimic_shm_types::dct;
use serde::{Deserialize, Serialize};

/// Default number of DCT coefficients per axis (the paper's 5).
pub const DEFAULT_COEFFICIENTS: usize = 5;
/// Default number of way points (the paper's 20).
pub const DEFAULT_WAYPOINTS: usize = 20;

/// How parameter vectors map to way points.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrajectorySpec {
    /// Coefficients per axis, `m`, in `1..=waypoints`.
    pub coefficients: usize,
    /// Way points, `N`, in `2..=256`.
    pub waypoints: usize,
    /// Table-plane point the coefficients are relative to, metres.
    pub origin: [f64; 2],
    /// Duration of one trial's movement through the way points, seconds.
    pub duration_s: f64,
}

/// A specification that cannot describe trajectories.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("trajectory spec: {0}")]
pub struct SpecError(pub String);

impl TrajectorySpec {
    /// `m` = 5, `N` = 20 about `origin`, 2.5 s per movement.
    pub fn new(origin: [f64; 2]) -> Self {
        Self {
            coefficients: DEFAULT_COEFFICIENTS,
            waypoints: DEFAULT_WAYPOINTS,
            origin,
            duration_s: 2.5,
        }
    }

    /// Checks the sizes and values.
    pub fn validate(&self) -> Result<(), SpecError> {
        if !(2..=mimic_shm_types::MAX_WAYPOINTS).contains(&self.waypoints) {
            return Err(SpecError(format!(
                "waypoints = {} is not in 2..={}",
                self.waypoints,
                mimic_shm_types::MAX_WAYPOINTS
            )));
        }
        if !(1..=self.waypoints).contains(&self.coefficients) {
            return Err(SpecError(format!(
                "coefficients = {} is not in 1..={} (the way points)",
                self.coefficients, self.waypoints
            )));
        }
        if !self.origin.iter().all(|v| v.is_finite()) {
            return Err(SpecError(format!("origin {:?} is not finite", self.origin)));
        }
        if !(self.duration_s.is_finite() && self.duration_s > 0.0 && self.duration_s <= 60.0) {
            return Err(SpecError(format!(
                "duration_s = {} is not in (0, 60]",
                self.duration_s
            )));
        }
        Ok(())
    }

    /// Length of a parameter vector, `2 m`.
    pub fn dim(&self) -> usize {
        2 * self.coefficients
    }

    /// The null trajectory (all zero).
    pub fn null(&self) -> Vec<f64> {
        vec![0.0; self.dim()]
    }

    /// The `N` table-plane way points of `theta` (eq. 8), metres.
    ///
    /// # Panics
    /// If `theta.len() != self.dim()` (a programming error).
    pub fn decode(&self, theta: &[f64]) -> Vec<[f64; 2]> {
        assert_eq!(theta.len(), self.dim(), "parameter vector length");
        let (m, n) = (self.coefficients, self.waypoints);
        let mut xs = vec![0.0; n];
        let mut ys = vec![0.0; n];
        dct::decode(&theta[..m], &mut xs);
        dct::decode(&theta[m..], &mut ys);
        xs.iter()
            .zip(&ys)
            .map(|(x, y)| [self.origin[0] + x, self.origin[1] + y])
            .collect()
    }

    /// The parameter vector nearest `points` (least squares; eq. 6 truncated).
    /// `points` is resampled to `N` by linear interpolation in index if it has
    /// another length.
    pub fn encode(&self, points: &[[f64; 2]]) -> Vec<f64> {
        let pts = resample_index(points, self.waypoints);
        let m = self.coefficients;
        let xs: Vec<f64> = pts.iter().map(|p| p[0] - self.origin[0]).collect();
        let ys: Vec<f64> = pts.iter().map(|p| p[1] - self.origin[1]).collect();
        let mut theta = vec![0.0; 2 * m];
        dct::encode(&xs, &mut theta[..m]);
        dct::encode(&ys, &mut theta[m..]);
        theta
    }

    /// The basis: `basis(i, k)` is way point `i`'s weight of coefficient `k`
    /// (the same for both axes), i.e. `∂p_i / ∂a_k`.
    pub fn basis(&self) -> Vec<Vec<f64>> {
        let (m, n) = (self.coefficients, self.waypoints);
        let mut b = vec![vec![0.0; m]; n];
        let mut unit = vec![0.0; m];
        let mut col = vec![0.0; n];
        for k in 0..m {
            unit.fill(0.0);
            unit[k] = 1.0;
            dct::decode(&unit, &mut col);
            for i in 0..n {
                b[i][k] = col[i];
            }
        }
        b
    }
}

/// `points` resampled to `n` points by linear interpolation over the index
/// (i.e. equally spaced in time when `points` is). Empty in, empty out.
pub fn resample_index(points: &[[f64; 2]], n: usize) -> Vec<[f64; 2]> {
    if points.len() == n || points.is_empty() {
        return points.to_vec();
    }
    if points.len() == 1 || n == 1 {
        return vec![points[0]; n];
    }
    let last = (points.len() - 1) as f64;
    (0..n)
        .map(|i| {
            let s = i as f64 / (n - 1) as f64 * last;
            let j = (s.floor() as usize).min(points.len() - 2);
            let f = s - j as f64;
            let (a, b) = (points[j], points[j + 1]);
            [a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])]
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn null_holds_the_origin() {
        let spec = TrajectorySpec::new([0.6, 0.1]);
        for p in spec.decode(&spec.null()) {
            assert_eq!(p, [0.6, 0.1]);
        }
    }

    #[test]
    fn encode_of_a_decoded_path_is_the_identity() {
        let spec = TrajectorySpec::new([0.6, 0.0]);
        let theta: Vec<f64> = (0..spec.dim()).map(|i| 0.05 * (i as f64 - 4.0)).collect();
        let back = spec.encode(&spec.decode(&theta));
        for (a, b) in theta.iter().zip(&back) {
            assert!((a - b).abs() < 1e-12, "{a} vs {b}");
        }
    }

    #[test]
    fn basis_reproduces_decode() {
        let spec = TrajectorySpec::new([0.0, 0.0]);
        let theta: Vec<f64> = (0..spec.dim()).map(|i| (i as f64 * 0.7).sin()).collect();
        let pts = spec.decode(&theta);
        let b = spec.basis();
        let m = spec.coefficients;
        for (i, p) in pts.iter().enumerate() {
            let x: f64 = (0..m).map(|k| b[i][k] * theta[k]).sum();
            let y: f64 = (0..m).map(|k| b[i][k] * theta[m + k]).sum();
            assert!((x - p[0]).abs() < 1e-12 && (y - p[1]).abs() < 1e-12);
        }
    }

    #[test]
    fn a_straight_reach_is_fitted_closely_by_five_cosines() {
        let spec = TrajectorySpec::new([0.6, 0.0]);
        // Minimum-jerk profile from (0.5, -0.2) to (0.7, 0.2).
        let pts: Vec<[f64; 2]> = (0..20)
            .map(|i| {
                let t = i as f64 / 19.0;
                let s = 10.0 * t.powi(3) - 15.0 * t.powi(4) + 6.0 * t.powi(5);
                [0.5 + 0.2 * s, -0.2 + 0.4 * s]
            })
            .collect();
        let fit = spec.decode(&spec.encode(&pts));
        let worst = pts
            .iter()
            .zip(&fit)
            .map(|(a, b)| ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt())
            .fold(0.0, f64::max);
        assert!(worst < 0.01, "worst {worst} m");
    }

    #[test]
    fn bad_specs_are_refused() {
        let mut spec = TrajectorySpec::new([0.6, 0.0]);
        spec.coefficients = 0;
        assert!(spec.validate().is_err());
        spec.coefficients = 21;
        assert!(spec.validate().is_err());
        spec = TrajectorySpec::new([f64::NAN, 0.0]);
        assert!(spec.validate().is_err());
    }
}

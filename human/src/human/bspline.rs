//! Step 1-2 of §2.3.1: interpolation of a recorded sequence by a 2nd-degree
//! (quadratic) B-spline, and sampling at `n` equal time steps.
//!
//! The spline interpolates: it passes through every recorded value at its time.
//! Knots follow de Boor's rule for even degree: triple end knots at the first and
//! last time, interior knots at the midpoints between consecutive recorded times
//! (the first and last midpoint left out), which satisfies the
//! Schoenberg–Whitney condition, so the collocation system is non-singular. It is
//! tridiagonal and totally positive, and is solved by elimination without
//! pivoting. Values of any dimension are interpolated component by component.

use super::HumanError;
use nalgebra::Vector3;

/// An interpolating quadratic B-spline through values of dimension `dim`.
#[derive(Debug, Clone, PartialEq)]
pub struct QuadraticBSpline {
    knots: Vec<f64>,
    /// Control points, `dim` values each, row-major.
    coeffs: Vec<f64>,
    dim: usize,
}

impl QuadraticBSpline {
    /// The spline through `values` (row-major, `dim` per time) at `times`
    /// (finite, strictly increasing, at least 3).
    pub fn interpolate(times: &[f64], values: &[f64], dim: usize) -> Result<Self, HumanError> {
        let n = times.len();
        if n < 3 {
            return Err(HumanError::TooFewFrames { got: n, need: 3 });
        }
        if dim == 0 || values.len() != n * dim {
            return Err(HumanError::Mismatch {
                what: "spline values",
                expected: n * dim.max(1),
                got: values.len(),
            });
        }
        check_times(times)?;
        if let Some((k, v)) = values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(HumanError::NotFinite {
                what: "spline value",
                index: k,
                value: *v,
            });
        }
        let mut knots = Vec::with_capacity(n + 3);
        knots.extend([times[0]; 3]);
        for j in 1..n - 2 {
            knots.push(0.5 * (times[j] + times[j + 1]));
        }
        knots.extend([times[n - 1]; 3]);
        let mut spline = Self {
            knots,
            coeffs: vec![0.0; n * dim],
            dim,
        };
        // Tridiagonal collocation rows: basis n_{i-1}, n_i, n_{i+1} at times[i].
        let (mut lower, mut diag, mut upper) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
        for (i, &t) in times.iter().enumerate() {
            let span = spline.span(t);
            let b = spline.basis(span, t);
            for (r, &v) in b.iter().enumerate() {
                let j = span + r - 2;
                if j + 1 == i {
                    lower[i] = v;
                } else if j == i {
                    diag[i] = v;
                } else if j == i + 1 {
                    upper[i] = v;
                }
            }
        }
        // Thomas algorithm, all dimensions at once.
        let mut rhs = values.to_vec();
        for i in 1..n {
            let m = lower[i] / diag[i - 1];
            diag[i] -= m * upper[i - 1];
            for d in 0..dim {
                rhs[i * dim + d] -= m * rhs[(i - 1) * dim + d];
            }
        }
        for i in (0..n).rev() {
            for d in 0..dim {
                let next = if i + 1 < n {
                    upper[i] * spline.coeffs[(i + 1) * dim + d]
                } else {
                    0.0
                };
                spline.coeffs[i * dim + d] = (rhs[i * dim + d] - next) / diag[i];
            }
        }
        Ok(spline)
    }

    /// Dimension of the values.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// First time (the spline's start).
    pub fn start(&self) -> f64 {
        self.knots[0]
    }

    /// Last time (the spline's end).
    pub fn end(&self) -> f64 {
        self.knots[self.knots.len() - 1]
    }

    /// The value at time `t` (clamped to [`start`](Self::start),
    /// [`end`](Self::end)) into `out` (`dim` long; extra entries untouched).
    pub fn eval_into(&self, t: f64, out: &mut [f64]) {
        let t = t.clamp(self.start(), self.end());
        let span = self.span(t);
        let b = self.basis(span, t);
        for (d, o) in out.iter_mut().enumerate().take(self.dim) {
            *o = (0..3)
                .map(|r| b[r] * self.coeffs[(span + r - 2) * self.dim + d])
                .sum();
        }
    }

    /// The value at time `t` (clamped to the spline's interval).
    pub fn eval(&self, t: f64) -> Vec<f64> {
        let mut out = vec![0.0; self.dim];
        self.eval_into(t, &mut out);
        out
    }

    /// `n ≥ 2` values at equal time steps from start to end (§2.3.1 step 2:
    /// `p_i = p((i − 1)/(n − 1) · t_end)`), row-major, `n · dim` long.
    pub fn sample(&self, n: usize) -> Result<Vec<f64>, HumanError> {
        if n < 2 {
            return Err(HumanError::BadSamples { samples: n });
        }
        let (a, b) = (self.start(), self.end());
        let mut out = vec![0.0; n * self.dim];
        for (i, chunk) in out.chunks_mut(self.dim).enumerate() {
            let t = if i + 1 == n {
                b
            } else {
                a + (b - a) * i as f64 / (n - 1) as f64
            };
            self.eval_into(t, chunk);
        }
        Ok(out)
    }

    /// Knot span μ with `knots[μ] ≤ t < knots[μ+1]`, μ in [2, n−1] (the last span
    /// closed on the right).
    fn span(&self, t: f64) -> usize {
        let n = self.knots.len() - 3;
        if t >= self.knots[n] {
            return n - 1;
        }
        // knots[2..=n] is sorted: the last index with knots[μ] ≤ t.
        let slice = &self.knots[2..=n];
        let k = slice.partition_point(|&k| k <= t);
        (k + 1).clamp(2, n - 1)
    }

    /// The three non-zero basis functions `N_{μ−2}, N_{μ−1}, N_μ` at `t` (Cox–de
    /// Boor, "The NURBS Book" A2.2).
    fn basis(&self, span: usize, t: f64) -> [f64; 3] {
        let k = &self.knots;
        let mut n = [1.0, 0.0, 0.0];
        let mut left = [0.0; 3];
        let mut right = [0.0; 3];
        for j in 1..=2 {
            left[j] = t - k[span + 1 - j];
            right[j] = k[span + j] - t;
            let mut saved = 0.0;
            for r in 0..j {
                let denom = right[r + 1] + left[j - r];
                let temp = if denom > 0.0 { n[r] / denom } else { 0.0 };
                n[r] = saved + right[r + 1] * temp;
                saved = left[j - r] * temp;
            }
            n[j] = saved;
        }
        n
    }
}

/// Checks that `times` are finite and strictly increasing.
pub(crate) fn check_times(times: &[f64]) -> Result<(), HumanError> {
    if let Some((k, v)) = times.iter().enumerate().find(|(_, v)| !v.is_finite()) {
        return Err(HumanError::NotFinite {
            what: "time",
            index: k,
            value: *v,
        });
    }
    if let Some(k) = (1..times.len()).find(|&k| !(times[k] > times[k - 1])) {
        return Err(HumanError::NotIncreasing {
            index: k,
            previous: times[k - 1],
            value: times[k],
        });
    }
    Ok(())
}

/// A point track interpolated (quadratic B-spline) and sampled at `n` equal time
/// steps from its first to its last time.
pub fn resample_points(
    times: &[f64],
    points: &[Vector3<f64>],
    n: usize,
) -> Result<Vec<Vector3<f64>>, HumanError> {
    if points.len() != times.len() {
        return Err(HumanError::Mismatch {
            what: "points (one per time)",
            expected: times.len(),
            got: points.len(),
        });
    }
    let flat: Vec<f64> = points.iter().flat_map(|p| [p.x, p.y, p.z]).collect();
    let s = QuadraticBSpline::interpolate(times, &flat, 3)?.sample(n)?;
    Ok(s.chunks(3)
        .map(|c| Vector3::new(c[0], c[1], c[2]))
        .collect())
}

/// Chain frames (`frames[i][j]`, all joints at each time) interpolated and
/// sampled at `n` equal time steps; every frame must hold the same number of
/// joints.
pub fn resample_frames(
    times: &[f64],
    frames: &[Vec<Vector3<f64>>],
    n: usize,
) -> Result<Vec<Vec<Vector3<f64>>>, HumanError> {
    let joints = frames.first().map_or(0, Vec::len);
    if frames.len() != times.len() {
        return Err(HumanError::Mismatch {
            what: "frames (one per time)",
            expected: times.len(),
            got: frames.len(),
        });
    }
    if joints == 0 {
        return Err(HumanError::Mismatch {
            what: "joints per frame",
            expected: 1,
            got: 0,
        });
    }
    if let Some(f) = frames.iter().find(|f| f.len() != joints) {
        return Err(HumanError::Mismatch {
            what: "joints per frame",
            expected: joints,
            got: f.len(),
        });
    }
    let flat: Vec<f64> = frames
        .iter()
        .flat_map(|f| f.iter().flat_map(|p| [p.x, p.y, p.z]))
        .collect();
    let s = QuadraticBSpline::interpolate(times, &flat, 3 * joints)?.sample(n)?;
    Ok(s.chunks(3 * joints)
        .map(|f| {
            f.chunks(3)
                .map(|c| Vector3::new(c[0], c[1], c[2]))
                .collect()
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn interpolates_the_data_at_irregular_times() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for n in [3, 4, 5, 12, 40] {
            let mut t = vec![0.0];
            for _ in 1..n {
                let last = t[t.len() - 1];
                t.push(last + rng.random_range(0.05..0.5));
            }
            let v: Vec<f64> = (0..2 * n).map(|_| rng.random_range(-1.0..1.0)).collect();
            let s = QuadraticBSpline::interpolate(&t, &v, 2).unwrap();
            for i in 0..n {
                let e = s.eval(t[i]);
                assert!(
                    (e[0] - v[2 * i]).abs() < 1e-12 && (e[1] - v[2 * i + 1]).abs() < 1e-12,
                    "n {n} i {i}"
                );
            }
        }
    }

    #[test]
    fn reproduces_quadratics_exactly() {
        // A quadratic polynomial lies in the spline space: it is reproduced
        // everywhere, not only at the data.
        let f = |t: f64| 0.3 - 1.2 * t + 2.5 * t * t;
        let t: Vec<f64> = [0.0, 0.1, 0.35, 0.4, 0.8, 1.0, 1.3].to_vec();
        let v: Vec<f64> = t.iter().map(|&t| f(t)).collect();
        let s = QuadraticBSpline::interpolate(&t, &v, 1).unwrap();
        for k in 0..=130 {
            let x = f64::from(k) / 100.0;
            assert!((s.eval(x)[0] - f(x)).abs() < 1e-12, "{x}");
        }
        let samples = s.sample(5).unwrap();
        assert!((samples[4] - f(1.3)).abs() < 1e-12 && (samples[2] - f(0.65)).abs() < 1e-12);
        // Outside the interval the end values hold.
        assert!((s.eval(-1.0)[0] - f(0.0)).abs() < 1e-12);
    }

    #[test]
    fn refuses_bad_input() {
        assert_eq!(
            QuadraticBSpline::interpolate(&[0.0, 1.0], &[0.0, 1.0], 1).unwrap_err(),
            HumanError::TooFewFrames { got: 2, need: 3 }
        );
        assert_eq!(
            QuadraticBSpline::interpolate(&[0.0, 1.0, 1.0], &[0.0; 3], 1).unwrap_err(),
            HumanError::NotIncreasing {
                index: 2,
                previous: 1.0,
                value: 1.0
            }
        );
        assert!(QuadraticBSpline::interpolate(&[0.0, 1.0, 2.0], &[0.0; 4], 1).is_err());
        let s = QuadraticBSpline::interpolate(&[0.0, 1.0, 2.0], &[0.0; 3], 1).unwrap();
        assert_eq!(
            s.sample(1).unwrap_err(),
            HumanError::BadSamples { samples: 1 }
        );
    }

    #[test]
    fn resamples_frames() {
        let t = [0.0, 0.5, 1.0, 2.0];
        let frames: Vec<Vec<Vector3<f64>>> = t
            .iter()
            .map(|&t| vec![Vector3::new(t, 0.0, 1.0), Vector3::new(0.0, 2.0 * t, t * t)])
            .collect();
        let r = resample_frames(&t, &frames, 5).unwrap();
        assert_eq!(r.len(), 5);
        assert!((r[2][1] - Vector3::new(0.0, 2.0, 1.0)).norm() < 1e-12);
        assert!((r[4][0] - Vector3::new(2.0, 0.0, 1.0)).norm() < 1e-12);
        let p = resample_points(&t, &frames.iter().map(|f| f[1]).collect::<Vec<_>>(), 3).unwrap();
        assert!((p[1] - Vector3::new(0.0, 2.0, 1.0)).norm() < 1e-12);
    }
}

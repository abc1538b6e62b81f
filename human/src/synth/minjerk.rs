//! Minimum-jerk movement profiles (Flash & Hogan 1985, "The coordination of arm
//! movements: an experimentally confirmed mathematical model", J. Neurosci.
//! 5(7)).
//!
//! A point-to-point hand movement that minimises the integrated squared jerk
//! between rest and rest is the straight line travelled with the profile
//! `10τ³ − 15τ⁴ + 6τ⁵` ([`minimum_jerk`]). Through one via point (their §"curved
//! movements") the optimum is two quintics joined at the via time with position,
//! velocity, acceleration, jerk and snap continuous; the via time is the one of
//! least total jerk ([`ViaPath::optimal`]).

use super::SynthError;
use nalgebra::{DMatrix, Vector3};

/// `10τ³ − 15τ⁴ + 6τ⁵` for `τ` clamped to [0, 1]: 0 → 1 with zero velocity and
/// acceleration at both ends.
pub fn minimum_jerk(tau: f64) -> f64 {
    let t = tau.clamp(0.0, 1.0);
    t * t * t * (10.0 + t * (-15.0 + 6.0 * t))
}

/// The minimum-jerk path from rest at `x0` through `via` at time `tau_v` to rest
/// at `xf`, on normalised time [0, 1].
#[derive(Debug, Clone, PartialEq)]
pub struct ViaPath {
    tau_v: f64,
    /// Coefficients of `τ^0..τ^5` per axis, before and after the via time.
    before: [[f64; 6]; 3],
    after: [[f64; 6]; 3],
}

/// Row of `d^k/dτ^k τ^j` at `t` for j = 0..5.
fn derivative_row(t: f64, k: usize) -> [f64; 6] {
    let mut row = [0.0; 6];
    for (j, r) in row.iter_mut().enumerate() {
        if j >= k {
            let falling: f64 = (0..k).map(|m| (j - m) as f64).product();
            *r = falling * t.powi((j - k) as i32);
        }
    }
    row
}

impl ViaPath {
    /// The path through `via` at `tau_v` in (0, 1).
    pub fn new(
        x0: Vector3<f64>,
        via: Vector3<f64>,
        xf: Vector3<f64>,
        tau_v: f64,
    ) -> Result<Self, SynthError> {
        if !(tau_v > 0.0 && tau_v < 1.0) {
            return Err(SynthError::BadOption {
                field: "via time",
                value: tau_v,
                allowed: "(0, 1)",
            });
        }
        // Unknowns: a_0..a_5 (before), b_0..b_5 (after).
        let mut m = DMatrix::<f64>::zeros(12, 12);
        let mut rhs = DMatrix::<f64>::zeros(12, 3);
        let mut row = 0;
        let put = |m: &mut DMatrix<f64>, cols: usize, coeffs: [f64; 6], sign: f64, row: usize| {
            for (j, c) in coeffs.iter().enumerate() {
                m[(row, cols + j)] += sign * c;
            }
        };
        for k in 0..3 {
            put(&mut m, 0, derivative_row(0.0, k), 1.0, row);
            if k == 0 {
                for a in 0..3 {
                    rhs[(row, a)] = x0[a];
                }
            }
            row += 1;
            put(&mut m, 6, derivative_row(1.0, k), 1.0, row);
            if k == 0 {
                for a in 0..3 {
                    rhs[(row, a)] = xf[a];
                }
            }
            row += 1;
        }
        put(&mut m, 0, derivative_row(tau_v, 0), 1.0, row);
        for a in 0..3 {
            rhs[(row, a)] = via[a];
        }
        row += 1;
        put(&mut m, 6, derivative_row(tau_v, 0), 1.0, row);
        for a in 0..3 {
            rhs[(row, a)] = via[a];
        }
        row += 1;
        for k in 1..5 {
            put(&mut m, 0, derivative_row(tau_v, k), 1.0, row);
            put(&mut m, 6, derivative_row(tau_v, k), -1.0, row);
            row += 1;
        }
        let x = m.lu().solve(&rhs).ok_or(SynthError::Singular)?;
        let mut before = [[0.0; 6]; 3];
        let mut after = [[0.0; 6]; 3];
        for a in 0..3 {
            for j in 0..6 {
                before[a][j] = x[(j, a)];
                after[a][j] = x[(6 + j, a)];
            }
        }
        Ok(Self {
            tau_v,
            before,
            after,
        })
    }

    /// The path through `via` at the via time of least integrated squared jerk
    /// (golden-section search over [0.1, 0.9]).
    pub fn optimal(
        x0: Vector3<f64>,
        via: Vector3<f64>,
        xf: Vector3<f64>,
    ) -> Result<Self, SynthError> {
        let cost = |t: f64| Self::new(x0, via, xf, t).map(|p| p.jerk_cost());
        let g = (5.0_f64.sqrt() - 1.0) / 2.0;
        let (mut a, mut b) = (0.1, 0.9);
        let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
        let (mut fc, mut fd) = (cost(c)?, cost(d)?);
        for _ in 0..40 {
            if fc < fd {
                b = d;
                d = c;
                fd = fc;
                c = b - g * (b - a);
                fc = cost(c)?;
            } else {
                a = c;
                c = d;
                fc = fd;
                d = a + g * (b - a);
                fd = cost(d)?;
            }
        }
        Self::new(x0, via, xf, 0.5 * (a + b))
    }

    /// The via time.
    pub fn via_time(&self) -> f64 {
        self.tau_v
    }

    /// Position at normalised time `tau` (clamped to [0, 1]).
    pub fn at(&self, tau: f64) -> Vector3<f64> {
        self.derivative(tau, 0)
    }

    /// The `k`-th time derivative at `tau` (clamped to [0, 1]).
    pub fn derivative(&self, tau: f64, k: usize) -> Vector3<f64> {
        let t = tau.clamp(0.0, 1.0);
        let c = if t <= self.tau_v {
            &self.before
        } else {
            &self.after
        };
        let row = derivative_row(t, k);
        Vector3::from_fn(|a, _| (0..6).map(|j| c[a][j] * row[j]).sum())
    }

    /// `∫₀¹ |x'''|² dτ` (Simpson's rule on each piece, 64 intervals).
    pub fn jerk_cost(&self) -> f64 {
        let piece = |a: f64, b: f64| {
            let n = 64;
            let h = (b - a) / n as f64;
            (0..=n)
                .map(|i| {
                    let w = if i == 0 || i == n {
                        1.0
                    } else if i % 2 == 1 {
                        4.0
                    } else {
                        2.0
                    };
                    // Evaluate just inside the piece, so the right polynomial is used.
                    let t = (a + h * i as f64).clamp(a + 1e-12, b - 1e-12);
                    w * self.derivative(t, 3).norm_squared()
                })
                .sum::<f64>()
                * h
                / 3.0
        };
        piece(0.0, self.tau_v) + piece(self.tau_v, 1.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn profile_ends_at_rest() {
        assert_eq!(
            (minimum_jerk(0.0), minimum_jerk(1.0), minimum_jerk(2.0)),
            (0.0, 1.0, 1.0)
        );
        assert!((minimum_jerk(0.5) - 0.5).abs() < 1e-15);
    }

    #[test]
    fn via_path_passes_and_is_smooth() {
        let (x0, v, xf) = (
            Vector3::zeros(),
            Vector3::new(0.5, 0.2, 0.1),
            Vector3::new(1.0, 0.0, 0.0),
        );
        let p = ViaPath::new(x0, v, xf, 0.4).unwrap();
        assert!((p.at(0.0) - x0).norm() < 1e-12 && (p.at(1.0) - xf).norm() < 1e-12);
        assert!((p.at(0.4) - v).norm() < 1e-12);
        for k in 1..3 {
            assert!(p.derivative(0.0, k).norm() < 1e-10 && p.derivative(1.0, k).norm() < 1e-10);
        }
        for k in 1..5 {
            let (a, b) = (p.derivative(0.4 - 1e-9, k), p.derivative(0.4 + 1e-9, k));
            assert!((a - b).norm() < 1e-5 * (1.0 + a.norm()), "k {k}: {a} {b}");
        }
        // A via point on the straight minimum-jerk path at its own time gives
        // that path back.
        let straight = ViaPath::new(x0, xf * minimum_jerk(0.3), xf, 0.3).unwrap();
        for i in 0..=10 {
            let t = f64::from(i) / 10.0;
            assert!((straight.at(t) - xf * minimum_jerk(t)).norm() < 1e-10);
        }
        // A symmetric detour is passed at half time.
        let opt = ViaPath::optimal(x0, Vector3::new(0.5, 0.3, 0.0), xf).unwrap();
        assert!((opt.via_time() - 0.5).abs() < 1e-4, "{}", opt.via_time());
        assert!(ViaPath::new(x0, v, xf, 1.0).is_err());
    }
}

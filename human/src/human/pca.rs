//! Step 5 of §2.3.1, second half: principal component analysis of the aligned
//! samples, with the number of components `q` chosen by explained variance.
//!
//! For `p` samples `S_k` (rows of the data matrix `X`) of dimension `d`: the
//! mean `S̄ = (1/p) Σ S_k`, the thin singular value decomposition
//! `X − S̄ = U Σ Vᵀ`, components `ψ_i` = the rows of `Vᵀ` (unit, orthogonal),
//! variances `λ_i = σ_i² / (p − 1)` (the sample covariance's eigenvalues), in
//! decreasing order. Components whose variance is below `1e-12 · λ₁ + 1e-300`
//! are numerical noise and never kept, so "all components" means the rank of
//! the centred data. Each component's sign is fixed so that its
//! largest-magnitude entry is positive, which makes the result deterministic.
//!
//! - eq. 3, reconstruction: `S = S̄ + Ψ_q b` ([`Pca::reconstruct`]);
//! - eq. 4, projection: `b = Ψ_qᵀ (S − S̄)` ([`Pca::project`]).

use super::HumanError;
use nalgebra::DMatrix;

/// How many components to keep.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Components {
    /// The fewest components whose explained variance adds up to at least this
    /// fraction, in (0, 1] (e.g. 0.95).
    Explained(f64),
    /// At most this many (≥ 1).
    Count(usize),
    /// All components of non-zero variance (the rank of the centred data).
    All,
}

impl Default for Components {
    /// 95 % of the variance.
    fn default() -> Self {
        Self::Explained(0.95)
    }
}

/// A fitted PCA: `q` components of `d`-dimensional data.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Pca {
    /// `S̄`, `d` values.
    pub mean: Vec<f64>,
    /// `ψ_1 … ψ_q`, each `d` values, orthonormal.
    pub components: Vec<Vec<f64>>,
    /// `λ_1 ≥ … ≥ λ_q`, the variance along each kept component.
    pub variances: Vec<f64>,
    /// `λ_i` over the total variance of the data, per kept component.
    pub explained: Vec<f64>,
    /// Total variance of the data (the trace of its covariance).
    pub total_variance: f64,
    /// Number of samples fitted.
    pub samples: usize,
}

impl Pca {
    /// PCA of `data` (`p ≥ 2` rows of equal length `d ≥ 1`, finite), keeping
    /// components as `select` says (at least one, if the data vary at all).
    pub fn fit(data: &[Vec<f64>], select: Components) -> Result<Self, HumanError> {
        let p = data.len();
        if p < 2 {
            return Err(HumanError::TooFewFrames { got: p, need: 2 });
        }
        let d = data[0].len();
        if d == 0 {
            return Err(HumanError::Empty { what: "dimensions" });
        }
        if let Some(row) = data.iter().find(|r| r.len() != d) {
            return Err(HumanError::Mismatch {
                what: "values per sample",
                expected: d,
                got: row.len(),
            });
        }
        match select {
            Components::Explained(f) if !(f > 0.0 && f <= 1.0) => {
                return Err(HumanError::BadOption {
                    field: "explained variance",
                    value: f,
                    allowed: "(0, 1]",
                });
            }
            Components::Count(0) => {
                return Err(HumanError::BadOption {
                    field: "component count",
                    value: 0.0,
                    allowed: "[1, inf)",
                });
            }
            _ => {}
        }
        let mut mean = vec![0.0; d];
        for (k, row) in data.iter().enumerate() {
            for (j, (m, v)) in mean.iter_mut().zip(row).enumerate() {
                if !v.is_finite() {
                    return Err(HumanError::NotFinite {
                        what: "data value",
                        index: k * d + j,
                        value: *v,
                    });
                }
                *m += v;
            }
        }
        for m in &mut mean {
            *m /= p as f64;
        }
        let x = DMatrix::from_fn(p, d, |i, j| data[i][j] - mean[j]);
        let total_variance = x.iter().map(|v| v * v).sum::<f64>() / (p - 1) as f64;
        let svd = x.svd(false, true);
        let Some(v_t) = svd.v_t else {
            return Err(HumanError::BadModel {
                problem: "singular value decomposition failed".into(),
            });
        };
        // Sorted in decreasing order by nalgebra's `svd`.
        let variances_all: Vec<f64> = svd
            .singular_values
            .iter()
            .map(|s| s * s / (p - 1) as f64)
            .collect();
        let top = variances_all.first().copied().unwrap_or(0.0);
        let rank = variances_all
            .iter()
            .take_while(|&&v| v > 1e-12 * top + 1e-300)
            .count();
        let explained_of = |v: f64| {
            if total_variance > 0.0 {
                v / total_variance
            } else {
                0.0
            }
        };
        let q = match select {
            Components::All => rank,
            Components::Count(n) => n.min(rank),
            Components::Explained(f) => {
                let mut sum = 0.0;
                let mut q = rank;
                for (i, &v) in variances_all.iter().take(rank).enumerate() {
                    sum += explained_of(v);
                    if sum >= f - 1e-12 {
                        q = i + 1;
                        break;
                    }
                }
                q
            }
        };
        let components = (0..q)
            .map(|i| {
                let mut c: Vec<f64> = v_t.row(i).iter().copied().collect();
                let big = c
                    .iter()
                    .fold(0.0_f64, |m, v| if v.abs() > m.abs() { *v } else { m });
                if big < 0.0 {
                    c.iter_mut().for_each(|v| *v = -*v);
                }
                c
            })
            .collect();
        let variances: Vec<f64> = variances_all[..q].to_vec();
        Ok(Self {
            mean,
            explained: variances.iter().map(|&v| explained_of(v)).collect(),
            components,
            variances,
            total_variance,
            samples: p,
        })
    }

    /// Dimension `d` of the data.
    pub fn dim(&self) -> usize {
        self.mean.len()
    }

    /// Number `q` of kept components.
    pub fn len(&self) -> usize {
        self.components.len()
    }

    /// True when no component is kept (data without variance).
    pub fn is_empty(&self) -> bool {
        self.components.is_empty()
    }

    /// Sum of [`Pca::explained`].
    pub fn explained_total(&self) -> f64 {
        self.explained.iter().sum()
    }

    /// Eq. 4: `b = Ψ_qᵀ (x − S̄)`.
    pub fn project(&self, x: &[f64]) -> Result<Vec<f64>, HumanError> {
        self.check_len("sample values", x.len(), self.dim())?;
        Ok(self
            .components
            .iter()
            .map(|c| {
                c.iter()
                    .zip(x)
                    .zip(&self.mean)
                    .map(|((c, x), m)| c * (x - m))
                    .sum()
            })
            .collect())
    }

    /// Eq. 3: `S̄ + Ψ_q b`.
    pub fn reconstruct(&self, b: &[f64]) -> Result<Vec<f64>, HumanError> {
        self.check_len("coefficients", b.len(), self.len())?;
        let mut out = self.mean.clone();
        for (c, &bi) in self.components.iter().zip(b) {
            for (o, ci) in out.iter_mut().zip(c) {
                *o += bi * ci;
            }
        }
        Ok(out)
    }

    /// Checks a (deserialised) model: lengths consistent, values finite,
    /// components of unit length (within 1e-6), variances non-negative and
    /// decreasing.
    pub fn validate(&self) -> Result<(), HumanError> {
        let bad = |problem: String| Err(HumanError::BadModel { problem });
        let d = self.dim();
        if d == 0 {
            return bad("PCA mean is empty".into());
        }
        if self.variances.len() != self.len() || self.explained.len() != self.len() {
            return bad(format!(
                "PCA has {} components, {} variances, {} explained fractions",
                self.len(),
                self.variances.len(),
                self.explained.len()
            ));
        }
        for (i, c) in self.components.iter().enumerate() {
            if c.len() != d {
                return bad(format!(
                    "PCA component {i} has {} values, the mean {d}",
                    c.len()
                ));
            }
            let n: f64 = c.iter().map(|v| v * v).sum::<f64>().sqrt();
            if !((n - 1.0).abs() < 1e-6) {
                return bad(format!("PCA component {i} has length {n}, not 1"));
            }
        }
        if !self
            .mean
            .iter()
            .chain(&self.variances)
            .chain(&self.explained)
            .all(|v| v.is_finite())
        {
            return bad("PCA holds a non-finite value".into());
        }
        if self.variances.iter().any(|v| *v < 0.0) || self.variances.windows(2).any(|w| w[1] > w[0])
        {
            return bad("PCA variances are not non-negative and decreasing".into());
        }
        Ok(())
    }

    fn check_len(&self, what: &'static str, got: usize, expected: usize) -> Result<(), HumanError> {
        if got == expected {
            Ok(())
        } else {
            Err(HumanError::Mismatch {
                what,
                expected,
                got,
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// `p` samples in `d` dimensions, from `k` latent factors of decreasing
    /// strength plus a little isotropic noise.
    fn data(rng: &mut ChaCha8Rng, p: usize, d: usize, k: usize, noise: f64) -> Vec<Vec<f64>> {
        let dirs: Vec<Vec<f64>> = (0..k)
            .map(|_| (0..d).map(|_| rng.random_range(-1.0..1.0)).collect())
            .collect();
        (0..p)
            .map(|_| {
                let mut x: Vec<f64> = (0..d)
                    .map(|j| 0.1 * j as f64 + noise * rng.random_range(-1.0..1.0))
                    .collect();
                for (f, dir) in dirs.iter().enumerate() {
                    let a = rng.random_range(-1.0..1.0) / (f + 1) as f64;
                    for (xi, di) in x.iter_mut().zip(dir) {
                        *xi += a * di;
                    }
                }
                x
            })
            .collect()
    }

    #[test]
    fn all_components_reconstruct_exactly() {
        let mut rng = ChaCha8Rng::seed_from_u64(21);
        // More dimensions than samples (as trajectories have) and fewer.
        for (p, d) in [(12, 40), (40, 12)] {
            let x = data(&mut rng, p, d, 3, 0.05);
            let pca = Pca::fit(&x, Components::All).unwrap();
            assert_eq!(pca.len(), (p - 1).min(d));
            assert!((pca.explained_total() - 1.0).abs() < 1e-12);
            let mut worst: f64 = 0.0;
            for row in &x {
                let b = pca.project(row).unwrap();
                let back = pca.reconstruct(&b).unwrap();
                for (u, v) in row.iter().zip(&back) {
                    worst = worst.max((u - v).abs());
                }
            }
            assert!(worst < 1e-12, "p {p} d {d}: {worst}");
            // Components orthonormal.
            for (i, a) in pca.components.iter().enumerate() {
                for (j, b) in pca.components.iter().enumerate() {
                    let dot: f64 = a.iter().zip(b).map(|(a, b)| a * b).sum();
                    assert!((dot - if i == j { 1.0 } else { 0.0 }).abs() < 1e-12);
                }
            }
            pca.validate().unwrap();
        }
    }

    #[test]
    fn explained_variance_picks_q() {
        let mut rng = ChaCha8Rng::seed_from_u64(22);
        let x = data(&mut rng, 60, 30, 3, 0.01);
        let pca = Pca::fit(&x, Components::Explained(0.95)).unwrap();
        // Three latent factors carry nearly everything.
        assert!(
            pca.len() <= 3 && pca.explained_total() >= 0.95,
            "{:?}",
            pca.explained
        );
        assert!(pca.explained.windows(2).all(|w| w[0] >= w[1]));
        let full = Pca::fit(&x, Components::All).unwrap();
        let mut cum = 0.0;
        for (i, e) in full.explained.iter().enumerate() {
            cum += e;
            if i + 1 < pca.len() {
                assert!(cum < 0.95);
            }
        }
        assert_eq!(Pca::fit(&x, Components::Count(2)).unwrap().len(), 2);
        // Variances are those of the sample covariance along each component.
        let b: Vec<f64> = x.iter().map(|r| full.project(r).unwrap()[0]).collect();
        let var = b.iter().map(|v| v * v).sum::<f64>() / (b.len() - 1) as f64;
        assert!((var - full.variances[0]).abs() < 1e-10 * var);
        // Deterministic, and serialisable.
        assert_eq!(Pca::fit(&x, Components::Explained(0.95)).unwrap(), pca);
        let json = serde_json::to_string(&pca).unwrap();
        assert_eq!(serde_json::from_str::<Pca>(&json).unwrap(), pca);
    }

    #[test]
    fn bad_input() {
        assert!(Pca::fit(&[vec![1.0]], Components::All).is_err());
        assert!(Pca::fit(&[vec![1.0], vec![1.0, 2.0]], Components::All).is_err());
        assert!(Pca::fit(&[vec![1.0], vec![f64::NAN]], Components::All).is_err());
        assert!(Pca::fit(&[vec![1.0], vec![2.0]], Components::Explained(1.5)).is_err());
        // Constant data: no components; the mean reconstructs.
        let pca = Pca::fit(&[vec![1.0, 2.0], vec![1.0, 2.0]], Components::All).unwrap();
        assert!(pca.is_empty());
        assert_eq!(pca.reconstruct(&[]).unwrap(), [1.0, 2.0]);
        assert!(pca.project(&[1.0]).is_err());
        let mut broken = Pca::fit(&[vec![1.0, 2.0], vec![2.0, 2.0]], Components::All).unwrap();
        broken.components[0][0] = 2.0;
        assert!(broken.validate().is_err());
    }
}

//! Step 4 of §2.3.1: alignment by rotation and scale, and the fit of a shape to a
//! requested start and end (§2.4, last paragraph).
//!
//! # Direction paths (chains)
//! A [`Similarity`] acts on a [`DirectionPath`] in two steps. *Scale*: for every
//! link, the reference direction is the link's direction at the first sample
//! `r`; every other direction `û` at angle `α` from `r` is moved along the great
//! circle from `r` through `û` to angle `s·α` (the paper's "shift each direction
//! vector in the direction of the arc length … multiplying the arc length θ with
//! a scale factor s"). *Rotation*: every vector is multiplied by
//! `R = Rx(θx) Ry(θy) Rz(θz)`. The two steps commute (scaling about the first
//! sample is rotation-equivariant), so the inverse is `(Rᵀ, 1/s)`.
//!
//! [`fit_directions`] finds `θx, θy, θz, s` that bring a source path onto a
//! target path, minimising `Σ |R·S_s(û) − v̂|²` over corresponding vectors: the
//! squared chord, `2 − 2 cos` of the eq. 2 angle, a smooth stand-in for the
//! mean angle of eq. 1 with the same minimum when the paths match, and the
//! criterion whose minimiser over one direction is the normalised sum the paper
//! uses as the mean. Starting from the best rotation without scale (Kabsch's
//! closed form, so that large rotations do not trap the descent), the
//! parameters descend by Levenberg–Marquardt steps — gradient descent damped
//! toward Gauss–Newton, which takes a handful of steps where plain gradient
//! descent takes hundreds; rotation steps are taken as small rotations about
//! x, y, z on the left of `R` (at `R = I` these are `θx, θy, θz`), which avoids
//! gimbal lock, and the result is reported as the angles of `R = Rx Ry Rz`.
//!
//! [`align_directions`] aligns a set of paths to their mean (§2.3.1): the mean is
//! initialised with one sample (`reference`), every path is fitted to it, the
//! new mean is the normalised sum of the fitted paths' corresponding vectors,
//! brought back onto the previous mean by one more fit (so that the mean cannot
//! drift in rotation or shrink in scale), and the cycle repeats until no mean
//! vector moves by more than `tolerance` radians.
//!
//! # Point paths
//! The geometric analogue about the start point: `p' = p₀ + s·R·(p − p₀)`. The
//! best rotation and scale between two paths (both taken relative to their
//! starts) have a closed form (Kabsch/Umeyama), which [`fit_points`] uses;
//! [`align_points`] iterates the mean as for directions, with the paths moved to
//! start at the origin and the tolerance relative to the mean's RMS size.
//!
//! # Fitting to a start and end
//! [`fit_directions_to_endpoints`] fits only the first and last sample of a shape
//! to requested start and end directions (least squares, as above) and applies
//! the transform to the whole shape. [`fit_points_to_endpoints`] is exact: the
//! scale is the ratio of start-to-end distances, the rotation the smallest one
//! turning the shape's start-to-end vector onto the requested one (about z only
//! for [`RotationFreedom::AboutZ`]).

use super::HumanError;
use super::directions::{DirectionPath, angle_between};
use nalgebra::{Matrix3, Matrix4, Rotation3, Vector3, Vector4};

/// Which rotations alignment may use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RotationFreedom {
    /// Any rotation `Rx Ry Rz` (3D data).
    #[default]
    Full,
    /// Rotation about z only (`θx = θy = 0`): 2D data in the xy plane stays in it.
    AboutZ,
}

/// Settings of alignment.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AlignOptions {
    /// Which rotations may be used. Default [`RotationFreedom::Full`].
    pub rotation: RotationFreedom,
    /// Whether to scale (else `s = 1`). Default true.
    pub scale: bool,
    /// Most mean re-estimations, ≥ 1. Default 100.
    pub max_iterations: usize,
    /// Convergence: largest change of a mean vector, radians (points: relative
    /// to the mean's RMS size), in (0, 0.1]. Default 1e-9.
    pub tolerance: f64,
    /// The sample that initialises the mean. Default 0.
    pub reference: usize,
    /// Most descent steps of one pairwise fit, ≥ 1. Default 200.
    pub max_fit_iterations: usize,
    /// The largest scale a direction fit may use, and the smallest its
    /// inverse (`None`: unbounded, the paper's). Bounds how far a placement
    /// may stretch a shape's turning to meet a requested start and end.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_scale: Option<f64>,
}

impl Default for AlignOptions {
    fn default() -> Self {
        Self {
            rotation: RotationFreedom::Full,
            scale: true,
            max_iterations: 100,
            tolerance: 1e-9,
            reference: 0,
            max_fit_iterations: 200,
            max_scale: None,
        }
    }
}

impl AlignOptions {
    /// Checks the ranges documented on the fields.
    pub fn validate(&self) -> Result<(), HumanError> {
        if !(self.tolerance > 0.0 && self.tolerance <= 0.1) {
            return Err(HumanError::BadOption {
                field: "tolerance",
                value: self.tolerance,
                allowed: "(0, 0.1]",
            });
        }
        if self.max_iterations == 0 || self.max_fit_iterations == 0 {
            return Err(HumanError::BadOption {
                field: "max_iterations / max_fit_iterations",
                value: self.max_iterations.min(self.max_fit_iterations) as f64,
                allowed: "[1, inf)",
            });
        }
        if let Some(m) = self.max_scale
            && !(m >= 1.0 && m.is_finite())
        {
            return Err(HumanError::BadOption {
                field: "max_scale",
                value: m,
                allowed: "[1, inf)",
            });
        }
        Ok(())
    }
}

/// A rotation `R = Rx(θx) Ry(θy) Rz(θz)` and a scale `s` (see the
/// [module documentation](self) for how they act on paths).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Similarity {
    /// `[θx, θy, θz]`, radians; `θy` in [−π/2, π/2].
    pub angles: [f64; 3],
    /// Scale factor, > 0.
    pub scale: f64,
}

impl Default for Similarity {
    fn default() -> Self {
        Self::IDENTITY
    }
}

/// `Rx(a) Ry(b) Rz(c)`.
pub fn rotation_xyz(angles: [f64; 3]) -> Rotation3<f64> {
    let [a, b, c] = angles;
    Rotation3::from_axis_angle(&Vector3::x_axis(), a)
        * Rotation3::from_axis_angle(&Vector3::y_axis(), b)
        * Rotation3::from_axis_angle(&Vector3::z_axis(), c)
}

/// The angles `[a, b, c]` with `R = Rx(a) Ry(b) Rz(c)`, `b` in [−π/2, π/2] (at
/// `b = ±π/2`, `a = 0`).
fn xyz_angles(r: &Rotation3<f64>) -> [f64; 3] {
    let m = r.matrix();
    let b = m[(0, 2)].clamp(-1.0, 1.0).asin();
    if b.cos() > 1e-12 {
        [
            (-m[(1, 2)]).atan2(m[(2, 2)]),
            b,
            (-m[(0, 1)]).atan2(m[(0, 0)]),
        ]
    } else {
        [0.0, b, m[(1, 0)].atan2(m[(1, 1)])]
    }
}

impl Similarity {
    /// No rotation, scale 1.
    pub const IDENTITY: Self = Self {
        angles: [0.0; 3],
        scale: 1.0,
    };

    /// The similarity of rotation `r` and scale `scale`.
    pub fn new(r: &Rotation3<f64>, scale: f64) -> Self {
        Self {
            angles: xyz_angles(r),
            scale,
        }
    }

    /// `R = Rx(θx) Ry(θy) Rz(θz)`.
    pub fn rotation(&self) -> Rotation3<f64> {
        rotation_xyz(self.angles)
    }

    /// The inverse transform: `(Rᵀ, 1/s)`.
    pub fn inverse(&self) -> Self {
        Self::new(&self.rotation().inverse(), 1.0 / self.scale)
    }

    /// Angle of the rotation, radians in [0, π].
    pub fn rotation_angle(&self) -> f64 {
        self.rotation().angle()
    }

    /// The path scaled about each link's first direction and rotated.
    pub fn apply_directions(&self, path: &DirectionPath) -> DirectionPath {
        let r = self.rotation();
        let refs: Vec<Vector3<f64>> = path.sample(0).to_vec();
        path.map(|_, j, u| r * scale_about(u, &refs[j], self.scale))
    }

    /// The points scaled and rotated about the first: `p₀ + s·R·(p − p₀)`.
    pub fn apply_points(&self, points: &[Vector3<f64>]) -> Vec<Vector3<f64>> {
        let Some(&p0) = points.first() else {
            return Vec::new();
        };
        let r = self.rotation();
        points
            .iter()
            .map(|p| p0 + r * (p - p0) * self.scale)
            .collect()
    }
}

/// `u` moved along the great circle from `r` to `s` times its angle from `r`
/// (unchanged when `u` is `r` or opposite to it).
fn scale_about(u: &Vector3<f64>, r: &Vector3<f64>, s: f64) -> Vector3<f64> {
    let (alpha, e) = arc(u, r);
    if alpha == 0.0 {
        return *u;
    }
    r * (s * alpha).cos() + e * (s * alpha).sin()
}

/// Angle of `u` from `r` and the unit tangent at `r` toward `u` (angle 0 when
/// undefined: `u` at `r` or opposite).
fn arc(u: &Vector3<f64>, r: &Vector3<f64>) -> (f64, Vector3<f64>) {
    let t = u - r * u.dot(r);
    let n = t.norm();
    if n < 1e-15 {
        return (0.0, Vector3::zeros());
    }
    (angle_between(u, r), t / n)
}

/// One term of the direction fit: source vector decomposed about its reference,
/// and its target.
struct Term {
    r: Vector3<f64>,
    e: Vector3<f64>,
    alpha: f64,
    u: Vector3<f64>,
    target: Vector3<f64>,
}

impl Term {
    /// `S_s(û)` and `s · dS_s(û)/ds`.
    fn scaled(&self, s: f64) -> (Vector3<f64>, Vector3<f64>) {
        if self.alpha == 0.0 {
            return (self.u, Vector3::zeros());
        }
        let (sin, cos) = (s * self.alpha).sin_cos();
        (
            self.r * cos + self.e * sin,
            (self.e * cos - self.r * sin) * (s * self.alpha),
        )
    }
}

fn cost(terms: &[Term], r: &Rotation3<f64>, s: f64) -> f64 {
    terms
        .iter()
        .map(|t| (r * t.scaled(s).0 - t.target).norm_squared())
        .sum()
}

/// The best proper rotation taking vectors `a` onto `b` in the least-squares
/// sense (Kabsch), or about z only.
pub(crate) fn best_rotation(
    pairs: impl Iterator<Item = (Vector3<f64>, Vector3<f64>)>,
    freedom: RotationFreedom,
) -> Rotation3<f64> {
    let mut h = Matrix3::zeros();
    let (mut sin, mut cos) = (0.0, 0.0);
    for (a, b) in pairs {
        h += a * b.transpose();
        sin += a.x * b.y - a.y * b.x;
        cos += a.x * b.x + a.y * b.y;
    }
    match freedom {
        RotationFreedom::AboutZ => Rotation3::from_axis_angle(&Vector3::z_axis(), sin.atan2(cos)),
        RotationFreedom::Full => {
            let svd = h.svd(true, true);
            match (svd.u, svd.v_t) {
                (Some(u), Some(v_t)) => {
                    let v = v_t.transpose();
                    let d = (v * u.transpose()).determinant().signum();
                    let m = v * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, d)) * u.transpose();
                    Rotation3::from_matrix(&m)
                }
                _ => Rotation3::identity(),
            }
        }
    }
}

fn same_shape(a: &DirectionPath, b: &DirectionPath) -> Result<(), HumanError> {
    if a.samples() != b.samples() || a.links() != b.links() {
        return Err(HumanError::Mismatch {
            what: "direction vectors of the paths (samples × links)",
            expected: b.samples() * b.links(),
            got: a.samples() * a.links(),
        });
    }
    Ok(())
}

/// The similarity that best brings direction path `source` onto `target` (same
/// samples and links), see the [module documentation](self).
pub fn fit_directions(
    source: &DirectionPath,
    target: &DirectionPath,
    opts: &AlignOptions,
) -> Result<Similarity, HumanError> {
    opts.validate()?;
    same_shape(source, target)?;
    let refs = source.sample(0);
    let terms: Vec<Term> = source
        .as_slice()
        .iter()
        .zip(target.as_slice())
        .enumerate()
        .map(|(k, (u, v))| {
            let r = refs[k % source.links()];
            let (alpha, e) = arc(u, &r);
            Term {
                r,
                e,
                alpha,
                u: *u,
                target: *v,
            }
        })
        .collect();
    let mut rot = best_rotation(terms.iter().map(|t| (t.u, t.target)), opts.rotation);
    let mut log_s = 0.0_f64;
    let mut c = cost(&terms, &rot, 1.0);
    let mut lambda = 1e-3;
    let active = [
        opts.rotation == RotationFreedom::Full,
        opts.rotation == RotationFreedom::Full,
        true,
        opts.scale,
    ];
    for _ in 0..opts.max_fit_iterations {
        if c < 1e-30 {
            break;
        }
        let s = log_s.exp();
        let mut jtj = Matrix4::<f64>::zeros();
        let mut jte = Vector4::<f64>::zeros();
        for t in &terms {
            let (w, dw) = t.scaled(s);
            let v = rot * w;
            let e = v - t.target;
            let cols = [
                Vector3::x().cross(&v),
                Vector3::y().cross(&v),
                Vector3::z().cross(&v),
                rot * dw,
            ];
            for a in 0..4 {
                if !active[a] {
                    continue;
                }
                jte[a] += cols[a].dot(&e);
                for b in 0..4 {
                    if active[b] {
                        jtj[(a, b)] += cols[a].dot(&cols[b]);
                    }
                }
            }
        }
        let mut improved = false;
        while lambda < 1e12 {
            let mut m = jtj;
            for a in 0..4 {
                m[(a, a)] = if active[a] {
                    jtj[(a, a)] * (1.0 + lambda) + 1e-15
                } else {
                    1.0
                };
            }
            let Some(ch) = m.cholesky() else {
                lambda *= 10.0;
                continue;
            };
            let delta = -ch.solve(&jte);
            let omega = Vector3::new(delta[0], delta[1], delta[2]);
            let new_rot = Rotation3::new(omega) * rot;
            let bound = opts.max_scale.map_or(f64::INFINITY, f64::ln);
            let new_log_s = (log_s + delta[3]).clamp(-bound, bound);
            let new_c = cost(&terms, &new_rot, new_log_s.exp());
            if new_c < c {
                let step = delta.amax();
                let gain = c - new_c;
                rot = new_rot;
                log_s = new_log_s;
                c = new_c;
                lambda = (lambda * 0.3).max(1e-12);
                improved = step > 1e-13 && gain > 1e-15 * c.max(1e-300);
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
    }
    Ok(Similarity::new(&rot, log_s.exp()))
}

/// The result of aligning a set of paths to their mean.
#[derive(Debug, Clone, PartialEq)]
pub struct Alignment<P> {
    /// The converged mean path.
    pub mean: P,
    /// For each input path, the transform that brings it onto the mean.
    pub transforms: Vec<Similarity>,
    /// Each input path after its transform (point paths moved to start at the
    /// origin).
    pub aligned: Vec<P>,
    /// Mean re-estimations done.
    pub iterations: usize,
    /// Whether the mean changed by less than the tolerance in the last one.
    pub converged: bool,
    /// The last change of the mean (radians; points: relative to its size).
    pub mean_change: f64,
}

/// The normalised sum of corresponding vectors.
fn direction_mean(paths: &[DirectionPath]) -> Result<DirectionPath, HumanError> {
    let first = paths.first().ok_or(HumanError::Empty { what: "paths" })?;
    let mut sum = vec![Vector3::zeros(); first.as_slice().len()];
    for p in paths {
        for (s, v) in sum.iter_mut().zip(p.as_slice()) {
            *s += v;
        }
    }
    DirectionPath::new(first.samples(), first.links(), sum)
}

/// Aligns direction paths (all of the same samples and links) to their mean by
/// rotation and scale, re-estimating the mean until it converges (§2.3.1 step 4;
/// see the [module documentation](self)).
pub fn align_directions(
    paths: &[DirectionPath],
    opts: &AlignOptions,
) -> Result<Alignment<DirectionPath>, HumanError> {
    opts.validate()?;
    let Some(reference) = paths.get(opts.reference) else {
        return Err(HumanError::Mismatch {
            what: "reference sample below the number of paths",
            expected: paths.len(),
            got: opts.reference,
        });
    };
    for p in paths {
        same_shape(p, reference)?;
    }
    let mut mean = reference.clone();
    let mut change = f64::INFINITY;
    let mut iterations = 0;
    while iterations < opts.max_iterations {
        iterations += 1;
        let aligned = paths
            .iter()
            .map(|p| fit_directions(p, &mean, opts).map(|t| t.apply_directions(p)))
            .collect::<Result<Vec<_>, _>>()?;
        let new = direction_mean(&aligned)?;
        let gauge = fit_directions(&new, &mean, opts)?;
        let new = gauge.apply_directions(&new);
        change = new
            .as_slice()
            .iter()
            .zip(mean.as_slice())
            .map(|(a, b)| angle_between(a, b))
            .fold(0.0, f64::max);
        mean = new;
        if change < opts.tolerance {
            break;
        }
    }
    let transforms = paths
        .iter()
        .map(|p| fit_directions(p, &mean, opts))
        .collect::<Result<Vec<_>, _>>()?;
    let aligned = paths
        .iter()
        .zip(&transforms)
        .map(|(p, t)| t.apply_directions(p))
        .collect();
    Ok(Alignment {
        mean,
        transforms,
        aligned,
        iterations,
        converged: change < opts.tolerance,
        mean_change: change,
    })
}

/// The closed-form best rotation and scale about the start points bringing point
/// path `source` onto `target` (same length), see the
/// [module documentation](self).
pub fn fit_points(
    source: &[Vector3<f64>],
    target: &[Vector3<f64>],
    opts: &AlignOptions,
) -> Result<Similarity, HumanError> {
    if source.len() != target.len() || source.is_empty() {
        return Err(HumanError::Mismatch {
            what: "points of the paths",
            expected: target.len(),
            got: source.len(),
        });
    }
    let (p0, q0) = (source[0], target[0]);
    let pairs = || source.iter().zip(target).map(|(p, q)| (p - p0, q - q0));
    let rot = best_rotation(pairs(), opts.rotation);
    let scale = if opts.scale {
        let (num, den) = pairs().fold((0.0, 0.0), |(n, d), (p, q)| {
            (n + q.dot(&(rot * p)), d + p.norm_squared())
        });
        if den > 0.0 && num > 0.0 {
            num / den
        } else {
            1.0
        }
    } else {
        1.0
    };
    Ok(Similarity::new(&rot, scale))
}

fn rms(points: &[Vector3<f64>]) -> f64 {
    (points.iter().map(|p| p.norm_squared()).sum::<f64>() / points.len().max(1) as f64).sqrt()
}

/// Aligns point paths (all of the same length) to their mean by rotation and
/// scale about the start point, re-estimating the mean until it converges. The
/// aligned paths and the mean start at the origin; the mean keeps the scale of
/// the reference path.
pub fn align_points(
    paths: &[Vec<Vector3<f64>>],
    opts: &AlignOptions,
) -> Result<Alignment<Vec<Vector3<f64>>>, HumanError> {
    opts.validate()?;
    let Some(reference) = paths.get(opts.reference) else {
        return Err(HumanError::Mismatch {
            what: "reference sample below the number of paths",
            expected: paths.len(),
            got: opts.reference,
        });
    };
    let centred: Vec<Vec<Vector3<f64>>> = paths
        .iter()
        .map(|p| {
            if p.len() != reference.len() || p.is_empty() {
                return Err(HumanError::Mismatch {
                    what: "points of the paths",
                    expected: reference.len(),
                    got: p.len(),
                });
            }
            Ok(p.iter().map(|q| q - p[0]).collect())
        })
        .collect::<Result<_, _>>()?;
    let mut mean = centred[opts.reference].clone();
    let size = rms(&mean);
    if !(size > 0.0) {
        return Err(HumanError::DegenerateShape { distance: size });
    }
    let mut change = f64::INFINITY;
    let mut iterations = 0;
    while iterations < opts.max_iterations {
        iterations += 1;
        let mut sum = vec![Vector3::zeros(); mean.len()];
        for p in &centred {
            let t = fit_points(p, &mean, opts)?;
            for (s, q) in sum.iter_mut().zip(t.apply_points(p)) {
                *s += q;
            }
        }
        let new: Vec<Vector3<f64>> = sum.iter().map(|s| s / centred.len() as f64).collect();
        let gauge = fit_points(&new, &mean, opts)?;
        let new = gauge.apply_points(&new);
        change = new
            .iter()
            .zip(&mean)
            .map(|(a, b)| (a - b).norm())
            .fold(0.0, f64::max)
            / rms(&mean).max(f64::MIN_POSITIVE);
        mean = new;
        if change < opts.tolerance {
            break;
        }
    }
    let transforms = centred
        .iter()
        .map(|p| fit_points(p, &mean, opts))
        .collect::<Result<Vec<_>, _>>()?;
    let aligned = centred
        .iter()
        .zip(&transforms)
        .map(|(p, t)| t.apply_points(p))
        .collect();
    Ok(Alignment {
        mean,
        transforms,
        aligned,
        iterations,
        converged: change < opts.tolerance,
        mean_change: change,
    })
}

/// Fits direction shape `shape` to requested first-sample directions `start` and
/// last-sample directions `end` (one per link): the similarity that best brings
/// the shape's first and last samples onto them, and the whole shape under it.
pub fn fit_directions_to_endpoints(
    shape: &DirectionPath,
    start: &[Vector3<f64>],
    end: &[Vector3<f64>],
    opts: &AlignOptions,
) -> Result<(Similarity, DirectionPath), HumanError> {
    let links = shape.links();
    if start.len() != links || end.len() != links {
        return Err(HumanError::Mismatch {
            what: "start and end directions (one per link)",
            expected: links,
            got: start.len().min(end.len()),
        });
    }
    let ends = shape.select_samples(&[0, shape.samples() - 1])?;
    let target = DirectionPath::new(2, links, start.iter().chain(end).copied().collect())?;
    let t = fit_directions(&ends, &target, opts)?;
    Ok((t, t.apply_directions(shape)))
}

/// Fits point shape `shape` to requested `start` and `end` exactly (see the
/// [module documentation](self)): the similarity, and the shape under it moved
/// to begin at `start`.
pub fn fit_points_to_endpoints(
    shape: &[Vector3<f64>],
    start: &Vector3<f64>,
    end: &Vector3<f64>,
    opts: &AlignOptions,
) -> Result<(Similarity, Vec<Vector3<f64>>), HumanError> {
    let (Some(first), Some(last)) = (shape.first(), shape.last()) else {
        return Err(HumanError::Empty { what: "points" });
    };
    let d = last - first;
    let want = end - start;
    let rot = match opts.rotation {
        RotationFreedom::AboutZ => {
            if d.xy().norm() < 1e-12 * d.norm().max(1.0) {
                return Err(HumanError::DegenerateShape {
                    distance: d.xy().norm(),
                });
            }
            let angle = want.y.atan2(want.x) - d.y.atan2(d.x);
            Rotation3::from_axis_angle(&Vector3::z_axis(), angle)
        }
        RotationFreedom::Full => {
            if !(d.norm() > 0.0) {
                return Err(HumanError::DegenerateShape { distance: d.norm() });
            }
            Rotation3::rotation_between(&d, &want).unwrap_or_else(|| {
                // Opposite directions: half a turn about an axis across `d`.
                let axis = d.cross(&Vector3::x());
                let axis = if axis.norm() > 1e-6 * d.norm() {
                    axis
                } else {
                    d.cross(&Vector3::y())
                };
                Rotation3::new(axis.normalize() * std::f64::consts::PI)
            })
        }
    };
    let scale = if opts.scale {
        let dn = match opts.rotation {
            RotationFreedom::AboutZ => d.xy().norm(),
            RotationFreedom::Full => d.norm(),
        };
        let wn = match opts.rotation {
            RotationFreedom::AboutZ => want.xy().norm(),
            RotationFreedom::Full => want.norm(),
        };
        wn / dn
    } else {
        1.0
    };
    let t = Similarity::new(&rot, scale);
    let points = t
        .apply_points(shape)
        .iter()
        .map(|p| p - first + start)
        .collect();
    Ok((t, points))
}

#[cfg(test)]
mod tests;

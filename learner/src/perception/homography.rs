//! Plane-to-plane projective maps, and the paper's image ↔ table mapping through
//! the four workspace corners (§3.3).
//!
//! A pinhole camera maps a plane in the world to its image by a homography: a 3 × 3
//! matrix `H` acting on homogeneous points, `(u, v) = (x', y') / w'` with
//! `(x', y', w') = H · (x, y, 1)`. Four point pairs, no three collinear, fix it. The
//! paper "interpolates between" the image positions of the workspace's four
//! corners; the homography is that interpolation made exact for a camera without
//! lens distortion (bilinear interpolation is not: it bends straight table lines
//! that a pinhole keeps straight, and its inverse is a quadratic). No camera model
//! is needed.

use nalgebra::{DMatrix, Matrix3, SVD, Vector3};
use serde::{Deserialize, Serialize};

/// A point in a plane, `[x, y]`: metres on the table, pixels in an image (`u`
/// right, `v` down, pixel centres at `+0.5`; see [`super::image`]).
pub type Point = [f64; 2];

/// Three points are collinear when twice the area of their triangle is at most this
/// fraction of the squared largest distance between any two points of the set.
pub const COLLINEAR_TOLERANCE: f64 = 1e-9;

/// A matrix is singular when its smallest singular value is at most this fraction
/// of its largest.
pub const SINGULAR_TOLERANCE: f64 = 1e-12;

/// `w'` counts as zero (the point maps to infinity) when it is at most this many
/// ulps of the terms it sums.
const W_ULPS: f64 = 16.0;

/// Point sets and matrices that determine no homography.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum HomographyError {
    /// A coordinate is NaN or infinite.
    #[error("{set} point {index} has a non-finite coordinate ({value})")]
    NonFinite {
        /// Which set: `"src"`, `"dst"`, `"table"`, `"image"` or `"matrix"`.
        set: &'static str,
        /// Index of the point (of the entry, row-major, for a matrix).
        index: usize,
        /// The coordinate.
        value: f64,
    },
    /// Source and destination differ in length.
    #[error("{src} source points but {dst} destination points")]
    LengthMismatch {
        /// Number of source points.
        src: usize,
        /// Number of destination points.
        dst: usize,
    },
    /// Fewer than four point pairs.
    #[error("a homography needs at least 4 point pairs, got {count}")]
    TooFewPoints {
        /// Number of pairs given.
        count: usize,
    },
    /// Three of four points lie on one line (or coincide), within
    /// [`COLLINEAR_TOLERANCE`].
    #[error("{set} points {indices:?} are collinear")]
    Collinear {
        /// Which set.
        set: &'static str,
        /// The three points.
        indices: [usize; 3],
    },
    /// More than four pairs, but not enough in general position (e.g. all on one
    /// line): the least-squares system has more than one solution.
    #[error(
        "the {count} point pairs do not determine a homography (singular value ratio {ratio:e})"
    )]
    Underdetermined {
        /// Number of pairs.
        count: usize,
        /// Second-smallest over largest singular value of the system.
        ratio: f64,
    },
    /// The matrix (given or fitted) is not invertible within
    /// [`SINGULAR_TOLERANCE`].
    #[error("homography matrix is singular (smallest/largest singular value {ratio:e})")]
    Singular {
        /// Smallest over largest singular value.
        ratio: f64,
    },
    /// One point of four lies inside the triangle of the other three: they are not
    /// the corners of a quadrilateral.
    #[error("{set} point {index} is inside the triangle of the other three corners")]
    NotConvex {
        /// Which set.
        set: &'static str,
        /// The inner point.
        index: usize,
    },
    /// The corners do not go round the image in the order they go round the table
    /// (e.g. two image corners swapped): no camera sees the table like this; the map
    /// would fold the workspace across the horizon.
    #[error("table and image corners do not correspond in the same order around the quadrilateral")]
    Folded,
}

/// A plane projective map, stored as a 3 × 3 matrix scaled to unit Frobenius norm
/// with a non-negative bottom-right entry (a homography is defined up to scale).
/// Always invertible.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Homography {
    m: Matrix3<f64>,
}

impl Homography {
    /// The identity map.
    pub fn identity() -> Self {
        Self::normalised(Matrix3::identity())
    }

    /// The map of `matrix` (acting on column vectors `(x, y, 1)`), once it is finite
    /// and invertible.
    pub fn from_matrix(matrix: Matrix3<f64>) -> Result<Self, HomographyError> {
        // Row-major index, as the error documents.
        for row in 0..3 {
            for col in 0..3 {
                let value = matrix[(row, col)];
                if !value.is_finite() {
                    return Err(HomographyError::NonFinite {
                        set: "matrix",
                        index: 3 * row + col,
                        value,
                    });
                }
            }
        }
        let sv = matrix.singular_values();
        let (max, min) = (sv.max(), sv.min());
        if min <= SINGULAR_TOLERANCE * max {
            let ratio = if max > 0.0 { min / max } else { 0.0 };
            return Err(HomographyError::Singular { ratio });
        }
        Ok(Self::normalised(matrix))
    }

    /// The matrix (unit Frobenius norm, bottom-right entry ≥ 0).
    pub fn matrix(&self) -> &Matrix3<f64> {
        &self.m
    }

    /// The exact map taking `src[i]` to `dst[i]` for all four `i`. Fails when a
    /// coordinate is not finite or three points of either set are collinear (see
    /// [`COLLINEAR_TOLERANCE`]). Any two such quadruples determine exactly one
    /// homography; it may map part of the plane to infinity (e.g. when the
    /// quadruples are ordered differently around their quadrilaterals —
    /// [`FourCornerMap`] rejects that).
    ///
    /// Method: after Hartley normalisation of each set, the map from the projective
    /// basis `e1, e2, e3, (1, 1, 1)` to each quadruple (one 3 × 3 LU solve each);
    /// then `dst ∘ src⁻¹`. Unlike the 8 × 8 DLT with `h33 = 1` it also covers maps
    /// that send the source centroid to infinity.
    pub fn from_correspondences(
        src: &[Point; 4],
        dst: &[Point; 4],
    ) -> Result<Self, HomographyError> {
        check_finite(src, "src")?;
        check_finite(dst, "dst")?;
        check_no_three_collinear(src, "src")?;
        check_no_three_collinear(dst, "dst")?;
        let (ts, td) = (normaliser(src), normaliser(dst));
        let basis_src = basis_map(&ts.apply_all(src)).ok_or(HomographyError::Collinear {
            set: "src",
            indices: [0, 1, 2],
        })?;
        let basis_dst = basis_map(&td.apply_all(dst)).ok_or(HomographyError::Collinear {
            set: "dst",
            indices: [0, 1, 2],
        })?;
        let src_to_basis = basis_src
            .try_inverse()
            .ok_or(HomographyError::Singular { ratio: 0.0 })?;
        Self::from_matrix(td.inverse() * basis_dst * src_to_basis * ts.matrix())
    }

    /// The least-squares map taking `src[i]` towards `dst[i]` for `n ≥ 4` pairs:
    /// the normalised DLT (Hartley normalisation of each set, then the right
    /// singular vector of the smallest singular value of the `2n × 9` system). It
    /// minimises an algebraic error, which for well-spread points is close to the
    /// image distance. Four pairs give the exact map of
    /// [`Homography::from_correspondences`].
    pub fn from_points(src: &[Point], dst: &[Point]) -> Result<Self, HomographyError> {
        if src.len() != dst.len() {
            return Err(HomographyError::LengthMismatch {
                src: src.len(),
                dst: dst.len(),
            });
        }
        let count = src.len();
        if count < 4 {
            return Err(HomographyError::TooFewPoints { count });
        }
        check_finite(src, "src")?;
        check_finite(dst, "dst")?;
        if let (Ok(s), Ok(d)) = (<&[Point; 4]>::try_from(src), <&[Point; 4]>::try_from(dst)) {
            return Self::from_correspondences(s, d);
        }
        let (ts, td) = (normaliser(src), normaliser(dst));
        let mut a = DMatrix::<f64>::zeros(2 * count, 9);
        for (i, (s, d)) in src.iter().zip(dst).enumerate() {
            let [x, y] = ts.apply(*s);
            let [u, v] = td.apply(*d);
            let r = 2 * i;
            for (col, value) in [x, y, 1.0, 0.0, 0.0, 0.0, -u * x, -u * y, -u]
                .into_iter()
                .enumerate()
            {
                a[(r, col)] = value;
            }
            for (col, value) in [0.0, 0.0, 0.0, x, y, 1.0, -v * x, -v * y, -v]
                .into_iter()
                .enumerate()
            {
                a[(r + 1, col)] = value;
            }
        }
        let svd = SVD::try_new(a, false, true, 5.0 * f64::EPSILON, 10_000);
        let Some((sv, v_t)) = svd.and_then(|s| s.v_t.map(|v_t| (s.singular_values, v_t))) else {
            return Err(HomographyError::Underdetermined { count, ratio: 0.0 });
        };
        // Sorted descending: 9 values, the null vector belongs to the last.
        let ratio = if sv[0] > 0.0 { sv[7] / sv[0] } else { 0.0 };
        if ratio <= 1e-10 {
            return Err(HomographyError::Underdetermined { count, ratio });
        }
        let h = v_t.row(8);
        let hn = Matrix3::new(h[0], h[1], h[2], h[3], h[4], h[5], h[6], h[7], h[8]);
        Self::from_matrix(td.inverse() * hn * ts.matrix())
    }

    /// The image of `p`, or `None` when `p` maps to infinity (it lies on the line
    /// that this map sends to the line at infinity, within rounding) or a
    /// coordinate is not finite.
    pub fn apply(&self, p: Point) -> Option<Point> {
        let (x, w) = self.apply_homogeneous(p);
        if w == 0.0 {
            return None;
        }
        let out = [x[0] / w, x[1] / w];
        (out[0].is_finite() && out[1].is_finite()).then_some(out)
    }

    /// `H · (p, 1)` as `([x', y'], w')`, with `w'` set to 0 when it is within
    /// rounding of 0 (or not finite).
    fn apply_homogeneous(&self, p: Point) -> ([f64; 2], f64) {
        let h = Vector3::new(p[0], p[1], 1.0);
        let x = self.m * h;
        let m = &self.m;
        let scale = (m[(2, 0)] * p[0]).abs() + (m[(2, 1)] * p[1]).abs() + m[(2, 2)].abs();
        let w = if x.z.abs() > W_ULPS * f64::EPSILON * scale {
            x.z
        } else {
            0.0
        };
        ([x.x, x.y], if w.is_finite() { w } else { 0.0 })
    }

    /// The inverse map.
    pub fn inverse(&self) -> Homography {
        // The adjugate is the inverse times the determinant, which never vanishes
        // for a stored homography; the columns of the adjugate are cross products of
        // the rows.
        let (r0, r1, r2) = (
            self.m.row(0).transpose(),
            self.m.row(1).transpose(),
            self.m.row(2).transpose(),
        );
        let adj = Matrix3::from_columns(&[r1.cross(&r2), r2.cross(&r0), r0.cross(&r1)]);
        Self::normalised(adj)
    }

    /// `other ∘ self`: first this map, then `other`.
    pub fn then(&self, other: &Homography) -> Homography {
        Self::normalised(other.m * self.m)
    }

    fn normalised(m: Matrix3<f64>) -> Self {
        let m = m / m.norm();
        Self {
            m: if m[(2, 2)] < 0.0 { -m } else { m },
        }
    }
}

/// The paper's image ↔ table mapping: the homography through the image positions
/// of the workspace's four corners.
///
/// # Corners
/// `table_corners[i]` (metres, in the plane the marker moves in, any 2D frame) and
/// `image_corners[i]` (pixels) must be the same physical corner for every `i`.
/// Which corner comes first, and whether they go round clockwise or
/// counter-clockwise, does not matter: the map depends only on the pairs. The four
/// table corners must be the corners of a quadrilateral (no three collinear, none
/// inside the triangle of the others); the image corners then form a
/// quadrilateral too, gone round in the same order, as every camera that sees the
/// table's top from the front of its lens shows it — anything else is rejected as
/// [`HomographyError::Folded`].
///
/// # Which plane
/// The map is exact for the plane the corners were measured in. The marker rides
/// above the gripper, 0.25 m over the table (paper §3.3); corners measured on the
/// table surface map the marker's image position to the table point behind it
/// along the camera ray, not the one below it. Measure the corners in the marker's
/// plane (e.g. track the marker with the gripper over each corner) to map marker
/// positions exactly.
///
/// # Outside the corners
/// Points outside the quadrilateral are extrapolated (they are still exact for a
/// pinhole camera). Points at or beyond the horizon — image points above the
/// image of the table plane's line at infinity, table points behind the camera —
/// map to `None`.
///
/// Serialises as its corners (`table_corners`, `image_corners`) and is rebuilt,
/// with the same checks, when deserialised.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "FourCornerSpec", into = "FourCornerSpec")]
pub struct FourCornerMap {
    table_corners: [Point; 4],
    image_corners: [Point; 4],
    /// Table → image.
    to_image: Homography,
    /// +1 or −1: the sign of `w'` of `to_image` at the table corners.
    to_image_side: f64,
    /// Image → table.
    to_table: Homography,
    /// +1 or −1: the sign of `w'` of `to_table` at the image corners.
    to_table_side: f64,
}

impl FourCornerMap {
    /// The map between `table_corners` and `image_corners` (see the type's docs for
    /// order and checks).
    pub fn new(
        table_corners: [Point; 4],
        image_corners: [Point; 4],
    ) -> Result<Self, HomographyError> {
        for (set, corners) in [("table", &table_corners), ("image", &image_corners)] {
            check_finite(corners, set)?;
            check_no_three_collinear(corners, set)?;
            check_convex_position(corners, set)?;
        }
        let to_image = Homography::from_correspondences(&table_corners, &image_corners)?;
        let to_table = to_image.inverse();
        // The corners are on one side of the line that goes to infinity exactly when
        // the map does not fold the quadrilateral; by `w'(H⁻¹ H p) ∝ 1 / w'(H p)` the
        // image corners then are too.
        let w = table_corners.map(|p| to_image.apply_homogeneous(p).1);
        let to_image_side = if w.iter().all(|&w| w > 0.0) {
            1.0
        } else if w.iter().all(|&w| w < 0.0) {
            -1.0
        } else {
            return Err(HomographyError::Folded);
        };
        let w = image_corners.map(|p| to_table.apply_homogeneous(p).1);
        let to_table_side = if w.iter().all(|&w| w > 0.0) {
            1.0
        } else if w.iter().all(|&w| w < 0.0) {
            -1.0
        } else {
            return Err(HomographyError::Folded);
        };
        Ok(Self {
            table_corners,
            image_corners,
            to_image,
            to_image_side,
            to_table,
            to_table_side,
        })
    }

    /// Where the table point `table_xy` (metres) appears in the image (pixels), or
    /// `None` at or beyond the horizon (behind the camera).
    pub fn to_image(&self, table_xy: Point) -> Option<Point> {
        oriented_apply(&self.to_image, self.to_image_side, table_xy)
    }

    /// The table point (metres) that appears at `image_uv` (pixels), or `None` when
    /// the ray of that pixel does not meet the table plane in front of the camera.
    pub fn to_table(&self, image_uv: Point) -> Option<Point> {
        oriented_apply(&self.to_table, self.to_table_side, image_uv)
    }

    /// The table corners, as given.
    pub fn table_corners(&self) -> &[Point; 4] {
        &self.table_corners
    }

    /// The image corners, as given.
    pub fn image_corners(&self) -> &[Point; 4] {
        &self.image_corners
    }

    /// The table → image homography.
    pub fn table_to_image(&self) -> &Homography {
        &self.to_image
    }

    /// The image → table homography.
    pub fn image_to_table(&self) -> &Homography {
        &self.to_table
    }
}

/// What a [`FourCornerMap`] is stored as.
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct FourCornerSpec {
    table_corners: [Point; 4],
    image_corners: [Point; 4],
}

impl TryFrom<FourCornerSpec> for FourCornerMap {
    type Error = HomographyError;
    fn try_from(spec: FourCornerSpec) -> Result<Self, Self::Error> {
        Self::new(spec.table_corners, spec.image_corners)
    }
}

impl From<FourCornerMap> for FourCornerSpec {
    fn from(map: FourCornerMap) -> Self {
        Self {
            table_corners: map.table_corners,
            image_corners: map.image_corners,
        }
    }
}

/// `h` applied only where `w'` has the sign `side` (the side of the horizon the
/// corners are on).
fn oriented_apply(h: &Homography, side: f64, p: Point) -> Option<Point> {
    let (x, w) = h.apply_homogeneous(p);
    if w * side <= 0.0 {
        return None;
    }
    let out = [x[0] / w, x[1] / w];
    (out[0].is_finite() && out[1].is_finite()).then_some(out)
}

fn check_finite(points: &[Point], set: &'static str) -> Result<(), HomographyError> {
    for (index, p) in points.iter().enumerate() {
        if let Some(&value) = p.iter().find(|c| !c.is_finite()) {
            return Err(HomographyError::NonFinite { set, index, value });
        }
    }
    Ok(())
}

/// Twice the signed area of triangle `a b c` (positive counter-clockwise in a
/// y-up frame).
fn cross(a: Point, b: Point, c: Point) -> f64 {
    (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0])
}

/// The four triples of four points.
const TRIPLES: [[usize; 3]; 4] = [[0, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2, 3]];

fn check_no_three_collinear(p: &[Point; 4], set: &'static str) -> Result<(), HomographyError> {
    let mut diameter2: f64 = 0.0;
    for i in 0..4 {
        for j in i + 1..4 {
            diameter2 = diameter2.max((p[i][0] - p[j][0]).powi(2) + (p[i][1] - p[j][1]).powi(2));
        }
    }
    for [i, j, k] in TRIPLES {
        if cross(p[i], p[j], p[k]).abs() <= COLLINEAR_TOLERANCE * diameter2 {
            return Err(HomographyError::Collinear {
                set,
                indices: [i, j, k],
            });
        }
    }
    Ok(())
}

/// No point inside the triangle of the other three (no three are collinear).
fn check_convex_position(p: &[Point; 4], set: &'static str) -> Result<(), HomographyError> {
    for (index, [i, j, k]) in [
        (3, [0, 1, 2]),
        (2, [0, 1, 3]),
        (1, [0, 2, 3]),
        (0, [1, 2, 3]),
    ] {
        let q = p[index];
        let s = [
            cross(p[i], p[j], q),
            cross(p[j], p[k], q),
            cross(p[k], p[i], q),
        ];
        if s.iter().all(|&x| x > 0.0) || s.iter().all(|&x| x < 0.0) {
            return Err(HomographyError::NotConvex { set, index });
        }
    }
    Ok(())
}

/// The similarity that moves a point set's centroid to the origin and its mean
/// distance from it to √2 (Hartley normalisation).
#[derive(Debug, Clone, Copy)]
struct Normaliser {
    centre: Point,
    scale: f64,
}

impl Normaliser {
    fn apply(&self, p: Point) -> Point {
        [
            (p[0] - self.centre[0]) * self.scale,
            (p[1] - self.centre[1]) * self.scale,
        ]
    }

    fn apply_all(&self, p: &[Point; 4]) -> [Point; 4] {
        p.map(|q| self.apply(q))
    }

    fn matrix(&self) -> Matrix3<f64> {
        let (s, [cx, cy]) = (self.scale, self.centre);
        Matrix3::new(s, 0.0, -s * cx, 0.0, s, -s * cy, 0.0, 0.0, 1.0)
    }

    fn inverse(&self) -> Matrix3<f64> {
        let (s, [cx, cy]) = (self.scale, self.centre);
        Matrix3::new(1.0 / s, 0.0, cx, 0.0, 1.0 / s, cy, 0.0, 0.0, 1.0)
    }
}

fn normaliser(points: &[Point]) -> Normaliser {
    let n = points.len().max(1) as f64;
    let centre = points
        .iter()
        .fold([0.0, 0.0], |a, p| [a[0] + p[0] / n, a[1] + p[1] / n]);
    let mean = points
        .iter()
        .map(|p| (p[0] - centre[0]).hypot(p[1] - centre[1]))
        .sum::<f64>()
        / n;
    let scale = if mean > 0.0 {
        core::f64::consts::SQRT_2 / mean
    } else {
        1.0
    };
    Normaliser { centre, scale }
}

/// The matrix taking `e1, e2, e3, (1, 1, 1)` to the four points (homogeneous, w =
/// 1): columns `λi · (pi, 1)` with `Σ λi (pi, 1) = (p4, 1)`. `None` when a `λi` is
/// 0, i.e. three of the points are collinear.
fn basis_map(p: &[Point; 4]) -> Option<Matrix3<f64>> {
    let b = Matrix3::new(
        p[0][0], p[1][0], p[2][0], p[0][1], p[1][1], p[2][1], 1.0, 1.0, 1.0,
    );
    let lambda = b.lu().solve(&Vector3::new(p[3][0], p[3][1], 1.0))?;
    if lambda.iter().any(|l| *l == 0.0 || !l.is_finite()) {
        return None;
    }
    Some(Matrix3::from_columns(&[
        b.column(0) * lambda[0],
        b.column(1) * lambda[1],
        b.column(2) * lambda[2],
    ]))
}

#[cfg(test)]
mod tests;

use super::*;
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A projective map with a clear perspective part, well conditioned on [0, 1]².
fn known() -> Matrix3<f64> {
    Matrix3::new(
        620.0, -140.0, 210.0, //
        35.0, 410.0, 95.0, //
        0.35, -0.22, 1.0,
    )
}

fn map(m: &Matrix3<f64>, p: Point) -> Point {
    let x = m * Vector3::new(p[0], p[1], 1.0);
    [x.x / x.z, x.y / x.z]
}

fn dist(a: Point, b: Point) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// Equal up to scale (both unit norm, sign fixed by the largest entry).
fn same_up_to_scale(a: &Matrix3<f64>, b: &Matrix3<f64>) -> f64 {
    let norm = |m: &Matrix3<f64>| {
        let m = m / m.norm();
        let big = m
            .iter()
            .fold(0.0f64, |acc, v| if v.abs() > acc.abs() { *v } else { acc });
        m * big.signum()
    };
    (norm(a) - norm(b)).abs().max()
}

#[test]
fn four_points_recover_a_known_map_exactly() {
    let h = known();
    let src = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
    let dst = src.map(|p| map(&h, p));
    let fit = Homography::from_correspondences(&src, &dst).unwrap();
    assert!(same_up_to_scale(fit.matrix(), &h) < 1e-12);
    assert!((fit.matrix().norm() - 1.0).abs() < 1e-15 && fit.matrix()[(2, 2)] >= 0.0);
    let mut worst: f64 = 0.0;
    for i in 0..=20 {
        for j in 0..=20 {
            let p = [-0.5 + 0.1 * f64::from(i), -0.5 + 0.1 * f64::from(j)];
            let q = fit.apply(p).unwrap();
            worst = worst
                .max(dist(q, map(&h, p)) / (1.0 + map(&h, p)[0].abs().max(map(&h, p)[1].abs())));
        }
    }
    assert!(worst < 1e-12, "relative error {worst}");
    for (s, d) in src.iter().zip(&dst) {
        assert!(dist(fit.apply(*s).unwrap(), *d) < 1e-9);
    }
}

/// The basis construction also finds maps that send the source centroid to
/// infinity (where the DLT with h33 = 1 has no solution).
#[test]
fn maps_that_send_the_centroid_to_infinity() {
    // w' = x + 2 y - 1.5 vanishes at the centroid (0.5, 0.5) of the unit square,
    // not at its corners.
    let h = Matrix3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 1.0, 2.0, -1.5);
    let src = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
    let dst = src.map(|p| map(&h, p));
    let fit = Homography::from_correspondences(&src, &dst).unwrap();
    assert!(same_up_to_scale(fit.matrix(), &h) < 1e-12);
    assert_eq!(fit.apply([0.5, 0.5]), None);
    assert_eq!(fit.apply([0.25, 0.625]), None);
    assert!(fit.apply([0.25, 0.6]).is_some());
}

#[test]
fn inverse_round_trips() {
    let h = Homography::from_matrix(known()).unwrap();
    let inv = h.inverse();
    assert!(same_up_to_scale(&(inv.matrix() * h.matrix()), &Matrix3::identity()) < 1e-12);
    assert!(same_up_to_scale(h.then(&inv).matrix(), &Matrix3::identity()) < 1e-12);
    assert!(same_up_to_scale(inv.inverse().matrix(), h.matrix()) < 1e-12);
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for _ in 0..1000 {
        let p = [rng.random_range(-1.0..2.0), rng.random_range(-1.0..2.0)];
        let back = inv.apply(h.apply(p).unwrap()).unwrap();
        assert!(dist(back, p) < 1e-9, "{p:?} -> {back:?}");
    }
    let id = Homography::identity();
    assert!(dist(id.apply([3.5, -2.0]).unwrap(), [3.5, -2.0]) < 1e-15);
    assert!(same_up_to_scale(id.inverse().matrix(), &Matrix3::identity()) < 1e-15);
}

#[test]
fn points_on_the_vanishing_line_map_to_none() {
    let h = Homography::from_matrix(known()).unwrap();
    // 0.35 x - 0.22 y + 1 = 0 at x = 0: y = 1 / 0.22.
    assert_eq!(h.apply([0.0, 1.0 / 0.22]), None);
    assert!(h.apply([0.0, 1.0 / 0.22 + 1e-6]).is_some());
    assert_eq!(h.apply([f64::NAN, 0.0]), None);
    assert_eq!(h.apply([f64::INFINITY, 0.0]), None);
}

#[test]
fn degenerate_quadruples_are_rejected() {
    let good = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];
    let cases: [([Point; 4], HomographyError); 4] = [
        (
            [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [0.0, 1.0]],
            HomographyError::Collinear {
                set: "src",
                indices: [0, 1, 2],
            },
        ),
        (
            [[0.0, 0.0], [1.0, 1.0], [1.0, 0.0], [2.0, 2.0]],
            HomographyError::Collinear {
                set: "src",
                indices: [0, 1, 3],
            },
        ),
        (
            [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [1.0, 0.0]],
            HomographyError::Collinear {
                set: "src",
                indices: [0, 1, 3],
            },
        ),
        (
            [[0.0, 0.0], [1.0, f64::NAN], [1.0, 1.0], [0.0, 1.0]],
            HomographyError::NonFinite {
                set: "src",
                index: 1,
                value: f64::NAN,
            },
        ),
    ];
    for (src, want) in cases {
        let err = Homography::from_correspondences(&src, &good).unwrap_err();
        match (err, want) {
            (
                HomographyError::NonFinite { set, index, value },
                HomographyError::NonFinite { .. },
            ) => {
                assert_eq!((set, index), ("src", 1));
                assert!(value.is_nan());
            }
            _ => assert_eq!(err, want),
        }
    }
    // Nearly collinear within the tolerance, at any scale.
    for scale in [1e-3, 1.0, 1e4] {
        let s = |p: Point| [p[0] * scale, p[1] * scale];
        let thin = [s([0.0, 0.0]), s([1.0, 1e-10]), s([2.0, 0.0]), s([0.0, 1.0])];
        assert!(matches!(
            Homography::from_correspondences(&good, &thin),
            Err(HomographyError::Collinear { set: "dst", .. })
        ));
        let fine = [s([0.0, 0.0]), s([1.0, 1e-6]), s([2.0, 0.0]), s([0.0, 1.0])];
        assert!(Homography::from_correspondences(&good, &fine).is_ok());
    }
    let err = Homography::from_correspondences(&cases_dst_collinear(), &good).unwrap_err();
    assert_eq!(err.to_string(), "src points [1, 2, 3] are collinear");
}

fn cases_dst_collinear() -> [Point; 4] {
    [[0.0, 5.0], [0.0, 0.0], [1.0, 1.0], [2.0, 2.0]]
}

#[test]
fn singular_matrices_are_rejected() {
    let rank2 = Matrix3::new(1.0, 2.0, 3.0, 2.0, 4.0, 6.0, 0.0, 1.0, 1.0);
    assert!(matches!(
        Homography::from_matrix(rank2),
        Err(HomographyError::Singular { .. })
    ));
    assert!(matches!(
        Homography::from_matrix(Matrix3::zeros()),
        Err(HomographyError::Singular { ratio: 0.0 })
    ));
    let mut nan = known();
    nan[(1, 2)] = f64::INFINITY;
    assert!(matches!(
        Homography::from_matrix(nan),
        Err(HomographyError::NonFinite {
            set: "matrix",
            index: 5,
            ..
        })
    ));
}

fn grid(n: usize) -> Vec<Point> {
    (0..n * n)
        .map(|k| {
            [
                (k % n) as f64 / (n - 1) as f64,
                (k / n) as f64 / (n - 1) as f64,
            ]
        })
        .collect()
}

#[test]
fn least_squares_is_exact_without_noise() {
    let h = known();
    let src = grid(5);
    let dst: Vec<Point> = src.iter().map(|p| map(&h, *p)).collect();
    let fit = Homography::from_points(&src, &dst).unwrap();
    assert!(same_up_to_scale(fit.matrix(), &h) < 1e-12);
    for (s, d) in src.iter().zip(&dst) {
        assert!(dist(fit.apply(*s).unwrap(), *d) < 1e-9);
    }
    // Four points: the exact solution.
    let four = Homography::from_points(&src[..4], &dst[..4]);
    assert!(matches!(four, Err(HomographyError::Collinear { .. })));
    let corners = [src[0], src[4], src[24], src[20]];
    let exact = Homography::from_points(&corners, &corners.map(|p| map(&h, p))).unwrap();
    assert!(same_up_to_scale(exact.matrix(), &h) < 1e-12);
}

/// 100 random points with 0.5 px (1 σ) Gaussian-ish pixel noise: the fitted map is
/// within 0.6 px of the true one over the whole unit square (0.45 px measured).
#[test]
fn least_squares_with_noise() {
    let h = known();
    let mut rng = ChaCha8Rng::seed_from_u64(21);
    let src: Vec<Point> = (0..100)
        .map(|_| [rng.random_range(0.0..1.0), rng.random_range(0.0..1.0)])
        .collect();
    let noise = |rng: &mut ChaCha8Rng| {
        // Sum of 12 uniforms - 6: unit variance.
        0.5 * ((0..12).map(|_| rng.random_range(0.0..1.0)).sum::<f64>() - 6.0)
    };
    let dst: Vec<Point> = src
        .iter()
        .map(|p| {
            let q = map(&h, *p);
            [q[0] + noise(&mut rng), q[1] + noise(&mut rng)]
        })
        .collect();
    let fit = Homography::from_points(&src, &dst).unwrap();
    let mut worst: f64 = 0.0;
    for p in grid(21) {
        worst = worst.max(dist(fit.apply(p).unwrap(), map(&h, p)));
    }
    println!(
        "worst mapping error with 0.5 px noise on {} points: {worst:.6} px",
        src.len()
    );
    assert!(worst < 0.6, "{worst}");
    // The four exact corners alone would do worse on noisy data than the fit.
    let corner_ids = [0, 1, 2, 3];
    let four = Homography::from_points(&corner_ids.map(|i| src[i]), &corner_ids.map(|i| dst[i]));
    if let Ok(four) = four {
        let mut worst4: f64 = 0.0;
        for p in grid(21) {
            worst4 = worst4.max(dist(four.apply(p).unwrap_or([1e9, 1e9]), map(&h, p)));
        }
        assert!(worst4 > worst, "{worst4} vs {worst}");
    }
}

#[test]
fn least_squares_input_errors() {
    let p = grid(3);
    assert_eq!(
        Homography::from_points(&p, &p[..8]),
        Err(HomographyError::LengthMismatch { src: 9, dst: 8 })
    );
    assert_eq!(
        Homography::from_points(&p[..3], &p[..3]),
        Err(HomographyError::TooFewPoints { count: 3 })
    );
    let line: Vec<Point> = (0..10)
        .map(|i| [f64::from(i), 2.0 * f64::from(i)])
        .collect();
    assert!(matches!(
        Homography::from_points(&line, &p.iter().chain(&p[..1]).copied().collect::<Vec<_>>()),
        Err(HomographyError::Underdetermined { count: 10, .. })
    ));
    let mut bad = p.clone();
    bad[6] = [0.0, f64::NEG_INFINITY];
    assert!(matches!(
        Homography::from_points(&p, &bad),
        Err(HomographyError::NonFinite {
            set: "dst",
            index: 6,
            ..
        })
    ));
}

// ---------------------------------------------------------------- four corners

/// A pinhole camera, 800 × 600, f = 700 px, looking from the side and above at the
/// workspace (paper Fig. 16–17): at (0.625, -1.3, 1.1), aimed at (0.625, 0, 0.25).
struct Camera {
    centre: [f64; 3],
    /// Rows: camera x (right), y (down), z (forward) in world coordinates.
    rot: [[f64; 3]; 3],
}

impl Camera {
    fn side_view() -> Self {
        let centre = [0.625, -1.3, 1.1];
        let target = [0.625, 0.0, 0.25];
        let norm = |v: [f64; 3]| {
            let n = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
            v.map(|c| c / n)
        };
        let crossp = |a: [f64; 3], b: [f64; 3]| {
            [
                a[1] * b[2] - a[2] * b[1],
                a[2] * b[0] - a[0] * b[2],
                a[0] * b[1] - a[1] * b[0],
            ]
        };
        let z = norm([
            target[0] - centre[0],
            target[1] - centre[1],
            target[2] - centre[2],
        ]);
        let x = norm(crossp(z, [0.0, 0.0, 1.0]));
        let y = crossp(z, x);
        Self {
            centre,
            rot: [x, y, z],
        }
    }

    /// Pixel of a world point on the plane z = `height`, or None behind the camera.
    fn project(&self, xy: Point, height: f64) -> Option<Point> {
        let d = [
            xy[0] - self.centre[0],
            xy[1] - self.centre[1],
            height - self.centre[2],
        ];
        let c = self.rot.map(|r| r[0] * d[0] + r[1] * d[1] + r[2] * d[2]);
        (c[2] > 0.0).then(|| [400.0 + 700.0 * c[0] / c[2], 300.0 + 700.0 * c[1] / c[2]])
    }
}

const TABLE: [Point; 4] = [[0.45, -0.35], [0.80, -0.35], [0.80, 0.35], [0.45, 0.35]];

fn side_view_map(height: f64) -> (Camera, FourCornerMap) {
    let cam = Camera::side_view();
    let image = TABLE.map(|p| cam.project(p, height).unwrap());
    (cam, FourCornerMap::new(TABLE, image).unwrap())
}

/// Over a 5 mm grid of the workspace (and 10 cm beyond it): table → image matches
/// the pinhole projection (the map is exact, not an approximation) and image →
/// table returns the point within 1e-9 m.
#[test]
fn four_corner_map_round_trips_over_the_workspace() {
    let (cam, m) = side_view_map(0.25);
    for h in [m.table_to_image(), m.image_to_table()] {
        assert!((h.matrix().norm() - 1.0).abs() < 1e-15 && h.matrix()[(2, 2)] >= 0.0);
    }
    for (c, t) in m.image_corners().iter().zip(m.table_corners()) {
        assert!(
            (0.0..800.0).contains(&c[0]) && (0.0..600.0).contains(&c[1]),
            "{c:?}"
        );
        assert!(dist(m.to_image(*t).unwrap(), *c) < 1e-9);
        assert!(dist(m.to_table(*c).unwrap(), *t) < 1e-12);
    }
    let (mut worst_px, mut worst_m): (f64, f64) = (0.0, 0.0);
    for i in 0..=110 {
        for j in 0..=180 {
            let p = [0.35 + 0.005 * f64::from(i), -0.45 + 0.005 * f64::from(j)];
            let uv = m.to_image(p).unwrap();
            worst_px = worst_px.max(dist(uv, cam.project(p, 0.25).unwrap()));
            worst_m = worst_m.max(dist(m.to_table(uv).unwrap(), p));
        }
    }
    println!("four-corner map: {worst_px:.2e} px from the pinhole, round trip {worst_m:.2e} m");
    assert!(worst_px < 1e-8, "{worst_px}");
    assert!(worst_m < 1e-9, "{worst_m}");
}

#[test]
fn corner_order_does_not_matter() {
    let (_, m) = side_view_map(0.25);
    let (t, i) = (*m.table_corners(), *m.image_corners());
    for order in [[1, 2, 3, 0], [3, 2, 1, 0], [0, 2, 1, 3], [2, 0, 3, 1]] {
        let other = FourCornerMap::new(order.map(|k| t[k]), order.map(|k| i[k])).unwrap();
        for p in [[0.5, 0.1], [0.7, -0.3], [1.0, 0.6]] {
            assert!(dist(other.to_image(p).unwrap(), m.to_image(p).unwrap()) < 1e-9);
        }
        let q = [412.0, 377.0];
        assert!(dist(other.to_table(q).unwrap(), m.to_table(q).unwrap()) < 1e-12);
    }
}

#[test]
fn beyond_the_horizon_is_none() {
    let (cam, m) = side_view_map(0.0);
    // The image of the table plane's far horizon: table points far away along +y
    // converge to it; pixels above it see the sky.
    let far = m.to_image([0.625, 1e6]).unwrap();
    assert!(far[1] < 300.0, "{far:?}");
    assert!(m.to_table([far[0], far[1] + 1.0]).is_some());
    assert_eq!(m.to_table([far[0], far[1] - 1.0]), None);
    assert_eq!(m.to_table([400.0, -5000.0]), None);
    // A table point behind the camera.
    assert!(cam.project([0.625, -3.0], 0.0).is_none());
    assert_eq!(m.to_image([0.625, -3.0]), None);
    assert!(m.to_image([0.625, -1.2]).is_some());
}

#[test]
fn four_corner_errors() {
    let (_, m) = side_view_map(0.25);
    let image = *m.image_corners();
    // Two image corners swapped: a bow tie.
    let swapped = [image[1], image[0], image[2], image[3]];
    assert_eq!(
        FourCornerMap::new(TABLE, swapped),
        Err(HomographyError::Folded)
    );
    // A table corner inside the triangle of the others.
    let dent = [[0.45, -0.35], [0.80, -0.35], [0.60, 0.0], [0.45, 0.35]];
    assert_eq!(
        FourCornerMap::new(dent, image),
        Err(HomographyError::NotConvex {
            set: "table",
            index: 2
        })
    );
    let image_dent = [
        image[0],
        image[1],
        [
            (image[0][0] + image[1][0] + image[3][0]) / 3.0,
            (image[0][1] + image[1][1] + image[3][1]) / 3.0,
        ],
        image[3],
    ];
    assert_eq!(
        FourCornerMap::new(TABLE, image_dent),
        Err(HomographyError::NotConvex {
            set: "image",
            index: 2
        })
    );
    let line = [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [0.0, 1.0]];
    assert_eq!(
        FourCornerMap::new(TABLE, line),
        Err(HomographyError::Collinear {
            set: "image",
            indices: [0, 1, 2]
        })
    );
    let mut nan = TABLE;
    nan[3][0] = f64::NAN;
    let err = FourCornerMap::new(nan, image).unwrap_err();
    assert!(matches!(
        err,
        HomographyError::NonFinite {
            set: "table",
            index: 3,
            ..
        }
    ));
    assert_eq!(
        err.to_string(),
        "table point 3 has a non-finite coordinate (NaN)"
    );
}

/// A mirrored view (e.g. through a mirror, or a y-down table frame) is fine: only
/// the cyclic order must agree.
#[test]
fn mirrored_corners_are_accepted() {
    let (_, m) = side_view_map(0.25);
    let mirrored = m.image_corners().map(|p| [800.0 - p[0], p[1]]);
    let mm = FourCornerMap::new(TABLE, mirrored).unwrap();
    let p = [0.61, 0.07];
    let a = m.to_image(p).unwrap();
    let b = mm.to_image(p).unwrap();
    assert!((a[0] + b[0] - 800.0).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9);
}

#[test]
fn four_corner_map_serde_round_trip() {
    let (_, m) = side_view_map(0.25);
    let json = serde_json::to_string(&m).unwrap();
    assert!(
        json.starts_with(r#"{"table_corners":[[0.45,-0.35]"#),
        "{json}"
    );
    assert!(json.contains("image_corners"));
    let back: FourCornerMap = serde_json::from_str(&json).unwrap();
    assert_eq!(back, m);
    // Stored corners are checked again when loaded.
    let bad =
        r#"{"table_corners":[[0,0],[1,0],[2,0],[0,1]],"image_corners":[[0,0],[1,0],[1,1],[0,1]]}"#;
    let err = serde_json::from_str::<FourCornerMap>(bad)
        .unwrap_err()
        .to_string();
    assert!(err.contains("collinear"), "{err}");
    let extra = r#"{"table_corners":[[0,0],[1,0],[1,1],[0,1]],"image_corners":[[0,0],[1,0],[1,1],[0,1]],"x":1}"#;
    assert!(serde_json::from_str::<FourCornerMap>(extra).is_err());
}

/// A random convex quadrilateral: a rectangle of half-sides `a`, `b` turned by
/// `angle` about `centre`, its corners moved by up to 15 % of the shorter half-side,
/// gone round in reverse when `mirror`.
fn quad(centre: Point, a: f64, b: f64, angle: f64, jitter: [Point; 4], mirror: bool) -> [Point; 4] {
    let (s, c) = angle.sin_cos();
    let r = 0.15 * a.min(b);
    let base = [[-a, -b], [a, -b], [a, b], [-a, b]];
    let mut q = [[0.0; 2]; 4];
    for k in 0..4 {
        let x = base[k][0] + r * jitter[k][0];
        let y = base[k][1] + r * jitter[k][1];
        let y = if mirror { -y } else { y };
        q[k] = [centre[0] + c * x - s * y, centre[1] + s * x + c * y];
    }
    q
}

fn jitter() -> impl Strategy<Value = [Point; 4]> {
    prop::array::uniform4(prop::array::uniform2(-1.0..1.0f64))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    /// Random sane workspaces (up to 2 m across, anywhere within 2 m of the origin)
    /// and views (quadrilaterals of 80 to 700 px, either orientation): table points
    /// in and around the workspace go to the image and back within 1e-9 m, image
    /// points inside the image quadrilateral to the table and back within 1e-6 px.
    #[test]
    fn random_corner_sets_round_trip(
        tc in prop::array::uniform2(-2.0..2.0f64),
        ta in 0.1..1.0f64, tb in 0.1..1.0f64, tangle in -3.2..3.2f64, tj in jitter(),
        ic in (200.0..600.0f64, 150.0..450.0f64),
        ia in 40.0..350.0f64, ib in 40.0..250.0f64, iangle in -3.2..3.2f64, ij in jitter(),
        mirror in any::<bool>(),
        weights in prop::collection::vec(prop::array::uniform4(0.0..1.0f64), 16),
    ) {
        let table = quad(tc, ta, tb, tangle, tj, false);
        let image = quad([ic.0, ic.1], ia, ib, iangle, ij, mirror);
        let m = FourCornerMap::new(table, image).unwrap();
        for w in weights {
            // A convex combination of the corners: inside the quadrilateral.
            let s: f64 = w.iter().sum::<f64>().max(1e-9);
            let blend = |pts: &[Point; 4]| {
                let mut p = [0.0, 0.0];
                for k in 0..4 {
                    p[0] += w[k] / s * pts[k][0];
                    p[1] += w[k] / s * pts[k][1];
                }
                p
            };
            let p = blend(&table);
            let back = m.to_table(m.to_image(p).unwrap()).unwrap();
            prop_assert!(dist(back, p) < 1e-9, "{p:?} -> {back:?}");
            let q = blend(&image);
            let back = m.to_image(m.to_table(q).unwrap()).unwrap();
            prop_assert!(dist(back, q) < 1e-6, "{q:?} -> {back:?}");
            // Half as far again from the first corner: outside the quadrilateral,
            // where the map may reach the horizon; where it does not, it round-trips.
            let out = [1.5 * p[0] - 0.5 * table[0][0], 1.5 * p[1] - 0.5 * table[0][1]];
            if let Some(uv) = m.to_image(out) {
                let back = m.to_table(uv).unwrap();
                prop_assert!(dist(back, out) < 1e-9, "{out:?} -> {back:?}");
            }
        }
        for (t, i) in table.iter().zip(&image) {
            prop_assert!(dist(m.to_image(*t).unwrap(), *i) < 1e-6);
        }
    }
}

//! Cross-checks between the virtual camera (mimic-sim) and the perception that
//! reads it:
//!
//! - the rendered marker, found by [`MarkerTracker`] with its default config, is
//!   within 0.5 px of [`Camera::project`] of the marker centre without noise, with
//!   and without lens distortion, all over the workspace; the error with the
//!   default pixel noise is reported (and bounded);
//! - the fast mode ([`Camera::observe_marker`]) agrees with the tracked centroid;
//! - the four-corner map, built from the workspace corners in the marker's plane,
//!   maps plane points to the image and back within 1 mm without distortion; the
//!   error with distortion is reported (and bounded), both for corners taken from
//!   the camera model and for corners found by tracking the rendered marker.
//!
//! The numbers are printed; see them with
//! `cargo test -p mimic-learner --test integration camera_geometry -- --nocapture`.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use mimic_learner::perception::{
    FourCornerMap, MarkerTracker, Observation, Point, RgbImage, TrackStatus, TrackerConfig,
};
use mimic_sim::{Camera, CameraConfig, EePlane, Renderer, Scene, Visibility};

// Grids are sized for a debug build with mimic-sim and mimic-learner at
// opt-level 2 (the workspace's dev profile): a rendered and tracked frame costs
// about 1 ms there, the whole test well under a second (unoptimised, 30–50 ms a
// frame, it would take about 10 s). The worst cases quoted below, which the
// bounds are set from, were measured once on denser grids — 13 × 13 positions
// (noise-free), 9 × 9 × 3 frames (noisy), 41 × 41 map points — and are at least
// those of the test's own grids (printed under `--nocapture`).

/// Flange positions per side of the workspace grid of the noise-free cameras.
const GRID: usize = 7;
/// ... of the noisy camera, which renders several frames per position.
const NOISY_GRID: usize = 7;
/// Frames per grid position with pixel noise (the noise is seeded by the cycle).
const NOISY_CYCLES: u64 = 3;
/// Plane points per side of the four-corner mapping grids (no rendering).
const MAP_GRID: usize = 15;

/// Tracked vs projected marker centre without noise, pixels. Measured
/// worst 0.25 px, with and without distortion.
const CLEAN_BOUND_PX: f64 = 0.5;
/// Tracked vs projected with the default pixel noise: twice the measured worst
/// case, 0.245 px, which is the noise-free one (see [`rendered_default_camera`]).
const NOISY_BOUND_PX: f64 = 0.5;
/// Fast mode with its default point noise (σ = 0.2 px, bounded at ±6σ per axis)
/// vs the tracked centroid: 0.25 px + 6·0.2·√2 px, rounded up. Measured worst
/// 0.85 px.
const NOISY_FAST_BOUND_PX: f64 = 2.0;
/// Four-corner map, corners projected without distortion (within 1 mm) ...
const IDEAL_MAP_BOUND_M: f64 = 1e-3;
/// ... and in pixels, where only rounding remains (measured ≈ 1e-13 px).
const IDEAL_MAP_BOUND_PX: f64 = 1e-6;
/// Four-corner map, corners projected with the default distortion: about twice
/// the measured worst case, 0.65 mm and 0.121 px.
const DISTORTED_MAP_BOUND_M: f64 = 1.5e-3;
const DISTORTED_MAP_BOUND_PX: f64 = 0.25;
/// Four-corner map from tracked corners without distortion: measured worst
/// 0.56 mm and 0.182 px; the 1 mm holds for it too.
const TRACKED_IDEAL_MAP_BOUND_M: f64 = 1e-3;
const TRACKED_IDEAL_MAP_BOUND_PX: f64 = 0.4;
/// Render + track + map to the table, tracked corners, no distortion: measured
/// worst 0.52 mm.
const TRACKED_IDEAL_CHAIN_BOUND_M: f64 = 1e-3;
/// Four-corner map from tracked corners with the default distortion (with or
/// without noise): about twice the measured worst case, 1.19 mm and 0.238 px.
const TRACKED_DISTORTED_MAP_BOUND_M: f64 = 2.5e-3;
const TRACKED_DISTORTED_MAP_BOUND_PX: f64 = 0.5;
/// Render + track + map to the table, tracked corners, default distortion: about
/// twice the measured worst case, 1.33 mm.
const TRACKED_DISTORTED_CHAIN_BOUND_M: f64 = 3e-3;

/// No distortion, no noise of either kind.
fn ideal() -> CameraConfig {
    CameraConfig {
        k1: 0.0,
        k2: 0.0,
        noise_std: 0.0,
        point_noise_std_px: 0.0,
        ..CameraConfig::default()
    }
}

/// The default distortion, no noise of either kind.
fn clean_distorted() -> CameraConfig {
    CameraConfig {
        noise_std: 0.0,
        point_noise_std_px: 0.0,
        ..CameraConfig::default()
    }
}

/// The default camera (distortion, pixel noise σ = 2 levels, point noise).
fn default_camera() -> CameraConfig {
    CameraConfig::default()
}

/// Height of the plane the marker moves in: the flange plane plus the marker's
/// offset above the flange (0.25 + 0.05 m by default).
fn marker_z(scene: &Scene) -> f64 {
    EePlane::default().z() + scene.marker().offset
}

/// The workspace's bounding box `[x_min, x_max, y_min, y_max]` (the default
/// workspace is that rectangle).
fn workspace_box(scene: &Scene) -> [f64; 4] {
    scene.workspace().corners.iter().fold(
        [
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ],
        |b, c| {
            [
                b[0].min(c[0]),
                b[1].max(c[0]),
                b[2].min(c[1]),
                b[3].max(c[1]),
            ]
        },
    )
}

/// `n × n` plane points spanning the workspace box, edges included.
fn grid(scene: &Scene, n: usize) -> Vec<Point> {
    let [x0, x1, y0, y1] = workspace_box(scene);
    // The last point is exactly the box's far edge, so the grid's corners are
    // exactly the box's.
    let at = |a: f64, b: f64, k: usize| {
        if k + 1 == n {
            b
        } else {
            a + (b - a) * k as f64 / (n - 1) as f64
        }
    };
    (0..n)
        .flat_map(|i| (0..n).map(move |j| [at(x0, x1, i), at(y0, y1, j)]))
        .collect()
}

fn dist(a: Point, b: Point) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// Worst and RMS of a set of errors.
#[derive(Debug, Default, Clone, Copy)]
struct Stats {
    max: f64,
    sum2: f64,
    n: usize,
}

impl Stats {
    fn add(&mut self, e: f64) {
        assert!(e.is_finite(), "non-finite error {e}");
        self.max = self.max.max(e);
        self.sum2 += e * e;
        self.n += 1;
    }

    fn rms(&self) -> f64 {
        (self.sum2 / self.n as f64).sqrt()
    }
}

/// One renderer (its construction builds the ray table, so it is made once per
/// camera), one tracker and one frame buffer.
struct Rig {
    scene: Scene,
    renderer: Renderer,
    tracker: MarkerTracker,
    frame: Vec<u8>,
}

impl Rig {
    fn new(config: &CameraConfig) -> Self {
        let renderer = Renderer::new(config).expect("valid camera");
        Self {
            scene: Scene::default(),
            frame: vec![0; renderer.frame_len()],
            renderer,
            tracker: MarkerTracker::new(TrackerConfig::default()).expect("default tracker"),
        }
    }

    fn camera(&self) -> Camera {
        *self.renderer.camera()
    }

    /// The marker centre when the flange is over plane point `xy` at the default
    /// flange plane.
    fn marker_centre(&self, xy: Point) -> [f64; 3] {
        self.scene
            .marker_centre([xy[0], xy[1], EePlane::default().z()])
    }

    /// Renders frame `cycle` with the marker at `centre` and tracks it; panics
    /// unless it is found.
    fn track(&mut self, centre: [f64; 3], cycle: u64) -> Observation {
        self.renderer
            .render(&self.scene, centre, cycle, &mut self.frame)
            .expect("frame_len buffer");
        let (w, h) = (
            self.renderer.camera().width() as usize,
            self.renderer.camera().height() as usize,
        );
        let image = RgbImage::new(w, h, 3 * w, &self.frame).expect("renderer's frame");
        let seen = self.tracker.track(&image);
        assert_eq!(
            seen.status,
            TrackStatus::Found,
            "marker at {centre:?}, cycle {cycle}: {seen:?}"
        );
        seen
    }
}

/// Errors of a four-corner map over plane points: `to_image` of the true point
/// against the camera's projection (pixels), and `to_table` of the projection
/// against the true point (metres).
fn map_errors(map: &FourCornerMap, camera: &Camera, z: f64, points: &[Point]) -> (Stats, Stats) {
    let (mut px, mut m) = (Stats::default(), Stats::default());
    for &xy in points {
        let projected = camera.project([xy[0], xy[1], z]).expect("projects");
        let image = map.to_image(xy).expect("in front of the camera");
        px.add(dist(image, projected));
        let table = map.to_table(projected).expect("below the horizon");
        m.add(dist(table, xy));
    }
    (px, m)
}

/// `x` with three decimals, or in scientific notation when that would show 0.
fn num(x: f64) -> String {
    if x != 0.0 && x < 5e-4 {
        format!("{x:.1e}")
    } else {
        format!("{x:.3}")
    }
}

fn report(label: &str, (px, m): (Stats, Stats)) {
    println!(
        "four-corner map, {label}: {} points, table max {} mm RMS {} mm, \
         image max {} px RMS {} px",
        m.n,
        num(m.max * 1e3),
        num(m.rms() * 1e3),
        num(px.max),
        num(px.rms())
    );
}

/// The four-corner map from the workspace corners and their projections.
///
/// Which plane: the homography maps one plane to the image exactly (for a
/// pinhole), and the map's table side is the plane its corners were measured in.
/// The marker moves in the plane `z = flange plane + marker offset` (0.30 m), not
/// on the table (0 m): a point of the marker's plane and the table point its image
/// shows lie on one camera ray, far apart. So the corners are taken at the marker's
/// height — what a learner gets by tracking the marker with the flange over each
/// corner — and the test shows the size of the mistake of taking them on the
/// table instead.
///
/// Measured, 15 × 15 grid: no distortion: rounding only (see the printout);
/// default distortion: table max 0.65 mm, RMS 0.39 mm; image max 0.121 px, RMS
/// 0.081 px (zero at the corners, largest between them, where the barrel bows the
/// workspace's edges). Corners on the table with marker-plane points: 0.93 m
/// worst, 0.76 m RMS.
#[test]
fn four_corner_map_from_projected_corners() {
    let scene = Scene::default();
    let z = marker_z(&scene);
    let corners = scene.workspace().corners;
    let points = grid(&scene, MAP_GRID);
    let map_for = |camera: &Camera, z_corners: f64| {
        let image = corners.map(|c| camera.project([c[0], c[1], z_corners]).expect("projects"));
        FourCornerMap::new(corners, image).expect("a valid map")
    };

    let camera = Camera::new(&ideal()).unwrap();
    let map = map_for(&camera, z);
    let errors = map_errors(&map, &camera, z, &points);
    report("no distortion, corners projected", errors);
    assert!(errors.1.max < IDEAL_MAP_BOUND_M, "{errors:?}");
    assert!(errors.0.max < IDEAL_MAP_BOUND_PX, "{errors:?}");
    // The corners map onto themselves exactly (up to rounding).
    for (c, i) in corners.iter().zip(map.image_corners()) {
        assert!(dist(map.to_image(*c).unwrap(), *i) < 1e-9);
        assert!(dist(map.to_table(*i).unwrap(), *c) < 1e-12);
    }

    // The wrong plane: corners on the table, marker-plane points.
    let table_map = map_for(&camera, scene.table_z());
    let (_, wrong) = map_errors(&table_map, &camera, z, &points);
    println!(
        "four-corner map, no distortion, corners on the table but marker-plane points: \
         table max {:.0} mm RMS {:.0} mm",
        wrong.max * 1e3,
        wrong.rms() * 1e3
    );
    assert!(wrong.rms() > 0.05, "{wrong:?}");

    let camera = Camera::new(&clean_distorted()).unwrap();
    let errors = map_errors(&map_for(&camera, z), &camera, z, &points);
    report("default distortion, corners projected", errors);
    assert!(errors.1.max < DISTORTED_MAP_BOUND_M, "{errors:?}");
    assert!(errors.0.max < DISTORTED_MAP_BOUND_PX, "{errors:?}");
}

/// One camera checked through rendered frames.
struct Rendered {
    label: &'static str,
    config: CameraConfig,
    /// Flange positions per side of the grid.
    grid: usize,
    /// Frames per position (each its own cycle, so its own noise).
    cycles: u64,
    /// Tracked vs projected marker centre, pixels.
    track_bound_px: f64,
    /// Fast mode vs tracked centroid, pixels.
    fast_bound_px: f64,
    /// Four-corner map from tracked corners vs the camera model, metres and
    /// pixels.
    map_bound_m: f64,
    map_bound_px: f64,
    /// Render, track and map to the table vs the true flange position, metres.
    chain_bound_m: f64,
}

/// For one camera, with one renderer, over a grid of flange positions across the
/// workspace at the default flange plane:
/// 1. the tracked marker (default tracker, whole frame) against
///    [`Camera::project`] of its centre;
/// 2. the fast mode ([`Camera::observe_marker`]) against the tracked centroid
///    (within [`CLEAN_BOUND_PX`] when the camera has no point noise: the fast
///    point is then exactly [`Camera::project`]);
/// 3. the practical four-corner map: image corners tracked with the flange over
///    each workspace corner (what a learner does), its grid errors against the
///    camera model as in [`four_corner_map_from_projected_corners`], and the
///    whole chain (render, track, map to the table) against the true positions.
fn check_rendered(case: &Rendered) {
    let label = case.label;
    let mut rig = Rig::new(&case.config);
    let camera = rig.camera();
    let z = marker_z(&rig.scene);
    let mut cycle = 0;

    let (mut track_err, mut fast_err) = (Stats::default(), Stats::default());
    // Largest distance between the centroids of one position's frames.
    let mut spread: f64 = 0.0;
    let mut tracked_at: Vec<(Point, Point)> = Vec::new();
    for xy in grid(&rig.scene, case.grid) {
        let centre = rig.marker_centre(xy);
        let projected = camera.project(centre).expect("in front of the camera");
        let mut first = None;
        for _ in 0..case.cycles {
            let seen = rig.track(centre, cycle);
            let tracked = [seen.u, seen.v];
            let e = dist(tracked, projected);
            track_err.add(e);
            assert!(
                e < case.track_bound_px,
                "{label}: flange over {xy:?}, cycle {cycle}: tracked {tracked:?} vs \
                 projected {projected:?}: {e} px"
            );
            spread = spread.max(dist(tracked, *first.get_or_insert(tracked)));

            let fast = camera.observe_marker(&rig.scene, centre, cycle);
            assert_eq!(fast.why, Visibility::Visible, "{label}: {xy:?}");
            let e = dist([fast.u, fast.v], tracked);
            fast_err.add(e);
            assert!(
                e < case.fast_bound_px,
                "{label}: flange over {xy:?}: fast mode {fast:?} vs tracked \
                 {tracked:?}: {e} px"
            );
            tracked_at.push((xy, tracked));
            cycle += 1;
        }
    }
    println!(
        "tracked vs projected, {label}: {} frames ({}x{} positions x {} cycles), \
         max {:.3} px, RMS {:.3} px (bound {} px); largest spread of one position's \
         centroids over its cycles {:.3} px",
        track_err.n,
        case.grid,
        case.grid,
        case.cycles,
        track_err.max,
        track_err.rms(),
        case.track_bound_px,
        spread
    );
    println!(
        "fast mode vs tracked, {label} (point noise σ {} px): max {:.3} px, RMS {:.3} px",
        case.config.point_noise_std_px,
        fast_err.max,
        fast_err.rms()
    );

    // The corners' first frames (the grid's corners are the default workspace's),
    // or new frames of them.
    let corners = rig.scene.workspace().corners;
    let image = corners.map(|c| match tracked_at.iter().find(|(xy, _)| *xy == c) {
        Some((_, uv)) => *uv,
        None => {
            let seen = rig.track(rig.marker_centre(c), cycle);
            cycle += 1;
            [seen.u, seen.v]
        }
    });
    let map = FourCornerMap::new(corners, image).expect("a valid map");
    let errors = map_errors(&map, &camera, z, &grid(&rig.scene, MAP_GRID));
    report(&format!("{label}, corners tracked"), errors);
    assert!(errors.1.max < case.map_bound_m, "{label}: {errors:?}");
    assert!(errors.0.max < case.map_bound_px, "{label}: {errors:?}");

    let mut chain = Stats::default();
    for (xy, tracked) in tracked_at {
        let table = map.to_table(tracked).expect("below the horizon");
        chain.add(dist(table, xy));
    }
    println!(
        "render + track + four-corner map (tracked corners), {label}: {} frames, \
         table max {:.3} mm RMS {:.3} mm",
        chain.n,
        chain.max * 1e3,
        chain.rms() * 1e3
    );
    assert!(chain.max < case.chain_bound_m, "{label}: {chain:?}");

    assert_eq!(
        rig.renderer.cache_rebuilds(),
        1,
        "a moving marker never rebuilds the background"
    );
}

/// No noise, no distortion.
#[test]
fn rendered_ideal_camera() {
    check_rendered(&Rendered {
        label: "no noise, no distortion",
        config: ideal(),
        grid: GRID,
        cycles: 1,
        track_bound_px: CLEAN_BOUND_PX,
        fast_bound_px: CLEAN_BOUND_PX,
        map_bound_m: TRACKED_IDEAL_MAP_BOUND_M,
        map_bound_px: TRACKED_IDEAL_MAP_BOUND_PX,
        chain_bound_m: TRACKED_IDEAL_CHAIN_BOUND_M,
    });
}

/// No noise, default distortion.
#[test]
fn rendered_distorted_camera() {
    check_rendered(&Rendered {
        label: "no noise, default distortion",
        config: clean_distorted(),
        grid: GRID,
        cycles: 1,
        track_bound_px: CLEAN_BOUND_PX,
        fast_bound_px: CLEAN_BOUND_PX,
        map_bound_m: TRACKED_DISTORTED_MAP_BOUND_M,
        map_bound_px: TRACKED_DISTORTED_MAP_BOUND_PX,
        chain_bound_m: TRACKED_DISTORTED_CHAIN_BOUND_M,
    });
}

/// The default camera: distortion, pixel noise σ = 2 levels, fast-mode point
/// noise σ = 0.2 px; several frames (cycles, so noise draws) per position.
///
/// Measured: the tracked centroid is bit for bit the noise-free one in every
/// frame (the printed spread over a position's cycles is 0). Pixel noise of
/// σ = 2 levels, bounded at ±6σ = ±12, never moves a pixel across the default hue
/// threshold in this scene: the table (saturation 0.18) stays below saturation
/// 0.28, the background (value 0.16) below value 0.21, the obstacles and corner
/// dots keep hues far from green, and the marker (0, 200, 0) stays within 4° of
/// 120° at saturation above 0.93. So the default noise shows up only in the fast
/// mode's point noise, not in the tracker.
#[test]
fn rendered_default_camera() {
    check_rendered(&Rendered {
        label: "default noise (2.0), default distortion",
        config: default_camera(),
        grid: NOISY_GRID,
        cycles: NOISY_CYCLES,
        track_bound_px: NOISY_BOUND_PX,
        fast_bound_px: NOISY_FAST_BOUND_PX,
        map_bound_m: TRACKED_DISTORTED_MAP_BOUND_M,
        map_bound_px: TRACKED_DISTORTED_MAP_BOUND_PX,
        chain_bound_m: TRACKED_DISTORTED_CHAIN_BOUND_M,
    });
}

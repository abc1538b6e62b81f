//! The renderer: RGB8 images of the scene and the marker, by ray casting through
//! a precomputed per-pixel ray table, with a cached static background.

use super::noise::PixelNoise;
use super::trace::{self, Surface, T_MIN};
use super::{Camera, CameraConfig, CameraError, MIN_DEPTH};
use crate::scene::{MAX_OBSTACLES, Scene};

/// Colour of pixels whose ray hits nothing (dark grey).
pub const BACKGROUND_RGB: [u8; 3] = [40, 40, 40];
/// Colour of the table top: light beige, low saturation (hue 43°, saturation 0.18).
pub const TABLE_RGB: [u8; 3] = [200, 190, 165];
/// Colour of the workspace outline on the table (neutral grey).
pub const OUTLINE_RGB: [u8; 3] = [120, 120, 120];
/// Colour of the workspace corner dots: blue, hue 230°, saturation 0.86.
pub const CORNER_RGB: [u8; 3] = [30, 60, 220];
/// Unshaded colour of the obstacles: reddish brown, hue 19°; sides and top are
/// scaled by their Lambertian shade in [`AMBIENT`], 1].
pub const OBSTACLE_RGB: [u8; 3] = [170, 85, 45];
/// Radius of the workspace corner dots on the table, metres.
pub const CORNER_DOT_RADIUS: f64 = 0.012;
/// Half width of the workspace outline on the table, metres.
pub const OUTLINE_HALF_WIDTH: f64 = 0.002;
/// Shade of an obstacle surface facing away from the light.
pub const AMBIENT: f64 = 0.35;
/// Unit direction towards the light, `normalize(−0.3, −0.5, 0.73)`: above, on the
/// camera's side, from the left.
const LIGHT: [f64; 3] = [
    -0.321_099_040_612_800_26,
    -0.535_165_067_688_000_5,
    0.781_340_998_824_480_7,
];
/// Pixels added around the marker's projected bounding box before re-tracing.
const MARKER_MARGIN_PX: f64 = 2.0;

/// Renders RGB8 frames of a [`Scene`] seen by a [`Camera`].
///
/// Images are row-major, 3 bytes per pixel (R, G, B), stride `3 × width`, top row
/// first; pixel (i, j) shows what the ray through its centre (i + 0.5, j + 0.5)
/// hits first (no anti-aliasing). The ray table — the undistorted normalised
/// direction of every pixel centre, distortion inverted once by Newton's method —
/// is built in [`Renderer::new`].
///
/// Each frame: when the scene's table, workspace or obstacles differ from the
/// cached ones (compared by content, so a different or cloned scene is never
/// mistaken for the cached one) the static background — table, workspace outline
/// and blue corner dots, shaded obstacle cylinders — and its per-pixel depth are
/// rebuilt; then the background is copied to the output with intensity noise, and
/// only the pixels of the marker disc's projected bounding box (plus a 2 px
/// margin) are re-traced against the disc and composited where the disc is
/// nearer than the background (so obstacles hide it and it hides the table).
/// Pixel noise is added to every byte: σ = [`CameraConfig::noise_std`], seeded
/// from (seed, cycle), bit-identical for the same cycle.
///
/// No heap allocation after [`Renderer::new`], also when the cache is rebuilt.
///
/// # Cost
/// Measured with `cargo bench -p mimic-sim --bench render` (criterion, optimised
/// build, one core of the development machine), default 800 × 600 camera, two
/// obstacles: a frame with the marker moving (cache hit) ≈ 0.12 ms, of which
/// ≈ 0.035 ms is pixel noise; a frame after a scene change (background rebuilt)
/// ≈ 5.6 ms; [`Renderer::new`] ≈ 27 ms; [`Camera::observe_marker`] ≈ 0.4 µs.
///
/// ```
/// use mimic_sim::{CameraConfig, EePlane, Renderer, Scene};
///
/// let mut renderer = Renderer::new(&CameraConfig::default()).expect("valid");
/// let mut scene = Scene::default();
/// scene.add(0.70, 0.20, 0.05, 0.15).expect("room for it");
/// let mut frame = vec![0u8; renderer.frame_len()];
/// for cycle in 0..3 {
///     let flange = [0.50 + 0.05 * cycle as f64, -0.1, EePlane::default().z()];
///     renderer
///         .render(&scene, scene.marker_centre(flange), cycle, &mut frame)
///         .expect("buffer of frame_len bytes");
/// }
/// assert_eq!(renderer.cache_rebuilds(), 1);
/// ```
#[derive(Clone)]
pub struct Renderer {
    camera: Camera,
    /// Undistorted normalised coordinates of every pixel centre, row-major.
    rays: Vec<[f64; 2]>,
    background: Vec<u8>,
    /// Camera depth of the background's nearest hit per pixel (∞ = nothing).
    depth: Vec<f32>,
    cached: Option<Scene>,
    noise: PixelNoise,
    rebuilds: u64,
}

impl core::fmt::Debug for Renderer {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("Renderer")
            .field("camera", &self.camera)
            .field("noise", &self.noise)
            .field(
                "cached_revision",
                &self.cached.as_ref().map(Scene::revision),
            )
            .field("rebuilds", &self.rebuilds)
            .finish_non_exhaustive()
    }
}

impl Renderer {
    /// A renderer for the camera of `config` (validated): builds the ray table
    /// (16 bytes per pixel), the background and depth buffers and the noise table
    /// (about 13 MB for 800 × 600).
    pub fn new(config: &CameraConfig) -> Result<Self, CameraError> {
        let camera = Camera::new(config)?;
        let (w, h) = (config.width as usize, config.height as usize);
        let mut rays = Vec::with_capacity(w * h);
        for j in 0..h {
            for i in 0..w {
                let d = camera.pixel_to_normalised([i as f64 + 0.5, j as f64 + 0.5]);
                // Inside the image the distortion is invertible (validated); the
                // fallback is never taken.
                rays.push(camera.distortion.undistort(d).unwrap_or(d));
            }
        }
        Ok(Self {
            camera,
            rays,
            background: vec![0; config.frame_len()],
            depth: vec![f32::INFINITY; w * h],
            cached: None,
            noise: PixelNoise::new(config.seed, config.noise_std),
            rebuilds: 0,
        })
    }

    /// The camera.
    pub fn camera(&self) -> &Camera {
        &self.camera
    }

    /// Bytes of one frame: width × height × 3.
    pub fn frame_len(&self) -> usize {
        self.camera.config.frame_len()
    }

    /// How many times the static background has been built.
    pub fn cache_rebuilds(&self) -> u64 {
        self.rebuilds
    }

    /// Renders frame `cycle` of `scene` with the marker disc centred at
    /// `marker_centre` (base frame, metres; usually
    /// [`Scene::marker_centre`] of the flange) into `out` (see the type's docs for
    /// the layout). A non-finite `marker_centre` renders no marker. Fails only
    /// when `out` is not [`Renderer::frame_len`] bytes long.
    pub fn render(
        &mut self,
        scene: &Scene,
        marker_centre: [f64; 3],
        cycle: u64,
        out: &mut [u8],
    ) -> Result<(), CameraError> {
        if out.len() != self.frame_len() {
            return Err(CameraError::BufferSize {
                expected: self.frame_len(),
                got: out.len(),
            });
        }
        if !self.cached.as_ref().is_some_and(|c| c.same_static(scene)) {
            self.rebuild(scene);
            self.cached = Some(scene.clone());
        }
        let key = self.noise.frame_key(cycle);
        self.noise.copy_with_noise(key, &self.background, out);
        self.composite_marker(scene, marker_centre, key, out);
        Ok(())
    }

    fn rebuild(&mut self, scene: &Scene) {
        self.rebuilds += 1;
        let cam = &self.camera;
        let origin = cam.config.position;
        let obstacles = scene.obstacles();
        // Normalised-image bounding boxes of the obstacles, from the corners of
        // their 3D bounding boxes (exact for a pinhole when all are in front).
        let mut cull = [[
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
        ]; MAX_OBSTACLES];
        for (b, o) in cull.iter_mut().zip(obstacles) {
            let mut bb = [
                f64::INFINITY,
                f64::NEG_INFINITY,
                f64::INFINITY,
                f64::NEG_INFINITY,
            ];
            let mut all_in_front = true;
            for k in 0..8 {
                let p = [
                    o.x + if k & 1 == 0 { -o.radius } else { o.radius },
                    o.y + if k & 2 == 0 { -o.radius } else { o.radius },
                    scene.table_z() + if k & 4 == 0 { 0.0 } else { o.height },
                ];
                match cam.normalised(p) {
                    Some([x, y]) => {
                        bb = [bb[0].min(x), bb[1].max(x), bb[2].min(y), bb[3].max(y)];
                    }
                    None => all_in_front = false,
                }
            }
            if all_in_front {
                let pad = 1e-9;
                *b = [bb[0] - pad, bb[1] + pad, bb[2] - pad, bb[3] + pad];
            }
        }
        let marks = TableMarks::new(scene);
        for ((n, px), depth) in self
            .rays
            .iter()
            .zip(self.background.chunks_exact_mut(3))
            .zip(self.depth.iter_mut())
        {
            let dir = cam.world_direction(*n);
            let mut best = f64::INFINITY;
            let mut rgb = BACKGROUND_RGB;
            if let Some(t) = trace::hit_table(scene, origin, dir) {
                best = t;
                rgb = marks.colour(origin[0] + t * dir[0], origin[1] + t * dir[1]);
            }
            for (o, b) in obstacles.iter().zip(&cull) {
                if n[0] < b[0] || n[0] > b[1] || n[1] < b[2] || n[1] > b[3] {
                    continue;
                }
                if let Some((t, surface)) = trace::hit_obstacle(o, scene.table_z(), origin, dir)
                    && t < best
                {
                    best = t;
                    let lambert = match surface {
                        Surface::Side(nx, ny) => nx * LIGHT[0] + ny * LIGHT[1],
                        Surface::Top => LIGHT[2],
                    };
                    rgb = shade(OBSTACLE_RGB, AMBIENT + (1.0 - AMBIENT) * lambert.max(0.0));
                }
            }
            px.copy_from_slice(&rgb);
            *depth = best as f32;
        }
    }

    fn composite_marker(&self, scene: &Scene, centre: [f64; 3], key: u64, out: &mut [u8]) {
        if !centre.iter().all(|v| v.is_finite()) {
            return;
        }
        let cam = &self.camera;
        let (w, h) = (cam.config.width as usize, cam.config.height as usize);
        let marker = scene.marker();
        if !(cam.to_camera(centre)[2] + marker.radius >= MIN_DEPTH) {
            // The whole disc is behind the camera.
            return;
        }
        let r2 = marker.radius * marker.radius;
        let (i0, i1, j0, j1) = match cam.disc_footprint(centre, marker.radius) {
            Some(b) => {
                let clip = |v: f64, max: usize| v.clamp(0.0, max as f64) as usize;
                (
                    clip((b[0] - MARKER_MARGIN_PX).floor(), w),
                    clip((b[1] + MARKER_MARGIN_PX).ceil(), w),
                    clip((b[2] - MARKER_MARGIN_PX).floor(), h),
                    clip((b[3] + MARKER_MARGIN_PX).ceil(), h),
                )
            }
            // Part of the disc does not project (behind the camera or outside the
            // lens's field): re-trace the whole image.
            None => (0, w, 0, h),
        };
        let origin = cam.config.position;
        for j in j0..j1 {
            for i in i0..i1 {
                let idx = j * w + i;
                let dir = cam.world_direction(self.rays[idx]);
                if dir[2] == 0.0 {
                    continue;
                }
                let t = (centre[2] - origin[2]) / dir[2];
                if !(t > T_MIN) || t >= f64::from(self.depth[idx]) {
                    continue;
                }
                let (dx, dy) = (
                    origin[0] + t * dir[0] - centre[0],
                    origin[1] + t * dir[1] - centre[1],
                );
                if dx * dx + dy * dy <= r2 {
                    for (c, value) in marker.rgb.iter().enumerate() {
                        let byte = 3 * idx + c;
                        out[byte] = self.noise.add_at(key, byte, *value);
                    }
                }
            }
        }
    }
}

/// `rgb` scaled by `s` in [0, 1], rounded.
fn shade(rgb: [u8; 3], s: f64) -> [u8; 3] {
    rgb.map(|c| (f64::from(c) * s).round().clamp(0.0, 255.0) as u8)
}

/// The workspace marks on the table: outline and corner dots.
struct TableMarks {
    corners: [[f64; 2]; 4],
    /// Bounding box of the marks, `[x_min, x_max, y_min, y_max]`.
    bbox: [f64; 4],
}

impl TableMarks {
    fn new(scene: &Scene) -> Self {
        let corners = scene.workspace().corners;
        let pad = CORNER_DOT_RADIUS.max(OUTLINE_HALF_WIDTH);
        let mut bbox = [
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        for c in &corners {
            bbox = [
                bbox[0].min(c[0]),
                bbox[1].max(c[0]),
                bbox[2].min(c[1]),
                bbox[3].max(c[1]),
            ];
        }
        Self {
            corners,
            bbox: [bbox[0] - pad, bbox[1] + pad, bbox[2] - pad, bbox[3] + pad],
        }
    }

    /// Colour of table point (x, y).
    fn colour(&self, x: f64, y: f64) -> [u8; 3] {
        let b = &self.bbox;
        if x < b[0] || x > b[1] || y < b[2] || y > b[3] {
            return TABLE_RGB;
        }
        let c = &self.corners;
        let dots = CORNER_DOT_RADIUS * CORNER_DOT_RADIUS;
        if c.iter()
            .any(|p| (x - p[0]).powi(2) + (y - p[1]).powi(2) <= dots)
        {
            return CORNER_RGB;
        }
        let line = OUTLINE_HALF_WIDTH * OUTLINE_HALF_WIDTH;
        for k in 0..4 {
            let (p, q) = (c[k], c[(k + 1) % 4]);
            let (ex, ey) = (q[0] - p[0], q[1] - p[1]);
            let s = (((x - p[0]) * ex + (y - p[1]) * ey) / (ex * ex + ey * ey)).clamp(0.0, 1.0);
            let (dx, dy) = (x - p[0] - s * ex, y - p[1] - s * ey);
            if dx * dx + dy * dy <= line {
                return OUTLINE_RGB;
            }
        }
        TABLE_RGB
    }
}

//! The virtual camera: a pinhole with radial distortion that overlooks the
//! workspace from the side and slightly above (paper §3.3, Fig. 16–17), a renderer
//! of RGB8 images with pixel noise, and a fast mode that reports the projected
//! marker point without an image.
//!
//! The model, the pixel convention and the noise are documented on [`Camera`],
//! the default camera on [`CameraConfig`].

// `!(a <= b)` is used on purpose throughout: it is true for NaN, so one test
// refuses out-of-range and non-finite values alike.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod noise;
mod render;
#[cfg(test)]
mod tests;
mod trace;

pub use render::{
    AMBIENT, BACKGROUND_RGB, CORNER_DOT_RADIUS, CORNER_RGB, OBSTACLE_RGB, OUTLINE_HALF_WIDTH,
    OUTLINE_RGB, Renderer, TABLE_RGB,
};

use crate::pose::Mat3;
use crate::scene::Scene;

/// Largest image width or height, pixels.
pub const MAX_IMAGE_SIZE: u32 = 4096;
/// Largest `|coordinate|` of the camera position and look-at point, metres.
pub const MAX_CAMERA_COORD: f64 = 100.0;
/// Largest pixel intensity noise σ, 8-bit levels.
pub const MAX_NOISE_STD: f64 = 20.0;
/// Largest fast-mode point noise σ, pixels.
pub const MAX_POINT_NOISE_STD_PX: f64 = 50.0;
/// Points closer to the camera plane than this (camera z, metres) do not project.
pub const MIN_DEPTH: f64 = 1e-9;
/// Rim points sampled to find the image footprint of the marker disc.
const RIM_SAMPLES: usize = 32;

/// What the camera delivers: rendered images, or only the projected marker point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CameraMode {
    /// Render RGB8 images ([`Renderer::render`]).
    #[default]
    Render,
    /// Report the projected marker point ([`Camera::observe_marker`]), no image.
    Fast,
}

/// Everything a configuration file says about the camera (`[camera]` in the
/// daemon's TOML); every field is optional. Pixels follow [`Camera`]'s
/// convention (pixel centres at integer + 0.5). The intrinsic defaults are for the
/// default 800 × 600 image: set `cx`, `cy` (and `fx`, `fy`) too when changing the
/// size.
///
/// # Default camera
/// 800 × 600, `fx = fy = 900` px (horizontal field of view 47.9°), principal point
/// (400, 300), at (0.625, −1.5, 0.9) looking at (0.625, 0, 0.05): from the side of
/// the workspace (base −y), 0.9 m above the table, 29.5° down. The whole table
/// (x ∈ [0.2, 1.1], y ∈ [−0.6, 0.6]) is in the image; the workspace spans about
/// u ∈ [290, 510], v ∈ [243, 434] on the table, and the marker over it at the
/// default flange plane v ∈ [116, 269]. Mild barrel distortion `k1 = −0.05`;
/// intensity noise σ = 2 levels; fast-mode point noise σ = 0.2 px; 25 Hz.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CameraConfig {
    /// Image width, pixels, 1..=4096.
    pub width: u32,
    /// Image height, pixels, 1..=4096.
    pub height: u32,
    /// Focal length along u, pixels.
    pub fx: f64,
    /// Focal length along v, pixels.
    pub fy: f64,
    /// Principal point u, pixels, in [0, width].
    pub cx: f64,
    /// Principal point v, pixels, in [0, height].
    pub cy: f64,
    /// Camera centre, base frame, metres.
    pub position: [f64; 3],
    /// Point the optical axis passes through, base frame, metres.
    pub look_at: [f64; 3],
    /// Radial distortion coefficient of r² (negative = barrel).
    pub k1: f64,
    /// Radial distortion coefficient of r⁴.
    pub k2: f64,
    /// Gaussian-like pixel intensity noise σ, 8-bit levels, in [0, 20].
    pub noise_std: f64,
    /// Gaussian-like noise σ of the fast mode's reported point, pixels, in [0, 50].
    pub point_noise_std_px: f64,
    /// Frame rate, Hz, in (0, 1000] (the daemon's business: the camera itself
    /// renders whatever cycle it is asked for).
    pub rate_hz: f64,
    /// Rendered images or the fast marker point.
    pub mode: CameraMode,
    /// Seed of every noise sample.
    pub seed: u64,
}

impl Default for CameraConfig {
    /// The camera of the "Default camera" section above.
    fn default() -> Self {
        Self {
            width: 800,
            height: 600,
            fx: 900.0,
            fy: 900.0,
            cx: 400.0,
            cy: 300.0,
            position: [0.625, -1.5, 0.9],
            look_at: [0.625, 0.0, 0.05],
            k1: -0.05,
            k2: 0.0,
            noise_std: 2.0,
            point_noise_std_px: 0.2,
            rate_hz: 25.0,
            mode: CameraMode::Render,
            seed: 0x5EED_CA3E_0000_0001,
        }
    }
}

/// A camera value that cannot describe a working camera, or a bad call.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CameraError {
    /// A value is not finite or out of its range.
    #[error("camera {field} = {value} is not in {allowed}")]
    BadValue {
        /// Which value.
        field: &'static str,
        /// Its value.
        value: f64,
        /// The allowed range, in words.
        allowed: &'static str,
    },
    /// The image width or height is 0 or too large.
    #[error("camera {field} = {value} px is not in 1..=4096")]
    BadSize {
        /// `width` or `height`.
        field: &'static str,
        /// Its value.
        value: u32,
    },
    /// The camera looks at its own position.
    #[error("camera look_at {look_at:?} is the camera position")]
    LookAtIsPosition {
        /// The look-at point, metres.
        look_at: [f64; 3],
    },
    /// The optical axis is vertical, so "up" does not fix the image's roll.
    #[error("camera looks straight up or down (direction {direction:?}); tilt it")]
    LooksVertical {
        /// `look_at − position`, metres.
        direction: [f64; 3],
    },
    /// The distortion folds over (stops growing with the radius) inside the image.
    #[error(
        "distortion k1 = {k1}, k2 = {k2} folds over at distorted radius {fold_radius}, \
         inside the image (corner radius {image_radius}; at most 95 % of the fold allowed)"
    )]
    DistortionFolds {
        /// The r² coefficient.
        k1: f64,
        /// The r⁴ coefficient.
        k2: f64,
        /// Largest distorted normalised radius of an image corner.
        image_radius: f64,
        /// Distorted normalised radius where the distortion stops being monotone.
        fold_radius: f64,
    },
    /// An image buffer of the wrong length.
    #[error("image buffer holds {got} bytes, a frame needs {expected} (width × height × 3)")]
    BufferSize {
        /// width × height × 3.
        expected: usize,
        /// The buffer's length.
        got: usize,
    },
}

impl CameraConfig {
    /// Control cycles between frames at the control rate `rate_hz`: the
    /// control rate over the camera's rate, at least 1.
    pub fn cycles_per_frame(&self, rate_hz: f64) -> u64 {
        (rate_hz / self.rate_hz).round().max(1.0) as u64
    }

    /// Checks every value: sizes in 1..=[`MAX_IMAGE_SIZE`]; `fx`, `fy` in
    /// [1, 1e5]; the principal point inside the image; position and look-at finite
    /// within [`MAX_CAMERA_COORD`], apart by at least 1 mm, the optical axis not
    /// within 0.06° of vertical; `k1`, `k2` in [−10, 10] and monotone up to the
    /// image corners with 5 % to spare; noise σ within [0, [`MAX_NOISE_STD`]] and
    /// [0, [`MAX_POINT_NOISE_STD_PX`]]; `rate_hz` in (0, 1000].
    pub fn validate(&self) -> Result<(), CameraError> {
        for (field, value) in [("width", self.width), ("height", self.height)] {
            if value == 0 || value > MAX_IMAGE_SIZE {
                return Err(CameraError::BadSize { field, value });
            }
        }
        let (w, h) = (f64::from(self.width), f64::from(self.height));
        let check = |field, value: f64, ok: bool, allowed| {
            if ok && value.is_finite() {
                Ok(())
            } else {
                Err(CameraError::BadValue {
                    field,
                    value,
                    allowed,
                })
            }
        };
        check("fx", self.fx, (1.0..=1e5).contains(&self.fx), "[1, 1e5] px")?;
        check("fy", self.fy, (1.0..=1e5).contains(&self.fy), "[1, 1e5] px")?;
        check("cx", self.cx, (0.0..=w).contains(&self.cx), "[0, width] px")?;
        check(
            "cy",
            self.cy,
            (0.0..=h).contains(&self.cy),
            "[0, height] px",
        )?;
        for (field, p) in [("position", self.position), ("look_at", self.look_at)] {
            for value in p {
                let ok = value.abs() <= MAX_CAMERA_COORD;
                check(field, value, ok, "[-100, 100] m")?;
            }
        }
        let d = sub(self.look_at, self.position);
        let length = norm(d);
        if !(length >= 1e-3) {
            return Err(CameraError::LookAtIsPosition {
                look_at: self.look_at,
            });
        }
        if !(d[0].hypot(d[1]) >= 1e-3 * length) {
            return Err(CameraError::LooksVertical { direction: d });
        }
        check("k1", self.k1, self.k1.abs() <= 10.0, "[-10, 10]")?;
        check("k2", self.k2, self.k2.abs() <= 10.0, "[-10, 10]")?;
        let image_radius = [(0.0, 0.0), (w, 0.0), (0.0, h), (w, h)]
            .iter()
            .map(|&(u, v)| ((u - self.cx) / self.fx).hypot((v - self.cy) / self.fy))
            .fold(0.0, f64::max);
        let fold_radius = Distortion::new(self.k1, self.k2).fold_rd;
        if !(image_radius <= 0.95 * fold_radius) {
            return Err(CameraError::DistortionFolds {
                k1: self.k1,
                k2: self.k2,
                image_radius,
                fold_radius,
            });
        }
        let ok = (0.0..=MAX_NOISE_STD).contains(&self.noise_std);
        check("noise_std", self.noise_std, ok, "[0, 20] levels")?;
        let ok = (0.0..=MAX_POINT_NOISE_STD_PX).contains(&self.point_noise_std_px);
        check(
            "point_noise_std_px",
            self.point_noise_std_px,
            ok,
            "[0, 50] px",
        )?;
        let ok = self.rate_hz > 0.0 && self.rate_hz <= 1000.0;
        check("rate_hz", self.rate_hz, ok, "(0, 1000] Hz")?;
        Ok(())
    }

    /// This camera with a strong barrel distortion, `k1 = −1.5`, `k2 = 1.2`
    /// (every other value kept): a cheap wide-angle lens, for testing how a
    /// learner copes with a lens its four-corner calibration does not model.
    ///
    /// With `9·k1² < 20·k2` the distortion never folds over, so it passes
    /// [`CameraConfig::validate`] for any image size (the default's barrel
    /// `k1 = −0.05` cannot simply be scaled up: without `k2`, `k1` below
    /// −0.43 folds inside the default image). On the default camera the
    /// workspace sits near the optical axis (normalised radius ≤ 0.24), where
    /// the default lens bends the workspace's edges by under 0.1 px; this one
    /// bends them by 2.2 px at the marker's height (2.8 px on the table),
    /// leaves up to 3.5 px between a marker point and where the homography of
    /// the four workspace corners puts it (0.12 px with the default lens), and
    /// moves the marker over the workspace corners by 3.5–14 px from where the
    /// default lens shows it. The image corners see out to a normalised
    /// radius of 0.93 instead of 0.56 (the whole table stays in view).
    pub fn with_strong_distortion(self) -> Self {
        Self {
            k1: -1.5,
            k2: 1.2,
            ..self
        }
    }

    /// Bytes of one RGB8 frame: width × height × 3.
    pub fn frame_len(&self) -> usize {
        self.width as usize * self.height as usize * 3
    }
}

/// Radial distortion `r_d = r·(1 + k1·r² + k2·r⁴)` and where it stops being
/// monotone.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Distortion {
    k1: f64,
    k2: f64,
    /// Undistorted r² up to which `r_d` grows with `r` (infinite when always).
    fold_r2: f64,
    /// `r_d` at that radius.
    fold_rd: f64,
}

impl Distortion {
    fn new(k1: f64, k2: f64) -> Self {
        // d r_d / d r = 1 + 3 k1 s + 5 k2 s², s = r²: its smallest positive root.
        let fold_r2 = if k2 == 0.0 {
            if k1 < 0.0 {
                -1.0 / (3.0 * k1)
            } else {
                f64::INFINITY
            }
        } else {
            let disc = 9.0 * k1 * k1 - 20.0 * k2;
            if disc < 0.0 {
                f64::INFINITY
            } else {
                let sq = disc.sqrt();
                [
                    (-3.0 * k1 - sq) / (10.0 * k2),
                    (-3.0 * k1 + sq) / (10.0 * k2),
                ]
                .into_iter()
                .filter(|s| *s > 0.0)
                .fold(f64::INFINITY, f64::min)
            }
        };
        let fold_rd = if fold_r2.is_finite() {
            fold_r2.sqrt() * (1.0 + k1 * fold_r2 + k2 * fold_r2 * fold_r2)
        } else {
            f64::INFINITY
        };
        Self {
            k1,
            k2,
            fold_r2,
            fold_rd,
        }
    }

    fn is_identity(&self) -> bool {
        self.k1 == 0.0 && self.k2 == 0.0
    }

    /// Distorted normalised point; `None` beyond the fold.
    fn distort(&self, [x, y]: [f64; 2]) -> Option<[f64; 2]> {
        let r2 = x * x + y * y;
        if !(r2 <= self.fold_r2) {
            return None;
        }
        let d = 1.0 + r2 * (self.k1 + self.k2 * r2);
        Some([x * d, y * d])
    }

    /// Undistorted normalised point by Newton's method on the radius (quadratic
    /// convergence; at most 30 steps, usually 3–5); `None` at or beyond the fold.
    fn undistort(&self, [xd, yd]: [f64; 2]) -> Option<[f64; 2]> {
        let rd = xd.hypot(yd);
        if !(rd < self.fold_rd) {
            return None;
        }
        if self.is_identity() || rd == 0.0 {
            return Some([xd, yd]);
        }
        let r_max = self.fold_r2.sqrt();
        let mut r = rd.min(r_max);
        for _ in 0..30 {
            let r2 = r * r;
            let g = r * (1.0 + r2 * (self.k1 + self.k2 * r2)) - rd;
            let dg = 1.0 + r2 * (3.0 * self.k1 + 5.0 * self.k2 * r2);
            let step = g / dg;
            r = (r - step).clamp(0.0, r_max);
            if step.abs() <= 1e-16 * r {
                break;
            }
        }
        let s = r / rd;
        Some([xd * s, yd * s])
    }
}

/// Why the marker is or is not visible (fast mode).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Visibility {
    /// The whole disc projects inside the image and the ray to its centre is free.
    Visible,
    /// The marker centre is not in front of the camera.
    BehindCamera,
    /// Some of the projected disc is outside the image (or outside the lens's
    /// field).
    OutOfView,
    /// The ray from the camera to the marker centre hits an obstacle (or the
    /// table) first.
    Occluded,
}

/// What the fast mode reports for one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MarkerPoint {
    /// `why == Visibility::Visible`.
    pub visible: bool,
    /// Projected marker centre u (with distortion and point noise), pixels; NaN
    /// when the centre does not project (behind the camera, outside the lens).
    pub u: f64,
    /// Projected marker centre v, pixels; NaN when the centre does not project.
    pub v: f64,
    /// Why it is (not) visible.
    pub why: Visibility,
}

/// The camera's geometry: intrinsics, pose and distortion, from a validated
/// [`CameraConfig`]. Cheap to build and to copy; the per-pixel ray table lives in
/// the [`Renderer`], so the fast mode needs only this.
///
/// # Model
/// The camera sits at [`CameraConfig::position`] and looks at
/// [`CameraConfig::look_at`], world up = base +z. Its frame is x right, y down,
/// z forward (the optical axis): `z_c = normalize(look_at − position)`,
/// `x_c = normalize(z_c × ẑ)`, `y_c = z_c × x_c`; [`Camera::rotation`] has these
/// three axes as its rows and maps world to camera coordinates,
/// `p_c = R·(p − position)`.
///
/// A point `(X, Y, Z)` in the camera frame, `Z > 0`, has normalised coordinates
/// `x = X/Z, y = Y/Z`, radius `r² = x² + y²`, is distorted radially to
/// `(x, y)·(1 + k1·r² + k2·r⁴)` and lands at pixel
/// `u = cx + fx·x_d`, `v = cy + fy·y_d`. The distortion must be monotone in `r`
/// over the whole image ([`CameraConfig::validate`] checks that), so it has a
/// unique inverse there; points beyond the radius where it folds over are outside
/// the lens's field and do not project.
///
/// # Pixel convention
/// Continuous image coordinates, `u` to the right, `v` down, origin at the
/// top-left corner of the image: pixel (column `i`, row `j`) covers
/// `[i, i+1) × [j, j+1)` and its centre is at **(i + 0.5, j + 0.5)**. The image
/// spans `[0, width] × [0, height]`, and the default principal point (400, 300) is
/// its exact centre. The renderer decides a pixel by the ray through its centre,
/// so a tracker's centroid of pixel indices must add 0.5 to compare with
/// [`Camera::project`].
///
/// # Noise
/// Deterministic and the same on every platform: a counter-based generator (the
/// output function of SplitMix64, Steele, Lea & Flood 2014, applied to
/// `key + (counter + 1)·0x9E3779B97F4A7C15`) keyed by the configured seed, a
/// stream number and the frame's cycle; Gaussian-like samples are Irwin–Hall sums
/// of twelve 16-bit uniforms (mean 0, variance 1, bounded at ±6σ), computed with
/// exactly rounded arithmetic only. The same cycle gives a bit-identical frame
/// and point; see [`Renderer`] for how pixel noise stays cheap.
///
/// ```
/// use mimic_sim::{Camera, CameraConfig, EePlane, Scene, Visibility};
///
/// let camera = Camera::new(&CameraConfig::default()).expect("valid");
/// let scene = Scene::default();
/// // The marker over the middle of the workspace, flange at the default plane.
/// let centre = scene.marker_centre([0.625, 0.0, EePlane::default().z()]);
/// let uv = camera.project(centre).expect("in front of the camera");
/// assert!(camera.contains(uv, 30.0));
/// let seen = camera.observe_marker(&scene, centre, 0);
/// assert_eq!(seen.why, Visibility::Visible);
/// assert!((seen.u - uv[0]).abs() < 2.0 && (seen.v - uv[1]).abs() < 2.0);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Camera {
    config: CameraConfig,
    rotation: Mat3,
    distortion: Distortion,
}

impl Camera {
    /// The camera of `config` after [`CameraConfig::validate`].
    pub fn new(config: &CameraConfig) -> Result<Self, CameraError> {
        config.validate()?;
        let forward = normalize(sub(config.look_at, config.position));
        let right = normalize(cross(forward, [0.0, 0.0, 1.0]));
        let down = cross(forward, right);
        Ok(Self {
            config: *config,
            rotation: [right, down, forward],
            distortion: Distortion::new(config.k1, config.k2),
        })
    }

    /// The configuration the camera was built from.
    pub fn config(&self) -> &CameraConfig {
        &self.config
    }

    /// Image width, pixels.
    pub fn width(&self) -> u32 {
        self.config.width
    }

    /// Image height, pixels.
    pub fn height(&self) -> u32 {
        self.config.height
    }

    /// Camera centre, base frame, metres.
    pub fn position(&self) -> [f64; 3] {
        self.config.position
    }

    /// World-to-camera rotation: rows are the camera's x (right), y (down) and z
    /// (forward) axes in the base frame.
    pub fn rotation(&self) -> Mat3 {
        self.rotation
    }

    /// `p_world` in the camera frame (x right, y down, z forward), metres.
    pub fn to_camera(&self, p_world: [f64; 3]) -> [f64; 3] {
        let d = sub(p_world, self.config.position);
        let r = &self.rotation;
        [dot(r[0], d), dot(r[1], d), dot(r[2], d)]
    }

    /// Normalised undistorted coordinates `(X/Z, Y/Z)` of `p_world`; `None` when
    /// it is not at least [`MIN_DEPTH`] in front of the camera or not finite.
    fn normalised(&self, p_world: [f64; 3]) -> Option<[f64; 2]> {
        let [x, y, z] = self.to_camera(p_world);
        if !(z >= MIN_DEPTH) {
            return None;
        }
        let n = [x / z, y / z];
        (n[0].is_finite() && n[1].is_finite()).then_some(n)
    }

    fn normalised_to_pixel(&self, [x, y]: [f64; 2]) -> [f64; 2] {
        let c = &self.config;
        [c.cx + c.fx * x, c.cy + c.fy * y]
    }

    fn pixel_to_normalised(&self, [u, v]: [f64; 2]) -> [f64; 2] {
        let c = &self.config;
        [(u - c.cx) / c.fx, (v - c.cy) / c.fy]
    }

    /// Pixel coordinates (module convention) of `p_world`, with distortion.
    /// `None` when the point is not in front of the camera, or beyond the radius
    /// where the distortion folds over (outside the lens's field). The result may
    /// lie outside the image; see [`Camera::contains`].
    pub fn project(&self, p_world: [f64; 3]) -> Option<[f64; 2]> {
        let n = self.normalised(p_world)?;
        Some(self.normalised_to_pixel(self.distortion.distort(n)?))
    }

    /// Pixel coordinates of `p_world` through the ideal pinhole, without
    /// distortion. `None` when the point is not in front of the camera.
    pub fn project_undistorted(&self, p_world: [f64; 3]) -> Option<[f64; 2]> {
        Some(self.normalised_to_pixel(self.normalised(p_world)?))
    }

    /// The distorted image point of ideal (undistorted) image point `uv`, pixels;
    /// `None` beyond the fold.
    pub fn distort(&self, uv: [f64; 2]) -> Option<[f64; 2]> {
        Some(self.normalised_to_pixel(self.distortion.distort(self.pixel_to_normalised(uv))?))
    }

    /// The ideal (undistorted) image point of distorted image point `uv`, pixels;
    /// `None` beyond the fold (never inside the image).
    pub fn undistort(&self, uv: [f64; 2]) -> Option<[f64; 2]> {
        Some(self.normalised_to_pixel(self.distortion.undistort(self.pixel_to_normalised(uv))?))
    }

    /// Unit direction, base frame, of the ray through image point (`u`, `v`)
    /// (module convention: the centre of pixel (i, j) is (i + 0.5, j + 0.5)),
    /// distortion undone. `None` beyond the fold (never inside the image).
    pub fn pixel_ray(&self, u: f64, v: f64) -> Option<[f64; 3]> {
        let [x, y] = self
            .distortion
            .undistort(self.pixel_to_normalised([u, v]))?;
        Some(normalize(self.world_direction([x, y])))
    }

    /// `Rᵀ·(x, y, 1)`: the base-frame direction whose camera depth is 1, for
    /// normalised coordinates (x, y). A ray `position + t·d` is at depth `t`.
    fn world_direction(&self, [x, y]: [f64; 2]) -> [f64; 3] {
        let r = &self.rotation;
        [
            r[0][0] * x + r[1][0] * y + r[2][0],
            r[0][1] * x + r[1][1] * y + r[2][1],
            r[0][2] * x + r[1][2] * y + r[2][2],
        ]
    }

    /// The same camera after a rigid motion (a bumped tripod): turned by
    /// `angle_rad` (right-handed) about `axis` (base frame, any length, through
    /// the camera centre), then shifted by `shift`, metres. Intrinsics,
    /// distortion and noise are kept.
    ///
    /// The returned camera's [`Camera::config`] holds the new position and a
    /// look-at on the new optical axis at the old distance. A turn about the
    /// vertical or about the camera's own x axis keeps the image's horizon
    /// level; any other axis also rolls the camera, and that roll is kept only
    /// in the returned camera (`Camera::new(moved.config())` would level it
    /// again).
    ///
    /// Errors: a non-finite `shift` or `angle_rad`, an axis that is zero or not
    /// finite while the angle is not 0, or a moved camera that
    /// [`CameraConfig::validate`] refuses (out of bounds, looking straight up
    /// or down).
    pub fn moved(
        &self,
        shift: [f64; 3],
        axis: [f64; 3],
        angle_rad: f64,
    ) -> Result<Camera, CameraError> {
        for value in shift {
            if !value.is_finite() {
                return Err(CameraError::BadValue {
                    field: "shift",
                    value,
                    allowed: "finite metres",
                });
            }
        }
        if !angle_rad.is_finite() {
            return Err(CameraError::BadValue {
                field: "angle",
                value: angle_rad,
                allowed: "finite radians",
            });
        }
        let turn = if angle_rad == 0.0 {
            crate::pose::IDENTITY3
        } else {
            let length = norm(axis);
            if !(length > 0.0 && length.is_finite()) {
                return Err(CameraError::BadValue {
                    field: "axis",
                    value: length,
                    allowed: "a finite non-zero length",
                });
            }
            rotation_about(normalize(axis), angle_rad)
        };
        let apply = |v: [f64; 3]| [dot(turn[0], v), dot(turn[1], v), dot(turn[2], v)];
        let position = add(self.config.position, shift);
        let look = apply(sub(self.config.look_at, self.config.position));
        let config = CameraConfig {
            position,
            look_at: add(position, look),
            ..self.config
        };
        config.validate()?;
        let r = &self.rotation;
        Ok(Self {
            config,
            rotation: [apply(r[0]), apply(r[1]), apply(r[2])],
            distortion: self.distortion,
        })
    }

    /// True when image point `uv` is at least `margin` pixels inside the image.
    pub fn contains(&self, uv: [f64; 2], margin: f64) -> bool {
        let (w, h) = (f64::from(self.config.width), f64::from(self.config.height));
        uv[0] >= margin && uv[0] <= w - margin && uv[1] >= margin && uv[1] <= h - margin
    }

    /// Image bounding box `[u_min, u_max, v_min, v_max]` of a horizontal disc of
    /// `radius` at `centre`, from its centre and [`RIM_SAMPLES`] rim points
    /// projected with distortion; `None` when any of them does not project.
    fn disc_footprint(&self, centre: [f64; 3], radius: f64) -> Option<[f64; 4]> {
        let c = self.project(centre)?;
        let mut b = [c[0], c[0], c[1], c[1]];
        // (cos, sin) of the rim angle, turned by 2π/32 per sample.
        const TURN: (f64, f64) = (0.980_785_280_403_230_4, 0.195_090_322_016_128_25);
        let (mut co, mut s) = (1.0f64, 0.0f64);
        for _ in 0..RIM_SAMPLES {
            let p = self.project([centre[0] + radius * co, centre[1] + radius * s, centre[2]])?;
            (co, s) = (co * TURN.0 - s * TURN.1, s * TURN.0 + co * TURN.1);
            b = [
                b[0].min(p[0]),
                b[1].max(p[0]),
                b[2].min(p[1]),
                b[3].max(p[1]),
            ];
        }
        Some(b)
    }

    /// Fast mode: where the marker disc (radius from `scene`) centred at
    /// `marker_centre` appears in frame `cycle`, without rendering.
    ///
    /// `u`, `v` are [`Camera::project`] of the centre plus Gaussian-like noise of
    /// σ = [`CameraConfig::point_noise_std_px`] seeded from (seed, `cycle`). The
    /// verdict is, in this order: [`Visibility::BehindCamera`] when the centre is
    /// not in front of the camera; [`Visibility::OutOfView`] when the projected
    /// disc (centre and 32 rim points) is not wholly inside the image;
    /// [`Visibility::Occluded`] when the segment from the camera to the centre
    /// hits an obstacle or the table (the renderer's geometry); else
    /// [`Visibility::Visible`]. A non-finite centre is out of view, at NaN. No
    /// allocation.
    pub fn observe_marker(
        &self,
        scene: &Scene,
        marker_centre: [f64; 3],
        cycle: u64,
    ) -> MarkerPoint {
        let not_seen = |why, uv: Option<[f64; 2]>| {
            let [u, v] = uv.map_or([f64::NAN; 2], |uv| self.point_noise(uv, cycle));
            MarkerPoint {
                visible: false,
                u,
                v,
                why,
            }
        };
        if !marker_centre.iter().all(|v| v.is_finite()) {
            return not_seen(Visibility::OutOfView, None);
        }
        if !(self.to_camera(marker_centre)[2] >= MIN_DEPTH) {
            return not_seen(Visibility::BehindCamera, None);
        }
        let centre = self.project(marker_centre);
        let (w, h) = (f64::from(self.config.width), f64::from(self.config.height));
        match self.disc_footprint(marker_centre, scene.marker().radius) {
            Some(b) if b[0] >= 0.0 && b[1] <= w && b[2] >= 0.0 && b[3] <= h => {}
            _ => return not_seen(Visibility::OutOfView, centre),
        }
        let origin = self.config.position;
        let to_marker = sub(marker_centre, origin);
        if trace::segment_blocked(scene, origin, to_marker) {
            return not_seen(Visibility::Occluded, centre);
        }
        let [u, v] = centre.map_or([f64::NAN; 2], |uv| self.point_noise(uv, cycle));
        MarkerPoint {
            visible: true,
            u,
            v,
            why: Visibility::Visible,
        }
    }

    fn point_noise(&self, [u, v]: [f64; 2], cycle: u64) -> [f64; 2] {
        let std = self.config.point_noise_std_px;
        if std == 0.0 {
            return [u, v];
        }
        let key = noise::cycle_key(self.config.seed, noise::STREAM_POINT, cycle);
        [
            u + std * noise::gaussian(key, 0),
            v + std * noise::gaussian(key, 1),
        ]
    }
}

fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// Rotation by `angle` (right-handed) about unit axis `k` (Rodrigues).
fn rotation_about(k: [f64; 3], angle: f64) -> Mat3 {
    let (s, c) = angle.sin_cos();
    let t = 1.0 - c;
    let [x, y, z] = k;
    [
        [c + t * x * x, t * x * y - s * z, t * x * z + s * y],
        [t * x * y + s * z, c + t * y * y, t * y * z - s * x],
        [t * x * z - s * y, t * y * z + s * x, c + t * z * z],
    ]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

fn normalize(a: [f64; 3]) -> [f64; 3] {
    let n = norm(a);
    [a[0] / n, a[1] / n, a[2] / n]
}

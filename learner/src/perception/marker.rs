//! Finding the coloured marker (paper §3.3): threshold the hue, label the
//! connected components, take the largest and its centroid.
//!
//! # What a frame costs
//! [`MarkerTracker::track`] reads every pixel once (a grey pixel is rejected by two
//! integer comparisons; only pixels that pass value and saturation get a hue),
//! stores the passing pixels as horizontal runs, joins the runs of consecutive rows
//! with a union-find, and sums per component. 0.75–1.0 ms for an 800 × 600 frame
//! with one marker on a noisy background (`learner/benches/track.rs`, release
//! build, two runs on a busy two-core development machine).
//!
//! Nothing is allocated per frame: the scratch buffers belong to the tracker, and
//! the first frame of a size reserves them for the worst case of that size (a run
//! on every other pixel): 8.6 MB for 800 × 600 with 8-connectivity, virtual memory
//! that the system backs with pages only as frames use them. Later frames of that
//! size or smaller reuse them (`learner/tests/no_alloc_track.rs` counts zero
//! allocations).
//!
//! # Accuracy
//! The centroid is the mean of the centres of the component's pixels, exact in
//! integer arithmetic up to one division. For a filled disc rendered without
//! anti-aliasing (a pixel takes the marker colour when its centre is inside the
//! disc) what remains is the sampling of the disc by the pixel grid. Measured in
//! this module's tests over 200 random sub-pixel centres per radius on a noisy
//! background: worst 0.21 px for radii 4–8 px, 0.16 px for 9–16 px, 0.14 px for
//! 17–25 px; RMS 0.05–0.11 px. Weighting edge pixels by how strongly they pass the
//! threshold cannot help such images (an edge pixel has the full marker colour), so
//! it is not done; it may pay off for a camera that blends edge pixels.

use serde::{Deserialize, Serialize};

use super::image::{RgbImage, chromatic_hue_deg, rgb_to_hsv, saturation};

/// Which pixels count as marker: a hue window around `hue_deg`, and enough
/// saturation and value for the hue to mean something. A pixel passes when its
/// [`Hsv`](super::Hsv) has `saturation >= min_saturation`, `value >= min_value`
/// and a hue within `tolerance_deg` of `hue_deg` on the colour circle. Greys (all
/// channels equal) never pass: their hue is undefined.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HueThreshold {
    /// Centre of the hue window, degrees in [0, 360). Default 120 (green).
    pub hue_deg: f64,
    /// Half-width of the hue window, degrees in (0, 180]. Default 25.
    pub tolerance_deg: f64,
    /// Smallest saturation, in [0, 1]. Default 0.45: well above the saturation of
    /// greys with sensor noise, below that of a printed colour.
    pub min_saturation: f64,
    /// Smallest value, in [0, 1]. Default 0.25: dark pixels have unreliable hue.
    pub min_value: f64,
}

impl Default for HueThreshold {
    fn default() -> Self {
        Self::GREEN
    }
}

impl HueThreshold {
    /// The default: a saturated green marker, hue 120° ± 25°, saturation ≥ 0.45,
    /// value ≥ 0.25.
    pub const GREEN: HueThreshold = HueThreshold {
        hue_deg: 120.0,
        tolerance_deg: 25.0,
        min_saturation: 0.45,
        min_value: 0.25,
    };

    /// The blue dots that mark the workspace corners: hue 230° ± 25°, with the
    /// saturation and value bounds of [`HueThreshold::GREEN`].
    pub const BLUE: HueThreshold = HueThreshold {
        hue_deg: 230.0,
        ..Self::GREEN
    };

    /// Checks that every bound is finite and in its range (see the fields).
    pub fn validate(&self) -> Result<(), MarkerError> {
        let fields = [
            ("hue_deg", self.hue_deg, "[0, 360)"),
            ("tolerance_deg", self.tolerance_deg, "(0, 180]"),
            ("min_saturation", self.min_saturation, "[0, 1]"),
            ("min_value", self.min_value, "[0, 1]"),
        ];
        for (field, value, _) in fields {
            if !value.is_finite() {
                return Err(MarkerError::NonFinite { field, value });
            }
        }
        let in_range = [
            (0.0..360.0).contains(&self.hue_deg),
            self.tolerance_deg > 0.0 && self.tolerance_deg <= 180.0,
            (0.0..=1.0).contains(&self.min_saturation),
            (0.0..=1.0).contains(&self.min_value),
        ];
        for ((field, value, range), ok) in fields.into_iter().zip(in_range) {
            if !ok {
                return Err(MarkerError::OutOfRange {
                    field,
                    value,
                    range,
                });
            }
        }
        Ok(())
    }

    /// Whether a colour passes (the definition; the tracker decides through
    /// precomputed tables that agree with it on every colour).
    pub fn passes(&self, rgb: [u8; 3]) -> bool {
        let hsv = rgb_to_hsv(rgb);
        hsv.saturation > 0.0
            && hsv.saturation >= self.min_saturation
            && hsv.value >= self.min_value
            && self.hue_within(hsv.hue_deg)
    }

    /// Whether `hue` (degrees in [0, 360)) is within the tolerance of the window's
    /// centre, the short way round the circle.
    fn hue_within(&self, hue: f64) -> bool {
        let d = (hue - self.hue_deg).abs();
        let d = if d > 180.0 { 360.0 - d } else { d };
        d <= self.tolerance_deg
    }
}

/// A [`HueThreshold`] turned into integer tables for the per-pixel test.
#[derive(Debug, Clone, Copy)]
struct CompiledThreshold {
    threshold: HueThreshold,
    /// Smallest largest channel that passes `min_value`.
    min_max: u8,
    /// Per largest channel `m`: the smallest `max - min` that passes
    /// `min_saturation` (at least 1: greys never pass; 256 for `m = 0`).
    min_spread: [u16; 256],
}

impl CompiledThreshold {
    /// Validates and tabulates `threshold` with the same arithmetic as
    /// [`HueThreshold::passes`], so both agree exactly (both tests are monotone in
    /// the tabulated quantity).
    fn new(threshold: &HueThreshold) -> Result<Self, MarkerError> {
        threshold.validate()?;
        let min_max = (0..=255u8)
            .find(|&m| f64::from(m) / 255.0 >= threshold.min_value)
            .unwrap_or(255);
        let mut min_spread = [256u16; 256];
        for (m, slot) in (1..=255u8).zip(min_spread.iter_mut().skip(1)) {
            *slot = (1..=m)
                .find(|&d| saturation(m, m - d) >= threshold.min_saturation)
                .map_or(256, u16::from);
        }
        Ok(Self {
            threshold: *threshold,
            min_max,
            min_spread,
        })
    }

    #[inline]
    fn passes(&self, rgb: [u8; 3]) -> bool {
        let [r, g, b] = rgb;
        let max = r.max(g).max(b);
        if max < self.min_max {
            return false;
        }
        let min = r.min(g).min(b);
        if u16::from(max - min) < self.min_spread[usize::from(max)] {
            return false;
        }
        self.threshold.hue_within(chromatic_hue_deg(rgb, max, min))
    }
}

/// Which neighbours join two marker pixels into one component.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Connectivity {
    /// Left, right, up, down.
    Four,
    /// The four and the diagonals (the default).
    #[default]
    Eight,
}

/// Everything a [`MarkerTracker`] needs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrackerConfig {
    /// Which pixels are marker. Default [`HueThreshold::GREEN`].
    pub threshold: HueThreshold,
    /// Fewest pixels of a marker seen whole, at least 1. Default 12 (a disc of
    /// radius 2 px); a smaller largest component is [`TrackStatus::TooSmall`].
    pub min_pixels: u32,
    /// Most pixels of a marker, at least `min_pixels`. Default 40,000 (a disc of
    /// radius 113 px); a larger largest component is [`TrackStatus::TooLarge`].
    pub max_pixels: u32,
    /// Neighbourhood of the components. Default [`Connectivity::Eight`].
    pub connectivity: Connectivity,
    /// When the second-largest component has at least `min_pixels` and at least
    /// this fraction, in (0, 1], of the largest one's pixels, the frame is
    /// [`TrackStatus::Ambiguous`]: two things look like the marker. `None` never
    /// calls a frame ambiguous. Default `Some(0.5)`.
    pub ambiguity_ratio: Option<f64>,
}

impl Default for TrackerConfig {
    fn default() -> Self {
        Self {
            threshold: HueThreshold::GREEN,
            min_pixels: 12,
            max_pixels: 40_000,
            connectivity: Connectivity::Eight,
            ambiguity_ratio: Some(0.5),
        }
    }
}

impl TrackerConfig {
    /// Checks the threshold, the pixel bounds and the ambiguity ratio.
    pub fn validate(&self) -> Result<(), MarkerError> {
        self.threshold.validate()?;
        if self.min_pixels == 0 || self.max_pixels < self.min_pixels {
            return Err(MarkerError::PixelBounds {
                min_pixels: self.min_pixels,
                max_pixels: self.max_pixels,
            });
        }
        if let Some(ratio) = self.ambiguity_ratio {
            if !ratio.is_finite() {
                return Err(MarkerError::NonFinite {
                    field: "ambiguity_ratio",
                    value: ratio,
                });
            }
            if ratio <= 0.0 || ratio > 1.0 {
                return Err(MarkerError::OutOfRange {
                    field: "ambiguity_ratio",
                    value: ratio,
                    range: "(0, 1]",
                });
            }
        }
        Ok(())
    }
}

/// A threshold or tracker setting that cannot work.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum MarkerError {
    /// A value is NaN or infinite.
    #[error("{field} is not finite ({value})")]
    NonFinite {
        /// Which value.
        field: &'static str,
        /// Its value.
        value: f64,
    },
    /// A value is outside its range.
    #[error("{field} = {value} is outside {range}")]
    OutOfRange {
        /// Which value.
        field: &'static str,
        /// Its value.
        value: f64,
        /// The accepted range, in interval notation.
        range: &'static str,
    },
    /// `min_pixels` is 0 or above `max_pixels`.
    #[error(
        "pixel bounds must satisfy 1 <= min_pixels <= max_pixels, got {min_pixels} and {max_pixels}"
    )]
    PixelBounds {
        /// The configured `min_pixels`.
        min_pixels: u32,
        /// The configured `max_pixels`.
        max_pixels: u32,
    },
}

/// What [`MarkerTracker::track`] made of a frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum TrackStatus {
    /// The marker is in view; the centroid is valid.
    Found,
    /// No pixel passes the threshold.
    NotFound,
    /// The largest component has fewer than `min_pixels` pixels: noise, or the
    /// marker mostly occluded.
    TooSmall,
    /// The largest component has more than `max_pixels` pixels: something else
    /// of the marker's colour fills the view.
    TooLarge,
    /// The largest component touches the image edge: the marker is partly out of
    /// view and the centroid of what is visible would be biased inwards.
    TouchesBorder,
    /// A second component is about as large as the largest (see
    /// [`TrackerConfig::ambiguity_ratio`]).
    Ambiguous,
}

/// The marker in one frame. When `status` is not [`TrackStatus::Found`], `found` is
/// false and `u`, `v` are NaN.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observation {
    /// Whether the centroid is valid (`status == Found`).
    pub found: bool,
    /// Centroid, pixels to the right of the image's left edge (pixel centres are at
    /// `col + 0.5`), or NaN.
    pub u: f64,
    /// Centroid, pixels below the image's top edge (pixel centres at `row + 0.5`),
    /// or NaN.
    pub v: f64,
    /// Pixels of the largest component (0 when nothing passes).
    pub pixels: u32,
    /// Why the centroid is or is not valid.
    pub status: TrackStatus,
}

impl Observation {
    /// `[u, v]` when found.
    pub fn position(&self) -> Option<[f64; 2]> {
        self.found.then_some([self.u, self.v])
    }

    fn without_centroid(status: TrackStatus, pixels: u32) -> Self {
        Self {
            found: false,
            u: f64::NAN,
            v: f64::NAN,
            pixels,
            status,
        }
    }
}

/// Inclusive pixel bounds of a component: columns `col_min..=col_max`, rows
/// `row_min..=row_max`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct PixelBox {
    /// Leftmost column.
    pub col_min: u32,
    /// Topmost row.
    pub row_min: u32,
    /// Rightmost column.
    pub col_max: u32,
    /// Bottom row.
    pub row_max: u32,
}

/// One connected component of threshold-passing pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Blob {
    /// Centroid (mean pixel centre), pixels, `u` right.
    pub u: f64,
    /// Centroid, pixels, `v` down.
    pub v: f64,
    /// Number of pixels.
    pub pixels: u32,
    /// Bounding box.
    pub bbox: PixelBox,
    /// Whether the component reaches the first or last row or column.
    pub touches_border: bool,
}

/// Finds the marker in frames (see the [module docs](self) for cost and accuracy).
#[derive(Debug, Clone)]
pub struct MarkerTracker {
    config: TrackerConfig,
    compiled: CompiledThreshold,
    scratch: Scratch,
}

impl MarkerTracker {
    /// A tracker for `config`, once it validates. Allocates nothing until the first
    /// frame.
    pub fn new(config: TrackerConfig) -> Result<Self, MarkerError> {
        config.validate()?;
        Ok(Self {
            compiled: CompiledThreshold::new(&config.threshold)?,
            config,
            scratch: Scratch::default(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &TrackerConfig {
        &self.config
    }

    /// The marker in `image`: the largest component of pixels passing the
    /// threshold, its centroid, and whether to trust it (in this order: nothing
    /// passes → `NotFound`; fewer than `min_pixels` → `TooSmall`; more than
    /// `max_pixels` → `TooLarge`; on the image edge → `TouchesBorder`; a rival
    /// component → `Ambiguous`; else `Found`). Of equally large components the first
    /// in row-major order is taken. Allocates nothing once the tracker has seen (or
    /// [reserved](MarkerTracker::reserve) for) a frame at least as wide and as tall.
    pub fn track(&mut self, image: &RgbImage<'_>) -> Observation {
        let s = &mut self.scratch;
        s.label(image, &self.compiled, self.config.connectivity);
        let mut largest: Option<&Component> = None;
        let mut second = 0u32;
        for c in &s.comps {
            match largest {
                Some(l) if c.pixels <= l.pixels => second = second.max(c.pixels),
                _ => {
                    second = largest.map_or(0, |l| l.pixels);
                    largest = Some(c);
                }
            }
        }
        let Some(l) = largest else {
            return Observation::without_centroid(TrackStatus::NotFound, 0);
        };
        let cfg = &self.config;
        let status = if l.pixels < cfg.min_pixels {
            TrackStatus::TooSmall
        } else if l.pixels > cfg.max_pixels {
            TrackStatus::TooLarge
        } else if l.touches_border(image) {
            TrackStatus::TouchesBorder
        } else if cfg.ambiguity_ratio.is_some_and(|r| {
            second >= cfg.min_pixels && f64::from(second) >= r * f64::from(l.pixels)
        }) {
            TrackStatus::Ambiguous
        } else {
            TrackStatus::Found
        };
        if status != TrackStatus::Found {
            return Observation::without_centroid(status, l.pixels);
        }
        let [u, v] = l.centroid();
        Observation {
            found: true,
            u,
            v,
            pixels: l.pixels,
            status,
        }
    }

    /// The components (with the tracker's connectivity) of pixels passing
    /// `threshold` (not the tracker's own) in `image`, largest first (ties in row-major order of their first pixel), at most
    /// `max` of them written to `out` (cleared first). Returns how many components
    /// the image has in all. No size or border filter is applied: each [`Blob`]
    /// says how large it is and whether it touches the edge. Finds the workspace's
    /// corner dots in a snapshot (e.g. with [`HueThreshold::BLUE`] and `max = 4`).
    /// Allocates only when `out` must grow beyond its capacity or the frame is wider
    /// or taller than any before.
    pub fn find_blobs(
        &mut self,
        image: &RgbImage<'_>,
        threshold: &HueThreshold,
        max: usize,
        out: &mut Vec<Blob>,
    ) -> Result<usize, MarkerError> {
        let compiled = CompiledThreshold::new(threshold)?;
        let s = &mut self.scratch;
        s.label(image, &compiled, self.config.connectivity);
        // In place and without allocating (the stable sort would allocate).
        s.comps
            .sort_unstable_by_key(|c| (core::cmp::Reverse(c.pixels), c.order));
        out.clear();
        out.extend(s.comps.iter().take(max).map(|c| {
            let [u, v] = c.centroid();
            Blob {
                u,
                v,
                pixels: c.pixels,
                bbox: c.bbox,
                touches_border: c.touches_border(image),
            }
        }));
        Ok(s.comps.len())
    }

    /// Reserves the scratch for the worst frame of `width` × `height` now, so that
    /// not even the first frame of that size allocates (e.g. before a real-time
    /// loop starts). Frames do this themselves when they need it.
    pub fn reserve(&mut self, width: usize, height: usize) {
        self.scratch
            .reset_for(width, height, self.config.connectivity);
    }

    /// Bytes of scratch memory reserved (capacity, not use); constant across frames
    /// no larger than one already seen.
    pub fn scratch_capacity_bytes(&self) -> usize {
        self.scratch.capacity_bytes()
    }
}

/// A run of passing pixels in one row: columns `start..end`.
#[derive(Debug, Clone, Copy)]
struct Run {
    start: u32,
    end: u32,
}

/// Sums over one component, exact in integers.
#[derive(Debug, Clone, Copy)]
struct Component {
    /// Rank of the component's first run in row-major order.
    order: u32,
    pixels: u32,
    /// Sum over the pixels of `2 * col + 1` (twice the centre's u).
    sum2u: u64,
    /// Sum over the pixels of `2 * row + 1` (twice the centre's v).
    sum2v: u64,
    bbox: PixelBox,
}

impl Component {
    fn new(order: u32, row: u32, run: Run) -> Self {
        let mut c = Self {
            order,
            pixels: 0,
            sum2u: 0,
            sum2v: 0,
            bbox: PixelBox {
                col_min: run.start,
                row_min: row,
                col_max: run.end - 1,
                row_max: row,
            },
        };
        c.add(row, run);
        c
    }

    fn add(&mut self, row: u32, run: Run) {
        let n = run.end - run.start;
        self.pixels += n;
        // Σ_{c=s}^{e-1} (2c + 1) = e² − s².
        let (s, e) = (u64::from(run.start), u64::from(run.end));
        self.sum2u += e * e - s * s;
        self.sum2v += (2 * u64::from(row) + 1) * u64::from(n);
        self.bbox.col_min = self.bbox.col_min.min(run.start);
        self.bbox.col_max = self.bbox.col_max.max(run.end - 1);
        self.bbox.row_max = row;
    }

    fn centroid(&self) -> [f64; 2] {
        // Both sums are below 2^53 (see MAX_SIDE), so exact as f64.
        let n2 = 2.0 * f64::from(self.pixels);
        [self.sum2u as f64 / n2, self.sum2v as f64 / n2]
    }

    fn touches_border(&self, image: &RgbImage<'_>) -> bool {
        let b = &self.bbox;
        b.col_min == 0
            || b.row_min == 0
            || b.col_max as usize + 1 >= image.width()
            || b.row_max as usize + 1 >= image.height()
    }
}

/// Buffers reused across frames.
#[derive(Debug, Clone, Default)]
struct Scratch {
    runs: Vec<Run>,
    /// Index of the first run of each row, and the number of runs at the end.
    row_start: Vec<u32>,
    /// Union-find forest over the runs; a root is the first run of its component.
    parent: Vec<u32>,
    /// Per run: the index of its component in `comps`.
    labels: Vec<u32>,
    comps: Vec<Component>,
}

impl Scratch {
    fn capacity_bytes(&self) -> usize {
        use core::mem::size_of;
        self.runs.capacity() * size_of::<Run>()
            + (self.row_start.capacity() + self.parent.capacity() + self.labels.capacity())
                * size_of::<u32>()
            + self.comps.capacity() * size_of::<Component>()
    }

    /// Empties the buffers and makes each large enough for the worst frame of this
    /// size: a run on every other pixel of each row; components on every other
    /// pixel of every other row (8-connected) or on a checkerboard (4-connected).
    /// A failed reservation is ignored (the buffers then grow as they must).
    fn reset_for(&mut self, width: usize, height: usize, connectivity: Connectivity) {
        let max_runs = height * width.div_ceil(2);
        let max_comps = match connectivity {
            Connectivity::Eight => width.div_ceil(2) * height.div_ceil(2),
            Connectivity::Four => (width * height).div_ceil(2),
        }
        .min(max_runs);
        self.runs.clear();
        self.row_start.clear();
        self.parent.clear();
        self.labels.clear();
        self.comps.clear();
        let _ = self.runs.try_reserve_exact(max_runs);
        let _ = self.row_start.try_reserve_exact(height + 1);
        let _ = self.parent.try_reserve_exact(max_runs);
        let _ = self.labels.try_reserve_exact(max_runs);
        let _ = self.comps.try_reserve_exact(max_comps);
    }

    /// Segments `image` by `threshold` and fills `comps` with its components in
    /// row-major order of their first pixel.
    fn label(
        &mut self,
        image: &RgbImage<'_>,
        threshold: &CompiledThreshold,
        connectivity: Connectivity,
    ) {
        self.reset_for(image.width(), image.height(), connectivity);
        self.segment(image, threshold);
        self.join(connectivity);
        self.sum();
    }

    /// Runs of passing pixels, row by row.
    fn segment(&mut self, image: &RgbImage<'_>, threshold: &CompiledThreshold) {
        // Sides are at most MAX_SIDE, so columns and run counts fit a u32.
        let width = image.width() as u32;
        for row in 0..image.height() {
            self.row_start.push(self.runs.len() as u32);
            let Some(pixels) = image.row(row) else { break };
            let mut start: Option<u32> = None;
            for (col, px) in (0u32..).zip(pixels.chunks_exact(3)) {
                let pass = threshold.passes([px[0], px[1], px[2]]);
                match (pass, start) {
                    (true, None) => start = Some(col),
                    (false, Some(s)) => {
                        self.runs.push(Run { start: s, end: col });
                        start = None;
                    }
                    _ => {}
                }
            }
            if let Some(s) = start {
                self.runs.push(Run {
                    start: s,
                    end: width,
                });
            }
        }
        self.row_start.push(self.runs.len() as u32);
    }

    /// Unions every run with the runs of the row above that touch it.
    fn join(&mut self, connectivity: Connectivity) {
        // Runs [a, b) and [c, d) of adjacent rows touch when a < d + gap and
        // c < b + gap.
        let gap = match connectivity {
            Connectivity::Four => 0,
            Connectivity::Eight => 1,
        };
        self.parent.extend(0..self.runs.len() as u32);
        let (runs, parent) = (&self.runs, &mut self.parent);
        for rows in self.row_start.windows(3) {
            let (mut i, above_end) = (rows[0] as usize, rows[1] as usize);
            let (mut j, below_end) = (rows[1] as usize, rows[2] as usize);
            while i < above_end && j < below_end {
                let (p, q) = (runs[i], runs[j]);
                if p.end + gap <= q.start {
                    i += 1;
                } else if q.end + gap <= p.start {
                    j += 1;
                } else {
                    union(parent, i as u32, j as u32);
                    // Runs of a row are at least one pixel apart, so the run that
                    // ends first touches nothing after the other.
                    if p.end < q.end {
                        i += 1;
                    } else {
                        j += 1;
                    }
                }
            }
        }
    }

    /// Labels the components in order of their first run and sums over them.
    fn sum(&mut self) {
        let rows = self.row_start.len().saturating_sub(1);
        for row in 0..rows {
            let (from, to) = (self.row_start[row], self.row_start[row + 1]);
            for k in from..to {
                let run = self.runs[k as usize];
                let root = find(&mut self.parent, k);
                let label = if root == k {
                    let label = self.comps.len() as u32;
                    self.comps.push(Component::new(label, row as u32, run));
                    label
                } else {
                    // The root is an earlier run, already labelled.
                    let label = self.labels[root as usize];
                    self.comps[label as usize].add(row as u32, run);
                    label
                };
                self.labels.push(label);
            }
        }
    }
}

/// Root of `x`, halving the path on the way.
fn find(parent: &mut [u32], mut x: u32) -> u32 {
    while parent[x as usize] != x {
        let grandparent = parent[parent[x as usize] as usize];
        parent[x as usize] = grandparent;
        x = grandparent;
    }
    x
}

/// Joins the sets of `a` and `b` under the smaller root, so that every root is the
/// first run (in row-major order) of its component.
fn union(parent: &mut [u32], a: u32, b: u32) {
    let (ra, rb) = (find(parent, a), find(parent, b));
    if ra < rb {
        parent[rb as usize] = ra;
    } else if rb < ra {
        parent[ra as usize] = rb;
    }
}

#[cfg(test)]
pub(crate) mod tests;

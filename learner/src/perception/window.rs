//! Tracking the marker in a window around where it is expected (a region of
//! interest), with the whole image as the fallback.
//!
//! A camera filming a moving marker at 25 Hz sees it close to where the last
//! frames saw it. [`MarkerTracker::track_window`] searches one rectangle of
//! the image only; [`WindowTracker`] predicts that rectangle for each frame of
//! a sequence from the last two frames that found the marker (constant
//! velocity in the image) and searches the **whole image**
//! ([`MarkerTracker::track`]) whenever the window does not show the whole
//! marker: nothing or too little found in it, the marker cut by the window's
//! edge, or two candidates in it. With no sighting to predict from (the first
//! frame, after [`WindowTracker::forget`]) the whole image is searched.
//!
//! # What the window gives up, and what it keeps
//! A marker found whole inside the window (its component does not touch the
//! window's edge) is the same set of pixels, so the same centroid, as in the
//! whole image: the window changes the cost, never the position. What it
//! cannot see is a second marker-coloured blob outside it (or mostly outside,
//! cut by its edge), which the whole image would report as
//! [`TrackStatus::Ambiguous`]; a scene with rival blobs of the marker's
//! colour should track whole frames.
//!
//! # Cost
//! The tracker's cost is proportional to the pixels it reads. On a rendered
//! default frame (800 × 600, the marker over the workspace centre, radius
//! about 7 px) the window for a marker moving 8 px a frame is 46 × 46 pixels:
//! 7–8 µs against 1.3 ms for the whole frame, about 170x less
//! (`learner/benches/online.rs`, BENCHMARKS.md run J, a loaded machine).
//! Nothing is allocated per frame once the tracker has seen (or reserved for)
//! a whole frame.

use super::image::RgbImage;
use super::marker::{MarkerError, MarkerTracker, Observation, PixelBox, TrackStatus};

impl PixelBox {
    /// The pixels whose centres lie within `half_px` of `centre` along both
    /// axes (pixel centres at `col + 0.5`), clipped to a `width` × `height`
    /// image; `None` when that is empty or `centre`, `half_px` are not finite.
    pub fn around(centre: [f64; 2], half_px: f64, width: usize, height: usize) -> Option<Self> {
        if !(centre[0].is_finite() && centre[1].is_finite() && half_px.is_finite())
            || half_px < 0.0
            || width == 0
            || height == 0
        {
            return None;
        }
        // Columns c with |c + 0.5 - u| <= half: ceil(u - half - 0.5) ..= floor(u + half - 0.5).
        let range = |c: f64, size: usize| -> Option<(u32, u32)> {
            let lo = (c - half_px - 0.5).ceil().max(0.0);
            let hi = (c + half_px - 0.5).floor().min(size as f64 - 1.0);
            (lo <= hi).then_some((lo as u32, hi as u32))
        };
        let (col_min, col_max) = range(centre[0], width)?;
        let (row_min, row_max) = range(centre[1], height)?;
        Some(Self {
            col_min,
            row_min,
            col_max,
            row_max,
        })
    }

    /// Columns covered.
    pub fn width(&self) -> usize {
        (self.col_max as usize + 1).saturating_sub(self.col_min as usize)
    }

    /// Rows covered.
    pub fn height(&self) -> usize {
        (self.row_max as usize + 1).saturating_sub(self.row_min as usize)
    }
}

impl MarkerTracker {
    /// The marker searched for in `window` of `image` only (clipped to the
    /// image): [`MarkerTracker::track`] on that part, the centroid in the
    /// whole image's coordinates. A component that touches the window's edge
    /// is [`TrackStatus::TouchesBorder`] (it may go on outside the window);
    /// rivals outside the window are not seen (see the
    /// [module docs](self)). An empty window is [`TrackStatus::NotFound`].
    pub fn track_window(&mut self, image: &RgbImage<'_>, window: PixelBox) -> Observation {
        let col = window.col_min as usize;
        let row = window.row_min as usize;
        let width = window.width().min(image.width().saturating_sub(col));
        let height = window.height().min(image.height().saturating_sub(row));
        let Some(part) = image.crop(col, row, width, height) else {
            return Observation {
                found: false,
                u: f64::NAN,
                v: f64::NAN,
                pixels: 0,
                status: TrackStatus::NotFound,
            };
        };
        let mut seen = self.track(&part);
        if seen.found {
            seen.u += col as f64;
            seen.v += row as f64;
        }
        seen
    }
}

/// How a [`WindowTracker`] sizes its window. The half-size (pixels, each
/// side of the predicted centre) is the marker's radius as last seen
/// (`√(pixels/π)`) + `margin_px` + `motion_share` × the predicted motion since
/// the last sighting; with one sighting only (no velocity yet),
/// `unknown_motion_px` stands in for the motion share.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WindowConfig {
    /// Pixels added on every side, in [0, 10,000]. Default 12.
    pub margin_px: f64,
    /// Share of the predicted motion added to the half-size for the error of
    /// a constant-velocity prediction, in [0, 10]. Default 0.5.
    pub motion_share: f64,
    /// Allowance for the motion while no velocity is known, pixels, in
    /// [0, 10,000]. Default 40.
    pub unknown_motion_px: f64,
}

impl Default for WindowConfig {
    fn default() -> Self {
        Self {
            margin_px: 12.0,
            motion_share: 0.5,
            unknown_motion_px: 40.0,
        }
    }
}

impl WindowConfig {
    /// Checks that every value is finite and in its range.
    pub fn validate(&self) -> Result<(), MarkerError> {
        for (field, value, max, range) in [
            ("margin_px", self.margin_px, 1e4, "[0, 10000]"),
            ("motion_share", self.motion_share, 10.0, "[0, 10]"),
            (
                "unknown_motion_px",
                self.unknown_motion_px,
                1e4,
                "[0, 10000]",
            ),
        ] {
            if !value.is_finite() {
                return Err(MarkerError::NonFinite { field, value });
            }
            if !(0.0..=max).contains(&value) {
                return Err(MarkerError::OutOfRange {
                    field,
                    value,
                    range,
                });
            }
        }
        Ok(())
    }
}

/// Frames a [`WindowTracker`] decided in the window, and frames that needed
/// the whole image.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct WindowCounts {
    /// Frames whose marker was found whole in the predicted window.
    pub window: u64,
    /// Frames searched whole: no prediction, or the window did not find the
    /// marker (whether or not the whole image then did).
    pub whole: u64,
}

/// A marker found in one frame: when, where, how large.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Sighting {
    t: f64,
    uv: [f64; 2],
    pixels: u32,
}

/// Follows the marker through a sequence of frames, searching each in a window
/// around where the last two sightings put it (see the [module docs](self)).
#[derive(Debug, Clone)]
pub struct WindowTracker {
    tracker: MarkerTracker,
    config: WindowConfig,
    last: Option<Sighting>,
    before: Option<Sighting>,
    counts: WindowCounts,
}

impl WindowTracker {
    /// Follows with `tracker` (its threshold and checks decide every frame),
    /// windows sized by `config`.
    pub fn new(tracker: MarkerTracker, config: WindowConfig) -> Result<Self, MarkerError> {
        config.validate()?;
        Ok(Self {
            tracker,
            config,
            last: None,
            before: None,
            counts: WindowCounts::default(),
        })
    }

    /// The tracker every frame is decided by.
    pub fn tracker(&self) -> &MarkerTracker {
        &self.tracker
    }

    /// The tracker, to search frames whole without the window (not counted
    /// in [`WindowTracker::counts`]).
    pub fn tracker_mut(&mut self) -> &mut MarkerTracker {
        &mut self.tracker
    }

    /// Forgets the sightings: the next frame is searched whole (e.g. when the
    /// marker may have moved anywhere since the last frame).
    pub fn forget(&mut self) {
        self.last = None;
        self.before = None;
    }

    /// Frames decided in the window and frames searched whole, so far.
    pub fn counts(&self) -> WindowCounts {
        self.counts
    }

    /// The window the frame at time `t` (any unit, increasing along the
    /// sequence) of a `width` × `height` image is searched in first; `None`:
    /// the whole image.
    pub fn window_at(&self, t: f64, width: usize, height: usize) -> Option<PixelBox> {
        let last = self.last?;
        let radius = (f64::from(last.pixels) / std::f64::consts::PI).sqrt();
        let velocity = self
            .before
            .filter(|b| t.is_finite() && last.t > b.t)
            .map(|b| {
                let dt = last.t - b.t;
                [(last.uv[0] - b.uv[0]) / dt, (last.uv[1] - b.uv[1]) / dt]
            });
        let (centre, allowance) = match velocity {
            Some(vel) => {
                let ahead = (t - last.t).max(0.0);
                let motion = [vel[0] * ahead, vel[1] * ahead];
                (
                    [last.uv[0] + motion[0], last.uv[1] + motion[1]],
                    self.config.motion_share * motion[0].hypot(motion[1]),
                )
            }
            None => (last.uv, self.config.unknown_motion_px),
        };
        PixelBox::around(
            centre,
            radius + self.config.margin_px + allowance,
            width,
            height,
        )
    }

    /// The marker in `image`, the frame at time `t`: in the predicted window
    /// when it shows the whole marker, else in the whole image. A found marker
    /// becomes the newest sighting.
    pub fn track(&mut self, image: &RgbImage<'_>, t: f64) -> Observation {
        let in_window = self
            .window_at(t, image.width(), image.height())
            .map(|w| self.tracker.track_window(image, w))
            .filter(|seen| seen.status == TrackStatus::Found);
        let seen = match in_window {
            Some(seen) => {
                self.counts.window += 1;
                seen
            }
            None => {
                self.counts.whole += 1;
                self.tracker.track(image)
            }
        };
        if seen.found && t.is_finite() {
            let sighting = Sighting {
                t,
                uv: [seen.u, seen.v],
                pixels: seen.pixels,
            };
            // A repeated time replaces its sighting rather than giving a
            // velocity over zero time.
            if self.last.is_some_and(|l| l.t < t) {
                self.before = self.last;
            }
            self.last = Some(sighting);
        }
        seen
    }
}

#[cfg(test)]
mod tests {
    use super::super::marker::tests::synth::{Canvas, GREEN};
    use super::*;
    use crate::perception::TrackerConfig;

    fn image(c: &Canvas) -> RgbImage<'_> {
        RgbImage::new(c.width, c.height, c.stride, &c.data).unwrap()
    }

    fn follower() -> WindowTracker {
        let tracker = MarkerTracker::new(TrackerConfig::default()).unwrap();
        WindowTracker::new(tracker, WindowConfig::default()).unwrap()
    }

    #[test]
    fn a_window_around_a_point_is_clipped_to_the_image() {
        let b = PixelBox::around([10.5, 20.5], 3.0, 100, 50).unwrap();
        assert_eq!(
            (b.col_min, b.col_max, b.row_min, b.row_max),
            (7, 13, 17, 23)
        );
        assert_eq!((b.width(), b.height()), (7, 7));
        let b = PixelBox::around([1.0, 49.0], 5.0, 100, 50).unwrap();
        assert_eq!((b.col_min, b.row_max), (0, 49));
        assert_eq!(PixelBox::around([-20.0, 10.0], 5.0, 100, 50), None);
        assert_eq!(PixelBox::around([f64::NAN, 10.0], 5.0, 100, 50), None);
        assert_eq!(PixelBox::around([10.0, 10.0], f64::INFINITY, 100, 50), None);
    }

    #[test]
    fn a_crop_borrows_the_same_pixels() {
        let mut c = Canvas::noisy(40, 30, 0, 3);
        c.disc(20.0, 15.0, 4.0, GREEN);
        let whole = image(&c);
        let part = whole.crop(10, 5, 20, 20).unwrap();
        assert_eq!(part.pixel(10, 10), whole.pixel(20, 15));
        assert_eq!(part.pixel(19, 19), whole.pixel(29, 24));
        assert_eq!(part.pixel(20, 0), None);
        assert!(whole.crop(30, 0, 11, 5).is_none());
        assert!(whole.crop(0, 0, 0, 5).is_none());
        assert!(whole.crop(0, 0, 40, 30).is_some());
    }

    #[test]
    fn the_marker_found_in_a_window_is_where_the_whole_image_finds_it() {
        let mut c = Canvas::noisy(200, 150, 0, 4);
        c.disc(120.3, 70.6, 9.2, GREEN);
        let mut t = MarkerTracker::new(TrackerConfig::default()).unwrap();
        let whole = t.track(&image(&c));
        assert_eq!(whole.status, TrackStatus::Found);
        let window = PixelBox::around([118.0, 73.0], 20.0, 200, 150).unwrap();
        let part = t.track_window(&image(&c), window);
        assert_eq!(part.status, TrackStatus::Found);
        assert_eq!(
            (part.u, part.v, part.pixels),
            (whole.u, whole.v, whole.pixels)
        );
        // A window that cuts the marker says so; one beside it finds nothing.
        let cut = PixelBox::around([100.0, 70.0], 15.0, 200, 150).unwrap();
        assert_eq!(
            t.track_window(&image(&c), cut).status,
            TrackStatus::TouchesBorder
        );
        let beside = PixelBox::around([30.0, 30.0], 15.0, 200, 150).unwrap();
        assert_eq!(
            t.track_window(&image(&c), beside).status,
            TrackStatus::NotFound
        );
    }

    #[test]
    fn a_moving_marker_is_followed_in_the_window() {
        let mut f = follower();
        let mut windows = 0;
        for k in 0..12 {
            let (u, v) = (40.0 + 9.0 * f64::from(k), 50.0 + 4.0 * f64::from(k));
            let mut c = Canvas::noisy(240, 160, 0, 10 + u64::from(k as u32));
            let drawn = c.disc(u, v, 8.0, GREEN);
            let predicted = f.window_at(f64::from(k), 240, 160);
            let seen = f.track(&image(&c), f64::from(k));
            assert_eq!(seen.status, TrackStatus::Found, "frame {k}");
            assert!((seen.u - drawn.u).abs() < 1e-9 && (seen.v - drawn.v).abs() < 1e-9);
            if let Some(w) = predicted {
                windows += 1;
                // Once the velocity is known the window is small.
                if k >= 2 {
                    assert!(w.width() <= 2 * 30 + 1, "frame {k}: {w:?}");
                }
            }
        }
        assert_eq!(windows, 11, "every frame after the first has a window");
        assert_eq!(
            f.counts(),
            WindowCounts {
                window: 11,
                whole: 1
            }
        );
    }

    #[test]
    fn a_marker_that_jumps_is_found_in_the_whole_image() {
        let mut f = follower();
        for k in 0..3 {
            let mut c = Canvas::noisy(300, 200, 0, 20 + k);
            c.disc(60.0 + 5.0 * k as f64, 60.0, 8.0, GREEN);
            assert!(f.track(&image(&c), k as f64).found);
        }
        assert_eq!(
            f.counts(),
            WindowCounts {
                window: 2,
                whole: 1
            }
        );
        // Far from the prediction: the window finds nothing, the frame does.
        let mut c = Canvas::noisy(300, 200, 0, 30);
        let drawn = c.disc(240.0, 150.0, 8.0, GREEN);
        let w = f.window_at(3.0, 300, 200).unwrap();
        assert!(!(w.col_min..=w.col_max).contains(&240));
        let seen = f.track(&image(&c), 3.0);
        assert_eq!(seen.status, TrackStatus::Found);
        assert!((seen.u - drawn.u).abs() < 1e-9 && (seen.v - drawn.v).abs() < 1e-9);
        assert_eq!(
            f.counts(),
            WindowCounts {
                window: 2,
                whole: 2
            }
        );
        // Gone: neither finds it; after forget() the whole image is searched.
        let c = Canvas::noisy(300, 200, 0, 32);
        assert_eq!(f.track(&image(&c), 4.0).status, TrackStatus::NotFound);
        assert_eq!(f.counts().whole, 3);
        f.forget();
        assert_eq!(f.window_at(5.0, 300, 200), None);
    }

    #[test]
    fn a_marker_cut_by_the_window_is_found_in_the_whole_image() {
        let mut f = follower();
        for k in 0..2 {
            let mut c = Canvas::noisy(300, 200, 0, 50 + k);
            c.disc(60.0 + 5.0 * k as f64, 60.0, 8.0, GREEN);
            assert!(f.track(&image(&c), k as f64).found);
        }
        let w = f.window_at(2.0, 300, 200).unwrap();
        assert!(w.col_max < 120, "{w:?}");
        let edge = f64::from(w.col_max) + 1.0;
        let mut c = Canvas::noisy(300, 200, 0, 52);
        let drawn = c.disc(edge, 60.0, 8.0, GREEN);
        assert_eq!(
            f.tracker_mut().track_window(&image(&c), w).status,
            TrackStatus::TouchesBorder
        );
        let seen = f.track(&image(&c), 2.0);
        assert_eq!(seen.status, TrackStatus::Found);
        assert!((seen.u - drawn.u).abs() < 1e-9, "{seen:?} vs {drawn:?}");
        assert_eq!(
            f.counts(),
            WindowCounts {
                window: 1,
                whole: 2
            }
        );
    }

    #[test]
    fn a_rival_in_the_window_sends_the_frame_to_the_whole_image() {
        let tracker = MarkerTracker::new(TrackerConfig::default()).unwrap();
        let wide = WindowConfig {
            margin_px: 30.0,
            ..WindowConfig::default()
        };
        let mut f = WindowTracker::new(tracker, wide).unwrap();
        for k in 0..2 {
            let mut c = Canvas::noisy(300, 200, 0, 40 + k);
            c.disc(100.0, 100.0, 8.0, GREEN);
            f.track(&image(&c), k as f64);
        }
        let mut c = Canvas::noisy(300, 200, 0, 42);
        c.disc(100.0, 100.0, 8.0, GREEN);
        c.disc(122.0, 100.0, 8.0, GREEN);
        let seen = f.track(&image(&c), 2.0);
        assert_eq!(seen.status, TrackStatus::Ambiguous);
        assert_eq!(f.counts().whole, 2);
    }

    #[test]
    fn bad_window_settings_are_refused() {
        let tracker = MarkerTracker::new(TrackerConfig::default()).unwrap();
        for bad in [
            WindowConfig {
                margin_px: -1.0,
                ..WindowConfig::default()
            },
            WindowConfig {
                motion_share: f64::NAN,
                ..WindowConfig::default()
            },
            WindowConfig {
                unknown_motion_px: 1e9,
                ..WindowConfig::default()
            },
        ] {
            assert!(WindowTracker::new(tracker.clone(), bad).is_err(), "{bad:?}");
        }
    }
}

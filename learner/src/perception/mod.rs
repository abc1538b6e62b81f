//! The robot's eye (paper §3.3): find the coloured marker above the gripper in a
//! camera frame, and map between the image and the table through the four
//! workspace corners.
//!
//! - [`image`]: [`RgbImage`], a borrowed RGB8 frame with a stride, and
//!   [`rgb_to_hsv`].
//! - [`marker`]: [`MarkerTracker`] thresholds the hue ([`HueThreshold`]), labels
//!   the connected components and reports the largest one's centroid as an
//!   [`Observation`] with an honest [`TrackStatus`]; [`MarkerTracker::find_blobs`]
//!   lists the components of any colour (the four corner dots of a snapshot).
//! - [`window`]: [`MarkerTracker::track_window`] searches one rectangle of a
//!   frame; [`WindowTracker`] follows the marker through a sequence in a window
//!   around where the last frames saw it, with the whole frame as the fallback.
//! - [`homography`]: [`Homography`] (exact from four pairs, least squares from
//!   more) and [`FourCornerMap`], the image ↔ table map the learner stores.
//!
//! # Pixel coordinates
//! `u` to the right, `v` down, in pixels; the centre of pixel (`col`, `row`) is at
//! (`col + 0.5`, `row + 0.5`), so a `width × height` frame spans
//! [0, width] × [0, height]. Centroids, blob positions and the image side of a
//! [`FourCornerMap`] all use this convention.
//!
//! ```
//! use mimic_learner::perception::{FourCornerMap, MarkerTracker, RgbImage, TrackStatus, TrackerConfig};
//!
//! // An 800 x 600 grey frame with a green 3 x 3 square around pixel (400, 410).
//! let (w, h) = (800, 600);
//! let mut data = vec![128u8; 3 * w * h];
//! for row in 409..412 {
//!     for col in 399..402 {
//!         data[3 * (row * w + col)..][..3].copy_from_slice(&[30, 200, 50]);
//!     }
//! }
//! let frame = RgbImage::new(w, h, 3 * w, &data)?;
//! let mut tracker = MarkerTracker::new(TrackerConfig { min_pixels: 4, ..TrackerConfig::default() })?;
//! let seen = tracker.track(&frame);
//! assert_eq!(seen.status, TrackStatus::Found);
//! assert_eq!((seen.u, seen.v, seen.pixels), (400.5, 410.5, 9));
//!
//! // Table corners (metres) and where they appear (pixels), in the same order.
//! let map = FourCornerMap::new(
//!     [[0.45, -0.35], [0.80, -0.35], [0.80, 0.35], [0.45, 0.35]],
//!     [[120.0, 520.0], [260.0, 300.0], [560.0, 300.0], [700.0, 520.0]],
//! )?;
//! let table = map.to_table([seen.u, seen.v]).ok_or("beyond the horizon")?;
//! let again = map.to_image(table).ok_or("behind the camera")?;
//! assert!((again[0] - seen.u).abs() < 1e-9 && (again[1] - seen.v).abs() < 1e-9);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

pub mod homography;
pub mod image;
pub mod marker;
pub mod window;

pub use homography::{FourCornerMap, Homography, HomographyError, Point};
pub use image::{Hsv, ImageError, MAX_SIDE, RgbImage, rgb_to_hsv};
pub use marker::{
    Blob, Connectivity, HueThreshold, MarkerError, MarkerTracker, Observation, PixelBox,
    TrackStatus, TrackerConfig,
};
pub use window::{WindowConfig, WindowCounts, WindowTracker};

//! One camera frame to one marker observation: the code `mimic track` and
//! `mimic record` share.
//!
//! An image frame ([`FrameFormat::Rgb8`]) goes through mimic-learner's
//! [`MarkerTracker`] (hue threshold, largest connected component, centroid);
//! a fast-mode frame ([`FrameFormat::Point`]) already carries the projected
//! marker centre and its visibility in the header, which is used as it is.

use mimic_learner::perception::{MarkerError, MarkerTracker, RgbImage, TrackStatus, TrackerConfig};
use mimic_shm_types::{FrameFormat, FrameHeader, PointStatus};

use crate::recording::MarkerRecord;

/// Stable lower-case name of a tracker status.
pub const fn track_status_name(status: TrackStatus) -> &'static str {
    match status {
        TrackStatus::Found => "found",
        TrackStatus::NotFound => "not_found",
        TrackStatus::TooSmall => "too_small",
        TrackStatus::TooLarge => "too_large",
        TrackStatus::TouchesBorder => "touches_border",
        TrackStatus::Ambiguous => "ambiguous",
    }
}

/// Finds the marker in camera frames.
#[derive(Debug, Clone)]
pub struct MarkerEye {
    tracker: MarkerTracker,
}

impl MarkerEye {
    /// An eye with the tracker's default configuration (the green marker of
    /// the simulated camera).
    pub fn new() -> Result<Self, MarkerError> {
        Self::with_config(TrackerConfig::default())
    }

    /// An eye with `config`.
    pub fn with_config(config: TrackerConfig) -> Result<Self, MarkerError> {
        Ok(MarkerEye {
            tracker: MarkerTracker::new(config)?,
        })
    }

    /// Where the marker is in the frame `header` describes (`pixels`: the
    /// frame's bytes, empty for a point frame).
    pub fn observe(&mut self, header: &FrameHeader, pixels: &[u8]) -> MarkerRecord {
        let mut record = MarkerRecord {
            frame: header.frame,
            cycle: header.cycle,
            time_s: header.time_s,
            found: false,
            u: None,
            v: None,
            status: String::new(),
            pixels: None,
            width: header.width,
            height: header.height,
            scene_revision: header.scene_revision,
        };
        match header.format() {
            Some(FrameFormat::Point) => {
                let status = header.point_status();
                let visible = status == Some(PointStatus::Visible)
                    && header.point_u.is_finite()
                    && header.point_v.is_finite();
                record.found = visible;
                if visible {
                    record.u = Some(header.point_u);
                    record.v = Some(header.point_v);
                }
                record.status = match status {
                    Some(s) => s.name().to_owned(),
                    None => format!("unknown({})", header.point_status),
                };
            }
            Some(FrameFormat::Rgb8) => {
                match RgbImage::new(
                    header.width as usize,
                    header.height as usize,
                    header.stride as usize,
                    pixels,
                ) {
                    Ok(image) => {
                        let seen = self.tracker.track(&image);
                        record.found = seen.found;
                        if let Some([u, v]) = seen.position() {
                            record.u = Some(u);
                            record.v = Some(v);
                        }
                        record.pixels = Some(u64::from(seen.pixels));
                        record.status = track_status_name(seen.status).to_owned();
                    }
                    Err(_) => record.status = "bad_image".to_owned(),
                }
            }
            None => record.status = format!("unknown_format({})", header.format),
        }
        record
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mimic_shm_types::Header;

    fn header(format: FrameFormat, width: u32, height: u32) -> FrameHeader {
        FrameHeader {
            header: Header::CURRENT,
            format: format.code(),
            point_status: 0,
            width,
            height,
            stride: if format == FrameFormat::Rgb8 {
                3 * width
            } else {
                0
            },
            reserved: 0,
            frame: 3,
            cycle: 120,
            time_s: 0.12,
            scene_revision: 2,
            point_u: f64::NAN,
            point_v: f64::NAN,
        }
    }

    #[test]
    fn point_frames_use_the_header() {
        let mut eye = MarkerEye::new().unwrap();
        let mut h = header(FrameFormat::Point, 800, 600);
        h.point_status = PointStatus::Visible.code();
        h.point_u = 401.25;
        h.point_v = 299.5;
        let m = eye.observe(&h, &[]);
        assert!(m.found);
        assert_eq!((m.u, m.v, m.pixels), (Some(401.25), Some(299.5), None));
        assert_eq!(m.status, "visible");
        assert_eq!((m.frame, m.cycle, m.scene_revision), (3, 120, 2));
        h.point_status = PointStatus::Occluded.code();
        let m = eye.observe(&h, &[]);
        assert!(!m.found);
        assert_eq!((m.u, m.v), (None, None));
        assert_eq!(m.status, "occluded");
    }

    #[test]
    fn image_frames_are_tracked() {
        let (w, h) = (80usize, 60usize);
        let mut data = vec![128u8; 3 * w * h];
        for row in 20..26 {
            for col in 40..46 {
                data[3 * (row * w + col)..][..3].copy_from_slice(&[30, 200, 50]);
            }
        }
        let mut eye = MarkerEye::new().unwrap();
        let hd = header(FrameFormat::Rgb8, w as u32, h as u32);
        let m = eye.observe(&hd, &data);
        assert!(m.found, "{m:?}");
        assert_eq!((m.u, m.v, m.pixels), (Some(43.0), Some(23.0), Some(36)));
        assert_eq!(m.status, "found");
        let grey = vec![128u8; 3 * w * h];
        let m = eye.observe(&hd, &grey);
        assert!(!m.found);
        assert_eq!(m.status, "not_found");
        let m = eye.observe(&hd, &grey[..10]);
        assert_eq!(m.status, "bad_image");
    }
}

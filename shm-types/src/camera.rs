//! Camera frames `mimicd` publishes on `<prefix>/camera`.
//!
//! A frame is a [`FrameHeader`] (the iceoryx2 user header) followed by a byte
//! slice: the RGB8 pixels, row-major, `stride` bytes per row, for
//! [`FrameFormat::Rgb8`]; nothing for [`FrameFormat::Point`], the fast mode in
//! which the simulated camera reports the projected marker centre instead of an
//! image (for offline learning: same geometry, no pixels).
//!
//! Pixel coordinates: u to the right, v down, the centre of pixel (col, row) at
//! (col + 0.5, row + 0.5); the image spans [0, width] x [0, height].

use crate::{Header, wire_enum};
use iceoryx2::prelude::ZeroCopySend;

/// Largest image width or height the contract carries, pixels.
pub const MAX_IMAGE_SIDE: u32 = 4096;

wire_enum! {
    /// What the bytes after a [`FrameHeader`] are.
    FrameFormat {
        /// RGB, 8 bits per channel, `stride` bytes per row.
        Rgb8 = 1 => "rgb8",
        /// No pixels: the header's `point_*` fields carry the marker centre.
        Point = 2 => "point",
    }
}

wire_enum! {
    /// Whether the fast mode's marker point can be seen, and if not, why.
    PointStatus {
        /// Not a fast-mode frame.
        None = 0 => "none",
        /// The marker is in view and unoccluded.
        Visible = 1 => "visible",
        /// The marker is behind the camera.
        BehindCamera = 2 => "behind_camera",
        /// The marker disc is not wholly inside the image.
        OutOfView = 3 => "out_of_view",
        /// An obstacle hides the marker.
        Occluded = 4 => "occluded",
    }
}

/// The header of one camera frame.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("mimic::FrameHeader.v3")]
#[repr(C)]
pub struct FrameHeader {
    /// Magic and version.
    pub header: Header,
    /// [`FrameFormat`] code.
    pub format: u32,
    /// [`PointStatus`] code (fast mode; [`PointStatus::None`] for images).
    pub point_status: u32,
    /// Image width, pixels.
    pub width: u32,
    /// Image height, pixels.
    pub height: u32,
    /// Bytes per row of pixels (0 for [`FrameFormat::Point`]).
    pub stride: u32,
    /// Reserved, zero.
    pub reserved: u32,
    /// Frame number since the daemon started, from 0.
    pub frame: u64,
    /// Control cycle the frame was taken at (the arm as measured in that cycle).
    pub cycle: u64,
    /// Control time the frame was taken at, seconds.
    pub time_s: f64,
    /// Revision of the scene the frame shows.
    pub scene_revision: u64,
    /// Fast mode: marker centre u, pixels (NaN when not visible or not fast mode).
    pub point_u: f64,
    /// Fast mode: marker centre v, pixels (NaN when not visible or not fast mode).
    pub point_v: f64,
}

const _: () = assert!(core::mem::size_of::<FrameHeader>() == 80);
const _: () = assert!(core::mem::align_of::<FrameHeader>() == 8);

impl Default for FrameHeader {
    /// An empty point frame of this contract version (no pixels, no point).
    fn default() -> Self {
        FrameHeader {
            header: Header::CURRENT,
            format: FrameFormat::Point.code(),
            point_status: PointStatus::None.code(),
            width: 0,
            height: 0,
            stride: 0,
            reserved: 0,
            frame: 0,
            cycle: 0,
            time_s: 0.0,
            scene_revision: 0,
            point_u: f64::NAN,
            point_v: f64::NAN,
        }
    }
}

impl FrameHeader {
    /// Reads a header from raw bytes (a C client's buffer, a fuzzer's input);
    /// `None` when `bytes` is too short. Every bit pattern is a valid value (only
    /// integers and floats, no padding); [`FrameHeader::check`] decides what it
    /// means.
    pub fn from_bytes(bytes: &[u8]) -> Option<Self> {
        if bytes.len() < core::mem::size_of::<Self>() {
            return None;
        }
        // SAFETY: the length was checked, the read is unaligned-safe, and every
        // bit pattern is a valid value of this plain-old-data struct (no
        // padding: checked by the size assertion above).
        Some(unsafe { core::ptr::read_unaligned(bytes.as_ptr().cast::<Self>()) })
    }

    /// The format, or `None` for an unknown code.
    pub fn format(&self) -> Option<FrameFormat> {
        FrameFormat::from_code(self.format)
    }

    /// The fast-mode point status, or `None` for an unknown code.
    pub fn point_status(&self) -> Option<PointStatus> {
        PointStatus::from_code(self.point_status)
    }

    /// Checks that a peer's header describes `payload_len` bytes of pixels:
    /// known format, sizes within [`MAX_IMAGE_SIDE`], stride at least
    /// `3 * width` and `stride * height == payload_len` for images.
    pub fn check(&self, payload_len: usize) -> Result<FrameFormat, &'static str> {
        if self.header.check().is_err() {
            return Err("bad magic or contract version");
        }
        let format = self.format().ok_or("unknown frame format")?;
        if self.width == 0
            || self.height == 0
            || self.width > MAX_IMAGE_SIDE
            || self.height > MAX_IMAGE_SIDE
        {
            return Err("image size out of range");
        }
        match format {
            FrameFormat::Rgb8 => {
                if (self.stride as u64) < 3 * self.width as u64 {
                    return Err("stride shorter than a row of pixels");
                }
                if self.stride as u64 * self.height as u64 != payload_len as u64 {
                    return Err("pixel bytes do not match stride * height");
                }
            }
            FrameFormat::Point => {
                if payload_len != 0 {
                    return Err("a point frame carries no pixels");
                }
            }
        }
        Ok(format)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn header(format: FrameFormat, width: u32, height: u32, stride: u32) -> FrameHeader {
        FrameHeader {
            header: Header::CURRENT,
            format: format.code(),
            point_status: 0,
            width,
            height,
            stride,
            reserved: 0,
            frame: 0,
            cycle: 0,
            time_s: 0.0,
            scene_revision: 0,
            point_u: f64::NAN,
            point_v: f64::NAN,
        }
    }

    #[test]
    fn check_matches_sizes() {
        let h = header(FrameFormat::Rgb8, 800, 600, 2400);
        assert_eq!(h.check(2400 * 600), Ok(FrameFormat::Rgb8));
        assert!(h.check(2400 * 600 - 1).is_err());
        assert!(
            header(FrameFormat::Rgb8, 800, 600, 2399)
                .check(2399 * 600)
                .is_err()
        );
        assert!(header(FrameFormat::Rgb8, 0, 600, 0).check(0).is_err());
        assert_eq!(
            header(FrameFormat::Point, 800, 600, 0).check(0),
            Ok(FrameFormat::Point)
        );
        assert!(header(FrameFormat::Point, 800, 600, 0).check(3).is_err());
        let mut h = header(FrameFormat::Rgb8, u32::MAX, u32::MAX, u32::MAX);
        assert!(h.check(0).is_err());
        h.format = 9;
        assert!(h.check(0).is_err());
    }
}

//! A borrowed RGB8 image and the RGB → HSV conversion the marker threshold uses.
//!
//! # Layout
//! Row-major, 3 bytes per pixel in the order red, green, blue; row `r` starts at
//! byte `r * stride` of the data and holds `3 * width` bytes of pixels, followed by
//! `stride - 3 * width` bytes of padding that are never read. The last row needs no
//! padding, so the data must hold at least `(height - 1) * stride + 3 * width` bytes;
//! bytes after that are ignored.
//!
//! # Pixel coordinates
//! `u` points right, `v` points down, in pixels, with the origin at the top-left
//! corner of the top-left pixel. The **centre** of pixel (`col`, `row`) is at
//! (`col + 0.5`, `row + 0.5`), so the image covers [0, width] × [0, height]. Every
//! position this crate reports (marker centroids, blob centroids, the image side of
//! a [`FourCornerMap`](crate::perception::FourCornerMap)) uses this convention.

/// Largest accepted width or height, pixels: every pixel count then fits a `u32`
/// and every per-blob coordinate sum is exact in a `u64` (and in an `f64`).
pub const MAX_SIDE: usize = 65_535;

/// A borrowed RGB8 image (see the [module docs](self) for layout and coordinates).
/// Built only through [`RgbImage::new`], so its sizes are always consistent.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RgbImage<'a> {
    width: usize,
    height: usize,
    stride: usize,
    data: &'a [u8],
}

/// Sizes that do not describe an image.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[non_exhaustive]
pub enum ImageError {
    /// Width or height is zero.
    #[error("image is empty: {width} x {height} pixels")]
    Empty {
        /// Width, pixels.
        width: usize,
        /// Height, pixels.
        height: usize,
    },
    /// Width or height is above [`MAX_SIDE`].
    #[error("image of {width} x {height} pixels is larger than {MAX_SIDE} on a side")]
    TooLarge {
        /// Width, pixels.
        width: usize,
        /// Height, pixels.
        height: usize,
    },
    /// A row is longer than the stride.
    #[error("stride {stride} bytes is below 3 * width = {min} bytes")]
    StrideTooSmall {
        /// Stride, bytes.
        stride: usize,
        /// Smallest stride for the width, bytes.
        min: usize,
    },
    /// The data ends before the last pixel.
    #[error("image data has {len} bytes, needs at least {needed}")]
    DataTooShort {
        /// Bytes given.
        len: usize,
        /// Bytes needed: `(height - 1) * stride + 3 * width`.
        needed: usize,
    },
}

impl<'a> RgbImage<'a> {
    /// An image of `width` × `height` pixels whose rows start `stride` bytes apart
    /// in `data`. Fails when a side is zero or above [`MAX_SIDE`], when
    /// `stride < 3 * width`, or when `data` is shorter than
    /// `(height - 1) * stride + 3 * width` bytes.
    pub fn new(
        width: usize,
        height: usize,
        stride: usize,
        data: &'a [u8],
    ) -> Result<Self, ImageError> {
        if width == 0 || height == 0 {
            return Err(ImageError::Empty { width, height });
        }
        if width > MAX_SIDE || height > MAX_SIDE {
            return Err(ImageError::TooLarge { width, height });
        }
        let min = 3 * width;
        if stride < min {
            return Err(ImageError::StrideTooSmall { stride, min });
        }
        let needed = (height - 1)
            .checked_mul(stride)
            .and_then(|n| n.checked_add(min))
            .unwrap_or(usize::MAX);
        if data.len() < needed {
            return Err(ImageError::DataTooShort {
                len: data.len(),
                needed,
            });
        }
        Ok(Self {
            width,
            height,
            stride,
            data,
        })
    }

    /// Width, pixels.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Height, pixels.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Distance between the starts of two rows, bytes.
    pub fn stride(&self) -> usize {
        self.stride
    }

    /// The data the image was built on (padding and trailing bytes included).
    pub fn data(&self) -> &'a [u8] {
        self.data
    }

    /// The `3 * width` pixel bytes of row `row` (no padding), or `None` below the
    /// last row.
    pub fn row(&self, row: usize) -> Option<&'a [u8]> {
        if row >= self.height {
            return None;
        }
        let start = row * self.stride;
        self.data.get(start..start + 3 * self.width)
    }

    /// The part of this image in columns `col..col + width` and rows
    /// `row..row + height`, as an image of its own that borrows the same data
    /// (nothing is copied; pixel (0, 0) of the crop is pixel (`col`, `row`)
    /// here). `None` when the rectangle is empty or not inside the image.
    pub fn crop(&self, col: usize, row: usize, width: usize, height: usize) -> Option<Self> {
        if width == 0
            || height == 0
            || col.checked_add(width)? > self.width
            || row.checked_add(height)? > self.height
        {
            return None;
        }
        let start = row * self.stride + 3 * col;
        RgbImage::new(width, height, self.stride, self.data.get(start..)?).ok()
    }

    /// The colour of pixel (`col`, `row`) as `[r, g, b]`, or `None` outside the image.
    pub fn pixel(&self, col: usize, row: usize) -> Option<[u8; 3]> {
        if col >= self.width {
            return None;
        }
        let px = self.row(row)?.get(3 * col..3 * col + 3)?;
        Some([px[0], px[1], px[2]])
    }
}

/// A colour in hue, saturation, value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Hsv {
    /// Hue, degrees in [0, 360): 0 red, 120 green, 240 blue. 0 for greys, whose hue
    /// is undefined (their saturation is 0).
    pub hue_deg: f64,
    /// Saturation `(max - min) / max` of the channels, in [0, 1]; 0 for black.
    pub saturation: f64,
    /// Value `max / 255` of the channels, in [0, 1].
    pub value: f64,
}

/// Converts an RGB8 colour to [`Hsv`] (the hexcone model: value is the largest
/// channel, saturation the spread relative to it).
pub fn rgb_to_hsv(rgb: [u8; 3]) -> Hsv {
    let [r, g, b] = rgb;
    let max = r.max(g).max(b);
    let min = r.min(g).min(b);
    let value = f64::from(max) / 255.0;
    if max == min {
        return Hsv {
            hue_deg: 0.0,
            saturation: 0.0,
            value,
        };
    }
    Hsv {
        hue_deg: chromatic_hue_deg(rgb, max, min),
        saturation: saturation(max, min),
        value,
    }
}

/// Saturation of a colour whose largest channel is `max > 0` and smallest `min`.
/// Shared by [`rgb_to_hsv`] and the tracker's threshold tables so both decide alike.
#[inline]
pub(crate) fn saturation(max: u8, min: u8) -> f64 {
    f64::from(max - min) / f64::from(max)
}

/// Hue in [0, 360) degrees of a colour whose largest channel `max` is above its
/// smallest `min`. Shared by [`rgb_to_hsv`] and the tracker.
#[inline]
pub(crate) fn chromatic_hue_deg([r, g, b]: [u8; 3], max: u8, min: u8) -> f64 {
    let d = f64::from(max - min);
    let (r, g, b) = (f64::from(r), f64::from(g), f64::from(b));
    let sector = if f64::from(max) == r {
        let s = (g - b) / d;
        if s < 0.0 { s + 6.0 } else { s }
    } else if f64::from(max) == g {
        (b - r) / d + 2.0
    } else {
        (r - g) / d + 4.0
    };
    let hue = 60.0 * sector;
    if hue >= 360.0 { hue - 360.0 } else { hue }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn constructor_checks_sizes() {
        let data = [0u8; 3 * 4 * 3];
        assert!(RgbImage::new(4, 3, 12, &data).is_ok());
        assert_eq!(
            RgbImage::new(0, 3, 12, &data),
            Err(ImageError::Empty {
                width: 0,
                height: 3
            })
        );
        assert_eq!(
            RgbImage::new(4, 0, 12, &data),
            Err(ImageError::Empty {
                width: 4,
                height: 0
            })
        );
        assert_eq!(
            RgbImage::new(4, 3, 11, &data),
            Err(ImageError::StrideTooSmall {
                stride: 11,
                min: 12
            })
        );
        assert_eq!(
            RgbImage::new(4, 4, 12, &data),
            Err(ImageError::DataTooShort {
                len: 36,
                needed: 48
            })
        );
        assert_eq!(
            RgbImage::new(MAX_SIDE + 1, 1, 3 * (MAX_SIDE + 1), &data),
            Err(ImageError::TooLarge {
                width: MAX_SIDE + 1,
                height: 1
            })
        );
        // Padding after the last row is not required; a huge stride cannot overflow.
        let padded = [0u8; 16 + 12];
        assert!(RgbImage::new(4, 2, 16, &padded).is_ok());
        assert!(matches!(
            RgbImage::new(4, 3, usize::MAX, &padded),
            Err(ImageError::DataTooShort { .. })
        ));
        let err = RgbImage::new(4, 4, 12, &data).unwrap_err().to_string();
        assert!(err.contains("36") && err.contains("48"), "{err}");
    }

    #[test]
    fn pixel_access_honours_the_stride() {
        // 2 x 2 image, stride 8 (2 bytes of padding per row, none after the last).
        let data = [1, 2, 3, 4, 5, 6, 99, 99, 7, 8, 9, 10, 11, 12];
        let img = RgbImage::new(2, 2, 8, &data).unwrap();
        assert_eq!((img.width(), img.height(), img.stride()), (2, 2, 8));
        assert_eq!(img.pixel(0, 0), Some([1, 2, 3]));
        assert_eq!(img.pixel(1, 0), Some([4, 5, 6]));
        assert_eq!(img.pixel(0, 1), Some([7, 8, 9]));
        assert_eq!(img.pixel(1, 1), Some([10, 11, 12]));
        assert_eq!(img.pixel(2, 0), None);
        assert_eq!(img.pixel(0, 2), None);
        assert_eq!(img.row(1), Some(&data[8..14]));
        assert_eq!(img.row(2), None);
        assert_eq!(img.data().len(), 14);
    }

    fn close(a: Hsv, hue: f64, sat: f64, val: f64) -> bool {
        (a.hue_deg - hue).abs() < 1e-9
            && (a.saturation - sat).abs() < 1e-9
            && (a.value - val).abs() < 1e-9
    }

    #[test]
    fn hsv_of_known_colours() {
        let cases: [([u8; 3], f64, f64, f64); 12] = [
            ([255, 0, 0], 0.0, 1.0, 1.0),
            ([255, 255, 0], 60.0, 1.0, 1.0),
            ([0, 255, 0], 120.0, 1.0, 1.0),
            ([0, 255, 255], 180.0, 1.0, 1.0),
            ([0, 0, 255], 240.0, 1.0, 1.0),
            ([255, 0, 255], 300.0, 1.0, 1.0),
            ([255, 0, 1], 360.0 - 60.0 / 255.0, 1.0, 1.0),
            ([0, 0, 0], 0.0, 0.0, 0.0),
            ([128, 128, 128], 0.0, 0.0, 128.0 / 255.0),
            ([255, 255, 255], 0.0, 0.0, 1.0),
            // A dull green: max 200 (green), min 50, (b - r) / d = 50 / 150.
            (
                [50, 200, 100],
                60.0 * (2.0 + 50.0 / 150.0),
                0.75,
                200.0 / 255.0,
            ),
            // A dark blue marker dot, hue ≈ 230°.
            (
                [20, 60, 180],
                60.0 * (4.0 - 40.0 / 160.0),
                160.0 / 180.0,
                180.0 / 255.0,
            ),
        ];
        for (rgb, h, s, v) in cases {
            let hsv = rgb_to_hsv(rgb);
            assert!(
                close(hsv, h, s, v),
                "{rgb:?} -> {hsv:?}, want ({h}, {s}, {v})"
            );
        }
    }

    /// Over a strided sweep of the RGB cube: hue in [0, 360), saturation and value
    /// in [0, 1], and the inverse hexcone conversion gives the colour back.
    #[test]
    fn hsv_ranges_and_round_trip() {
        for r in (0..=255u8).step_by(5) {
            for g in (0..=255u8).step_by(3) {
                for b in (0..=255u8).step_by(7) {
                    let hsv = rgb_to_hsv([r, g, b]);
                    assert!((0.0..360.0).contains(&hsv.hue_deg), "{r} {g} {b} {hsv:?}");
                    assert!((0.0..=1.0).contains(&hsv.saturation));
                    assert!((0.0..=1.0).contains(&hsv.value));
                    let back = hsv_to_rgb(hsv);
                    for (x, y) in back.iter().zip([r, g, b]) {
                        assert!((x - f64::from(y)).abs() < 1e-9, "{r} {g} {b} -> {back:?}");
                    }
                }
            }
        }
    }

    /// The textbook inverse, 0..255 floats.
    fn hsv_to_rgb(hsv: Hsv) -> [f64; 3] {
        let v = hsv.value * 255.0;
        let c = v * hsv.saturation;
        let h = hsv.hue_deg / 60.0;
        let x = c * (1.0 - (h % 2.0 - 1.0).abs());
        let (r, g, b) = match h as u32 {
            0 => (c, x, 0.0),
            1 => (x, c, 0.0),
            2 => (0.0, c, x),
            3 => (0.0, x, c),
            4 => (x, 0.0, c),
            _ => (c, 0.0, x),
        };
        let m = v - c;
        [r + m, g + m, b + m]
    }
}

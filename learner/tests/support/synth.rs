//! Synthetic camera frames for the perception tests and the bench: a noisy grey
//! background with filled, aliased discs (a pixel takes the disc's colour when its
//! centre, at (col + 0.5, row + 0.5), is inside the disc).
//!
//! Included by path from the unit tests, the integration tests and the bench, so it
//! uses nothing of the crate itself.
#![allow(dead_code)]

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// The marker green: hue ≈ 128°, saturation ≈ 0.79, value ≈ 0.75.
pub const GREEN: [u8; 3] = [40, 190, 60];
/// The corner-dot blue: hue ≈ 227°.
pub const BLUE: [u8; 3] = [30, 80, 200];
/// Background grey level; each channel is `GREY ± BACKGROUND_NOISE`.
pub const GREY: u8 = 120;
/// Per-channel background noise amplitude (uniform). At ±25 a grey pixel's
/// saturation stays below 0.35.
pub const BACKGROUND_NOISE: u8 = 25;
/// Per-channel noise amplitude on the discs.
pub const DISC_NOISE: u8 = 15;

/// An owned RGB8 frame with optional row padding.
#[derive(Debug, Clone)]
pub struct Canvas {
    pub width: usize,
    pub height: usize,
    pub stride: usize,
    pub data: Vec<u8>,
    rng: ChaCha8Rng,
}

/// The exact mean of the pixel centres a disc drew, and their number.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drawn {
    pub pixels: u32,
    pub u: f64,
    pub v: f64,
}

impl Canvas {
    /// A noisy grey frame, `padding` bytes after each row (padding set to 0xAB).
    pub fn noisy(width: usize, height: usize, padding: usize, seed: u64) -> Self {
        let stride = 3 * width + padding;
        let mut c = Self {
            width,
            height,
            stride,
            data: vec![0xAB; stride * height],
            rng: ChaCha8Rng::seed_from_u64(seed),
        };
        for row in 0..height {
            for col in 0..width {
                let px = c.jitter([GREY; 3], BACKGROUND_NOISE);
                c.set(col, row, px);
            }
        }
        c
    }

    /// A uniform frame of one colour, no noise.
    pub fn uniform(width: usize, height: usize, rgb: [u8; 3]) -> Self {
        let mut c = Self {
            width,
            height,
            stride: 3 * width,
            data: vec![0; 3 * width * height],
            rng: ChaCha8Rng::seed_from_u64(0),
        };
        for row in 0..height {
            for col in 0..width {
                c.set(col, row, rgb);
            }
        }
        c
    }

    pub fn rng(&mut self) -> &mut ChaCha8Rng {
        &mut self.rng
    }

    pub fn set(&mut self, col: usize, row: usize, rgb: [u8; 3]) {
        let i = row * self.stride + 3 * col;
        self.data[i..i + 3].copy_from_slice(&rgb);
    }

    pub fn get(&self, col: usize, row: usize) -> [u8; 3] {
        let i = row * self.stride + 3 * col;
        [self.data[i], self.data[i + 1], self.data[i + 2]]
    }

    fn jitter(&mut self, rgb: [u8; 3], amplitude: u8) -> [u8; 3] {
        let a = i16::from(amplitude);
        rgb.map(|c| {
            let n = if a == 0 {
                0
            } else {
                self.rng.random_range(-a..=a)
            };
            (i16::from(c) + n).clamp(0, 255) as u8
        })
    }

    /// Fills the disc of `radius` around (`cu`, `cv`) (pixels, u right, v down)
    /// with `rgb` ± [`DISC_NOISE`]; returns what it drew inside the frame.
    pub fn disc(&mut self, cu: f64, cv: f64, radius: f64, rgb: [u8; 3]) -> Drawn {
        self.disc_with_noise(cu, cv, radius, rgb, DISC_NOISE)
    }

    /// [`Canvas::disc`] with a chosen noise amplitude.
    pub fn disc_with_noise(
        &mut self,
        cu: f64,
        cv: f64,
        radius: f64,
        rgb: [u8; 3],
        noise: u8,
    ) -> Drawn {
        let (mut n, mut su, mut sv) = (0u32, 0.0, 0.0);
        let rows = (cv - radius).floor().max(0.0) as usize
            ..((cv + radius).ceil().max(0.0) as usize).min(self.height);
        for row in rows {
            let cols = (cu - radius).floor().max(0.0) as usize
                ..((cu + radius).ceil().max(0.0) as usize).min(self.width);
            for col in cols {
                let (u, v) = (col as f64 + 0.5, row as f64 + 0.5);
                if (u - cu).powi(2) + (v - cv).powi(2) <= radius * radius {
                    let px = self.jitter(rgb, noise);
                    self.set(col, row, px);
                    n += 1;
                    su += u;
                    sv += v;
                }
            }
        }
        Drawn {
            pixels: n,
            u: su / f64::from(n.max(1)),
            v: sv / f64::from(n.max(1)),
        }
    }
}

//! Deterministic, platform-independent noise: a counter-based generator and
//! Gaussian-like samples, plus the pixel-noise table of the renderer.
//!
//! The generator is the output function of SplitMix64 (Steele, Lea & Flood,
//! "Fast splittable pseudorandom number generators", OOPSLA 2014): the `n`-th
//! output of SplitMix64 seeded with `key` is `mix64(key + (n + 1)·γ)`, with
//! γ = 0x9E3779B97F4A7C15, so any output can be computed directly from
//! (`key`, `n`). Keys are derived the same way from the configured seed, a stream
//! number and the frame's cycle. Only integer operations and exactly rounded
//! floating-point ones are used, so every platform gets the same bits.

/// Stream of the renderer's noise table.
pub(crate) const STREAM_TABLE: u64 = 1;
/// Stream of the renderer's per-frame chunk offsets.
pub(crate) const STREAM_FRAME: u64 = 2;
/// Stream of the fast mode's point noise.
pub(crate) const STREAM_POINT: u64 = 3;

/// Bytes of a frame that share one window of the noise table.
pub(crate) const CHUNK: usize = 4096;
/// Number of distinct window starts in the noise table (16 bits of a hash).
const WINDOWS: usize = 1 << 16;

const GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

/// SplitMix64's output function (a 64-bit finaliser with full avalanche).
fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Output `counter` of SplitMix64 seeded with `key`.
pub(crate) fn hash(key: u64, counter: u64) -> u64 {
    mix64(key.wrapping_add(counter.wrapping_add(1).wrapping_mul(GAMMA)))
}

/// The key of `stream` in frame `cycle` for configured `seed`.
pub(crate) fn cycle_key(seed: u64, stream: u64, cycle: u64) -> u64 {
    hash(hash(seed, stream), cycle)
}

/// Gaussian-like sample number `counter` of `key`: the Irwin–Hall sum of twelve
/// uniforms on (0, 1) (16 bits each, from three outputs) minus 6. Mean 0,
/// variance 1 − 2⁻³², bounded by ±6.
pub(crate) fn gaussian(key: u64, counter: u64) -> f64 {
    let mut sum: u64 = 0;
    for k in 0..3 {
        let h = hash(key, counter.wrapping_mul(3).wrapping_add(k));
        sum += (h & 0xFFFF) + ((h >> 16) & 0xFFFF) + ((h >> 32) & 0xFFFF) + (h >> 48);
    }
    // Each uniform is (n + 0.5) / 65536; the sum is exact in f64.
    (sum as f64 + 6.0) / 65536.0 - 6.0
}

/// Per-byte intensity noise of the renderer: a table of `WINDOWS + CHUNK`
/// Gaussian-like samples of σ = `noise_std`, rounded to whole levels (adding a
/// rounded sample to a whole level is the same as rounding the noisy level) and
/// clamped to ±127. Frame byte `b` gets `table[offset(b / CHUNK) + b % CHUNK]`,
/// where each chunk's window start is 16 bits of a hash of (seed, cycle, chunk):
/// one hash per 4096 bytes, and a contiguous, vectorisable add per chunk.
#[derive(Clone)]
pub(crate) struct PixelNoise {
    table: Vec<i8>,
    seed: u64,
    enabled: bool,
}

impl core::fmt::Debug for PixelNoise {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("PixelNoise")
            .field("table_len", &self.table.len())
            .field("seed", &self.seed)
            .field("enabled", &self.enabled)
            .finish()
    }
}

impl PixelNoise {
    /// The table for `seed` and σ = `noise_std` levels (no table when 0).
    pub(crate) fn new(seed: u64, noise_std: f64) -> Self {
        let enabled = noise_std > 0.0;
        let table = if enabled {
            let key = hash(seed, STREAM_TABLE);
            (0..(WINDOWS + CHUNK) as u64)
                .map(|i| (noise_std * gaussian(key, i)).round().clamp(-127.0, 127.0) as i8)
                .collect()
        } else {
            Vec::new()
        };
        Self {
            table,
            seed,
            enabled,
        }
    }

    /// The key of frame `cycle`.
    pub(crate) fn frame_key(&self, cycle: u64) -> u64 {
        cycle_key(self.seed, STREAM_FRAME, cycle)
    }

    fn window(frame_key: u64, chunk: usize) -> usize {
        (hash(frame_key, chunk as u64) >> 48) as usize
    }

    /// `dst = clamp(src + noise)` for every byte of frame `frame_key`;
    /// `src` and `dst` have the same length. Copies when noise is off.
    pub(crate) fn copy_with_noise(&self, frame_key: u64, src: &[u8], dst: &mut [u8]) {
        if !self.enabled {
            dst.copy_from_slice(src);
            return;
        }
        for (chunk, (d, s)) in dst.chunks_mut(CHUNK).zip(src.chunks(CHUNK)).enumerate() {
            let start = Self::window(frame_key, chunk);
            let n = &self.table[start..start + d.len()];
            for ((d, s), n) in d.iter_mut().zip(s).zip(n) {
                *d = add_clamped(*s, *n);
            }
        }
    }

    /// `value` with the noise of frame byte `byte` added, as
    /// [`PixelNoise::copy_with_noise`] would.
    pub(crate) fn add_at(&self, frame_key: u64, byte: usize, value: u8) -> u8 {
        if !self.enabled {
            return value;
        }
        let start = Self::window(frame_key, byte / CHUNK);
        add_clamped(value, self.table[start + byte % CHUNK])
    }
}

/// `clamp(value + noise, 0, 255)`, as a saturating add in the signed domain
/// (`value − 128` fits an `i8`), which compilers turn into one vector
/// instruction per 16 or 32 bytes.
#[inline]
fn add_clamped(value: u8, noise: i8) -> u8 {
    (((value ^ 0x80) as i8).saturating_add(noise) as u8) ^ 0x80
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix64_reference_outputs() {
        // SplitMix64 seeded with 1234567: its first outputs (reference
        // implementation, Vigna's splitmix64.c).
        assert_eq!(hash(1234567, 0), 6457827717110365317);
        assert_eq!(hash(1234567, 1), 3203168211198807973);
        assert_eq!(hash(1234567, 2), 9817491932198370423);
    }

    #[test]
    fn gaussian_has_unit_variance_and_zero_mean() {
        let key = cycle_key(42, STREAM_POINT, 7);
        let n = 200_000;
        let (mut s, mut s2, mut max) = (0.0, 0.0, 0.0f64);
        for i in 0..n {
            let g = gaussian(key, i);
            s += g;
            s2 += g * g;
            max = max.max(g.abs());
        }
        let mean = s / n as f64;
        let var = s2 / n as f64 - mean * mean;
        assert!(mean.abs() < 0.01, "{mean}");
        assert!((var - 1.0).abs() < 0.01, "{var}");
        assert!(max > 3.5 && max <= 6.0, "{max}");
    }

    #[test]
    fn add_clamped_is_a_clamped_sum() {
        for v in 0..=255u8 {
            for n in -128..=127i8 {
                let want = (i16::from(v) + i16::from(n)).clamp(0, 255) as u8;
                assert_eq!(add_clamped(v, n), want, "{v} + {n}");
            }
        }
    }

    #[test]
    fn pixel_noise_matches_its_pointwise_form() {
        let noise = PixelNoise::new(9, 3.0);
        let key = noise.frame_key(11);
        let src: Vec<u8> = (0..3 * CHUNK + 100).map(|i| (i % 256) as u8).collect();
        let mut dst = vec![0u8; src.len()];
        noise.copy_with_noise(key, &src, &mut dst);
        for (b, (&s, &d)) in src.iter().zip(&dst).enumerate() {
            assert_eq!(noise.add_at(key, b, s), d, "byte {b}");
        }
        let off = PixelNoise::new(9, 0.0);
        assert!(!off.enabled && off.table.is_empty());
        off.copy_with_noise(key, &src, &mut dst);
        assert_eq!(dst, src);
        assert_eq!(off.add_at(key, 5, 17), 17);
    }
}

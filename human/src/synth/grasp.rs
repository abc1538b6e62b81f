//! The synthetic grasp: a 2D right hand of 9 markers reaching for and closing on
//! an object (model in the [module documentation](super)).
//!
//! Hand frame: the wrist at the origin, the hand axis along +x, the thumb side
//! +y (counter-clockwise). Lengths in millimetres = pixels. The index finger is
//! a metacarpal of 90 at −0.15 rad, then segments 45, 25, 20 at
//! `−0.15 − g + 0.6·k` rad (k = 1, 2, 3: it curls toward the thumb); the thumb a
//! metacarpal of 45 at 0.4 rad, then segments 38, 32, 27 at `0.4 + g − 0.1·k`.
//! The spread `g` opens both fingers; the tip-to-tip aperture grows
//! monotonically with `g` from about 9 px (near g = 0) to over 200 px (g = 1.5),
//! and `g` is solved by bisection for the aperture wanted.

use super::arm::Movement;
use super::minjerk::minimum_jerk;
use super::{MAX_TRIES, MovementClass, SynthError, frame_times, gauss};
use crate::human::Links;
use nalgebra::{Vector2, Vector3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// Marker names: the wrist (base), then thumb and index from base to tip.
pub(super) const JOINTS: [&str; 9] = [
    "wrist", "thumb1", "thumb2", "thumb3", "thumb4", "index1", "index2", "index3", "index4",
];

/// Largest spread searched.
const G_MAX: f64 = 1.5;

pub(super) fn links() -> Result<Links, SynthError> {
    Links::new(
        9,
        &[
            (0, 1),
            (1, 2),
            (2, 3),
            (3, 4),
            (0, 5),
            (5, 6),
            (6, 7),
            (7, 8),
        ],
    )
    .map_err(|e| SynthError::Model {
        problem: e.to_string(),
    })
}

/// The 9 markers in the hand frame at spread `g` (wrist first).
fn hand_frame(g: f64) -> [Vector2<f64>; 9] {
    let mut m = [Vector2::zeros(); 9];
    let step = |p: Vector2<f64>, len: f64, a: f64| p + Vector2::new(a.cos(), a.sin()) * len;
    m[1] = step(m[0], 45.0, 0.4);
    for (k, len) in [38.0, 32.0, 27.0].into_iter().enumerate() {
        m[2 + k] = step(m[1 + k], len, 0.4 + g - 0.1 * (k + 1) as f64);
    }
    m[5] = step(m[0], 90.0, -0.15);
    for (k, len) in [45.0, 25.0, 20.0].into_iter().enumerate() {
        m[6 + k] = step(m[5 + k], len, -0.15 - g + 0.6 * (k + 1) as f64);
    }
    m
}

fn aperture(g: f64) -> f64 {
    let m = hand_frame(g);
    (m[4] - m[8]).norm()
}

/// The spread of least aperture (a scan of [−0.6, G_MAX]).
fn closed_spread() -> f64 {
    (0..=420)
        .map(|i| -0.6 + (G_MAX + 0.6) * f64::from(i) / 420.0)
        .fold((0.0, f64::INFINITY), |(bg, ba), g| {
            let a = aperture(g);
            if a < ba { (g, a) } else { (bg, ba) }
        })
        .0
}

/// The spread giving aperture `want` px (clamped to the hand's range).
fn spread_for(want: f64, lo: f64) -> f64 {
    let (mut a, mut b) = (lo, G_MAX);
    if want <= aperture(a) {
        return a;
    }
    if want >= aperture(b) {
        return b;
    }
    for _ in 0..60 {
        let m = 0.5 * (a + b);
        if aperture(m) < want {
            a = m;
        } else {
            b = m;
        }
    }
    0.5 * (a + b)
}

/// The markers in the image: hand frame turned by `beta` and moved to `wrist`.
fn place(wrist: Vector2<f64>, beta: f64, g: f64) -> Vec<Vector3<f64>> {
    let (s, c) = beta.sin_cos();
    hand_frame(g)
        .iter()
        .map(|p| {
            let q = wrist + Vector2::new(c * p.x - s * p.y, s * p.x + c * p.y);
            Vector3::new(q.x, q.y, 0.0)
        })
        .collect()
}

/// One grasp.
pub(super) fn grasp(rng: &mut ChaCha8Rng, fps: f64) -> Result<Movement, SynthError> {
    let lo = closed_spread();
    let min_aperture = aperture(lo);
    for _ in 0..MAX_TRIES {
        let size = rng.random_range(40.0..120.0);
        let orientation = rng.random_range(0.0..60.0);
        let wrist0 = Vector2::new(400.0, 80.0) + Vector2::new(gauss(rng), gauss(rng)) * 5.0;
        let object = Vector2::new(400.0, 400.0) + Vector2::new(gauss(rng), gauss(rng)) * 5.0;
        let beta0 = (90.0 + 3.0 * gauss(rng)).to_radians();
        let beta1 = (90.0 - orientation + 2.0 * gauss(rng)).to_radians();
        let g_end = spread_for(size, lo);
        let m = hand_frame(g_end);
        let mid = (m[4] + m[8]) * 0.5;
        let (s, c) = beta1.sin_cos();
        let wrist1 = object - Vector2::new(c * mid.x - s * mid.y, s * mid.x + c * mid.y);
        let peak = (0.8 + 0.04 * gauss(rng)) * size + 35.0 + 3.0 * gauss(rng);
        let peak_time = (0.7 + 0.04 * gauss(rng)).clamp(0.5, 0.85);
        let start_aperture = 15.0;
        if !(peak > size && peak > start_aperture && peak < aperture(G_MAX) && size > min_aperture)
        {
            continue;
        }
        let duration = 1.3 * (1.0 + 0.05 * gauss(rng));
        let t = frame_times(duration, fps);
        let frames = t
            .iter()
            .map(|&ti| {
                let tau = (ti / duration).min(1.0);
                let s = minimum_jerk(tau);
                let wrist = wrist0 + (wrist1 - wrist0) * s;
                let beta = beta0 + (beta1 - beta0) * s;
                let a = if tau <= peak_time {
                    start_aperture + (peak - start_aperture) * minimum_jerk(tau / peak_time)
                } else {
                    peak + (size - peak) * minimum_jerk((tau - peak_time) / (1.0 - peak_time))
                };
                place(wrist, beta, spread_for(a, lo))
            })
            .collect();
        return Ok((t, frames, vec![size, orientation]));
    }
    Err(SynthError::Unreachable {
        class: MovementClass::Grasp,
        tries: MAX_TRIES,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn aperture_is_monotone_over_the_searched_spreads() {
        let lo = closed_spread();
        assert!(aperture(lo) < 10.0, "{}", aperture(lo));
        assert!(aperture(G_MAX) > 200.0);
        let mut last = aperture(lo);
        for i in 1..=100 {
            let a = aperture(lo + (G_MAX - lo) * f64::from(i) / 100.0);
            assert!(a > last);
            last = a;
        }
        for want in [20.0, 60.0, 136.0] {
            assert!((aperture(spread_for(want, lo)) - want).abs() < 1e-9);
        }
    }

    #[test]
    fn the_grip_closes_on_the_object() {
        let mut rng = rand::SeedableRng::seed_from_u64(2);
        let (t, frames, c) = grasp(&mut rng, 8.5).unwrap();
        let last = &frames[t.len() - 1];
        let tip_gap = (last[4] - last[8]).norm();
        assert!((tip_gap - c[0]).abs() < 1e-6, "{tip_gap} vs size {}", c[0]);
        let widest = frames
            .iter()
            .map(|f| (f[4] - f[8]).norm())
            .fold(0.0, f64::max);
        assert!(widest > c[0] + 10.0);
    }
}

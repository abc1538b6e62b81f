//! **SYNTHETIC** handwriting-like strokes: few 2-D demonstrations of one
//! shape, the regime of a person writing a letter a handful of times.
//!
//! # Model
//! A stroke is a template curve `c(s)`, `s ∈ [0, 1]`, in a unit box
//! ([`Stroke`]). Each demonstration:
//! - deforms it by a smooth random field: `x += Σₖ aₖ sin(kπs)`,
//!   `y += Σₖ bₖ sin(kπs)`, k = 1, 2, 3, every `aₖ, bₖ ~ N(0, (0.04/k)²)` (a
//!   person never writes the same letter twice);
//! - places it by a similarity: a rotation N(0, (10°)²), a scale uniform in
//!   [0.8, 1.2], a translation uniform in [−0.5, 0.5]² (the writing moves on
//!   the page);
//! - times it by a minimum-jerk profile of the path parameter, warped by
//!   `τ^γ`, γ uniform in [0.85, 1.15], over `(1.0 ± 10 %)` s at 30 frames/s;
//! - adds independent N(0, σ²) noise per coordinate and frame (the truth is
//!   the same demonstration without it). σ = [`StrokeOptions::noise`], in the
//!   unit box's units (default 0.005, half a percent of the letter's size).
//!
//! The start and end depend on the placement only, and the deformation is
//! independent of them: nothing in a stroke's constraints (its start and end)
//! predicts its deformation, so the best any model can do from them is close
//! to the mean shape placed on the ends. A model that extrapolates from the
//! constraints does worse than that; this set checks that the fitted model
//! does not.

use super::{SynthError, gauss, minimum_jerk};
use crate::demos::PointDemo;
use nalgebra::{Rotation2, Vector2, Vector3};
use rand::Rng;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

/// The template shapes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Stroke {
    /// An open circle, like the letter c.
    C,
    /// An s-curve.
    S,
    /// A wave of one and a half periods.
    Wave,
    /// A forward stroke with one loop, like a cursive l.
    Loop,
    /// A u.
    U,
    /// A hook, like a j.
    Hook,
    /// One and a half turns of an inward spiral.
    Spiral,
    /// A damped zig-zag.
    Zigzag,
}

impl Stroke {
    /// Every stroke, in order.
    pub const ALL: [Stroke; 8] = [
        Self::C,
        Self::S,
        Self::Wave,
        Self::Loop,
        Self::U,
        Self::Hook,
        Self::Spiral,
        Self::Zigzag,
    ];

    /// Its name (`c`, `s`, `wave`, `loop`, `u`, `hook`, `spiral`, `zigzag`).
    pub fn name(self) -> &'static str {
        match self {
            Self::C => "c",
            Self::S => "s",
            Self::Wave => "wave",
            Self::Loop => "loop",
            Self::U => "u",
            Self::Hook => "hook",
            Self::Spiral => "spiral",
            Self::Zigzag => "zigzag",
        }
    }

    /// The stroke named `name`.
    pub fn from_name(name: &str) -> Result<Self, SynthError> {
        Self::ALL
            .into_iter()
            .find(|s| s.name() == name)
            .ok_or_else(|| SynthError::UnknownStroke {
                name: name.to_owned(),
                known: Self::ALL.map(Self::name).join(", "),
            })
    }

    /// The template at `s ∈ [0, 1]`.
    pub fn at(self, s: f64) -> Vector2<f64> {
        match self {
            Self::C => {
                let a = PI / 4.0 + s * 1.5 * PI;
                Vector2::new(0.5 * a.cos(), 0.5 * a.sin())
            }
            Self::S => Vector2::new(0.35 * (2.0 * PI * s).sin(), 0.5 - s),
            Self::Wave => Vector2::new(s - 0.5, 0.25 * (3.0 * PI * s).sin()),
            Self::Loop => Vector2::new(
                s - 0.5 - 0.25 * (2.0 * PI * s).sin(),
                0.3 * (1.0 - (2.0 * PI * s).cos()),
            ),
            Self::U => Vector2::new(s - 0.5, 0.8 * (2.0 * s - 1.0).powi(2) - 0.4),
            Self::Hook => {
                if s < 0.6 {
                    Vector2::new(0.1, 0.5 - s / 0.6 * 0.7)
                } else {
                    let a = (s - 0.6) / 0.4 * PI;
                    Vector2::new(-0.1 + 0.2 * a.cos(), -0.2 - 0.2 * a.sin())
                }
            }
            Self::Spiral => {
                let (r, a) = (0.5 - 0.3 * s, 3.0 * PI * s);
                Vector2::new(r * a.cos(), r * a.sin())
            }
            Self::Zigzag => Vector2::new(0.35 * (1.0 - 0.5 * s) * (4.0 * PI * s).sin(), 0.5 - s),
        }
    }
}

/// What [`strokes`] draws.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StrokeOptions {
    /// The shape.
    pub stroke: Stroke,
    /// Demonstrations, 1..=10000.
    pub count: usize,
    /// Seed.
    pub seed: u64,
    /// Noise σ per coordinate, unit-box units, in [0, 0.1]. Default 0.005.
    pub noise: f64,
}

/// SYNTHETIC strokes and their noise-free truth (same ids).
#[derive(Debug, Clone, PartialEq)]
pub struct StrokeSet {
    /// The noisy demonstrations, ids `synthetic-stroke-<name>-<k>`.
    pub demos: Vec<PointDemo>,
    /// The same without noise.
    pub truth: Vec<PointDemo>,
    /// The comment lines of its files (the first says SYNTHETIC).
    pub comments: Vec<String>,
}

/// Draws `opts.count` demonstrations of one stroke (see the
/// [module documentation](self)).
pub fn strokes(opts: &StrokeOptions) -> Result<StrokeSet, SynthError> {
    if !(1..=10_000).contains(&opts.count) {
        return Err(SynthError::BadOption {
            field: "count",
            value: opts.count as f64,
            allowed: "1..=10000",
        });
    }
    if !(0.0..=0.1).contains(&opts.noise) {
        return Err(SynthError::BadOption {
            field: "noise",
            value: opts.noise,
            allowed: "[0, 0.1]",
        });
    }
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    let mut noise_rng = ChaCha8Rng::seed_from_u64(opts.seed ^ 0x9e37_79b9_7f4a_7c15);
    let (mut demos, mut truth) = (Vec::new(), Vec::new());
    for k in 0..opts.count {
        let mut coef = [[0.0; 3]; 2];
        for c in &mut coef {
            for (j, v) in c.iter_mut().enumerate() {
                *v = gauss(&mut rng) * 0.04 / (j + 1) as f64;
            }
        }
        let rot = Rotation2::new(gauss(&mut rng) * 10f64.to_radians());
        let scale = rng.random_range(0.8..=1.2);
        let shift = Vector2::new(rng.random_range(-0.5..=0.5), rng.random_range(-0.5..=0.5));
        let gamma: f64 = rng.random_range(0.85..=1.15);
        let duration: f64 = rng.random_range(0.9..=1.1);
        let frames = (duration * 30.0).round() as usize + 1;
        let id = format!("synthetic-stroke-{}-{}", opts.stroke.name(), k + 1);
        let mut t = Vec::with_capacity(frames);
        let mut clean = Vec::with_capacity(frames);
        for f in 0..frames {
            let tau = f as f64 / (frames - 1) as f64;
            let s = minimum_jerk(tau.powf(gamma));
            let mut p = opts.stroke.at(s);
            for (k, (cx, cy)) in coef[0].iter().zip(&coef[1]).enumerate() {
                let w = ((k + 1) as f64 * PI * s).sin();
                p.x += cx * w;
                p.y += cy * w;
            }
            let q = rot * (scale * p) + shift;
            t.push(tau * duration);
            clean.push(Vector3::new(q.x, q.y, 0.0));
        }
        let noisy = clean
            .iter()
            .map(|p| {
                Vector3::new(
                    p.x + opts.noise * gauss(&mut noise_rng),
                    p.y + opts.noise * gauss(&mut noise_rng),
                    0.0,
                )
            })
            .collect();
        demos.push(PointDemo {
            id: id.clone(),
            dim: 2,
            t: t.clone(),
            points: noisy,
        });
        truth.push(PointDemo {
            id,
            dim: 2,
            t,
            points: clean,
        });
    }
    let comments = vec![
        format!(
            "SYNTHETIC handwriting-like strokes (mimic-human synth::strokes, stroke {}, {} demos, seed {}, noise {}); not a recording of a person",
            opts.stroke.name(),
            opts.count,
            opts.seed,
            opts.noise
        ),
        "positions in units of the letter's size, 30 frames/s".to_owned(),
    ];
    Ok(StrokeSet {
        demos,
        truth,
        comments,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strokes_are_deterministic_valid_and_labelled() {
        for stroke in Stroke::ALL {
            let o = StrokeOptions {
                stroke,
                count: 7,
                seed: 4,
                noise: 0.005,
            };
            let a = strokes(&o).unwrap();
            assert_eq!(a, strokes(&o).unwrap());
            assert_eq!(a.demos.len(), 7);
            assert!(a.comments[0].starts_with("SYNTHETIC"));
            for (d, t) in a.demos.iter().zip(&a.truth) {
                d.validate().unwrap();
                assert_eq!(d.id, t.id);
                // Noise of σ = 0.005 per coordinate: RMS distance ≈ 0.007.
                let rms = (d
                    .points
                    .iter()
                    .zip(&t.points)
                    .map(|(p, q)| (p - q).norm_squared())
                    .sum::<f64>()
                    / d.len() as f64)
                    .sqrt();
                assert!((0.003..0.012).contains(&rms), "{rms}");
            }
            assert_eq!(Stroke::from_name(stroke.name()).unwrap(), stroke);
        }
        assert!(Stroke::from_name("q").is_err());
        let bad = StrokeOptions {
            stroke: Stroke::C,
            count: 0,
            seed: 1,
            noise: 0.0,
        };
        assert!(strokes(&bad).is_err());
    }
}

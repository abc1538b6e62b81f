//! **SYNTHETIC** demonstrations of the paper's three movement classes (§2.5),
//! generated from documented models of human movement, for testing and for
//! reproducing the paper's experiments where no recordings exist. They are not
//! recordings of a person: every set says so in [`SynthSet::comments`] (written
//! as `#` lines at the top of its CSV files) and in its demo ids
//! (`synthetic-<class>-<k>`).
//!
//! # Classes
//! - [`MovementClass::Free`]: reaches of a right arm (shoulder, elbow, wrist; a
//!   fixed shoulder, upper arm 0.30 m, forearm 0.28 m; metres, x forward, y left,
//!   z up, shoulder at the origin) from one start (jittered by 1 cm) to ends drawn
//!   uniformly in front of the body (x 0.25–0.50, y −0.35–0.15, z −0.30–0.10,
//!   within 0.55 m of the shoulder, at least 0.12 m from the start). The wrist
//!   follows a minimum-jerk path (Flash & Hogan 1985, [`ViaPath`]) through a via
//!   point at the middle of the straight line, raised by a bow of
//!   N(5 %, 2 %) of the distance and shifted sideways by N(0, 2 %): human reaches
//!   are nearly straight and slightly curved. Constraints: `start_x, start_y,
//!   start_z, end_x, end_y, end_z` (the noise-free wrist).
//! - [`MovementClass::Obstacle`]: the same arm from a fixed start (0.30, 0.10,
//!   −0.30) to a fixed end (0.30, −0.30, −0.30) (each jittered by 1 cm), A = their
//!   distance, past an obstacle on the straight line at distance B = p·A from the
//!   start, p uniform in [0.2, 0.8]. The wrist backs away from the obstacle: the
//!   minimum-jerk path passes a via point N(0.12, 0.01) m from the obstacle,
//!   toward the body and up (the direction −x/2 + z, made perpendicular to the
//!   movement), at the via time of least jerk. Constraint: `p` (= B/A).
//! - [`MovementClass::Grasp`]: a right hand seen from above (2D, z = 0, in pixels
//!   of an 800 × 600 top view at 1 px = 1 mm), 9 markers: the wrist, four on the
//!   thumb, four on the index finger (a tree of 8 links from the wrist). The
//!   wrist moves on a minimum-jerk straight line from (400, 80) (jittered by 5 px)
//!   to where the finger tips close on an object at (400, 400) (jittered by 5 px)
//!   of width `s` uniform in 40–120 px (4–12 cm) turned by `ψ` uniform in 0–60°;
//!   the hand turns from pointing up the image (90° ± 3°) to 90° − ψ (± 2°) on a
//!   minimum-jerk profile. The grip aperture (tip-to-tip distance) opens from
//!   15 px to a maximum of `(0.8 ± 0.04)·s + 35 ± 3` px at `0.7 ± 0.04` of the
//!   movement time and closes to `s` at the end: the maximum grip aperture grows
//!   linearly with object size with a slope near 0.8 (Marteniuk et al. 1990;
//!   Smeets & Brenner 1999) and peaks at 60–80 % of the reach (Jeannerod 1984).
//!   The fingers are a kinematic sketch, not a hand model: each is a fixed-curl
//!   planar chain whose spread is solved for the aperture. Constraints:
//!   `object_size_px, object_orientation_deg`.
//!
//! Timing: the arm classes at 8 frames/s (the paper's stereo tracker), the grasp
//! at 8.5 frames/s, each movement lasting `(0.9 + 0.8·A/m)` s (free), `(1.2 +
//! 0.8·A/m)` s (obstacle) or 1.3 s (grasp), ±5 %; frames from t = 0 until the
//! movement has ended.
//!
//! Elbow: on the circle of elbow positions for the wrist position, at a swivel
//! angle from straight down (outward positive) of `25° + 30°·(z_wrist + 0.35
//! m)/0.45 m` (the elbow rises with the hand) plus N(0, 5°) per demo; while
//! avoiding an obstacle it dips by `12°·(clearance/0.12 m)·sin(πτ)` and comes
//! back up.
//!
//! # Tracker noise
//! The noisy demos ([`SynthSet::demos`]) perturb every link direction of every
//! frame independently so that the angle between the noisy and the true
//! direction has standard deviation (RMS) σ = [`SynthOptions::noise_deg`]
//! (default 4.6°, the paper's tracker): in 3D by a tangent offset with two
//! independent N(0, σ²/2) components (the mean angle error is then
//! σ·√π/2 ≈ 0.89σ, 4.1° for the default, near the paper's 3.9° mean error
//! that it attributes to the tracker), in 2D by a rotation N(0, σ²). Joint
//! positions are rebuilt from the base (shoulder or wrist, noise-free) with the
//! true link lengths. [`SynthSet::truth`] holds the noise-free demos.
//!
//! Deterministic: the same options give the same set. The movements come from
//! one random stream and the noise from another, so changing only the noise
//! keeps the movements.

mod arm;
mod grasp;
mod minjerk;
pub mod strokes;
pub mod table;

pub use minjerk::{ViaPath, minimum_jerk};

use crate::demos::{ChainDemo, ConstraintTable};
use crate::human::Links;
use nalgebra::Vector3;
use rand::Rng;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use std::fmt;

/// Tracker noise of the paper's stereo tracker, degrees (§2.5).
pub const PAPER_TRACKER_NOISE_DEG: f64 = 4.6;

/// Most attempts to draw one reachable demo before giving up.
const MAX_TRIES: usize = 1000;

/// The paper's movement classes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MovementClass {
    /// Reaches from one start to varying ends.
    Free,
    /// Reaches past an obstacle at a varying relative position p = B/A.
    Obstacle,
    /// Grasps of objects of varying size and orientation (2D hand markers).
    Grasp,
}

impl fmt::Display for MovementClass {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Free => "free",
            Self::Obstacle => "obstacle",
            Self::Grasp => "grasp",
        })
    }
}

impl std::str::FromStr for MovementClass {
    type Err = SynthError;

    /// `free`, `obstacle` or `grasp`.
    fn from_str(s: &str) -> Result<Self, SynthError> {
        match s {
            "free" => Ok(Self::Free),
            "obstacle" => Ok(Self::Obstacle),
            "grasp" => Ok(Self::Grasp),
            other => Err(SynthError::UnknownClass {
                name: other.to_owned(),
            }),
        }
    }
}

/// What to generate.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SynthOptions {
    /// The movement class. Default free.
    pub class: MovementClass,
    /// Number of demos, 1..=100000. Default 100 (the paper's).
    pub count: usize,
    /// Seed of both random streams. Default 1.
    pub seed: u64,
    /// Tracker noise σ (RMS angle error of a link direction), degrees, in
    /// [0, 45]. Default 4.6.
    pub noise_deg: f64,
    /// Frame rate, frames/s, in (0, 1000]; `None`: 8 (arm) or 8.5 (grasp).
    pub fps: Option<f64>,
}

impl Default for SynthOptions {
    fn default() -> Self {
        Self {
            class: MovementClass::Free,
            count: 100,
            seed: 1,
            noise_deg: PAPER_TRACKER_NOISE_DEG,
            fps: None,
        }
    }
}

/// Why a synthetic set cannot be made.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SynthError {
    /// An option is out of range.
    #[error("synthetic {field} = {value} is not in {allowed}")]
    BadOption {
        /// Which option.
        field: &'static str,
        /// Its value.
        value: f64,
        /// The allowed range, in words.
        allowed: &'static str,
    },
    /// Not a movement class.
    #[error("unknown movement class `{name}` (expected free, obstacle or grasp)")]
    UnknownClass {
        /// The name given.
        name: String,
    },
    /// Not a stroke of [`strokes::Stroke`].
    #[error("unknown stroke `{name}` (expected one of {known})")]
    UnknownStroke {
        /// The name given.
        name: String,
        /// The strokes.
        known: String,
    },
    /// No reachable movement was drawn in many attempts (a bug in the models).
    #[error("no reachable {class} movement in {tries} attempts")]
    Unreachable {
        /// The class.
        class: MovementClass,
        /// Attempts made.
        tries: usize,
    },
    /// The via-point system was singular (cannot happen for a via time in (0, 1)).
    #[error("minimum-jerk via-point system is singular")]
    Singular,
    /// A model's fixed geometry is inconsistent (a bug).
    #[error("synthetic model is inconsistent: {problem}")]
    Model {
        /// What is wrong.
        problem: String,
    },
}

/// A generated set: noisy demos, their noise-free truth, their constraints.
#[derive(Debug, Clone, PartialEq)]
pub struct SynthSet {
    /// The options that made it.
    pub options: SynthOptions,
    /// The demos with tracker noise, ids `synthetic-<class>-<k>`.
    pub demos: Vec<ChainDemo>,
    /// The same demos without noise (same ids, times and joints).
    pub truth: Vec<ChainDemo>,
    /// The constraints of each demo (see the [module documentation](self)).
    pub constraints: ConstraintTable,
    /// The links of the chain (arm) or tree (hand), over the demos' joints.
    pub links: Links,
    /// True for the 2D grasp set (align it about z only).
    pub planar: bool,
    /// Unit of the positions: `m` or `px`.
    pub unit: &'static str,
}

impl SynthSet {
    /// Lines that label the set as synthetic, for the top of its files.
    pub fn comments(&self) -> Vec<String> {
        let o = &self.options;
        vec![
            "SYNTHETIC DATA: generated by mimic-learner (synth module), not recorded from a person.".to_owned(),
            format!(
                "class {}, {} demos, seed {}, tracker noise {} deg, {} frames/s, positions in {}",
                o.class,
                o.count,
                o.seed,
                o.noise_deg,
                o.fps.unwrap_or(default_fps(o.class)),
                self.unit
            ),
            format!("model: {}", model_summary(o.class)),
        ]
    }
}

fn default_fps(class: MovementClass) -> f64 {
    match class {
        MovementClass::Grasp => 8.5,
        _ => 8.0,
    }
}

fn model_summary(class: MovementClass) -> &'static str {
    match class {
        MovementClass::Free => {
            "right arm shoulder-elbow-wrist, minimum-jerk wrist path (Flash & Hogan 1985) with a slight bow, \
             one start, ends in front of the body"
        }
        MovementClass::Obstacle => {
            "right arm, minimum-jerk wrist path through a via point backing away from an obstacle at p = B/A"
        }
        MovementClass::Grasp => {
            "2D hand, wrist + 4 thumb + 4 index markers, minimum-jerk reach, grip aperture peaking at \
             0.8 x size + 35 px at 70 % of the reach"
        }
    }
}

impl SynthOptions {
    /// Checks the ranges documented on the fields.
    pub fn validate(&self) -> Result<(), SynthError> {
        if !(1..=100_000).contains(&self.count) {
            return Err(SynthError::BadOption {
                field: "count",
                value: self.count as f64,
                allowed: "1..=100000",
            });
        }
        if !(self.noise_deg >= 0.0 && self.noise_deg <= 45.0) {
            return Err(SynthError::BadOption {
                field: "noise_deg",
                value: self.noise_deg,
                allowed: "[0, 45] deg",
            });
        }
        if let Some(fps) = self.fps
            && !(fps > 0.0 && fps <= 1000.0)
        {
            return Err(SynthError::BadOption {
                field: "fps",
                value: fps,
                allowed: "(0, 1000]",
            });
        }
        Ok(())
    }
}

/// A standard normal sample (Box–Muller). Public for the transfer learner's
/// searches (`mimic-learner`), which draw their perturbations with it.
pub fn gauss(rng: &mut ChaCha8Rng) -> f64 {
    let u1 = 1.0 - rng.random::<f64>();
    let u2 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Generates the set `opts` describes.
pub fn generate(opts: &SynthOptions) -> Result<SynthSet, SynthError> {
    opts.validate()?;
    let fps = opts.fps.unwrap_or(default_fps(opts.class));
    let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
    let mut noise = ChaCha8Rng::seed_from_u64(opts.seed);
    noise.set_stream(1);
    let (joints, links, planar, unit, names): (Vec<&str>, Links, bool, &'static str, Vec<&str>) =
        match opts.class {
            MovementClass::Free => (
                arm::JOINTS.to_vec(),
                arm::links()?,
                false,
                "m",
                vec!["start_x", "start_y", "start_z", "end_x", "end_y", "end_z"],
            ),
            MovementClass::Obstacle => (arm::JOINTS.to_vec(), arm::links()?, false, "m", vec!["p"]),
            MovementClass::Grasp => (
                grasp::JOINTS.to_vec(),
                grasp::links()?,
                true,
                "px",
                vec!["object_size_px", "object_orientation_deg"],
            ),
        };
    let mut truth = Vec::with_capacity(opts.count);
    let mut values = Vec::with_capacity(opts.count);
    let mut ids = Vec::with_capacity(opts.count);
    let width = opts.count.to_string().len().max(3);
    for k in 0..opts.count {
        let (t, frames, constraint) = match opts.class {
            MovementClass::Free => arm::free(&mut rng, fps)?,
            MovementClass::Obstacle => arm::obstacle(&mut rng, fps)?,
            MovementClass::Grasp => grasp::grasp(&mut rng, fps)?,
        };
        let id = format!("synthetic-{}-{k:0width$}", opts.class);
        truth.push(ChainDemo {
            id: id.clone(),
            joints: joints.iter().map(|j| (*j).to_owned()).collect(),
            t,
            frames,
        });
        values.push(constraint);
        ids.push(id);
    }
    let sigma = opts.noise_deg.to_radians();
    let demos = truth
        .iter()
        .map(|d| add_direction_noise(d, &links, sigma, planar, &mut noise))
        .collect();
    Ok(SynthSet {
        options: *opts,
        demos,
        truth,
        constraints: ConstraintTable {
            names: names.iter().map(|n| (*n).to_owned()).collect(),
            ids,
            values,
            source: format!("synthetic {} set (seed {})", opts.class, opts.seed),
        },
        links,
        planar,
        unit,
    })
}

/// `demo` with every link direction of every frame perturbed by tracker noise of
/// σ = `sigma` radians (see the [module documentation](self)); positions are
/// rebuilt from the base joint with each frame's true link lengths; σ = 0 gives
/// `demo` unchanged. Joints must be as `links` describes.
pub fn add_direction_noise(
    demo: &ChainDemo,
    links: &Links,
    sigma: f64,
    planar: bool,
    rng: &mut ChaCha8Rng,
) -> ChainDemo {
    if sigma == 0.0 {
        return demo.clone();
    }
    let frames = demo
        .frames
        .iter()
        .map(|f| {
            let mut out = f.clone();
            for &(parent, child) in links.pairs() {
                let (Some(p), Some(c)) = (f.get(parent), f.get(child)) else {
                    continue;
                };
                let d = c - p;
                let len = d.norm();
                if len == 0.0 {
                    continue;
                }
                let u = d / len;
                let noisy = if planar {
                    let a = sigma * gauss(rng);
                    Vector3::new(
                        u.x * a.cos() - u.y * a.sin(),
                        u.x * a.sin() + u.y * a.cos(),
                        u.z,
                    )
                } else {
                    let helper = if u.z.abs() < 0.9 {
                        Vector3::z()
                    } else {
                        Vector3::x()
                    };
                    let e1 = helper.cross(&u).normalize();
                    let e2 = u.cross(&e1);
                    let offset =
                        (e1 * gauss(rng) + e2 * gauss(rng)) * (sigma / std::f64::consts::SQRT_2);
                    let angle = offset.norm();
                    if angle > 0.0 {
                        u * angle.cos() + offset * (angle.sin() / angle)
                    } else {
                        u
                    }
                };
                out[child] = out[parent] + noisy * len;
            }
            out
        })
        .collect();
    ChainDemo {
        frames,
        ..demo.clone()
    }
}

/// Frame times from 0 while the movement of `duration` s lasts (the last frame
/// at or after its end), at `fps`.
fn frame_times(duration: f64, fps: f64) -> Vec<f64> {
    let n = (duration * fps).ceil() as usize;
    (0..=n.max(2)).map(|i| i as f64 / fps).collect()
}

#[cfg(test)]
mod tests;

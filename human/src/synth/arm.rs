//! The synthetic right arm: free reaches and obstacle avoidance (models in the
//! [module documentation](super)).

use super::minjerk::ViaPath;
use super::{MAX_TRIES, MovementClass, SynthError, frame_times, gauss};
use crate::human::Links;
use nalgebra::Vector3;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// Joint names, base first.
pub(super) const JOINTS: [&str; 3] = ["shoulder", "elbow", "wrist"];
/// Upper arm length, m.
const UPPER: f64 = 0.30;
/// Forearm length, m.
const FORE: f64 = 0.28;

/// Frame times and frames (`frames[i][j]`: joint `j`).
type Frames = (Vec<f64>, Vec<Vec<Vector3<f64>>>);

/// One generated movement: times, frames, constraints.
pub(super) type Movement = (Vec<f64>, Vec<Vec<Vector3<f64>>>, Vec<f64>);

pub(super) fn links() -> Result<Links, SynthError> {
    Links::chain(3).map_err(|e| SynthError::Model {
        problem: e.to_string(),
    })
}

/// The elbow for wrist position `wrist` (shoulder at the origin) at swivel
/// `swivel` radians from straight down, outward (−y) positive; `None` when the
/// wrist is out of reach.
fn elbow(wrist: &Vector3<f64>, swivel: f64) -> Option<Vector3<f64>> {
    let d = wrist.norm();
    if !(d < (UPPER + FORE) * 0.999 && d > (UPPER - FORE).abs() * 1.001) {
        return None;
    }
    let axis = wrist / d;
    let a = (UPPER * UPPER - FORE * FORE + d * d) / (2.0 * d);
    let r = (UPPER * UPPER - a * a).max(0.0).sqrt();
    let down = -Vector3::z();
    let u = down - axis * down.dot(&axis);
    if u.norm() < 1e-6 {
        return None;
    }
    let u = u.normalize();
    let v = axis.cross(&u);
    Some(axis * a + (u * swivel.cos() - v * swivel.sin()) * r)
}

/// The natural swivel for a wrist position: the elbow rises with the hand.
fn natural_swivel(wrist: &Vector3<f64>) -> f64 {
    (25.0 + 30.0 * (wrist.z + 0.35) / 0.45).to_radians()
}

/// Frames of the arm whose wrist follows `path` over `duration` s at `fps`, with
/// swivel `swivel(τ, wrist)`; `None` if any frame is out of reach.
fn frames(
    path: &ViaPath,
    duration: f64,
    fps: f64,
    swivel: impl Fn(f64, &Vector3<f64>) -> f64,
) -> Option<Frames> {
    let t = frame_times(duration, fps);
    let frames = t
        .iter()
        .map(|&ti| {
            let tau = (ti / duration).min(1.0);
            let w = path.at(tau);
            elbow(&w, swivel(tau, &w)).map(|e| vec![Vector3::zeros(), e, w])
        })
        .collect::<Option<Vec<_>>>()?;
    Some((t, frames))
}

fn jitter(rng: &mut ChaCha8Rng, sigma: f64) -> Vector3<f64> {
    Vector3::new(gauss(rng), gauss(rng), gauss(rng)) * sigma
}

/// Unit vector of `v` without its component along unit `d`.
fn across(v: Vector3<f64>, d: &Vector3<f64>) -> Vector3<f64> {
    (v - d * v.dot(d)).normalize()
}

/// One free reach.
pub(super) fn free(rng: &mut ChaCha8Rng, fps: f64) -> Result<Movement, SynthError> {
    for _ in 0..MAX_TRIES {
        let start = Vector3::new(0.30, -0.15, -0.35) + jitter(rng, 0.01);
        let end = Vector3::new(
            rng.random_range(0.25..0.50),
            rng.random_range(-0.35..0.15),
            rng.random_range(-0.30..0.10),
        );
        let dist = (end - start).norm();
        if end.norm() > 0.55 || dist < 0.12 {
            continue;
        }
        let d = (end - start) / dist;
        let up = across(Vector3::z(), &d);
        let side = d.cross(&up);
        let bow = (0.05 + 0.02 * gauss(rng)) * dist;
        let lateral = 0.02 * gauss(rng) * dist;
        let via = (start + end) * 0.5 + up * bow + side * lateral;
        let path = ViaPath::optimal(start, via, end)?;
        let offset = 5.0_f64.to_radians() * gauss(rng);
        let duration = (0.9 + 0.8 * dist) * (1.0 + 0.05 * gauss(rng));
        if let Some((t, f)) = frames(&path, duration, fps, |_, w| natural_swivel(w) + offset) {
            let c = vec![start.x, start.y, start.z, end.x, end.y, end.z];
            return Ok((t, f, c));
        }
    }
    Err(SynthError::Unreachable {
        class: MovementClass::Free,
        tries: MAX_TRIES,
    })
}

/// One reach past an obstacle.
pub(super) fn obstacle(rng: &mut ChaCha8Rng, fps: f64) -> Result<Movement, SynthError> {
    for _ in 0..MAX_TRIES {
        let start = Vector3::new(0.30, 0.10, -0.30) + jitter(rng, 0.01);
        let end = Vector3::new(0.30, -0.30, -0.30) + jitter(rng, 0.01);
        let p = rng.random_range(0.2..0.8);
        let a = (end - start).norm();
        let d = (end - start) / a;
        let obstacle = start + (end - start) * p;
        let away = across(Vector3::new(-0.5, 0.0, 1.0), &d);
        let clearance = 0.12 + 0.01 * gauss(rng);
        let via = obstacle + away * clearance;
        let path = ViaPath::optimal(start, via, end)?;
        let offset = 5.0_f64.to_radians() * gauss(rng);
        let dip = 12.0_f64.to_radians() * clearance / 0.12;
        let duration = (1.2 + 0.8 * a) * (1.0 + 0.05 * gauss(rng));
        let swivel = |tau: f64, w: &Vector3<f64>| {
            natural_swivel(w) + offset - dip * (std::f64::consts::PI * tau).sin()
        };
        if let Some((t, f)) = frames(&path, duration, fps, swivel) {
            return Ok((t, f, vec![p]));
        }
    }
    Err(SynthError::Unreachable {
        class: MovementClass::Obstacle,
        tries: MAX_TRIES,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn elbow_keeps_link_lengths() {
        let w = Vector3::new(0.3, -0.1, -0.3);
        for s in [0.0, 0.4, 1.0] {
            let e = elbow(&w, s).unwrap();
            assert!((e.norm() - UPPER).abs() < 1e-12 && ((w - e).norm() - FORE).abs() < 1e-12);
        }
        // Swivel 0 is the lowest elbow, positive swivel goes outward (−y).
        let (low, out) = (elbow(&w, 0.0).unwrap(), elbow(&w, 0.5).unwrap());
        assert!(low.z < out.z && out.y < low.y);
        assert!(elbow(&Vector3::new(0.7, 0.0, 0.0), 0.0).is_none());
    }
}

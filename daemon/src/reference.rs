//! The reference path of a waypoint goal: a cubic Hermite (Catmull-Rom) curve
//! through the start point and the waypoints, timed uniformly over the goal's
//! duration, at rest at both ends.
//!
//! Waypoint `i` (0-based) of `n` is passed at `(i + 1) / n * duration`; tangents
//! are central differences of the neighbouring points, zero at the start and at
//! the last waypoint. The curve passes exactly through every waypoint; between
//! them it is C1 and may overshoot slightly on sharp turns (the daemon's
//! generator clamps to the joint ranges, and plane goals are checked for reach
//! at the waypoints and half-way between them before they are accepted).

use mimic_shm_types::{Joints, MAX_WAYPOINTS};

/// A reference path in up to six dimensions, preallocated for
/// [`MAX_WAYPOINTS`] waypoints plus the start.
#[derive(Debug, Clone)]
pub struct ReferencePath {
    points: [Joints; MAX_WAYPOINTS + 1],
    /// Number of points including the start.
    len: usize,
    /// Time between points, seconds.
    step: f64,
    duration: f64,
}

impl Default for ReferencePath {
    fn default() -> Self {
        ReferencePath {
            points: [[0.0; 6]; MAX_WAYPOINTS + 1],
            len: 1,
            step: 1.0,
            duration: 0.0,
        }
    }
}

impl ReferencePath {
    /// Loads `start` followed by `waypoints` (at most [`MAX_WAYPOINTS`]; extra
    /// ones are ignored) over `duration` seconds. Allocation-free.
    pub fn load(&mut self, start: &Joints, waypoints: &[Joints], duration: f64) {
        let n = waypoints.len().min(MAX_WAYPOINTS);
        self.points[0] = *start;
        self.points[1..=n].copy_from_slice(&waypoints[..n]);
        self.len = n + 1;
        self.duration = duration;
        self.step = if n == 0 { 1.0 } else { duration / n as f64 };
    }

    /// Total duration, seconds.
    pub fn duration(&self) -> f64 {
        self.duration
    }

    /// The last point.
    pub fn end(&self) -> &Joints {
        &self.points[self.len - 1]
    }

    /// Number of waypoints (without the start).
    pub fn waypoint_count(&self) -> usize {
        self.len - 1
    }

    /// Waypoint `i` (0-based, without the start).
    pub fn waypoint(&self, i: usize) -> &Joints {
        &self.points[(i + 1).min(self.len - 1)]
    }

    fn tangent(&self, i: usize) -> Joints {
        let mut m = [0.0; 6];
        if i == 0 || i + 1 >= self.len {
            return m;
        }
        let (prev, next) = (&self.points[i - 1], &self.points[i + 1]);
        for (k, m) in m.iter_mut().enumerate() {
            *m = (next[k] - prev[k]) / (2.0 * self.step);
        }
        m
    }

    /// Position and velocity at time `t` (clamped to `[0, duration]`).
    pub fn sample(&self, t: f64) -> (Joints, Joints) {
        if self.len < 2 || t >= self.duration {
            return (*self.end(), [0.0; 6]);
        }
        let t = t.max(0.0);
        let seg = ((t / self.step) as usize).min(self.len - 2);
        let s = (t - seg as f64 * self.step) / self.step;
        let (p0, p1) = (&self.points[seg], &self.points[seg + 1]);
        let (m0, m1) = (self.tangent(seg), self.tangent(seg + 1));
        let (s2, s3) = (s * s, s * s * s);
        let (h00, h10, h01, h11) = (
            2.0 * s3 - 3.0 * s2 + 1.0,
            s3 - 2.0 * s2 + s,
            -2.0 * s3 + 3.0 * s2,
            s3 - s2,
        );
        let (d00, d10, d01, d11) = (
            6.0 * s2 - 6.0 * s,
            3.0 * s2 - 4.0 * s + 1.0,
            -6.0 * s2 + 6.0 * s,
            3.0 * s2 - 2.0 * s,
        );
        let h = self.step;
        let mut p = [0.0; 6];
        let mut v = [0.0; 6];
        for k in 0..6 {
            p[k] = h00 * p0[k] + h10 * h * m0[k] + h01 * p1[k] + h11 * h * m1[k];
            v[k] = (d00 * p0[k] + d01 * p1[k]) / h + d10 * m0[k] + d11 * m1[k];
        }
        (p, v)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn path(points: &[[f64; 2]], duration: f64) -> ReferencePath {
        let mut r = ReferencePath::default();
        let wp: Vec<Joints> = points[1..]
            .iter()
            .map(|p| [p[0], p[1], 0.0, 0.0, 0.0, 0.0])
            .collect();
        r.load(
            &[points[0][0], points[0][1], 0.0, 0.0, 0.0, 0.0],
            &wp,
            duration,
        );
        r
    }

    #[test]
    fn passes_every_waypoint_at_its_time_and_rests_at_the_ends() {
        let pts = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.0, 0.0]];
        let r = path(&pts, 4.0);
        for (i, p) in pts.iter().enumerate() {
            let (q, _) = r.sample(i as f64);
            assert!(
                (q[0] - p[0]).abs() < 1e-12 && (q[1] - p[1]).abs() < 1e-12,
                "{i}: {q:?}"
            );
        }
        assert_eq!(r.sample(0.0).1, [0.0; 6]);
        assert_eq!(r.sample(4.0), ([0.0; 6], [0.0; 6]));
        assert_eq!(r.sample(99.0).0, [0.0; 6]);
    }

    #[test]
    fn velocity_is_the_derivative_of_position() {
        let r = path(&[[0.0, 0.0], [0.3, 0.1], [0.2, 0.5], [0.9, 0.4]], 3.0);
        let h = 1e-6;
        for i in 1..300 {
            let t = i as f64 * 0.01;
            let (p0, v) = r.sample(t - h);
            let (p1, _) = r.sample(t + h);
            let (_, v_mid) = r.sample(t);
            for k in 0..2 {
                let fd = (p1[k] - p0[k]) / (2.0 * h);
                assert!(
                    (fd - v_mid[k]).abs() < 1e-5,
                    "t={t} k={k}: {fd} vs {}",
                    v_mid[k]
                );
            }
            let _ = v;
        }
    }

    #[test]
    fn a_single_waypoint_is_a_rest_to_rest_move() {
        let r = path(&[[0.0, 0.0], [1.0, 2.0]], 2.0);
        let (p, v) = r.sample(1.0);
        assert!((p[0] - 0.5).abs() < 1e-12 && (p[1] - 1.0).abs() < 1e-12);
        assert!(v[0] > 0.0 && v[1] > 0.0);
    }
}

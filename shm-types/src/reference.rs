//! The reference path of a waypoint goal: the clamped cubic spline through the
//! start point and the waypoints, timed uniformly over the goal's duration, at
//! rest at both ends.
//!
//! Waypoint `i` (0-based) of `n` is passed at `(i + 1) / n * duration`. The
//! spline is C2: its acceleration is continuous, so a jerk-limited tracker can
//! follow it closely (a C1 curve such as Catmull-Rom has an acceleration step at
//! every waypoint, which a tracker with jerk limit `j` can only follow after
//! `Δa / j` seconds, with millimetres of error on the way). Its velocities are
//! found once per goal by the Thomas algorithm on the tridiagonal system
//! `m[i-1] + 4 m[i] + m[i+1] = 3 (p[i+1] - p[i-1]) / h`, `m[0] = m[n] = 0`.
//! The curve passes exactly through every waypoint; between them it may
//! overshoot slightly on sharp turns (the generator keeps to the joint ranges,
//! and plane goals are checked for reach at the waypoints and half-way between
//! them before they are accepted).
//!
//! A clamped spline starts and ends at rest but with a non-zero acceleration,
//! which no jerk-limited arm can follow from rest. So the spline is run on a
//! time warp `u = σ(t)` whose rate `σ'` rises from 0 to 1 over a blend of
//! [`blend`](ReferencePath::blend) seconds (a quarter of the duration, at most
//! [`MAX_BLEND_S`]) and falls back to 0 over the same time at the end: the
//! reference starts and ends with zero velocity, acceleration and jerk, and
//! the goal takes one blend longer than its duration (waypoint `i` is passed
//! half a blend later than `(i + 1) / n * duration`).

use crate::{Joints, MAX_WAYPOINTS};

/// Longest blend in and out of a goal, seconds.
pub const MAX_BLEND_S: f64 = 0.25;

/// A reference path in up to six dimensions, preallocated for
/// [`MAX_WAYPOINTS`] waypoints plus the start.
#[derive(Debug, Clone)]
pub struct ReferencePath {
    points: [Joints; MAX_WAYPOINTS + 1],
    /// Velocity at each point (the spline's tangents).
    tangents: [Joints; MAX_WAYPOINTS + 1],
    /// Scratch for the Thomas algorithm.
    scratch: [f64; MAX_WAYPOINTS + 1],
    /// Number of points including the start.
    len: usize,
    /// Spline time between points, seconds.
    step: f64,
    /// Spline duration, seconds (the goal's duration).
    spline_duration: f64,
    /// Blend in and out, seconds.
    blend: f64,
}

impl Default for ReferencePath {
    fn default() -> Self {
        ReferencePath {
            points: [[0.0; 6]; MAX_WAYPOINTS + 1],
            tangents: [[0.0; 6]; MAX_WAYPOINTS + 1],
            scratch: [0.0; MAX_WAYPOINTS + 1],
            len: 1,
            step: 1.0,
            spline_duration: 0.0,
            blend: 0.0,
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
        self.spline_duration = duration;
        self.blend = (duration / 4.0).min(MAX_BLEND_S);
        self.step = if n == 0 { 1.0 } else { duration / n as f64 };
        self.solve_tangents();
    }

    /// Slows the whole reference down by `factor` (> 1): velocities scale by
    /// `1/factor`, accelerations by `1/factor²`, jerks by `1/factor³`.
    pub fn stretch(&mut self, factor: f64) {
        self.step *= factor;
        self.spline_duration *= factor;
        self.blend *= factor;
        for m in self.tangents[..self.len].iter_mut() {
            for x in m.iter_mut() {
                *x /= factor;
            }
        }
    }

    /// The blend in (and out), seconds.
    pub fn blend(&self) -> f64 {
        self.blend
    }

    /// Spline time between waypoints, seconds.
    pub fn step(&self) -> f64 {
        self.step
    }

    /// Clamped-spline velocities: forward sweep, then back substitution.
    #[allow(clippy::needless_range_loop)] // three arrays indexed together
    fn solve_tangents(&mut self) {
        let last = self.len - 1;
        self.tangents[..=last].fill([0.0; 6]);
        if last < 2 {
            return;
        }
        let h = self.step;
        // Unknowns m[1..last-1]; m[0] = m[last] = 0 move to the right side as 0.
        for k in 0..6 {
            let c = &mut self.scratch;
            let mut prev_c = 0.0;
            let mut prev_d = 0.0;
            for i in 1..last {
                let rhs = 3.0 * (self.points[i + 1][k] - self.points[i - 1][k]) / h;
                let denom = 4.0 - prev_c;
                c[i] = 1.0 / denom;
                let d = (rhs - prev_d) / denom;
                self.tangents[i][k] = d;
                prev_c = c[i];
                prev_d = d;
            }
            for i in (1..last - 1).rev() {
                self.tangents[i][k] -= c[i] * self.tangents[i + 1][k];
            }
        }
    }

    /// Total duration including the blends, seconds.
    pub fn duration(&self) -> f64 {
        self.spline_duration + self.blend
    }

    /// Spline time at goal time `t` (waypoint `i` is at `(i + 1) * step`).
    pub fn spline_time(&self, t: f64) -> f64 {
        self.warp(t).0
    }

    /// The warp: spline time, its rate and the rate's derivative at time `t`.
    fn warp(&self, t: f64) -> (f64, f64, f64) {
        let (b, total) = (self.blend, self.duration());
        // ∫ smoothstep = x³ - x⁴/2; smoothstep = 3x² - 2x³; its slope 6x - 6x².
        let ramp = |x: f64| {
            (
                x * x * x - 0.5 * x * x * x * x,
                x * x * (3.0 - 2.0 * x),
                6.0 * x * (1.0 - x),
            )
        };
        if t <= 0.0 {
            (0.0, 0.0, 0.0)
        } else if t < b {
            let (u, w, dw) = ramp(t / b);
            (b * u, w, dw / b)
        } else if t <= total - b {
            (t - 0.5 * b, 1.0, 0.0)
        } else if t < total {
            let (u, w, dw) = ramp((total - t) / b);
            (self.spline_duration - b * u, w, -dw / b)
        } else {
            (self.spline_duration, 0.0, 0.0)
        }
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

    /// Position, velocity and acceleration of the reference at time `t`
    /// since the goal started (clamped to `[0, duration]`).
    pub fn sample(&self, t: f64) -> (Joints, Joints, Joints) {
        let (u, w, dw) = self.warp(t);
        let (p, dp, ddp) = self.sample_spline(u);
        let mut v = [0.0; 6];
        let mut a = [0.0; 6];
        for k in 0..6 {
            v[k] = dp[k] * w;
            a[k] = ddp[k] * w * w + dp[k] * dw;
        }
        (p, v, a)
    }

    /// Position and its first two derivatives on the spline itself, at spline
    /// time `u` (clamped to `[0, duration of the goal]`); waypoint `i` is at
    /// `u = (i + 1) * step`.
    pub fn sample_spline(&self, u: f64) -> (Joints, Joints, Joints) {
        let t = u;
        if self.len < 2 || t >= self.spline_duration {
            return (*self.end(), [0.0; 6], [0.0; 6]);
        }
        let t = t.max(0.0);
        let seg = ((t / self.step) as usize).min(self.len - 2);
        let s = (t - seg as f64 * self.step) / self.step;
        let (p0, p1) = (&self.points[seg], &self.points[seg + 1]);
        let (m0, m1) = (&self.tangents[seg], &self.tangents[seg + 1]);
        let (s2, s3) = (s * s, s * s * s);
        let h = self.step;
        let mut p = [0.0; 6];
        let mut v = [0.0; 6];
        let mut a = [0.0; 6];
        for k in 0..6 {
            // Hermite basis and its first two derivatives in s.
            p[k] = (2.0 * s3 - 3.0 * s2 + 1.0) * p0[k]
                + (s3 - 2.0 * s2 + s) * h * m0[k]
                + (-2.0 * s3 + 3.0 * s2) * p1[k]
                + (s3 - s2) * h * m1[k];
            v[k] = (6.0 * s2 - 6.0 * s) * (p0[k] - p1[k]) / h
                + (3.0 * s2 - 4.0 * s + 1.0) * m0[k]
                + (3.0 * s2 - 2.0 * s) * m1[k];
            a[k] = ((12.0 * s - 6.0) * (p0[k] - p1[k]) / h
                + (6.0 * s - 4.0) * m0[k]
                + (6.0 * s - 2.0) * m1[k])
                / h;
        }
        (p, v, a)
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
        assert_eq!(r.blend(), 0.25);
        assert_eq!(r.duration(), 4.25);
        for (i, p) in pts.iter().enumerate() {
            // On the spline at u = i; in goal time half a blend later.
            let (q, _, _) = r.sample_spline(i as f64);
            assert!(
                (q[0] - p[0]).abs() < 1e-12 && (q[1] - p[1]).abs() < 1e-12,
                "{i}: {q:?}"
            );
            if (1..4).contains(&i) {
                let (q, _, _) = r.sample(i as f64 + 0.125);
                assert!(
                    (q[0] - p[0]).abs() < 1e-12 && (q[1] - p[1]).abs() < 1e-12,
                    "{i}: {q:?}"
                );
            }
        }
        // At rest with zero acceleration at both ends.
        assert_eq!(r.sample(0.0), ([0.0; 6], [0.0; 6], [0.0; 6]));
        assert_eq!(r.sample(4.25), ([0.0; 6], [0.0; 6], [0.0; 6]));
        assert_eq!(r.sample(99.0).0, [0.0; 6]);
    }

    #[test]
    fn velocity_and_acceleration_are_the_derivatives_of_position() {
        let r = path(
            &[[0.0, 0.0], [0.3, 0.1], [0.2, 0.5], [0.9, 0.4], [0.5, 0.5]],
            4.0,
        );
        let h = 1e-5;
        for i in 1..400 {
            let t = i as f64 * 0.01;
            let (p0, v0, _) = r.sample(t - h);
            let (p1, v1, _) = r.sample(t + h);
            let (_, v, a) = r.sample(t);
            for k in 0..2 {
                let fd = (p1[k] - p0[k]) / (2.0 * h);
                assert!((fd - v[k]).abs() < 1e-6, "t={t} k={k}: {fd} vs {}", v[k]);
                let fda = (v1[k] - v0[k]) / (2.0 * h);
                assert!((fda - a[k]).abs() < 1e-4, "t={t} k={k}: {fda} vs {}", a[k]);
            }
        }
    }

    #[test]
    fn acceleration_is_continuous_at_the_waypoints() {
        let pts = [
            [0.0, 0.0],
            [1.0, 0.0],
            [1.0, 1.0],
            [0.0, 1.0],
            [0.0, 0.0],
            [0.5, 0.2],
        ];
        let r = path(&pts, 5.0);
        for i in 1..5 {
            let t = i as f64 + 0.125;
            let (_, _, before) = r.sample(t - 1e-9);
            let (_, _, after) = r.sample(t + 1e-9);
            for k in 0..2 {
                assert!(
                    (before[k] - after[k]).abs() < 1e-6,
                    "waypoint {i}: {before:?} vs {after:?}"
                );
            }
        }
    }

    #[test]
    fn a_single_waypoint_is_a_rest_to_rest_move() {
        let r = path(&[[0.0, 0.0], [1.0, 2.0]], 2.0);
        let (p, v, _) = r.sample(r.duration() / 2.0);
        assert!((p[0] - 0.5).abs() < 1e-12 && (p[1] - 1.0).abs() < 1e-12);
        assert!(v[0] > 0.0 && v[1] > 0.0);
    }

    #[test]
    fn the_blends_start_and_end_with_zero_acceleration_and_finite_jerk() {
        let r = path(&[[0.0, 0.0], [0.3, 0.1], [0.2, 0.5]], 1.0);
        let (_, v, a) = r.sample(1e-9);
        assert!(v[0].abs() < 1e-12 && a[0].abs() < 1e-6, "{v:?} {a:?}");
        let mut worst: f64 = 0.0;
        let h = 1e-4;
        let mut t = h;
        while t < r.duration() {
            let (_, _, a0) = r.sample(t - h);
            let (_, _, a1) = r.sample(t);
            worst = worst.max(((a1[0] - a0[0]) / h).abs());
            t += h;
        }
        assert!(worst.is_finite() && worst < 1e3, "jerk {worst}");
    }

    #[test]
    fn stretching_scales_the_derivatives() {
        let mut r = path(&[[0.0, 0.0], [0.3, 0.1], [0.2, 0.5]], 1.0);
        let (p, v, a) = r.sample(0.4);
        r.stretch(2.0);
        assert_eq!(r.duration(), 2.5);
        let (q, w, b) = r.sample(0.8);
        for k in 0..2 {
            assert!((p[k] - q[k]).abs() < 1e-12);
            assert!((v[k] - 2.0 * w[k]).abs() < 1e-12);
            assert!((a[k] - 4.0 * b[k]).abs() < 1e-12);
        }
    }
}

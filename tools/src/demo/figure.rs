//! The figure the demo draws: a five-pointed star (a pentagram drawn in five
//! strokes), and the plane geometry to compare a path with it.

use std::f64::consts::TAU;

/// A plane point, metres, robot base frame.
pub type Xy = [f64; 2];

/// A pentagram in the end-effector plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Star {
    /// Centre, metres.
    pub center: Xy,
    /// Distance of the tips from the centre, metres.
    pub radius: f64,
    /// Waypoints per stroke.
    pub points_per_stroke: usize,
}

impl Star {
    /// The demo's star: centred at (0.645, 0), tips 0.15 m out, the first tip
    /// pointing away from the robot (+x). It spans x 0.524..0.795 and y
    /// −0.143..0.143, well inside the reach of the RX90 with the tool down
    /// (0.896 m).
    pub const DEMO: Star = Star {
        center: [0.645, 0.0],
        radius: 0.15,
        points_per_stroke: 20,
    };

    /// Tip `k` (0..5), counter-clockwise from +x seen from above.
    pub fn tip(&self, k: usize) -> Xy {
        let a = TAU * (k % 5) as f64 / 5.0;
        [
            self.center[0] + self.radius * a.cos(),
            self.center[1] + self.radius * a.sin(),
        ]
    }

    /// The corners in drawing order, first tip repeated at the end: each
    /// stroke skips one tip (0, 2, 4, 1, 3, 0).
    pub fn outline(&self) -> Vec<Xy> {
        [0, 2, 4, 1, 3, 0].iter().map(|&k| self.tip(k)).collect()
    }

    /// Where the drawing starts (and ends): tip 0.
    pub fn start(&self) -> Xy {
        self.tip(0)
    }

    /// The waypoints sent to the daemon: along each stroke, spaced so that
    /// the pen slows into every corner and speeds up in the middle of a stroke
    /// (smoothstep spacing at equal times), ending exactly on each corner.
    /// Deterministic; the start point itself is not included.
    pub fn waypoints(&self) -> Vec<Xy> {
        let corners = self.outline();
        let m = self.points_per_stroke.max(1);
        let mut out = Vec::with_capacity(m * (corners.len() - 1));
        for pair in corners.windows(2) {
            let (a, b) = (pair[0], pair[1]);
            for j in 1..=m {
                let t = j as f64 / m as f64;
                let s = t * t * (3.0 - 2.0 * t);
                out.push([a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1])]);
            }
        }
        out
    }
}

/// Distance from `p` to the segment `a`-`b`.
pub fn segment_distance(p: Xy, a: Xy, b: Xy) -> f64 {
    let d = [b[0] - a[0], b[1] - a[1]];
    let len2 = d[0] * d[0] + d[1] * d[1];
    let t = if len2 > 0.0 {
        (((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1]) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    distance(p, [a[0] + t * d[0], a[1] + t * d[1]])
}

/// Distance from `p` to the polyline through `points`.
pub fn polyline_distance(p: Xy, points: &[Xy]) -> f64 {
    match points {
        [] => f64::INFINITY,
        [only] => distance(p, *only),
        _ => points
            .windows(2)
            .map(|w| segment_distance(p, w[0], w[1]))
            .fold(f64::INFINITY, f64::min),
    }
}

/// Length of the polyline through `points`.
pub fn polyline_length(points: &[Xy]) -> f64 {
    points.windows(2).map(|w| distance(w[0], w[1])).sum()
}

/// Euclidean distance.
pub fn distance(a: Xy, b: Xy) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_star_fits_the_workspace_and_closes() {
        let s = Star::DEMO;
        let w = s.waypoints();
        assert_eq!(w.len(), 100);
        assert_eq!(w[w.len() - 1], s.start());
        for p in &w {
            assert!((0.50..=0.80).contains(&p[0]), "{p:?}");
            assert!((-0.25..=0.25).contains(&p[1]), "{p:?}");
            assert!(p[0].hypot(p[1]) < 0.85);
        }
        // Every waypoint lies on the outline, and every corner is a waypoint.
        let outline = s.outline();
        for p in &w {
            assert!(polyline_distance(*p, &outline) < 1e-12);
        }
        for c in &outline[1..] {
            assert!(w.iter().any(|p| distance(*p, *c) < 1e-12));
        }
        // Five strokes of 2 R sin 72°.
        let stroke = 2.0 * s.radius * (TAU / 5.0).sin();
        assert!((polyline_length(&outline) - 5.0 * stroke).abs() < 1e-12);
    }

    #[test]
    fn distances() {
        assert_eq!(segment_distance([0.0, 1.0], [-1.0, 0.0], [1.0, 0.0]), 1.0);
        assert_eq!(segment_distance([3.0, 0.0], [-1.0, 0.0], [1.0, 0.0]), 2.0);
        assert_eq!(segment_distance([3.0, 4.0], [0.0, 0.0], [0.0, 0.0]), 5.0);
        let square = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]];
        assert!((polyline_distance([0.9, 0.5], &square) - 0.1).abs() < 1e-12);
        assert_eq!(polyline_distance([0.0, 0.0], &[]), f64::INFINITY);
    }
}

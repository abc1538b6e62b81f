//! What the arm did while drawing: measured path against the figure.

use mimic_daemon::reference::ReferencePath;
use mimic_shm_types::{Joints, NUM_JOINTS};

use super::figure::{self, Xy};
use super::trace::Trace;

/// The figures of merit of one traced drawing.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Metrics {
    /// Samples recorded.
    pub samples: usize,
    /// Samples of the goal's window this reader missed.
    pub missed: u64,
    /// Control cycles the goal took.
    pub cycles: u64,
    /// Simulated time the goal took, seconds.
    pub simulated_s: f64,
    /// Wall time the goal took, seconds.
    pub wall_s: f64,
    /// Length of the measured end-effector path, metres (3-D).
    pub path_length_m: f64,
    /// Length of the figure's outline, metres.
    pub outline_length_m: f64,
    /// Largest distance of a measured point from the outline, metres (plane).
    pub max_deviation_m: f64,
    /// Largest distance of the daemon's own reference curve through the
    /// waypoints (`mimic_daemon::reference`, sampled every cycle) from the
    /// outline, metres: what perfect tracking would have drawn.
    pub reference_max_deviation_m: f64,
    /// Mean distance of the measured points from the outline, metres.
    pub mean_deviation_m: f64,
    /// Worst closest approach to a waypoint, metres, and that waypoint (0-based).
    pub worst_waypoint_miss_m: f64,
    /// Index of the waypoint with the worst closest approach.
    pub worst_waypoint: usize,
    /// Distance of the final end-effector position from the last waypoint, metres (plane).
    pub final_error_m: f64,
    /// Largest distance of the end effector from the plane height, metres.
    pub height_error_m: f64,
    /// Peak measured joint speed over its limit.
    pub peak_speed_fraction: f64,
    /// The joint (0-based) of that peak.
    pub peak_speed_joint: usize,
    /// Its speed, rad/s.
    pub peak_speed_rad_s: f64,
    /// Its limit, rad/s.
    pub peak_speed_limit_rad_s: f64,
    /// Peak end-effector speed in the plane, m/s (from consecutive samples).
    pub peak_ee_speed_m_s: f64,
}

impl Metrics {
    /// Measures `trace` against the figure: its `outline` (corners in order,
    /// starting where the arm started) and the `waypoints` it was sent;
    /// `plane_z` is the working-plane height.
    pub fn measure(
        trace: &Trace,
        outline: &[Xy],
        waypoints: &[Xy],
        plane_z: f64,
        commanded_s: f64,
    ) -> Metrics {
        let xy = |s: &mimic_shm_types::StateSample| [s.ee[0], s.ee[1]];
        let mut path_length = 0.0;
        let mut max_dev: f64 = 0.0;
        let mut sum_dev = 0.0;
        let mut height: f64 = 0.0;
        let mut peak = (0.0, 0, 0.0, 0.0);
        let mut peak_ee_speed: f64 = 0.0;
        let mut closest = vec![f64::INFINITY; waypoints.len()];
        let mut prev: Option<&mimic_shm_types::StateSample> = None;
        for s in &trace.samples {
            let p = xy(s);
            let dev = figure::polyline_distance(p, outline);
            max_dev = max_dev.max(dev);
            sum_dev += dev;
            height = height.max((s.ee[2] - plane_z).abs());
            for (c, w) in closest.iter_mut().zip(waypoints) {
                *c = c.min(figure::distance(p, *w));
            }
            for j in 0..NUM_JOINTS {
                let limit = s.limits.vel[j];
                let speed = s.joint_vel[j].abs();
                if limit > 0.0 && speed / limit > peak.0 {
                    peak = (speed / limit, j, speed, limit);
                }
            }
            if let Some(q) = prev {
                let d = [s.ee[0] - q.ee[0], s.ee[1] - q.ee[1], s.ee[2] - q.ee[2]];
                path_length += (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
                if s.cycle == q.cycle + 1 && s.period_s > 0.0 {
                    peak_ee_speed = peak_ee_speed.max(d[0].hypot(d[1]) / s.period_s);
                }
            }
            prev = Some(s);
        }
        let (worst_waypoint, worst_miss) =
            closest
                .iter()
                .copied()
                .enumerate()
                .fold(
                    (0, 0.0),
                    |best, (i, d)| if d > best.1 { (i, d) } else { best },
                );
        let period = trace.samples.first().map_or(0.0, |s| s.period_s);
        let last = waypoints.last().copied().unwrap_or([0.0, 0.0]);
        Metrics {
            samples: trace.samples.len(),
            missed: trace.missed,
            cycles: trace.cycles(),
            simulated_s: trace.cycles() as f64 * period,
            wall_s: trace.wall.as_secs_f64(),
            path_length_m: path_length,
            outline_length_m: figure::polyline_length(outline),
            max_deviation_m: max_dev,
            reference_max_deviation_m: reference_deviation(outline, waypoints, commanded_s, period),
            mean_deviation_m: if trace.samples.is_empty() {
                0.0
            } else {
                sum_dev / trace.samples.len() as f64
            },
            worst_waypoint_miss_m: worst_miss,
            worst_waypoint,
            final_error_m: figure::distance([trace.end.ee[0], trace.end.ee[1]], last),
            height_error_m: height,
            peak_speed_fraction: peak.0,
            peak_speed_joint: peak.1,
            peak_speed_rad_s: peak.2,
            peak_speed_limit_rad_s: peak.3,
            peak_ee_speed_m_s: peak_ee_speed,
        }
    }
}

/// Largest distance from `outline` of the daemon's reference curve from the
/// outline's first point through `waypoints` over `duration_s`, sampled every
/// `period_s`.
fn reference_deviation(outline: &[Xy], waypoints: &[Xy], duration_s: f64, period_s: f64) -> f64 {
    let Some(start) = outline.first() else {
        return 0.0;
    };
    let rows: Vec<Joints> = waypoints
        .iter()
        .map(|p| [p[0], p[1], 0.0, 0.0, 0.0, 0.0])
        .collect();
    let mut path = ReferencePath::default();
    path.load(&[start[0], start[1], 0.0, 0.0, 0.0, 0.0], &rows, duration_s);
    let step = if period_s > 0.0 { period_s } else { 1e-3 };
    let n = (duration_s / step).ceil().clamp(0.0, 1e7) as usize;
    (0..=n)
        .map(|i| {
            let (p, _, _) = path.sample(i as f64 * step);
            figure::polyline_distance([p[0], p[1]], outline)
        })
        .fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;
    use mimic_shm_types::{GoalEvent, StateSample};
    use std::time::Duration;

    fn sample(cycle: u64, x: f64, y: f64) -> StateSample {
        let mut s = StateSample::zeroed();
        s.cycle = cycle;
        s.period_s = 0.001;
        s.ee = [x, y, 0.25];
        s.limits.vel = [2.0; 6];
        s.joint_vel[2] = -1.0;
        s
    }

    #[test]
    fn a_path_along_the_outline_measures_as_such() {
        let outline = [[0.0, 0.0], [0.1, 0.0]];
        let samples: Vec<_> = (0..=10)
            .map(|i| sample(i, 0.01 * i as f64, if i == 5 { 0.002 } else { 0.0 }))
            .collect();
        let end = GoalEvent {
            header: mimic_shm_types::Header::CURRENT,
            kind: 2,
            reason: 0,
            goal_id: 1,
            request_id: 1,
            cycle: 10,
            time_s: 0.01,
            joints: [0.0; 6],
            ee: [0.1, 0.0005, 0.25],
        };
        let trace = Trace {
            goal_id: 1,
            accepted_cycle: 0,
            end,
            samples,
            missed: 0,
            wall: Duration::from_millis(5),
        };
        let m = Metrics::measure(&trace, &outline, &[[0.05, 0.0], [0.1, 0.0]], 0.25, 0.01);
        assert!(m.reference_max_deviation_m < 1e-12);
        assert_eq!(m.samples, 11);
        assert_eq!(m.cycles, 10);
        assert!((m.simulated_s - 0.01).abs() < 1e-12);
        assert!((m.max_deviation_m - 0.002).abs() < 1e-12);
        assert!((m.worst_waypoint_miss_m - 0.002).abs() < 1e-12);
        assert_eq!(m.worst_waypoint, 0);
        assert!((m.final_error_m - 0.0005).abs() < 1e-12);
        assert_eq!(m.peak_speed_joint, 2);
        assert!((m.peak_speed_fraction - 0.5).abs() < 1e-12);
        assert!(m.path_length_m > 0.1 && m.path_length_m < 0.101);
        assert!((m.peak_ee_speed_m_s - 10.0_f64.hypot(2.0)).abs() < 1e-9);
    }
}

//! The reward of eq. 10, `r = a1 f1(u, v) + a2 f2(v, C)`, in image space.
//!
//! - `u`: the human trajectory, `v`: the robot's observed trajectory, both `N`
//!   image points (pixels) equally spaced in time.
//! - `f1`, shape similarity. The paper uses the Hausdorff distance. It ignores
//!   the order of the way points (a path that loops or zig-zags over the human
//!   curve scores well) and so traps a search; it is kept as the reported
//!   figure and in the success test. The search uses, by default, an
//!   order-preserving but timing-free distance: each robot way point against
//!   the human path's point at the same fraction of the path's length, each
//!   term robustly smoothed (`sqrt(d² + s²) - s`, quadratic near zero, linear
//!   far away): [`ShapeMeasure::Shape`]. [`ShapeMeasure::Aligned`] compares way
//!   point `i` with the human's point `i` in time; [`ShapeMeasure::Hausdorff`]
//!   searches on the paper's measure.
//! - `f2`, constraint satisfaction: the distances of the start and the end
//!   point from the constraint's start and end (smoothed at the endpoint
//!   tolerance), and the depth by which the path enters the obstacle circle
//!   (plus a margin, weighted), all in pixels.
//!
//! Both are costs in pixels; the reward is their weighted sum, negated, so
//! 0 is perfect and larger is better. A way point the camera did not see costs
//! [`RewardConfig::unseen_px`].

use crate::perception::FourCornerMap;
use serde::{Deserialize, Serialize};

/// The obstacle as the learner sees it: a circle in the image (§3.2.2).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ImageCircle {
    /// Centre (u, v), pixels.
    pub center: [f64; 2],
    /// Radius, pixels.
    pub radius: f64,
}

/// The obstacle region in the table with the map that places it in the
/// image: the exact test of where the marker must not go. The image circle
/// is only its approximation: under the camera's perspective one pixel spans
/// from about 1 to 6 mm of table, so a circle of the mean mapped radius
/// misplaces the near and far rims of a big region by up to a centimetre
/// (measured on tuning seeds 1-20; the tool then touches the obstacle
/// although the image says clear).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TableKeepOut {
    /// The robot's four-corner map (image → table).
    pub map: FourCornerMap,
    /// Centre, table metres.
    pub center_m: [f64; 2],
    /// Radius, metres (the obstacle's, grown by the tool).
    pub radius_m: f64,
}

impl TableKeepOut {
    /// Clearance of the path through `seen` (image points, in order) from
    /// the region, table metres (negative: inside), `None` when a point does
    /// not map. The path's segments are straight in the table too (the map
    /// is a homography), so the polyline test is exact in the map.
    pub fn clearance_m(&self, seen: &[[f64; 2]]) -> Option<f64> {
        let table: Option<Vec<[f64; 2]>> = seen.iter().map(|&p| self.map.to_table(p)).collect();
        Some(point_polyline_distance(self.center_m, &table?) - self.radius_m)
    }
}

impl ImageTask {
    /// How far the image point `v` is from the obstacle's centre, pixels, as
    /// the clearance test measures it: the circle's radius plus `v`'s
    /// clearance from the region (exact through [`ImageTask::keep_out`] where
    /// `v` maps, else from the circle). `None` without an obstacle.
    pub fn obstacle_distance_px(&self, v: [f64; 2]) -> Option<f64> {
        let c = self.obstacle?;
        let circle = (v[0] - c.center[0]).hypot(v[1] - c.center[1]);
        Some(match self.keep_out {
            Some(k) if k.radius_m > 0.0 => k
                .clearance_m(&[v])
                .map_or(circle, |m| c.radius + m * c.radius / k.radius_m),
            _ => circle,
        })
    }
}

/// One imitation task in image space: what the robot should look like doing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ImageTask {
    /// The human trajectory `u`, `N` points, pixels.
    pub human: Vec<[f64; 2]>,
    /// Where the robot's path must start, pixels.
    pub start: [f64; 2],
    /// Where it must end, pixels.
    pub end: [f64; 2],
    /// The obstacle circle, if any.
    pub obstacle: Option<ImageCircle>,
    /// The same region in the table, for the exact clearance test (`None`:
    /// the circle is used, e.g. for a task given in the image only).
    #[serde(default)]
    pub keep_out: Option<TableKeepOut>,
}

/// Which shape similarity the search optimises.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ShapeMeasure {
    /// Time-aligned mean robust point distance: way point `i` against the
    /// human's point `i`.
    Aligned,
    /// The symmetric Hausdorff distance of the two polylines (the paper's).
    Hausdorff,
    /// Shape without timing (default): the mean robust distance of each robot way
    /// point from the human path's point at the same fraction of the path's
    /// length (both in order, so loops and zig-zags still cost, but the
    /// robot may take its own timing along the shape, as the Hausdorff
    /// success test allows).
    #[default]
    Shape,
}

/// The cumulative fractions of `path`'s length at its points (0 first, 1
/// last; all 0 for a path of no length).
pub fn arc_fractions(path: &[[f64; 2]]) -> Vec<f64> {
    let mut acc = Vec::with_capacity(path.len());
    let mut total = 0.0;
    for (i, p) in path.iter().enumerate() {
        if i > 0 {
            total += dist(path[i - 1], *p);
        }
        acc.push(total);
    }
    if total > 0.0 {
        acc.iter_mut().for_each(|a| *a /= total);
    }
    acc
}

/// The points of `path` at the fractions `at` of its length (each in 0..=1).
pub fn at_arc_fractions(path: &[[f64; 2]], at: &[f64]) -> Vec<[f64; 2]> {
    let f = arc_fractions(path);
    at.iter()
        .map(|&x| {
            let x = x.clamp(0.0, 1.0);
            let k = f.partition_point(|&y| y < x).clamp(1, f.len().max(2) - 1);
            match (path.get(k - 1), path.get(k)) {
                (Some(a), Some(b)) => {
                    let span = f[k] - f[k - 1];
                    let t = if span > 0.0 {
                        (x - f[k - 1]) / span
                    } else {
                        0.0
                    };
                    [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
                }
                (Some(a), None) => *a,
                _ => [f64::NAN; 2],
            }
        })
        .collect()
}

/// Weights and tolerances of the reward and of the success test.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RewardConfig {
    /// `a1`, weight of the shape term. Default 1.
    pub shape_weight: f64,
    /// `a2`, weight of the constraint term. Default 0.15: `f1` is a mean over
    /// the `N` way points and `f2` a sum of two endpoint terms, so this gives
    /// each endpoint about three way points' weight (measured: at 1 the
    /// endpoint directions are 20 times stiffer than the shape's and the
    /// scalar-reward searches crawl along the valley).
    pub constraint_weight: f64,
    /// The similarity the search uses. Default shape (measured on tuning
    /// seeds 1-10 of `transfer-eval --scenes shapes`, default learner: with
    /// aligned 82.5 % of handwriting-like shapes solved within 1000 trials,
    /// the time-aligned targets asking a timing the 5 + 5 coefficients cannot
    /// follow; with shape 100 %, later constraints 1.7 trials on average; on
    /// the obstacle scenes of seeds 1-10 the two are equal).
    pub similarity: ShapeMeasure,
    /// Smoothing scale `s` of the aligned distance, pixels: quadratic below
    /// it, linear above. Default 10 (measured: at 1, an L1-like sum of
    /// distances, the scalar-reward searches stall in kinked valleys; at 10-20
    /// they converge).
    pub smoothing_px: f64,
    /// Weight of the obstacle penetration within `f2`. Default 1 (with
    /// `constraint_weight` 0.15: the human path already keeps clear of the
    /// obstacle, and a stiff penalty walls a search off on the wrong side of
    /// it, measured); the success test still demands clearance >= 0.
    pub obstacle_weight: f64,
    /// Cost of a way point the camera did not see, pixels. Default 100.
    pub unseen_px: f64,
    /// Success: start and end each within this of the constraint, pixels.
    /// Default 3.
    pub endpoint_tolerance_px: f64,
    /// Success: Hausdorff distance to the human path at most this, pixels.
    /// Default 8.
    pub hausdorff_tolerance_px: f64,
    /// Success, the learner's own judgement in the table: the start and end
    /// pixel tolerance of a constraint is tightened to what this many metres
    /// span in the image there, by the robot's four-corner map (its smallest
    /// local scale), so that far from the camera, where one pixel spans 6 mm
    /// of table, 3 px does not pass a 15 mm miss. Default 0.004 (below the
    /// truth test's 5 mm, leaving room for the map's own error).
    pub endpoint_tolerance_m: f64,
    /// The region the robot's marker must keep out of is the obstacle grown
    /// by this, metres: the radius of the tool round the flange (the
    /// simulator's default tool is 0.03 m; set your own tool's), its
    /// configuration-space obstacle, tested exactly in the table through the
    /// robot's map ([`TableKeepOut`]). The person is asked to go round the
    /// obstacle itself, and again for it grown by half and by the whole of
    /// this where the human model's path would bring the tool in. Default
    /// 0.03. Measured on tuning seeds 1-99 (`transfer-eval --seeds 1..100
    /// --modes default --obstacle-inflation M`): at 0, 60.6 % of the
    /// constraints pass the truth test (the tool touches the obstacle in 311
    /// of 792); at 0.03, 99.6 % (1 contact, 0.1 mm); at 0.035, 98.9 % (the
    /// larger region leaves more paths of the human model inside it).
    pub obstacle_inflation_m: f64,
    /// The robot calibrates again when the median distance, over a
    /// constraint's trials, between where it saw the marker at rest at the
    /// first way point and where its four-corner map puts that point exceeds
    /// this, pixels. Default 3 (the default camera's map error at rest is
    /// well under 1 px).
    pub recalibrate_above_px: f64,
    /// Once a constraint is solved, the robot compares where its map put the
    /// start and end in the image with where it has seen its marker at rest
    /// there (each trial's first and last way point); when they differ by
    /// more than this, pixels, it searches on towards what it saw (at most
    /// three times). Default 1 (the default camera's map is off by well
    /// under 1 px at rest; a lens the four-corner homography cannot follow
    /// puts the targets several pixels, up to 23 mm, away).
    pub refine_targets_above_px: f64,
    /// A trial may pass the success test with at most this fraction of its
    /// way points hidden from the camera (behind a tall obstacle) and
    /// predicted from the commanded points ([`predict_hidden`]). Default
    /// 0.3.
    pub max_predicted_fraction: f64,
    /// The truth test (judged on the simulator's true flange path, never
    /// seen by the learner): start and end each within this, metres.
    /// Default 0.005.
    pub truth_endpoint_tolerance_m: f64,
    /// The path should keep this far outside the obstacle circle, pixels; the
    /// constraint term charges for entering this margin. Success needs only
    /// clearance >= 0. Default 2.
    pub obstacle_margin_px: f64,
}

impl Default for RewardConfig {
    fn default() -> Self {
        Self {
            shape_weight: 1.0,
            constraint_weight: 0.15,
            similarity: ShapeMeasure::Shape,
            smoothing_px: 10.0,
            obstacle_weight: 1.0,
            unseen_px: 100.0,
            endpoint_tolerance_px: 3.0,
            hausdorff_tolerance_px: 8.0,
            endpoint_tolerance_m: 0.004,
            truth_endpoint_tolerance_m: 0.005,
            recalibrate_above_px: 3.0,
            refine_targets_above_px: 1.0,
            max_predicted_fraction: 0.5,
            obstacle_inflation_m: 0.03,
            obstacle_margin_px: 2.0,
        }
    }
}

impl RewardConfig {
    /// Checks every value (finite, in range), naming the first bad field.
    pub fn validate(&self) -> Result<(), String> {
        let fields = [
            ("shape_weight", self.shape_weight, 0.0),
            ("constraint_weight", self.constraint_weight, 0.0),
            ("smoothing_px", self.smoothing_px, 0.0),
            ("unseen_px", self.unseen_px, 0.0),
            ("endpoint_tolerance_px", self.endpoint_tolerance_px, 0.0),
            ("hausdorff_tolerance_px", self.hausdorff_tolerance_px, 0.0),
            ("endpoint_tolerance_m", self.endpoint_tolerance_m, 0.0),
            (
                "truth_endpoint_tolerance_m",
                self.truth_endpoint_tolerance_m,
                0.0,
            ),
            ("obstacle_margin_px", self.obstacle_margin_px, -1.0),
            ("obstacle_weight", self.obstacle_weight, -1e-12),
            ("obstacle_inflation_m", self.obstacle_inflation_m, -1e-12),
            ("recalibrate_above_px", self.recalibrate_above_px, 0.0),
            ("refine_targets_above_px", self.refine_targets_above_px, 0.0),
            (
                "max_predicted_fraction",
                self.max_predicted_fraction,
                -1e-12,
            ),
        ];
        for (name, value, above) in fields {
            if !(value.is_finite() && value > above && value <= 1e6) {
                return Err(format!(
                    "reward.{name} = {value} must be finite and in ({above}, 1e6]"
                ));
            }
        }
        if self.shape_weight + self.constraint_weight <= 0.0 {
            return Err("reward weights are both zero".into());
        }
        Ok(())
    }
}

/// The reward of one observed trajectory and its parts.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Score {
    /// `r` of eq. 10 (negated weighted cost, 0 best).
    pub reward: f64,
    /// `f1` as searched ([`RewardConfig::similarity`]), pixels.
    pub shape_px: f64,
    /// `f2`, pixels.
    pub constraint_px: f64,
    /// Hausdorff distance between the human and the robot path, pixels
    /// (infinite when nothing was seen).
    pub hausdorff_px: f64,
    /// Distance of the robot's start from the required start, pixels.
    pub start_error_px: f64,
    /// Distance of the robot's end from the required end, pixels.
    pub end_error_px: f64,
    /// Smallest distance of the robot's path from the obstacle circle, pixels
    /// (negative: inside it); infinite without an obstacle.
    pub clearance_px: f64,
    /// Way points not seen (and not predicted).
    pub unseen: usize,
    /// Way points the camera did not see (hidden behind an obstacle, or out
    /// of the image) whose image position was predicted from the commanded
    /// point through the robot's map ([`predict_hidden`]); counted as seen
    /// above.
    #[serde(default)]
    pub predicted: usize,
    /// The success test: all seen (or at most
    /// [`RewardConfig::max_predicted_fraction`] predicted), endpoints within
    /// tolerance, Hausdorff within tolerance, clearance >= 0.
    pub solved: bool,
}

impl Score {
    /// The score of a trajectory the robot refused: worse than anything seen.
    pub fn refused(config: &RewardConfig, waypoints: usize) -> Score {
        let cost = config.unseen_px * waypoints as f64 * 2.0;
        Score {
            reward: -(config.shape_weight + config.constraint_weight) * cost,
            shape_px: cost,
            constraint_px: cost,
            hausdorff_px: f64::INFINITY,
            start_error_px: f64::INFINITY,
            end_error_px: f64::INFINITY,
            clearance_px: f64::NEG_INFINITY,
            unseen: waypoints,
            predicted: 0,
            solved: false,
        }
    }
}

/// `observed` with the way points the camera did not see predicted: the commanded table point (`commanded`, metres)
/// through `map`, moved by the mean offset between what was seen and what
/// `map` predicts at the nearest seen way point on either side (so the map's
/// local error and the servo's lag carry over). Returns the filled path and
/// how many were predicted; a point `map` cannot place stays unseen.
pub fn predict_hidden(
    observed: &[Option<[f64; 2]>],
    commanded: &[[f64; 2]],
    map: &FourCornerMap,
) -> (Vec<Option<[f64; 2]>>, usize) {
    let n = observed.len();
    let mut out = observed.to_vec();
    if commanded.len() != n || n < 3 {
        return (out, 0);
    }
    let offset = |i: usize| -> Option<[f64; 2]> {
        let seen = observed[i]?;
        let at = map.to_image(commanded[i])?;
        Some([seen[0] - at[0], seen[1] - at[1]])
    };
    let mut predicted = 0;
    for i in 0..n {
        if observed[i].is_some() {
            continue;
        }
        let before = (0..i).rev().find_map(offset);
        let after = (i + 1..n).find_map(offset);
        let o = match (before, after) {
            (Some(a), Some(b)) => [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0],
            (Some(a), None) | (None, Some(a)) => a,
            (None, None) => [0.0; 2],
        };
        if let Some(at) = map.to_image(commanded[i]) {
            out[i] = Some([at[0] + o[0], at[1] + o[1]]);
            predicted += 1;
        }
    }
    (out, predicted)
}

/// Euclidean distance of two points.
pub(crate) fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// Distance from `p` to the segment `a`-`b`.
pub fn point_segment_distance(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    dist(p, [a[0] + t * dx, a[1] + t * dy])
}

/// Distance from `p` to the polyline `line` (infinite if empty).
pub fn point_polyline_distance(p: [f64; 2], line: &[[f64; 2]]) -> f64 {
    match line {
        [] => f64::INFINITY,
        [only] => dist(p, *only),
        _ => line
            .windows(2)
            .map(|w| point_segment_distance(p, w[0], w[1]))
            .fold(f64::INFINITY, f64::min),
    }
}

/// The symmetric Hausdorff distance between two polylines: the largest
/// distance from a vertex of either to the other polyline (infinite if either
/// is empty). For polylines this is the exact Hausdorff distance up to the
/// interior of segments, whose farthest points from a polyline lie within
/// the segments' own lengths of a vertex.
pub fn hausdorff(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    if a.is_empty() || b.is_empty() {
        return f64::INFINITY;
    }
    let one = |x: &[[f64; 2]], y: &[[f64; 2]]| {
        x.iter()
            .map(|&p| point_polyline_distance(p, y))
            .fold(0.0, f64::max)
    };
    one(a, b).max(one(b, a))
}

/// [`score`], with the robot's commanded way points (`commanded`, table
/// metres, in order) also held out of the task's keep-out region: the robot
/// knows where it sent its arm, and a region placed through a map that is
/// off (a lens the four-corner homography cannot follow puts it up to 2 cm
/// away) must not let the tool through. The clearance is the smaller of the
/// two, in pixels by the circle's scale.
pub fn score_commanded(
    task: &ImageTask,
    observed: &[Option<[f64; 2]>],
    commanded: &[[f64; 2]],
    config: &RewardConfig,
) -> Score {
    let mut s = score(task, observed, config);
    let (Some(k), Some(c)) = (task.keep_out, task.obstacle) else {
        return s;
    };
    if s.unseen > 0 || k.radius_m <= 0.0 || k.radius_m.is_nan() || commanded.is_empty() {
        return s;
    }
    let px = (point_polyline_distance(k.center_m, commanded) - k.radius_m) * c.radius / k.radius_m;
    if px < s.clearance_px {
        let penetration = |clearance: f64| (config.obstacle_margin_px - clearance).max(0.0);
        let more = config.obstacle_weight * (penetration(px) - penetration(s.clearance_px));
        s.constraint_px += more;
        s.reward -= config.constraint_weight * more;
        s.clearance_px = px;
        s.solved &= px >= 0.0;
    }
    s
}

/// Scores the observed `v` against `task` (eq. 10).
///
/// # Panics
/// If `observed.len() != task.human.len()` (a programming error).
pub fn score(task: &ImageTask, observed: &[Option<[f64; 2]>], config: &RewardConfig) -> Score {
    assert_eq!(observed.len(), task.human.len(), "way point counts differ");
    let n = observed.len();
    let seen: Vec<[f64; 2]> = observed.iter().flatten().copied().collect();
    let unseen = n - seen.len();
    if seen.is_empty() {
        return Score::refused(config, n);
    }
    let s = config.smoothing_px;
    let robust = |d: f64| (d * d + s * s).sqrt() - s;
    let aligned = observed
        .iter()
        .zip(&task.human)
        .map(|(v, u)| v.map_or(config.unseen_px, |v| robust(dist(v, *u))))
        .sum::<f64>()
        / n as f64;
    let hausdorff_px = hausdorff(&task.human, &seen);
    let shape_px = match config.similarity {
        ShapeMeasure::Aligned => aligned,
        ShapeMeasure::Shape if unseen == 0 => {
            let targets = at_arc_fractions(&task.human, &arc_fractions(&seen));
            seen.iter()
                .zip(&targets)
                .map(|(v, u)| robust(dist(*v, *u)))
                .sum::<f64>()
                / n as f64
        }
        ShapeMeasure::Shape => aligned,
        ShapeMeasure::Hausdorff => hausdorff_px + config.unseen_px * unseen as f64 / n as f64,
    };
    let start_error_px = observed[0].map_or(f64::INFINITY, |p| dist(p, task.start));
    let end_error_px = observed[n - 1].map_or(f64::INFINITY, |p| dist(p, task.end));
    let clearance_px = match task.obstacle {
        None => f64::INFINITY,
        Some(c) => {
            let circle = || point_polyline_distance(c.center, &seen) - c.radius;
            match task.keep_out {
                // Metres to pixels by the circle's own scale there.
                Some(k) if k.radius_m > 0.0 => k
                    .clearance_m(&seen)
                    .map_or_else(circle, |m| m * c.radius / k.radius_m),
                _ => circle(),
            }
        }
    };
    let t = config.endpoint_tolerance_px;
    let endpoint_cost = |e: f64| {
        if e.is_finite() {
            (e * e + t * t).sqrt() - t
        } else {
            config.unseen_px
        }
    };
    let penetration = (config.obstacle_margin_px - clearance_px).max(0.0);
    let constraint_px = endpoint_cost(start_error_px)
        + endpoint_cost(end_error_px)
        + config.obstacle_weight * penetration;
    let reward = -(config.shape_weight * shape_px + config.constraint_weight * constraint_px);
    let solved = unseen == 0
        && start_error_px <= config.endpoint_tolerance_px
        && end_error_px <= config.endpoint_tolerance_px
        && hausdorff_px <= config.hausdorff_tolerance_px
        && clearance_px >= 0.0;
    Score {
        reward,
        shape_px,
        constraint_px,
        hausdorff_px,
        start_error_px,
        end_error_px,
        clearance_px,
        unseen,
        predicted: 0,
        solved,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(n: usize, from: [f64; 2], to: [f64; 2]) -> Vec<[f64; 2]> {
        (0..n)
            .map(|i| {
                let t = i as f64 / (n - 1) as f64;
                [
                    from[0] + t * (to[0] - from[0]),
                    from[1] + t * (to[1] - from[1]),
                ]
            })
            .collect()
    }

    fn task(human: Vec<[f64; 2]>) -> ImageTask {
        ImageTask {
            start: human[0],
            end: human[human.len() - 1],
            human,
            obstacle: None,
            keep_out: None,
        }
    }

    /// The default camera's four-corner map (at the marker's height).
    fn default_map() -> FourCornerMap {
        let camera = mimic_sim::Camera::new(&mimic_sim::CameraConfig::default()).expect("camera");
        let ws = mimic_sim::SceneConfig::default().workspace;
        let z = mimic_sim::EePlane::DEFAULT.z() + mimic_sim::Marker::default().offset;
        let px = |p: [f64; 2]| camera.project([p[0], p[1], z]).expect("in view");
        FourCornerMap::new(ws.corners, ws.corners.map(px)).expect("map")
    }

    #[test]
    fn hidden_way_points_are_predicted_with_the_offset_seen_beside_them() {
        let map = default_map();
        let commanded: Vec<[f64; 2]> = (0..10)
            .map(|i| [0.5 + 0.02 * i as f64, -0.1 + 0.02 * i as f64])
            .collect();
        // What the camera saw: the map's points moved by (2, -1) px, four of
        // them hidden, the first among them.
        let shift = [2.0, -1.0];
        let truth: Vec<[f64; 2]> = commanded
            .iter()
            .map(|&p| {
                let v = map.to_image(p).expect("maps");
                [v[0] + shift[0], v[1] + shift[1]]
            })
            .collect();
        let mut seen: Vec<Option<[f64; 2]>> = truth.iter().map(|&v| Some(v)).collect();
        for i in [0, 4, 5, 6] {
            seen[i] = None;
        }
        let (filled, predicted) = predict_hidden(&seen, &commanded, &map);
        assert_eq!(predicted, 4);
        for (f, t) in filled.iter().zip(&truth) {
            let f = f.expect("filled");
            assert!(dist(f, *t) < 1e-9, "{f:?} vs {t:?}");
        }
        // Nothing to predict: unchanged.
        let all: Vec<Option<[f64; 2]>> = truth.iter().map(|&v| Some(v)).collect();
        assert_eq!(predict_hidden(&all, &commanded, &map), (all.clone(), 0));
    }

    /// The image (through a map that is off) says clear; the commanded path
    /// goes through the region: not solved, and the clearance says by how
    /// much.
    #[test]
    fn a_commanded_path_through_the_keep_out_region_is_not_solved() {
        let map = default_map();
        let (center, radius) = ([0.62, 0.0], 0.05);
        let circle = crate::transfer::continual::obstacle_circle(&map, center, radius).expect("c");
        let commanded: Vec<[f64; 2]> = (0..20)
            .map(|i| {
                [
                    0.62 + 0.04 * (i as f64 / 19.0 - 0.5),
                    -0.2 + 0.4 * i as f64 / 19.0,
                ]
            })
            .collect();
        // Seen 0.1 m to the side of where it went.
        let observed: Vec<Option<[f64; 2]>> = commanded
            .iter()
            .map(|p| map.to_image([p[0] + 0.1, p[1]]))
            .collect();
        let human: Vec<[f64; 2]> = observed.iter().map(|v| v.expect("in view")).collect();
        let task = ImageTask {
            start: human[0],
            end: human[19],
            human,
            obstacle: Some(circle),
            keep_out: Some(TableKeepOut {
                map,
                center_m: center,
                radius_m: radius,
            }),
        };
        let config = RewardConfig::default();
        let by_image = score(&task, &observed, &config);
        assert!(
            by_image.solved && by_image.clearance_px > 0.0,
            "{by_image:?}"
        );
        let s = score_commanded(&task, &observed, &commanded, &config);
        assert!(!s.solved, "{s:?}");
        assert!(
            s.clearance_px < -0.04 * circle.radius / radius * 0.5,
            "{s:?}"
        );
        assert!(s.reward < by_image.reward);
    }

    /// Under the camera's perspective a circle of the mean mapped radius is
    /// wrong near a big region's rims; the table test is exact in the map.
    #[test]
    fn the_keep_out_region_is_tested_in_the_table_not_by_the_circle() {
        let map = default_map();
        let (center, radius) = ([0.62, 0.0], 0.08);
        let circle = crate::transfer::continual::obstacle_circle(&map, center, radius).expect("c");
        let keep_out = TableKeepOut {
            map,
            center_m: center,
            radius_m: radius,
        };
        // Probe round the rim, 2 mm outside and 2 mm inside in the table.
        let mut circle_wrong = 0;
        for k in 0..16 {
            let a = std::f64::consts::TAU * k as f64 / 16.0;
            for (dr, outside) in [(0.002, true), (-0.002, false)] {
                let p = [
                    center[0] + (radius + dr) * a.cos(),
                    center[1] + (radius + dr) * a.sin(),
                ];
                let v = map.to_image(p).expect("maps");
                let m = keep_out.clearance_m(&[v]).expect("maps back");
                assert_eq!(m >= 0.0, outside, "angle {k}: {m}");
                assert!((m - dr).abs() < 1e-6, "angle {k}: {m} vs {dr}");
                let task = ImageTask {
                    human: vec![v, v],
                    start: v,
                    end: v,
                    obstacle: Some(circle),
                    keep_out: Some(keep_out),
                };
                let d = task.obstacle_distance_px(v).expect("obstacle");
                assert_eq!(d >= circle.radius, outside, "angle {k}");
                let by_circle = dist(v, circle.center) >= circle.radius;
                circle_wrong += usize::from(by_circle != outside);
            }
        }
        assert!(circle_wrong > 0, "the circle alone was right everywhere");
    }

    #[test]
    fn the_human_path_itself_is_perfect_and_solved() {
        let t = task(line(20, [100.0, 100.0], [300.0, 200.0]));
        let obs: Vec<_> = t.human.iter().copied().map(Some).collect();
        let s = score(&t, &obs, &RewardConfig::default());
        assert_eq!(s.reward, 0.0);
        assert_eq!(s.hausdorff_px, 0.0);
        assert!(s.solved);
    }

    #[test]
    fn hausdorff_ignores_order_but_the_aligned_distance_does_not() {
        let t = task(line(20, [100.0, 100.0], [300.0, 100.0]));
        let mut reversed: Vec<_> = t.human.iter().copied().map(Some).collect();
        reversed.reverse();
        let config = RewardConfig::default();
        let s = score(&t, &reversed, &config);
        assert_eq!(s.hausdorff_px, 0.0, "same point set");
        assert!(
            s.shape_px > 90.0,
            "aligned distance sees the reversal: {}",
            s.shape_px
        );
        assert!(!s.solved, "the ends are swapped");
        let paper = score(
            &t,
            &reversed,
            &RewardConfig {
                similarity: ShapeMeasure::Hausdorff,
                ..config
            },
        );
        assert_eq!(paper.shape_px, 0.0, "the paper's f1 cannot tell");
    }

    #[test]
    fn entering_the_obstacle_circle_fails_and_costs() {
        let mut t = task(line(20, [100.0, 100.0], [300.0, 100.0]));
        t.obstacle = Some(ImageCircle {
            center: [200.0, 105.0],
            radius: 10.0,
        });
        let obs: Vec<_> = t.human.iter().copied().map(Some).collect();
        let s = score(&t, &obs, &RewardConfig::default());
        assert!((s.clearance_px - -5.0).abs() < 1e-9, "{}", s.clearance_px);
        assert!(!s.solved);
        assert!(
            (s.constraint_px - 7.0).abs() < 1e-9,
            "5 px inside + 2 px margin"
        );
    }

    #[test]
    fn unseen_points_fail_and_cost() {
        let t = task(line(20, [100.0, 100.0], [300.0, 100.0]));
        let mut obs: Vec<_> = t.human.iter().copied().map(Some).collect();
        obs[5] = None;
        let s = score(&t, &obs, &RewardConfig::default());
        assert_eq!(s.unseen, 1);
        assert!(!s.solved);
        assert!(s.reward < -4.0);
        let none = score(&t, &vec![None; 20], &RewardConfig::default());
        assert!(none.reward < s.reward);
    }

    #[test]
    fn hausdorff_of_polylines_sees_between_vertices() {
        let a = line(2, [0.0, 0.0], [10.0, 0.0]);
        let b = line(11, [0.0, 1.0], [10.0, 1.0]);
        assert!((hausdorff(&a, &b) - 1.0).abs() < 1e-12);
    }

    #[test]
    fn bad_configs_are_refused_by_name() {
        let c = RewardConfig {
            endpoint_tolerance_px: f64::NAN,
            ..RewardConfig::default()
        };
        assert!(c.validate().unwrap_err().contains("endpoint_tolerance_px"));
    }

    /// The timing-free shape similarity charges nothing for another timing
    /// along the same shape, where the time-aligned one does, and still
    /// charges for going the wrong way along it.
    #[test]
    fn the_shape_similarity_ignores_timing_but_not_order() {
        let human = line(20, [100.0, 100.0], [300.0, 100.0]);
        // The same line walked slowly first, fast later.
        let retimed: Vec<Option<[f64; 2]>> = (0..20)
            .map(|i| {
                let t = (i as f64 / 19.0).powi(2);
                Some([100.0 + 200.0 * t, 100.0])
            })
            .collect();
        let reversed: Vec<Option<[f64; 2]>> = human.iter().rev().map(|&p| Some(p)).collect();
        let task = ImageTask {
            start: human[0],
            end: human[19],
            human: human.clone(),
            obstacle: None,
            keep_out: None,
        };
        let shape = RewardConfig::default();
        assert_eq!(shape.similarity, ShapeMeasure::Shape);
        let aligned = RewardConfig {
            similarity: ShapeMeasure::Aligned,
            ..shape
        };
        assert!(score(&task, &retimed, &shape).shape_px < 1e-9);
        assert!(score(&task, &retimed, &aligned).shape_px > 10.0);
        assert!(score(&task, &reversed, &shape).shape_px > 50.0);
        let f = arc_fractions(&human);
        assert_eq!((f[0], f[19]), (0.0, 1.0));
        let back = at_arc_fractions(&human, &f);
        for (a, b) in back.iter().zip(&human) {
            assert!(dist(*a, *b) < 1e-9);
        }
    }
}

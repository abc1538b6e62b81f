//! "A robot I can try a trajectory on": the one interface the transfer
//! learner uses to act and to see, with two implementations, offline
//! ([`OfflineRobot`](super::OfflineRobot): `mimic-sim` in-process with the
//! fast camera) and online ([`OnlineRobot`](super::OnlineRobot): a DCT goal to
//! a running `mimicd`, the marker tracked in its camera frames).
//!
//! The learner sees only what the camera shows: the marker's image position at
//! each way point. It never sees the camera model, the measured joints or the
//! flange pose.

use super::TrajectorySpec;
use mimic_shm_types::ReferencePath;

/// Where the camera saw the marker along one executed trajectory.
#[derive(Debug, Clone, PartialEq)]
pub struct TrialObservation {
    /// One entry per way point (N): the marker centre in the image, pixels, or
    /// `None` where it was not seen (out of view, occluded, not found).
    pub image: Vec<Option<[f64; 2]>>,
}

impl TrialObservation {
    /// Whether every way point was seen.
    pub fn complete(&self) -> bool {
        self.image.iter().all(Option::is_some)
    }

    /// The seen points, in order.
    pub fn seen(&self) -> impl Iterator<Item = [f64; 2]> + '_ {
        self.image.iter().flatten().copied()
    }
}

/// The result of one trial.
#[derive(Debug, Clone, PartialEq)]
pub enum TrialOutcome {
    /// The trajectory was executed and watched.
    Executed(TrialObservation),
    /// The robot refused it before moving (e.g. a way point out of reach);
    /// `reason` says why, `waypoint` which one when known.
    Refused {
        /// Why, in words.
        reason: String,
        /// The 0-based way point, when the refusal names one.
        waypoint: Option<usize>,
    },
}

/// Height of the obstacles a robot places by default, metres (the daemon's
/// default for a scene command without a height is the same kind of short
/// cylinder); see
/// [`CellConditions::obstacle_height_m`](super::offline::CellConditions::obstacle_height_m).
pub const OBSTACLE_HEIGHT_M: f64 = 0.12;

/// An approach keeps the tool this far from an obstacle, metres.
pub const APPROACH_KEEP_M: f64 = 0.01;

/// The goal time at which `path` passes spline time `u` (bisection of the
/// monotone [`ReferencePath::spline_time`]), seconds.
pub fn goal_time_at(path: &ReferencePath, u: f64) -> f64 {
    let (mut lo, mut hi) = (0.0, path.duration());
    for _ in 0..64 {
        let mid = 0.5 * (lo + hi);
        if path.spline_time(mid) < u {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// How far outside the workspace a trial's way point may lie, metres: a
/// trial that goes further is refused before the arm moves (the robot's
/// fence). The camera was calibrated on the workspace and the obstacles are
/// placed in it; a random search that swings the arm half a metre beyond it
/// (behind its own base, where the straight move back crosses the base) is
/// not a trial a cell should run.
pub const WORKSPACE_FENCE_M: f64 = 0.15;

/// The first of `points` more than [`WORKSPACE_FENCE_M`] outside
/// `workspace`, as a refusal.
pub fn fence_refusal(
    workspace: &mimic_sim::Workspace,
    points: &[[f64; 2]],
) -> Option<TrialOutcome> {
    let c = &workspace.corners;
    let outside = |p: &[f64; 2]| {
        !workspace.contains(p[0], p[1])
            && (0..4).all(|i| {
                super::reward::point_segment_distance(*p, c[i], c[(i + 1) % 4]) > WORKSPACE_FENCE_M
            })
    };
    let k = points.iter().position(outside)?;
    Some(TrialOutcome::Refused {
        reason: format!(
            "way point {k} ({:.3}, {:.3}) m is more than {WORKSPACE_FENCE_M} m outside the workspace",
            points[k][0], points[k][1]
        ),
        waypoint: Some(k),
    })
}

/// An obstacle placed in the robot's world, table plane, metres.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TableObstacle {
    /// Centre (x, y), metres.
    pub center: [f64; 2],
    /// Radius, metres.
    pub radius: f64,
}

/// What really happened in the last trial, where the robot knows it (the
/// simulator does; a real arm without an external tracker does not). The
/// learner never uses it: it is for judging the learner by the arm's true
/// path ([`TrialRobot::truth`]).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Truth {
    /// The flange's true path over the trajectory (from its first way point
    /// to its last), table plane (x, y), metres, densely sampled (at least
    /// every control-cycle-scale step the robot simulates, a few hundred
    /// points or more for a 2.5 s trajectory).
    pub path_m: Vec<[f64; 2]>,
    /// The flange's true position at each way point's moment (the moments the
    /// camera observation is taken at), metres, `N` points.
    pub waypoints_m: Vec<[f64; 2]>,
    /// The true marker centre at each way point's moment projected by the
    /// true camera with no pixel noise, pixels, `N` points (`None`: behind
    /// the camera or out of the image).
    pub waypoints_px: Vec<Option<[f64; 2]>>,
    /// Smallest 3-D distance between the tool and any obstacle cylinder over
    /// the whole executed motion (approach included), metres; negative when
    /// they intersect (contact). `None` when the scene has no obstacle.
    pub clearance_m: Option<f64>,
    /// The same over the trajectory only (from its first way point's moment
    /// to its last), without the approach move to its start: with
    /// [`Truth::clearance_m`], it says whether a contact came from the
    /// learnt path or from getting there.
    pub path_clearance_m: Option<f64>,
}

/// The way points of a transit move from `from` to `to` in the table plane
/// that keep at least `keep_m` beyond every obstacle's rim: none when the
/// straight segment clears them all, else a via point beside the first
/// obstacle it cuts, on the side `prefer` returns true for when both sides
/// clear (the side away from the obstacle's offset from the segment
/// otherwise). `to` itself is not in the list. Each candidate via point is
/// tried at 1.2, 1.5, 2 and 3 times the needed distance, on both sides, and
/// the first whose two segments clear every obstacle is taken; `None` when
/// none does (the caller then goes straight and the truth reports any
/// contact).
///
/// A real cell needs this: the learner's trials start where the last one
/// ended, and the move back to the start cuts straight through the obstacle
/// the trajectory itself goes round.
pub fn transit_via(
    from: [f64; 2],
    to: [f64; 2],
    obstacles: &[TableObstacle],
    keep_m: f64,
    prefer: impl Fn([f64; 2]) -> bool,
) -> Option<Vec<[f64; 2]>> {
    // A segment is clear when it keeps `keep_m` beyond every rim, or, near
    // an end that is itself closer (a start 4 cm from the rim with 4 cm to
    // keep), comes no nearer than that end already is.
    let dist = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]);
    let clear_of = |o: &TableObstacle, a: [f64; 2], b: [f64; 2]| {
        let need = (o.radius + keep_m)
            .min(dist(o.center, a))
            .min(dist(o.center, b));
        super::reward::point_segment_distance(o.center, a, b) >= need - 1e-9
    };
    let clear = |a: [f64; 2], b: [f64; 2]| obstacles.iter().all(|o| clear_of(o, a, b));
    if clear(from, to) {
        return Some(Vec::new());
    }
    let cut = obstacles.iter().find(|o| !clear_of(o, from, to))?;
    let (dx, dy) = (to[0] - from[0], to[1] - from[1]);
    let len = dx.hypot(dy);
    let n = if len > 1e-9 {
        [-dy / len, dx / len]
    } else {
        [1.0, 0.0]
    };
    // The obstacle's offset from the segment's line, along n.
    let offset = (cut.center[0] - from[0]) * n[0] + (cut.center[1] - from[1]) * n[1];
    let away = if offset > 0.0 { -1.0 } else { 1.0 };
    let need = cut.radius + keep_m;
    for factor in [1.2, 1.5, 2.0, 3.0] {
        let mut options = Vec::with_capacity(2);
        for side in [away, -away] {
            let via = [
                cut.center[0] + side * n[0] * need * factor,
                cut.center[1] + side * n[1] * need * factor,
            ];
            if clear(from, via) && clear(via, to) {
                options.push(via);
            }
        }
        if let Some(&via) = options.iter().find(|&&v| prefer(v)).or(options.first()) {
            return Some(vec![via]);
        }
    }
    // Both ends close to the rim: round the obstacle along an arc of via
    // points 15 % beyond the distance to keep, at most 30° apart (a chord
    // then stays 13 % beyond it), the shorter way that clears, the preferred
    // one when both do.
    let angle = |p: [f64; 2]| (p[1] - cut.center[1]).atan2(p[0] - cut.center[0]);
    let (a0, a1) = (angle(from), angle(to));
    let ccw = (a1 - a0).rem_euclid(std::f64::consts::TAU);
    let mut arcs: Vec<Vec<[f64; 2]>> = [ccw, ccw - std::f64::consts::TAU]
        .iter()
        .filter_map(|&sweep| {
            let steps = (sweep.abs() / 30f64.to_radians()).ceil().max(1.0) as usize;
            let r = 1.15 * need;
            let arc: Vec<[f64; 2]> = (0..=steps)
                .map(|k| {
                    let a = a0 + sweep * k as f64 / steps as f64;
                    [cut.center[0] + r * a.cos(), cut.center[1] + r * a.sin()]
                })
                .collect();
            let mut hops = Vec::with_capacity(arc.len() + 2);
            hops.push(from);
            hops.extend_from_slice(&arc);
            hops.push(to);
            hops.windows(2).all(|w| clear(w[0], w[1])).then_some(arc)
        })
        .collect();
    arcs.sort_by_key(|arc| !arc.iter().all(|&p| prefer(p)));
    arcs.into_iter().next()
}

/// Why a robot cannot go on at all (a refused trajectory is not an error: it
/// is a [`TrialOutcome::Refused`]).
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RobotError {
    /// The daemon went away or stopped answering.
    #[error("the robot is gone: {0}")]
    Gone(String),
    /// The robot faulted or was e-stopped and needs an operator.
    #[error("the robot needs attention: {0}")]
    Faulted(String),
    /// Timed out waiting for the robot or its camera.
    #[error("timed out: {0}")]
    Timeout(String),
    /// The camera did not deliver usable frames.
    #[error("camera: {0}")]
    Camera(String),
    /// Anything else (setup, configuration).
    #[error("{0}")]
    Other(String),
}

/// A robot the learner can try trajectories on. Every call that moves the arm
/// counts as one trial ([`TrialRobot::trials`]), calibration moves included.
pub trait TrialRobot {
    /// How parameter vectors become way points on this robot.
    fn spec(&self) -> &TrajectorySpec;

    /// Moves the marker to the table-plane point `xy` (metres) and reports
    /// where the camera sees it (`None`: not seen). Counts as one trial. Used
    /// for the four-corner calibration.
    fn visit(&mut self, xy: [f64; 2]) -> Result<Option<[f64; 2]>, RobotError>;

    /// Moves the arm to rest at the table-plane point `xy` (metres), round
    /// the obstacles placed now, without looking: a set-up move between
    /// constraints (the arm goes to the next start before the next obstacle
    /// is placed, as an operator clears the arm from where an obstacle
    /// goes). Not a trial; nothing is learnt from it.
    fn transit(&mut self, xy: [f64; 2]) -> Result<(), RobotError>;

    /// Executes the trajectory `theta` (see [`TrajectorySpec`]) and reports
    /// what the camera saw at each way point. Counts as one trial.
    fn try_trajectory(&mut self, theta: &[f64]) -> Result<TrialOutcome, RobotError>;

    /// Replaces the obstacles in the robot's world (what the camera sees and
    /// what can occlude the marker). Not a trial.
    fn set_obstacles(&mut self, obstacles: &[TableObstacle]) -> Result<(), RobotError>;

    /// Trials so far (every executed or refused trajectory and every visit).
    fn trials(&self) -> u64;

    /// How the marker is observed: `"image"` (found in rendered camera
    /// pixels) or `"fast"` (the camera's projected marker point with its
    /// noise and visibility, no pixels), for the report.
    fn observation(&self) -> &'static str;

    /// What really happened in the last executed trajectory (see [`Truth`]),
    /// or `None` where this robot cannot know it (a real arm) or the last
    /// trial was refused. Not a trial; never used by a learner.
    fn truth(&self) -> Option<Truth> {
        None
    }

    /// Where image point `px` lies in the table plane at the marker's height,
    /// by the true camera (metres), where this robot knows its camera (the
    /// simulator does). Used only to judge results (e.g. the human path in
    /// table metres), never by a learner.
    fn true_table_point(&self, px: [f64; 2]) -> Option<[f64; 2]> {
        let _ = px;
        None
    }
}

/// Counts trials of an inner robot, e.g. to give every constraint its own count.
impl<R: TrialRobot + ?Sized> TrialRobot for &mut R {
    fn spec(&self) -> &TrajectorySpec {
        (**self).spec()
    }
    fn visit(&mut self, xy: [f64; 2]) -> Result<Option<[f64; 2]>, RobotError> {
        (**self).visit(xy)
    }
    fn transit(&mut self, xy: [f64; 2]) -> Result<(), RobotError> {
        (**self).transit(xy)
    }
    fn try_trajectory(&mut self, theta: &[f64]) -> Result<TrialOutcome, RobotError> {
        (**self).try_trajectory(theta)
    }
    fn set_obstacles(&mut self, obstacles: &[TableObstacle]) -> Result<(), RobotError> {
        (**self).set_obstacles(obstacles)
    }
    fn trials(&self) -> u64 {
        (**self).trials()
    }
    fn observation(&self) -> &'static str {
        (**self).observation()
    }
    fn truth(&self) -> Option<Truth> {
        (**self).truth()
    }
    fn true_table_point(&self, px: [f64; 2]) -> Option<[f64; 2]> {
        (**self).true_table_point(px)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_transit_goes_round_an_obstacle_it_would_cut() {
        let o = TableObstacle {
            center: [0.6, 0.01],
            radius: 0.04,
        };
        let (a, b) = ([0.6, -0.2], [0.6, 0.2]);
        assert_eq!(transit_via(a, b, &[], 0.03, |_| true), Some(vec![]));
        let far = TableObstacle {
            center: [0.8, 0.0],
            radius: 0.04,
        };
        assert_eq!(transit_via(a, b, &[far], 0.03, |_| true), Some(vec![]));
        let via = transit_via(a, b, &[o], 0.03, |_| true).expect("a way round");
        assert_eq!(via.len(), 1);
        for (p, q) in [(a, via[0]), (via[0], b)] {
            assert!(crate::transfer::reward::point_segment_distance(o.center, p, q) >= 0.07);
        }
        // The centre is offset toward +x: the side away from the offset (-x)
        // is taken when both sides clear and either is preferred.
        let off = TableObstacle {
            center: [0.61, 0.0],
            radius: 0.04,
        };
        let v = transit_via(a, b, &[off], 0.03, |_| true).expect("round");
        assert!(v[0][0] < 0.6, "{v:?}");
        // A preference for the other side is honoured when it clears.
        let v = transit_via(a, b, &[off], 0.03, |p| p[0] > 0.6).expect("round");
        assert!(v[0][0] > 0.6, "{v:?}");
    }

    /// Both ends close to the rim on opposite sides: no single via point
    /// clears, an arc does, and no hop comes nearer than its ends.
    #[test]
    fn a_transit_between_two_points_near_the_rim_follows_an_arc() {
        let o = TableObstacle {
            center: [0.6, 0.0],
            radius: 0.04,
        };
        let keep = 0.04;
        // 1 mm beyond r + keep = 0.08 on either side of the centre: the
        // chords to any via point beside it cut inside 0.08.
        let (a, b) = ([0.681, 0.0], [0.519, 0.0]);
        let via = transit_via(a, b, &[o], keep, |_| true).expect("a way round");
        assert!(via.len() >= 3, "{via:?}");
        let mut hops = vec![a];
        hops.extend_from_slice(&via);
        hops.push(b);
        for w in hops.windows(2) {
            let d = crate::transfer::reward::point_segment_distance(o.center, w[0], w[1]);
            assert!(d >= 0.08 - 1e-9, "{w:?}: {d}");
        }
    }

    #[test]
    fn the_fence_refuses_a_way_point_far_outside_the_workspace_only() {
        let ws = mimic_sim::SceneConfig::default().workspace;
        let c = ws.centre();
        assert!(fence_refusal(&ws, &[c, ws.corners[0]]).is_none());
        let near = [ws.corners[0][0] - 0.1, ws.corners[0][1]];
        assert!(fence_refusal(&ws, &[c, near]).is_none());
        let far = [c[0], c[1] + 2.0];
        match fence_refusal(&ws, &[c, near, far]) {
            Some(TrialOutcome::Refused { waypoint, reason }) => {
                assert_eq!(waypoint, Some(2));
                assert!(reason.contains("outside the workspace"), "{reason}");
            }
            other => panic!("{other:?}"),
        }
    }
}

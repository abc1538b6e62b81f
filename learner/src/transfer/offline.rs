//! The offline robot: `mimic-sim` in-process, no IPC, the camera in its fast
//! mode (the projected marker centre with the simulator's point noise and
//! honest visibility, instead of a rendered and tracked image).
//!
//! A trial is judged like `mimicd` judges a plane goal: the path from the
//! current position through the way points (the daemon's own reference spline,
//! [`mimic_daemon::reference::ReferencePath`]) must be reachable with the tool
//! pointing down at every sample, following the IK branch from the current
//! joints, or the trajectory is refused, naming the way point. An accepted
//! trajectory is watched at its way points: the arm follows the reference to
//! well under a millimetre (the control path issue's measurements), so the
//! marker seen as the reference passes way point `i` is where way point `i`
//! puts it. The online robot samples its tracked frames at the same moments.

use mimic_daemon::reference::ReferencePath;
use mimic_sim::{
    Camera, CameraConfig, EePlane, JointLimits, Joints, Kinematics, Scene, SceneConfig, SimConfig,
};

use super::robot::{RobotError, TableObstacle, TrialOutcome, TrialRobot};
use super::{Observation, TrajectorySpec};

/// Reference samples checked for reach per way point segment.
const SAMPLES_PER_SEGMENT: usize = 4;
/// Height of obstacles the offline robot places, metres (the daemon's default
/// for a scene command without a height is the same kind of short cylinder).
pub const OBSTACLE_HEIGHT_M: f64 = 0.12;
/// Control cycles per trial used to advance the camera's noise stream (the
/// noise is seeded by cycle, so repeated trials see fresh noise).
const CYCLES_PER_TRIAL: u64 = 4000;

/// `mimic-sim` in-process with the fast camera.
#[derive(Debug, Clone)]
pub struct OfflineRobot {
    spec: TrajectorySpec,
    kinematics: Kinematics,
    limits: JointLimits,
    plane: EePlane,
    camera: Camera,
    scene: Scene,
    scene_config: SceneConfig,
    /// Current joints (the arm rests where the last trial ended).
    q: Joints,
    trials: u64,
    cycle: u64,
    path: Box<ReferencePath>,
}

impl OfflineRobot {
    /// A robot of `sim` in `scene` seen by `camera`, trying trajectories of
    /// `spec`. Errors name the invalid part.
    pub fn new(
        spec: TrajectorySpec,
        sim: &SimConfig,
        scene: &SceneConfig,
        camera: &CameraConfig,
    ) -> Result<Self, RobotError> {
        spec.validate()
            .map_err(|e| RobotError::Other(e.to_string()))?;
        sim.validate()
            .map_err(|e| RobotError::Other(format!("sim config: {e}")))?;
        let camera =
            Camera::new(camera).map_err(|e| RobotError::Other(format!("camera config: {e}")))?;
        let scene_built =
            Scene::new(scene).map_err(|e| RobotError::Other(format!("scene config: {e}")))?;
        Ok(Self {
            spec,
            kinematics: Kinematics::new(sim.geometry),
            limits: sim.limits,
            plane: sim.plane,
            camera,
            scene: scene_built,
            scene_config: scene.clone(),
            q: sim.initial_joints,
            trials: 0,
            cycle: 0,
            path: Box::default(),
        })
    }

    /// The simulator's defaults (what `mimicd --backend sim` runs with no
    /// configuration file), with `spec` about the workspace centre when
    /// `spec` is `None`.
    pub fn with_defaults(spec: Option<TrajectorySpec>) -> Result<Self, RobotError> {
        let scene = SceneConfig::default();
        let spec = spec.unwrap_or_else(|| TrajectorySpec::new(scene.workspace.centre()));
        Self::new(
            spec,
            &SimConfig::default(),
            &scene,
            &CameraConfig::default(),
        )
    }

    /// The scene configuration (workspace corners, table), as given.
    pub fn scene_config(&self) -> &SceneConfig {
        &self.scene_config
    }

    fn ik(&self, xy: [f64; 2], near: &Joints) -> Option<Joints> {
        self.kinematics
            .inverse_nearest(&self.plane.pose(xy[0], xy[1]), near, &self.limits)
            .ok()
    }

    fn flange(&self) -> [f64; 2] {
        let t = self.kinematics.forward(&self.q).translation;
        [t[0], t[1]]
    }

    /// Checks the reference from the current position through `points` for
    /// reach; returns the joints at the end, or the refused way point.
    fn check_path(&mut self, points: &[[f64; 2]]) -> Result<Joints, usize> {
        let start = self.flange();
        let as_joints = |p: [f64; 2]| [p[0], p[1], 0.0, 0.0, 0.0, 0.0];
        let waypoints: Vec<Joints> = points.iter().copied().map(as_joints).collect();
        self.path
            .load(&as_joints(start), &waypoints, self.spec.duration_s);
        let n = SAMPLES_PER_SEGMENT * points.len();
        let h = self.path.duration() / n as f64;
        let mut q = self.ik(start, &self.q).ok_or(0_usize)?;
        for i in 1..=n {
            let t = i as f64 * h;
            let (p, _, _) = self.path.sample(t);
            let segment =
                ((self.path.spline_time(t) / self.path.step()) as usize).min(points.len() - 1);
            q = self.ik([p[0], p[1]], &q).ok_or(segment)?;
        }
        Ok(q)
    }

    fn look(&self, xy: [f64; 2], cycle: u64) -> Option<[f64; 2]> {
        let centre = self.scene.marker_centre([xy[0], xy[1], self.plane.z()]);
        let seen = self.camera.observe_marker(&self.scene, centre, cycle);
        seen.visible.then_some([seen.u, seen.v])
    }
}

impl TrialRobot for OfflineRobot {
    fn spec(&self) -> &TrajectorySpec {
        &self.spec
    }

    fn visit(&mut self, xy: [f64; 2]) -> Result<Option<[f64; 2]>, RobotError> {
        self.trials += 1;
        self.cycle += CYCLES_PER_TRIAL;
        match self.check_path(&[xy]) {
            Ok(q) => {
                self.q = q;
                Ok(self.look(xy, self.cycle))
            }
            Err(_) => Err(RobotError::Other(format!(
                "the table point ({:.3}, {:.3}) m is out of the arm's reach",
                xy[0], xy[1]
            ))),
        }
    }

    fn try_trajectory(&mut self, theta: &[f64]) -> Result<TrialOutcome, RobotError> {
        if theta.len() != self.spec.dim() || !theta.iter().all(|v| v.is_finite()) {
            return Err(RobotError::Other(format!(
                "a trajectory needs {} finite coefficients, got {}",
                self.spec.dim(),
                theta.len()
            )));
        }
        self.trials += 1;
        self.cycle += CYCLES_PER_TRIAL;
        let points = self.spec.decode(theta);
        // The approach to the first way point, then the trajectory itself.
        let approach = match self.check_path(&points[..1]) {
            Ok(q) => q,
            Err(_) => {
                return Ok(TrialOutcome::Refused {
                    reason: "way point 0 is out of reach".into(),
                    waypoint: Some(0),
                });
            }
        };
        self.q = approach;
        match self.check_path(&points) {
            Ok(q) => {
                self.q = q;
                let step = CYCLES_PER_TRIAL / (points.len() as u64 + 1);
                let image = points
                    .iter()
                    .enumerate()
                    .map(|(i, &p)| self.look(p, self.cycle + i as u64 * step))
                    .collect();
                Ok(TrialOutcome::Executed(Observation { image }))
            }
            Err(waypoint) => {
                // mimicd refuses the goal before moving; the arm stays at the
                // approach point it has already reached.
                Ok(TrialOutcome::Refused {
                    reason: format!("way point {waypoint} is out of reach"),
                    waypoint: Some(waypoint),
                })
            }
        }
    }

    fn set_obstacles(&mut self, obstacles: &[TableObstacle]) -> Result<(), RobotError> {
        self.scene.clear();
        for o in obstacles {
            self.scene
                .add(o.center[0], o.center[1], o.radius, OBSTACLE_HEIGHT_M)
                .map_err(|e| RobotError::Other(format!("obstacle {o:?}: {e}")))?;
        }
        Ok(())
    }

    fn trials(&self) -> u64 {
        self.trials
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_null_trajectory_is_seen_at_the_workspace_centre() {
        let mut robot = OfflineRobot::with_defaults(None).expect("defaults");
        let null = robot.spec().null();
        let TrialOutcome::Executed(obs) = robot.try_trajectory(&null).expect("trial") else {
            panic!("the null trajectory was refused");
        };
        assert!(obs.complete());
        let first = obs.image[0].expect("seen");
        for p in obs.seen() {
            assert!(
                (p[0] - first[0]).hypot(p[1] - first[1]) < 2.0,
                "{p:?} vs {first:?}"
            );
        }
        assert_eq!(robot.trials(), 1);
    }

    #[test]
    fn a_path_beyond_reach_is_refused_with_its_way_point() {
        let mut robot = OfflineRobot::with_defaults(None).expect("defaults");
        let spec = *robot.spec();
        // A straight line from the centre to 1.5 m out along x.
        let pts: Vec<[f64; 2]> = (0..spec.waypoints)
            .map(|i| [0.6 + 0.9 * i as f64 / (spec.waypoints - 1) as f64, 0.0])
            .collect();
        let theta = spec.encode(&pts);
        match robot.try_trajectory(&theta).expect("trial") {
            TrialOutcome::Refused {
                waypoint: Some(w), ..
            } => assert!(w > 0, "{w}"),
            other => panic!("not refused: {other:?}"),
        }
        assert_eq!(robot.trials(), 1, "a refused trajectory counts");
    }

    #[test]
    fn a_reach_moves_the_marker_across_the_image_in_order() {
        let mut robot = OfflineRobot::with_defaults(None).expect("defaults");
        let spec = *robot.spec();
        let pts: Vec<[f64; 2]> = (0..spec.waypoints)
            .map(|i| {
                let s = i as f64 / (spec.waypoints - 1) as f64;
                [0.5 + 0.25 * s, -0.25 + 0.5 * s]
            })
            .collect();
        let TrialOutcome::Executed(obs) = robot.try_trajectory(&spec.encode(&pts)).expect("trial")
        else {
            panic!("refused");
        };
        assert!(obs.complete());
        let seen: Vec<_> = obs.seen().collect();
        let span = (seen[19][0] - seen[0][0]).hypot(seen[19][1] - seen[0][1]);
        assert!(span > 50.0, "the marker moved {span} px");
    }

    #[test]
    fn an_obstacle_between_camera_and_marker_hides_it() {
        let mut robot = OfflineRobot::with_defaults(None).expect("defaults");
        let centre = robot.spec().origin;
        assert!(robot.visit(centre).expect("visit").is_some());
        // A tall, wide obstacle right in front of the camera's line of sight
        // (the camera is at y = -1.5, looking along +y).
        robot
            .set_obstacles(&[TableObstacle {
                center: [centre[0], -0.6],
                radius: 0.15,
            }])
            .expect("obstacle");
        robot.scene.clear();
        robot
            .scene
            .add(centre[0], -0.6, 0.15, 1.2)
            .expect("tall obstacle");
        assert_eq!(robot.visit(centre).expect("visit"), None);
        assert_eq!(robot.trials(), 2);
    }
}

//! The offline robot: `mimic-sim` in-process, no IPC, the camera in its fast
//! mode (the projected marker centre with the simulator's point noise and
//! honest visibility, instead of a rendered and tracked image).
//!
//! A trial is judged like `mimicd` judges a plane goal: the path from the
//! current position through the way points (the daemon's own reference spline,
//! [`mimic_shm_types::ReferencePath`]) must be reachable with the tool
//! pointing down at every sample, following the IK branch from the current
//! joints, or the trajectory is refused, naming the way point. An accepted
//! trajectory is watched at its way points. By default the arm is taken to
//! follow the reference exactly (it does to well under a millimetre, the
//! control path issue's measurements), so the marker seen as the reference
//! passes way point `i` is where way point `i` puts it. The online robot
//! samples its tracked frames at the same moments.
//!
//! # Conditions of a real cell ([`CellConditions`])
//! [`OfflineRobot::with_conditions`] adds what a real cell does to the
//! picture, each on its own:
//! - **servo lag** ([`CellConditions::servo_lag`]): the camera sees the
//!   *executed* path, the joint reference through the simulator's servo
//!   model (see "The executed path" below), at the moments the online robot
//!   samples its frames at (the reference passing way point `i`, plus the
//!   servo's delay `2ζ/ω − dt/2`, 7.5 ms by default). With the default 40 Hz
//!   servo the arm is then where its lag leaves it and where it cuts a
//!   corner: on a reach, a zigzag and a loop 0.02 mm from the commanded way
//!   point in the median, 0.4 mm at most (at the reference's own moments,
//!   without the delay, it is 3 mm behind in the median, up to 10 mm). A
//!   trial costs about four times as much (the bench).
//! - **obstacle height** ([`CellConditions::obstacle_height_m`]): the height
//!   of the cylinders [`TrialRobot::set_obstacles`] places (default
//!   [`OBSTACLE_HEIGHT_M`]). A tall one between the camera and the path hides
//!   the marker (the camera's occlusion test), `None` in the observation.
//! - **a bumped camera** ([`CellConditions::camera_nudge`], [`CameraNudge`]):
//!   after a given number of trials the camera moves by a small rigid motion,
//!   so a calibration made before no longer fits.
//! - **a stronger lens distortion** is camera configuration only: give the
//!   robot [`CameraConfig::with_strong_distortion`] (`k1 = −1.5, k2 = 1.2`,
//!   which bends the workspace's edges by 2–3 px and leaves up to 3.5 px
//!   between the marker and the four-corner homography; the default lens
//!   `k1 = −0.05` bends them by under 0.1 px).
//!
//! # The truth, for judging
//! [`TrialRobot::truth`] reports what the arm really did in the last executed
//! trajectory: always the executed path (servo lag on, whatever the
//! observation uses), the approach included for the clearance. A trial only
//! keeps what it needs to recompute it (its `θ` and the joints it started
//! from); the dense path is simulated when `truth` is called.
//! [`TrialRobot::true_table_point`] intersects the true camera's pixel ray
//! with the marker's plane.
//!
//! # The executed path
//! `mimicd` sends, in control cycle `j` of a goal, the IK of the reference at
//! `(j + 1)·dt` (following the branch), held over the cycle, to the servo
//! (second order, critically damped, 40 Hz per joint by default). Here the
//! same joint reference is sampled every [`SERVO_STEP_S`], half a control
//! period ahead (a held
//! setpoint that is the reference at the end of its cycle leads the smooth
//! reference by half a cycle on average), joined by cubics with
//! central-difference rates, and passed exactly through the servo model
//! ([`ServoModel::step_cubic`]), then through the forward kinematics (the
//! truth reports it every [`TRUTH_STEP_S`], within the steps by the same
//! cubics). Against a cycle-by-cycle simulation at 1 kHz the flange differs
//! by under 0.01 mm (tested on a reach, a zigzag and a loop). The daemon's slow-down of a goal beyond the joint limits
//! and its jerk-limited tracking of a reference it cannot follow are not
//! modelled: within the limits the setpoint is the reference itself.

use mimic_shm_types::ReferencePath;
use mimic_sim::{
    Camera, CameraConfig, EePlane, JointLimits, Joints, Kinematics, MAX_OBSTACLE_HEIGHT,
    NUM_JOINTS, Scene, SceneConfig, ServoModel, ServoParams, SimConfig,
};

use super::robot::{
    APPROACH_KEEP_M, OBSTACLE_HEIGHT_M, RobotError, TableObstacle, TrialOutcome, TrialRobot, Truth,
    fence_refusal, transit_via,
};
use super::{TrajectorySpec, TrialObservation};

/// Reference samples checked for reach per way point segment.
const SAMPLES_PER_SEGMENT: usize = 4;
/// Control cycles per trial used to advance the camera's noise stream (the
/// noise is seeded by cycle, so repeated trials see fresh noise).
const CYCLES_PER_TRIAL: u64 = 4000;
/// `mimicd`'s default control period, seconds (1 kHz): the servo model's
/// setpoints are the reference half of it ahead.
pub const CONTROL_PERIOD_S: f64 = 0.001;
/// Step of the simulated executed path (the servo-lag observation and the
/// truth), seconds: the joint reference is sampled (by IK) this often.
pub const SERVO_STEP_S: f64 = 0.01;
/// Points of the truth's dense path per [`SERVO_STEP_S`].
const TRUTH_POINTS_PER_STEP: usize = 5;
/// Spacing of the truth's dense path (and of its clearance samples), seconds.
pub const TRUTH_STEP_S: f64 = SERVO_STEP_S / TRUTH_POINTS_PER_STEP as f64;
/// How long the truth follows the arm after a reference ends (settling; the
/// servo's time constant is 4 ms), seconds.
const SETTLE_S: f64 = 0.05;

/// The camera moved by a small rigid motion after some trials (a bumped
/// tripod): a calibration made before it no longer fits.
///
/// Once [`TrialRobot::trials`] has reached `after_trials`, the camera is
/// turned by `turn_deg` about `axis` through its centre, then shifted by
/// `shift_m` ([`Camera::moved`]): trial number `after_trials + 1` (counting
/// from 1) is the first the moved camera sees. `after_trials = 4` keeps the
/// four-corner calibration on the old camera and moves it before the first
/// trajectory. The truth and [`TrialRobot::true_table_point`] use the camera
/// as it is (moved or not).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CameraNudge {
    /// Trials made before the camera moves.
    pub after_trials: u64,
    /// Shift of the camera centre, base frame, metres.
    pub shift_m: [f64; 3],
    /// Turn about `axis`, degrees (right-handed).
    pub turn_deg: f64,
    /// Axis of the turn, base frame (any length; vertical `[0, 0, 1]` pans
    /// the camera).
    pub axis: [f64; 3],
}

impl CameraNudge {
    /// A turn of `turn_deg` about the vertical (a pan, positive to the left
    /// seen from above) and a shift of `shift_m`, after `after_trials` trials.
    pub const fn new(after_trials: u64, shift_m: [f64; 3], turn_deg: f64) -> Self {
        Self {
            after_trials,
            shift_m,
            turn_deg,
            axis: [0.0, 0.0, 1.0],
        }
    }

    /// A bumped tripod after `after_trials` trials: the camera 5 mm along
    /// base −x and 3 mm down, and panned by 0.3° (to the left). With the
    /// default camera the marker over the workspace is then seen 7–8 px from
    /// where it was (tested); a four-corner calibration made before is off by
    /// as much.
    pub const fn bump(after_trials: u64) -> Self {
        Self::new(after_trials, [-0.005, 0.0, -0.003], 0.3)
    }

    /// `camera` after this motion; errors name the bad value.
    pub fn apply(&self, camera: &Camera) -> Result<Camera, RobotError> {
        camera
            .moved(self.shift_m, self.axis, self.turn_deg.to_radians())
            .map_err(|e| RobotError::Other(format!("camera nudge {self:?}: {e}")))
    }
}

/// Conditions of a real cell that the offline robot can add (see the
/// [module docs](self)). [`Default`] is the robot as it always was: the
/// commanded path observed, [`OBSTACLE_HEIGHT_M`] obstacles, the camera
/// never moved.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CellConditions {
    /// Observe the executed path (the servo's lag and corner cutting), not
    /// the commanded way points. The truth always reports the executed path.
    pub servo_lag: bool,
    /// Height of the obstacles [`TrialRobot::set_obstacles`] places, metres,
    /// in (0, [`MAX_OBSTACLE_HEIGHT`]].
    pub obstacle_height_m: f64,
    /// Move the camera after some trials.
    pub camera_nudge: Option<CameraNudge>,
}

impl Default for CellConditions {
    fn default() -> Self {
        Self::IDEAL
    }
}

impl CellConditions {
    /// The default: no servo lag observed, [`OBSTACLE_HEIGHT_M`] obstacles,
    /// no camera nudge.
    pub const IDEAL: CellConditions = CellConditions {
        servo_lag: false,
        obstacle_height_m: OBSTACLE_HEIGHT_M,
        camera_nudge: None,
    };

    /// Checks the obstacle height (the nudge is checked against the camera
    /// it moves, by [`OfflineRobot::with_conditions`]).
    pub fn validate(&self) -> Result<(), RobotError> {
        let h = self.obstacle_height_m;
        if !(h > 0.0 && h <= MAX_OBSTACLE_HEIGHT) {
            return Err(RobotError::Other(format!(
                "obstacle height {h} m is not in (0, {MAX_OBSTACLE_HEIGHT}] m"
            )));
        }
        Ok(())
    }
}

/// What the last executed trajectory needs to be replayed for the truth.
#[derive(Debug, Clone, Default)]
struct LastTrial {
    /// Whether the last trial was an executed trajectory.
    valid: bool,
    theta: Vec<f64>,
    /// Joints before the approach.
    before: Joints,
    /// Joints at the first way point (the approach's end).
    start: Joints,
}

/// `mimic-sim` in-process with the fast camera.
#[derive(Debug, Clone)]
pub struct OfflineRobot {
    spec: TrajectorySpec,
    kinematics: Kinematics,
    limits: JointLimits,
    plane: EePlane,
    servo: ServoParams,
    /// The camera as it is now (moved once a nudge is due).
    camera: Camera,
    /// The camera as configured.
    nominal_camera: Camera,
    /// The camera after the nudge, when there is one.
    nudged_camera: Option<Camera>,
    nudged: bool,
    scene: Scene,
    scene_config: SceneConfig,
    conditions: CellConditions,
    /// Current joints (the arm rests where the last trial ended).
    q: Joints,
    trials: u64,
    cycle: u64,
    path: Box<ReferencePath>,
    last: LastTrial,
    /// Scratch: way point moments and the executed flange at them.
    moments: Vec<f64>,
    executed: Vec<[f64; 3]>,
}

impl OfflineRobot {
    /// A robot of `sim` in `scene` seen by `camera`, trying trajectories of
    /// `spec`, in the default [`CellConditions`]. Errors name the invalid
    /// part.
    pub fn new(
        spec: TrajectorySpec,
        sim: &SimConfig,
        scene: &SceneConfig,
        camera: &CameraConfig,
    ) -> Result<Self, RobotError> {
        Self::with_conditions(spec, sim, scene, camera, CellConditions::default())
    }

    /// [`OfflineRobot::new`] in the cell `conditions`. Errors name the
    /// invalid part (a nudge that would move the camera out of bounds
    /// included).
    pub fn with_conditions(
        spec: TrajectorySpec,
        sim: &SimConfig,
        scene: &SceneConfig,
        camera: &CameraConfig,
        conditions: CellConditions,
    ) -> Result<Self, RobotError> {
        spec.validate()
            .map_err(|e| RobotError::Other(e.to_string()))?;
        sim.validate()
            .map_err(|e| RobotError::Other(format!("sim config: {e}")))?;
        let camera =
            Camera::new(camera).map_err(|e| RobotError::Other(format!("camera config: {e}")))?;
        let scene_built =
            Scene::new(scene).map_err(|e| RobotError::Other(format!("scene config: {e}")))?;
        let mut robot = Self {
            spec,
            kinematics: Kinematics::new(sim.geometry),
            limits: sim.limits,
            plane: sim.plane,
            servo: sim.servo,
            camera,
            nominal_camera: camera,
            nudged_camera: None,
            nudged: false,
            scene: scene_built,
            scene_config: scene.clone(),
            conditions: CellConditions::default(),
            q: sim.initial_joints,
            trials: 0,
            cycle: 0,
            path: Box::default(),
            last: LastTrial::default(),
            moments: Vec::new(),
            executed: Vec::new(),
        };
        robot.set_conditions(conditions)?;
        Ok(robot)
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

    /// Replaces the cell conditions. The camera goes back to its configured
    /// pose (a nudge whose trial count has passed moves it at the next
    /// trial); the obstacles in place are placed again at the new height.
    /// On error nothing changes.
    pub fn set_conditions(&mut self, conditions: CellConditions) -> Result<(), RobotError> {
        conditions.validate()?;
        let nudged_camera = conditions
            .camera_nudge
            .map(|n| n.apply(&self.nominal_camera))
            .transpose()?;
        let mut scene = self.scene.clone();
        scene.clear();
        for o in self.scene.obstacles() {
            scene
                .add(o.x, o.y, o.radius, conditions.obstacle_height_m)
                .map_err(|e| RobotError::Other(format!("obstacle {o:?}: {e}")))?;
        }
        self.scene = scene;
        self.conditions = conditions;
        self.nudged_camera = nudged_camera;
        self.nudged = false;
        self.camera = self.nominal_camera;
        Ok(())
    }

    /// The cell conditions in effect.
    pub fn conditions(&self) -> &CellConditions {
        &self.conditions
    }

    /// The true camera as it is now (after a due [`CameraNudge`], the moved
    /// one). For judging and tests only, never for a learner.
    pub fn camera(&self) -> &Camera {
        &self.camera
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

    fn flange_of(&self, q: &Joints) -> [f64; 3] {
        self.kinematics.forward(q).translation
    }

    fn flange(&self) -> [f64; 2] {
        let t = self.flange_of(&self.q);
        [t[0], t[1]]
    }

    /// Counts a trial and moves the camera when its nudge is due.
    fn begin_trial(&mut self) {
        if !self.nudged
            && let (Some(nudge), Some(moved)) = (self.conditions.camera_nudge, self.nudged_camera)
            && self.trials >= nudge.after_trials
        {
            self.camera = moved;
            self.nudged = true;
        }
        self.trials += 1;
        self.cycle += CYCLES_PER_TRIAL;
        self.last.valid = false;
    }

    /// Checks the reference from the current position through `points` for
    /// reach; returns the joints at the end, or the refused way point.
    /// The way points of the approach from `from` to a trajectory's first way
    /// point `to`: round any obstacle the straight move would bring the tool
    /// within 1 cm of ([`transit_via`]), as a cell's transit moves must.
    fn approach_points(&self, from: [f64; 2], to: [f64; 2]) -> Vec<[f64; 2]> {
        let obstacles: Vec<TableObstacle> = self
            .scene
            .obstacles()
            .iter()
            .map(|o| TableObstacle {
                center: [o.x, o.y],
                radius: o.radius,
            })
            .collect();
        let keep = self.scene_config.tool.radius + APPROACH_KEEP_M;
        let workspace = self.scene_config.workspace;
        let mut out = transit_via(from, to, &obstacles, keep, |p| {
            workspace.contains(p[0], p[1])
        })
        .unwrap_or_default();
        out.push(to);
        out
    }

    fn check_path(&mut self, points: &[[f64; 2]]) -> Result<Joints, usize> {
        let start = self.flange();
        load(&mut self.path, start, points, self.spec.duration_s);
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

    /// What the camera reports of the marker over `flange` in frame `cycle`.
    fn look(&self, flange: [f64; 3], cycle: u64) -> Option<[f64; 2]> {
        let centre = self.scene.marker_centre(flange);
        let seen = self.camera.observe_marker(&self.scene, centre, cycle);
        seen.visible.then_some([seen.u, seen.v])
    }

    /// The servo's delay behind a moving reference, seconds: `2ζ/ω` less half
    /// a control period (as the online robot's camera delay).
    fn servo_delay_s(&self) -> f64 {
        let omega = self.servo.natural_frequency();
        let lag = if omega > 0.0 {
            2.0 * self.servo.damping / omega
        } else {
            0.0
        };
        lag - 0.5 * CONTROL_PERIOD_S
    }

    /// Writes into `out` the moments (goal time, seconds) at which the camera
    /// sees the arm at each way point of `path`: the reference passing it
    /// plus the servo's delay.
    fn waypoint_moments(&self, path: &ReferencePath, out: &mut Vec<f64>) {
        let delay = self.servo_delay_s();
        out.clear();
        out.extend(
            (0..path.waypoint_count())
                .map(|i| goal_time(path, (i + 1) as f64 * path.step()) + delay),
        );
    }

    /// Runs the arm from rest at `start` along the joint reference of `path`
    /// (the IK of its samples half a control period ahead, following the
    /// branch from `start`), through the servo model in exact cubic steps of
    /// `grid.step_s`, until goal time `grid.end_s`. Calls `at_moment(i, q)`
    /// with the measured joints at each of `moments` (ascending goal times,
    /// seconds, within `[0, end_s]`) and `on_step(t, q)` `grid.points` times
    /// per step, evenly (the last at the step's end). Returns the way point
    /// of the segment whose reference left the arm's reach.
    fn execute(
        &self,
        path: &ReferencePath,
        start: &Joints,
        grid: Grid,
        moments: &[f64],
        mut at_moment: impl FnMut(usize, &Joints),
        mut on_step: impl FnMut(f64, &Joints),
    ) -> Result<(), usize> {
        let h = grid.step_s;
        let points = grid.points.max(1);
        let lead = 0.5 * CONTROL_PERIOD_S;
        let last_waypoint = path.waypoint_count().saturating_sub(1);
        let joint = |k: i64, near: &Joints| -> Result<Joints, usize> {
            let t = k as f64 * h + lead;
            let (p, _, _) = path.sample(t);
            self.ik([p[0], p[1]], near)
                .ok_or_else(|| ((path.spline_time(t) / path.step()) as usize).min(last_waypoint))
        };
        let rate = |before: &Joints, after: &Joints| -> Joints {
            let mut m = [0.0; NUM_JOINTS];
            for j in 0..NUM_JOINTS {
                m[j] = (after[j] - before[j]) / (2.0 * h);
            }
            m
        };
        let steps = (grid.end_s / h).ceil().max(1.0) as i64;
        let mut servo = ServoModel::new(self.servo, *start);
        let q_before = joint(-1, start)?;
        let mut q0 = joint(0, &q_before)?;
        let mut q1 = joint(1, &q0)?;
        let mut m0 = rate(&q_before, &q1);
        let mut next = 0;
        for k in 0..steps {
            let t0 = k as f64 * h;
            let q2 = joint(k + 2, &q1)?;
            let m1 = rate(&q0, &q2);
            while let Some(&moment) = moments.get(next) {
                if moment > t0 + h {
                    break;
                }
                let d = (moment - t0).clamp(0.0, h);
                let (qd, md) = hermite(&q0, &m0, &q1, &m1, h, d);
                let mut partial = servo;
                partial.step_cubic(&q0, &m0, &qd, &md, d);
                at_moment(next, &partial.position());
                next += 1;
            }
            for j in 1..points {
                let d = h * j as f64 / points as f64;
                let (qd, md) = hermite(&q0, &m0, &q1, &m1, h, d);
                let mut partial = servo;
                partial.step_cubic(&q0, &m0, &qd, &md, d);
                on_step(t0 + d, &partial.position());
            }
            servo.step_cubic(&q0, &m0, &q1, &m1, h);
            on_step(t0 + h, &servo.position());
            (q0, q1, m0) = (q1, q2, m1);
        }
        Ok(())
    }

    /// The executed flange (3-D) at the way point moments of `self.path`
    /// from rest at `start`, into `self.executed`; or the way point whose
    /// segment left the reach.
    fn executed_waypoints(&mut self, start: &Joints) -> Result<(), usize> {
        let mut moments = std::mem::take(&mut self.moments);
        let mut executed = std::mem::take(&mut self.executed);
        self.waypoint_moments(&self.path, &mut moments);
        executed.clear();
        executed.resize(moments.len(), [f64::NAN; 3]);
        let end = moments.last().copied().unwrap_or(0.0);
        let ran = self.execute(
            &self.path,
            start,
            Grid::observation(end),
            &moments,
            |i, q| executed[i] = self.flange_of(q),
            |_, _| {},
        );
        self.moments = moments;
        self.executed = executed;
        ran
    }

    /// The truth of the last executed trajectory (see [`TrialRobot::truth`]).
    fn replay(&self) -> Option<Truth> {
        let last = &self.last;
        if !last.valid {
            return None;
        }
        let points = self.spec.decode(&last.theta);
        let mut path = Box::<ReferencePath>::default();
        let mut approach_clearance: Option<f64> = None;
        let mut near = |flange: [f64; 3]| {
            if let Some(d) = self.scene.tool_clearance(flange) {
                approach_clearance = Some(approach_clearance.map_or(d, |c| c.min(d)));
            }
        };
        // The approach, from rest where the arm was.
        let before = self.flange_of(&last.before);
        near(before);
        let approach = self.approach_points([before[0], before[1]], points[0]);
        load(
            &mut path,
            [before[0], before[1]],
            &approach,
            self.spec.duration_s,
        );
        self.execute(
            &path,
            &last.before,
            Grid::truth(path.duration() + SETTLE_S),
            &[],
            |_, _| {},
            |_, q| near(self.flange_of(q)),
        )
        .ok()?;
        // The trajectory, from rest at its first way point.
        let start = self.flange_of(&last.start);
        load(
            &mut path,
            [start[0], start[1]],
            &points,
            self.spec.duration_s,
        );
        let mut moments = Vec::new();
        self.waypoint_moments(&path, &mut moments);
        let (first, end) = (*moments.first()?, *moments.last()?);
        let mut at = vec![[f64::NAN; 3]; moments.len()];
        let mut dense = Vec::with_capacity(((end - first) / TRUTH_STEP_S) as usize + 2);
        let mut path_clearance: Option<f64> = None;
        let mut near = |flange: [f64; 3]| {
            if let Some(d) = self.scene.tool_clearance(flange) {
                path_clearance = Some(path_clearance.map_or(d, |c| c.min(d)));
            }
        };
        self.execute(
            &path,
            &last.start,
            Grid::truth(end.max(path.duration() + SETTLE_S)),
            &moments,
            |i, q| at[i] = self.flange_of(q),
            |t, q| {
                let p = self.flange_of(q);
                near(p);
                if t > first && t < end {
                    dense.push([p[0], p[1]]);
                }
            },
        )
        .ok()?;
        let xy = |p: &[f64; 3]| [p[0], p[1]];
        let mut path_m = Vec::with_capacity(dense.len() + 2);
        path_m.push(xy(&at[0]));
        path_m.extend(dense);
        path_m.push(xy(&at[at.len() - 1]));
        let waypoints_px = at
            .iter()
            .map(|p| {
                self.camera
                    .project(self.scene.marker_centre(*p))
                    .filter(|uv| self.camera.contains(*uv, 0.0))
            })
            .collect();
        Some(Truth {
            path_m,
            waypoints_m: at.iter().map(xy).collect(),
            waypoints_px,
            clearance_m: match (approach_clearance, path_clearance) {
                (Some(a), Some(b)) => Some(a.min(b)),
                (a, b) => a.or(b),
            },
            path_clearance_m: path_clearance,
        })
    }
}

/// How [`OfflineRobot::execute`] steps and reports.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Grid {
    /// Servo step (and spacing of the IK samples), seconds.
    step_s: f64,
    /// Reports per step.
    points: usize,
    /// Goal time to run to, seconds.
    end_s: f64,
}

impl Grid {
    /// Steps of [`SERVO_STEP_S`] reported once each, until `end_s`.
    fn observation(end_s: f64) -> Self {
        Self {
            step_s: SERVO_STEP_S,
            points: 1,
            end_s,
        }
    }

    /// Steps of [`SERVO_STEP_S`] reported every [`TRUTH_STEP_S`], until `end_s`.
    fn truth(end_s: f64) -> Self {
        Self {
            step_s: SERVO_STEP_S,
            points: TRUTH_POINTS_PER_STEP,
            end_s,
        }
    }
}

/// Loads `path` with the plane reference from `start` through `points` over
/// `duration` seconds.
fn load(path: &mut ReferencePath, start: [f64; 2], points: &[[f64; 2]], duration: f64) {
    let as_joints = |p: [f64; 2]| [p[0], p[1], 0.0, 0.0, 0.0, 0.0];
    let waypoints: Vec<Joints> = points.iter().copied().map(as_joints).collect();
    path.load(&as_joints(start), &waypoints, duration);
}

/// The goal time at which `path` passes spline time `u`, seconds: directly
/// where the warp runs at rate 1, by bisection in the blends.
fn goal_time(path: &ReferencePath, u: f64) -> f64 {
    let (b, total) = (path.blend(), path.duration());
    let spline = total - b;
    if u >= spline {
        return total;
    }
    if u >= 0.5 * b && u <= spline - 0.5 * b {
        return u + 0.5 * b;
    }
    super::robot::goal_time_at(path, u)
}

/// The cubic Hermite segment from `(p0, m0)` to `(p1, m1)` over `h` seconds,
/// evaluated at `d` seconds: position and rate.
fn hermite(p0: &Joints, m0: &Joints, p1: &Joints, m1: &Joints, h: f64, d: f64) -> (Joints, Joints) {
    let s = d / h;
    let (s2, s3) = (s * s, s * s * s);
    let mut p = [0.0; NUM_JOINTS];
    let mut v = [0.0; NUM_JOINTS];
    for j in 0..NUM_JOINTS {
        p[j] = (2.0 * s3 - 3.0 * s2 + 1.0) * p0[j]
            + (s3 - 2.0 * s2 + s) * h * m0[j]
            + (-2.0 * s3 + 3.0 * s2) * p1[j]
            + (s3 - s2) * h * m1[j];
        v[j] = (6.0 * s2 - 6.0 * s) * (p0[j] - p1[j]) / h
            + (3.0 * s2 - 4.0 * s + 1.0) * m0[j]
            + (3.0 * s2 - 2.0 * s) * m1[j];
    }
    (p, v)
}

impl TrialRobot for OfflineRobot {
    fn spec(&self) -> &TrajectorySpec {
        &self.spec
    }

    fn visit(&mut self, xy: [f64; 2]) -> Result<Option<[f64; 2]>, RobotError> {
        self.begin_trial();
        match self.check_path(&[xy]) {
            Ok(q) => {
                self.q = q;
                // At rest: the executed and the commanded point are the same.
                Ok(self.look([xy[0], xy[1], self.plane.z()], self.cycle))
            }
            Err(_) => Err(RobotError::Other(format!(
                "the table point ({:.3}, {:.3}) m is out of the arm's reach",
                xy[0], xy[1]
            ))),
        }
    }

    fn transit(&mut self, xy: [f64; 2]) -> Result<(), RobotError> {
        let points = self.approach_points(self.flange(), xy);
        let q = self.check_path(&points).map_err(|_| {
            RobotError::Other(format!(
                "the table point ({:.3}, {:.3}) m is out of the arm's reach",
                xy[0], xy[1]
            ))
        })?;
        self.q = q;
        Ok(())
    }

    fn try_trajectory(&mut self, theta: &[f64]) -> Result<TrialOutcome, RobotError> {
        if theta.len() != self.spec.dim() || !theta.iter().all(|v| v.is_finite()) {
            return Err(RobotError::Other(format!(
                "a trajectory needs {} finite coefficients, got {}",
                self.spec.dim(),
                theta.len()
            )));
        }
        self.begin_trial();
        let points = self.spec.decode(theta);
        let before = self.q;
        if let Some(refused) = fence_refusal(&self.scene_config.workspace, &points) {
            return Ok(refused);
        }
        // The approach to the first way point, then the trajectory itself.
        let approach_points = self.approach_points(self.flange(), points[0]);
        let approach = match self.check_path(&approach_points) {
            Ok(q) => q,
            Err(_) => {
                return Ok(TrialOutcome::Refused {
                    reason: "way point 0 is out of reach".into(),
                    waypoint: Some(0),
                });
            }
        };
        self.q = approach;
        let end = match self.check_path(&points) {
            Ok(q) => q,
            Err(waypoint) => {
                // mimicd refuses the goal before moving; the arm stays at the
                // approach point it has already reached.
                return Ok(TrialOutcome::Refused {
                    reason: format!("way point {waypoint} is out of reach"),
                    waypoint: Some(waypoint),
                });
            }
        };
        let step = CYCLES_PER_TRIAL / (points.len() as u64 + 1);
        let image = if self.conditions.servo_lag {
            if let Err(waypoint) = self.executed_waypoints(&approach) {
                // mimicd aborts a goal whose reference leaves the reach
                // between the samples it checked; the arm stops near there,
                // taken here as the approach point.
                return Ok(TrialOutcome::Refused {
                    reason: format!("the path left the arm's reach near way point {waypoint}"),
                    waypoint: Some(waypoint),
                });
            }
            self.executed
                .iter()
                .enumerate()
                .map(|(i, &p)| self.look(p, self.cycle + i as u64 * step))
                .collect()
        } else {
            let z = self.plane.z();
            points
                .iter()
                .enumerate()
                .map(|(i, &p)| self.look([p[0], p[1], z], self.cycle + i as u64 * step))
                .collect()
        };
        self.q = end;
        self.last.theta.clear();
        self.last.theta.extend_from_slice(theta);
        self.last.before = before;
        self.last.start = approach;
        self.last.valid = true;
        Ok(TrialOutcome::Executed(TrialObservation { image }))
    }

    fn set_obstacles(&mut self, obstacles: &[TableObstacle]) -> Result<(), RobotError> {
        let mut scene = self.scene.clone();
        scene.clear();
        for o in obstacles {
            scene
                .add(
                    o.center[0],
                    o.center[1],
                    o.radius,
                    self.conditions.obstacle_height_m,
                )
                .map_err(|e| RobotError::Other(format!("obstacle {o:?}: {e}")))?;
        }
        self.scene = scene;
        Ok(())
    }

    fn trials(&self) -> u64 {
        self.trials
    }

    /// Always the camera's fast observation (the offline robot renders no
    /// pixels).
    fn observation(&self) -> &'static str {
        "fast"
    }

    /// The executed path of the last trajectory (see the [module
    /// docs](self)), `None` when the last trial was a visit or a refusal (or
    /// before any). The scene is the current one (obstacles set after the
    /// trial count).
    fn truth(&self) -> Option<Truth> {
        self.replay()
    }

    /// The true camera's (undistorted) ray through `px` met with the
    /// horizontal plane of the marker (the flange plane plus the marker's
    /// offset): the flange's table point straight below, metres. `None` when
    /// the ray does not reach that plane in front of the camera.
    fn true_table_point(&self, px: [f64; 2]) -> Option<[f64; 2]> {
        let z = self.plane.z() + self.scene.marker().offset;
        let d = self.camera.pixel_ray(px[0], px[1])?;
        let o = self.camera.position();
        let t = (z - o[2]) / d[2];
        (t.is_finite() && t > 0.0).then(|| [o[0] + t * d[0], o[1] + t * d[1]])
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

    /// The bench's reach: a slight S from (0.55, −0.25) to (0.70, 0.25).
    fn reach(spec: &TrajectorySpec) -> Vec<[f64; 2]> {
        (0..spec.waypoints)
            .map(|i| {
                let s = i as f64 / (spec.waypoints - 1) as f64;
                [
                    0.55 + 0.15 * s + 0.05 * (std::f64::consts::PI * s).sin(),
                    -0.25 + 0.5 * s,
                ]
            })
            .collect()
    }

    /// A zigzag across the workspace: sharp turns, fast.
    fn zigzag(spec: &TrajectorySpec) -> Vec<[f64; 2]> {
        (0..spec.waypoints)
            .map(|i| {
                let s = i as f64 / (spec.waypoints - 1) as f64;
                [0.5 + 0.25 * s, if i % 4 < 2 { -0.1 } else { 0.1 }]
            })
            .collect()
    }

    /// A loop around the workspace centre.
    fn circle(spec: &TrajectorySpec) -> Vec<[f64; 2]> {
        (0..spec.waypoints)
            .map(|i| {
                let a = std::f64::consts::TAU * i as f64 / (spec.waypoints - 1) as f64;
                [0.625 + 0.12 * a.cos(), 0.2 * a.sin()]
            })
            .collect()
    }

    fn executed(robot: &mut OfflineRobot, theta: &[f64]) -> TrialObservation {
        match robot.try_trajectory(theta).expect("trial") {
            TrialOutcome::Executed(obs) => obs,
            other => panic!("refused: {other:?}"),
        }
    }

    fn distance(a: [f64; 2], b: [f64; 2]) -> f64 {
        (a[0] - b[0]).hypot(a[1] - b[1])
    }

    fn median(mut v: Vec<f64>) -> f64 {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    }

    /// `mimicd`'s execution cycle by cycle: the setpoint of cycle `j` is the
    /// IK of the reference at `(j + 1)·dt`, held over the cycle; the flange
    /// measured after each cycle, from rest at `start` (index 0: time 0).
    fn daemon_cycles(
        robot: &OfflineRobot,
        path: &ReferencePath,
        start: &Joints,
        end_s: f64,
    ) -> Vec<[f64; 3]> {
        let dt = CONTROL_PERIOD_S;
        let mut servo = ServoModel::new(robot.servo, *start);
        let mut q = *start;
        let mut out = vec![robot.flange_of(start)];
        for j in 0..(end_s / dt).ceil() as usize {
            let (p, _, _) = path.sample((j + 1) as f64 * dt);
            q = robot.ik([p[0], p[1]], &q).expect("reachable");
            servo.step(&q, dt);
            out.push(robot.flange_of(&servo.position()));
        }
        out
    }

    #[test]
    fn the_coarse_servo_model_matches_the_control_rate_simulation() {
        let mut robot = OfflineRobot::with_defaults(None).expect("defaults");
        let spec = *robot.spec();
        // And wiggly paths a learner might try: the higher DCT coefficients
        // drawn uniformly in ±0.08 m (a seeded LCG).
        let mut seed = 0x2545_F491_4F6C_DD1Du64;
        let mut uniform = move || {
            seed = seed
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let mut cases = vec![
            ("reach", reach(&spec)),
            ("zigzag", zigzag(&spec)),
            ("circle", circle(&spec)),
        ];
        for _ in 0..6 {
            let mut theta = spec.null();
            for (k, c) in theta.iter_mut().enumerate() {
                if k % spec.coefficients != 0 {
                    *c = 0.08 * uniform();
                }
            }
            cases.push(("random", spec.decode(&theta)));
        }
        for (name, pts) in cases {
            // Reach the first way point, so the trajectory starts from rest there.
            robot.visit(pts[0]).expect("visit");
            let start = robot.q;
            if robot.check_path(&pts).is_err() {
                assert_eq!(name, "random", "{name} is out of reach");
                continue;
            }
            let path = robot.path.clone();
            let horizon = path.duration() + 0.05;
            let fine = daemon_cycles(&robot, &path, &start, horizon);
            for grid in [
                Grid::observation(horizon),
                Grid::truth(horizon),
                Grid {
                    step_s: 0.002,
                    points: 1,
                    end_s: horizon,
                },
            ] {
                let mut worst: f64 = 0.0;
                let mut reports = 0;
                robot
                    .execute(
                        &path,
                        &start,
                        grid,
                        &[],
                        |_, _| {},
                        |t, q| {
                            let k = (t / CONTROL_PERIOD_S).round() as usize;
                            let (a, b) = (robot.flange_of(q), fine[k.min(fine.len() - 1)]);
                            let d = ((a[0] - b[0]).powi(2)
                                + (a[1] - b[1]).powi(2)
                                + (a[2] - b[2]).powi(2))
                            .sqrt();
                            worst = worst.max(d);
                            reports += 1;
                        },
                    )
                    .expect("reachable");
                println!(
                    "{name}: step {} ms, {reports} points, largest difference {:.4} mm",
                    grid.step_s * 1e3,
                    worst * 1e3
                );
                let expected = (horizon / grid.step_s).ceil() as usize * grid.points;
                assert_eq!(reports, expected);
                assert!(worst < 2e-5, "{name}, {grid:?}: {worst} m");
            }
        }
    }

    #[test]
    fn the_executed_path_lags_the_commanded_one_by_a_fraction_of_a_millimetre() {
        let mut robot = OfflineRobot::with_defaults(None).expect("defaults");
        let spec = *robot.spec();
        let (mut at_moment, mut undelayed) = (Vec::new(), Vec::new());
        for pts in [reach(&spec), zigzag(&spec), circle(&spec)] {
            robot.visit(pts[0]).expect("visit");
            let start = robot.q;
            robot.check_path(&pts).expect("reachable");
            let path = robot.path.clone();
            let mut moments = Vec::new();
            robot.waypoint_moments(&path, &mut moments);
            let delay = robot.servo_delay_s();
            assert!((delay - 0.007458).abs() < 1e-5, "{delay}");
            let plain: Vec<f64> = moments.iter().map(|m| m - delay).collect();
            for (m, out) in [(&moments, &mut at_moment), (&plain, &mut undelayed)] {
                let end = m[m.len() - 1];
                robot
                    .execute(
                        &path,
                        &start,
                        Grid::observation(end),
                        m,
                        |i, q| {
                            let p = robot.flange_of(q);
                            out.push(distance([p[0], p[1]], pts[i]));
                        },
                        |_, _| {},
                    )
                    .expect("reachable");
            }
        }
        let mm = |v: &[f64]| {
            (
                median(v.to_vec()) * 1e3,
                v.iter().copied().fold(0.0, f64::max) * 1e3,
            )
        };
        let (med, max) = mm(&at_moment);
        let (med0, max0) = mm(&undelayed);
        println!(
            "executed vs commanded way point: at the camera's moments median {med:.3} mm, max \
             {max:.3} mm; at the reference's moments (no delay) median {med0:.3} mm, max {max0:.3} mm"
        );
        assert!(max < 1.0 && med < 0.3, "{med} {max}");
        assert!(max0 > max && med0 > med);
    }

    #[test]
    fn truth_is_none_without_an_executed_trajectory() {
        let mut robot = OfflineRobot::with_defaults(None).expect("defaults");
        assert_eq!(robot.truth(), None);
        let spec = *robot.spec();
        executed(&mut robot, &spec.encode(&reach(&spec)));
        assert!(robot.truth().is_some());
        robot.visit(spec.origin).expect("visit");
        assert_eq!(robot.truth(), None, "a visit is not a trajectory");
        executed(&mut robot, &spec.encode(&reach(&spec)));
        let far: Vec<[f64; 2]> = (0..spec.waypoints)
            .map(|i| [0.6 + 0.9 * i as f64 / (spec.waypoints - 1) as f64, 0.0])
            .collect();
        assert!(matches!(
            robot.try_trajectory(&spec.encode(&far)).expect("trial"),
            TrialOutcome::Refused { .. }
        ));
        assert_eq!(robot.truth(), None, "refused");
    }

    #[test]
    fn truth_reports_the_executed_path() {
        let mut robot = OfflineRobot::with_defaults(None).expect("defaults");
        let spec = *robot.spec();
        let pts = reach(&spec);
        let theta = spec.encode(&pts);
        let obs = executed(&mut robot, &theta);
        let truth = robot.truth().expect("truth");
        let commanded = spec.decode(&theta);
        assert_eq!(truth.waypoints_m.len(), spec.waypoints);
        assert_eq!(truth.waypoints_px.len(), spec.waypoints);
        for (t, c) in truth.waypoints_m.iter().zip(&commanded) {
            let d = distance(*t, *c);
            assert!(d > 0.0 && d < 1e-3, "{d}");
        }
        // Dense, continuous, from the first way point's moment to the last.
        let path = &truth.path_m;
        assert!(path.len() > 1000, "{}", path.len());
        assert_eq!(path[0], truth.waypoints_m[0]);
        assert_eq!(path[path.len() - 1], truth.waypoints_m[spec.waypoints - 1]);
        let longest = path
            .windows(2)
            .map(|w| distance(w[0], w[1]))
            .fold(0.0, f64::max);
        assert!(longest < 2e-3, "{longest}");
        // The noise-free pixels: where the camera saw the commanded marker, up
        // to its point noise (σ 0.2 px, at most 6σ) and the lag.
        for (t, o) in truth.waypoints_px.iter().zip(&obs.image) {
            let (t, o) = (t.expect("in view"), o.expect("seen"));
            assert!(distance(t, o) < 1.5, "{t:?} {o:?}");
        }
        assert_eq!(truth.clearance_m, None);
        // Computing it changes nothing.
        assert_eq!(robot.truth(), Some(truth));
    }

    #[test]
    fn servo_lag_observes_the_executed_path_and_the_truth_does_not_depend_on_it() {
        let mut plain = OfflineRobot::with_defaults(None).expect("defaults");
        let spec = *plain.spec();
        let mut lagging = OfflineRobot::with_conditions(
            spec,
            &SimConfig::default(),
            &SceneConfig::default(),
            &CameraConfig::default(),
            CellConditions {
                servo_lag: true,
                ..CellConditions::default()
            },
        )
        .expect("robot");
        for pts in [reach(&spec), zigzag(&spec), circle(&spec)] {
            let theta = spec.encode(&pts);
            let a = executed(&mut plain, &theta);
            let b = executed(&mut lagging, &theta);
            assert_eq!(plain.truth(), lagging.truth());
            let truth = lagging.truth().expect("truth");
            let mut moved: f64 = 0.0;
            for i in 0..spec.waypoints {
                let (a, b) = (a.image[i].expect("seen"), b.image[i].expect("seen"));
                let t = truth.waypoints_px[i].expect("in view");
                moved = moved.max(distance(a, b));
                // The same noise sample on both: the difference is the lag.
                assert!(distance(a, b) < 1.0, "{a:?} {b:?}");
                assert!(distance(b, t) < 1.3, "{b:?} {t:?}");
            }
            assert!(moved > 1e-4, "the executed path is not the commanded one");
        }
        assert_eq!(plain.trials(), lagging.trials());
    }

    #[test]
    fn truth_clearance_measures_the_tool_to_the_obstacles() {
        let mut robot = OfflineRobot::with_defaults(None).expect("defaults");
        let spec = *robot.spec();
        // A straight line along y = 0; the arm starts over (0.65, 0).
        let line: Vec<[f64; 2]> = (0..spec.waypoints)
            .map(|i| [0.5 + 0.25 * i as f64 / (spec.waypoints - 1) as f64, 0.0])
            .collect();
        let theta = spec.encode(&line);
        // Beside the line: 0.1 from its axis, less both 3 cm radii.
        robot
            .set_obstacles(&[TableObstacle {
                center: [0.625, 0.1],
                radius: 0.03,
            }])
            .expect("obstacle");
        executed(&mut robot, &theta);
        let c = robot.truth().expect("truth").clearance_m.expect("obstacle");
        assert!((c - 0.04).abs() < 5e-4, "{c}");
        // On the line: the tool goes through it (its lower end, 0.09 m, is
        // below the 0.12 m top), 6 cm deep at the axis.
        robot
            .set_obstacles(&[TableObstacle {
                center: [0.625, 0.0],
                radius: 0.03,
            }])
            .expect("obstacle");
        executed(&mut robot, &theta);
        let c = robot.truth().expect("truth").clearance_m.expect("obstacle");
        assert!((c + 0.06).abs() < 5e-4, "{c}");
        // Only on the approach: the arm rests at (0.65, 0.3) beside an
        // obstacle 0.37 m from the line and moves away from it to the line's
        // first way point (about (0.5, 0)): 0.07 − 0.05 at the start.
        robot.visit([0.65, 0.3]).expect("visit");
        robot
            .set_obstacles(&[TableObstacle {
                center: [0.65, 0.37],
                radius: 0.02,
            }])
            .expect("obstacle");
        executed(&mut robot, &theta);
        let c = robot.truth().expect("truth").clearance_m.expect("obstacle");
        assert!((c - 0.02).abs() < 1e-6, "{c}");
    }

    #[test]
    fn true_table_point_inverts_the_true_camera() {
        for camera in [
            CameraConfig::default(),
            CameraConfig::default().with_strong_distortion(),
        ] {
            let robot = OfflineRobot::new(
                TrajectorySpec::new([0.625, 0.0]),
                &SimConfig::default(),
                &SceneConfig::default(),
                &camera,
            )
            .expect("robot");
            let z = robot.plane.z();
            for x in [0.45, 0.6, 0.8] {
                for y in [-0.35, 0.0, 0.2, 0.35] {
                    let px = robot
                        .camera()
                        .project(robot.scene.marker_centre([x, y, z]))
                        .expect("in front");
                    let back = robot.true_table_point(px).expect("on the plane");
                    assert!(distance(back, [x, y]) < 1e-9, "{back:?} vs ({x}, {y})");
                }
            }
            // Above the horizon: the ray never comes down to the plane.
            assert_eq!(robot.true_table_point([400.0, -2000.0]), None);
        }
    }

    #[test]
    fn a_tall_obstacle_hides_part_of_a_trajectory() {
        let spec = TrajectorySpec::new([0.625, 0.0]);
        let line: Vec<[f64; 2]> = (0..spec.waypoints)
            .map(|i| [0.45 + 0.3 * i as f64 / (spec.waypoints - 1) as f64, 0.0])
            .collect();
        let theta = spec.encode(&line);
        // Between the camera (at y = −1.5, 0.9 m up) and the line, off the
        // table's workspace: the camera's rays to markers at x < 0.59 pass
        // within 5 cm of its axis about 0.5 m up.
        let obstacle = [TableObstacle {
            center: [0.55, -0.5],
            radius: 0.05,
        }];
        let seen = |height: f64| {
            let mut robot = OfflineRobot::with_conditions(
                spec,
                &SimConfig::default(),
                &SceneConfig::default(),
                &CameraConfig::default(),
                CellConditions {
                    obstacle_height_m: height,
                    ..CellConditions::default()
                },
            )
            .expect("robot");
            robot.set_obstacles(&obstacle).expect("obstacle");
            assert!(robot.scene.obstacles().iter().all(|o| o.height == height));
            let obs = executed(&mut robot, &theta);
            let truth = robot.truth().expect("truth");
            (obs, truth)
        };
        let (low, _) = seen(OBSTACLE_HEIGHT_M);
        assert!(low.complete(), "a 0.12 m obstacle hides nothing");
        let (tall, truth) = seen(0.8);
        let hidden: Vec<usize> = (0..spec.waypoints)
            .filter(|&i| tall.image[i].is_none())
            .collect();
        assert!(
            hidden.len() >= 3 && hidden.len() <= spec.waypoints - 5,
            "hidden {hidden:?}"
        );
        // The hidden ones are the near end of the line, in the obstacle's shadow.
        assert!(hidden.iter().all(|&i| line[i][0] < 0.6), "{hidden:?}");
        // The truth still projects them: occlusion is the camera's business.
        assert!(truth.waypoints_px.iter().all(Option::is_some));
    }

    #[test]
    fn a_nudged_camera_sees_the_same_point_elsewhere() {
        let spec = TrajectorySpec::new([0.625, 0.0]);
        let nudge = CameraNudge::bump(1);
        let mut robot = OfflineRobot::with_conditions(
            spec,
            &SimConfig::default(),
            &SceneConfig::default(),
            &CameraConfig {
                point_noise_std_px: 0.0,
                ..CameraConfig::default()
            },
            CellConditions {
                camera_nudge: Some(nudge),
                ..CellConditions::default()
            },
        )
        .expect("robot");
        let centre = spec.origin;
        let before = robot.visit(centre).expect("visit").expect("seen");
        let again = robot.camera().project(robot.scene.marker_centre([
            centre[0],
            centre[1],
            robot.plane.z(),
        ]));
        assert_eq!(again, Some(before), "one trial: not moved yet");
        let after = robot.visit(centre).expect("visit").expect("seen");
        let moved = distance(before, after);
        assert!(moved > 3.0, "{moved} px");
        // The true table point follows the moved camera.
        let back = robot.true_table_point(after).expect("on the plane");
        assert!(distance(back, centre) < 1e-9);
        // Over the whole workspace, the bump moves the marker by 5–7 px.
        let old = robot.nominal_camera;
        let new = *robot.camera();
        let z = robot.plane.z();
        let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
        for x in [0.45, 0.625, 0.8] {
            for y in [-0.35, 0.0, 0.35] {
                let m = robot.scene.marker_centre([x, y, z]);
                let d = distance(
                    old.project(m).expect("in front"),
                    new.project(m).expect("in front"),
                );
                (lo, hi) = (lo.min(d), hi.max(d));
            }
        }
        println!("the bump moves the marker by {lo:.2}–{hi:.2} px");
        assert!(lo > 6.5 && hi < 8.5, "{lo} {hi}");
        // New conditions put the camera back until their nudge is due.
        robot
            .set_conditions(CellConditions {
                camera_nudge: Some(CameraNudge::bump(10)),
                ..CellConditions::default()
            })
            .expect("conditions");
        assert_eq!(robot.visit(centre).expect("visit"), Some(before));
    }

    #[test]
    fn conditions_are_checked_and_default_to_the_ideal_cell() {
        let robot = OfflineRobot::with_defaults(None).expect("defaults");
        assert_eq!(robot.conditions(), &CellConditions::IDEAL);
        assert_eq!(CellConditions::default(), CellConditions::IDEAL);
        assert_eq!(CellConditions::IDEAL.obstacle_height_m, OBSTACLE_HEIGHT_M);
        let make = |conditions| {
            OfflineRobot::with_conditions(
                TrajectorySpec::new([0.625, 0.0]),
                &SimConfig::default(),
                &SceneConfig::default(),
                &CameraConfig::default(),
                conditions,
            )
        };
        for h in [0.0, -0.1, 2.5, f64::NAN] {
            let e = make(CellConditions {
                obstacle_height_m: h,
                ..CellConditions::default()
            })
            .expect_err("bad height");
            assert!(e.to_string().contains("obstacle height"), "{e}");
        }
        for nudge in [
            CameraNudge::new(0, [200.0, 0.0, 0.0], 0.0),
            CameraNudge::new(0, [0.0; 3], f64::NAN),
            CameraNudge {
                axis: [0.0; 3],
                ..CameraNudge::bump(0)
            },
        ] {
            let e = make(CellConditions {
                camera_nudge: Some(nudge),
                ..CellConditions::default()
            })
            .expect_err("bad nudge");
            assert!(e.to_string().contains("camera nudge"), "{e}");
        }
        // New conditions re-place the obstacles at their height; bad ones
        // change nothing.
        let mut robot = make(CellConditions::default()).expect("robot");
        robot
            .set_obstacles(&[TableObstacle {
                center: [0.6, 0.1],
                radius: 0.03,
            }])
            .expect("obstacle");
        robot
            .set_conditions(CellConditions {
                obstacle_height_m: 0.4,
                ..CellConditions::default()
            })
            .expect("conditions");
        assert_eq!(robot.scene.obstacles()[0].height, 0.4);
        assert!(
            robot
                .set_conditions(CellConditions {
                    obstacle_height_m: 0.0,
                    ..CellConditions::default()
                })
                .is_err()
        );
        assert_eq!(robot.conditions().obstacle_height_m, 0.4);
        assert_eq!(robot.scene.obstacles()[0].height, 0.4);
    }

    #[test]
    fn the_default_control_period_is_the_daemons() {
        let config = mimic_config::DaemonConfig::default();
        assert_eq!(config.period_s(), CONTROL_PERIOD_S);
        assert_eq!(config.sim.servo, SimConfig::default().servo);
    }
}

//! The online robot: trajectories tried on a running `mimicd` through its
//! shared-memory interface, seen through its camera, the way any client sees
//! them.
//!
//! One trial of [`TrialRobot::try_trajectory`] is a plane move (the approach)
//! to the trajectory's first way point, then the trajectory itself as a DCT
//! goal ([`CommandRequest::dct_move`]). The goal's coefficients decode in the
//! daemon to absolute table coordinates, while `θ` is relative to the spec's
//! origin, so the DC coefficient of each axis carries the origin:
//! `a₀ = θ₀ + origin·√N` (the DCT weight of the constant term is `1/√N`); see
//! [`goal_coefficients`].
//!
//! # What the camera saw at each way point
//! Every camera frame published while the goal runs is tracked. The frames
//! carry the control cycle of the measured arm they show; the goal's `started`
//! reply carries the cycle the goal took effect at. The daemon's reference is
//! rebuilt here with the same [`ReferencePath`] (start at the first way point,
//! where the approach left the arm; the `N` way points; the spec's duration):
//! way point `i` is passed at spline time `(i + 1)·step`, and the goal time
//! `tᵢ` of that spline time is found by bisection of the (monotone)
//! [`ReferencePath::spline_time`]. The setpoint of cycle `C + j` of a goal
//! started at cycle `C` is the reference at `(j + 1)·dt`; the simulated servo
//! (second order, critically damped, 40 Hz) follows it with a lag of `2ζ/ω`
//! (8 ms by default), less half a period of the zero-order hold, so the arm is
//! at way point `i` in cycle `C + (tᵢ + lag)/dt` ([`OnlineRobot::camera_delay_s`]).
//! The tracked `(u, v)` is linearly interpolated between the two frames around
//! that cycle (25 Hz frames, 1 kHz cycles), `None` where either frame did not
//! find the marker. This is the moment the offline robot
//! ([`OfflineRobot`](super::OfflineRobot)) samples its fast camera at, so the
//! two report the same points up to tracking noise.
//!
//! The daemon slows a goal down uniformly ([`ReferencePath::stretch`]) when the
//! joint limits require it. The stretch is measured from the state stream: the
//! last cycle in which the goal's setpoint still changed is the end of the
//! (stretched) reference; the ratio to the nominal duration is the factor (the
//! `finished` event, a few settling cycles later, is the fallback when no
//! state samples arrived).
//!
//! # Waiting
//! Every wait is bounded: a command reply by
//! [`OnlineOptions::reply_timeout`], a goal by [`OnlineOptions::goal_timeout`],
//! the camera by [`OnlineOptions::stall_timeout`], and the daemon's liveness is
//! checked every 200 ms, so a daemon that dies mid-trial gives
//! [`RobotError::Gone`] within a fraction of a second. Under the virtual
//! clock the camera stream does not overflow: frames not taken hold the
//! daemon back, so this robot drains the camera before every command.

use std::time::{Duration, Instant};

use mimic_daemon::client::{Client, ClientError};
use mimic_daemon::config::{BackendKind, DaemonConfig};
use mimic_daemon::reference::ReferencePath;
use mimic_daemon::streams::{CameraSubscriber, Frame};
use mimic_shm_types::goal::Rejection;
use mimic_shm_types::{
    AbortReason, CommandReply, CommandRequest, FaultCode, FrameFormat, GoalEvent, GoalEventKind,
    GoalSpace, Joints, Mode, PointStatus, RejectReason, StateSample,
};

use super::offline::OBSTACLE_HEIGHT_M;
use super::robot::{RobotError, TableObstacle, TrialOutcome, TrialRobot};
use super::{Observation, TrajectorySpec};
use crate::perception::{MarkerTracker, RgbImage, TrackerConfig};

/// How often a wait checks that the daemon is alive.
const LIVENESS_PERIOD: Duration = Duration::from_millis(200);
/// Longest single wait for a camera frame inside a goal's loop.
const FRAME_POLL: Duration = Duration::from_millis(2);
/// Frames drained at most before a command (a full buffer is 8).
const MAX_DRAIN: usize = 64;
/// A goal measured this much longer than its nominal reference counts as
/// stretched when only the `finished` event is known (it includes the
/// settling cycles), seconds.
const SETTLE_ALLOWANCE_S: f64 = 0.15;

/// Timeouts and motion options of an [`OnlineRobot`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OnlineOptions {
    /// Duration of a visit and of the approach to a trajectory's first way
    /// point, seconds (the daemon's reference takes a blend longer). Default 1.0.
    pub approach_s: f64,
    /// Longest wait for a command reply. Default 2 s.
    pub reply_timeout: Duration,
    /// Longest wall time one goal may take, approach or trajectory. Default 120 s.
    pub goal_timeout: Duration,
    /// Longest wait without a camera frame while a goal runs. Default 5 s.
    pub stall_timeout: Duration,
    /// Delay from a reference point to the camera seeing the arm there,
    /// seconds; `None`: from the daemon's servo configuration (see
    /// [`OnlineRobot::camera_delay_s`]).
    pub camera_delay_s: Option<f64>,
    /// The marker tracker for rendered frames.
    pub tracker: TrackerConfig,
}

impl Default for OnlineOptions {
    fn default() -> Self {
        Self {
            approach_s: 1.0,
            reply_timeout: Duration::from_secs(2),
            goal_timeout: Duration::from_secs(120),
            stall_timeout: Duration::from_secs(5),
            camera_delay_s: None,
            tracker: TrackerConfig::default(),
        }
    }
}

/// A running `mimicd` as a [`TrialRobot`].
///
/// Holds a [`Client`] and a [`CameraSubscriber`], which are not `Send`:
/// create it on the thread that uses it. Only one client should move the arm
/// while it learns (a goal preempted by another client is an error).
#[derive(Debug)]
pub struct OnlineRobot {
    prefix: String,
    spec: TrajectorySpec,
    options: OnlineOptions,
    config: DaemonConfig,
    client: Client,
    camera: CameraSubscriber,
    tracker: MarkerTracker,
    /// Control period, seconds.
    dt: f64,
    /// Cycles between camera frames.
    frame_every: u64,
    /// See [`OnlineRobot::camera_delay_s`].
    delay_s: f64,
    /// Ids of the obstacles this robot added.
    obstacles: Vec<u64>,
    trials: u64,
    /// See [`OnlineRobot::last_stretch`].
    last_stretch: f64,
    path: Box<ReferencePath>,
    /// The frames of the last goal: cycle and tracked marker.
    track: Vec<(u64, Option<[f64; 2]>)>,
    states: Vec<StateSample>,
}

/// How a goal went, when the daemon took it.
#[derive(Debug, Clone, Copy)]
struct GoalRun {
    /// The cycle the goal took effect at.
    start: u64,
    /// The cycle of its `finished` event.
    finished: u64,
    /// The last cycle its setpoint changed in, if state samples arrived.
    motion_end: Option<u64>,
}

/// The end of a goal.
#[derive(Debug, Clone)]
enum Ran {
    Done(GoalRun),
    /// Refused (rejected before moving, or aborted as unreachable).
    Refused {
        reason: String,
        waypoint: Option<usize>,
        /// The goal was aborted while moving, at this goal time, seconds.
        aborted_at_s: Option<f64>,
    },
}

/// Which frames of a goal to track.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Watch {
    /// None: the goal ends with its `finished` event.
    Nothing,
    /// Every frame from the goal's start until a while after it finished.
    Everything,
}

impl OnlineRobot {
    /// Connects to the `mimicd` of `prefix`: reads its effective
    /// configuration (the workspace: `spec` defaults to
    /// [`TrajectorySpec::new`] about the workspace centre), checks that it is
    /// ready to move, and opens its camera.
    ///
    /// Errors say what to do: [`RobotError::Gone`] when no daemon serves the
    /// prefix, [`RobotError::Faulted`] when it is e-stopped or faulted,
    /// [`RobotError::Camera`] when it publishes no camera.
    pub fn connect(
        prefix: &str,
        spec: Option<TrajectorySpec>,
        options: OnlineOptions,
    ) -> Result<Self, RobotError> {
        if !(options.approach_s.is_finite() && options.approach_s > 0.0) {
            return Err(RobotError::Other(format!(
                "approach_s = {} must be positive",
                options.approach_s
            )));
        }
        let mut client = Client::connect(prefix).map_err(|e| client_error(prefix, e))?;
        let text = client
            .config_text(options.reply_timeout)
            .map_err(|e| client_error(prefix, e))?;
        let config = DaemonConfig::from_toml(&text).map_err(|e| {
            RobotError::Other(format!(
                "the configuration of mimicd on prefix '{prefix}' cannot be read ({e}): \
                 build mimic-learner against the daemon's version"
            ))
        })?;
        let spec = spec.unwrap_or_else(|| TrajectorySpec::new(config.scene.workspace.centre()));
        spec.validate()
            .map_err(|e| RobotError::Other(e.to_string()))?;
        let state = client
            .latest_state(options.reply_timeout)
            .map_err(|e| client_error(prefix, e))?;
        check_mode(prefix, &state)?;
        let camera = CameraSubscriber::open(prefix).map_err(|e| match e {
            // Without a camera service the subscriber cannot tell a missing
            // camera from a missing daemon; the command service can.
            ClientError::NoDaemon { .. } if Client::connect(prefix).is_err() => {
                client_error(prefix, e)
            }
            ClientError::NoDaemon { .. } => RobotError::Camera(format!(
                "mimicd on prefix '{prefix}' publishes no camera: run it with the sim \
                 backend (`mimicd --backend sim --prefix {prefix}`), whose camera is on"
            )),
            other => RobotError::Camera(format!(
                "cannot open the camera of mimicd on prefix '{prefix}' ({other}): \
                 run mimicd with the sim backend, whose camera is on, and close \
                 other camera clients (mimic track, mimic record) if there are too many"
            )),
        })?;
        let tracker = MarkerTracker::new(options.tracker)
            .map_err(|e| RobotError::Other(format!("marker tracker: {e}")))?;
        let delay_s = options
            .camera_delay_s
            .unwrap_or_else(|| servo_delay_s(&config));
        let dt = config.period_s();
        let frame_every = mimic_daemon::camera::cycles_per_frame(config.rate_hz, &config.camera);
        tracing::info!(
            prefix,
            origin = ?spec.origin,
            waypoints = spec.waypoints,
            coefficients = spec.coefficients,
            delay_ms = delay_s * 1e3,
            "online robot connected"
        );
        Ok(Self {
            prefix: prefix.to_owned(),
            spec,
            options,
            config,
            client,
            camera,
            tracker,
            dt,
            frame_every,
            delay_s,
            obstacles: Vec::new(),
            trials: 0,
            last_stretch: 1.0,
            path: Box::default(),
            track: Vec::new(),
            states: Vec::new(),
        })
    }

    /// The daemon's effective configuration, as read at connection.
    pub fn daemon_config(&self) -> &DaemonConfig {
        &self.config
    }

    /// The prefix of the daemon.
    pub fn prefix(&self) -> &str {
        &self.prefix
    }

    /// The delay from the reference passing a point to the camera seeing the
    /// arm there, seconds: the option, or the simulated servo's lag behind a
    /// moving setpoint, `2ζ/ω`, less half a control period (the setpoint of a
    /// cycle is the reference at the end of that cycle, held over it).
    pub fn camera_delay_s(&self) -> f64 {
        self.delay_s
    }

    /// How much the daemon slowed the last executed trajectory down to keep
    /// to the joint limits (1: not at all), as measured.
    pub fn last_stretch(&self) -> f64 {
        self.last_stretch
    }

    /// The ids of the obstacles this robot placed, in the daemon's scene.
    pub fn obstacle_ids(&self) -> &[u64] {
        &self.obstacles
    }

    fn gone(&self, doing: &str) -> RobotError {
        let p = &self.prefix;
        RobotError::Gone(format!(
            "mimicd on prefix '{p}' went away while {doing} (start it again: mimicd --prefix {p})"
        ))
    }

    fn error(&self, e: ClientError) -> RobotError {
        client_error(&self.prefix, e)
    }

    /// Takes every waiting frame and event, so that the daemon (held back by
    /// an unread camera under the virtual clock) runs and nothing old is read
    /// as new.
    fn drain(&mut self) -> Result<(), RobotError> {
        for _ in 0..MAX_DRAIN {
            if self
                .camera
                .next_frame(Duration::ZERO)
                .map_err(|e| self.error(e))?
                .is_none()
            {
                break;
            }
        }
        while self
            .client
            .next_event(Duration::ZERO)
            .map_err(|e| self.error(e))?
            .is_some()
        {}
        self.states.clear();
        self.client
            .drain_states(&mut self.states)
            .map_err(|e| self.error(e))?;
        Ok(())
    }

    /// Sends `req` (after draining) and waits for the reply.
    fn request(&mut self, req: &CommandRequest) -> Result<CommandReply, RobotError> {
        self.drain()?;
        self.client
            .request(req, self.options.reply_timeout)
            .map_err(|e| self.error(e))
    }

    /// A rejection of a move: a refusal (the content), or an error (the
    /// daemon's state, the protocol).
    fn refusal(&self, rejection: Rejection) -> Result<(String, Option<usize>), RobotError> {
        let p = &self.prefix;
        let reason = rejection.reason;
        match reason {
            RejectReason::Unreachable
            | RejectReason::JointLimit
            | RejectReason::OutOfRange
            | RejectReason::NonFinite => Ok((
                reason.describe().to_owned(),
                rejection.index.map(|i| i as usize),
            )),
            RejectReason::Estopped | RejectReason::Faulted | RejectReason::StillBraking => {
                Err(RobotError::Faulted(format!(
                    "mimicd on prefix '{p}' refused the move: {}; check the arm, then run \
                     `mimic --prefix {p} reset`",
                    reason.describe()
                )))
            }
            RejectReason::ShuttingDown => Err(self.gone("shutting down")),
            other => Err(RobotError::Other(format!(
                "mimicd on prefix '{p}' rejected the move ({other}): {}",
                other.describe()
            ))),
        }
    }

    /// Runs one goal to its end, tracking the frames `watch` asks for into
    /// `self.track`. `self.path` must hold the goal's reference when a
    /// mid-goal abort should name a way point.
    fn run_goal(&mut self, req: &CommandRequest, watch: Watch) -> Result<Ran, RobotError> {
        let reply = self.request(req)?;
        if let Err(rejection) = reply.outcome() {
            let (reason, waypoint) = self.refusal(rejection)?;
            return Ok(Ran::Refused {
                reason,
                waypoint,
                aborted_at_s: None,
            });
        }
        let goal_id = reply.goal_id;
        let start = reply.cycle;
        self.track.clear();
        let extra = (self.delay_s.max(0.0) / self.dt).ceil() as u64 + 1;
        let begun = Instant::now();
        let mut last_frame_at = begun;
        let mut last_alive = begun;
        let mut finished: Option<u64> = None;
        let mut last_frame: Option<u64> = None;
        let mut previous: Option<Joints> = None;
        let mut motion_end: Option<u64> = None;
        loop {
            while let Some(event) = self
                .client
                .next_event(Duration::ZERO)
                .map_err(|e| self.error(e))?
            {
                if event.goal_id != goal_id {
                    continue;
                }
                match event.kind() {
                    Some(GoalEventKind::Finished) => finished = Some(event.cycle),
                    Some(GoalEventKind::Aborted) => return self.aborted(&event, start),
                    _ => {}
                }
            }
            self.states.clear();
            self.client
                .drain_states(&mut self.states)
                .map_err(|e| self.error(e))?;
            for s in &self.states {
                if s.cycle < start || s.goal_id != goal_id {
                    continue;
                }
                if previous.is_some_and(|p| p != s.setpoint) {
                    motion_end = Some(s.cycle);
                }
                previous = Some(s.setpoint);
            }
            if let Some(f) = finished {
                let done = match watch {
                    Watch::Nothing => true,
                    Watch::Everything => last_frame.is_some_and(|c| c >= f + extra),
                };
                if done {
                    return Ok(Ran::Done(GoalRun {
                        start,
                        finished: f,
                        motion_end,
                    }));
                }
            }
            let now = Instant::now();
            if let Some(frame) = self
                .camera
                .next_frame(FRAME_POLL)
                .map_err(|e| self.error(e))?
            {
                last_frame_at = now;
                if frame.header.cycle >= start && watch == Watch::Everything {
                    let seen = self.look(&frame);
                    self.track.push((frame.header.cycle, seen));
                    last_frame = Some(frame.header.cycle);
                }
            }
            if now.duration_since(last_alive) >= LIVENESS_PERIOD {
                last_alive = now;
                if !self.camera.daemon_alive() {
                    return Err(self.gone("a goal ran"));
                }
            }
            if now.duration_since(last_frame_at) >= self.options.stall_timeout {
                return Err(RobotError::Timeout(format!(
                    "no camera frame from mimicd on prefix '{}' for {:?} while goal {goal_id} ran",
                    self.prefix, self.options.stall_timeout
                )));
            }
            if now.duration_since(begun) >= self.options.goal_timeout {
                return Err(RobotError::Timeout(format!(
                    "goal {goal_id} on prefix '{}' did not finish within {:?}",
                    self.prefix, self.options.goal_timeout
                )));
            }
        }
    }

    /// A goal's `aborted` event as a refusal or an error.
    fn aborted(&mut self, event: &GoalEvent, start: u64) -> Result<Ran, RobotError> {
        let p = self.prefix.clone();
        let t = event.cycle.saturating_sub(start) as f64 * self.dt;
        match event.reason() {
            Some(AbortReason::Unreachable) => {
                let segment = (self.path.spline_time(t) / self.path.step()) as usize;
                let waypoint = segment.min(self.path.waypoint_count().saturating_sub(1));
                Ok(Ran::Refused {
                    reason: format!(
                        "the path left the arm's reach while moving (aborted {t:.3} s into the goal)"
                    ),
                    waypoint: Some(waypoint),
                    aborted_at_s: Some(t),
                })
            }
            Some(AbortReason::Estopped) | Some(AbortReason::Fault) => {
                Err(RobotError::Faulted(format!(
                    "mimicd on prefix '{p}' was {} during a trial: check the arm, then run \
                     `mimic --prefix {p} reset`",
                    if event.reason() == Some(AbortReason::Fault) {
                        "faulted"
                    } else {
                        "e-stopped"
                    }
                )))
            }
            Some(AbortReason::Shutdown) => Err(self.gone("shutting down during a trial")),
            other => Err(RobotError::Other(format!(
                "goal {} on prefix '{p}' was aborted ({}): another client moved or stopped \
                 the arm; only one client may drive it while it learns",
                event.goal_id,
                other.map_or("unknown reason", |r| r.name())
            ))),
        }
    }

    /// The marker in one frame, `None` when not found.
    fn look(&mut self, frame: &Frame) -> Option<[f64; 2]> {
        let h = &frame.header;
        match h.format() {
            Some(FrameFormat::Rgb8) => {
                let image = RgbImage::new(
                    h.width as usize,
                    h.height as usize,
                    h.stride as usize,
                    &frame.pixels,
                )
                .ok()?;
                self.tracker.track(&image).position()
            }
            Some(FrameFormat::Point) => (h.point_status() == Some(PointStatus::Visible)
                && h.point_u.is_finite()
                && h.point_v.is_finite())
            .then_some([h.point_u, h.point_v]),
            None => None,
        }
    }

    /// The marker at rest after the last goal (`self.track` holds its frames).
    fn at_rest(&self, run: &GoalRun) -> Option<[f64; 2]> {
        self.track
            .iter()
            .find(|(c, _)| *c > run.finished)
            .and_then(|(_, seen)| *seen)
    }

    /// Loads the reference of a goal through `points` from `points[0]`.
    fn load_path(&mut self, points: &[[f64; 2]]) {
        let as_joints = |p: &[f64; 2]| [p[0], p[1], 0.0, 0.0, 0.0, 0.0];
        let waypoints: Vec<Joints> = points.iter().map(as_joints).collect();
        let start = points.first().map_or([0.0; 6], as_joints);
        self.path.load(&start, &waypoints, self.spec.duration_s);
    }

    /// The stretch factor of the last goal (1 if not slowed down), from its
    /// measured duration; `self.path` holds the nominal reference.
    fn stretch_factor(&self, run: &GoalRun) -> f64 {
        let nominal = self.path.duration();
        if nominal <= 0.0 {
            return 1.0;
        }
        // The setpoint of cycle start + j is the reference at (j + 1) dt.
        if let Some(end) = run.motion_end {
            let measured = (end.saturating_sub(run.start) + 1) as f64 * self.dt;
            return if measured > nominal + 2.0 * self.dt {
                measured / nominal
            } else {
                1.0
            };
        }
        let measured = run.finished.saturating_sub(run.start) as f64 * self.dt;
        if measured > nominal + SETTLE_ALLOWANCE_S {
            measured / nominal
        } else {
            1.0
        }
    }
}

impl TrialRobot for OnlineRobot {
    fn spec(&self) -> &TrajectorySpec {
        &self.spec
    }

    fn visit(&mut self, xy: [f64; 2]) -> Result<Option<[f64; 2]>, RobotError> {
        let req = CommandRequest::plane_move(
            self.client.next_request_id(),
            self.options.approach_s,
            &[xy],
        )
        .map_err(|r| {
            RobotError::Other(format!(
                "the table point {xy:?} cannot be visited: {}",
                r.reason.describe()
            ))
        })?;
        self.trials += 1;
        self.load_path(&[xy]);
        match self.run_goal(&req, Watch::Everything)? {
            Ran::Done(run) => Ok(self.at_rest(&run)),
            Ran::Refused { reason, .. } => Err(RobotError::Other(format!(
                "the table point ({:.3}, {:.3}) m cannot be visited: {reason}",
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
        let points = self.spec.decode(theta);
        let [xs, ys] = goal_coefficients(&self.spec, theta);
        let approach = CommandRequest::plane_move(
            self.client.next_request_id(),
            self.options.approach_s,
            &points[..1],
        );
        let goal = CommandRequest::dct_move(
            self.client.next_request_id(),
            GoalSpace::Plane,
            self.spec.duration_s,
            self.spec.waypoints,
            &[&xs, &ys],
        );
        self.trials += 1;
        // A request the contract itself refuses (e.g. a way point 1 km away).
        let approach = match approach {
            Ok(req) => req,
            Err(r) => {
                let (reason, _) = self.refusal(r)?;
                return Ok(TrialOutcome::Refused {
                    reason,
                    waypoint: Some(0),
                });
            }
        };
        let goal = match goal {
            Ok(req) => req,
            Err(r) => {
                let (reason, waypoint) = self.refusal(r)?;
                return Ok(TrialOutcome::Refused { reason, waypoint });
            }
        };
        self.load_path(&points[..1]);
        if let Ran::Refused { reason, .. } = self.run_goal(&approach, Watch::Nothing)? {
            return Ok(TrialOutcome::Refused {
                reason: format!("the approach to way point 0: {reason}"),
                waypoint: Some(0),
            });
        }
        self.load_path(&points);
        let run = match self.run_goal(&goal, Watch::Everything)? {
            Ran::Done(run) => run,
            Ran::Refused {
                reason,
                waypoint,
                aborted_at_s,
            } => {
                tracing::debug!(?waypoint, ?aborted_at_s, %reason, "trajectory refused");
                return Ok(TrialOutcome::Refused { reason, waypoint });
            }
        };
        let factor = self.stretch_factor(&run);
        self.last_stretch = factor;
        if factor > 1.0 {
            tracing::debug!(factor, "the daemon slowed the trajectory down");
            self.path.stretch(factor);
        }
        let start = run.start as f64;
        let image = (0..points.len())
            .map(|i| {
                let t = goal_time_at(&self.path, (i + 1) as f64 * self.path.step());
                let cycle = start + (t + self.delay_s) / self.dt;
                sample_track(&self.track, cycle, 2 * self.frame_every)
            })
            .collect();
        Ok(TrialOutcome::Executed(Observation { image }))
    }

    fn set_obstacles(&mut self, obstacles: &[TableObstacle]) -> Result<(), RobotError> {
        let old = std::mem::take(&mut self.obstacles);
        for id in old {
            let req = CommandRequest::remove_obstacle(self.client.next_request_id(), id);
            let reply = self.request(&req)?;
            match reply.outcome() {
                // Someone else removed it already: it is gone either way.
                Ok(())
                | Err(Rejection {
                    reason: RejectReason::UnknownObstacle,
                    ..
                }) => {}
                Err(r) => {
                    return Err(RobotError::Other(format!(
                        "removing obstacle {id}: {}",
                        r.reason.describe()
                    )));
                }
            }
        }
        for o in obstacles {
            let req = CommandRequest::add_obstacle(
                self.client.next_request_id(),
                o.center[0],
                o.center[1],
                o.radius,
                OBSTACLE_HEIGHT_M,
            )
            .map_err(|r| RobotError::Other(format!("obstacle {o:?}: {}", r.reason.describe())))?;
            let reply = self.request(&req)?;
            reply.outcome().map_err(|r| {
                RobotError::Other(format!("obstacle {o:?}: {}", r.reason.describe()))
            })?;
            self.obstacles.push(reply.goal_id);
        }
        tracing::debug!(ids = ?self.obstacles, "obstacles placed");
        Ok(())
    }

    fn trials(&self) -> u64 {
        self.trials
    }
}

/// The DCT goal's coefficients of `theta` (x, then y): `theta`'s, with the
/// DC coefficient of each axis offset by `origin·√N`, so that the goal decodes
/// in the daemon to the absolute way points `spec.decode(theta)`.
///
/// `theta` must have `spec.dim()` entries (missing ones count as zero).
pub fn goal_coefficients(spec: &TrajectorySpec, theta: &[f64]) -> [Vec<f64>; 2] {
    let m = spec.coefficients;
    let root_n = (spec.waypoints as f64).sqrt();
    let axis = |a: usize| {
        let mut c: Vec<f64> = (0..m)
            .map(|k| theta.get(a * m + k).copied().unwrap_or(0.0))
            .collect();
        if let Some(dc) = c.first_mut() {
            *dc += spec.origin[a] * root_n;
        }
        c
    };
    [axis(0), axis(1)]
}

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

/// The marker at (fractional) `cycle`, linearly interpolated between the two
/// tracked frames around it (`track` in cycle order); `None` when either was
/// not found, or there is no frame on one side within `max_gap` cycles.
pub fn sample_track(
    track: &[(u64, Option<[f64; 2]>)],
    cycle: f64,
    max_gap: u64,
) -> Option<[f64; 2]> {
    let after = track.iter().position(|(c, _)| *c as f64 >= cycle)?;
    let (cb, b) = track[after];
    if cb as f64 == cycle {
        return b;
    }
    let (ca, a) = *track.get(after.checked_sub(1)?)?;
    if cb - ca > max_gap {
        return None;
    }
    let (a, b) = (a?, b?);
    let f = (cycle - ca as f64) / (cb - ca) as f64;
    Some([a[0] + f * (b[0] - a[0]), a[1] + f * (b[1] - a[1])])
}

/// The simulated servo's delay behind a moving setpoint, seconds: `2ζ/ω`
/// (a critically damped second-order lag's delay for a ramp), less half a
/// control period (the zero-order hold of a setpoint that is the reference at
/// the end of its cycle). For the UDP backend the configured servo model
/// stands in for the arm's (it is what `mimic-hw-emulator` runs; a real arm's
/// delay should be measured and configured).
pub fn servo_delay_s(config: &DaemonConfig) -> f64 {
    match config.backend {
        BackendKind::Sim | BackendKind::Udp => {
            let servo = &config.sim.servo;
            let omega = servo.natural_frequency();
            let lag = if omega > 0.0 {
                2.0 * servo.damping / omega
            } else {
                0.0
            };
            lag - 0.5 * config.period_s()
        }
    }
}

/// Whether the daemon can move: not e-stopped, not faulted.
fn check_mode(prefix: &str, state: &StateSample) -> Result<(), RobotError> {
    match Mode::from_code(state.mode) {
        Some(Mode::Estopped) | Some(Mode::Faulted) => {
            let fault = FaultCode::from_code(state.fault).map_or("unknown", |f| f.name());
            let mode = Mode::from_code(state.mode).map_or("unknown", |m| m.name());
            Err(RobotError::Faulted(format!(
                "mimicd on prefix '{prefix}' is {mode} (fault: {fault}): check the arm, then run \
                 `mimic --prefix {prefix} reset`"
            )))
        }
        _ => Ok(()),
    }
}

/// A client failure as a robot error that says what to do.
fn client_error(prefix: &str, e: ClientError) -> RobotError {
    match e {
        ClientError::NoDaemon { .. } => RobotError::Gone(format!(
            "no mimicd is running with prefix '{prefix}': start mimicd --prefix {prefix}"
        )),
        ClientError::Timeout { .. } => {
            RobotError::Timeout(format!("mimicd on prefix '{prefix}': {e}"))
        }
        other => RobotError::Other(format!("mimicd on prefix '{prefix}': {other}")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mimic_shm_types::{Command, MAX_WAYPOINTS, dct};

    fn curved(spec: &TrajectorySpec) -> Vec<f64> {
        (0..spec.dim())
            .map(|i| 0.04 * ((i as f64 * 1.3).sin() + 0.2))
            .collect()
    }

    #[test]
    fn the_goal_decodes_in_the_daemon_to_the_specs_way_points() {
        for origin in [[0.625, 0.0], [0.5, -0.2], [0.0, 0.0]] {
            let spec = TrajectorySpec::new(origin);
            for theta in [spec.null(), curved(&spec)] {
                let expected = spec.decode(&theta);
                let [xs, ys] = goal_coefficients(&spec, &theta);
                // The DCT itself...
                let mut x = vec![0.0; spec.waypoints];
                let mut y = vec![0.0; spec.waypoints];
                dct::decode(&xs, &mut x);
                dct::decode(&ys, &mut y);
                // ... and the daemon's own decoding of the request.
                let req = CommandRequest::dct_move(
                    1,
                    GoalSpace::Plane,
                    spec.duration_s,
                    spec.waypoints,
                    &[&xs, &ys],
                )
                .unwrap();
                let Ok(Command::Move(goal)) = req.validate() else {
                    panic!("not a valid move");
                };
                let mut out = [[0.0; 6]; MAX_WAYPOINTS];
                assert_eq!(goal.write_waypoints(&mut out), spec.waypoints);
                for (i, p) in expected.iter().enumerate() {
                    for (got, axis) in [(x[i], 0), (y[i], 1), (out[i][0], 0), (out[i][1], 1)] {
                        assert!(
                            (got - p[axis]).abs() < 1e-12,
                            "origin {origin:?} way point {i} axis {axis}: {got} vs {}",
                            p[axis]
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn way_point_times_find_the_way_points_on_the_reference() {
        let spec = TrajectorySpec::new([0.625, 0.0]);
        let points = spec.decode(&curved(&spec));
        let mut path = ReferencePath::default();
        let as_joints = |p: &[f64; 2]| [p[0], p[1], 0.0, 0.0, 0.0, 0.0];
        let wp: Vec<Joints> = points.iter().map(as_joints).collect();
        path.load(&wp[0], &wp, spec.duration_s);
        for factor in [1.0, 1.7] {
            if factor > 1.0 {
                path.stretch(factor);
            }
            let mut previous = -1.0;
            for (i, p) in points.iter().enumerate() {
                let t = goal_time_at(&path, (i + 1) as f64 * path.step());
                assert!(t > previous && t <= path.duration() + 1e-9, "{i}: {t}");
                previous = t;
                let (q, _, _) = path.sample(t);
                assert!(
                    (q[0] - p[0]).abs() < 1e-9 && (q[1] - p[1]).abs() < 1e-9,
                    "factor {factor} way point {i} at {t} s: {q:?} vs {p:?}"
                );
            }
            // Between the blends the warp is a shift by half a blend.
            let t = goal_time_at(&path, 10.0 * path.step());
            assert!((t - (10.0 * path.step() + 0.5 * path.blend())).abs() < 1e-9);
        }
    }

    #[test]
    fn the_track_is_interpolated_between_the_frames_around_a_moment() {
        let track = vec![
            (40, Some([100.0, 200.0])),
            (80, Some([140.0, 180.0])),
            (120, None),
            (160, Some([200.0, 100.0])),
            (400, Some([0.0, 0.0])),
        ];
        assert_eq!(sample_track(&track, 50.0, 80), Some([110.0, 195.0]));
        assert_eq!(sample_track(&track, 80.0, 80), Some([140.0, 180.0]));
        // A frame around the moment did not find the marker.
        assert_eq!(sample_track(&track, 100.0, 80), None);
        assert_eq!(sample_track(&track, 130.0, 80), None);
        // Before the first frame, after the last, across lost frames.
        assert_eq!(sample_track(&track, 10.0, 80), None);
        assert_eq!(sample_track(&track, 500.0, 80), None);
        assert_eq!(sample_track(&track, 200.0, 80), None);
    }

    #[test]
    fn the_default_servo_delays_the_camera_by_seven_and_a_half_milliseconds() {
        let d = servo_delay_s(&DaemonConfig::default());
        let expected = 2.0 / (2.0 * std::f64::consts::PI * 40.0) - 0.0005;
        assert!(
            (d - expected).abs() < 1e-12 && (d - 0.007458).abs() < 1e-5,
            "{d}"
        );
    }

    #[test]
    fn no_daemon_says_how_to_start_one() {
        let err =
            OnlineRobot::connect("no-such-mimicd-online-test", None, OnlineOptions::default())
                .unwrap_err();
        let text = err.to_string();
        assert!(matches!(err, RobotError::Gone(_)), "{err:?}");
        assert!(
            text.contains("start mimicd --prefix no-such-mimicd-online-test"),
            "{text}"
        );
    }
}

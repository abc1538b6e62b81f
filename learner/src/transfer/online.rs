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
//! The camera frames published while the goal runs are tracked. The frames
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
//! The last way point is where the reference comes to rest, and its moment
//! falls a few cycles after the goal's `finished` event. Rather than wait for
//! the next frame (the daemon idles between goals; under the virtual clock an
//! idle cycle takes a whole period of wall time), the robot takes the last
//! frame before that moment when the arm was already there: the frame shows
//! the arm after the goal settled, or the rebuilt reference moved less than
//! [`REST_TOLERANCE_M`] from the arm's moment in that frame to its end. Only
//! when neither holds does it wait for the next frame.
//!
//! # How frames are tracked ([`Tracking`])
//! By default ([`Tracking::Window`]) each frame of a goal is read where it lies
//! in shared memory (no copy) and the marker is searched in a window around
//! where the last two frames saw it, the whole image when the window does not
//! show it whole ([`WindowTracker`]); frames of the approach and between goals
//! are taken and dropped without being read. In image mode the marker is
//! always found in rendered pixels. [`Tracking::WholeFrames`] is the robot as
//! it was before window tracking: every frame copied out and searched whole, the
//! goal's end waited for with the next frame; it is kept for comparison (and
//! for scenes with other marker-coloured things, which only a whole frame
//! shows as ambiguous).
//!
//! When `mimicd` runs its camera in the fast mode (`[camera] mode = "fast"` in
//! its configuration), its frames carry the projected marker point (with the
//! camera's point noise and honest visibility) instead of pixels, and nothing
//! is tracked: [`OnlineRobot::observation_mode`] says which the robot
//! observed through.
//!
//! # The truth, for judging
//! With the sim backend, the state stream's measured flange (`ee`) is the
//! simulator's true flange. The robot keeps it for the last trial (approach
//! and trajectory) and reports [`TrialRobot::truth`] from it, with a camera
//! and a scene built from the daemon's configuration and scene;
//! [`TrialRobot::true_table_point`] intersects the daemon camera's pixel ray
//! with the marker plane. Neither is ever used to learn.
//!
//! # Waiting
//! Every wait is bounded: a command reply by
//! [`OnlineOptions::reply_timeout`], a goal by [`OnlineOptions::goal_timeout`],
//! the camera by [`OnlineOptions::stall_timeout`], and the daemon's liveness is
//! checked every 200 ms, so a daemon that dies mid-trial gives
//! [`RobotError::Gone`] within a fraction of a second. Under the virtual
//! clock the camera stream does not overflow: frames not taken hold the
//! daemon back, so this robot takes every frame while a goal runs and drains
//! the camera before every command.

use std::time::{Duration, Instant};

use mimic_client::streams::{CameraSubscriber, Frame};
use mimic_client::{Client, ClientError};
use mimic_config::{BackendKind, DaemonConfig};
use mimic_shm_types::ReferencePath;
use mimic_shm_types::Rejection;
use mimic_shm_types::{
    AbortReason, CommandReply, CommandRequest, FaultCode, FrameFormat, FrameHeader, GoalEvent,
    GoalEventKind, GoalSpace, Joints, Mode, PointStatus, RejectReason, StateSample,
};
use mimic_sim::{Camera, CameraMode, Scene};

use super::robot::{
    APPROACH_KEEP_M, OBSTACLE_HEIGHT_M, RobotError, TableObstacle, TrialOutcome, TrialRobot, Truth,
    fence_refusal, goal_time_at, transit_via,
};
use super::{TrajectorySpec, TrialObservation};
use crate::perception::{
    MarkerTracker, RgbImage, TrackerConfig, WindowConfig, WindowCounts, WindowTracker,
};

/// How often a wait checks that the daemon is alive.
const LIVENESS_PERIOD: Duration = Duration::from_millis(200);
/// Longest single wait for a camera frame inside a goal's loop.
const FRAME_POLL: Duration = Duration::from_millis(2);
/// Frames drained at most before a command (a full buffer is 8).
const MAX_DRAIN: usize = 64;
/// Sleep of a goal's loop when no frame or event arrived
/// ([`Tracking::Window`]): short, because under the virtual clock the daemon
/// runs a cycle in a few microseconds (a frame every 0.1–0.2 ms) and waits
/// once the camera's buffer (8 frames) is full; long enough that the loop
/// costs the learner about a millisecond of CPU per trial.
const IDLE_POLL: Duration = Duration::from_micros(200);
/// Frames taken at most in one pass of a goal's loop (a full buffer is 8).
const FRAMES_PER_PASS: usize = 16;
/// How far, metres, the reference may still move after a frame's moment for
/// that frame to stand for the arm at the end of the goal (0.1 mm: about
/// 0.05 px with the default camera).
pub const REST_TOLERANCE_M: f64 = 1e-4;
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
    /// Which frames are tracked, and how. Default [`Tracking::Window`].
    pub tracking: Tracking,
    /// The window of [`Tracking::Window`].
    pub window: WindowConfig,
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
            tracking: Tracking::default(),
            window: WindowConfig::default(),
        }
    }
}

/// How an [`OnlineRobot`] reads the camera (see the [module docs](self)).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Tracking {
    /// The frames of a goal read in shared memory, the marker searched in a
    /// window around its predicted position (the whole image as the
    /// fallback); other frames dropped unread; the last way point from the
    /// last frame at rest. The default.
    #[default]
    Window,
    /// Every frame of a goal copied out and searched whole, and the goal's
    /// end waited for with the first frame after it settled: the robot before
    /// window tracking, slower, kept to compare with.
    WholeFrames,
}

/// Camera frames an [`OnlineRobot`] took since it connected.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FrameCounts {
    /// Rendered frames whose marker was found whole in the predicted window.
    pub window: u64,
    /// Rendered frames searched whole (no prediction, the window did not find
    /// the marker, or [`Tracking::WholeFrames`]).
    pub whole: u64,
    /// Fast-mode frames read (the daemon's projected point, nothing tracked).
    pub points: u64,
    /// Frames taken and dropped unread (approach, between goals).
    pub dropped: u64,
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
    /// The marker tracker, inside its window follower.
    follower: WindowTracker,
    /// Frames searched whole by [`Tracking::WholeFrames`].
    whole_frames: u64,
    /// Fast-mode frames and frames dropped unread, see [`FrameCounts`].
    points: u64,
    dropped: u64,
    /// See [`OnlineRobot::observation_mode`].
    observed: &'static str,
    /// The daemon's camera and scene (sim backend only), for the truth.
    truth_camera: Option<Camera>,
    scene: Option<Scene>,
    /// Whether the states of the running trial are kept in `flange`.
    recording: bool,
    /// The measured flange of every state sample of the last trial
    /// (approach and trajectory): cycle and position, metres.
    flange: Vec<(u64, [f64; 3])>,
    /// The flange's table position in the latest state sample received,
    /// metres: where an approach starts from.
    at: Option<[f64; 2]>,
    /// The way point moments (fractional cycles) of the last executed
    /// trajectory; empty when it was refused.
    moments: Vec<f64>,
    /// Control period, seconds.
    dt: f64,
    /// Cycles between camera frames.
    frame_every: u64,
    /// See [`OnlineRobot::camera_delay_s`].
    delay_s: f64,
    /// Ids of the obstacles this robot added.
    obstacles: Vec<u64>,
    /// The obstacles this robot placed, for routing its approach moves.
    placed: Vec<TableObstacle>,
    trials: u64,
    /// See [`OnlineRobot::last_stretch`].
    last_stretch: f64,
    path: Box<ReferencePath>,
    /// The frames of the last goal: cycle and tracked marker.
    track: Vec<(u64, Option<[f64; 2]>)>,
    states: Vec<StateSample>,
}

/// How a goal went, when the daemon took it.
#[derive(Debug, Clone, Copy, Default)]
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
    /// Every frame from the goal's start until the first one a while after it
    /// finished (the marker at rest).
    Rest,
    /// Every frame from the goal's start until the last way point's moment is
    /// covered (see the [module docs](self)).
    Trajectory,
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
        let follower = WindowTracker::new(tracker, options.window)
            .map_err(|e| RobotError::Other(format!("marker window: {e}")))?;
        let sim = config.backend == BackendKind::Sim;
        let truth_camera = sim.then(|| Camera::new(&config.camera).ok()).flatten();
        let scene = if sim {
            let sample = client
                .scene(options.reply_timeout)
                .map_err(|e| client_error(prefix, e))?;
            mimic_sim::scene_from_sample(&config.scene, &sample)
        } else {
            None
        };
        let observed = match config.camera.mode {
            CameraMode::Render => "image",
            CameraMode::Fast => "fast",
        };
        let delay_s = options
            .camera_delay_s
            .unwrap_or_else(|| servo_delay_s(&config));
        let dt = config.period_s();
        let frame_every = config.camera.cycles_per_frame(config.rate_hz);
        tracing::info!(
            prefix,
            origin = ?spec.origin,
            waypoints = spec.waypoints,
            coefficients = spec.coefficients,
            delay_ms = delay_s * 1e3,
            observation = observed,
            tracking = ?options.tracking,
            "online robot connected"
        );
        Ok(Self {
            prefix: prefix.to_owned(),
            spec,
            options,
            config,
            client,
            camera,
            follower,
            whole_frames: 0,
            points: 0,
            dropped: 0,
            observed,
            truth_camera,
            scene,
            recording: false,
            flange: Vec::new(),
            at: None,
            moments: Vec::new(),
            dt,
            frame_every,
            delay_s,
            obstacles: Vec::new(),
            placed: Vec::new(),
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

    /// What the robot observes the marker through: `"image"` when the
    /// daemon's camera renders frames and the marker is tracked in their
    /// pixels, `"fast"` when it runs in its fast mode (`[camera] mode =
    /// "fast"` in mimicd's configuration) and publishes the projected marker
    /// point instead. From the configuration at connection, then from the
    /// frames as they arrive.
    pub fn observation_mode(&self) -> &'static str {
        self.observed
    }

    /// How it reads the camera ([`OnlineOptions::tracking`]).
    pub fn tracking(&self) -> Tracking {
        self.options.tracking
    }

    /// The camera frames taken since connection, by how they were read.
    pub fn frame_counts(&self) -> FrameCounts {
        let WindowCounts { window, whole } = self.follower.counts();
        FrameCounts {
            window,
            whole: whole + self.whole_frames,
            points: self.points,
            dropped: self.dropped,
        }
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
            let taken = match self.options.tracking {
                Tracking::WholeFrames => self
                    .camera
                    .next_frame(Duration::ZERO)
                    .map_err(|e| self.error(e))?
                    .is_some(),
                Tracking::Window => self
                    .camera
                    .with_next_frame(Duration::ZERO, |_, _| ())
                    .map_err(|e| self.error(e))?
                    .is_some(),
            };
            if !taken {
                break;
            }
            self.dropped += 1;
        }
        while self
            .client
            .next_event(Duration::ZERO)
            .map_err(|e| self.error(e))?
            .is_some()
        {}
        self.take_states(0)?;
        Ok(())
    }

    /// Replaces `self.states` by the samples received since the last call,
    /// and keeps the measured flange of those from cycle `from` on while a
    /// trial is recorded (untrusted: non-finite positions are skipped).
    fn take_states(&mut self, from: u64) -> Result<(), RobotError> {
        self.states.clear();
        self.client
            .drain_states(&mut self.states)
            .map_err(|e| self.error(e))?;
        if let Some(s) = self
            .states
            .iter()
            .rev()
            .find(|s| s.ee.iter().all(|v| v.is_finite()))
        {
            self.at = Some([s.ee[0], s.ee[1]]);
        }
        if self.recording {
            let mut last = self.flange.last().map(|(c, _)| *c);
            for s in &self.states {
                if s.cycle >= from
                    && last.is_none_or(|c| c < s.cycle)
                    && s.ee.iter().all(|v| v.is_finite())
                {
                    self.flange.push((s.cycle, s.ee));
                    last = Some(s.cycle);
                }
            }
        }
        Ok(())
    }

    /// The way points of a move from where the arm is now to `to`, round
    /// the placed obstacles the straight move would bring the tool near
    /// ([`transit_via`], as the offline robot's), `to` last.
    fn approach_points(&self, to: [f64; 2]) -> Vec<[f64; 2]> {
        let keep = self.config.scene.tool.radius + APPROACH_KEEP_M;
        let workspace = self.config.scene.workspace;
        let mut via = self
            .at
            .and_then(|from| {
                transit_via(from, to, &self.placed, keep, |p| {
                    workspace.contains(p[0], p[1])
                })
            })
            .unwrap_or_default();
        via.push(to);
        via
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
    /// `self.track`. `self.path` must hold the goal's (nominal) reference: a
    /// mid-goal abort names a way point by it, and [`Watch::Trajectory`] ends
    /// by it.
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
        // The approach moved the marker: the first frame is searched whole.
        self.follower.forget();
        let window = self.options.tracking == Tracking::Window;
        let extra = (self.delay_s.max(0.0) / self.dt).ceil() as u64 + 1;
        let begun = Instant::now();
        let mut last_frame_at = begun;
        let mut last_alive = begun;
        let mut finished: Option<u64> = None;
        let mut last_frame: Option<u64> = None;
        let mut previous: Option<Joints> = None;
        let mut motion_end: Option<u64> = None;
        loop {
            let mut arrived = false;
            while let Some(event) = self
                .client
                .next_event(Duration::ZERO)
                .map_err(|e| self.error(e))?
            {
                arrived = true;
                if event.goal_id != goal_id {
                    continue;
                }
                match event.kind() {
                    Some(GoalEventKind::Finished) => finished = Some(event.cycle),
                    Some(GoalEventKind::Aborted) => return self.aborted(&event, start),
                    _ => {}
                }
            }
            // States come every cycle; only frames and events keep the loop
            // from sleeping (the buffer holds 1,024 states, milliseconds).
            self.take_states(start)?;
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
                let run = GoalRun {
                    start,
                    finished: f,
                    motion_end,
                };
                let done = match watch {
                    Watch::Nothing => true,
                    Watch::Trajectory if window => self.trajectory_covered(&run, last_frame),
                    Watch::Rest | Watch::Trajectory => last_frame.is_some_and(|c| c >= f + extra),
                };
                if done {
                    return Ok(Ran::Done(run));
                }
            }
            let now = Instant::now();
            let track = watch != Watch::Nothing;
            if window {
                for _ in 0..FRAMES_PER_PASS {
                    let Some(cycle) = self.next_frame_in_place(start, track)? else {
                        break;
                    };
                    arrived = true;
                    last_frame_at = now;
                    if track && cycle >= start {
                        last_frame = Some(last_frame.map_or(cycle, |c| c.max(cycle)));
                    }
                }
            } else if let Some(frame) = self
                .camera
                .next_frame(FRAME_POLL)
                .map_err(|e| self.error(e))?
            {
                last_frame_at = now;
                let in_order = self
                    .track
                    .last()
                    .is_none_or(|(c, _)| *c < frame.header.cycle);
                if frame.header.cycle >= start && track && in_order {
                    let seen = self.look(&frame);
                    self.track.push((frame.header.cycle, seen));
                    last_frame = Some(frame.header.cycle);
                } else {
                    self.dropped += 1;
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
            if window && !arrived {
                std::thread::sleep(IDLE_POLL);
            }
        }
    }

    /// Takes the next frame, if one waits, where it lies in shared memory:
    /// tracked into `self.track` when `track` and it shows cycle `start` or
    /// later, else dropped unread. Returns its cycle.
    fn next_frame_in_place(&mut self, start: u64, track: bool) -> Result<Option<u64>, RobotError> {
        let follower = &mut self.follower;
        let taken = self
            .camera
            .with_next_frame(Duration::ZERO, |header, pixels| {
                let wanted = track && header.cycle >= start;
                let seen = wanted.then(|| look_in_place(follower, header, pixels));
                (header.cycle, header.format(), seen)
            })
            .map_err(|e| self.error(e))?;
        let Some((cycle, format, seen)) = taken else {
            return Ok(None);
        };
        // Frames are untrusted: one that does not follow the last tracked
        // one in time is dropped, so the track stays in cycle order.
        let in_order = self.track.last().is_none_or(|(c, _)| *c < cycle);
        match seen.filter(|_| in_order) {
            Some(seen) => {
                match format {
                    Some(FrameFormat::Rgb8) => self.observed = "image",
                    Some(FrameFormat::Point) => {
                        self.observed = "fast";
                        self.points += 1;
                    }
                    None => {}
                }
                self.track.push((cycle, seen));
            }
            None => self.dropped += 1,
        }
        Ok(Some(cycle))
    }

    /// Whether the frames tracked so far cover the last way point's moment of
    /// the goal `run` ([`Watch::Trajectory`], [`Tracking::Window`]): every
    /// frame exposed up to the `finished` cycle has arrived, and a frame at or
    /// after the moment has, or the last frame stands for the arm at rest
    /// ([`OnlineRobot::at_rest_in`]).
    fn trajectory_covered(&self, run: &GoalRun, last_frame: Option<u64>) -> bool {
        let exposed = run.finished - run.finished % self.frame_every.max(1);
        let Some(last) = last_frame.filter(|c| *c >= exposed) else {
            return false;
        };
        let factor = self.stretch_factor(run);
        let end = self.moment_cycle(run, factor, self.path.duration());
        last as f64 >= end || self.at_rest_in(run, factor, last)
    }

    /// The cycle at which the arm is where the (nominal) reference is at goal
    /// time `t`, with the goal slowed down by `factor`.
    fn moment_cycle(&self, run: &GoalRun, factor: f64, t: f64) -> f64 {
        run.start as f64 + (factor * t + self.delay_s) / self.dt
    }

    /// Whether the frame of `cycle` shows the arm where it ends goal `run`
    /// (slowed down by `factor`; `self.path` the nominal reference): the goal
    /// had settled by then, or the reference moves less than
    /// [`REST_TOLERANCE_M`] from that frame's moment to its end.
    fn at_rest_in(&self, run: &GoalRun, factor: f64, cycle: u64) -> bool {
        if cycle >= run.finished {
            return true;
        }
        let t = ((cycle as f64 - run.start as f64) * self.dt - self.delay_s) / factor.max(1.0);
        still_after(&self.path, t)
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

    /// The marker in one copied frame, searched whole ([`Tracking::WholeFrames`]);
    /// `None` when not found.
    fn look(&mut self, frame: &Frame) -> Option<[f64; 2]> {
        let h = &frame.header;
        match h.format() {
            Some(FrameFormat::Rgb8) => {
                self.observed = "image";
                self.whole_frames += 1;
                let image = RgbImage::new(
                    h.width as usize,
                    h.height as usize,
                    h.stride as usize,
                    &frame.pixels,
                )
                .ok()?;
                self.follower.tracker_mut().track(&image).position()
            }
            Some(FrameFormat::Point) => {
                self.observed = "fast";
                self.points += 1;
                point_of(h)
            }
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
        self.recording = false;
        self.moments.clear();
        self.load_path(&[xy]);
        match self.run_goal(&req, Watch::Rest)? {
            Ran::Done(run) => Ok(self.at_rest(&run)),
            Ran::Refused { reason, .. } => Err(RobotError::Other(format!(
                "the table point ({:.3}, {:.3}) m cannot be visited: {reason}",
                xy[0], xy[1]
            ))),
        }
    }

    fn transit(&mut self, xy: [f64; 2]) -> Result<(), RobotError> {
        let via = self.approach_points(xy);
        let req = CommandRequest::plane_move(
            self.client.next_request_id(),
            self.options.approach_s,
            &via,
        )
        .map_err(|r| {
            RobotError::Other(format!(
                "the arm cannot go to the table point {xy:?}: {}",
                r.reason.describe()
            ))
        })?;
        self.recording = false;
        self.moments.clear();
        self.load_path(&via);
        match self.run_goal(&req, Watch::Rest)? {
            Ran::Done(_) => Ok(()),
            Ran::Refused { reason, .. } => Err(RobotError::Other(format!(
                "the arm cannot go to the table point ({:.3}, {:.3}) m: {reason}",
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
        // The approach goes round the obstacles the straight move would bring
        // the tool near (the move back to the start cuts through the
        // obstacle the trajectory itself goes round), as the offline robot's.
        let via = self.approach_points(points[0]);
        let approach = CommandRequest::plane_move(
            self.client.next_request_id(),
            self.options.approach_s,
            &via,
        );
        let goal = CommandRequest::dct_move(
            self.client.next_request_id(),
            GoalSpace::Plane,
            self.spec.duration_s,
            self.spec.waypoints,
            &[&xs, &ys],
        );
        self.trials += 1;
        self.moments.clear();
        if let Some(refused) = fence_refusal(&self.config.scene.workspace, &points) {
            return Ok(refused);
        }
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
        self.flange.clear();
        self.recording = true;
        let ran = self.run_trial(&approach, &goal, &points);
        self.recording = false;
        ran
    }

    fn set_obstacles(&mut self, obstacles: &[TableObstacle]) -> Result<(), RobotError> {
        self.placed.clear();
        self.placed.extend_from_slice(obstacles);
        let placed = self.place_obstacles(obstacles);
        // The truth's scene is the daemon's, whatever happened.
        if self.scene.is_some() {
            let sample = self
                .client
                .scene(self.options.reply_timeout)
                .map_err(|e| self.error(e))?;
            self.scene = mimic_sim::scene_from_sample(&self.config.scene, &sample);
        }
        placed
    }

    fn trials(&self) -> u64 {
        self.trials
    }

    fn observation(&self) -> &'static str {
        self.observation_mode()
    }

    fn truth(&self) -> Option<Truth> {
        let camera = self.truth_camera.as_ref()?;
        let scene = self.scene.as_ref()?;
        let (first, last) = (*self.moments.first()?, *self.moments.last()?);
        let flange = &self.flange;
        let path_m: Vec<[f64; 2]> = flange
            .iter()
            .filter(|(c, _)| *c as f64 >= first.floor() && *c as f64 <= last.ceil())
            .map(|(_, p)| [p[0], p[1]])
            .collect();
        let at: Vec<[f64; 3]> = self
            .moments
            .iter()
            .map(|&c| flange_at(flange, c))
            .collect::<Option<_>>()?;
        let waypoints_px = at
            .iter()
            .map(|p| {
                camera
                    .project(scene.marker_centre(*p))
                    .filter(|uv| camera.contains(*uv, 0.0))
            })
            .collect();
        let clearance_m = flange
            .iter()
            .filter_map(|(_, p)| scene.tool_clearance(*p))
            .reduce(f64::min);
        let path_clearance_m = flange
            .iter()
            .filter(|(c, _)| *c as f64 >= first.floor())
            .filter_map(|(_, p)| scene.tool_clearance(*p))
            .reduce(f64::min);
        Some(Truth {
            path_m,
            waypoints_m: at.iter().map(|p| [p[0], p[1]]).collect(),
            waypoints_px,
            clearance_m,
            path_clearance_m,
        })
    }

    fn true_table_point(&self, px: [f64; 2]) -> Option<[f64; 2]> {
        let camera = self.truth_camera.as_ref()?;
        let scene = self.scene.as_ref()?;
        let z = self.config.sim.plane.z() + scene.marker().offset;
        let d = camera.pixel_ray(px[0], px[1])?;
        let o = camera.position();
        let t = (z - o[2]) / d[2];
        (t.is_finite() && t > 0.0).then(|| [o[0] + t * d[0], o[1] + t * d[1]])
    }
}

impl OnlineRobot {
    /// The approach, then the trajectory `goal` through `points`, watched.
    fn run_trial(
        &mut self,
        approach: &CommandRequest,
        goal: &CommandRequest,
        points: &[[f64; 2]],
    ) -> Result<TrialOutcome, RobotError> {
        self.load_path(&points[..1]);
        if let Ran::Refused { reason, .. } = self.run_goal(approach, Watch::Nothing)? {
            return Ok(TrialOutcome::Refused {
                reason: format!("the approach to way point 0: {reason}"),
                waypoint: Some(0),
            });
        }
        self.load_path(points);
        let run = match self.run_goal(goal, Watch::Trajectory)? {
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
        }
        // The stretched reference passes spline time k·u at goal time k·t.
        let moments: Vec<f64> = (0..points.len())
            .map(|i| {
                let t = goal_time_at(&self.path, (i + 1) as f64 * self.path.step());
                self.moment_cycle(&run, factor, t)
            })
            .collect();
        // Moments after the last frame: that frame, when it shows the arm at
        // its end (Tracking::Window ends the goal only when it does).
        let rest = self
            .track
            .last()
            .filter(|(c, _)| self.at_rest_in(&run, factor, *c))
            .copied();
        let image: Vec<Option<[f64; 2]>> = moments
            .iter()
            .map(|&cycle| match rest {
                Some((c, seen)) if c as f64 <= cycle => seen,
                _ => sample_track(&self.track, cycle, 2 * self.frame_every),
            })
            .collect();
        self.moments = moments;
        tracing::debug!(
            frames = ?self.frame_counts(),
            seen = image.iter().filter(|p| p.is_some()).count(),
            "trajectory watched"
        );
        Ok(TrialOutcome::Executed(TrialObservation { image }))
    }

    /// Replaces this robot's obstacles in the daemon's scene.
    fn place_obstacles(&mut self, obstacles: &[TableObstacle]) -> Result<(), RobotError> {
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
}

/// Whether `path` (table-plane points in its first two coordinates) moves
/// less than [`REST_TOLERANCE_M`] from goal time `t` to its end.
pub fn still_after(path: &ReferencePath, t: f64) -> bool {
    if !(t.is_finite() && t >= 0.0) {
        return false;
    }
    let duration = path.duration();
    let (then, _, _) = path.sample(t.min(duration));
    let (end, _, _) = path.sample(duration);
    (then[0] - end[0]).hypot(then[1] - end[1]) <= REST_TOLERANCE_M
}

/// The flange at (fractional) `cycle`, linearly interpolated between the
/// recorded states around it (`flange` in cycle order); the last state after
/// the last one (the arm at rest once its goal settled), `None` before the
/// first.
fn flange_at(flange: &[(u64, [f64; 3])], cycle: f64) -> Option<[f64; 3]> {
    let (first, _) = flange.first()?;
    if cycle.is_nan() || cycle < *first as f64 {
        return None;
    }
    let Some(after) = flange.iter().position(|(c, _)| *c as f64 >= cycle) else {
        return flange.last().map(|(_, p)| *p);
    };
    let (cb, b) = flange[after];
    if after == 0 || cb as f64 == cycle {
        return Some(b);
    }
    let (ca, a) = flange[after - 1];
    let f = (cycle - ca as f64) / (cb - ca) as f64;
    Some([0, 1, 2].map(|k| a[k] + f * (b[k] - a[k])))
}

/// The marker in a frame read where it lies ([`Tracking::Window`]): tracked
/// in the window `follower` predicts for the frame's cycle (the whole image
/// when that does not show it), or the fast mode's point; `None` when not
/// found or the frame is malformed.
fn look_in_place(
    follower: &mut WindowTracker,
    header: &FrameHeader,
    pixels: &[u8],
) -> Option<[f64; 2]> {
    match header.format() {
        Some(FrameFormat::Rgb8) => {
            let image = RgbImage::new(
                header.width as usize,
                header.height as usize,
                header.stride as usize,
                pixels,
            )
            .ok()?;
            follower.track(&image, header.cycle as f64).position()
        }
        Some(FrameFormat::Point) => point_of(header),
        None => None,
    }
}

/// The fast mode's marker point of a frame header, when visible and finite.
fn point_of(h: &FrameHeader) -> Option<[f64; 2]> {
    (h.point_status() == Some(PointStatus::Visible)
        && h.point_u.is_finite()
        && h.point_v.is_finite())
    .then_some([h.point_u, h.point_v])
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
    fn the_last_frame_before_the_end_shows_the_arm_at_rest() {
        // A fast, long reach and a curve: from the last frame before the last
        // way point's moment (at most one frame period, 40 ms, plus the
        // camera delay before the end) the reference moves less than the
        // tolerance, stretched or not; half a second before the end it does not.
        let spec = TrajectorySpec::new([0.625, 0.0]);
        let reach: Vec<[f64; 2]> = (0..spec.waypoints)
            .map(|i| {
                let s = i as f64 / (spec.waypoints - 1) as f64;
                [0.45 + 0.35 * s, -0.3 + 0.6 * s]
            })
            .collect();
        let curve = spec.decode(&curved(&spec));
        let delay = servo_delay_s(&DaemonConfig::default());
        for points in [reach, curve] {
            let mut path = ReferencePath::default();
            let as_joints = |p: &[f64; 2]| [p[0], p[1], 0.0, 0.0, 0.0, 0.0];
            let wp: Vec<Joints> = points.iter().map(as_joints).collect();
            path.load(&wp[0], &wp, spec.duration_s);
            let end = path.duration();
            assert!(still_after(&path, end - 0.040 - delay));
            assert!(still_after(&path, end));
            assert!(!still_after(&path, end - 0.5));
            assert!(!still_after(&path, f64::NAN) && !still_after(&path, -1.0));
        }
    }

    #[test]
    fn the_flange_is_interpolated_between_states_and_held_after_the_last() {
        let flange = vec![
            (10, [0.5, 0.0, 0.25]),
            (11, [0.6, 0.1, 0.25]),
            (13, [0.8, 0.1, 0.25]),
        ];
        let close = |a: Option<[f64; 3]>, b: [f64; 3]| {
            a.is_some_and(|a| (0..3).all(|k| (a[k] - b[k]).abs() < 1e-12))
        };
        assert!(close(flange_at(&flange, 10.0), [0.5, 0.0, 0.25]));
        assert!(close(flange_at(&flange, 10.5), [0.55, 0.05, 0.25]));
        assert!(close(flange_at(&flange, 12.0), [0.7, 0.1, 0.25]));
        assert!(close(flange_at(&flange, 40.0), [0.8, 0.1, 0.25]));
        assert_eq!(flange_at(&flange, 9.5), None);
        assert_eq!(flange_at(&flange, f64::NAN), None);
        assert_eq!(flange_at(&[], 1.0), None);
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

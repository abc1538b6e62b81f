//! The controller: one control cycle, without any IPC or clock.
//!
//! A cycle is three calls, in this order:
//!
//! 1. [`Controller::begin_cycle`] reads the backend's measured state;
//! 2. [`Controller::handle_command`] for each command taken from shared memory
//!    this cycle (validated here; the cycle number in the reply is the cycle at
//!    which it took effect);
//! 3. [`Controller::end_cycle`] runs the state machine, samples the active goal,
//!    smooths it, checks the result with the independent limit monitor, writes
//!    the setpoint to the backend and fills the state sample.
//!
//! Everything is preallocated in [`Controller::new`]; the three calls neither
//! allocate, lock, block nor panic. The same commands at the same cycle numbers
//! give bit-identical setpoints: nothing here reads a clock.

use mimic_shm_types::{
    AbortReason, Command, CommandReply, CommandRequest, FaultCode, GoalEvent, GoalEventKind,
    GoalSpace, Header, Joints, LimitSet, LinkSample, MAX_WAYPOINTS, Mode, NUM_JOINTS, RejectReason,
    Rejection, StateSample, ValidGoal,
};
use mimic_sim::{EePlane, JointLimits, Kinematics};

use crate::backend::{Backend, Measured};
use crate::events::EventQueue;
use crate::generator::{MotionGenerator, SetpointState, StepStatus};
use crate::monitor::{LimitMonitor, Violation};
use mimic_config::DaemonConfig;
use mimic_shm_types::ReferencePath;

/// A goal is slowed down until its reference needs at most this fraction of
/// any joint's velocity, acceleration and jerk limit (sampled; the margin
/// covers peaks between samples).
pub const FEASIBLE_FRACTION: f64 = 0.8;

/// The setpoint is the reference itself while that keeps every
/// finite-difference velocity, acceleration and jerk within this fraction of
/// its limit.
pub const FOLLOW_FRACTION: f64 = 0.99;

/// Most reference samples examined when a goal is accepted (each an IK for
/// plane goals, about a microsecond).
pub const FEASIBILITY_SAMPLES: usize = 512;

/// On reset, a measured arm further than this from the held setpoint (any
/// joint) makes the generator restart from the measured joints; closer, the
/// setpoint is kept and the servo closes the gap. 1e-4 rad is small enough
/// that a 40 Hz servo closing it stays inside the default acceleration limits.
pub const RESYNC_THRESHOLD_RAD: f64 = 1e-4;

/// A plane reference whose inverse kinematics moves a joint by more than this
/// in one cycle (and by more than four times its velocity limit allows) has
/// switched IK branch (a singularity on the path): the goal is aborted instead
/// of followed. A legitimate path at 6 m/s moves a joint by about 0.01 rad per
/// millisecond.
const BRANCH_JUMP_RAD: f64 = 0.25;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Phase {
    /// Following the reference.
    Tracking,
    /// Setpoint at the end at rest; waiting for the measured joints, for this
    /// many cycles so far.
    Settling(u64),
}

#[derive(Debug, Clone)]
struct ActiveGoal {
    id: u64,
    request_id: u64,
    space: GoalSpace,
    path: ReferencePath,
    /// Reference time of the last sample, seconds since the goal started.
    t: f64,
    /// Plane goals: the joint reference (IK) one period before this cycle's
    /// target time, and at it (computed one cycle ahead), so that the target's
    /// velocity and acceleration are central differences consistent with its
    /// position.
    ik_before: Joints,
    ik_at: Joints,
    phase: Phase,
}

/// Where [`Controller::resume`] picks a recorded run up.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Resume {
    /// The cycle about to run.
    pub cycle: u64,
    /// The setpoint held at rest.
    pub setpoint: Joints,
    /// The id the next accepted goal gets.
    pub next_goal_id: u64,
    /// Deadlines missed so far (reported in the samples).
    pub deadline_misses: u64,
}

/// The control state machine over one backend.
#[derive(Debug)]
pub struct Controller<B: Backend> {
    backend: B,
    dt: f64,
    limits: LimitSet,
    kinematics: Kinematics,
    joint_limits: JointLimits,
    plane: EePlane,
    settle_tolerance: f64,
    settle_cycles: u64,
    max_consecutive_misses: u32,
    generator: MotionGenerator,
    monitor: LimitMonitor,
    mode: Mode,
    fault: FaultCode,
    fault_joint: u32,
    cycle: u64,
    measured: Measured,
    goal: ActiveGoal,
    goal_active: bool,
    candidate: ReferencePath,
    waypoints: [Joints; MAX_WAYPOINTS],
    next_goal_id: u64,
    last_goal_id: u64,
    events: EventQueue,
    sample: StateSample,
    deadline_misses: u64,
    consecutive_misses: u32,
    shutting_down: bool,
    last_violation: Option<Violation>,
    brake_overrides: u64,
}

impl<B: Backend> Controller<B> {
    /// Builds the controller; `initial` is what the backend measured at start.
    pub fn new(config: &DaemonConfig, backend: B, initial: Measured) -> Self {
        let dt = config.period_s();
        let sim = &config.sim;
        let limits = LimitSet {
            pos_min: sim.limits.min,
            pos_max: sim.limits.max,
            vel: config.limits.vel,
            acc: config.limits.acc,
            jerk: config.limits.jerk,
        };
        let q0 = initial.joints;
        let mut sample = StateSample::zeroed();
        sample.period_s = dt;
        sample.backend = backend.kind().code();
        sample.link = backend.link().unwrap_or(LinkSample::NONE);
        sample.limits = limits;
        Controller {
            backend,
            dt,
            limits,
            kinematics: Kinematics::new(sim.geometry),
            joint_limits: sim.limits,
            plane: sim.plane,
            settle_tolerance: config.settle_tolerance_rad,
            settle_cycles: (config.settle_timeout_s / dt).ceil() as u64,
            max_consecutive_misses: config.max_consecutive_misses,
            generator: MotionGenerator::new(dt, &limits, q0),
            monitor: LimitMonitor::new(limits, dt, q0),
            mode: Mode::Idle,
            fault: FaultCode::None,
            fault_joint: u32::MAX,
            cycle: 0,
            measured: initial,
            goal: ActiveGoal {
                id: 0,
                request_id: 0,
                space: GoalSpace::Joint,
                path: ReferencePath::default(),
                t: 0.0,
                ik_before: q0,
                ik_at: q0,
                phase: Phase::Tracking,
            },
            goal_active: false,
            candidate: ReferencePath::default(),
            waypoints: [[0.0; NUM_JOINTS]; MAX_WAYPOINTS],
            next_goal_id: 1,
            last_goal_id: 0,
            events: EventQueue::default(),
            sample,
            deadline_misses: 0,
            consecutive_misses: 0,
            shutting_down: false,
            last_violation: None,
            brake_overrides: 0,
        }
    }

    /// A controller that continues a recorded run: idle, holding `resume.setpoint`
    /// at rest, about to run cycle `resume.cycle`, the next goal numbered
    /// `resume.next_goal_id`. `initial` is what the backend measures now. An
    /// idle controller at rest has no other state (the generator and the monitor
    /// are canonical when idle), so this is the recorded controller exactly.
    pub fn resume(config: &DaemonConfig, backend: B, initial: Measured, resume: Resume) -> Self {
        let mut c = Self::new(config, backend, initial);
        c.generator.reset_to(resume.setpoint);
        c.monitor.reset_to(resume.setpoint);
        c.cycle = resume.cycle;
        c.next_goal_id = resume.next_goal_id.max(1);
        c.last_goal_id = resume.next_goal_id.saturating_sub(1);
        c.goal.ik_before = resume.setpoint;
        c.goal.ik_at = resume.setpoint;
        c.goal.id = c.last_goal_id;
        c.deadline_misses = resume.deadline_misses;
        c
    }

    /// Becomes idle, holding the setpoint at rest in the canonical state (the
    /// tracker's memory of the last goal forgotten), so that an idle
    /// controller is fully described by its setpoint and cycle.
    fn become_idle(&mut self) {
        self.mode = Mode::Idle;
        let q = self.generator.state().position;
        self.generator.reset_to(q);
    }

    /// The current mode.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// The current fault.
    pub fn fault(&self) -> FaultCode {
        self.fault
    }

    /// The next cycle's number (the number of cycles run so far).
    pub fn cycle(&self) -> u64 {
        self.cycle
    }

    /// The commanded state.
    pub fn setpoint(&self) -> &SetpointState {
        self.generator.state()
    }

    /// The last limit violation the monitor caught, if any.
    pub fn last_violation(&self) -> Option<Violation> {
        self.last_violation
    }

    /// Fault-reaction brake steps the monitor refused and that were sent
    /// anyway (expected to stay zero).
    pub fn brake_overrides(&self) -> u64 {
        self.brake_overrides
    }

    /// The state sample of the last completed cycle.
    pub fn sample(&self) -> &StateSample {
        &self.sample
    }

    /// The backend.
    pub fn backend(&self) -> &B {
        &self.backend
    }

    /// The backend, mutably (fault injection in tests).
    pub fn backend_mut(&mut self) -> &mut B {
        &mut self.backend
    }

    /// Takes the oldest goal event produced so far.
    pub fn pop_event(&mut self) -> Option<GoalEvent> {
        self.events.pop()
    }

    /// Goal events dropped because nobody drained them.
    pub fn events_dropped(&self) -> u64 {
        self.events.dropped()
    }

    /// True while a goal runs or the setpoint still moves: the loop has
    /// something to do beyond holding still (a clock may pace idle cycles
    /// slowly when this is false; shutdown waits for it to become false).
    pub fn is_busy(&self) -> bool {
        self.goal_active || !self.generator.state().is_at_rest()
    }

    /// Stops the arm for shutdown: the goal is aborted, the arm brakes, and
    /// every later move is rejected.
    pub fn request_shutdown(&mut self) {
        self.shutting_down = true;
        if self.goal_active {
            self.abort_goal(AbortReason::Shutdown);
        }
        if self.mode == Mode::Moving {
            self.mode = Mode::Stopping;
        }
    }

    /// Records whether this cycle met its deadline; too many misses in a row
    /// fault the daemon.
    pub fn note_deadline(&mut self, missed: bool) {
        if missed {
            self.deadline_misses += 1;
            self.consecutive_misses += 1;
            if self.consecutive_misses >= self.max_consecutive_misses {
                self.enter_fault(FaultCode::DeadlineMiss, None);
            }
        } else {
            self.consecutive_misses = 0;
        }
    }

    /// Records how long the cycle's own work took.
    pub fn note_compute_ns(&mut self, ns: u64) {
        self.sample.compute_ns = ns;
    }

    /// Step 1: read the measured state.
    pub fn begin_cycle(&mut self) {
        match self.backend.read() {
            Ok(m) => self.measured = m,
            Err(fault) => self.enter_fault(fault.code, fault.joint.map(usize::from)),
        }
    }

    /// Step 2: one command from shared memory (untrusted).
    pub fn handle_command(&mut self, request: &CommandRequest) -> CommandReply {
        let request_id = request.request_id;
        let result = match request.validate() {
            Err(rejection) => Err(rejection),
            Ok(Command::Move(goal)) => self.start_goal(request_id, &goal),
            Ok(Command::Stop) => {
                if self.goal_active {
                    self.abort_goal(AbortReason::Stopped);
                }
                if self.mode == Mode::Moving {
                    self.mode = Mode::Stopping;
                }
                Ok(0)
            }
            Ok(Command::Estop) => {
                if self.goal_active {
                    self.abort_goal(AbortReason::Estopped);
                }
                if self.mode != Mode::Faulted {
                    self.mode = Mode::Estopped;
                }
                Ok(0)
            }
            Ok(Command::Reset) => self.reset().map(|()| 0),
            // The scene is not the controller's: the loop's intake handles
            // these before a command reaches here (`intake.rs`).
            Ok(Command::AddObstacle(_) | Command::RemoveObstacle(_)) => {
                Err(Rejection::new(RejectReason::UnknownCommand))
            }
        };
        match result {
            Ok(goal_id) => CommandReply::accepted(request_id, goal_id, self.cycle),
            Err(rejection) => CommandReply::rejected(request_id, rejection, self.cycle),
        }
    }

    fn reset(&mut self) -> Result<(), Rejection> {
        if !matches!(self.mode, Mode::Estopped | Mode::Faulted) {
            return Ok(());
        }
        if !self.generator.state().is_at_rest() {
            return Err(Rejection::new(RejectReason::StillBraking));
        }
        if self.backend.clear_fault().is_err() {
            return Err(Rejection::new(RejectReason::Faulted));
        }
        if let Ok(m) = self.backend.read() {
            self.measured = m;
        }
        let setpoint = self.generator.state().position;
        let offset = (0..NUM_JOINTS)
            .map(|j| (self.measured.joints[j] - setpoint[j]).abs())
            .fold(0.0, f64::max);
        if offset > RESYNC_THRESHOLD_RAD {
            // The arm is not where the setpoint holds it (it was stopped by a
            // fault, or moved): restart from where it is, never from where an
            // old plan had got to. The setpoint stream steps once, to the arm.
            let q = self.measured.joints;
            self.generator.reset_to(q);
            self.monitor.reset_to(q);
        }
        // Otherwise the servo is closing a residual lag smaller than the
        // threshold: keep the setpoint, so the stream has no step at all.
        self.become_idle();
        self.fault = FaultCode::None;
        self.fault_joint = u32::MAX;
        self.consecutive_misses = 0;
        Ok(())
    }

    fn start_goal(&mut self, request_id: u64, goal: &ValidGoal<'_>) -> Result<u64, Rejection> {
        if self.shutting_down {
            return Err(Rejection::new(RejectReason::ShuttingDown));
        }
        match self.mode {
            Mode::Estopped => return Err(Rejection::new(RejectReason::Estopped)),
            Mode::Faulted => return Err(Rejection::new(RejectReason::Faulted)),
            Mode::Idle | Mode::Moving | Mode::Stopping => {}
        }
        let n = goal.write_waypoints(&mut self.waypoints);
        let current = self.generator.state().position;
        match goal.space {
            GoalSpace::Joint => {
                for (i, w) in self.waypoints[..n].iter().enumerate() {
                    if !self.joint_limits.contains(w) {
                        return Err(Rejection::at(RejectReason::JointLimit, i));
                    }
                }
                self.candidate
                    .load(&current, &self.waypoints[..n], goal.duration_s);
            }
            GoalSpace::Plane => {
                let flange = self.kinematics.forward(&current).translation;
                let start = [flange[0], flange[1], 0.0, 0.0, 0.0, 0.0];
                self.candidate
                    .load(&start, &self.waypoints[..n], goal.duration_s);
            }
        }
        let (ik_start, slowdown) = self.examine_candidate(goal.space, &current)?;
        if slowdown > 1.0 {
            self.candidate.stretch(slowdown);
        }
        let ik_first = match goal.space {
            GoalSpace::Joint => ik_start,
            GoalSpace::Plane => {
                let (p, _, _) = self.candidate.sample(self.dt);
                self.kinematics
                    .inverse_nearest(&self.plane.pose(p[0], p[1]), &ik_start, &self.joint_limits)
                    .map_err(|_| Rejection::at(RejectReason::Unreachable, 0))?
            }
        };
        if self.goal_active {
            self.abort_goal(AbortReason::Preempted);
        }
        let id = self.next_goal_id;
        self.next_goal_id += 1;
        self.last_goal_id = id;
        core::mem::swap(&mut self.goal.path, &mut self.candidate);
        self.goal.id = id;
        self.goal.request_id = request_id;
        self.goal.space = goal.space;
        self.goal.t = 0.0;
        self.goal.ik_before = ik_start;
        self.goal.ik_at = ik_first;
        self.goal.phase = Phase::Tracking;
        self.goal_active = true;
        self.mode = Mode::Moving;
        self.push_event(GoalEventKind::Started, AbortReason::None);
        Ok(id)
    }

    /// Examines the candidate reference in one pass over at most
    /// [`FEASIBILITY_SAMPLES`] points (at least two per waypoint segment,
    /// denser for short goals), following the IK branch from the current
    /// joints for plane goals: every sample, the start and the last waypoint
    /// must be reachable (else `Unreachable` at the waypoint of that segment),
    /// and the returned factor says how much the reference must be slowed down
    /// so that no joint needs more than [`FEASIBLE_FRACTION`] of its velocity,
    /// acceleration or jerk limit (1 if it is fast enough). A reference inside
    /// the limits is followed almost exactly; one beyond them would make the
    /// tracker lag and leave the path. Also returns the joints of the start.
    fn examine_candidate(
        &self,
        space: GoalSpace,
        current: &Joints,
    ) -> Result<(Joints, f64), Rejection> {
        let path = &self.candidate;
        let waypoints = path.waypoint_count();
        let ik = |p: &Joints, near: &Joints| {
            self.kinematics
                .inverse_nearest(&self.plane.pose(p[0], p[1]), near, &self.joint_limits)
        };
        let start = match space {
            GoalSpace::Joint => *current,
            GoalSpace::Plane => {
                let unreachable = |i: usize| Rejection::at(RejectReason::Unreachable, i);
                ik(&path.sample(0.0).0, current).map_err(|_| unreachable(0))?
            }
        };
        let per_segment = (FEASIBILITY_SAMPLES / waypoints).clamp(2, 64);
        let n = per_segment * waypoints;
        let h = path.duration() / n as f64;
        let (mut q_prev, mut v_prev, mut a_prev) = (start, [0.0; NUM_JOINTS], [0.0; NUM_JOINTS]);
        let mut factor: f64 = 1.0;
        let l = &self.limits;
        for i in 1..=n {
            let t = i as f64 * h;
            let (p, _, _) = path.sample(t);
            let q = match space {
                GoalSpace::Joint => p,
                GoalSpace::Plane => ik(&p, &q_prev).map_err(|_| {
                    let segment = (path.spline_time(t) / path.step()) as usize;
                    Rejection::at(RejectReason::Unreachable, segment.min(waypoints - 1))
                })?,
            };
            for j in 0..NUM_JOINTS {
                let v = (q[j] - q_prev[j]) / h;
                let a = (v - v_prev[j]) / h;
                let jerk = (a - a_prev[j]) / h;
                factor = factor
                    .max(v.abs() / (FEASIBLE_FRACTION * l.vel[j]))
                    .max((a.abs() / (FEASIBLE_FRACTION * l.acc[j])).sqrt())
                    .max((jerk.abs() / (FEASIBLE_FRACTION * l.jerk[j])).cbrt());
                v_prev[j] = v;
                a_prev[j] = a;
            }
            q_prev = q;
        }
        // The arm rests at the last waypoint: it must be reachable itself (the
        // last sample is the end of the warped path, i.e. exactly that point).
        Ok((start, factor))
    }

    fn abort_goal(&mut self, reason: AbortReason) {
        self.push_event(GoalEventKind::Aborted, reason);
        self.goal_active = false;
    }

    fn push_event(&mut self, kind: GoalEventKind, reason: AbortReason) {
        let ee = self.kinematics.forward(&self.measured.joints).translation;
        self.events.push(GoalEvent {
            header: Header::CURRENT,
            kind: kind.code(),
            reason: reason.code(),
            goal_id: self.goal.id,
            request_id: self.goal.request_id,
            cycle: self.cycle,
            time_s: self.cycle as f64 * self.dt,
            joints: self.measured.joints,
            ee,
        });
    }

    fn enter_fault(&mut self, code: FaultCode, joint: Option<usize>) {
        if self.mode == Mode::Faulted {
            return;
        }
        if self.goal_active {
            self.abort_goal(AbortReason::Fault);
        }
        self.mode = Mode::Faulted;
        self.fault = code;
        self.fault_joint = joint.map_or(u32::MAX, |j| j as u32);
    }

    /// Step 3: generate, check, write, publish.
    pub fn end_cycle(&mut self) -> &StateSample {
        let previous = *self.generator.state();
        let stepped = match self.mode {
            Mode::Idle => Ok(StepStatus::Reached),
            Mode::Moving => self.step_goal(),
            Mode::Stopping => {
                let r = self.generator.brake();
                if r == Ok(StepStatus::Reached) {
                    self.become_idle();
                }
                r
            }
            Mode::Estopped | Mode::Faulted => self.generator.brake(),
        };
        if stepped.is_err() {
            self.generator.restore(previous);
            self.enter_fault(FaultCode::Generator, None);
            let _ = self.generator.brake();
        }
        if let Err(violation) = self.monitor.check(&self.generator.state().position) {
            // Never send a setpoint that breaks a limit: roll back, fault, and
            // brake from the last good state instead.
            self.last_violation = Some(violation);
            self.enter_fault(violation.code, Some(violation.joint));
            self.generator.restore(previous);
            let braked = self.generator.brake();
            if braked.is_err()
                || self
                    .monitor
                    .check(&self.generator.state().position)
                    .is_err()
            {
                // Not seen in the seeded tests; if it ever happens, the
                // jerk-limited brake is still a far smaller violation than
                // holding still from a moving state would be.
                self.brake_overrides += 1;
                self.monitor.accept(&self.generator.state().position);
            }
        }
        let setpoint = self.generator.state().position;
        if let Err(fault) = self.backend.write(&setpoint, self.dt) {
            self.enter_fault(fault.code, fault.joint.map(usize::from));
        }
        self.fill_sample();
        self.cycle += 1;
        &self.sample
    }

    fn step_goal(&mut self) -> Result<StepStatus, crate::generator::GeneratorError> {
        if let Phase::Settling(waited) = self.goal.phase {
            let settled = (0..NUM_JOINTS).all(|j| {
                (self.measured.joints[j] - self.generator.state().position[j]).abs()
                    <= self.settle_tolerance
            });
            if settled {
                self.push_event(GoalEventKind::Finished, AbortReason::None);
                self.goal_active = false;
                self.become_idle();
            } else if waited >= self.settle_cycles {
                let joint = (0..NUM_JOINTS).max_by(|&a, &b| {
                    let e = |j: usize| {
                        (self.measured.joints[j] - self.generator.state().position[j]).abs()
                    };
                    e(a).total_cmp(&e(b))
                });
                self.enter_fault(FaultCode::FollowingError, joint);
            } else {
                self.goal.phase = Phase::Settling(waited + 1);
            }
            return Ok(StepStatus::Reached);
        }
        let t = self.goal.t + self.dt;
        let (p, v, a) = self.goal.path.sample(t);
        let (q, qd, qdd) = match self.goal.space {
            GoalSpace::Joint => (p, v, a),
            GoalSpace::Plane => {
                // One period ahead of the target time.
                let (ahead, _, _) = self.goal.path.sample(t + self.dt);
                let pose = self.plane.pose(ahead[0], ahead[1]);
                let q_ahead = match self.kinematics.inverse_nearest(
                    &pose,
                    &self.goal.ik_at,
                    &self.joint_limits,
                ) {
                    Ok(q) => q,
                    Err(_) => return Ok(self.abort_unreachable()),
                };
                let (before, q) = (self.goal.ik_before, self.goal.ik_at);
                let mut qd = [0.0; NUM_JOINTS];
                let mut qdd = [0.0; NUM_JOINTS];
                for j in 0..NUM_JOINTS {
                    let step = (q_ahead[j] - q[j]).abs();
                    if step > BRANCH_JUMP_RAD.max(4.0 * self.limits.vel[j] * self.dt) {
                        return Ok(self.abort_unreachable());
                    }
                    qd[j] = (q_ahead[j] - before[j]) / (2.0 * self.dt);
                    qdd[j] = (q_ahead[j] - 2.0 * q[j] + before[j]) / (self.dt * self.dt);
                }
                if t >= self.goal.path.duration() {
                    qd = [0.0; NUM_JOINTS];
                    qdd = [0.0; NUM_JOINTS];
                }
                self.goal.ik_before = q;
                self.goal.ik_at = q_ahead;
                (q, qd, qdd)
            }
        };
        self.goal.t = t;
        // Where the reference is feasible from the committed setpoints, the
        // setpoint is the reference itself; elsewhere (a goal starting from
        // motion, a stretch the limits cannot follow) Ruckig tracks it.
        let followed = if self.monitor.fits(&q, FOLLOW_FRACTION) {
            // The committed velocity and acceleration are the ones the stream
            // itself implies, so that a plan started from them later joins
            // without a step; at the very end the reference is at rest.
            let (mut v, mut a) = self.monitor.continuation(&q);
            let settled = v.iter().all(|x| x.abs() <= 1e-9) && a.iter().all(|x| x.abs() <= 1e-6);
            if t >= self.goal.path.duration() && settled {
                (v, a) = ([0.0; NUM_JOINTS], [0.0; NUM_JOINTS]);
            }
            self.generator.follow(&q, &v, &a)
        } else {
            None
        };
        let status = match followed {
            Some(status) => status,
            None => self.generator.track(&q, &qd, &qdd)?,
        };
        if status == StepStatus::Reached && t >= self.goal.path.duration() {
            self.goal.phase = Phase::Settling(0);
        }
        Ok(status)
    }

    fn abort_unreachable(&mut self) -> StepStatus {
        self.abort_goal(AbortReason::Unreachable);
        self.mode = Mode::Stopping;
        match self.generator.brake() {
            Ok(s) => s,
            Err(_) => StepStatus::Working,
        }
    }

    fn fill_sample(&mut self) {
        let s = &mut self.sample;
        let g = self.generator.state();
        s.header = Header::CURRENT;
        s.mode = self.mode.code();
        s.fault = self.fault.code();
        s.fault_joint = self.fault_joint;
        s.cycle = self.cycle;
        s.time_s = self.cycle as f64 * self.dt;
        s.goal_id = self.last_goal_id;
        s.joints = self.measured.joints;
        s.joint_vel = self.measured.velocity;
        s.setpoint = g.position;
        s.setpoint_vel = g.velocity;
        s.setpoint_acc = g.acceleration;
        s.ee = self.kinematics.forward(&self.measured.joints).translation;
        s.deadline_misses = self.deadline_misses;
        s.link = self.backend.link().unwrap_or(LinkSample::NONE);
    }
}

//! One conformance suite for every backend: the same test functions, generic
//! over a [`BackendUnderTest`], run against
//!
//! - `sim`: `mimicd --backend sim --clock realtime` (the simulated RX90 in the
//!   daemon's process), and
//! - `udp`: `mimicd --backend udp --robot <emulator> --clock realtime` with an
//!   in-test `mimic_sim::emulator` on loopback (the hardware driver and the
//!   arm controller's side of the cyclic UDP protocol).
//!
//! Both run on the realtime clock at 1 kHz, so that the two are compared on
//! the same time base. What every backend must do:
//!
//! - `initial_state_is_readable`: the state stream shows the backend's kind,
//!   the arm's joints at the configured initial pose, the setpoint on them, at
//!   rest, with the configured limits;
//! - `setpoints_are_followed_within_the_servo_lag`: during plane moves every
//!   measured joint stays within the lag of the 40 Hz critically damped servo
//!   model (`|e| ≤ v_max·2ζ/ω`, plus a few cycles of transport delay) of its
//!   setpoint, and every move finishes at its target;
//! - `limits_are_never_exceeded`: moves faster than the limits allow, and a
//!   preemption, audited with [`LimitAudit`];
//! - `stop_and_estop_behave_the_same`: stop brakes to rest and stays usable;
//!   estop brakes to rest, rejects motion until reset, reset works with no
//!   jump of the setpoint;
//! - `a_drive_trip_surfaces_as_a_fault`: an arm whose drive trips on a small
//!   following error faults the daemon (sim: `following_error`; udp: the
//!   emulator's protective stop, `backend`), the goal aborts, motion is
//!   rejected until reset, and reset resumes from the measured joints.
//!
//! And for the UDP backend only (the sim has no link to lose):
//! `udp::a_lost_arm_surfaces_as_link_lost`.
//!
//! The tests of this file run one at a time (a lock): each runs a 1 kHz
//! realtime daemon, and the UDP ones an emulator thread beside it.

// Helpers outside `#[test]` functions unwrap too; clippy.toml's
// `allow-unwrap-in-tests` covers only the test functions themselves.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::net::SocketAddr;
use std::sync::RwLockWriteGuard;
use std::time::{Duration, Instant};

use mimic_client::Client;
use mimic_config::MotionLimits;
use mimic_shm_types::{
    AbortReason, BackendCode, CommandKind, CommandRequest, FaultCode, GoalEvent, GoalEventKind,
    Joints, Mode, NUM_JOINTS, RejectReason, StateSample,
};
use mimic_sim::emulator::{Emulator, EmulatorConfig, EmulatorHandle};
use mimic_sim::{DEFAULT_INITIAL_PLANE_POINT, SimConfig};
use mimic_tests::{
    Daemon, GOAL_TIMEOUT, LimitAudit, REPLY_TIMEOUT, is_mode, max_setpoint_speed, send_ok,
    setpoint_at_rest, wait_state,
};

/// The control period of every fixture.
const DT: f64 = 1e-3;
/// The servo model's natural frequency (40 Hz) and damping.
const SERVO_OMEGA: f64 = 2.0 * std::f64::consts::PI * 40.0;
const SERVO_DAMPING: f64 = 1.0;
/// Cycles of transport delay allowed on top of the servo lag: the setpoint
/// of cycle k reaches the servo in the same cycle (sim) or one to three
/// cycles later (udp: the answer to the newest state, applied at the arm's
/// next cycle, measured in the state after that).
const DELAY_CYCLES: f64 = 4.0;
/// The following-error limit of a "fragile" arm, rad: 1 mrad trips at about
/// 0.13 rad/s.
const FRAGILE_LIMIT_RAD: f64 = 1e-3;

/// One at a time, and with no other test of the binary beside it: each test
/// runs a 1 kHz realtime loop.
fn serial() -> RwLockWriteGuard<'static, ()> {
    mimic_test_support::exclusive()
}

/// A backend under test: a running `mimicd` with that backend behind it.
trait BackendUnderTest: Sized {
    /// The kind the state stream must show.
    const KIND: BackendCode;
    /// The fault a drive trip (following error at the arm) surfaces as.
    const DRIVE_TRIP: FaultCode;
    /// A daemon driving a healthy arm.
    fn start(name: &str) -> Self;
    /// A daemon driving an arm whose drives trip at a following error of
    /// [`FRAGILE_LIMIT_RAD`].
    fn start_fragile(name: &str) -> Self;
    /// The daemon.
    fn daemon(&self) -> &Daemon;
    /// One line for assertion messages.
    fn describe(&self) -> String;
    /// Cycles so far in which the arm got no setpoint in time and held the
    /// last one (the UDP arm's missed replies; never for the sim).
    fn held_cycles(&self) -> u64 {
        0
    }
}

fn realtime_flags(backend: &str, robot: Option<SocketAddr>) -> Vec<String> {
    let mut flags: Vec<String> = ["--backend", backend, "--clock", "realtime"]
        .into_iter()
        .map(str::to_owned)
        .collect();
    if let Some(robot) = robot {
        flags.push("--robot".into());
        flags.push(robot.to_string());
    }
    flags.push("--log-level".into());
    flags.push("info".into());
    flags
}

/// `mimicd --backend sim --clock realtime`.
struct SimBackendDaemon {
    daemon: Daemon,
}

impl SimBackendDaemon {
    fn start_with(name: &str, config: &str) -> Self {
        let daemon =
            Daemon::start_with_flags(name, &realtime_flags("sim", None), Some(config)).unwrap();
        SimBackendDaemon { daemon }
    }
}

impl BackendUnderTest for SimBackendDaemon {
    const KIND: BackendCode = BackendCode::Sim;
    const DRIVE_TRIP: FaultCode = FaultCode::FollowingError;

    fn start(name: &str) -> Self {
        SimBackendDaemon::start_with(name, "")
    }

    fn start_fragile(name: &str) -> Self {
        SimBackendDaemon::start_with(
            name,
            &format!("[sim.servo]\nfollowing_error_limit = {FRAGILE_LIMIT_RAD}\n"),
        )
    }

    fn daemon(&self) -> &Daemon {
        &self.daemon
    }

    fn describe(&self) -> String {
        self.daemon.describe()
    }
}

/// `mimicd --backend udp --robot <emulator> --clock realtime`, with the
/// emulator in this process. The daemon is dropped (says `Bye`) before the
/// emulator.
struct UdpBackendDaemon {
    daemon: Daemon,
    emulator: Option<EmulatorHandle>,
    arm_addr: SocketAddr,
    arm_config: EmulatorConfig,
}

impl UdpBackendDaemon {
    fn start_with(name: &str, arm_config: EmulatorConfig) -> Self {
        let emulator = Emulator::spawn("127.0.0.1:0".parse().unwrap(), arm_config).unwrap();
        let arm_addr = emulator.local_addr();
        let daemon =
            Daemon::start_with_flags(name, &realtime_flags("udp", Some(arm_addr)), None).unwrap();
        UdpBackendDaemon {
            daemon,
            emulator: Some(emulator),
            arm_addr,
            arm_config,
        }
    }

    fn emulator(&self) -> &EmulatorHandle {
        self.emulator.as_ref().unwrap()
    }
}

impl BackendUnderTest for UdpBackendDaemon {
    const KIND: BackendCode = BackendCode::Udp;
    const DRIVE_TRIP: FaultCode = FaultCode::Backend;

    fn start(name: &str) -> Self {
        UdpBackendDaemon::start_with(name, EmulatorConfig::default())
    }

    fn start_fragile(name: &str) -> Self {
        let mut config = EmulatorConfig::default();
        config.sim.servo.following_error_limit = FRAGILE_LIMIT_RAD;
        UdpBackendDaemon::start_with(name, config)
    }

    fn daemon(&self) -> &Daemon {
        &self.daemon
    }

    fn describe(&self) -> String {
        let arm = self.emulator.as_ref().map(EmulatorHandle::stats);
        format!("{}; emulator: {arm:?}", self.daemon.describe())
    }

    fn held_cycles(&self) -> u64 {
        self.emulator().stats().missed_replies
    }
}

// ---------------------------------------------------------------------------
// Helpers.

fn max_diff(a: &Joints, b: &Joints) -> f64 {
    (0..NUM_JOINTS)
        .map(|j| (a[j] - b[j]).abs())
        .fold(0.0, f64::max)
}

fn plane(client: &mut Client, duration: f64, path: &[[f64; 2]]) -> CommandRequest {
    CommandRequest::plane_move(client.next_request_id(), duration, path).unwrap()
}

fn command(client: &mut Client, kind: CommandKind) -> CommandRequest {
    CommandRequest::new(kind, client.next_request_id())
}

/// Following error seen during a run: the largest |measured − setpoint| per
/// joint, and the bound the servo model allows for the setpoint speeds seen.
#[derive(Debug, Default)]
struct Following {
    worst: Joints,
    max_speed: Joints,
    samples: u64,
    /// Cycles the arm held a setpoint because the next came late: each
    /// delays the setpoint by one more cycle, at most.
    held: u64,
}

impl Following {
    fn observe(&mut self, s: &StateSample) {
        self.samples += 1;
        for j in 0..NUM_JOINTS {
            self.worst[j] = self.worst[j].max((s.joints[j] - s.setpoint[j]).abs());
            self.max_speed[j] = self.max_speed[j].max(s.setpoint_vel[j].abs());
        }
    }

    /// `v_max·(2ζ/ω + (DELAY_CYCLES + held)·dt)` per joint: the lag of a
    /// critically damped second-order servo is the velocity convolved with
    /// the kernel `e^{-ωt}(1 + ωt) ≥ 0`, whose integral is `2ζ/ω`; plus a
    /// transport delay, one cycle longer for every setpoint the arm held
    /// because the next came late (a preempted VM); plus 1 µrad of settling
    /// residue.
    fn bound(&self, j: usize) -> f64 {
        let delay = DELAY_CYCLES + self.held as f64;
        self.max_speed[j] * (2.0 * SERVO_DAMPING / SERVO_OMEGA + delay * DT) * 1.02 + 1e-6
    }

    fn check(&self, what: &str) -> f64 {
        let mut worst_ratio: f64 = 0.0;
        for j in 0..NUM_JOINTS {
            assert!(
                self.worst[j] <= self.bound(j),
                "{what}: joint {} lagged {:.6} rad, the servo model allows {:.6} at {:.4} rad/s ({} setpoints held)",
                j + 1,
                self.worst[j],
                self.bound(j),
                self.max_speed[j],
                self.held
            );
            if self.bound(j) > 1e-5 {
                worst_ratio = worst_ratio.max(self.worst[j] / self.bound(j));
            }
        }
        worst_ratio
    }
}

/// Sends a move and follows the state stream until the daemon is idle again
/// (showing every sample to `seen`), then returns the goal's end event.
fn drive(
    client: &mut Client,
    req: &CommandRequest,
    mut seen: impl FnMut(&StateSample),
) -> (GoalEvent, StateSample) {
    let reply = send_ok(client, req).unwrap();
    let last = wait_state(
        client,
        GOAL_TIMEOUT,
        |s| seen(s),
        |s| s.cycle > reply.cycle + 1 && !is_mode(s, Mode::Moving),
    )
    .unwrap();
    let end = client.wait_goal_end(reply.goal_id, GOAL_TIMEOUT).unwrap();
    (end, last)
}

fn expect_rejected(client: &mut Client, req: &CommandRequest, reason: RejectReason) {
    let reply = client.request(req, REPLY_TIMEOUT).unwrap();
    let rejection = reply.outcome().expect_err("accepted, expected a rejection");
    assert_eq!(rejection.reason, reason, "{reply:?}");
}

/// Sends reset until it is accepted (the daemon says `still_braking`, or
/// `faulted` while the arm refuses, for a while), up to 3 s.
fn reset(client: &mut Client) {
    let start = Instant::now();
    loop {
        let req = command(client, CommandKind::Reset);
        let reply = client.request(&req, REPLY_TIMEOUT).unwrap();
        match reply.outcome() {
            Ok(()) => return,
            Err(r) if start.elapsed() < Duration::from_secs(3) => {
                eprintln!("reset: {} (retrying)", r.reason);
                std::thread::sleep(Duration::from_millis(50));
            }
            Err(r) => panic!("reset refused: {r}"),
        }
    }
}

/// Waits for a sample with `pred`, auditing every sample on the way.
fn until(
    client: &mut Client,
    audit: &mut LimitAudit,
    pred: impl FnMut(&StateSample) -> bool,
) -> StateSample {
    wait_state(client, GOAL_TIMEOUT, |s| audit.observe(s), pred).unwrap()
}

/// A [`LimitAudit`] for a stream that is allowed to fault: faulted samples
/// are checked like any other (the braking setpoints too) except for the mode,
/// and the run restarts where the stream leaves `faulted` (the reset's one
/// step of the setpoint to the measured arm, which the controller documents).
#[derive(Debug, Default)]
struct FaultAudit {
    audit: LimitAudit,
    faulted: bool,
    resets: u32,
}

impl FaultAudit {
    fn observe(&mut self, s: &StateSample) {
        let mut s = *s;
        let faulted = is_mode(&s, Mode::Faulted);
        if self.faulted && !faulted {
            self.audit.restart();
            self.resets += 1;
        }
        self.faulted = faulted;
        if faulted {
            s.mode = Mode::Stopping.code();
        }
        self.audit.observe(&s);
    }
}

// ---------------------------------------------------------------------------
// The suite.

fn initial_state_is_readable<B: BackendUnderTest>() {
    let _one = serial();
    let b = B::start("conf_initial");
    let mut client = b.daemon().client().unwrap();
    let first = client.latest_state(REPLY_TIMEOUT).unwrap();
    let s = state_after(&mut client, first.cycle + 10);
    let initial = SimConfig::default().initial_joints;
    assert_eq!(s.backend(), Some(B::KIND), "{}", b.describe());
    assert!(is_mode(&s, Mode::Idle), "mode {:?}", s.mode());
    assert_eq!(s.fault(), Some(FaultCode::None));
    assert!(
        max_diff(&s.joints, &initial) < 1e-9,
        "joints {:?}, the arm starts at {initial:?}; {}",
        s.joints,
        b.describe()
    );
    assert!(max_diff(&s.setpoint, &s.joints) < 1e-9, "{s:?}");
    assert!(setpoint_at_rest(&s));
    assert!(s.joint_vel.iter().all(|v| v.abs() < 1e-9), "{s:?}");
    let [x, y] = DEFAULT_INITIAL_PLANE_POINT;
    assert!(
        (s.ee[0] - x).abs() < 1e-6 && (s.ee[1] - y).abs() < 1e-6,
        "ee {:?}",
        s.ee
    );
    assert_eq!(s.limits.vel, MotionLimits::default().vel);
    assert!((s.period_s - DT).abs() < 1e-12);
    println!(
        "{:?}: cycle {} at {:.3} s, joints {:?}",
        B::KIND,
        s.cycle,
        s.time_s,
        s.joints
    );
}

fn state_after(client: &mut Client, cycle: u64) -> StateSample {
    wait_state(client, GOAL_TIMEOUT, |_| {}, |s| s.cycle >= cycle).unwrap()
}

fn setpoints_are_followed_within_the_servo_lag<B: BackendUnderTest>() {
    let _one = serial();
    let b = B::start("conf_follow");
    let mut client = b.daemon().client().unwrap();
    let mut audit = LimitAudit::new();
    let mut following = Following::default();
    let held = b.held_cycles();
    for (duration, target) in [
        (1.0, [0.70, 0.10]),
        (0.8, [0.60, -0.10]),
        (0.8, [0.65, 0.0]),
    ] {
        let req = plane(&mut client, duration, &[target]);
        let (end, last) = drive(&mut client, &req, |s| {
            audit.observe(s);
            if is_mode(s, Mode::Moving) {
                following.observe(s);
            }
        });
        assert_eq!(
            end.kind(),
            Some(GoalEventKind::Finished),
            "{end:?}; {}",
            b.describe()
        );
        let miss = (end.ee[0] - target[0]).hypot(end.ee[1] - target[1]);
        assert!(miss < 1e-4, "finished {miss} m from {target:?}");
        // Finished means settled: measured on the setpoint.
        assert!(
            max_diff(&last.joints, &last.setpoint) < 1e-5,
            "idle with |measured − setpoint| = {}",
            max_diff(&last.joints, &last.setpoint)
        );
    }
    following.held = b.held_cycles() - held;
    let ratio = following.check(&format!("{:?}", B::KIND));
    assert_eq!(audit.violation_count(), 0, "{}", audit.summary());
    let worst = following.worst.iter().fold(0.0, |m: f64, v| m.max(*v));
    println!(
        "{:?}: worst following error {worst:.6} rad (per joint {:?}), {:.2} of the servo model's bound; setpoint speeds up to {:?} rad/s; {} moving samples, {} missed by the client; audit: {}",
        B::KIND,
        following.worst,
        ratio,
        following.max_speed,
        following.samples,
        client.missed_states(),
        audit.summary()
    );
}

fn limits_are_never_exceeded<B: BackendUnderTest>() {
    let _one = serial();
    let b = B::start("conf_limits");
    let mut client = b.daemon().client().unwrap();
    let mut audit = LimitAudit::new();
    let q0 = client.latest_state(REPLY_TIMEOUT).unwrap().joints;
    let mut far = q0;
    for (j, d) in [0.5, -0.3, 0.3, 0.8, -0.5, 1.0].iter().enumerate() {
        far[j] += d;
    }
    // Far too short: the daemon stretches them to the limits.
    for target in [far, q0] {
        let req = CommandRequest::joint_move(client.next_request_id(), 0.1, &[target]).unwrap();
        let (end, _) = drive(&mut client, &req, |s| audit.observe(s));
        assert_eq!(end.kind(), Some(GoalEventKind::Finished), "{end:?}");
        assert!(max_diff(&end.joints, &target) < 1e-4, "{:?}", end.joints);
    }
    // A preemption at speed.
    let req = plane(&mut client, 0.6, &[[0.75, 0.15], [0.55, -0.15]]);
    let first = send_ok(&mut client, &req).unwrap();
    until(&mut client, &mut audit, |s| {
        s.cycle > first.cycle + 250 && max_setpoint_speed(s) > 0.05
    });
    let req = plane(&mut client, 0.5, &[[0.65, 0.0]]);
    let (end, _) = drive(&mut client, &req, |s| audit.observe(s));
    assert_eq!(end.kind(), Some(GoalEventKind::Finished), "{end:?}");
    // (The first goal's `aborted: preempted` event was skipped by `drive`.)
    assert_ne!(end.goal_id, first.goal_id);
    assert_eq!(
        audit.violation_count(),
        0,
        "{}; {}",
        audit.summary(),
        b.describe()
    );
    assert!(
        audit.worst_ratio > 0.9,
        "the moves did not reach the limits"
    );
    assert!(audit.jerk_differences > 500, "{}", audit.summary());
    println!("{:?}: audit {}", B::KIND, audit.summary());
}

fn stop_and_estop_behave_the_same<B: BackendUnderTest>() {
    let _one = serial();
    let b = B::start("conf_stop");
    let mut client = b.daemon().client().unwrap();
    let mut audit = LimitAudit::new();
    let path = [[0.75, 0.15], [0.55, -0.15], [0.65, 0.0]];
    let mut results = Vec::new();
    for kind in [CommandKind::Stop, CommandKind::Estop] {
        let req = plane(&mut client, 3.0, &path);
        let goal = send_ok(&mut client, &req).unwrap();
        let moving = until(&mut client, &mut audit, |s| s.cycle >= goal.cycle + 500);
        assert!(
            is_mode(&moving, Mode::Moving) && max_setpoint_speed(&moving) > 0.01,
            "not under way: {:?}",
            moving.mode()
        );
        let req = command(&mut client, kind);
        let stop = send_ok(&mut client, &req).unwrap();
        let end = client.wait_goal_end(goal.goal_id, GOAL_TIMEOUT).unwrap();
        let (reason, resting_mode) = match kind {
            CommandKind::Stop => (AbortReason::Stopped, Mode::Idle),
            _ => (AbortReason::Estopped, Mode::Estopped),
        };
        assert_eq!(end.reason(), Some(reason), "{end:?}");
        if kind == CommandKind::Estop {
            let req = plane(&mut client, 1.0, &[[0.70, 0.10]]);
            expect_rejected(&mut client, &req, RejectReason::Estopped);
        }
        let rest = until(&mut client, &mut audit, |s| {
            s.cycle > stop.cycle && setpoint_at_rest(s)
        });
        assert!(is_mode(&rest, resting_mode), "mode {:?}", rest.mode());
        let braked_s = (rest.cycle - stop.cycle) as f64 * DT;
        // The arm comes to rest on the setpoint and stays there.
        let settled = until(&mut client, &mut audit, |s| {
            max_diff(&s.joints, &s.setpoint) < 1e-5 && s.joint_vel.iter().all(|v| v.abs() < 1e-3)
        });
        let later = until(&mut client, &mut audit, |s| s.cycle >= settled.cycle + 200);
        assert!(is_mode(&later, resting_mode), "mode {:?}", later.mode());
        assert!(
            max_diff(&later.joints, &settled.joints) < 1e-4
                && max_diff(&later.setpoint, &rest.setpoint) == 0.0,
            "moved at rest: {:?} → {:?}",
            settled.joints,
            later.joints
        );
        if kind == CommandKind::Estop {
            // Latched until reset; reset keeps the setpoint where it is.
            let before = later.setpoint;
            reset(&mut client);
            let after = until(&mut client, &mut audit, |s| is_mode(s, Mode::Idle));
            let jump = max_diff(&after.setpoint, &before);
            assert!(jump < 1e-4, "the setpoint jumped {jump} rad at reset");
        }
        // Usable again.
        let req = plane(&mut client, 0.8, &[[0.65, 0.0]]);
        let (end, _) = drive(&mut client, &req, |s| audit.observe(s));
        assert_eq!(end.kind(), Some(GoalEventKind::Finished), "{end:?}");
        results.push(format!("{kind:?}: braked to rest in {braked_s:.3} s"));
    }
    assert_eq!(
        audit.violation_count(),
        0,
        "{}; {}",
        audit.summary(),
        b.describe()
    );
    println!(
        "{:?}: {}; audit {}",
        B::KIND,
        results.join(", "),
        audit.summary()
    );
}

fn a_drive_trip_surfaces_as_a_fault<B: BackendUnderTest>() {
    let _one = serial();
    let b = B::start_fragile("conf_trip");
    let mut client = b.daemon().client().unwrap();
    let mut audit = FaultAudit::default();
    let req = plane(&mut client, 1.0, &[[0.75, 0.15]]);
    let goal = send_ok(&mut client, &req).unwrap();
    let faulted = wait_state(
        &mut client,
        GOAL_TIMEOUT,
        |s| audit.observe(s),
        |s| is_mode(s, Mode::Faulted),
    )
    .unwrap();
    assert_eq!(
        faulted.fault(),
        Some(B::DRIVE_TRIP),
        "fault {:?}; {}",
        faulted.fault(),
        b.describe()
    );
    let after_s = (faulted.cycle - goal.cycle) as f64 * DT;
    let end = client.wait_goal_end(goal.goal_id, GOAL_TIMEOUT).unwrap();
    assert_eq!(end.reason(), Some(AbortReason::Fault), "{end:?}");
    let req = plane(&mut client, 1.0, &[[0.70, 0.10]]);
    expect_rejected(&mut client, &req, RejectReason::Faulted);
    // Latched: still faulted once the setpoint is at rest.
    let rest = wait_state(
        &mut client,
        GOAL_TIMEOUT,
        |s| audit.observe(s),
        setpoint_at_rest,
    )
    .unwrap();
    assert!(is_mode(&rest, Mode::Faulted), "mode {:?}", rest.mode());
    reset(&mut client);
    let idle = wait_state(
        &mut client,
        GOAL_TIMEOUT,
        |s| audit.observe(s),
        |s| is_mode(s, Mode::Idle),
    )
    .unwrap();
    // The generator restarts from the measured joints: no jump.
    let offset = max_diff(&idle.setpoint, &idle.joints);
    assert!(
        offset < 1e-6,
        "after reset the setpoint is {offset} rad from the arm"
    );
    assert_eq!(idle.fault(), Some(FaultCode::None));
    // And a move slow enough for the fragile arm works (peak 0.016 rad/s).
    let mut target = idle.joints;
    target[0] += 0.01;
    let req = CommandRequest::joint_move(client.next_request_id(), 1.0, &[target]).unwrap();
    let (end, _) = drive(&mut client, &req, |s| audit.observe(s));
    assert_eq!(
        end.kind(),
        Some(GoalEventKind::Finished),
        "{end:?}; {}",
        b.describe()
    );
    assert_eq!(audit.resets, 1);
    assert_eq!(
        audit.audit.violation_count(),
        0,
        "{}",
        audit.audit.summary()
    );
    println!(
        "{:?}: drive trip surfaced as {:?} {after_s:.3} s into the move; after reset the setpoint was {offset:.2e} rad from the arm",
        B::KIND,
        faulted.fault()
    );
}

/// One module per backend, with every test of the suite.
macro_rules! conformance {
    ($module:ident, $fixture:ty) => {
        mod $module {
            #[test]
            fn initial_state_is_readable() {
                super::initial_state_is_readable::<$fixture>();
            }
            #[test]
            fn setpoints_are_followed_within_the_servo_lag() {
                super::setpoints_are_followed_within_the_servo_lag::<$fixture>();
            }
            #[test]
            fn limits_are_never_exceeded() {
                super::limits_are_never_exceeded::<$fixture>();
            }
            #[test]
            fn stop_and_estop_behave_the_same() {
                super::stop_and_estop_behave_the_same::<$fixture>();
            }
            #[test]
            fn a_drive_trip_surfaces_as_a_fault() {
                super::a_drive_trip_surfaces_as_a_fault::<$fixture>();
            }
        }
    };
}

conformance!(sim, super::SimBackendDaemon);
conformance!(udp, super::UdpBackendDaemon);

/// The UDP backend's own fault: the arm goes away.
mod udp_link {
    use super::*;

    #[test]
    fn a_lost_arm_surfaces_as_link_lost() {
        let _one = serial();
        let mut b = UdpBackendDaemon::start("conf_lost");
        let mut client = b.daemon().client().unwrap();
        let s = client.latest_state(REPLY_TIMEOUT).unwrap();
        let q = s.joints;
        let stopped_at = Instant::now();
        b.emulator.take().unwrap().stop();
        let faulted = wait_state(
            &mut client,
            GOAL_TIMEOUT,
            |_| {},
            |s| is_mode(s, Mode::Faulted),
        )
        .unwrap();
        let after = stopped_at.elapsed();
        assert_eq!(
            faulted.fault(),
            Some(FaultCode::LinkLost),
            "{}",
            b.describe()
        );
        assert!(max_diff(&faulted.setpoint, &q) < 1e-9);
        // Nobody there: reset is refused, motion too.
        let req = command(&mut client, CommandKind::Reset);
        expect_rejected(&mut client, &req, RejectReason::Faulted);
        let req = plane(&mut client, 1.0, &[[0.70, 0.10]]);
        expect_rejected(&mut client, &req, RejectReason::Faulted);
        // A new arm at the same address: reset opens a new session.
        b.emulator = Some(Emulator::spawn(b.arm_addr, b.arm_config).unwrap());
        reset(&mut client);
        let idle = wait_state(
            &mut client,
            GOAL_TIMEOUT,
            |_| {},
            |s| is_mode(s, Mode::Idle),
        )
        .unwrap();
        assert!(max_diff(&idle.setpoint, &idle.joints) < 1e-6);
        let req = plane(&mut client, 0.8, &[[0.70, 0.10]]);
        let (end, _) = drive(&mut client, &req, |_| {});
        assert_eq!(end.kind(), Some(GoalEventKind::Finished), "{end:?}");
        assert_eq!(b.emulator().stats().sessions, 1);
        println!(
            "udp: link_lost in the state stream {:.1} ms after the emulator stopped",
            after.as_secs_f64() * 1e3
        );
    }
}

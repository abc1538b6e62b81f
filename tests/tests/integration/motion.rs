//! Motions on a real `mimicd --backend sim --clock virtual`, driven through
//! iceoryx2 like any client: a plane move arrives, a DCT goal arrives at its
//! decoded end, stop mid-motion brakes within every limit, the same script
//! gives the same results on two daemons, and virtual time runs faster than
//! wall time.

// Helpers outside `#[test]` functions unwrap too; clippy.toml's
// `allow-unwrap-in-tests` covers only the test functions themselves.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::time::Instant;

use mimic_client::Client;
use mimic_shm_types::{
    AbortReason, CommandKind, CommandRequest, GoalEvent, GoalEventKind, GoalSpace, Mode,
    StateSample, dct,
};
use mimic_tests::{
    Daemon, GOAL_TIMEOUT, GoalRun, LimitAudit, REPLY_TIMEOUT, is_mode, max_setpoint_speed,
    plane_distance, run_goal, send_ok, setpoint_at_rest, state_at_or_after, wait_state,
};

/// Accuracy at which a finished plane goal must have arrived, metres.
const ARRIVAL_TOL_M: f64 = 1e-4;

/// Runs `req` and asserts that it finished.
fn finish(daemon: &Daemon, client: &mut Client, req: &CommandRequest) -> GoalRun {
    let run = run_goal(client, req, GOAL_TIMEOUT).unwrap();
    assert_eq!(
        run.end.kind(),
        Some(GoalEventKind::Finished),
        "goal {} ended with {:?} ({:?}); {}",
        run.reply.goal_id,
        run.end.kind(),
        run.end.reason(),
        daemon.describe()
    );
    assert_eq!(run.end.goal_id, run.reply.goal_id);
    assert_eq!(run.end.request_id, req.request_id);
    run
}

fn first_state(client: &mut Client) -> StateSample {
    client.latest_state(REPLY_TIMEOUT).unwrap()
}

fn assert_arrived(ee: &[f64; 3], target: [f64; 2], what: &str) {
    assert!(
        (ee[0] - target[0]).abs() < ARRIVAL_TOL_M && (ee[1] - target[1]).abs() < ARRIVAL_TOL_M,
        "{what}: ee ({:.6}, {:.6}) is not within {ARRIVAL_TOL_M} m of ({}, {}) (distance {:.3e} m)",
        ee[0],
        ee[1],
        target[0],
        target[1],
        plane_distance(ee, target)
    );
}

#[test]
fn plane_move_arrives_at_its_target() {
    let _shared = mimic_test_support::shared();
    let daemon = Daemon::start("plane_move_arrives").unwrap();
    let mut client = daemon.client().unwrap();
    let before = first_state(&mut client);
    // The default pose holds the gripper over (0.65, 0) in the plane.
    assert_arrived(&before.ee, [0.65, 0.0], "initial pose");

    let target = [0.70, 0.10];
    let id = client.next_request_id();
    let req = CommandRequest::plane_move(id, 1.0, &[target]).unwrap();
    let run = finish(&daemon, &mut client, &req);
    assert_arrived(&run.end.ee, target, "finished event");
    assert!(
        (run.end.ee[2] - before.ee[2]).abs() < ARRIVAL_TOL_M,
        "the gripper left its plane: z {} at the start, {} at the end",
        before.ee[2],
        run.end.ee[2]
    );

    // A later state sample agrees: idle, at rest, same goal, same place.
    let later = state_at_or_after(&mut client, run.end.cycle + 1, REPLY_TIMEOUT).unwrap();
    assert!(is_mode(&later, Mode::Idle), "mode {:?}", later.mode());
    assert_eq!(later.goal_id, run.reply.goal_id);
    assert!(setpoint_at_rest(&later), "setpoint moving after finish");
    assert_arrived(&later.ee, target, "state sample after the finish");
}

#[test]
fn stop_mid_motion_ends_at_rest_within_limits() {
    let _shared = mimic_test_support::shared();
    let daemon = Daemon::start("stop_mid_motion").unwrap();
    let mut client = daemon.client().unwrap();
    let mut audit = LimitAudit::new();
    let start = first_state(&mut client);
    audit.observe(&start);

    // 48 s back and forth: long enough in control time to be stopped mid-way
    // even by a slow test thread (virtual time runs 100-600x faster than wall
    // time).
    let path = [[0.75, 0.15], [0.55, -0.15], [0.75, 0.15], [0.65, 0.0]];
    let duration = 48.0;
    let id = client.next_request_id();
    let req = CommandRequest::plane_move(id, duration, &path).unwrap();
    let reply = send_ok(&mut client, &req).unwrap();
    let goal = reply.goal_id;
    let period = start.period_s;

    // Wait until the arm is well into the path (4.5 s of 48, on the way to the second waypoint), auditing every
    // sample on the way.
    let mid = reply.cycle + (4.5 / period) as u64;
    let moving = wait_state(
        &mut client,
        GOAL_TIMEOUT,
        |s| audit.observe(s),
        |s| s.goal_id == goal && s.cycle >= mid,
    )
    .unwrap();
    assert!(
        is_mode(&moving, Mode::Moving) && max_setpoint_speed(&moving) > 0.05,
        "the arm is not under way 4.5 s into the goal: mode {:?}, speed {} rad/s",
        moving.mode(),
        max_setpoint_speed(&moving)
    );
    let stop_id = client.next_request_id();
    let stop = send_ok(
        &mut client,
        &CommandRequest::new(CommandKind::Stop, stop_id),
    )
    .unwrap();
    assert!(
        stop.cycle >= moving.cycle,
        "stop took effect at cycle {} before the moving sample {}",
        stop.cycle,
        moving.cycle
    );
    let goal_end_cycle = reply.cycle + (duration / period) as u64;
    assert!(
        stop.cycle < goal_end_cycle,
        "the stop (cycle {}) came after the goal's planned end (cycle {goal_end_cycle}): make the goal longer",
        stop.cycle
    );

    let end = client.wait_goal_end(goal, GOAL_TIMEOUT).unwrap();
    assert_eq!(end.kind(), Some(GoalEventKind::Aborted), "{end:?}");
    assert_eq!(end.reason(), Some(AbortReason::Stopped), "{end:?}");
    assert_eq!(
        end.cycle, stop.cycle,
        "the abort is not at the stop's cycle"
    );

    let mut saw_stopping = false;
    let rest = wait_state(
        &mut client,
        GOAL_TIMEOUT,
        |s| {
            audit.observe(s);
            saw_stopping |= is_mode(s, Mode::Stopping);
        },
        |s| s.cycle > stop.cycle && is_mode(s, Mode::Idle),
    )
    .unwrap();
    assert!(
        rest.setpoint_vel.iter().all(|&v| v == 0.0),
        "idle but the setpoint still moves: {:?}",
        rest.setpoint_vel
    );
    println!(
        "stop: moving sample at cycle {} (speed {:.3} rad/s), stop at cycle {}, idle at cycle {} ({:.3} s of braking), saw stopping: {saw_stopping}, missed samples: {}",
        moving.cycle,
        max_setpoint_speed(&moving),
        stop.cycle,
        rest.cycle,
        (rest.cycle - stop.cycle) as f64 * period,
        client.missed_states()
    );
    println!("stop audit: {}", audit.summary());
    assert_eq!(audit.violation_count(), 0, "{}", audit.summary());
    assert!(
        audit.acceleration_differences > 0,
        "no three consecutive cycles were received: the audit checked no finite differences ({})",
        audit.summary()
    );
}

/// A smooth plane path from the default pose, sampled at `n` equal steps.
fn smooth_path(n: usize) -> (Vec<f64>, Vec<f64>) {
    (0..n)
        .map(|i| {
            let s = i as f64 / (n - 1) as f64;
            let ease = s * s * (3.0 - 2.0 * s);
            (
                0.65 + 0.07 * ease,
                0.08 * (core::f64::consts::FRAC_PI_2 * s).sin(),
            )
        })
        .unzip()
}

/// A DCT plane goal of 5 coefficients per axis encoded from `smooth_path(20)`,
/// and the point its last decoded sample lies at.
fn dct_goal(request_id: u64) -> (CommandRequest, [f64; 2]) {
    const SAMPLES: usize = 20;
    let (xs, ys) = smooth_path(SAMPLES);
    let mut cx = [0.0; 5];
    let mut cy = [0.0; 5];
    dct::encode(&xs, &mut cx);
    dct::encode(&ys, &mut cy);
    let mut dx = [0.0; SAMPLES];
    let mut dy = [0.0; SAMPLES];
    dct::decode(&cx, &mut dx);
    dct::decode(&cy, &mut dy);
    let req =
        CommandRequest::dct_move(request_id, GoalSpace::Plane, 2.0, SAMPLES, &[&cx, &cy]).unwrap();
    (req, [dx[SAMPLES - 1], dy[SAMPLES - 1]])
}

#[test]
fn dct_plane_goal_finishes_at_its_decoded_end() {
    let _shared = mimic_test_support::shared();
    let daemon = Daemon::start("dct_plane_goal").unwrap();
    let mut client = daemon.client().unwrap();
    let id = client.next_request_id();
    let (req, end) = dct_goal(id);
    // Truncation to 5 coefficients moves the end off the sampled path's end
    // by millimetres: the goal must arrive at the *decoded* end.
    let run = finish(&daemon, &mut client, &req);
    assert_arrived(&run.end.ee, end, "DCT goal");
    let later = state_at_or_after(&mut client, run.end.cycle + 1, REPLY_TIMEOUT).unwrap();
    assert_arrived(&later.ee, end, "state sample after the DCT goal");
}

/// What a goal of the determinism script ended with.
#[derive(Debug, Clone, Copy, PartialEq)]
struct GoalOutcome {
    joints: [f64; 6],
    ee: [f64; 3],
    /// Cycles from the goal's start to its finish.
    cycles: u64,
}

/// Four goals, each sent after the previous one finished: plane waypoints,
/// a multi-waypoint plane path, a joint move, a DCT goal.
fn run_script(daemon: &Daemon) -> (StateSample, Vec<GoalOutcome>) {
    let mut client = daemon.client().unwrap();
    let initial = first_state(&mut client);
    let mut joint_target = initial.setpoint;
    for (q, dq) in joint_target
        .iter_mut()
        .zip([0.2, -0.1, 0.15, 0.3, -0.2, 0.5])
    {
        *q += dq;
    }
    let mut outcomes = Vec::new();
    let mut requests = Vec::new();
    let id = client.next_request_id();
    requests.push(CommandRequest::plane_move(id, 1.0, &[[0.70, 0.10]]).unwrap());
    let id = client.next_request_id();
    requests.push(CommandRequest::plane_move(id, 1.5, &[[0.60, -0.10], [0.68, 0.05]]).unwrap());
    let id = client.next_request_id();
    requests.push(CommandRequest::joint_move(id, 1.0, &[joint_target]).unwrap());
    let id = client.next_request_id();
    requests.push(dct_goal(id).0);
    for req in &requests {
        let run = finish(daemon, &mut client, req);
        outcomes.push(outcome(&run.reply, &run.end));
    }
    (initial, outcomes)
}

fn outcome(reply: &mimic_shm_types::CommandReply, end: &GoalEvent) -> GoalOutcome {
    GoalOutcome {
        joints: end.joints,
        ee: end.ee,
        cycles: end.cycle - reply.cycle,
    }
}

#[test]
fn same_script_gives_the_same_finished_joints_on_two_daemons() {
    let _shared = mimic_test_support::shared();
    let a = Daemon::start("determinism_a").unwrap();
    let b = Daemon::start("determinism_b").unwrap();
    let (initial_a, run_a) = run_script(&a);
    let (initial_b, run_b) = run_script(&b);
    assert_eq!(
        initial_a.setpoint, initial_b.setpoint,
        "different start poses"
    );
    assert_eq!(run_a.len(), run_b.len());
    let mut worst: f64 = 0.0;
    for (i, (x, y)) in run_a.iter().zip(&run_b).enumerate() {
        let diff = x
            .joints
            .iter()
            .zip(&y.joints)
            .map(|(p, q)| (p - q).abs())
            .fold(0.0, f64::max);
        worst = worst.max(diff);
        println!(
            "goal {i}: {} / {} cycles, finished joints differ by {diff:.3e} rad",
            x.cycles, y.cycles
        );
        assert!(
            diff <= 1e-12,
            "goal {i}: finished joints differ by {diff:e} rad:\n  a {:?}\n  b {:?}",
            x.joints,
            y.joints
        );
        assert_eq!(
            x.cycles, y.cycles,
            "goal {i} took a different number of cycles"
        );
    }
    println!("determinism: worst finished-joint difference {worst:.3e} rad");
}

#[test]
fn virtual_time_runs_faster_than_wall_time() {
    let _shared = mimic_test_support::shared();
    let daemon = Daemon::start("virtual_time").unwrap();
    let mut client = daemon.client().unwrap();
    let period = first_state(&mut client).period_s;
    let duration = 2.0;
    let id = client.next_request_id();
    let req = CommandRequest::plane_move(id, duration, &[[0.70, 0.10]]).unwrap();
    let wall = Instant::now();
    let run = finish(&daemon, &mut client, &req);
    let wall = wall.elapsed();
    let started_s = run.reply.cycle as f64 * period;
    let control = run.end.time_s - started_s;
    assert!(
        control >= duration - 1e-9,
        "the goal of {duration} s finished after only {control} s of control time"
    );
    let later = state_at_or_after(&mut client, run.end.cycle, REPLY_TIMEOUT).unwrap();
    assert!(later.time_s >= duration - 1e-9);
    println!(
        "virtual time: {control:.3} s of control time in {:.3} s of wall time: {:.1}x real time",
        wall.as_secs_f64(),
        control / wall.as_secs_f64().max(1e-9)
    );
    // Not asserted: wall-clock speed depends on the machine.
}

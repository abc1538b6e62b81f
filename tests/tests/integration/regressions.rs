//! Regression tests for daemon bugs these hardware-in-the-loop tests found,
//! each named after the bug it pins (both fixed: the generator now continues
//! a plan that ends within the period with zero jerk, and reset keeps the held
//! setpoint when the arm only lags it).

// Helpers outside `#[test]` functions unwrap too; clippy.toml's
// `allow-unwrap-in-tests` covers only the test functions themselves.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use mimic_shm_types::{CommandKind, CommandRequest, GoalEventKind, Mode};
use mimic_tests::{
    Daemon, GOAL_TIMEOUT, LimitAudit, REPLY_TIMEOUT, is_mode, send_ok, setpoint_at_rest, wait_state,
};

/// The back-and-forth plane path the lifecycle tests use.
const PATH: [[f64; 2]; 4] = [[0.75, 0.15], [0.55, -0.15], [0.75, 0.15], [0.65, 0.0]];

/// Found: plane goals on `PATH` slower than about 18 s fault with
/// `jerk_limit` (e.g. 20 s: joint 3 at -93.5 rad/s³ against 60, 4.514 s into
/// the goal, every run; 18, 19, 21, 22, 23, 25 and 28 s fault too, near a
/// waypoint), although every joint moves at a few hundredths of its
/// velocity limit. The generator's tracking output breaks the jerk limit and
/// the monitor catches it. The fault reaction then holds the setpoint where
/// it was, a one-cycle velocity step, so the published stream breaks the
/// acceleration limit (22.7 rad/s² against 6) and the jerk limit (2.3e4
/// against 60), while its `setpoint_vel` and `setpoint_acc` say 0.
#[test]
fn slow_plane_goals_finish_without_a_jerk_fault() {
    let _shared = mimic_test_support::shared();
    let daemon = Daemon::start("slow_plane_goals").unwrap();
    let mut client = daemon.client().unwrap();
    let mut failures = Vec::new();
    for duration in [18.0, 20.0, 25.0, 28.0] {
        let mut audit = LimitAudit::new();
        let id = client.next_request_id();
        let req = CommandRequest::plane_move(id, duration, &PATH).unwrap();
        let reply = send_ok(&mut client, &req).unwrap();
        let end = wait_state(
            &mut client,
            GOAL_TIMEOUT,
            |s| audit.observe(s),
            |s| s.cycle > reply.cycle && !is_mode(s, Mode::Moving) && setpoint_at_rest(s),
        )
        .unwrap();
        if !is_mode(&end, Mode::Idle) || audit.violation_count() > 0 {
            failures.push(format!(
                "{duration} s: mode {:?}, fault {:?} on joint {} at cycle {} ({:.3} s into the goal); {}",
                end.mode(),
                end.fault(),
                end.fault_joint + 1,
                end.cycle,
                (end.cycle - reply.cycle) as f64 * end.period_s,
                audit.summary()
            ));
            let reset = CommandRequest::new(CommandKind::Reset, client.next_request_id());
            send_ok(&mut client, &reset).unwrap();
        }
        // Back to the start of the path for the next duration.
        let id = client.next_request_id();
        let home = CommandRequest::plane_move(id, 1.0, &[[0.65, 0.0]]).unwrap();
        let home = send_ok(&mut client, &home).unwrap();
        let end = client.wait_goal_end(home.goal_id, GOAL_TIMEOUT).unwrap();
        assert_eq!(end.kind(), Some(GoalEventKind::Finished), "{end:?}");
    }
    assert!(failures.is_empty(), "{}", failures.join("\n"));
}

/// Found: a reset sent as soon as the e-stop brake reaches rest restarts the
/// generator from the *measured* joints, which still lag the setpoint by the
/// servo's residual (about 1e-5 rad on joint 3): the setpoint steps by that
/// much in one cycle, i.e. a finite-difference acceleration of 11 rad/s²
/// against 6 and a jerk of 2.2e4 rad/s³ against 60. Waiting 0.5 s before the
/// reset avoids it (the residual is then 2e-16 rad).
#[test]
fn reset_right_after_estop_keeps_the_setpoint_stream_within_limits() {
    let _shared = mimic_test_support::shared();
    let daemon = Daemon::start("reset_after_estop").unwrap();
    let mut client = daemon.client().unwrap();
    let mut audit = LimitAudit::new();
    let id = client.next_request_id();
    let req = CommandRequest::plane_move(id, 6.0, &PATH).unwrap();
    let reply = send_ok(&mut client, &req).unwrap();
    let period = client.latest_state(REPLY_TIMEOUT).unwrap().period_s;
    let mid = reply.cycle + (2.0 / period) as u64;
    wait_state(
        &mut client,
        GOAL_TIMEOUT,
        |s| audit.observe(s),
        |s| s.cycle >= mid,
    )
    .unwrap();
    let estop = CommandRequest::new(CommandKind::Estop, client.next_request_id());
    send_ok(&mut client, &estop).unwrap();
    wait_state(
        &mut client,
        GOAL_TIMEOUT,
        |s| audit.observe(s),
        setpoint_at_rest,
    )
    .unwrap();
    let reset = CommandRequest::new(CommandKind::Reset, client.next_request_id());
    let reset = send_ok(&mut client, &reset).unwrap();
    wait_state(
        &mut client,
        REPLY_TIMEOUT,
        |s| audit.observe(s),
        |s| s.cycle > reset.cycle + 10,
    )
    .unwrap();
    assert_eq!(audit.violation_count(), 0, "{}", audit.summary());
}

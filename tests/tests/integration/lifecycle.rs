//! Life-cycle of a real `mimicd` and its clients: e-stop and reset, a client
//! killed with SIGKILL mid-motion, the daemon killed with SIGKILL and
//! restarted on the same prefix, and SIGTERM during a move.
//!
//! Child processes: `client_killed_mid_motion_leaves_the_daemon_healthy`
//! re-executes this test binary to run only `child_process_entry`, with
//! `MIMIC_TEST_CHILD=client:<prefix>` in its environment. Without that
//! variable `child_process_entry` returns at once (it shows up as a passing
//! test that does nothing).

// Helpers outside `#[test]` functions unwrap too; clippy.toml's
// `allow-unwrap-in-tests` covers only the test functions themselves.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::time::{Duration, Instant};

use mimic_client::{Client, ClientError};
use mimic_shm_types::{
    AbortReason, CommandKind, CommandRequest, GoalEvent, GoalEventKind, Mode, RejectReason,
    StateSample,
};
use mimic_tests::{
    ChildProcess, Daemon, EXIT_TIMEOUT, GOAL_TIMEOUT, LimitAudit, REPLY_TIMEOUT, is_mode,
    max_setpoint_speed, run_goal, send_ok, setpoint_at_rest, state_at_or_after, wait_state,
};

/// The environment variable that selects the child mode.
const CHILD_ENV: &str = "MIMIC_TEST_CHILD";
/// Longest a child process lives if nobody kills it.
const CHILD_LIFETIME: Duration = Duration::from_secs(60);
/// Control time of the long moves that get interrupted: long enough that a
/// slow test thread still finds them running. Virtual time runs 100-600x
/// faster than wall time while the setpoint follows a feasible reference, so
/// a 12 s move could end before the test's command arrived (seen once).
const LONG_MOVE_S: f64 = 48.0;

/// A long back-and-forth plane path: `duration` seconds of control time.
fn long_move(request_id: u64, duration: f64) -> CommandRequest {
    let path = [[0.75, 0.15], [0.55, -0.15], [0.75, 0.15], [0.65, 0.0]];
    CommandRequest::plane_move(request_id, duration, &path).unwrap()
}

fn short_move(client: &mut Client) -> CommandRequest {
    let id = client.next_request_id();
    CommandRequest::plane_move(id, 1.0, &[[0.70, 0.10]]).unwrap()
}

fn assert_finishes(daemon: &Daemon, client: &mut Client) -> GoalEvent {
    let req = short_move(client);
    let run = run_goal(client, &req, GOAL_TIMEOUT).unwrap();
    assert_eq!(
        run.end.kind(),
        Some(GoalEventKind::Finished),
        "{:?} ({:?}); {}",
        run.end.kind(),
        run.end.reason(),
        daemon.describe()
    );
    run.end
}

/// Waits until the goal that started at `start_cycle` has run for `seconds`
/// of control time, auditing every sample on the way.
fn wait_into_goal(
    client: &mut Client,
    start_cycle: u64,
    seconds: f64,
    audit: &mut LimitAudit,
) -> StateSample {
    let s = wait_state(
        client,
        GOAL_TIMEOUT,
        |s| audit.observe(s),
        |s| s.cycle >= start_cycle + (seconds / s.period_s) as u64,
    )
    .unwrap();
    assert!(
        is_mode(&s, Mode::Moving) && max_setpoint_speed(&s) > 0.005,
        "not under way {seconds} s into the goal: mode {:?}, speed {}",
        s.mode(),
        max_setpoint_speed(&s)
    );
    s
}

fn expect_rejected(client: &mut Client, req: &CommandRequest, reason: RejectReason) {
    let reply = client.request(req, REPLY_TIMEOUT).unwrap();
    let rejection = reply.outcome().expect_err("accepted, expected a rejection");
    assert_eq!(rejection.reason, reason, "{reply:?}");
}

#[test]
fn estop_rejects_motion_until_reset() {
    let _shared = mimic_test_support::shared();
    let daemon = Daemon::start("estop_reset").unwrap();
    let mut client = daemon.client().unwrap();
    let mut audit = LimitAudit::new();

    let id = client.next_request_id();
    let goal = send_ok(&mut client, &long_move(id, LONG_MOVE_S)).unwrap();
    wait_into_goal(&mut client, goal.cycle, 4.5, &mut audit);
    let estop = CommandRequest::new(CommandKind::Estop, client.next_request_id());
    let estop = send_ok(&mut client, &estop).unwrap();
    let end = client.wait_goal_end(goal.goal_id, GOAL_TIMEOUT).unwrap();
    assert_eq!(end.kind(), Some(GoalEventKind::Aborted), "{end:?}");
    assert_eq!(end.reason(), Some(AbortReason::Estopped), "{end:?}");

    // Rejected while braking and once at rest.
    let req = short_move(&mut client);
    expect_rejected(&mut client, &req, RejectReason::Estopped);
    let rest = wait_state(
        &mut client,
        GOAL_TIMEOUT,
        |s| audit.observe(s),
        |s| s.cycle > estop.cycle && setpoint_at_rest(s),
    )
    .unwrap();
    assert!(is_mode(&rest, Mode::Estopped), "mode {:?}", rest.mode());
    println!(
        "estop: braked to rest in {:.3} s; audit: {}",
        (rest.cycle - estop.cycle) as f64 * rest.period_s,
        audit.summary()
    );
    assert_eq!(audit.violation_count(), 0, "{}", audit.summary());
    let req = short_move(&mut client);
    expect_rejected(&mut client, &req, RejectReason::Estopped);

    // The reset restarts the generator from the measured joints, so the
    // setpoint may step by the servo's residual error (a limit violation,
    // pinned in `regressions.rs`): the audit starts afresh after it.
    let reset = CommandRequest::new(CommandKind::Reset, client.next_request_id());
    let reset = send_ok(&mut client, &reset).unwrap();
    let after = state_at_or_after(&mut client, reset.cycle, REPLY_TIMEOUT).unwrap();
    assert!(
        is_mode(&after, Mode::Idle),
        "mode {:?} after reset",
        after.mode()
    );
    let step = rest
        .setpoint
        .iter()
        .zip(&after.setpoint)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    println!("reset: setpoint stepped by {step:.3e} rad");
    assert!(step < 1e-3, "the reset moved the setpoint by {step} rad");

    audit.restart();
    let req = short_move(&mut client);
    let run = run_goal(&mut client, &req, GOAL_TIMEOUT).unwrap();
    assert_eq!(
        run.end.kind(),
        Some(GoalEventKind::Finished),
        "{:?}",
        run.end
    );
    wait_state(
        &mut client,
        REPLY_TIMEOUT,
        |s| audit.observe(s),
        |s| s.cycle > run.end.cycle,
    )
    .unwrap();
    assert_eq!(audit.violation_count(), 0, "{}", audit.summary());
}

/// Not a test of its own: the entry point of child processes (see the module
/// documentation). With `MIMIC_TEST_CHILD=client:<prefix>` it connects,
/// starts a 12 s move, prints `READY <goal id>` and waits to be killed.
#[test]
fn child_process_entry() {
    let _shared = mimic_test_support::shared();
    let Ok(role) = std::env::var(CHILD_ENV) else {
        return;
    };
    let prefix = role
        .strip_prefix("client:")
        .unwrap_or_else(|| panic!("unknown child role '{role}'"));
    let mut client = Client::connect(prefix).unwrap();
    let id = client.next_request_id();
    let reply = send_ok(&mut client, &long_move(id, LONG_MOVE_S)).unwrap();
    println!("READY {}", reply.goal_id);
    let born = Instant::now();
    while born.elapsed() < CHILD_LIFETIME {
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn client_killed_mid_motion_leaves_the_daemon_healthy() {
    let _shared = mimic_test_support::shared();
    let daemon = Daemon::start("client_killed").unwrap();
    let role = format!("client:{}", daemon.prefix());
    let child = ChildProcess::spawn(
        &mimic_test_support::test_name(module_path!(), "child_process_entry"),
        CHILD_ENV,
        &role,
        Duration::from_secs(20),
    )
    .unwrap();
    let goal: u64 = child
        .ready_line()
        .trim_start_matches("READY")
        .trim()
        .parse()
        .unwrap_or_else(|e| panic!("bad READY line '{}': {e}", child.ready_line()));
    child.kill9().unwrap();

    // A fresh client after the kill: the daemon still runs the goal.
    let mut client = daemon.client().unwrap();
    let mut audit = LimitAudit::new();
    let now = client.latest_state(REPLY_TIMEOUT).unwrap();
    assert_eq!(now.goal_id, goal, "the state names another goal");
    if is_mode(&now, Mode::Moving) {
        // It continues (cycles advance, same goal) and finishes.
        let later = wait_state(
            &mut client,
            GOAL_TIMEOUT,
            |s| audit.observe(s),
            |s| s.cycle >= now.cycle + 100,
        )
        .unwrap();
        assert_eq!(later.goal_id, goal);
        let end = client.wait_goal_end(goal, GOAL_TIMEOUT).unwrap();
        assert_eq!(
            end.kind(),
            Some(GoalEventKind::Finished),
            "the orphaned goal ended with {:?} ({:?})",
            end.kind(),
            end.reason()
        );
        println!(
            "client killed at cycle ~{}: its goal {goal} finished at cycle {}",
            now.cycle, end.cycle
        );
    } else {
        assert!(is_mode(&now, Mode::Idle), "mode {:?}", now.mode());
        println!("client killed: its goal {goal} had already finished");
    }
    wait_state(
        &mut client,
        GOAL_TIMEOUT,
        |s| audit.observe(s),
        |s| is_mode(s, Mode::Idle) && setpoint_at_rest(s),
    )
    .unwrap();
    assert_eq!(audit.violation_count(), 0, "{}", audit.summary());

    // The next client can move, and stop, the arm.
    assert_finishes(&daemon, &mut client);
    let id = client.next_request_id();
    let goal = send_ok(&mut client, &long_move(id, LONG_MOVE_S)).unwrap();
    wait_into_goal(&mut client, goal.cycle, 1.0, &mut audit);
    let stop = CommandRequest::new(CommandKind::Stop, client.next_request_id());
    send_ok(&mut client, &stop).unwrap();
    let end = client.wait_goal_end(goal.goal_id, GOAL_TIMEOUT).unwrap();
    assert_eq!(end.reason(), Some(AbortReason::Stopped), "{end:?}");
}

#[test]
fn daemon_killed_with_sigkill_restarts_on_the_same_prefix() {
    let _shared = mimic_test_support::shared();
    let mut first = Daemon::start("daemon_killed").unwrap();
    let prefix = first.prefix().to_owned();
    let mut old_client = first.client().unwrap();
    assert_finishes(&first, &mut old_client);

    // Killed mid-motion, with a client still holding the services open.
    let id = old_client.next_request_id();
    let goal = send_ok(&mut old_client, &long_move(id, LONG_MOVE_S)).unwrap();
    wait_into_goal(&mut old_client, goal.cycle, 1.0, &mut LimitAudit::new());
    let status = first.kill9().unwrap();
    assert!(!status.success(), "{status}");

    // The old client notices at once instead of waiting for its timeout.
    let req = short_move(&mut old_client);
    let asked = Instant::now();
    match old_client.request(&req, Duration::from_secs(5)) {
        Err(ClientError::NoDaemon { .. }) => {}
        other => panic!("request to a killed daemon: {other:?}"),
    }
    println!(
        "killed daemon noticed by its client in {:?}",
        asked.elapsed()
    );

    let mut second = Daemon::start_on(&prefix).unwrap();
    let mut client = second.client().unwrap();
    let s = client.latest_state(REPLY_TIMEOUT).unwrap();
    assert!(is_mode(&s, Mode::Idle), "mode {:?}", s.mode());
    assert_finishes(&second, &mut client);
    // The client that outlived the first daemon works with the second.
    assert_finishes(&second, &mut old_client);
    drop(old_client);
    drop(client);
    let status = second.sigterm_and_wait().unwrap();
    assert_eq!(status.code(), Some(0), "idle SIGTERM: {status}");

    // And once more, with no client left over from before.
    let third = Daemon::start_on(&prefix).unwrap();
    let mut client = third.client().unwrap();
    assert_finishes(&third, &mut client);
}

#[test]
fn sigterm_during_a_move_brakes_to_rest_and_exits_0() {
    let _shared = mimic_test_support::shared();
    let mut daemon = Daemon::start("sigterm").unwrap();
    let mut client = daemon.client().unwrap();
    let mut audit = LimitAudit::new();
    let id = client.next_request_id();
    let goal = send_ok(&mut client, &long_move(id, LONG_MOVE_S)).unwrap();
    let moving = wait_into_goal(&mut client, goal.cycle, 4.5, &mut audit);

    daemon.signal(libc::SIGTERM).unwrap();
    let start = Instant::now();
    let mut states = Vec::new();
    let mut last: Option<StateSample> = None;
    let mut end: Option<GoalEvent> = None;
    let status = loop {
        states.clear();
        // After the exit the subscriber may still hold the last samples;
        // a failed receive once the daemon is gone is not an error here.
        if client.drain_states(&mut states).is_ok() {
            for s in &states {
                audit.observe(s);
                last = Some(*s);
            }
        }
        while let Ok(Some(e)) = client.next_event(Duration::ZERO) {
            if e.goal_id == goal.goal_id && e.kind() != Some(GoalEventKind::Started) {
                end = Some(e);
            }
        }
        if let Some(status) = daemon.try_wait().unwrap() {
            break status;
        }
        assert!(
            start.elapsed() < EXIT_TIMEOUT,
            "no exit {EXIT_TIMEOUT:?} after SIGTERM; {}",
            daemon.describe()
        );
        std::thread::sleep(Duration::from_micros(200));
    };
    assert_eq!(
        status.code(),
        Some(0),
        "exit {status}; log:\n{}",
        daemon.log_tail()
    );
    let end = end.expect("no end event for the goal running at SIGTERM");
    assert_eq!(end.kind(), Some(GoalEventKind::Aborted), "{end:?}");
    assert_eq!(end.reason(), Some(AbortReason::Shutdown), "{end:?}");
    let last = last.expect("no state sample after SIGTERM");
    println!(
        "sigterm: moving at {:.3} rad/s at cycle {}, shutdown abort at cycle {}, last sample cycle {} (mode {:?}, speed {:.3e}); audit: {}",
        max_setpoint_speed(&moving),
        moving.cycle,
        end.cycle,
        last.cycle,
        last.mode(),
        max_setpoint_speed(&last),
        audit.summary()
    );
    assert!(
        last.setpoint_vel.iter().all(|&v| v == 0.0),
        "the last sample before the exit (cycle {}) still moves: {:?}",
        last.cycle,
        last.setpoint_vel
    );
    assert_eq!(audit.violation_count(), 0, "{}", audit.summary());
}

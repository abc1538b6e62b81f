//! Every kind of malformed or impossible command, sent over iceoryx2 to a real
//! `mimicd` as raw `CommandRequest`s built by hand: each is rejected with its
//! reason (and the offending index where there is one), a goal running
//! meanwhile is not disturbed, and the daemon keeps running and moving.

// Helpers outside `#[test]` functions unwrap too; clippy.toml's
// `allow-unwrap-in-tests` covers only the test functions themselves.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use mimic_client::Client;
use mimic_shm_types::{
    CommandKind, CommandReply, CommandRequest, GoalEventKind, GoalSpace, MAX_DCT_COEFFS,
    MAX_DURATION_S, MAX_WAYPOINTS, Mode, RejectReason, ReplyStatus, VERSION,
};
use mimic_tests::{
    Daemon, GOAL_TIMEOUT, LimitAudit, REPLY_TIMEOUT, is_mode, run_goal, send_ok, setpoint_at_rest,
    wait_state,
};

/// A valid three-waypoint plane move, the base every bad case mutates.
fn plane_request(request_id: u64) -> CommandRequest {
    CommandRequest::plane_move(request_id, 1.0, &[[0.66, 0.02], [0.68, 0.04], [0.70, 0.05]])
        .unwrap()
}

/// A valid DCT plane goal (constant path at the default pose).
fn dct_request(request_id: u64) -> CommandRequest {
    let n = 20f64.sqrt();
    CommandRequest::dct_move(
        request_id,
        GoalSpace::Plane,
        1.0,
        20,
        &[&[0.65 * n, 0.0], &[0.0, 0.01]],
    )
    .unwrap()
}

struct Case {
    name: &'static str,
    request: CommandRequest,
    reason: RejectReason,
    index: Option<u32>,
}

/// A bad case: a name, how it spoils a valid request, what the daemon must answer.
type Spoil = (
    &'static str,
    fn(&mut CommandRequest),
    RejectReason,
    Option<u32>,
);

/// Makes a valid request with the given request id.
type Base = fn(u64) -> CommandRequest;

// The tables stay one case a line.

/// Spoils of the valid three-waypoint plane move.
#[rustfmt::skip]
const PLANE_CASES: &[Spoil] = {
    use RejectReason::*;
    &[
        ("NaN waypoint", |r| r.goal.points[1][0] = f64::NAN, NonFinite, Some(1)),
        ("-inf waypoint", |r| r.goal.points[2][1] = f64::NEG_INFINITY, NonFinite, Some(2)),
        ("NaN duration", |r| r.goal.duration_s = f64::NAN, NonFinite, None),
        ("257 waypoints", |r| r.goal.count = MAX_WAYPOINTS as u32 + 1, TooManyWaypoints, None),
        ("u32::MAX waypoints", |r| r.goal.count = u32::MAX, TooManyWaypoints, None),
        ("no waypoints", |r| r.goal.count = 0, NoWaypoints, None),
        ("unreachable (2.0, 0.0) alone", |r| set_plane(r, &[[2.0, 0.0]]), Unreachable, Some(0)),
        ("unreachable (2.0, 0.0) second", |r| set_plane(r, &[[0.7, 0.0], [2.0, 0.0]]), Unreachable, Some(1)),
        ("1 km away", |r| r.goal.points[0][0] = 1000.0, OutOfRange, Some(0)),
        ("unused axis set", |r| r.goal.points[1][3] = 0.1, UnusedFieldSet, Some(1)),
        ("wrong magic", |r| r.header.magic = r.header.magic.swap_bytes(), BadMagic, None),
        ("wrong version", |r| r.header.version = VERSION + 1, BadVersion, None),
        ("version 0", |r| r.header.version = 0, BadVersion, None),
        ("zero duration", |r| r.goal.duration_s = 0.0, BadDuration, None),
        ("negative duration", |r| r.goal.duration_s = -1.0, BadDuration, None),
        ("negative zero duration", |r| r.goal.duration_s = -0.0, BadDuration, None),
        ("two hours", |r| r.goal.duration_s = MAX_DURATION_S * 2.0, BadDuration, None),
        ("unknown command kind 77", |r| r.kind = 77, UnknownCommand, None),
        ("command kind 0", |r| r.kind = 0, UnknownCommand, None),
        ("unknown goal space 9", |r| r.goal.space = 9, UnknownGoalSpace, None),
        ("goal space 0", |r| r.goal.space = 0, UnknownGoalSpace, None),
        ("unknown goal form 7", |r| r.goal.form = 7, UnknownGoalForm, None),
        ("samples on a waypoint goal", |r| r.goal.samples = 5, BadSampleCount, None),
    ]
};

/// Spoils of the valid DCT plane goal.
#[rustfmt::skip]
const DCT_CASES: &[Spoil] = {
    use RejectReason::*;
    &[
        ("DCT, 65 coefficients", |r| set_dct(r, MAX_DCT_COEFFS as u32 + 1, 100), TooManyCoefficients, None),
        ("DCT to 257 samples", |r| set_dct(r, 2, MAX_WAYPOINTS as u32 + 1), TooManyWaypoints, None),
        ("DCT to 1 sample", |r| set_dct(r, 2, 1), BadSampleCount, None),
        ("DCT NaN coefficient", |r| r.goal.points[1][1] = f64::NAN, NonFinite, Some(1)),
        // A DC term that puts the whole path at x = 2 m.
        ("DCT out of reach", |r| r.goal.points[0][0] = 2.0 * 20f64.sqrt(), Unreachable, Some(0)),
    ]
};

/// Spoils of a valid two-waypoint joint move.
#[rustfmt::skip]
const JOINT_CASES: &[Spoil] = {
    use RejectReason::*;
    &[
        ("joint 1 at 3 rad (range ±2.79)", |r| r.goal.points[1][0] = 3.0, JointLimit, Some(1)),
        ("NaN joint", |r| r.goal.points[0][5] = f64::NAN, NonFinite, Some(0)),
        ("joint at 100 rad", |r| r.goal.points[0][2] = 100.0, OutOfRange, Some(0)),
    ]
};

fn set_plane(r: &mut CommandRequest, points: &[[f64; 2]]) {
    r.goal.count = points.len() as u32;
    for (row, p) in r.goal.points.iter_mut().zip(points) {
        *row = [p[0], p[1], 0.0, 0.0, 0.0, 0.0];
    }
}

fn set_dct(r: &mut CommandRequest, count: u32, samples: u32) {
    r.goal.count = count;
    r.goal.samples = samples;
}

/// A valid joint move near the default pose.
fn joint_request(request_id: u64) -> CommandRequest {
    let a = [0.0, 0.9, 1.5, 0.0, 0.7, 0.0];
    let b = [0.1, 0.9, 1.5, 0.0, 0.7, 0.0];
    CommandRequest::joint_move(request_id, 1.0, &[a, b]).unwrap()
}

fn cases(client: &mut Client) -> Vec<Case> {
    let groups: [(&[Spoil], Base); 3] = [
        (PLANE_CASES, plane_request),
        (DCT_CASES, dct_request),
        (JOINT_CASES, joint_request),
    ];
    let mut out = Vec::new();
    for (spoils, base) in groups {
        for &(name, spoil, reason, index) in spoils {
            let mut request = base(client.next_request_id());
            spoil(&mut request);
            out.push(Case {
                name,
                request,
                reason,
                index,
            });
        }
    }
    out
}

fn check_rejected(case: &Case, reply: &CommandReply) {
    let name = case.name;
    assert_eq!(
        reply.request_id, case.request.request_id,
        "{name}: request id not echoed"
    );
    assert_eq!(
        ReplyStatus::from_code(reply.status),
        Some(ReplyStatus::Rejected),
        "{name}: not rejected: {reply:?}"
    );
    assert_eq!(
        RejectReason::from_code(reply.reason),
        Some(case.reason),
        "{name}: reason {:?} ({}), expected {:?}",
        RejectReason::from_code(reply.reason),
        reply.reason,
        case.reason
    );
    let index = (reply.index != CommandReply::NO_INDEX).then_some(reply.index);
    assert_eq!(index, case.index, "{name}: wrong index");
    assert_eq!(reply.goal_id, 0, "{name}: a rejection named a goal");
}

#[test]
fn every_bad_input_is_rejected_and_the_daemon_keeps_working() {
    let _shared = mimic_test_support::shared();
    let mut daemon = Daemon::start("bad_input").unwrap();
    let mut client = daemon.client().unwrap();

    // A valid goal runs while the bad commands arrive: none may disturb it.
    let id = client.next_request_id();
    let running = CommandRequest::plane_move(id, 3.0, &[[0.70, 0.10], [0.62, -0.05]]).unwrap();
    let running = send_ok(&mut client, &running).unwrap();

    let cases = cases(&mut client);
    for case in &cases {
        let reply = client
            .request(&case.request, REPLY_TIMEOUT)
            .unwrap_or_else(|e| panic!("{}: no reply: {e}; {}", case.name, daemon.describe()));
        check_rejected(case, &reply);
    }
    let end = client.wait_goal_end(running.goal_id, GOAL_TIMEOUT).unwrap();
    assert_eq!(
        end.kind(),
        Some(GoalEventKind::Finished),
        "the goal running during the bad commands ended with {:?} ({:?})",
        end.kind(),
        end.reason()
    );
    println!(
        "{} kinds of bad input rejected with their reasons",
        cases.len()
    );

    assert!(daemon.is_running().unwrap(), "{}", daemon.describe());
    assert_a_move_still_finishes(&mut daemon, &mut client);
}

/// A small deterministic generator (64-bit LCG, high bits).
struct Lcg(u64);

impl Lcg {
    fn next(&mut self) -> u64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        self.0
    }
    fn u32(&mut self) -> u32 {
        (self.next() >> 32) as u32
    }
    /// Small codes most of the time (so that later checks are reached),
    /// arbitrary bits sometimes.
    fn code(&mut self) -> u32 {
        match self.u32() % 4 {
            0 => self.u32(),
            _ => self.u32() % 4,
        }
    }
    fn f64(&mut self) -> f64 {
        match self.u32() % 4 {
            0 => f64::from_bits(self.next()),
            1 => [f64::NAN, f64::INFINITY, -0.0, f64::MIN_POSITIVE, 1e300][self.u32() as usize % 5],
            _ => (self.next() >> 11) as f64 / (1u64 << 53) as f64 * 4.0 - 2.0,
        }
    }
}

#[test]
fn random_garbage_gets_a_reply_every_time_and_breaks_nothing() {
    let _shared = mimic_test_support::shared();
    let mut daemon = Daemon::start("garbage").unwrap();
    let mut client = daemon.client().unwrap();
    let mut rng = Lcg(0x6d69_6d69_6321);
    let mut accepted = 0;
    let mut audit = LimitAudit::new();
    let mut states = Vec::new();
    for i in 0..150 {
        let mut r = CommandRequest::new(CommandKind::Move, client.next_request_id());
        if rng.u32().is_multiple_of(8) {
            r.header.magic = rng.u32();
        }
        if rng.u32().is_multiple_of(8) {
            r.header.version = rng.u32();
        }
        // Move most of the time; stop/estop/reset and unknown kinds sometimes.
        r.kind = match rng.u32() % 6 {
            0 => rng.code(),
            _ => CommandKind::Move.code(),
        };
        r.reserved = rng.u32();
        r.goal.space = rng.code();
        r.goal.form = rng.code();
        r.goal.count = match rng.u32() % 3 {
            0 => rng.u32(),
            _ => rng.u32() % 300,
        };
        r.goal.samples = rng.u32() % 300;
        r.goal.duration_s = rng.f64();
        for row in r.goal.points.iter_mut().take(300.min(MAX_WAYPOINTS)) {
            for v in row.iter_mut() {
                *v = rng.f64();
            }
        }
        let reply = client.request(&r, REPLY_TIMEOUT).unwrap_or_else(|e| {
            panic!("garbage request {i}: no reply: {e}; {}", daemon.describe())
        });
        assert_eq!(reply.request_id, r.request_id);
        if reply.outcome().is_ok() {
            accepted += 1;
        }
        states.clear();
        client.drain_states(&mut states).unwrap();
        states.iter().for_each(|s| audit.observe(s));
    }
    println!("garbage: 150 requests, {accepted} accepted");
    assert!(daemon.is_running().unwrap(), "{}", daemon.describe());

    // Whatever state the garbage left: brake, wait for rest, reset, move.
    let stop = CommandRequest::new(CommandKind::Stop, client.next_request_id());
    send_ok(&mut client, &stop).unwrap();
    wait_state(
        &mut client,
        GOAL_TIMEOUT,
        |s| audit.observe(s),
        |s| setpoint_at_rest(s) && !is_mode(s, Mode::Moving) && !is_mode(s, Mode::Stopping),
    )
    .unwrap();
    let reset = CommandRequest::new(CommandKind::Reset, client.next_request_id());
    send_ok(&mut client, &reset).unwrap();
    println!("garbage audit: {}", audit.summary());
    assert_eq!(audit.violation_count(), 0, "{}", audit.summary());
    assert_a_move_still_finishes(&mut daemon, &mut client);
}

/// After the abuse: a valid move runs to its end and the daemon is alive.
fn assert_a_move_still_finishes(daemon: &mut Daemon, client: &mut Client) {
    let id = client.next_request_id();
    let run = run_goal(client, &plane_request(id), GOAL_TIMEOUT).unwrap();
    assert_eq!(
        run.end.kind(),
        Some(GoalEventKind::Finished),
        "{:?}",
        run.end
    );
    assert!(daemon.is_running().unwrap(), "{}", daemon.describe());
}

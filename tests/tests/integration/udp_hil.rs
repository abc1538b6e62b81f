//! Hardware-in-the-loop tests of the UDP driver through a fault-injecting
//! proxy: `mimicd --backend udp --clock realtime` (1 kHz) → [`Proxy`] → the
//! emulator (`mimic_sim::emulator`, in this process), all on loopback.
//!
//! - `motion_completes_through_loss_and_jitter`: 1 % loss and 0–2 ms uniform
//!   jitter both ways for about 10 s of plane and joint moves: every goal
//!   finishes at its target, no limit is broken, the losses are counted by
//!   the proxy, the emulator and the daemon.
//! - `a_link_cut_mid_motion_faults_and_reset_resumes_without_a_jump`: a 0.5 s
//!   cut during a move: the emulator's watchdog stops the arm, the daemon
//!   faults with `link_lost`; after the link returns a reset clears both and
//!   the setpoint restarts on the measured joints; a new move works.
//! - `corrupted_and_replayed_packets_are_rejected_and_counted`: bit flips,
//!   duplicates and replays both ways: each one is counted by its receiver
//!   and none is acted on.
//!
//! In the lossy test both watchdogs allow 100 missed packets in a row (KUKA
//! RSI's limit), not the default 20: the daemon's `max_lost_states` and the
//! emulator's `max_missed`. At 1 % loss and 2 ms jitter a run of two or three
//! late or unanswered cycles is common and one of 20 is rare, but the CI
//! machine has 2 CPUs shared by the daemon, the emulator, the proxy and the
//! test, and a 20 ms scheduling stall of any of them (seen on a clean CI run:
//! the emulator's watchdog stopped the arm) would trip a watchdog for reasons
//! that have nothing to do with the link. The cut test keeps the defaults and
//! shows that a real outage still faults both sides.
//!
//! The tests run one at a time (a lock).

// Helpers outside `#[test]` functions unwrap too; clippy.toml's
// `allow-unwrap-in-tests` covers only the test functions themselves.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::collections::BTreeMap;
use std::sync::RwLockWriteGuard;
use std::time::{Duration, Instant};

use mimic_client::Client;
use mimic_shm_types::udp::{ArmFault, STATUS_PROTECTIVE_STOP, STATUS_WATCHDOG};
use mimic_shm_types::{
    AbortReason, CommandKind, CommandRequest, FaultCode, GoalEvent, GoalEventKind, Joints, Mode,
    NUM_JOINTS, StateSample,
};
use mimic_sim::emulator::{Emulator, EmulatorConfig, EmulatorHandle};
use mimic_tests::{
    Daemon, GOAL_TIMEOUT, Jitter, LimitAudit, LinkFaults, Proxy, ProxyConfig, REPLY_TIMEOUT,
    is_mode, max_setpoint_speed, send_ok, setpoint_at_rest, wait_state,
};

/// One at a time, and with no other test of the binary beside it: each test
/// runs a 1 kHz realtime loop, an emulator and a proxy.
fn serial() -> RwLockWriteGuard<'static, ()> {
    mimic_test_support::exclusive()
}

/// Daemon → proxy → emulator. Dropped in that order.
struct Rig {
    daemon: Daemon,
    proxy: Proxy,
    emulator: EmulatorHandle,
}

impl Rig {
    /// `watchdog`: the emulator's missed replies in a row before its
    /// protective stop (`None`: its default, 20).
    fn start(name: &str, faults: ProxyConfig, max_lost_states: u32, watchdog: Option<u32>) -> Rig {
        let mut arm = EmulatorConfig::default();
        if let Some(n) = watchdog {
            arm.max_missed = n;
        }
        let emulator = Emulator::spawn("127.0.0.1:0".parse().unwrap(), arm).unwrap();
        let proxy = Proxy::spawn(emulator.local_addr(), faults).unwrap();
        let flags: Vec<String> = [
            "--backend",
            "udp",
            "--clock",
            "realtime",
            "--log-level",
            "info",
            "--robot",
        ]
        .into_iter()
        .map(str::to_owned)
        .chain([proxy.local_addr().to_string()])
        .collect();
        let config = format!("[udp]\nmax_lost_states = {max_lost_states}\n");
        let daemon = Daemon::start_with_flags(name, &flags, Some(&config)).unwrap();
        Rig {
            daemon,
            proxy,
            emulator,
        }
    }

    fn describe(&self) -> String {
        format!(
            "{}\nproxy: {:?}\nemulator: {:?}\nlog tail:\n{}",
            self.daemon.describe(),
            self.proxy.stats(),
            self.emulator.stats(),
            self.daemon.log_tail()
        )
    }

    /// SIGTERM, and the daemon's "udp link statistics" line as key → value.
    fn stop_daemon(&mut self) -> BTreeMap<String, u64> {
        self.daemon.sigterm_and_wait().unwrap();
        let log = std::fs::read_to_string(self.daemon.log_path()).unwrap();
        let line = strip_ansi(
            log.lines()
                .find(|l| l.contains("udp link statistics"))
                .unwrap_or_else(|| panic!("no link statistics in the log:\n{log}")),
        );
        line.split_whitespace()
            .filter_map(|kv| {
                let (k, v) = kv.split_once('=')?;
                Some((k.to_owned(), v.parse().ok()?))
            })
            .collect()
    }
}

fn strip_ansi(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    let mut chars = s.chars();
    while let Some(c) = chars.next() {
        if c == '\u{1b}' {
            for c in chars.by_ref() {
                if c.is_ascii_alphabetic() {
                    break;
                }
            }
        } else {
            out.push(c);
        }
    }
    out
}

fn max_diff(a: &Joints, b: &Joints) -> f64 {
    (0..NUM_JOINTS)
        .map(|j| (a[j] - b[j]).abs())
        .fold(0.0, f64::max)
}

/// A [`LimitAudit`] for a stream that is allowed to fault: faulted samples
/// are checked like any other except for the mode, and the run restarts where
/// the stream leaves `faulted` (the reset's documented re-sync to the arm).
#[derive(Debug, Default)]
struct FaultAudit {
    audit: LimitAudit,
    faulted: bool,
}

impl FaultAudit {
    fn observe(&mut self, s: &StateSample) {
        let mut s = *s;
        let faulted = is_mode(&s, Mode::Faulted);
        if self.faulted && !faulted {
            self.audit.restart();
        }
        self.faulted = faulted;
        if faulted {
            s.mode = Mode::Stopping.code();
        }
        self.audit.observe(&s);
    }
}

/// Sends a move and follows the state stream until the daemon is idle again
/// (showing every sample to `seen`), then returns the goal's end event.
fn drive(
    client: &mut Client,
    req: &CommandRequest,
    mut seen: impl FnMut(&StateSample),
) -> GoalEvent {
    let reply = send_ok(client, req).unwrap();
    wait_state(
        client,
        GOAL_TIMEOUT,
        |s| seen(s),
        |s| s.cycle > reply.cycle + 1 && !is_mode(s, Mode::Moving),
    )
    .unwrap();
    client.wait_goal_end(reply.goal_id, GOAL_TIMEOUT).unwrap()
}

/// Worst |measured − setpoint| over the samples seen while moving.
fn following(worst: &mut f64, s: &StateSample) {
    if is_mode(s, Mode::Moving) {
        *worst = worst.max(max_diff(&s.joints, &s.setpoint));
    }
}

#[test]
fn motion_completes_through_loss_and_jitter() {
    let _one = serial();
    let lossy = LinkFaults {
        drop: 0.01,
        jitter: Jitter::Uniform {
            max: Duration::from_millis(2),
        },
        ..LinkFaults::default()
    };
    let mut rig = Rig::start(
        "hil_lossy",
        ProxyConfig::symmetric(2024, lossy),
        100,
        Some(100),
    );
    let mut client = rig.daemon.client().unwrap();
    let q0 = client.latest_state(REPLY_TIMEOUT).unwrap().joints;
    let mut q1 = q0;
    for (j, d) in [0.3, -0.2, 0.2, 0.4, -0.3, 0.5].iter().enumerate() {
        q1[j] += d;
    }
    let plane = |c: &mut Client, d: f64, p: &[[f64; 2]]| {
        CommandRequest::plane_move(c.next_request_id(), d, p).unwrap()
    };
    let joint = |c: &mut Client, d: f64, q: Joints| {
        CommandRequest::joint_move(c.next_request_id(), d, &[q]).unwrap()
    };
    let mut audit = LimitAudit::new();
    let mut worst = 0.0;
    let started = Instant::now();
    let first_cycle = client.latest_state(REPLY_TIMEOUT).unwrap().cycle;
    let moves: Vec<(CommandRequest, Option<[f64; 2]>, Option<Joints>)> = vec![
        (
            plane(&mut client, 1.5, &[[0.75, 0.15]]),
            Some([0.75, 0.15]),
            None,
        ),
        (
            plane(&mut client, 1.5, &[[0.55, -0.15]]),
            Some([0.55, -0.15]),
            None,
        ),
        (joint(&mut client, 1.5, q1), None, Some(q1)),
        (joint(&mut client, 1.5, q0), None, Some(q0)),
        (
            plane(
                &mut client,
                2.5,
                &[[0.70, 0.10], [0.60, 0.10], [0.60, -0.10], [0.70, -0.10]],
            ),
            Some([0.70, -0.10]),
            None,
        ),
        (
            plane(&mut client, 1.0, &[[0.65, 0.0]]),
            Some([0.65, 0.0]),
            None,
        ),
    ];
    for (i, (req, plane_target, joint_target)) in moves.iter().enumerate() {
        let end = drive(&mut client, req, |s| {
            audit.observe(s);
            following(&mut worst, s);
        });
        assert_eq!(
            end.kind(),
            Some(GoalEventKind::Finished),
            "move {i}: {end:?} ({:?}); {}",
            end.reason(),
            rig.describe()
        );
        if let Some([x, y]) = plane_target {
            let miss = (end.ee[0] - x).hypot(end.ee[1] - y);
            assert!(miss < 1e-4, "move {i} ended {miss} m from its target");
        }
        if let Some(q) = joint_target {
            assert!(
                max_diff(&end.joints, q) < 1e-4,
                "move {i}: {:?}",
                end.joints
            );
        }
    }
    let last = client.latest_state(REPLY_TIMEOUT).unwrap();
    let motion_s = (last.cycle - first_cycle) as f64 * 1e-3;
    let wall = started.elapsed();
    assert_eq!(
        audit.violation_count(),
        0,
        "{}; {}",
        audit.summary(),
        rig.describe()
    );
    assert!(worst < 0.02, "following error {worst} rad");
    let arm = rig.emulator.stats();
    assert_eq!(arm.protective_stops, 0, "{arm:?}");
    let daemon = rig.stop_daemon();
    std::thread::sleep(Duration::from_millis(20));
    let proxy = rig.proxy.stats();
    let arm = rig.emulator.stats();
    println!(
        "lossy link: {motion_s:.1} s of motion ({:.1} s wall), 6 goals finished, worst following error {worst:.5} rad; audit {}",
        wall.as_secs_f64(),
        audit.summary()
    );
    println!("proxy: {proxy:?}");
    println!(
        "emulator link: {:?}, missed replies {}",
        arm.link, arm.missed_replies
    );
    println!("daemon link statistics: {daemon:?}");
    let (up, down) = (proxy.to_upstream, proxy.to_downstream);
    assert!(up.dropped > 0 && down.dropped > 0, "{proxy:?}");
    assert!(up.delayed > up.received / 2 && down.delayed > down.received / 2);
    // The losses are seen at both ends: a dropped setpoint is a gap in the
    // emulator's sequence, a dropped state one in the daemon's.
    assert!(arm.link.lost > 0, "{:?}", arm.link);
    assert!(daemon["lost"] > 0 && daemon["late"] > 0, "{daemon:?}");
    // Nothing corrupt on this link.
    assert_eq!(daemon["corrupt"] + arm.link.corrupt, 0);
}

#[test]
fn a_link_cut_mid_motion_faults_and_reset_resumes_without_a_jump() {
    let _one = serial();
    let mut rig = Rig::start("hil_cut", ProxyConfig::default(), 20, None);
    let mut client = rig.daemon.client().unwrap();
    let mut audit = FaultAudit::default();
    let path = [[0.75, 0.15], [0.55, -0.15], [0.65, 0.0]];
    let req = CommandRequest::plane_move(client.next_request_id(), 3.0, &path).unwrap();
    let goal = send_ok(&mut client, &req).unwrap();
    let moving = wait_state(
        &mut client,
        GOAL_TIMEOUT,
        |s| audit.observe(s),
        |s| s.cycle >= goal.cycle + 700,
    )
    .unwrap();
    assert!(is_mode(&moving, Mode::Moving) && max_setpoint_speed(&moving) > 0.05);

    let cut = Duration::from_millis(500);
    let cut_at = Instant::now();
    rig.proxy.cut_for(cut);
    let faulted = wait_state(
        &mut client,
        GOAL_TIMEOUT,
        |s| audit.observe(s),
        |s| is_mode(s, Mode::Faulted),
    )
    .unwrap();
    let time_to_fault = cut_at.elapsed();
    assert_eq!(
        faulted.fault(),
        Some(FaultCode::LinkLost),
        "{}",
        rig.describe()
    );
    let end = client.wait_goal_end(goal.goal_id, GOAL_TIMEOUT).unwrap();
    assert_eq!(end.reason(), Some(AbortReason::Fault), "{end:?}");

    // The arm's watchdog stopped it during the cut.
    std::thread::sleep(cut.saturating_sub(cut_at.elapsed()) + Duration::from_millis(100));
    assert!(!rig.proxy.is_cut());
    let arm = rig.emulator.stats();
    assert_eq!(arm.protective_stops, 1, "{arm:?}");
    assert_eq!(
        arm.status & (STATUS_PROTECTIVE_STOP | STATUS_WATCHDOG),
        STATUS_PROTECTIVE_STOP | STATUS_WATCHDOG,
        "{arm:?}"
    );
    assert_eq!(arm.fault, ArmFault::Watchdog.code());
    // The link is back, but the fault is latched until reset.
    let rest = wait_state(
        &mut client,
        GOAL_TIMEOUT,
        |s| audit.observe(s),
        setpoint_at_rest,
    )
    .unwrap();
    assert!(is_mode(&rest, Mode::Faulted), "mode {:?}", rest.mode());
    let held = rig.emulator.stats().joints;

    let start = Instant::now();
    loop {
        let req = CommandRequest::new(CommandKind::Reset, client.next_request_id());
        match client.request(&req, REPLY_TIMEOUT).unwrap().outcome() {
            Ok(()) => break,
            Err(r) if start.elapsed() < Duration::from_secs(3) => {
                eprintln!("reset: {} (retrying)", r.reason);
                std::thread::sleep(Duration::from_millis(50));
            }
            Err(r) => panic!("reset refused: {r}; {}", rig.describe()),
        }
    }
    let mut after = Vec::new();
    while after.len() < 50 {
        let s = wait_state(&mut client, GOAL_TIMEOUT, |_| {}, |_| true).unwrap();
        audit.observe(&s);
        if is_mode(&s, Mode::Idle) {
            after.push(s);
        }
    }
    // The first setpoints after reset are the measured joints, and the arm
    // did not move.
    let jump = after
        .iter()
        .map(|s| max_diff(&s.setpoint, &s.joints))
        .fold(0.0, f64::max);
    let arm_moved = max_diff(&after[0].joints, &held);
    assert!(jump < 1e-6, "setpoint vs measured after reset: {jump} rad");
    assert!(arm_moved < 1e-6, "the arm moved {arm_moved} rad at reset");
    let arm = rig.emulator.stats();
    assert_eq!(arm.resets, 1, "{arm:?}");
    assert_eq!(arm.status & STATUS_PROTECTIVE_STOP, 0, "{arm:?}");

    // And moves again.
    let req = CommandRequest::plane_move(client.next_request_id(), 1.0, &[[0.70, 0.10]]).unwrap();
    let end = drive(&mut client, &req, |s| audit.observe(s));
    assert_eq!(
        end.kind(),
        Some(GoalEventKind::Finished),
        "{end:?}; {}",
        rig.describe()
    );
    assert_eq!(
        audit.audit.violation_count(),
        0,
        "{}",
        audit.audit.summary()
    );
    let daemon = rig.stop_daemon();
    println!(
        "cut 0.5 s: link_lost in the state stream {:.1} ms after the cut; emulator protective stop (watchdog); reset: setpoint − measured ≤ {jump:.1e} rad over the first 50 cycles, arm moved {arm_moved:.1e} rad; audit {}",
        time_to_fault.as_secs_f64() * 1e3,
        audit.audit.summary()
    );
    println!("proxy: {:?}", rig.proxy.stats());
    println!("daemon link statistics: {daemon:?}");
}

#[test]
fn corrupted_and_replayed_packets_are_rejected_and_counted() {
    let _one = serial();
    let hostile = LinkFaults {
        corrupt: 0.02,
        duplicate: 0.02,
        replay: 0.02,
        ..LinkFaults::default()
    };
    let mut rig = Rig::start("hil_corrupt", ProxyConfig::symmetric(77, hostile), 20, None);
    let mut client = rig.daemon.client().unwrap();
    let mut audit = LimitAudit::new();
    let mut worst = 0.0;
    // At rest: nothing the hostile link does moves the arm.
    let s0 = client.latest_state(REPLY_TIMEOUT).unwrap();
    let idle = wait_state(
        &mut client,
        GOAL_TIMEOUT,
        |s| audit.observe(s),
        |s| s.cycle >= s0.cycle + 1000,
    )
    .unwrap();
    assert!(max_diff(&idle.joints, &s0.joints) < 1e-12, "{idle:?}");
    // In motion: it follows as it would on a clean link.
    let req = CommandRequest::plane_move(
        client.next_request_id(),
        2.0,
        &[[0.75, 0.15], [0.60, -0.10], [0.65, 0.0]],
    )
    .unwrap();
    let end = drive(&mut client, &req, |s| {
        audit.observe(s);
        following(&mut worst, s);
    });
    assert_eq!(
        end.kind(),
        Some(GoalEventKind::Finished),
        "{end:?}; {}",
        rig.describe()
    );
    assert_eq!(
        audit.violation_count(),
        0,
        "{}; {}",
        audit.summary(),
        rig.describe()
    );
    assert!(worst < 0.02, "following error {worst} rad");

    // Counted at the arm: every corrupted, duplicated or replayed setpoint.
    let arm = rig.emulator.stats();
    let proxy = rig.proxy.stats();
    let up = proxy.to_upstream;
    let arm_dropped = arm.link.corrupt + arm.link.duplicated + arm.link.out_of_order;
    let injected_up = up.corrupted + up.duplicated + up.replayed;
    assert!(
        up.corrupted > 0 && up.duplicated > 0 && up.replayed > 0,
        "{up:?}"
    );
    // The arm's snapshot is older than the proxy's: a few may be in flight.
    assert!(
        arm_dropped <= injected_up && injected_up <= arm_dropped + 5,
        "injected {injected_up} towards the arm ({up:?}), the arm dropped {arm_dropped} ({:?})",
        arm.link
    );
    assert_eq!(arm.protective_stops, 0, "acted on: {arm:?}");
    assert_eq!(arm.rejected, 0, "{arm:?}");

    // Counted at the daemon: every corrupted, duplicated or replayed state.
    let daemon = rig.stop_daemon();
    std::thread::sleep(Duration::from_millis(20));
    let down = rig.proxy.stats().to_downstream;
    let injected_down = down.corrupted + down.duplicated + down.replayed;
    let daemon_dropped =
        daemon["corrupt"] + daemon["duplicated"] + daemon["out_of_order"] + daemon["rejected"];
    println!(
        "hostile link: worst following error {worst:.5} rad; towards the arm injected {injected_up} ({} corrupted, {} duplicated, {} replayed), the arm dropped {arm_dropped} ({:?}); towards the daemon injected {injected_down} ({} corrupted, {} duplicated, {} replayed), the daemon dropped {daemon_dropped} ({daemon:?}); audit {}",
        up.corrupted,
        up.duplicated,
        up.replayed,
        arm.link,
        down.corrupted,
        down.duplicated,
        down.replayed,
        audit.summary()
    );
    assert!(down.corrupted > 0 && down.duplicated > 0 && down.replayed > 0);
    // The proxy went on forwarding a few states after the daemon stopped
    // reading them; and the emulator answers a duplicated or replayed
    // `Hello` with one more `Welcome`, which the daemon, in session, drops
    // as `rejected` (not injected by the proxy, so up to a few more).
    assert!(
        daemon_dropped <= injected_down + 3 && injected_down <= daemon_dropped + 10,
        "injected {injected_down} towards the daemon ({down:?}), it dropped {daemon_dropped} ({daemon:?})"
    );
}

//! The arm as the clock (`clock = "arm"`): the UDP driver's cycle starts when
//! the arm's state arrives. In-process against `mimic_sim::emulator` (one
//! cycle per state, no allocation in the wait), and real `mimicd --backend udp
//! --clock arm` processes: a plane move at 1 kHz, a 4 ms arm (KUKA RSI's
//! cycle) driven at `--rate-hz 250`, a period mismatch refused at the
//! handshake, and the arm clock refused without the UDP backend.

// Helpers outside `#[test]` functions unwrap too; clippy.toml's
// `allow-unwrap-in-tests` covers only the test functions themselves.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::net::SocketAddr;
use std::process::Command;
use std::time::Duration;

use mimic_client::Client;
use mimic_daemon::backend::Backend;
use mimic_daemon::clock::{ArmClock, Clock};
use mimic_daemon::udp_backend::{UdpBackend, UdpSettings};
use mimic_shm_types::{CommandRequest, GoalEventKind};
use mimic_sim::SimConfig;
use mimic_sim::emulator::{Emulator, EmulatorConfig, EmulatorHandle};
use mimic_test_support::count_allocations;

use crate::mimicd::Mimicd;

// ---------------------------------------------------------------------------

// ---------------------------------------------------------------------------
// Set-up.

/// The emulator's watchdog: generous, so that a loaded test machine does not
/// trip it.
const ARM_MAX_MISSED: u32 = 50;

fn spawn_emulator(period_us: u32) -> EmulatorHandle {
    let config = EmulatorConfig {
        period_us,
        max_missed: ARM_MAX_MISSED,
        max_step_rad: 0.05,
        sim: SimConfig::default(),
    };
    Emulator::spawn("127.0.0.1:0".parse().unwrap(), config).unwrap()
}

/// `mimicd --backend udp --clock arm --robot <robot> <extra>`.
fn spawn_daemon(tag: &str, robot: SocketAddr, extra: &[&str]) -> Mimicd {
    let mut args: Vec<String> = ["--backend", "udp", "--clock", "arm", "--robot"]
        .map(str::to_owned)
        .to_vec();
    args.push(robot.to_string());
    args.extend(extra.iter().map(|a| (*a).to_owned()));
    Mimicd::spawn(format!("armclk-{tag}-{}", std::process::id()), &args, None)
}

/// The daemon's cycles and the arm's states at about the same time.
#[derive(Debug, Clone, Copy)]
struct Mark {
    cycle: u64,
    deadline_misses: u64,
    states_sent: u64,
    overruns: u64,
    missed_replies: u64,
}

/// Reads the daemon's latest sample between two reads of the emulator's
/// counters (the sample may be a couple of cycles old when read).
fn mark(client: &mut Client, emulator: &EmulatorHandle) -> Mark {
    let before = emulator.stats();
    let state = client.latest_state(Duration::from_secs(2)).unwrap();
    let after = emulator.stats();
    Mark {
        cycle: state.cycle,
        deadline_misses: state.deadline_misses,
        states_sent: (before.states_sent + after.states_sent) / 2,
        overruns: after.overruns,
        missed_replies: after.missed_replies,
    }
}

/// From `from` to `to` the daemon ran one cycle per state the arm sent,
/// within a few. (Start-up is left out: the states that queue while the
/// daemon sets its loop up are answered once, by its first cycle.) States the
/// emulator sent in a burst (its thread woke more than a period late and
/// caught up: `overruns`) reach the daemon together and are answered once,
/// for the newest, and the older ones count as missed replies at the arm.
fn assert_cycles_track_states(from: Mark, to: Mark, log: &str) {
    let cycles = to.cycle - from.cycle;
    let states = to.states_sent - from.states_sent;
    let bursts = to.overruns - from.overruns;
    let slack = 8 + 2 * bursts;
    assert!(
        cycles + slack >= states && cycles <= states + 8,
        "daemon ran {cycles} cycles ({} deadline misses) while the arm sent {states} states ({bursts} overruns)\n{log}",
        to.deadline_misses - from.deadline_misses,
    );
    let missed = to.missed_replies - from.missed_replies;
    assert!(
        missed <= slack,
        "the arm missed {missed} replies in {states} states ({bursts} overruns)\n{log}"
    );
}

// ---------------------------------------------------------------------------
// In-process: the driver on the arm clock.

#[test]
fn one_cycle_per_state_and_no_allocation_in_the_wait() {
    let _exclusive = mimic_test_support::exclusive();
    let emulator = spawn_emulator(1000);
    let period = Duration::from_millis(1);
    let mut backend = UdpBackend::new(UdpSettings {
        robot: emulator.local_addr().to_string(),
        bind: Some("127.0.0.1:0".to_owned()),
        period,
        max_lost: 20,
        handshake_timeout: Duration::from_secs(2),
        reset_timeout: Duration::from_millis(500),
    });
    let initial = backend.start().unwrap();
    let mut clock = Clock::Arm(ArmClock::new(period, Duration::from_micros(100)));
    let sent_at_start = emulator.stats().states_sent;
    let cycles = 1000u64;
    let ((), allocs) = count_allocations(|| {
        for _ in 0..cycles {
            let measured = backend.read().unwrap();
            backend.write(&measured.joints, 0.001).unwrap();
            let _ = clock.wait_for(true, &mut backend);
        }
    });
    let sent = emulator.stats().states_sent - sent_at_start;
    let stats = backend.link_stats();
    assert_eq!(allocs, 0, "{allocs} allocations in {cycles} cycles");
    // Each cycle took one state: the loop ran at the arm's rate. On a loaded
    // machine a state may be late or two may collapse into one cycle.
    assert!(
        sent.abs_diff(cycles) <= cycles / 20,
        "{cycles} cycles, {sent} states"
    );
    assert!(stats.late <= cycles / 20, "{stats:?}");
    assert!(backend.link_up());
    assert_eq!(initial.joints, SimConfig::default().initial_joints);
    backend.stop();
    emulator.stop();
}

// ---------------------------------------------------------------------------
// Real `mimicd` processes.

#[test]
fn mimicd_on_the_arm_clock_runs_a_plane_move_in_step_with_the_arm() {
    let _exclusive = mimic_test_support::exclusive();
    let emulator = spawn_emulator(1000);
    let mut daemon = spawn_daemon("1khz", emulator.local_addr(), &[]);
    let mut client = daemon.connect();
    let start = mark(&mut client, &emulator);

    let id = client.next_request_id();
    let req = CommandRequest::plane_move(id, 1.0, &[[0.70, 0.10]]).unwrap();
    let reply = client.request(&req, Duration::from_secs(5)).unwrap();
    assert!(reply.outcome().is_ok(), "{reply:?}\n{}", daemon.log());
    let end = client
        .wait_goal_end(reply.goal_id, Duration::from_secs(20))
        .unwrap();
    assert_eq!(
        end.kind(),
        Some(GoalEventKind::Finished),
        "{end:?}\n{}",
        daemon.log()
    );
    assert!(
        (end.ee[0] - 0.70).abs() < 1e-4 && (end.ee[1] - 0.10).abs() < 1e-4,
        "{:?}",
        end.ee
    );
    assert_cycles_track_states(start, mark(&mut client, &emulator), &daemon.log());
    assert_eq!(emulator.stats().protective_stops, 0);
    drop(client);
    let status = daemon.terminate();
    let text = daemon.log();
    assert!(status.success(), "{status}\n{text}");
    assert!(text.contains("udp link statistics"), "{text}");
    emulator.stop();
}

#[test]
fn a_4ms_arm_paces_mimicd_at_250_hz() {
    let _exclusive = mimic_test_support::exclusive();
    let emulator = spawn_emulator(4000);
    let mut daemon = spawn_daemon("250hz", emulator.local_addr(), &["--rate-hz", "250"]);
    let mut client = daemon.connect();
    let start = mark(&mut client, &emulator);
    std::thread::sleep(Duration::from_millis(500));
    let later = mark(&mut client, &emulator);
    assert_cycles_track_states(start, later, &daemon.log());
    // About 125 states in 0.5 s: the loop ran at the arm's 250 Hz.
    assert!(
        later.states_sent - start.states_sent >= 60,
        "{start:?} {later:?}"
    );
    let later = client.latest_state(Duration::from_secs(2)).unwrap();
    // Control time is 4 ms per cycle.
    assert!((later.time_s - later.cycle as f64 * 0.004).abs() < 1e-9);
    drop(client);
    let status = daemon.terminate();
    assert!(status.success(), "{status}\n{}", daemon.log());
    emulator.stop();
}

#[test]
fn an_arm_at_another_period_is_refused_at_the_handshake() {
    let _exclusive = mimic_test_support::exclusive();
    let emulator = spawn_emulator(4000);
    // rate_hz 1000 (the default) against a 4 ms arm.
    let mut daemon = spawn_daemon("mismatch", emulator.local_addr(), &[]);
    let status = daemon.wait_exit();
    let text = daemon.log();
    assert!(!status.success(), "{text}");
    assert!(
        text.contains("4000 us period") && text.contains("rate_hz"),
        "{text}"
    );
    emulator.stop();
}

#[test]
fn the_arm_clock_needs_the_udp_backend() {
    let _exclusive = mimic_test_support::exclusive();
    let out = Command::new(env!("CARGO_BIN_EXE_mimicd"))
        .args(["--clock", "arm", "--print-config"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success());
    assert!(
        err.contains("clock") && err.contains("backend = udp"),
        "{err}"
    );
}

//! The UDP hardware driver (`udp_backend`) against `mimic-hw-emulator`
//! (`mimic_sim::emulator`) in-process on loopback: start, following
//! setpoints, untrusted datagrams, a silent link, a restarted arm, no
//! allocation per cycle, and a real `mimicd --backend udp` process.
//!
//! The backend runs in the test thread cycle by cycle on the daemon's
//! realtime clock; a small relay in the test thread stands between driver and
//! emulator where a test needs to inject or cut packets.

// Helpers outside `#[test]` functions unwrap too; clippy.toml's
// `allow-unwrap-in-tests` covers only the test functions themselves.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::net::{SocketAddr, UdpSocket};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use mimic_client::Client;
use mimic_daemon::backend::{Backend, BackendFault, Measured};
use mimic_daemon::clock::RealtimeClock;
use mimic_daemon::udp_backend::{UdpBackend, UdpSettings};
use mimic_shm_types::udp::{self, MAX_PACKET, Packet};
use mimic_shm_types::{CommandRequest, FaultCode, GoalEventKind, Joints};
use mimic_sim::SimConfig;
use mimic_sim::emulator::{Emulator, EmulatorConfig, EmulatorHandle};
use mimic_test_support::count_allocations;

use crate::relay::Relay;

// ---------------------------------------------------------------------------
// Counting allocator: counts allocations of the current thread while enabled.

// ---------------------------------------------------------------------------
// Set-up.

const PERIOD: Duration = Duration::from_millis(1);
const PERIOD_US: u32 = 1000;
const MAX_LOST: u32 = 20;
/// The emulator's watchdog: more than the driver's, so that a short cut
/// faults the daemon before the arm stops.
const ARM_MAX_MISSED: u32 = 50;
const ARM_MAX_STEP_RAD: f64 = 0.05;

fn emulator_config() -> EmulatorConfig {
    EmulatorConfig {
        period_us: PERIOD_US,
        max_missed: ARM_MAX_MISSED,
        max_step_rad: ARM_MAX_STEP_RAD,
        sim: SimConfig::default(),
    }
}

fn spawn_emulator(addr: SocketAddr) -> EmulatorHandle {
    Emulator::spawn(addr, emulator_config()).unwrap()
}

fn loopback_any() -> SocketAddr {
    "127.0.0.1:0".parse().unwrap()
}

fn settings(robot: SocketAddr) -> UdpSettings {
    UdpSettings {
        robot: robot.to_string(),
        bind: Some("127.0.0.1:0".to_owned()),
        period: PERIOD,
        max_lost: MAX_LOST,
        handshake_timeout: Duration::from_secs(2),
        reset_timeout: Duration::from_millis(500),
    }
}

fn initial_joints() -> Joints {
    SimConfig::default().initial_joints
}

fn max_diff(a: &Joints, b: &Joints) -> f64 {
    (0..6).map(|j| (a[j] - b[j]).abs()).fold(0.0, f64::max)
}

/// The driver run like the daemon's loop runs it: read, write, wait for the
/// next deadline.
struct Cycler {
    backend: UdpBackend,
    clock: RealtimeClock,
}

impl Cycler {
    fn start(robot: SocketAddr) -> (Cycler, Measured) {
        let mut backend = UdpBackend::new(settings(robot));
        let initial = backend.start().unwrap();
        let clock = RealtimeClock::new(PERIOD, Duration::from_micros(100));
        (Cycler { backend, clock }, initial)
    }

    fn cycle(&mut self, setpoint: &Joints) -> Result<Measured, BackendFault> {
        let read = self.backend.read();
        let written = self.backend.write(setpoint, PERIOD.as_secs_f64());
        self.clock.wait();
        let measured = read?;
        written?;
        Ok(measured)
    }
}

/// A driver behind a relay in front of an emulator.
struct Relayed {
    emulator: EmulatorHandle,
    relay: Relay,
    cycler: Cycler,
}

impl Relayed {
    fn start() -> (Relayed, Measured) {
        let emulator = spawn_emulator(loopback_any());
        let mut relay = Relay::new(emulator.local_addr());
        let mut backend = UdpBackend::new(settings(relay.addr()));
        // The handshake waits in `start`: pump from a helper thread meanwhile.
        let started = with_pump(&mut relay, || backend.start());
        let initial = started.unwrap();
        let cycler = Cycler {
            backend,
            clock: RealtimeClock::new(PERIOD, Duration::from_micros(100)),
        };
        (
            Relayed {
                emulator,
                relay,
                cycler,
            },
            initial,
        )
    }

    fn cycle(&mut self, setpoint: &Joints) -> Result<Measured, BackendFault> {
        self.relay.pump();
        self.cycler.cycle(setpoint)
    }

    /// `clear_fault` while the relay keeps forwarding.
    fn clear_fault(&mut self) -> Result<(), BackendFault> {
        let backend = &mut self.cycler.backend;
        with_pump(&mut self.relay, || backend.clear_fault())
    }
}

/// Runs `f` while a helper thread pumps the relay (for the calls that wait
/// for the arm: start and reset).
fn with_pump<R>(relay: &mut Relay, f: impl FnOnce() -> R) -> R {
    use std::sync::atomic::{AtomicBool, Ordering};
    let pumping = AtomicBool::new(true);
    std::thread::scope(|s| {
        let pump = s.spawn(|| {
            while pumping.load(Ordering::Relaxed) {
                relay.pump();
                std::thread::sleep(Duration::from_micros(50));
            }
        });
        let result = f();
        pumping.store(false, Ordering::Relaxed);
        pump.join().unwrap();
        result
    })
}

/// A smooth move of joint 0 by `delta` over `n` cycles (cosine profile).
fn smooth(start: &Joints, delta: f64, k: usize, n: usize) -> Joints {
    let s = (k.min(n) as f64) / n as f64;
    let mut q = *start;
    q[0] += delta * 0.5 * (1.0 - (std::f64::consts::PI * s).cos());
    q
}

// ---------------------------------------------------------------------------
// Tests.

#[test]
fn start_measures_the_emulators_joints() {
    let _exclusive = mimic_test_support::exclusive();
    let emulator = spawn_emulator(loopback_any());
    let (mut c, initial) = Cycler::start(emulator.local_addr());
    assert!(
        max_diff(&initial.joints, &initial_joints()) < 1e-12,
        "start measured {:?}, the emulator holds {:?}",
        initial.joints,
        initial_joints()
    );
    let q = initial.joints;
    for _ in 0..200 {
        let m = c.cycle(&q).unwrap();
        assert!(max_diff(&m.joints, &q) < 1e-9);
    }
    let stats = c.backend.link_stats();
    assert!(stats.received >= 150, "{stats:?}");
    assert_eq!(
        stats.corrupt + stats.rejected + stats.duplicated,
        0,
        "{stats:?}"
    );
    assert!(c.backend.session() != 0);
    c.backend.stop();
    emulator.stop();
}

#[test]
fn no_arm_gives_a_clear_error() {
    let _exclusive = mimic_test_support::exclusive();
    // A bound socket that never answers.
    let silent = UdpSocket::bind(loopback_any()).unwrap();
    let mut s = settings(silent.local_addr().unwrap());
    s.handshake_timeout = Duration::from_millis(300);
    let e = UdpBackend::new(s).start().unwrap_err().to_string();
    assert!(
        e.contains("no arm answered at") && e.contains("mimic-hw-emulator"),
        "{e}"
    );
}

#[test]
fn setpoints_move_the_arm_within_the_servo_lag() {
    let _exclusive = mimic_test_support::exclusive();
    let emulator = spawn_emulator(loopback_any());
    let (mut c, initial) = Cycler::start(emulator.local_addr());
    let q0 = initial.joints;
    let (delta, n) = (0.3, 1000);
    let mut worst_lag: f64 = 0.0;
    let mut echo_lags = [0u64; 8];
    for k in 0..=n {
        let sp = smooth(&q0, delta, k, n);
        let m = c.cycle(&sp).unwrap();
        worst_lag = worst_lag.max(max_diff(&m.joints, &sp));
        echo_lags[(c.backend.echo_lag() as usize).min(7)] += 1;
    }
    // Peak speed 0.47 rad/s: the 40 Hz servo lags 2ζv/ω ≈ 3.8 mrad, plus a
    // few cycles of link delay at 0.47 mrad each.
    assert!(worst_lag < 0.01, "worst lag {worst_lag} rad");
    let target = smooth(&q0, delta, n, n);
    let mut settled = None;
    for k in 0..500 {
        let m = c.cycle(&target).unwrap();
        if max_diff(&m.joints, &target) < 1e-6 {
            settled = Some(k);
            break;
        }
    }
    let stats = c.backend.link_stats();
    eprintln!(
        "worst lag {worst_lag:.5} rad, settled after {settled:?} cycles, echo lag histogram (arm periods 0..7+) {echo_lags:?}, {stats:?}"
    );
    assert!(settled.is_some(), "the arm did not settle at the target");
    assert_eq!(stats.corrupt + stats.rejected, 0, "{stats:?}");
    c.backend.stop();
    emulator.stop();
}

#[test]
fn rogue_damaged_replayed_and_foreign_packets_are_counted_and_ignored() {
    let _exclusive = mimic_test_support::exclusive();
    let (mut r, initial) = Relayed::start();
    let q = initial.joints;
    for _ in 0..50 {
        r.cycle(&q).unwrap();
    }
    let before = r.cycler.backend.link_stats();

    // A duplicate of the state just accepted.
    let newest = r.relay.state(0);
    r.relay.inject(&newest);
    r.cycle(&q).unwrap();
    // A replay of an old state.
    let old = r.relay.state(10);
    r.relay.inject(&old);
    r.cycle(&q).unwrap();
    // A damaged state: one flipped bit.
    let mut damaged = r.relay.state(0);
    damaged[40] ^= 0x04;
    r.relay.inject(&damaged);
    r.cycle(&q).unwrap();
    // A well-formed state of another session, far from the arm.
    let Ok(Packet::State(mut foreign)) = udp::decode(&r.relay.state(0)) else {
        panic!("not a state");
    };
    foreign.session ^= 0x5555;
    foreign.sequence = foreign.sequence.wrapping_add(1000);
    foreign.joints[0] += 1.0;
    let mut buf = [0u8; MAX_PACKET];
    let len = udp::encode(&Packet::State(foreign), &mut buf);
    r.relay.inject(&buf[..len]);
    r.cycle(&q).unwrap();
    // A valid, current-session state from a rogue address.
    let Ok(Packet::State(mut spoof)) = udp::decode(&r.relay.state(0)) else {
        panic!("not a state");
    };
    spoof.sequence = spoof.sequence.wrapping_add(1000);
    spoof.joints[0] += 1.0;
    let len = udp::encode(&Packet::State(spoof), &mut buf);
    let rogue = UdpSocket::bind(loopback_any()).unwrap();
    rogue
        .send_to(&buf[..len], r.cycler.backend.local_addr().unwrap())
        .unwrap();
    // Garbage from the rogue too.
    rogue
        .send_to(b"not a packet", r.cycler.backend.local_addr().unwrap())
        .unwrap();

    for _ in 0..50 {
        let m = r.cycle(&q).unwrap();
        assert!(
            max_diff(&m.joints, &q) < 1e-9,
            "a dropped packet was acted on"
        );
    }
    let after = r.cycler.backend.link_stats();
    eprintln!("before {before:?}\nafter {after:?}");
    assert_eq!(after.duplicated - before.duplicated, 1, "{after:?}");
    assert_eq!(after.out_of_order - before.out_of_order, 1, "{after:?}");
    assert_eq!(after.corrupt - before.corrupt, 1, "{after:?}");
    // The other session's state, and the rogue's two datagrams.
    assert_eq!(after.rejected - before.rejected, 3, "{after:?}");
    assert!(after.received > before.received + 40, "{after:?}");
    r.cycler.backend.stop();
    r.emulator.stop();
}

#[test]
fn a_silent_link_faults_after_max_lost_cycles_and_reset_resumes() {
    let _exclusive = mimic_test_support::exclusive();
    let (mut r, initial) = Relayed::start();
    let q = initial.joints;
    for _ in 0..50 {
        r.cycle(&q).unwrap();
    }

    // A short cut: the daemon faults, the arm (watchdog 50) does not stop.
    r.relay.cut = true;
    let mut cycles = 0u32;
    let fault = loop {
        cycles += 1;
        match r.cycle(&q) {
            Ok(_) => assert!(cycles < MAX_LOST + 5, "no fault after {cycles} cycles"),
            Err(f) => break f,
        }
    };
    assert_eq!(fault.code, FaultCode::LinkLost);
    // The cycles just before the cut may have been late already (the two
    // clocks are not in phase); in-flight states may arrive after it.
    assert!(
        (MAX_LOST - 2..=MAX_LOST + 2).contains(&cycles),
        "faulted after {cycles} silent cycles, max_lost is {MAX_LOST}"
    );
    r.relay.cut = false;
    // The link is back but the fault stays latched until reset.
    for _ in 0..10 {
        assert_eq!(r.cycle(&q).unwrap_err().code, FaultCode::LinkLost);
    }
    assert!(r.cycler.backend.link_up());
    let session = r.cycler.backend.session();
    r.clear_fault().unwrap();
    assert_eq!(r.cycler.backend.session(), session, "no new session needed");
    for _ in 0..50 {
        r.cycle(&q).unwrap();
    }

    // A long cut: the arm's watchdog stops it; reset clears its protective stop.
    r.relay.cut = true;
    for _ in 0..(ARM_MAX_MISSED + 100) {
        let _ = r.cycle(&q);
    }
    r.relay.cut = false;
    for _ in 0..20 {
        assert!(r.cycle(&q).is_err());
    }
    let status = r.cycler.backend.arm_status();
    assert!(
        status & udp::STATUS_PROTECTIVE_STOP != 0,
        "the arm is not in a protective stop: status {status:#x}"
    );
    r.clear_fault().unwrap();
    let m = r.cycle(&q).unwrap();
    assert_eq!(
        r.cycler.backend.arm_status() & udp::STATUS_PROTECTIVE_STOP,
        0
    );
    // And it moves again.
    let from = m.joints;
    for k in 0..=300 {
        r.cycle(&smooth(&from, 0.05, k, 300)).unwrap();
    }
    let m = r.cycle(&smooth(&from, 0.05, 300, 300)).unwrap();
    assert!(
        (m.joints[0] - from[0] - 0.05).abs() < 5e-3,
        "{:?}",
        m.joints
    );
    let stats = r.cycler.backend.link_stats();
    eprintln!("{stats:?}");
    assert!(
        stats.late >= u64::from(MAX_LOST) && stats.lost > 0,
        "{stats:?}"
    );
    r.cycler.backend.stop();
    r.emulator.stop();
}

#[test]
fn a_stopped_emulator_faults_and_a_restarted_one_resumes() {
    let _exclusive = mimic_test_support::exclusive();
    let emulator = spawn_emulator(loopback_any());
    let addr = emulator.local_addr();
    let (mut c, initial) = Cycler::start(addr);
    let q0 = initial.joints;
    for k in 0..=300 {
        c.cycle(&smooth(&q0, 0.1, k, 300)).unwrap();
    }
    let moved = c.cycle(&smooth(&q0, 0.1, 300, 300)).unwrap().joints;
    emulator.stop();
    let mut cycles = 0u32;
    let fault = loop {
        cycles += 1;
        match c.cycle(&moved) {
            Ok(_) => assert!(cycles < MAX_LOST + 5, "no fault after {cycles} cycles"),
            Err(f) => break f,
        }
    };
    // A Bye from a stopping emulator faults at once, silence after max_lost.
    assert_eq!(fault.code, FaultCode::LinkLost);
    assert!(cycles <= MAX_LOST + 2, "{cycles}");
    // Nobody there: reset fails, still faulted.
    assert_eq!(
        c.backend.clear_fault().unwrap_err().code,
        FaultCode::LinkLost
    );
    assert!(c.cycle(&moved).is_err());

    let session = c.backend.session();
    let emulator = spawn_emulator(addr);
    c.backend.clear_fault().unwrap();
    assert_ne!(c.backend.session(), session, "a new session");
    // What the controller does after a reset: read, then command from there
    // (`moved` is 0.1 rad away: the arm would reject the jump).
    let m = c.backend.read().unwrap();
    // The new arm starts where its configuration puts it, not where the old
    // one was: the controller restarts its generator from this.
    assert!(
        max_diff(&m.joints, &initial_joints()) < 1e-6,
        "{:?}",
        m.joints
    );
    let from = m.joints;
    for k in 0..=300 {
        c.cycle(&smooth(&from, 0.05, k, 300)).unwrap();
    }
    let m = c.cycle(&smooth(&from, 0.05, 300, 300)).unwrap();
    assert!(
        (m.joints[0] - from[0] - 0.05).abs() < 5e-3,
        "{:?}",
        m.joints
    );
    c.backend.stop();
    emulator.stop();
}

#[test]
fn read_and_write_do_not_allocate() {
    let _exclusive = mimic_test_support::exclusive();
    let emulator = spawn_emulator(loopback_any());
    let (mut c, initial) = Cycler::start(emulator.local_addr());
    let q0 = initial.joints;
    for _ in 0..20 {
        c.cycle(&q0).unwrap();
    }
    let rogue = UdpSocket::bind(loopback_any()).unwrap();
    let local = c.backend.local_addr().unwrap();
    let ((), allocs) = count_allocations(|| {
        for k in 0..1000 {
            if k % 100 == 0 {
                // The drop paths too.
                rogue.send_to(b"garbage", local).unwrap();
            }
            c.cycle(&smooth(&q0, 0.05, k, 1000)).unwrap();
        }
    });
    assert_eq!(allocs, 0, "{allocs} allocations in 1000 cycles");
    assert!(c.backend.link_stats().rejected >= 10);
    c.backend.stop();
    emulator.stop();
}

#[test]
fn mimicd_with_the_udp_backend_runs_a_plane_move() {
    let _exclusive = mimic_test_support::exclusive();
    let emulator = spawn_emulator(loopback_any());
    let prefix = format!("udp-test-{}", std::process::id());
    let log = std::env::temp_dir().join(format!("mimic-{prefix}.log"));
    let stderr = std::fs::File::create(&log).unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_mimicd"))
        .args(["--backend", "udp", "--robot"])
        .arg(emulator.local_addr().to_string())
        .args(["--prefix", &prefix, "--log-level", "info"])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(stderr)
        .spawn()
        .unwrap();
    let read_log = || std::fs::read_to_string(&log).unwrap_or_default();
    let start = Instant::now();
    let mut client = loop {
        if let Ok(Some(status)) = child.try_wait() {
            panic!("mimicd exited with {status}:\n{}", read_log());
        }
        match Client::connect(&prefix) {
            Ok(c) => break c,
            Err(e) if start.elapsed() > Duration::from_secs(20) => {
                let _ = child.kill();
                panic!("mimicd not ready: {e}\n{}", read_log());
            }
            Err(_) => std::thread::sleep(Duration::from_millis(20)),
        }
    };
    let id = client.next_request_id();
    let req = CommandRequest::plane_move(id, 1.0, &[[0.70, 0.10]]).unwrap();
    let reply = client.request(&req, Duration::from_secs(5)).unwrap();
    assert!(reply.outcome().is_ok(), "{reply:?}\n{}", read_log());
    let end = client
        .wait_goal_end(reply.goal_id, Duration::from_secs(20))
        .unwrap();
    assert_eq!(
        end.kind(),
        Some(GoalEventKind::Finished),
        "{end:?}\n{}",
        read_log()
    );
    assert!(
        (end.ee[0] - 0.70).abs() < 1e-4 && (end.ee[1] - 0.10).abs() < 1e-4,
        "{:?}",
        end.ee
    );
    let state = client.latest_state(Duration::from_secs(2)).unwrap();
    assert_eq!(state.backend, mimic_shm_types::BackendCode::Udp.code());
    drop(client);

    // SIGTERM: the daemon stops, says Bye and logs the link's statistics.
    let pid = libc::pid_t::try_from(child.id()).unwrap();
    // SAFETY: kill with a valid pid and signal has no memory-safety preconditions.
    assert_eq!(unsafe { libc::kill(pid, libc::SIGTERM) }, 0);
    let start = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status;
        }
        if start.elapsed() > Duration::from_secs(20) {
            let _ = child.kill();
            panic!("mimicd did not exit:\n{}", read_log());
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let text = read_log();
    eprintln!("{text}");
    assert!(status.success(), "{status}\n{text}");
    assert!(text.contains("udp link statistics"), "{text}");
    emulator.stop();
    let _ = std::fs::remove_file(&log);
}

//! The hardware emulator driven by a tiny controller loop over real UDP on
//! loopback: session start, following, its watchdog, setpoint rejection,
//! reset only at rest, garbage counted and ignored, orderly end.
//!
//! No test asserts a run time; every receive has a timeout so that a hang
//! fails instead of blocking.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::net::UdpSocket;
use std::time::{Duration, Instant};

use mimic_shm_types::udp::{
    ArmFault, ArmState, Bye, ByeReason, FLAG_MOTION, FLAG_RESET, Hello, MAX_PACKET, Packet,
    STATUS_ENABLED, STATUS_PROTECTIVE_STOP, STATUS_SETPOINT_REJECTED, STATUS_WATCHDOG, Setpoint,
    Welcome, decode, encode,
};
use mimic_sim::emulator::{Emulator, EmulatorConfig, EmulatorHandle, EmulatorStats};
use mimic_sim::{JointLimits, SimConfig};

const SESSION: u32 = 0x5EED;

/// The controller side, as small as a test can make it.
struct Controller {
    socket: UdpSocket,
    seq: u32,
    session: u32,
    /// Setpoints sent.
    replies: u64,
}

impl Controller {
    fn connect(emulator: &EmulatorHandle) -> (Controller, Welcome) {
        let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
        socket.connect(emulator.local_addr()).unwrap();
        socket
            .set_read_timeout(Some(Duration::from_secs(2)))
            .unwrap();
        let mut c = Controller {
            socket,
            seq: 0,
            session: SESSION,
            replies: 0,
        };
        let sequence = c.next_seq();
        c.send(&Packet::Hello(Hello {
            session: SESSION,
            sequence,
            period_us: 0,
        }));
        loop {
            if let Packet::Welcome(w) = c.recv() {
                assert_eq!(w.session, SESSION);
                return (c, w);
            }
        }
    }

    fn next_seq(&mut self) -> u32 {
        self.seq += 1;
        self.seq
    }

    fn send(&self, p: &Packet) {
        let mut buf = [0u8; MAX_PACKET];
        let n = encode(p, &mut buf);
        self.socket.send(&buf[..n]).unwrap();
    }

    fn send_raw(&self, bytes: &[u8]) {
        self.socket.send(bytes).unwrap();
    }

    fn recv(&self) -> Packet {
        let mut buf = [0u8; 2048];
        let n = self.socket.recv(&mut buf).expect("emulator went silent");
        decode(&buf[..n]).expect("emulator sent a malformed packet")
    }

    /// The next state in arrival order.
    fn next_state(&self) -> ArmState {
        loop {
            if let Packet::State(s) = self.recv() {
                return s;
            }
        }
    }

    /// The newest state: waits for one, then drains whatever else has queued
    /// up, as a driver that must answer the current cycle would.
    fn state(&self) -> ArmState {
        let mut newest = self.next_state();
        self.socket.set_nonblocking(true).unwrap();
        let mut buf = [0u8; 2048];
        while let Ok(n) = self.socket.recv(&mut buf) {
            if let Ok(Packet::State(s)) = decode(&buf[..n]) {
                newest = s;
            }
        }
        self.socket.set_nonblocking(false).unwrap();
        newest
    }

    fn reply(&mut self, state: &ArmState, joints: [f64; 6], flags: u32) {
        let sp = Packet::Setpoint(Setpoint {
            session: self.session,
            sequence: self.next_seq(),
            echo: state.sequence,
            joints,
            flags,
        });
        self.send(&sp);
        self.replies += 1;
    }

    /// Answers `cycles` states with `joints` (flags as given); returns the
    /// newest state after the last answer.
    fn follow(&mut self, cycles: usize, joints: [f64; 6], flags: u32) -> ArmState {
        let mut s = self.state();
        for _ in 0..cycles {
            self.reply(&s, joints, flags);
            s = self.state();
        }
        s
    }

    /// Answers states with `joints` until one satisfies `done` (at most 2000).
    fn until(
        &mut self,
        joints: [f64; 6],
        flags: u32,
        done: impl Fn(&ArmState) -> bool,
    ) -> ArmState {
        for _ in 0..2000 {
            let s = self.state();
            if done(&s) {
                return s;
            }
            self.reply(&s, joints, flags);
        }
        panic!("condition never met");
    }

    /// Holds (no motion flag) until the arm is at rest; returns that state.
    fn until_at_rest(&mut self) -> ArmState {
        for _ in 0..5000 {
            let s = self.state();
            if s.velocity.iter().all(|v| v.abs() < 1e-6) {
                return s;
            }
            self.reply(&s, s.joints, 0);
        }
        panic!("arm never came to rest");
    }
}

fn stopped(s: &ArmState) -> bool {
    s.status & STATUS_PROTECTIVE_STOP != 0
}

fn spawn(config: EmulatorConfig) -> EmulatorHandle {
    Emulator::spawn("127.0.0.1:0".parse().unwrap(), config).unwrap()
}

/// Generous watchdog so that a loaded test machine does not trip it by accident.
fn relaxed() -> EmulatorConfig {
    EmulatorConfig {
        period_us: 1000,
        max_missed: 200,
        max_step_rad: 0.01,
        sim: SimConfig::default(),
    }
}

fn wait_for(handle: &EmulatorHandle, what: impl Fn(&EmulatorStats) -> bool) -> EmulatorStats {
    let until = Instant::now() + Duration::from_secs(5);
    loop {
        let s = handle.stats();
        if what(&s) {
            return s;
        }
        assert!(Instant::now() < until, "timed out, stats {s:?}");
        std::thread::sleep(Duration::from_millis(2));
    }
}

#[test]
fn hello_welcome_then_states_follow_a_slow_ramp() {
    let emulator = spawn(relaxed());
    let (mut c, welcome) = Controller::connect(&emulator);
    let start = SimConfig::default().initial_joints;
    assert_eq!(welcome.joints, start);
    assert_eq!((welcome.period_us, welcome.max_missed), (1000, 200));

    // 0.3 rad on J1 in 600 answers (0.0005 rad each, far under the step limit).
    let mut s = c.state();
    assert_eq!(s.status, STATUS_ENABLED);
    assert_eq!(s.joints, start);
    let mut sp = start;
    let mut previous = s.sequence;
    for k in 1..=600 {
        sp[0] = start[0] + 0.0005 * k as f64;
        c.reply(&s, sp, FLAG_MOTION);
        s = c.state();
        let ahead = s.sequence.wrapping_sub(previous);
        assert!((1..1 << 31).contains(&ahead), "sequences only grow");
        previous = s.sequence;
        assert!(!stopped(&s), "answer {k}: {s:?}");
    }
    // The measured J1 follows the ramp within the servo's lag; the others hold.
    assert!(s.joints[0] > start[0] + 0.25, "{:?}", s.joints);
    assert!((sp[0] - s.joints[0]).abs() < 0.02, "{:?}", s.joints);
    assert!(
        s.joints[1..]
            .iter()
            .zip(&start[1..])
            .all(|(a, b)| (a - b).abs() < 1e-9)
    );
    // Hold the end point: it settles on it.
    let s = c.follow(300, sp, FLAG_MOTION);
    assert!((s.joints[0] - sp[0]).abs() < 1e-6, "{:?}", s.joints);
    assert!(s.sequence.wrapping_sub(s.last_echo) < 1 << 31, "{s:?}");

    let stats = wait_for(&emulator, |st| {
        st.setpoints_applied + st.link.late == c.replies
    });
    assert!(stats.in_session && stats.session == SESSION);
    assert!(stats.setpoints_applied > 800, "{stats:?}");
    assert_eq!((stats.rejected, stats.protective_stops), (0, 0));
    assert_eq!(stats.link.dropped(), stats.link.late);
    assert!((stats.joints[0] - sp[0]).abs() < 1e-6);

    // Orderly end: the emulator goes back to waiting for a Hello.
    let sequence = c.next_seq();
    c.send(&Packet::Bye(Bye {
        session: SESSION,
        sequence,
        reason: ByeReason::Normal.code(),
    }));
    let stats = wait_for(&emulator, |s| !s.in_session);
    assert_eq!(stats.sessions, 1);
    let sent = stats.states_sent;
    std::thread::sleep(Duration::from_millis(50));
    assert_eq!(
        emulator.stats().states_sent,
        sent,
        "no states without a session"
    );
    emulator.stop();
}

#[test]
fn silence_trips_the_watchdog_after_max_missed_states() {
    let emulator = spawn(EmulatorConfig {
        max_missed: 20,
        ..relaxed()
    });
    let (mut c, _) = Controller::connect(&emulator);
    let start = SimConfig::default().initial_joints;
    let last = c.follow(50, start, FLAG_MOTION);
    assert_eq!(last.status, STATUS_ENABLED);
    c.reply(&last, start, FLAG_MOTION);

    // Stop answering: the states keep coming and count the misses up, one per
    // cycle, until the 20th miss stops the arm.
    let mut misses = Vec::new();
    let tripped = loop {
        let s = c.next_state();
        if stopped(&s) {
            break s;
        }
        misses.push(s.missed_replies);
        assert!(misses.len() < 200, "no protective stop: {s:?}");
    };
    assert!(misses.windows(2).all(|w| w[1] == w[0] + 1), "{misses:?}");
    assert_eq!(misses.last(), Some(&19), "{misses:?}");
    assert_eq!(tripped.missed_replies, 20);
    assert_eq!(
        tripped.status,
        STATUS_PROTECTIVE_STOP | STATUS_WATCHDOG,
        "{tripped:?}"
    );
    assert_eq!(tripped.fault, ArmFault::Watchdog.code());
    // The answer to `last` fed the watchdog for one cycle at most a few
    // cycles late, then 20 states went unanswered.
    let silent = tripped.sequence.wrapping_sub(last.sequence);
    assert!((21..=28).contains(&silent), "{silent}");
    // The emulator publishes its stats snapshot after it has sent the state
    // that shows the stop: give it a moment to catch up.
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(2);
    let mut stats = emulator.stats();
    while stats.protective_stops == 0 && std::time::Instant::now() < deadline {
        std::thread::sleep(std::time::Duration::from_millis(5));
        stats = emulator.stats();
    }
    assert_eq!(stats.protective_stops, 1);
    assert!(stats.missed_replies >= 20);

    // Answering again does not clear it: motion is ignored while stopped.
    let mut target = tripped.joints;
    target[0] += 0.005;
    let s = c.follow(20, target, FLAG_MOTION);
    assert!(stopped(&s));
    assert!((s.joints[0] - tripped.joints[0]).abs() < 1e-9);
    assert_eq!(s.fault, ArmFault::Watchdog.code());
    let s = c.until(target, FLAG_MOTION, |s| s.missed_replies == 0);
    assert!(stopped(&s), "answers are counted again, still stopped");
}

#[test]
fn after_a_gap_of_lost_setpoints_the_step_limit_grows_with_the_cycles_missed() {
    let emulator = spawn(relaxed());
    let (mut c, _) = Controller::connect(&emulator);
    let start = SimConfig::default().initial_joints;
    c.follow(20, start, FLAG_MOTION);
    // 40 states go unanswered, as if their setpoints were lost on the link.
    for _ in 0..40 {
        c.next_state();
    }
    let s = c.state();
    let mut next = start;
    next[3] += 0.1; // ten cycles' worth at 0.01 rad per cycle, after 40 cycles
    c.reply(&s, next, FLAG_MOTION);
    let s = c.follow(100, next, FLAG_MOTION);
    assert!(!stopped(&s), "{s:?}");
    assert!((s.joints[3] - next[3]).abs() < 0.05, "{s:?}");
    let stats = emulator.stats();
    assert_eq!((stats.rejected, stats.protective_stops), (0, 0));
}

#[test]
fn a_jump_is_rejected_with_a_protective_stop_and_the_arm_holds() {
    let emulator = spawn(relaxed());
    let (mut c, _) = Controller::connect(&emulator);
    let start = SimConfig::default().initial_joints;
    let s = c.follow(20, start, FLAG_MOTION);
    let before = c.replies;
    let mut jump = start;
    // Thirty times the 0.01 rad per cycle limit: a jump even if the test
    // thread was held up for a few cycles before sending it.
    jump[3] += 0.3;
    c.reply(&s, jump, FLAG_MOTION);
    let s = c.until(jump, FLAG_MOTION, stopped);
    assert_eq!(
        s.status,
        STATUS_PROTECTIVE_STOP | STATUS_SETPOINT_REJECTED,
        "{s:?}"
    );
    assert_eq!(s.fault, ArmFault::SetpointJump.code());
    let s = c.follow(50, jump, FLAG_MOTION);
    assert_eq!(s.joints[3], start[3], "the arm never moved");
    let stats = emulator.stats();
    assert_eq!((stats.rejected, stats.protective_stops), (1, 1));
    assert_eq!(stats.setpoints_applied + stats.link.late, before);
}

#[test]
fn a_setpoint_outside_the_joint_limits_is_rejected() {
    let limits = JointLimits::default();
    let mut sim = SimConfig::default();
    sim.initial_joints[0] = limits.max[0] - 0.005;
    let emulator = spawn(EmulatorConfig { sim, ..relaxed() });
    let (mut c, welcome) = Controller::connect(&emulator);
    let mut sp = welcome.joints;
    sp[0] = limits.max[0] + 0.002; // a small step, but past the limit
    let s = c.until(sp, FLAG_MOTION, stopped);
    assert_eq!(
        s.status,
        STATUS_PROTECTIVE_STOP | STATUS_SETPOINT_REJECTED,
        "{s:?}"
    );
    assert_eq!(s.fault, ArmFault::JointLimit.code());
    assert_eq!(s.joints, welcome.joints);
    assert_eq!(emulator.stats().setpoints_applied, 0);
}

#[test]
fn reset_clears_a_protective_stop_only_at_rest_and_on_the_measured_joints() {
    // A slow servo (1 Hz) brakes over about a second, so the test has ample
    // time to ask for a reset while the arm still moves.
    let mut sim = SimConfig::default();
    sim.servo.bandwidth_hz = 1.0;
    let emulator = spawn(EmulatorConfig { sim, ..relaxed() });
    let (mut c, _) = Controller::connect(&emulator);
    let start = sim.initial_joints;
    // Get J1 moving at 0.5 rad/s (by the arm's cycle count, so that a slow
    // test thread does not slow the ramp; at most 0.008 rad per answer), then
    // jump: stopped while moving.
    let mut s = c.state();
    let first = s.sequence;
    let mut sp = start;
    while s.sequence.wrapping_sub(first) < 400 {
        let want = start[0] + 0.0005 * f64::from(s.sequence.wrapping_sub(first));
        sp[0] += (want - sp[0]).clamp(-0.008, 0.008);
        c.reply(&s, sp, FLAG_MOTION);
        s = c.state();
    }
    assert!(s.velocity[0] > 0.3, "{s:?}");
    let mut jump = sp;
    jump[0] += 0.5;
    c.reply(&s, jump, FLAG_MOTION);
    let s = c.until(jump, FLAG_MOTION, stopped);
    assert!(s.velocity[0] > 0.01, "still braking: {s:?}");

    // Not at rest: refused even though the setpoint is the measured position.
    c.reply(&s, s.joints, FLAG_RESET);
    wait_for(&emulator, |st| st.resets_refused == 1);
    let s = c.state();
    assert!(stopped(&s), "{s:?}");

    // At rest but away from the measured joints: refused.
    let rest = c.until_at_rest();
    assert!(stopped(&rest));
    let mut off = rest.joints;
    off[2] += 1e-3;
    c.reply(&rest, off, FLAG_RESET);
    wait_for(&emulator, |st| st.resets_refused == 2);
    let s = c.state();
    assert!(stopped(&s), "{s:?}");

    // At rest on the measured joints: cleared; motion resumes from there.
    c.reply(&s, s.joints, FLAG_RESET);
    let s = c.until(s.joints, 0, |s| !stopped(s));
    assert_eq!(s.status, STATUS_ENABLED, "{s:?}");
    assert_eq!(s.fault, ArmFault::None.code());
    let mut next = s.joints;
    next[0] -= 0.005;
    let after = c.follow(600, next, FLAG_MOTION);
    assert_eq!(after.status, STATUS_ENABLED);
    assert!(after.joints[0] < s.joints[0] - 0.003, "{after:?}");
    let stats = emulator.stats();
    assert_eq!((stats.resets, stats.resets_refused), (1, 2));
    assert_eq!(stats.protective_stops, 1);
}

#[test]
fn garbage_duplicates_and_stale_packets_are_counted_and_ignored() {
    let emulator = spawn(relaxed());
    let (mut c, _) = Controller::connect(&emulator);
    let start = SimConfig::default().initial_joints;
    let s = c.follow(10, start, FLAG_MOTION);

    // A setpoint whose bytes are damaged: would be a jump if acted on.
    let mut far = start;
    far[1] += 0.2;
    let mut buf = [0u8; MAX_PACKET];
    let n = encode(
        &Packet::Setpoint(Setpoint {
            session: SESSION,
            sequence: c.next_seq(),
            echo: s.sequence,
            joints: far,
            flags: FLAG_MOTION,
        }),
        &mut buf,
    );
    buf[40] ^= 0x01;
    c.send_raw(&buf[..n]);
    c.send_raw(b"hello, arm");
    c.send_raw(&[0u8; 300]);
    c.send_raw(&buf[..n - 1]);

    // A valid setpoint, then the same packet again (duplicate), then an older one (stale).
    let mut near = start;
    near[1] += 0.001;
    let seq = c.next_seq();
    let good = Packet::Setpoint(Setpoint {
        session: SESSION,
        sequence: seq,
        echo: s.sequence,
        joints: near,
        flags: FLAG_MOTION,
    });
    c.send(&good);
    c.send(&good);
    c.send(&Packet::Setpoint(Setpoint {
        session: SESSION,
        sequence: seq - 1,
        echo: s.sequence,
        joints: far,
        flags: FLAG_MOTION,
    }));
    // Another session's setpoint, and a state (a kind the arm never receives).
    c.send(&Packet::Setpoint(Setpoint {
        session: SESSION + 1,
        sequence: c.seq + 10,
        echo: s.sequence,
        joints: far,
        flags: FLAG_MOTION,
    }));
    c.send(&Packet::State(s));

    let stats = wait_for(&emulator, |st| {
        st.link.corrupt >= 4
            && st.link.duplicated >= 1
            && st.link.out_of_order >= 1
            && st.link.rejected >= 2
    });
    assert_eq!(stats.link.corrupt, 4, "{stats:?}");
    assert_eq!(stats.link.duplicated, 1);
    assert_eq!(stats.link.out_of_order, 1);
    assert_eq!(stats.link.rejected, 2);
    assert_eq!((stats.rejected, stats.protective_stops), (0, 0));

    // Nothing of it was acted on: the arm settles on `near`, healthy.
    let s = c.follow(200, near, FLAG_MOTION);
    assert_eq!(s.status, STATUS_ENABLED, "{s:?}");
    assert!((s.joints[1] - near[1]).abs() < 1e-6, "{:?}", s.joints);
}

#[test]
fn setpoint_without_a_session_gets_bye_not_in_session() {
    let emulator = spawn(relaxed());
    let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
    socket.connect(emulator.local_addr()).unwrap();
    socket
        .set_read_timeout(Some(Duration::from_secs(2)))
        .unwrap();
    let mut buf = [0u8; MAX_PACKET];
    let n = encode(
        &Packet::Setpoint(Setpoint {
            session: 3,
            sequence: 1,
            echo: 0,
            joints: SimConfig::default().initial_joints,
            flags: FLAG_MOTION,
        }),
        &mut buf,
    );
    socket.send(&buf[..n]).unwrap();
    let mut rx = [0u8; 256];
    let got = socket.recv(&mut rx).unwrap();
    match decode(&rx[..got]).unwrap() {
        Packet::Bye(b) => {
            assert_eq!(b.session, 3);
            assert_eq!(b.reason, ByeReason::NotInSession.code());
        }
        other => panic!("expected a bye, got {other:?}"),
    }
    assert_eq!(emulator.stats().link.rejected, 1);
    assert_eq!(emulator.stats().states_sent, 0);
}

#[test]
fn a_protective_stop_survives_a_new_session_and_stop_says_bye() {
    let emulator = spawn(EmulatorConfig {
        max_missed: 5,
        ..relaxed()
    });
    let (c, _) = Controller::connect(&emulator);
    // Never answer: watchdog.
    wait_for(&emulator, |s| s.protective_stops == 1);
    drop(c);
    let (c, welcome) = Controller::connect(&emulator);
    let s = c.state();
    assert_ne!(s.status & STATUS_PROTECTIVE_STOP, 0, "{s:?}");
    assert_eq!(s.joints, welcome.joints);
    let stats = emulator.stats();
    assert_eq!(stats.sessions, 2);
    emulator.stop();
    // The open session was told.
    let bye = loop {
        if let Packet::Bye(b) = c.recv() {
            break b;
        }
    };
    assert_eq!(bye.reason, ByeReason::Shutdown.code());
}

#[test]
fn invalid_configuration_is_refused() {
    let addr = "127.0.0.1:0".parse().unwrap();
    for bad in [
        EmulatorConfig {
            period_us: 0,
            ..EmulatorConfig::default()
        },
        EmulatorConfig {
            max_missed: 0,
            ..EmulatorConfig::default()
        },
        EmulatorConfig {
            max_step_rad: f64::NAN,
            ..EmulatorConfig::default()
        },
    ] {
        let e = Emulator::bind(addr, bad).unwrap_err();
        assert_eq!(e.kind(), std::io::ErrorKind::InvalidInput);
    }
}

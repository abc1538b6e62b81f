//! Round-trip latency of the UDP driver over loopback at 1 kHz, and the share
//! of cycles that met their deadline, next to the sim backend, in one run.
//! Not a criterion micro-benchmark: a bench target with its own `main` that
//! prints a table.
//!
//! ```text
//! cargo bench -p mimic-daemon --bench udp_rtt                    # 10,000 cycles per loop
//! cargo bench -p mimic-daemon --bench udp_rtt -- --cycles 30000
//! ```
//!
//! Each loop runs the daemon's [`Controller`] (idle, holding its setpoint) for
//! `N` cycles on the calling thread, with timer slack 1 ns as `mimicd` sets
//! it, one after the other:
//!
//! - (a) `sim + realtime`: [`SimBackend`], [`RealtimeClock`] (spin 100 µs);
//! - (b) `udp + realtime`: [`UdpBackend`] against a bench-local arm on
//!   127.0.0.1, the daemon's [`RealtimeClock`] (spin 100 µs): the state waits
//!   in the socket until the daemon's next deadline;
//! - (c) `udp + arm`: the same driver on the [`ArmClock`] (spin 100 µs): the
//!   cycle starts when the state arrives.
//!
//! The arm is a minimal loop of the protocol on its own thread: `Welcome`,
//! then an `ArmState` at each 1 ms deadline (sleep in `ppoll` on its socket,
//! timer slack 1 ns). **Round trip** = the kernel's receive timestamp of the
//! first setpoint echoing state `k` (`SIOCGSTAMPNS`) − the time just before
//! state `k` was sent (both `CLOCK_REALTIME`). States never answered are
//! counted. **Deadline met** = cycles whose `Tick::missed` is false, as the
//! daemon counts them (realtime: work ended before the deadline; arm clock:
//! before the next state arrived, see `clock::ArmClock`).
//!
//! Arguments: `--cycles N` (default 10,000 under `cargo bench`, which passes
//! `--bench`; 200 otherwise, i.e. as a smoke test of `cargo test
//! --all-targets`). Unknown arguments are ignored.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    missing_docs,
    missing_debug_implementations
)]

use std::net::{SocketAddr, UdpSocket};
use std::os::fd::AsRawFd;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use mimic_config::DaemonConfig;
use mimic_daemon::backend::{Backend, Measured, SimBackend};
use mimic_daemon::clock::{ArmClock, Clock, RealtimeClock};
use mimic_daemon::controller::Controller;
use mimic_daemon::udp_backend::{UdpBackend, UdpSettings};
use mimic_shm_types::udp::{self, ArmState, MAX_PACKET, Packet, STATUS_ENABLED, Welcome};

const PERIOD: Duration = Duration::from_millis(1);
const SPIN: Duration = Duration::from_micros(100);
/// `SIOCGSTAMPNS` (x86-64, arm64): the receive timestamp of the last datagram.
const SIOCGSTAMPNS: libc::c_ulong = 0x8907;

fn set_timer_slack(ns: u64) {
    // SAFETY: PR_SET_TIMERSLACK takes a plain integer.
    let rc = unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, ns as libc::c_ulong, 0, 0, 0) };
    assert_eq!(rc, 0, "PR_SET_TIMERSLACK failed");
}

fn realtime_ns() -> i128 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: writes into the timespec we own.
    unsafe { libc::clock_gettime(libc::CLOCK_REALTIME, &mut ts) };
    i128::from(ts.tv_sec) * 1_000_000_000 + i128::from(ts.tv_nsec)
}

/// The kernel's receive time of the last datagram on `socket`, or now.
fn receive_stamp_ns(socket: &UdpSocket) -> i128 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: SIOCGSTAMPNS writes one timespec into the one we own.
    let rc = unsafe { libc::ioctl(socket.as_raw_fd(), SIOCGSTAMPNS, &mut ts) };
    if rc == 0 {
        i128::from(ts.tv_sec) * 1_000_000_000 + i128::from(ts.tv_nsec)
    } else {
        realtime_ns()
    }
}

fn wait_readable(socket: &UdpSocket, until: Instant) {
    let left = until.saturating_duration_since(Instant::now());
    let ts = libc::timespec {
        tv_sec: left.as_secs() as libc::time_t,
        tv_nsec: left.subsec_nanos() as libc::c_long,
    };
    let mut pfd = libc::pollfd {
        fd: socket.as_raw_fd(),
        events: libc::POLLIN,
        revents: 0,
    };
    // SAFETY: one pollfd and one timespec on this frame.
    unsafe { libc::ppoll(&mut pfd, 1, &ts, core::ptr::null()) };
}

/// What the arm measured: per state sequence, its send time and the receipt
/// of the first setpoint echoing it.
struct ArmRecord {
    sent_ns: Vec<i128>,
    answered_ns: Vec<Option<i128>>,
}

/// A minimal arm: one session, states every period until `stop`.
fn spawn_arm(socket: UdpSocket, stop: Arc<AtomicBool>) -> JoinHandle<ArmRecord> {
    std::thread::spawn(move || {
        set_timer_slack(1);
        socket.set_nonblocking(true).unwrap();
        let joints = mimic_sim::SimConfig::default().initial_joints;
        let mut buf = [0u8; 2048];
        let mut tx = [0u8; MAX_PACKET];
        let mut record = ArmRecord {
            sent_ns: Vec::with_capacity(1 << 16),
            answered_ns: Vec::with_capacity(1 << 16),
        };
        let mut session: Option<(SocketAddr, u32)> = None;
        let mut seq = 0u32;
        let mut next = Instant::now() + PERIOD;
        let mut last_echo = 0u32;
        while !stop.load(Ordering::Relaxed) {
            while let Ok((len, from)) = socket.recv_from(&mut buf) {
                let stamp = receive_stamp_ns(&socket);
                match udp::decode(&buf[..len]) {
                    Ok(Packet::Hello(h)) => {
                        session = Some((from, h.session));
                        seq = 0;
                        record.sent_ns.clear();
                        record.answered_ns.clear();
                        let w = Packet::Welcome(Welcome {
                            session: h.session,
                            sequence: seq,
                            period_us: 1000,
                            max_missed: 1_000_000,
                            joints,
                        });
                        seq += 1;
                        let n = udp::encode(&w, &mut tx);
                        socket.send_to(&tx[..n], from).unwrap();
                        next = Instant::now() + PERIOD;
                    }
                    Ok(Packet::Setpoint(sp)) => {
                        last_echo = sp.echo;
                        // State k has sequence k + 1 (the Welcome was 0).
                        let k = sp.echo.wrapping_sub(1) as usize;
                        if let Some(slot) = record.answered_ns.get_mut(k)
                            && slot.is_none()
                        {
                            *slot = Some(stamp);
                        }
                    }
                    Ok(Packet::Bye(_)) => session = None,
                    _ => {}
                }
            }
            let now = Instant::now();
            if let Some((peer, id)) = session
                && now >= next
            {
                let state = Packet::State(ArmState {
                    session: id,
                    sequence: seq,
                    arm_time_ns: 0,
                    joints,
                    velocity: [0.0; 6],
                    status: STATUS_ENABLED,
                    fault: 0,
                    missed_replies: 0,
                    last_echo,
                });
                let n = udp::encode(&state, &mut tx);
                record.sent_ns.push(realtime_ns());
                record.answered_ns.push(None);
                let _ = socket.send_to(&tx[..n], peer);
                seq += 1;
                next += PERIOD;
                if now > next + PERIOD * 10 {
                    next = now + PERIOD;
                }
            } else {
                wait_readable(
                    &socket,
                    if session.is_some() {
                        next
                    } else {
                        now + PERIOD
                    },
                );
            }
        }
        record
    })
}

struct Row {
    name: &'static str,
    cycles: u64,
    missed: u64,
    /// Round trips of the answered states, µs.
    rtt_us: Vec<f64>,
    unanswered: usize,
    late: u64,
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let i = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[i]
}

fn run_loop<B: Backend>(
    config: &DaemonConfig,
    backend: B,
    initial: Measured,
    cycles: u64,
    mut wait: impl FnMut(&mut Controller<B>) -> bool,
) -> (u64, Controller<B>) {
    let mut controller = Controller::new(config, backend, initial);
    let mut missed = 0u64;
    for _ in 0..cycles {
        controller.begin_cycle();
        let _ = controller.end_cycle();
        let m = wait(&mut controller);
        controller.note_deadline(m);
        missed += u64::from(m);
    }
    (missed, controller)
}

fn sim_row(config: &DaemonConfig, cycles: u64) -> Row {
    let mut backend = SimBackend::new(config.sim);
    let initial = backend.start().unwrap();
    let mut clock = RealtimeClock::new(PERIOD, SPIN);
    let (missed, _) = run_loop(config, backend, initial, cycles, |_| clock.wait().missed);
    Row {
        name: "(a) sim + realtime clock",
        cycles,
        missed,
        rtt_us: Vec::new(),
        unanswered: 0,
        late: 0,
    }
}

fn udp_row(config: &DaemonConfig, cycles: u64, arm_clock: bool) -> Row {
    let socket = UdpSocket::bind("127.0.0.1:0").unwrap();
    let addr = socket.local_addr().unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let arm = spawn_arm(socket, Arc::clone(&stop));
    let mut backend = UdpBackend::new(UdpSettings {
        robot: addr.to_string(),
        bind: Some("127.0.0.1:0".to_owned()),
        period: PERIOD,
        max_lost: 10_000,
        handshake_timeout: Duration::from_secs(2),
        reset_timeout: Duration::from_millis(500),
    });
    let initial = backend.start().unwrap();
    let (missed, mut controller) = if arm_clock {
        let mut clock = Clock::Arm(ArmClock::new(PERIOD, SPIN));
        run_loop(config, backend, initial, cycles, |c| {
            clock.wait_for(true, c.backend_mut()).missed
        })
    } else {
        let mut clock = RealtimeClock::new(PERIOD, SPIN);
        run_loop(config, backend, initial, cycles, |_| clock.wait().missed)
    };
    let late = controller.backend_mut().link_stats().late;
    controller.backend_mut().stop();
    std::thread::sleep(Duration::from_millis(20));
    stop.store(true, Ordering::Relaxed);
    let record = arm.join().unwrap();
    // Leave out the handshake's state and the last few (maybe in flight).
    let n = record.sent_ns.len().saturating_sub(5);
    let mut rtt_us = Vec::with_capacity(n);
    let mut unanswered = 0;
    for k in 1..n {
        match record.answered_ns[k] {
            Some(t) => rtt_us.push((t - record.sent_ns[k]) as f64 / 1000.0),
            None => unanswered += 1,
        }
    }
    rtt_us.sort_by(f64::total_cmp);
    Row {
        name: if arm_clock {
            "(c) udp + arm clock"
        } else {
            "(b) udp + realtime clock"
        },
        cycles,
        missed,
        rtt_us,
        unanswered,
        late,
    }
}

fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "?".into())
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let bench = args.iter().any(|a| a == "--bench");
    let cycles = args
        .iter()
        .position(|a| a == "--cycles")
        .and_then(|i| args.get(i + 1))
        .and_then(|v| v.parse().ok())
        .unwrap_or(if bench { 10_000 } else { 200 });
    set_timer_slack(1);
    let config = DaemonConfig::default();
    println!(
        "udp_rtt: {cycles} cycles per loop at 1 kHz, spin {} us; load average before: {}",
        SPIN.as_micros(),
        load_average()
    );
    let rows = [
        sim_row(&config, cycles),
        udp_row(&config, cycles, false),
        udp_row(&config, cycles, true),
    ];
    println!("load average after: {}", load_average());
    println!();
    println!(
        "| loop | cycles | deadline met | RTT p50 us | p99 us | max us | states unanswered | cycles without a fresh state |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|---:|");
    for r in &rows {
        let met = 100.0 * (r.cycles - r.missed) as f64 / r.cycles as f64;
        let (p50, p99, max) = if r.rtt_us.is_empty() {
            ("–".to_owned(), "–".to_owned(), "–".to_owned())
        } else {
            (
                format!("{:.1}", percentile(&r.rtt_us, 0.5)),
                format!("{:.1}", percentile(&r.rtt_us, 0.99)),
                format!("{:.1}", r.rtt_us.last().copied().unwrap_or(f64::NAN)),
            )
        };
        let link = if r.rtt_us.is_empty() {
            ("–".to_owned(), "–".to_owned())
        } else {
            (r.unanswered.to_string(), r.late.to_string())
        };
        println!(
            "| {} | {} | {:.2} % | {p50} | {p99} | {max} | {} | {} |",
            r.name, r.cycles, met, link.0, link.1
        );
    }
    let (b, c) = (&rows[1], &rows[2]);
    let ratio = |p: f64| percentile(&c.rtt_us, p) / percentile(&b.rtt_us, p);
    let met = |r: &Row| (r.cycles - r.missed) as f64 / r.cycles as f64;
    println!();
    println!("machine-independent ratios:");
    println!(
        "  RTT arm clock / realtime clock: p50 {:.3}, p99 {:.3}, max {:.3}",
        ratio(0.5),
        ratio(0.99),
        c.rtt_us.last().unwrap_or(&f64::NAN) / b.rtt_us.last().unwrap_or(&f64::NAN)
    );
    println!(
        "  RTT p50 / period: realtime {:.3}, arm {:.3}",
        percentile(&b.rtt_us, 0.5) / 1000.0,
        percentile(&c.rtt_us, 0.5) / 1000.0
    );
    println!(
        "  deadline met, relative to sim + realtime: udp + realtime {:.4}, udp + arm {:.4}",
        met(b) / met(&rows[0]),
        met(c) / met(&rows[0])
    );
}

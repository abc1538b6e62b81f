//! A hardware emulator: the simulated RX90 behind the arm side of the cyclic
//! UDP protocol (`mimic_shm_types::udp`, described in `PROTOCOL.md`), so that
//! `mimicd`'s hardware driver can be exercised end to end without an arm.
//!
//! It behaves like an arm controller: it waits for a `Hello`, answers
//! `Welcome`, then every period (its own clock) steps the [`SimArm`] towards
//! the latest valid setpoint and sends an `ArmState`. Its own safety:
//!
//! - **Watchdog**: `max_missed` states in a row without a matching reply (a
//!   setpoint whose `echo` is that state's sequence or one of the
//!   [`REPLY_WINDOW`] before it) → protective stop
//!   (`STATUS_PROTECTIVE_STOP | STATUS_WATCHDOG`, fault `Watchdog`).
//! - **Setpoint check**: a motion setpoint that moves any joint faster than
//!   `max_step_rad` per cycle from the last applied setpoint (the measured
//!   joints at session start) — more than `max_step_rad` times the cycles
//!   since that setpoint was applied, at least one and at most `max_missed` —
//!   or leaves the [`JointLimits`](crate::JointLimits), is rejected → protective
//!   stop (`STATUS_SETPOINT_REJECTED`, fault `SetpointJump` / `JointLimit`).
//!   Setpoints lost or late on the link therefore do not make the next one a
//!   jump: a controller that kept within the rate is never stopped for a gap
//!   the watchdog tolerates.
//! - A drive trip of the servo model → protective stop, fault `FollowingError`.
//! - In a protective stop the brakes hold (the servo is stepped towards its
//!   own measured position) and motion setpoints are ignored; a `FLAG_RESET`
//!   setpoint clears it only when the arm is at rest ([`REST_SPEED_RAD_S`]) and
//!   the setpoint equals the measured joints within `RESET_TOLERANCE_RAD`.
//!   A protective stop survives the end of a session: a new session starts
//!   stopped and must reset.
//!
//! Malformed, duplicated, stale and out-of-order packets are counted
//! ([`EmulatorStats::link`]) and dropped, never acted on. A `Bye` ends the
//! session and the emulator waits for the next `Hello`.
//!
//! ```no_run
//! use mimic_sim::emulator::{Emulator, EmulatorConfig};
//!
//! let handle = Emulator::spawn("127.0.0.1:0".parse().unwrap(), EmulatorConfig::default())
//!     .expect("bind");
//! println!("arm listening on {}", handle.local_addr());
//! // ... a controller talks to it ...
//! println!("{:?}", handle.stats());
//! handle.stop();
//! ```

use std::io;
use std::net::{SocketAddr, UdpSocket};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use mimic_shm_types::udp::{
    ArmFault, ArmState, Bye, ByeReason, FLAG_KNOWN, FLAG_MOTION, FLAG_RESET, MAX_PACKET, Packet,
    RESET_TOLERANCE_RAD, STATUS_ENABLED, STATUS_PROTECTIVE_STOP, STATUS_SETPOINT_REJECTED,
    STATUS_WATCHDOG, SequenceFilter, Setpoint, Verdict, Welcome, decode, encode,
};

use crate::{Joints, NUM_JOINTS, SimArm, SimConfig, SimFault};

pub use mimic_shm_types::udp::LinkStats;

/// A reply counts for the watchdog when its `echo` is the latest state's
/// sequence or one of this many − 1 before it; an older echo is late.
pub const REPLY_WINDOW: u32 = 8;
/// The arm is at rest when no joint moves faster than this, rad/s.
pub const REST_SPEED_RAD_S: f64 = 1e-4;
/// While no session is open, how often the emulator looks for a `Hello`.
const IDLE_POLL: Duration = Duration::from_millis(1);
/// Most packets handled per cycle: a flood cannot stall the cycle.
pub const MAX_PACKETS_PER_CYCLE: usize = 256;
/// Behind by more than this many periods, the clock restarts from now.
const MAX_LAG_PERIODS: u32 = 10;

/// Configuration of the emulated arm controller.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EmulatorConfig {
    /// Cycle period: one state every `period_us` microseconds.
    pub period_us: u32,
    /// Watchdog: this many states in a row without a matching reply → stop.
    pub max_missed: u32,
    /// Largest accepted change of a joint's setpoint per cycle, radians: a
    /// setpoint may move a joint this much times the cycles since the last
    /// applied one (at least 1, at most `max_missed`).
    pub max_step_rad: f64,
    /// The simulated arm (servo, limits, initial joints).
    pub sim: SimConfig,
}

impl Default for EmulatorConfig {
    /// 1 kHz, 20 missed replies, 0.01 rad per cycle (10 rad/s at 1 kHz), the
    /// default RX90.
    fn default() -> Self {
        Self {
            period_us: 1000,
            max_missed: 20,
            max_step_rad: 0.01,
            sim: SimConfig::default(),
        }
    }
}

impl EmulatorConfig {
    /// Checks the period, watchdog and step limit, and the arm's configuration.
    pub fn validate(&self) -> io::Result<()> {
        let invalid = |what: String| Err(io::Error::new(io::ErrorKind::InvalidInput, what));
        if self.period_us == 0 {
            return invalid("period_us must be positive".into());
        }
        if self.max_missed == 0 {
            return invalid("max_missed must be at least 1".into());
        }
        if !(self.max_step_rad > 0.0 && self.max_step_rad.is_finite()) {
            return invalid(format!(
                "max_step_rad must be positive and finite, got {}",
                self.max_step_rad
            ));
        }
        if let Err(e) = self.sim.validate() {
            return invalid(format!("sim: {e}"));
        }
        Ok(())
    }
}

/// A snapshot of what the emulator did, for tests and status lines.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EmulatorStats {
    /// A session is open.
    pub in_session: bool,
    /// The open (or last) session id.
    pub session: u32,
    /// Sessions opened so far.
    pub sessions: u64,
    /// `ArmState` packets sent.
    pub states_sent: u64,
    /// Motion setpoints applied (became the servo's target).
    pub setpoints_applied: u64,
    /// Motion setpoints rejected (jump or joint limit), each one a protective stop.
    pub rejected: u64,
    /// Cycles whose state got no matching reply, in all.
    pub missed_replies: u64,
    /// Protective stops entered.
    pub protective_stops: u64,
    /// Protective stops cleared by a reset.
    pub resets: u64,
    /// Reset requests refused (not at rest, or setpoint ≠ measured).
    pub resets_refused: u64,
    /// Cycles that started more than a period late.
    pub overruns: u64,
    /// Current `STATUS_*` bits.
    pub status: u32,
    /// Current `ArmFault` code.
    pub fault: u32,
    /// Measured joints, radians.
    pub joints: Joints,
    /// Packet counters: accepted, lost, late (echo outside the window),
    /// duplicated, out of order, corrupt, rejected (another peer or session,
    /// a kind the arm never receives, unknown flags, no session).
    pub link: LinkStats,
}

/// Why the arm is in a protective stop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct ProtectiveStop {
    status: u32,
    fault: ArmFault,
}

/// One open session with one controller.
#[derive(Debug, Clone, Copy)]
struct Session {
    peer: SocketAddr,
    id: u32,
    filter: SequenceFilter,
    /// The arm's next packet sequence.
    next_seq: u32,
    /// The sequence of the last state sent, if any.
    last_state: Option<u32>,
    /// A matching reply arrived since the last state was sent.
    replied: bool,
    consecutive_missed: u32,
    last_echo: u32,
    next_deadline: Instant,
}

/// The emulated arm controller on a UDP socket. [`Emulator::run_until`] is
/// its blocking loop; [`Emulator::spawn`] runs it on a thread.
#[derive(Debug)]
pub struct Emulator {
    socket: UdpSocket,
    config: EmulatorConfig,
    period: Duration,
    arm: SimArm,
    /// The servo's target: the last applied setpoint.
    target: Joints,
    /// Cycles run since `target` was last set.
    cycles_since_target: u32,
    stop: Option<ProtectiveStop>,
    session: Option<Session>,
    epoch: Instant,
    stats: EmulatorStats,
    shared: Arc<Mutex<EmulatorStats>>,
    rx: [u8; 2048],
    tx: [u8; MAX_PACKET],
}

impl Emulator {
    /// Binds the arm's socket at `addr` (port 0 picks a free one) with the arm
    /// at rest at `config.sim.initial_joints`.
    pub fn bind(addr: SocketAddr, config: EmulatorConfig) -> io::Result<Emulator> {
        config.validate()?;
        let socket = UdpSocket::bind(addr)?;
        let arm = SimArm::new(config.sim);
        let target = arm.measured();
        let stats = EmulatorStats {
            joints: target,
            ..EmulatorStats::default()
        };
        Ok(Emulator {
            socket,
            config,
            period: Duration::from_micros(u64::from(config.period_us)),
            arm,
            target,
            cycles_since_target: 0,
            stop: None,
            session: None,
            epoch: Instant::now(),
            stats,
            shared: Arc::new(Mutex::new(stats)),
            rx: [0; 2048],
            tx: [0; MAX_PACKET],
        })
    }

    /// Binds (see [`Emulator::bind`]) and runs the loop on a thread.
    pub fn spawn(addr: SocketAddr, config: EmulatorConfig) -> io::Result<EmulatorHandle> {
        let mut emulator = Emulator::bind(addr, config)?;
        let local_addr = emulator.local_addr()?;
        let stats = Arc::clone(&emulator.shared);
        let stop = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&stop);
        let thread = std::thread::Builder::new()
            .name("mimic-hw-emulator".into())
            .spawn(move || emulator.run_until(&flag))?;
        Ok(EmulatorHandle {
            local_addr,
            stats,
            stop,
            thread: Some(thread),
        })
    }

    /// The address the arm listens on.
    pub fn local_addr(&self) -> io::Result<SocketAddr> {
        self.socket.local_addr()
    }

    /// A snapshot of the counters and the current state.
    pub fn stats(&self) -> EmulatorStats {
        self.stats
    }

    /// Serves controllers until `stop` is set, then says `Bye` to the open
    /// session, if any. Socket errors are logged and survived.
    ///
    /// The loop sleeps (`std::thread::sleep`, a high-resolution timer) to the
    /// next deadline, then handles every packet that arrived meanwhile, then
    /// runs the cycle. A socket read timeout would not do: Linux rounds it up
    /// to the scheduler tick (4 ms at 250 Hz).
    pub fn run_until(&mut self, stop: &AtomicBool) {
        if let Err(e) = self.socket.set_nonblocking(true) {
            tracing::error!("emulator: cannot make the socket non-blocking: {e}");
            return;
        }
        while !stop.load(Ordering::Relaxed) {
            let now = Instant::now();
            match self.session {
                None => {
                    std::thread::sleep(IDLE_POLL);
                    self.drain();
                }
                Some(session) if now < session.next_deadline => {
                    std::thread::sleep(session.next_deadline - now);
                }
                Some(_) => {
                    self.drain();
                    self.cycle(now);
                }
            }
            self.publish();
        }
        if let Some(session) = self.session.take() {
            self.send_bye(&session, ByeReason::Shutdown);
            tracing::info!(session = session.id, "emulator stopped, session closed");
        }
        self.stats.in_session = false;
        self.publish();
    }

    /// One control cycle: watchdog for the previous state, servo step, new state.
    fn cycle(&mut self, now: Instant) {
        let Some(mut session) = self.session else {
            return;
        };
        if session.last_state.is_some() {
            if session.replied {
                session.consecutive_missed = 0;
            } else {
                session.consecutive_missed = session.consecutive_missed.saturating_add(1);
                self.stats.missed_replies += 1;
                if session.consecutive_missed >= self.config.max_missed {
                    self.enter_stop(STATUS_WATCHDOG, ArmFault::Watchdog);
                }
            }
        }
        session.replied = false;
        self.cycles_since_target = self.cycles_since_target.saturating_add(1);

        let dt = self.period.as_secs_f64();
        if self.stop.is_some() {
            let here = self.arm.measured();
            self.arm.step(&here, dt);
        } else {
            self.arm.step(&self.target, dt);
            if self.arm.fault() != SimFault::None {
                self.enter_stop(0, ArmFault::FollowingError);
            }
        }

        let seq = session.next_seq;
        session.next_seq = seq.wrapping_add(1);
        session.last_state = Some(seq);
        let (status, fault) = self.status();
        let state = ArmState {
            session: session.id,
            sequence: seq,
            arm_time_ns: u64::try_from(self.epoch.elapsed().as_nanos()).unwrap_or(u64::MAX),
            joints: self.arm.measured(),
            velocity: self.arm.measured_velocity(),
            status,
            fault: fault.code(),
            missed_replies: session.consecutive_missed,
            last_echo: session.last_echo,
        };
        // The snapshot is published before the state goes out, so that a
        // peer that has seen a state never reads older stats.
        self.stats.states_sent += 1;
        self.publish();
        self.send(session.peer, &Packet::State(state));

        session.next_deadline += self.period;
        if now > session.next_deadline {
            self.stats.overruns += 1;
            if now - session.next_deadline > self.period * MAX_LAG_PERIODS {
                session.next_deadline = now + self.period;
            }
        }
        self.session = Some(session);
    }

    /// Handles the packets that have arrived, at most [`MAX_PACKETS_PER_CYCLE`].
    fn drain(&mut self) {
        for _ in 0..MAX_PACKETS_PER_CYCLE {
            match self.socket.recv_from(&mut self.rx) {
                Ok((len, from)) => match decode(self.rx.get(..len).unwrap_or(&[])) {
                    Ok(packet) => self.handle(packet, from),
                    Err(e) => {
                        tracing::debug!(%from, "emulator: dropped datagram: {e}");
                        self.stats.link.count_corrupt();
                    }
                },
                Err(e) if e.kind() == io::ErrorKind::WouldBlock => return,
                Err(e) => {
                    // E.g. ECONNREFUSED echoed from an earlier send; the socket stays usable.
                    tracing::debug!("emulator: recv: {e}");
                }
            }
        }
    }

    fn handle(&mut self, packet: Packet, from: SocketAddr) {
        if let Packet::Hello(hello) = packet {
            self.open_session(hello.session, hello.sequence, from);
            return;
        }
        let Some(mut session) = self.session else {
            self.stats.link.rejected += 1;
            if matches!(packet, Packet::Setpoint(_)) {
                let stray = Session::new(from, packet.session(), Instant::now());
                self.send_bye(&stray, ByeReason::NotInSession);
            }
            return;
        };
        if from != session.peer || matches!(packet, Packet::Welcome(_) | Packet::State(_)) {
            self.stats.link.rejected += 1;
            return;
        }
        let verdict = session.filter.check(packet.session(), packet.sequence());
        self.stats.link.count_verdict(verdict);
        if verdict == Verdict::WrongSession {
            if matches!(packet, Packet::Setpoint(_)) {
                let stray = Session::new(from, packet.session(), Instant::now());
                self.send_bye(&stray, ByeReason::NotInSession);
            }
            return;
        }
        let Verdict::Accept { .. } = verdict else {
            return;
        };
        match packet {
            Packet::Setpoint(sp) => {
                self.on_setpoint(&mut session, &sp);
                self.session = Some(session);
            }
            Packet::Bye(bye) => {
                tracing::info!(session = session.id, reason = bye.reason, "emulator: bye");
                self.session = None;
                self.stats.in_session = false;
            }
            _ => {}
        }
    }

    fn open_session(&mut self, id: u32, sequence: u32, peer: SocketAddr) {
        if let Some(mut old) = self.session {
            if old.id == id && old.peer == peer {
                // The Welcome was lost or the Hello repeated: answer again,
                // without restarting the session.
                self.stats.link.duplicated += 1;
                let seq = old.next_seq;
                old.next_seq = seq.wrapping_add(1);
                self.send_welcome(&old, seq);
                self.session = Some(old);
                return;
            }
            self.send_bye(&old, ByeReason::Replaced);
        }
        let mut session = Session::new(peer, id, Instant::now() + self.period);
        session.filter.check(id, sequence);
        self.stats.link.received += 1;
        self.send_welcome(&session, session.next_seq);
        session.next_seq = session.next_seq.wrapping_add(1);
        self.set_target(self.arm.measured());
        self.session = Some(session);
        self.stats.sessions += 1;
        self.stats.session = id;
        self.stats.in_session = true;
        tracing::info!(session = id, %peer, "emulator: session opened");
    }

    fn on_setpoint(&mut self, session: &mut Session, sp: &Setpoint) {
        if sp.flags & !FLAG_KNOWN != 0 {
            self.stats.link.rejected += 1;
            return;
        }
        let on_time = session
            .last_state
            .is_some_and(|s| s.wrapping_sub(sp.echo) < REPLY_WINDOW);
        if !on_time {
            self.stats.link.late += 1;
            return;
        }
        session.replied = true;
        session.last_echo = sp.echo;
        if sp.flags & FLAG_RESET != 0 {
            self.try_reset(session, &sp.joints);
            return;
        }
        if self.stop.is_some() || sp.flags & FLAG_MOTION == 0 {
            return;
        }
        if self.config.sim.limits.first_violation(&sp.joints).is_some() {
            self.reject(ArmFault::JointLimit);
            return;
        }
        let cycles = self
            .cycles_since_target
            .clamp(1, self.config.max_missed.max(1));
        let max_step = self.config.max_step_rad * f64::from(cycles);
        let jump = (0..NUM_JOINTS).any(|i| (sp.joints[i] - self.target[i]).abs() > max_step);
        if jump {
            self.reject(ArmFault::SetpointJump);
            return;
        }
        self.set_target(sp.joints);
        self.stats.setpoints_applied += 1;
    }

    fn set_target(&mut self, joints: Joints) {
        self.target = joints;
        self.cycles_since_target = 0;
    }

    fn try_reset(&mut self, session: &mut Session, joints: &Joints) {
        if self.stop.is_none() {
            return;
        }
        let measured = self.arm.measured();
        let velocity = self.arm.measured_velocity();
        let at_rest = velocity.iter().all(|v| v.abs() <= REST_SPEED_RAD_S);
        let matches =
            (0..NUM_JOINTS).all(|i| (joints[i] - measured[i]).abs() <= RESET_TOLERANCE_RAD);
        if at_rest && matches {
            self.stop = None;
            self.arm.clear_fault();
            self.set_target(measured);
            session.consecutive_missed = 0;
            self.stats.resets += 1;
            tracing::info!(session = session.id, "emulator: protective stop reset");
        } else {
            self.stats.resets_refused += 1;
        }
    }

    fn reject(&mut self, fault: ArmFault) {
        self.stats.rejected += 1;
        self.enter_stop(STATUS_SETPOINT_REJECTED, fault);
    }

    fn enter_stop(&mut self, status: u32, fault: ArmFault) {
        if self.stop.is_some() {
            return;
        }
        self.stop = Some(ProtectiveStop { status, fault });
        self.stats.protective_stops += 1;
        tracing::warn!(fault = fault.name(), "emulator: protective stop");
    }

    fn status(&self) -> (u32, ArmFault) {
        match self.stop {
            Some(stop) => (STATUS_PROTECTIVE_STOP | stop.status, stop.fault),
            None => (STATUS_ENABLED, ArmFault::None),
        }
    }

    fn send_welcome(&mut self, session: &Session, sequence: u32) {
        let welcome = Welcome {
            session: session.id,
            sequence,
            period_us: self.config.period_us,
            max_missed: self.config.max_missed,
            joints: self.arm.measured(),
        };
        self.send(session.peer, &Packet::Welcome(welcome));
    }

    fn send_bye(&mut self, session: &Session, reason: ByeReason) {
        let bye = Bye {
            session: session.id,
            sequence: session.next_seq,
            reason: reason.code(),
        };
        self.send(session.peer, &Packet::Bye(bye));
    }

    fn send(&mut self, to: SocketAddr, packet: &Packet) {
        let len = encode(packet, &mut self.tx);
        if let Err(e) = self.socket.send_to(self.tx.get(..len).unwrap_or(&[]), to) {
            tracing::debug!(%to, "emulator: send: {e}");
        }
    }

    fn publish(&mut self) {
        let (status, fault) = self.status();
        self.stats.status = if self.session.is_some() {
            status
        } else {
            status & !STATUS_ENABLED
        };
        self.stats.fault = fault.code();
        self.stats.joints = self.arm.measured();
        if let Ok(mut shared) = self.shared.lock() {
            *shared = self.stats;
        }
    }
}

impl Session {
    fn new(peer: SocketAddr, id: u32, next_deadline: Instant) -> Self {
        Self {
            peer,
            id,
            filter: SequenceFilter::new(id),
            next_seq: 0,
            last_state: None,
            replied: false,
            consecutive_missed: 0,
            last_echo: 0,
            next_deadline,
        }
    }
}

/// An [`Emulator`] running on its own thread. Dropping the handle stops it.
#[derive(Debug)]
pub struct EmulatorHandle {
    local_addr: SocketAddr,
    stats: Arc<Mutex<EmulatorStats>>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl EmulatorHandle {
    /// The address the arm listens on.
    pub fn local_addr(&self) -> SocketAddr {
        self.local_addr
    }

    /// A snapshot of the emulator's counters and state (updated at least
    /// once per cycle).
    pub fn stats(&self) -> EmulatorStats {
        self.stats.lock().map(|s| *s).unwrap_or_default()
    }

    /// Stops the loop (it says `Bye` to an open session) and joins the thread.
    pub fn stop(mut self) {
        self.shutdown();
    }

    fn shutdown(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(thread) = self.thread.take()
            && thread.join().is_err()
        {
            tracing::error!("emulator thread panicked");
        }
    }
}

impl Drop for EmulatorHandle {
    fn drop(&mut self) {
        self.shutdown();
    }
}

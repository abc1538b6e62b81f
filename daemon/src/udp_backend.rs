//! The hardware driver: an arm controller (or `mimic-hw-emulator`) over the
//! cyclic UDP protocol of [`mimic_shm_types::udp`].
//!
//! The arm is the one that streams: after [`Hello`] / [`Welcome`] it sends an
//! [`ArmState`] every period on its own clock and expects, for each, a
//! [`Setpoint`] that echoes the state's sequence (like KUKA RSI's IPOC).
//! [`Backend::read`] takes the newest valid state that arrived since the last
//! cycle, [`Backend::write`] answers it with this cycle's setpoint. The loop
//! is paced either by the daemon's own clock (`clock = "realtime"`: the state
//! waits in the socket until the next deadline) or by the arm
//! (`clock = "arm"`: [`StateStream::wait_for_state`] blocks on the socket
//! until the next fresh state, so the cycle starts when it arrives; see
//! [`crate::clock::ArmClock`]).
//!
//! # The one I/O of the control loop
//!
//! Everywhere else the loop thread does no I/O (the IPC, camera and log
//! threads do it for it). The socket is the exception, because it *is* the
//! link to the hardware: there is nothing to hand it to without adding a
//! cycle of latency and a queue between the loop and the arm. So it is kept to
//! what a cycle can afford:
//!
//! - **non-blocking**: the socket is in non-blocking mode; `read` drains what
//!   has arrived and returns, it never waits for the arm (only the arm clock's
//!   wait, between cycles, blocks on it, bounded by its timeout);
//! - **bounded**: at most [`MAX_DRAIN`] datagrams per cycle (the rest wait for
//!   the next cycle), one datagram sent per cycle;
//! - **allocation-free and lock-free**: fixed stack buffers, `Copy` packets,
//!   counters in plain fields (`daemon/tests/udp_backend.rs` counts zero
//!   allocations over a thousand cycles).
//!
//! Only [`Backend::start`] and [`Backend::clear_fault`] (on the operator's
//! reset, with the arm at rest) wait for the arm, bounded by the configured
//! timeouts.
//!
//! # What is dropped, and counted
//!
//! Every datagram is untrusted: one from another address than the arm's, one
//! that [`udp::decode`] refuses (`corrupt`), a duplicate, a stale or
//! out-of-order state ([`SequenceFilter`]), another session's packet or a kind
//! the arm does not send (`rejected`) is counted in [`LinkStats`] and never
//! acted on. A cycle without a fresh state counts as `late` and reuses the last
//! measured state; [`UdpSettings::max_lost`] such cycles in a row fault the
//! daemon with [`FaultCode::LinkLost`]. An arm that reports a protective stop,
//! its watchdog, a rejected setpoint or its e-stop faults it with
//! [`FaultCode::Backend`]. Faults latch until [`Backend::clear_fault`].

use std::io::ErrorKind;
use std::net::{SocketAddr, ToSocketAddrs, UdpSocket};
use std::time::{Duration, Instant};

use mimic_shm_types::udp::{
    self, ArmFault, ArmState, Bye, ByeReason, FLAG_MOTION, FLAG_RESET, Hello, LinkStats,
    MAX_PACKET, Packet, STATUS_ESTOP, STATUS_PROTECTIVE_STOP, STATUS_SETPOINT_REJECTED,
    STATUS_WATCHDOG, SequenceFilter, Setpoint, Verdict, Welcome,
};
use mimic_shm_types::{BackendCode, FaultCode, Joints, LinkSample, LinkState};

use crate::backend::{Backend, BackendFault, BackendStartError, Measured};
use crate::clock::{StateArrival, StateStream, StateWindow};
use mimic_config::DaemonConfig;

/// Most datagrams taken from the socket in one cycle.
pub const MAX_DRAIN: usize = 32;
/// How often a [`Hello`] is repeated while no [`Welcome`] came.
pub const HELLO_RETRY: Duration = Duration::from_millis(100);
/// Status bits that stop the arm: any of them faults the daemon.
pub const STOP_BITS: u32 =
    STATUS_PROTECTIVE_STOP | STATUS_WATCHDOG | STATUS_SETPOINT_REJECTED | STATUS_ESTOP;
/// Poll interval while waiting for the arm (start and reset only).
const WAIT_POLL: Duration = Duration::from_micros(100);
/// Receive buffer: one byte more than the longest packet, so that an
/// oversized datagram is seen as such instead of silently truncated.
const RECV_LEN: usize = MAX_PACKET + 1;

/// How the driver reaches the arm and how much it tolerates.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct UdpSettings {
    /// The arm controller's address, `HOST:PORT`.
    pub robot: String,
    /// Local address to bind; `None`: any address of the robot's family, any
    /// free port.
    pub bind: Option<String>,
    /// The control period, which the arm must use too.
    pub period: Duration,
    /// Consecutive cycles without a fresh state that fault the daemon.
    pub max_lost: u32,
    /// Longest wait at start for the [`Welcome`] and the first state.
    pub handshake_timeout: Duration,
    /// Longest a reset waits: for a new session if the link was lost, then
    /// for the arm to leave its protective stop.
    pub reset_timeout: Duration,
}

impl UdpSettings {
    /// The settings of `config` (its `[udp]` section and its rate). A missing
    /// robot address becomes an empty one, which [`Backend::start`] refuses.
    pub fn from_config(config: &DaemonConfig) -> Self {
        UdpSettings {
            robot: config.udp.robot.clone().unwrap_or_default(),
            bind: config.udp.bind.clone(),
            period: Duration::from_secs_f64(config.period_s()),
            max_lost: config.udp.max_lost_states,
            handshake_timeout: Duration::from_millis(config.udp.handshake_timeout_ms),
            reset_timeout: Duration::from_millis(config.udp.reset_timeout_ms),
        }
    }

    /// The period in whole microseconds, as the protocol carries it.
    pub fn period_us(&self) -> u32 {
        u32::try_from(self.period.as_micros()).unwrap_or(u32::MAX)
    }
}

/// Why a handshake failed (start-up and reset path; may carry a message).
#[derive(Debug, Clone, PartialEq, Eq)]
enum HandshakeError {
    /// Nothing came back.
    NoAnswer,
    /// A [`Welcome`] came, but no state of the session.
    NoState { session: u32 },
    /// The arm runs at another period than the daemon.
    Period { arm_us: u32, daemon_us: u32 },
    /// The socket failed.
    Socket(ErrorKind),
}

/// What one datagram turned out to be.
enum Incoming {
    /// Nothing (more) to read.
    Empty,
    /// Dropped and counted.
    Dropped,
    /// A well-formed packet from the arm's address.
    Packet(Packet),
}

/// The UDP hardware driver. See the module documentation.
pub struct UdpBackend {
    settings: UdpSettings,
    socket: Option<UdpSocket>,
    robot: Option<SocketAddr>,
    /// The current session (0 before the first handshake).
    session: u32,
    /// A session is open: a [`Welcome`] came and no [`Bye`] since.
    session_open: bool,
    /// Fresh states arrive (fewer than `max_lost` late cycles in a row).
    link_up: bool,
    filter: SequenceFilter,
    /// Sequence of the last accepted state: what setpoints echo.
    echo: u32,
    /// The controller's packet counter.
    tx_sequence: u32,
    measured: Measured,
    arm_status: u32,
    arm_fault: u32,
    arm_missed: u32,
    /// `sequence - last_echo` of the last accepted state.
    echo_lag: u32,
    consecutive_late: u32,
    /// Latched until `clear_fault`.
    fault: Option<BackendFault>,
    stats: LinkStats,
    /// Datagrams the socket refused to send (buffer full, network down).
    send_errors: u64,
    /// Receive calls that failed with an error other than "nothing there".
    recv_errors: u64,
    /// Largest number of states drained in one cycle.
    max_drained: usize,
    /// A fresh state was taken in outside `read` (by the arm clock's wait or
    /// the handshake) and not yet counted by `read`.
    pending_fresh: bool,
}

impl core::fmt::Debug for UdpBackend {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("UdpBackend")
            .field("robot", &self.robot)
            .field("session", &self.session)
            .field("session_open", &self.session_open)
            .field("link_up", &self.link_up)
            .field("arm_status", &self.arm_status)
            .field("fault", &self.fault)
            .field("stats", &self.stats)
            .finish_non_exhaustive()
    }
}

/// A session id for the next [`Hello`]: nonzero, different per process and
/// per handshake.
fn session_seed() -> u32 {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.subsec_nanos() ^ (d.as_secs() as u32));
    (nanos ^ std::process::id().rotate_left(16)) | 1
}

fn link_lost() -> BackendFault {
    BackendFault {
        code: FaultCode::LinkLost,
        joint: None,
    }
}

fn arm_stopped() -> BackendFault {
    BackendFault {
        code: FaultCode::Backend,
        joint: None,
    }
}

impl UdpBackend {
    /// A driver for the arm at `settings.robot`; nothing is opened before
    /// [`Backend::start`].
    pub fn new(settings: UdpSettings) -> Self {
        UdpBackend {
            settings,
            socket: None,
            robot: None,
            session: 0,
            session_open: false,
            link_up: false,
            filter: SequenceFilter::new(0),
            echo: 0,
            tx_sequence: 0,
            measured: Measured::default(),
            arm_status: 0,
            arm_fault: 0,
            arm_missed: 0,
            echo_lag: 0,
            consecutive_late: 0,
            fault: None,
            stats: LinkStats::default(),
            send_errors: 0,
            recv_errors: 0,
            max_drained: 0,
            pending_fresh: false,
        }
    }

    /// What the link has counted since start.
    pub fn link_stats(&self) -> LinkStats {
        self.stats
    }

    /// The session in use (0 before start).
    pub fn session(&self) -> u32 {
        self.session
    }

    /// The arm's address, once resolved by [`Backend::start`].
    pub fn robot_addr(&self) -> Option<SocketAddr> {
        self.robot
    }

    /// The local address of the socket, once bound.
    pub fn local_addr(&self) -> Option<SocketAddr> {
        self.socket.as_ref().and_then(|s| s.local_addr().ok())
    }

    /// The `STATUS_*` bits of the last accepted state.
    pub fn arm_status(&self) -> u32 {
        self.arm_status
    }

    /// The [`ArmFault`] code of the last accepted state.
    pub fn arm_fault(&self) -> u32 {
        self.arm_fault
    }

    /// States the arm had sent after the one our last setpoint it received
    /// answered (`sequence - last_echo` of the last accepted state): the
    /// round trip, in arm periods.
    pub fn echo_lag(&self) -> u32 {
        self.echo_lag
    }

    /// States in a row the arm saw unanswered, as it last reported.
    pub fn arm_missed_replies(&self) -> u32 {
        self.arm_missed
    }

    /// Whether fresh states arrive (fewer than `max_lost` late cycles in a row).
    pub fn link_up(&self) -> bool {
        self.link_up
    }

    fn next_sequence(&mut self) -> u32 {
        self.tx_sequence = self.tx_sequence.wrapping_add(1);
        self.tx_sequence
    }

    /// Encodes and sends one packet to the arm; a failure is counted (the
    /// missing states that follow are what faults the daemon).
    fn send(&mut self, packet: &Packet) {
        let (Some(socket), Some(robot)) = (self.socket.as_ref(), self.robot) else {
            return;
        };
        let mut buf = [0u8; MAX_PACKET];
        let len = udp::encode(packet, &mut buf);
        if socket.send_to(&buf[..len], robot).is_err() {
            self.send_errors += 1;
        }
    }

    fn send_setpoint(&mut self, joints: &Joints, flags: u32) {
        let packet = Packet::Setpoint(Setpoint {
            session: self.session,
            sequence: self.next_sequence(),
            echo: self.echo,
            joints: *joints,
            flags,
        });
        self.send(&packet);
    }

    /// Takes one datagram off the socket, drops and counts what is not a
    /// well-formed packet from the arm.
    fn receive(&mut self, buf: &mut [u8; RECV_LEN]) -> Incoming {
        let Some(socket) = self.socket.as_ref() else {
            return Incoming::Empty;
        };
        let (len, from) = loop {
            match socket.recv_from(buf) {
                Ok(got) => break got,
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                Err(e) if e.kind() == ErrorKind::WouldBlock => return Incoming::Empty,
                Err(_) => {
                    // E.g. an ICMP error reported on the socket: nothing to
                    // act on; the missing states will tell.
                    self.recv_errors += 1;
                    return Incoming::Empty;
                }
            }
        };
        if Some(from) != self.robot {
            self.stats.rejected += 1;
            return Incoming::Dropped;
        }
        match udp::decode(&buf[..len]) {
            Ok(packet) => Incoming::Packet(packet),
            Err(_) => {
                self.stats.count_corrupt();
                Incoming::Dropped
            }
        }
    }

    /// Acts on a packet outside the handshake; true if it was a fresh state.
    fn on_packet(&mut self, packet: Packet) -> bool {
        match packet {
            Packet::State(state) => self.on_state(&state),
            Packet::Bye(bye) if self.session_open && bye.session == self.session => {
                self.session_open = false;
                self.link_up = false;
                false
            }
            // Welcome outside a handshake, a Bye of another session, or a
            // packet only a controller sends.
            Packet::Welcome(_) | Packet::Bye(_) | Packet::Hello(_) | Packet::Setpoint(_) => {
                self.stats.rejected += 1;
                false
            }
        }
    }

    fn on_state(&mut self, state: &ArmState) -> bool {
        if !self.session_open {
            self.stats.rejected += 1;
            return false;
        }
        let verdict = self.filter.check(state.session, state.sequence);
        self.stats.count_verdict(verdict);
        if !matches!(verdict, Verdict::Accept { .. }) {
            return false;
        }
        self.echo = state.sequence;
        self.measured = Measured {
            joints: state.joints,
            velocity: state.velocity,
        };
        self.arm_status = state.status;
        self.arm_fault = state.fault;
        self.arm_missed = state.missed_replies;
        self.echo_lag = state.sequence.wrapping_sub(state.last_echo);
        true
    }

    /// Drains up to [`MAX_DRAIN`] datagrams; true if a fresh state came.
    fn drain(&mut self) -> bool {
        let mut buf = [0u8; RECV_LEN];
        let mut fresh = 0usize;
        for _ in 0..MAX_DRAIN {
            match self.receive(&mut buf) {
                Incoming::Empty => break,
                Incoming::Dropped => {}
                Incoming::Packet(packet) => fresh += usize::from(self.on_packet(packet)),
            }
        }
        self.max_drained = self.max_drained.max(fresh);
        fresh > 0
    }

    /// Drains the socket and updates the link's health; latches a fault when
    /// the link is lost or the arm stopped.
    fn poll_link(&mut self) {
        let was_open = self.session_open;
        // Not `||`: the socket is drained in any case.
        let fresh = self.drain() | core::mem::take(&mut self.pending_fresh);
        if was_open && !self.session_open {
            // The arm said Bye.
            self.latch(link_lost());
        }
        if fresh {
            self.consecutive_late = 0;
            // A link that comes back within the session is up again; the
            // fault it caused stays latched until reset.
            self.link_up = true;
        } else if self.link_up {
            self.stats.late += 1;
            self.consecutive_late += 1;
            if self.consecutive_late >= self.settings.max_lost {
                self.link_up = false;
                self.latch(link_lost());
            }
        }
        if self.arm_status & STOP_BITS != 0 {
            self.latch(arm_stopped());
        }
    }

    fn latch(&mut self, fault: BackendFault) {
        if self.fault.is_none() {
            self.fault = Some(fault);
        }
    }

    /// Opens a new session: [`Hello`] (repeated every [`HELLO_RETRY`]) until
    /// the [`Welcome`] and the session's first state, or `deadline`.
    fn handshake(&mut self, deadline: Instant) -> Result<(), HandshakeError> {
        let session = match session_seed() {
            s if s == self.session => s.wrapping_add(2) | 1,
            s => s,
        };
        let period_us = self.settings.period_us();
        self.session_open = false;
        self.link_up = false;
        let mut welcomed = false;
        let mut next_hello = Instant::now();
        let mut buf = [0u8; RECV_LEN];
        loop {
            let now = Instant::now();
            if !welcomed && now >= next_hello {
                let hello = Packet::Hello(Hello {
                    session,
                    sequence: self.next_sequence(),
                    period_us,
                });
                self.send(&hello);
                next_hello = now + HELLO_RETRY;
            }
            match self.receive(&mut buf) {
                Incoming::Packet(Packet::Welcome(w)) if w.session == session => {
                    if !welcomed {
                        self.welcome(&w)?;
                        welcomed = true;
                    }
                    // A repeated Welcome answers a repeated Hello: ignore it.
                }
                Incoming::Packet(packet) => {
                    if welcomed && self.on_packet(packet) {
                        self.link_up = true;
                        self.consecutive_late = 0;
                        // The first cycle answers this state.
                        self.pending_fresh = true;
                        return Ok(());
                    }
                    if !welcomed {
                        // An old session's leftovers.
                        self.stats.rejected += 1;
                    }
                }
                Incoming::Dropped => {}
                Incoming::Empty => {
                    if Instant::now() >= deadline {
                        return Err(if welcomed {
                            HandshakeError::NoState { session }
                        } else {
                            HandshakeError::NoAnswer
                        });
                    }
                    std::thread::sleep(WAIT_POLL);
                }
            }
        }
    }

    fn welcome(&mut self, w: &Welcome) -> Result<(), HandshakeError> {
        let daemon_us = self.settings.period_us();
        if w.period_us != daemon_us {
            // Close the session we will not use.
            let bye = Packet::Bye(Bye {
                session: w.session,
                sequence: self.next_sequence(),
                reason: ByeReason::Normal.code(),
            });
            self.send(&bye);
            return Err(HandshakeError::Period {
                arm_us: w.period_us,
                daemon_us,
            });
        }
        self.session = w.session;
        self.session_open = true;
        self.filter = SequenceFilter::new(w.session);
        self.measured = Measured {
            joints: w.joints,
            velocity: [0.0; 6],
        };
        self.arm_status = 0;
        self.arm_fault = 0;
        if w.max_missed < self.settings.max_lost {
            tracing::info!(
                arm_max_missed = w.max_missed,
                max_lost = self.settings.max_lost,
                "the arm's watchdog trips before the daemon's: a lost link shows first as a protective stop"
            );
        }
        Ok(())
    }

    /// Asks the arm to leave its protective stop: [`FLAG_RESET`] setpoints at
    /// the measured joints, one per fresh state, until a state without stop
    /// bits or `deadline`.
    fn reset_arm(&mut self, deadline: Instant) -> Result<(), BackendFault> {
        loop {
            let fresh = self.drain();
            if fresh {
                if self.arm_status & STOP_BITS == 0 {
                    self.consecutive_late = 0;
                    self.link_up = true;
                    return Ok(());
                }
                let q = self.measured.joints;
                self.send_setpoint(&q, FLAG_RESET);
            }
            if !self.session_open || Instant::now() >= deadline {
                return Err(if self.session_open {
                    arm_stopped()
                } else {
                    link_lost()
                });
            }
            std::thread::sleep(WAIT_POLL);
        }
    }

    fn describe(&self, e: &HandshakeError, timeout: Duration) -> String {
        let robot = &self.settings.robot;
        match e {
            HandshakeError::NoAnswer => format!(
                "no arm answered at {robot} within {timeout:?}: is mimic-hw-emulator or the controller running?"
            ),
            HandshakeError::NoState { session } => format!(
                "the arm at {robot} opened session {session} but sent no state within {timeout:?}"
            ),
            HandshakeError::Period { arm_us, daemon_us } => format!(
                "the arm at {robot} runs at a {arm_us} us period, the daemon at {daemon_us} us: set rate_hz to the arm's rate"
            ),
            HandshakeError::Socket(kind) => format!("socket error towards {robot}: {kind}"),
        }
    }

    fn open_socket(&mut self) -> Result<(), HandshakeError> {
        let robot = self
            .settings
            .robot
            .to_socket_addrs()
            .map_err(|e| HandshakeError::Socket(e.kind()))?
            .next()
            .ok_or(HandshakeError::Socket(ErrorKind::NotFound))?;
        let bind = match &self.settings.bind {
            Some(b) => b.clone(),
            None if robot.is_ipv4() => "0.0.0.0:0".to_owned(),
            None => "[::]:0".to_owned(),
        };
        let socket = UdpSocket::bind(&bind).map_err(|e| HandshakeError::Socket(e.kind()))?;
        socket
            .set_nonblocking(true)
            .map_err(|e| HandshakeError::Socket(e.kind()))?;
        self.socket = Some(socket);
        self.robot = Some(robot);
        Ok(())
    }

    /// Logs the link's counters (once, when the daemon stops).
    fn log_stats(&self) {
        let s = &self.stats;
        tracing::info!(
            robot = %self.settings.robot,
            session = self.session,
            received = s.received,
            lost = s.lost,
            late = s.late,
            duplicated = s.duplicated,
            out_of_order = s.out_of_order,
            corrupt = s.corrupt,
            rejected = s.rejected,
            send_errors = self.send_errors,
            recv_errors = self.recv_errors,
            max_states_per_cycle = self.max_drained,
            "udp link statistics"
        );
    }
}

/// Blocks until `fd` is readable or `until`; false on timeout or error.
fn wait_readable(fd: std::os::fd::RawFd, until: Instant) -> bool {
    let left = until.saturating_duration_since(Instant::now());
    let timeout = libc::timespec {
        tv_sec: libc::time_t::try_from(left.as_secs()).unwrap_or(libc::time_t::MAX),
        tv_nsec: left.subsec_nanos() as libc::c_long,
    };
    let mut pfd = libc::pollfd {
        fd,
        events: libc::POLLIN,
        revents: 0,
    };
    // SAFETY: one valid pollfd and a valid timespec, both on this stack
    // frame; no signal mask is passed.
    let rc = unsafe { libc::ppoll(&mut pfd, 1, &timeout, core::ptr::null()) };
    rc > 0
}

impl StateStream for UdpBackend {
    /// Takes datagrams in (as `read` does: untrusted ones are dropped and
    /// counted) until one is a fresh state of the session, or the deadline.
    /// Sleeps in `ppoll` on the socket, polls it without sleeping inside the
    /// window's spin interval. An arm `Bye` taken in here faults as in `read`.
    fn wait_for_state(&mut self, window: StateWindow) -> StateArrival {
        use std::os::fd::AsRawFd;
        let Some(fd) = self.socket.as_ref().map(AsRawFd::as_raw_fd) else {
            let left = window.deadline.saturating_duration_since(Instant::now());
            std::thread::sleep(left);
            return StateArrival::TimedOut;
        };
        let was_open = self.session_open;
        let mut buf = [0u8; RECV_LEN];
        let mut waited = false;
        let arrival = loop {
            match self.receive(&mut buf) {
                Incoming::Packet(packet) => {
                    if self.on_packet(packet) {
                        self.pending_fresh = true;
                        break if waited {
                            StateArrival::Arrived
                        } else {
                            StateArrival::Queued
                        };
                    }
                    continue;
                }
                Incoming::Dropped => continue,
                Incoming::Empty => {}
            }
            waited = true;
            let now = Instant::now();
            if now >= window.deadline {
                break StateArrival::TimedOut;
            }
            if now >= window.spin_from && now < window.spin_until {
                std::hint::spin_loop();
            } else {
                let until = if now < window.spin_from {
                    window.spin_from
                } else {
                    window.deadline
                };
                // Readable or not, the loop looks again.
                let _ = wait_readable(fd, until);
            }
        };
        if was_open && !self.session_open {
            // The arm said Bye.
            self.latch(link_lost());
        }
        arrival
    }
}

impl Backend for UdpBackend {
    fn kind(&self) -> BackendCode {
        BackendCode::Udp
    }

    fn start(&mut self) -> Result<Measured, BackendStartError> {
        let failed = |reason: String| BackendStartError::Failed {
            backend: "udp",
            reason,
        };
        if self.settings.robot.is_empty() {
            return Err(failed(
                "no robot address: pass --robot HOST:PORT or set [udp] robot".to_owned(),
            ));
        }
        self.open_socket().map_err(|e| match e {
            HandshakeError::Socket(kind) => failed(format!(
                "cannot open a UDP socket towards {} (bind {}): {kind}",
                self.settings.robot,
                self.settings.bind.as_deref().unwrap_or("any")
            )),
            other => failed(self.describe(&other, self.settings.handshake_timeout)),
        })?;
        let timeout = self.settings.handshake_timeout;
        self.handshake(Instant::now() + timeout)
            .map_err(|e| failed(self.describe(&e, timeout)))?;
        tracing::info!(
            robot = %self.settings.robot,
            local = ?self.local_addr(),
            session = self.session,
            period_us = self.settings.period_us(),
            max_lost = self.settings.max_lost,
            "udp link up"
        );
        Ok(self.measured)
    }

    fn read(&mut self) -> Result<Measured, BackendFault> {
        self.poll_link();
        match self.fault {
            Some(fault) => Err(fault),
            None => Ok(self.measured),
        }
    }

    fn write(&mut self, setpoint: &Joints, _dt: f64) -> Result<(), BackendFault> {
        if self.session_open {
            // While faulted the setpoints still answer the states (the arm's
            // watchdog stays fed) but command no motion.
            let flags = if self.fault.is_none() { FLAG_MOTION } else { 0 };
            self.send_setpoint(setpoint, flags);
        }
        match self.fault {
            Some(fault) => Err(fault),
            None => Ok(()),
        }
    }

    fn clear_fault(&mut self) -> Result<(), BackendFault> {
        if self.socket.is_none() {
            return Err(link_lost());
        }
        let deadline = Instant::now() + self.settings.reset_timeout;
        let _ = self.drain();
        if !self.session_open || !self.link_up {
            if self.session_open {
                let bye = Packet::Bye(Bye {
                    session: self.session,
                    sequence: self.next_sequence(),
                    reason: ByeReason::Timeout.code(),
                });
                self.send(&bye);
            }
            if let Err(e) = self.handshake(deadline) {
                tracing::warn!("reset: {}", self.describe(&e, self.settings.reset_timeout));
                return Err(link_lost());
            }
            tracing::info!(session = self.session, "udp link re-established");
        }
        if self.arm_status & STOP_BITS != 0 {
            let fault = ArmFault::from_code(self.arm_fault).map_or("unknown", ArmFault::name);
            if let Err(e) = self.reset_arm(deadline) {
                tracing::warn!(
                    status = self.arm_status,
                    fault,
                    "reset: the arm did not leave its protective stop within {:?}",
                    self.settings.reset_timeout
                );
                return Err(e);
            }
            tracing::info!(fault, "the arm left its protective stop");
        }
        self.fault = None;
        self.consecutive_late = 0;
        Ok(())
    }

    fn stop(&mut self) {
        if self.session_open {
            let bye = Packet::Bye(Bye {
                session: self.session,
                sequence: self.next_sequence(),
                reason: ByeReason::Shutdown.code(),
            });
            self.send(&bye);
            self.session_open = false;
        }
        self.log_stats();
    }

    fn link(&self) -> Option<LinkSample> {
        let state = if self.link_up && self.session_open {
            LinkState::Up
        } else {
            LinkState::Down
        };
        Some(LinkSample {
            send_errors: self.send_errors,
            state: state.code(),
            session: self.session,
            arm_status: self.arm_status,
            arm_fault: self.arm_fault,
            arm_missed_replies: self.arm_missed,
            echo_lag: self.echo_lag,
            ..LinkSample::from_stats(&self.stats)
        })
    }
}

//! The cyclic UDP protocol between `mimicd`'s hardware driver and an arm
//! controller (or `mimic-hw-emulator`), version [`VERSION`]. `PROTOCOL.md` at
//! the repository root describes it for implementers in other languages.
//!
//! Every datagram is one fixed-size, little-endian packet: a 16-byte header
//! (magic, version, kind, session, sequence), the fields of its kind, and a
//! CRC-32 (IEEE) of all bytes before it. The arm sends an [`ArmState`] every
//! cycle; the controller answers each with a [`Setpoint`] whose `echo` is that
//! state's sequence (like KUKA RSI's IPOC). [`Hello`] / [`Welcome`] open a
//! session and [`Bye`] closes it.
//!
//! [`encode`] and [`decode`] neither allocate nor panic; [`decode`] rejects
//! anything malformed with a [`DecodeError`]. [`SequenceFilter`] drops
//! duplicated, stale and out-of-order packets; [`LinkStats`] counts what was
//! dropped.
//!
//! ```
//! use mimic_shm_types::udp::{decode, encode, Packet, Setpoint, FLAG_MOTION, MAX_PACKET};
//!
//! let sp = Packet::Setpoint(Setpoint {
//!     session: 7,
//!     sequence: 42,
//!     echo: 41,
//!     joints: [0.0, 0.9, 1.5, 0.0, 0.7, 0.0],
//!     flags: FLAG_MOTION,
//! });
//! let mut buf = [0u8; MAX_PACKET];
//! let len = encode(&sp, &mut buf);
//! assert_eq!(decode(&buf[..len]), Ok(sp));
//! // One flipped bit and the packet is refused.
//! buf[30] ^= 0x10;
//! assert!(decode(&buf[..len]).is_err());
//! ```

use core::fmt;

/// Magic number at the start of every packet: `MIMU` when read as a hex
/// number; on the wire (little-endian) the bytes are `55 4D 49 4D`.
pub const MAGIC: u32 = 0x4D49_4D55; // "MIMU"
/// Version of this protocol. Bumped on any change of layout or meaning.
pub const VERSION: u16 = 1;
pub use crate::{Joints, NUM_JOINTS};
/// Length of the common header, bytes.
pub const HEADER_LEN: usize = 16;
/// Length of the trailing CRC-32, bytes.
pub const CRC_LEN: usize = 4;
/// Length of a [`Hello`] packet, bytes.
pub const HELLO_LEN: usize = 24;
/// Length of a [`Welcome`] packet, bytes.
pub const WELCOME_LEN: usize = 76;
/// Length of an [`ArmState`] packet, bytes.
pub const STATE_LEN: usize = 140;
/// Length of a [`Setpoint`] packet, bytes.
pub const SETPOINT_LEN: usize = 76;
/// Length of a [`Bye`] packet, bytes.
pub const BYE_LEN: usize = 24;
/// Length of the longest packet (an [`ArmState`]), bytes: the size of the
/// buffer [`encode`] writes into.
pub const MAX_PACKET: usize = STATE_LEN;
/// Length of the shortest packet, bytes.
pub const MIN_PACKET: usize = HELLO_LEN;

/// [`ArmState::status`] bit: drives enabled, following setpoints.
pub const STATUS_ENABLED: u32 = 1;
/// [`ArmState::status`] bit: protective stop; the arm holds on its brakes and
/// ignores motion until a [`FLAG_RESET`] setpoint clears it.
pub const STATUS_PROTECTIVE_STOP: u32 = 2;
/// [`ArmState::status`] bit: the arm's watchdog tripped (too many states in a
/// row without a matching reply).
pub const STATUS_WATCHDOG: u32 = 4;
/// [`ArmState::status`] bit: a setpoint was rejected (jump or joint limit).
pub const STATUS_SETPOINT_REJECTED: u32 = 8;
/// [`ArmState::status`] bit: emergency stop pressed at the arm.
pub const STATUS_ESTOP: u32 = 16;
/// Every status bit this version defines.
pub const STATUS_KNOWN: u32 = STATUS_ENABLED
    | STATUS_PROTECTIVE_STOP
    | STATUS_WATCHDOG
    | STATUS_SETPOINT_REJECTED
    | STATUS_ESTOP;

/// [`Setpoint::flags`] bit: the setpoint commands motion. Without it the
/// setpoint only answers the state (keeps the watchdog fed) and the arm holds
/// its last applied setpoint.
pub const FLAG_MOTION: u32 = 1;
/// [`Setpoint::flags`] bit: request to leave a protective stop. The arm
/// accepts it only at rest and when the setpoint equals its measured joints
/// within [`RESET_TOLERANCE_RAD`].
pub const FLAG_RESET: u32 = 2;
/// Every setpoint flag this version defines; an arm refuses a setpoint with
/// any other bit set.
pub const FLAG_KNOWN: u32 = FLAG_MOTION | FLAG_RESET;
/// How close a [`FLAG_RESET`] setpoint must be to the measured joints, radians.
pub const RESET_TOLERANCE_RAD: f64 = 1e-6;

/// Kind code of a packet (header bytes 6..8).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u16)]
pub enum PacketKind {
    /// [`Hello`], controller → arm.
    Hello = 1,
    /// [`Welcome`], arm → controller.
    Welcome = 2,
    /// [`ArmState`], arm → controller.
    State = 3,
    /// [`Setpoint`], controller → arm.
    Setpoint = 4,
    /// [`Bye`], either way.
    Bye = 5,
}

impl PacketKind {
    /// Every kind, in code order.
    pub const ALL: [PacketKind; 5] = [
        PacketKind::Hello,
        PacketKind::Welcome,
        PacketKind::State,
        PacketKind::Setpoint,
        PacketKind::Bye,
    ];

    /// The wire code.
    pub const fn code(self) -> u16 {
        self as u16
    }

    /// The kind of a wire code, `None` for an unknown one.
    pub const fn from_code(code: u16) -> Option<PacketKind> {
        match code {
            1 => Some(PacketKind::Hello),
            2 => Some(PacketKind::Welcome),
            3 => Some(PacketKind::State),
            4 => Some(PacketKind::Setpoint),
            5 => Some(PacketKind::Bye),
            _ => None,
        }
    }

    /// The exact length of a packet of this kind, CRC included, bytes.
    pub const fn wire_len(self) -> usize {
        match self {
            PacketKind::Hello => HELLO_LEN,
            PacketKind::Welcome => WELCOME_LEN,
            PacketKind::State => STATE_LEN,
            PacketKind::Setpoint => SETPOINT_LEN,
            PacketKind::Bye => BYE_LEN,
        }
    }

    /// Lower-case name, for logs.
    pub const fn name(self) -> &'static str {
        match self {
            PacketKind::Hello => "hello",
            PacketKind::Welcome => "welcome",
            PacketKind::State => "state",
            PacketKind::Setpoint => "setpoint",
            PacketKind::Bye => "bye",
        }
    }
}

impl fmt::Display for PacketKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Arm fault code carried in [`ArmState::fault`]: why the arm is in a
/// protective stop (0 when it is not).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum ArmFault {
    /// No fault.
    None = 0,
    /// Too many states in a row went unanswered.
    Watchdog = 1,
    /// A setpoint moved a joint further than the arm accepts in one cycle.
    SetpointJump = 2,
    /// A setpoint was outside the joint ranges.
    JointLimit = 3,
    /// A joint fell too far behind its setpoint (drive trip).
    FollowingError = 4,
    /// The peer sent a packet without an open session (reported by a driver
    /// when the arm answers a setpoint with `Bye(NotInSession)`).
    NotInSession = 5,
}

impl ArmFault {
    /// The wire code.
    pub const fn code(self) -> u32 {
        self as u32
    }

    /// The fault of a wire code, `None` (the Option) for an unknown one.
    pub const fn from_code(code: u32) -> Option<ArmFault> {
        match code {
            0 => Some(ArmFault::None),
            1 => Some(ArmFault::Watchdog),
            2 => Some(ArmFault::SetpointJump),
            3 => Some(ArmFault::JointLimit),
            4 => Some(ArmFault::FollowingError),
            5 => Some(ArmFault::NotInSession),
            _ => None,
        }
    }

    /// Lower-case name, for logs.
    pub const fn name(self) -> &'static str {
        match self {
            ArmFault::None => "none",
            ArmFault::Watchdog => "watchdog",
            ArmFault::SetpointJump => "setpoint_jump",
            ArmFault::JointLimit => "joint_limit",
            ArmFault::FollowingError => "following_error",
            ArmFault::NotInSession => "not_in_session",
        }
    }
}

impl fmt::Display for ArmFault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Reason code carried in [`Bye::reason`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum ByeReason {
    /// The peer asked to end the session.
    Normal = 0,
    /// The sender is shutting down.
    Shutdown = 1,
    /// The arm received a packet that needs a session, with none open (or an
    /// unknown one): say [`Hello`] first.
    NotInSession = 2,
    /// A newer session (another [`Hello`]) replaced this one.
    Replaced = 3,
    /// The sender gave up on a silent peer.
    Timeout = 4,
}

impl ByeReason {
    /// The wire code.
    pub const fn code(self) -> u32 {
        self as u32
    }

    /// The reason of a wire code, `None` for an unknown one.
    pub const fn from_code(code: u32) -> Option<ByeReason> {
        match code {
            0 => Some(ByeReason::Normal),
            1 => Some(ByeReason::Shutdown),
            2 => Some(ByeReason::NotInSession),
            3 => Some(ByeReason::Replaced),
            4 => Some(ByeReason::Timeout),
            _ => None,
        }
    }
}

/// Controller → arm: asks to start a session with a cycle period.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Hello {
    /// Session id chosen by the controller (nonzero by convention); every
    /// later packet of the session carries it.
    pub session: u32,
    /// The controller's packet counter.
    pub sequence: u32,
    /// Requested cycle period, microseconds (0: the arm's default). The arm
    /// answers with the period it will use.
    pub period_us: u32,
}

/// Arm → controller: session accepted.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Welcome {
    /// The session id of the [`Hello`] it answers.
    pub session: u32,
    /// The arm's packet counter.
    pub sequence: u32,
    /// The cycle period the arm will send states at, microseconds.
    pub period_us: u32,
    /// The arm's watchdog: this many states in a row without a matching
    /// reply and it enters a protective stop.
    pub max_missed: u32,
    /// Measured joints, radians.
    pub joints: Joints,
}

/// Arm → controller, every cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmState {
    /// Session id.
    pub session: u32,
    /// The arm's packet counter; a [`Setpoint`] answers it in `echo`.
    pub sequence: u32,
    /// The arm's own clock, nanoseconds since an arbitrary epoch.
    pub arm_time_ns: u64,
    /// Measured joint positions, radians.
    pub joints: Joints,
    /// Measured joint velocities, rad/s.
    pub velocity: Joints,
    /// `STATUS_*` bits.
    pub status: u32,
    /// [`ArmFault`] code (0 none).
    pub fault: u32,
    /// States in a row that got no matching reply so far.
    pub missed_replies: u32,
    /// The `echo` of the last setpoint the arm accepted.
    pub last_echo: u32,
}

/// Controller → arm: answers the state whose sequence is `echo`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Setpoint {
    /// Session id.
    pub session: u32,
    /// The controller's packet counter.
    pub sequence: u32,
    /// The sequence of the [`ArmState`] this answers.
    pub echo: u32,
    /// Commanded joint positions, radians.
    pub joints: Joints,
    /// `FLAG_*` bits.
    pub flags: u32,
}

/// Either way: orderly end of a session.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Bye {
    /// Session id.
    pub session: u32,
    /// The sender's packet counter.
    pub sequence: u32,
    /// [`ByeReason`] code.
    pub reason: u32,
}

/// One packet of the protocol.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Packet {
    /// Session request.
    Hello(Hello),
    /// Session accepted.
    Welcome(Welcome),
    /// Cyclic arm state.
    State(ArmState),
    /// Cyclic setpoint answering a state.
    Setpoint(Setpoint),
    /// End of session.
    Bye(Bye),
}

impl Packet {
    /// The kind of this packet.
    pub fn kind(&self) -> PacketKind {
        match self {
            Packet::Hello(_) => PacketKind::Hello,
            Packet::Welcome(_) => PacketKind::Welcome,
            Packet::State(_) => PacketKind::State,
            Packet::Setpoint(_) => PacketKind::Setpoint,
            Packet::Bye(_) => PacketKind::Bye,
        }
    }

    /// The session id in the header.
    pub fn session(&self) -> u32 {
        match self {
            Packet::Hello(p) => p.session,
            Packet::Welcome(p) => p.session,
            Packet::State(p) => p.session,
            Packet::Setpoint(p) => p.session,
            Packet::Bye(p) => p.session,
        }
    }

    /// The sequence number in the header.
    pub fn sequence(&self) -> u32 {
        match self {
            Packet::Hello(p) => p.sequence,
            Packet::Welcome(p) => p.sequence,
            Packet::State(p) => p.sequence,
            Packet::Setpoint(p) => p.sequence,
            Packet::Bye(p) => p.sequence,
        }
    }
}

/// Why [`decode`] refused a datagram.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DecodeError {
    /// Shorter than the shortest packet ([`MIN_PACKET`]).
    TooShort,
    /// Longer than the longest packet ([`MAX_PACKET`]).
    TooLong,
    /// The first four bytes are not [`MAGIC`]: not this protocol.
    BadMagic,
    /// Another protocol version.
    BadVersion {
        /// The version in the header.
        got: u16,
    },
    /// A kind code this version does not define.
    UnknownKind {
        /// The kind code in the header.
        kind: u16,
    },
    /// The datagram's length is not the length of its kind.
    WrongLength {
        /// The kind in the header.
        kind: PacketKind,
        /// The datagram's length, bytes.
        len: usize,
    },
    /// The CRC-32 does not match: damaged in transit.
    BadCrc,
    /// A floating-point field is NaN or infinite.
    NonFinite {
        /// Which field, e.g. `"state.velocity"`.
        field: &'static str,
    },
}

impl fmt::Display for DecodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DecodeError::TooShort => write!(f, "packet shorter than {MIN_PACKET} bytes"),
            DecodeError::TooLong => write!(f, "packet longer than {MAX_PACKET} bytes"),
            DecodeError::BadMagic => f.write_str("bad magic number"),
            DecodeError::BadVersion { got } => {
                write!(f, "protocol version {got}, expected {VERSION}")
            }
            DecodeError::UnknownKind { kind } => write!(f, "unknown packet kind {kind}"),
            DecodeError::WrongLength { kind, len } => write!(
                f,
                "{kind} packet of {len} bytes, expected {}",
                kind.wire_len()
            ),
            DecodeError::BadCrc => f.write_str("CRC mismatch"),
            DecodeError::NonFinite { field } => write!(f, "{field} is not finite"),
        }
    }
}

impl std::error::Error for DecodeError {}

// Byte offsets of the fields (see PROTOCOL.md).
const OFF_MAGIC: usize = 0;
const OFF_VERSION: usize = 4;
const OFF_KIND: usize = 6;
const OFF_SESSION: usize = 8;
const OFF_SEQUENCE: usize = 12;
const OFF_BODY: usize = HEADER_LEN;
const JOINTS_LEN: usize = 8 * NUM_JOINTS;

fn put_u16(buf: &mut [u8; MAX_PACKET], at: usize, v: u16) {
    buf[at..at + 2].copy_from_slice(&v.to_le_bytes());
}

fn put_u32(buf: &mut [u8; MAX_PACKET], at: usize, v: u32) {
    buf[at..at + 4].copy_from_slice(&v.to_le_bytes());
}

fn put_u64(buf: &mut [u8; MAX_PACKET], at: usize, v: u64) {
    buf[at..at + 8].copy_from_slice(&v.to_le_bytes());
}

fn put_joints(buf: &mut [u8; MAX_PACKET], at: usize, q: &Joints) {
    for (i, v) in q.iter().enumerate() {
        put_u64(buf, at + 8 * i, v.to_bits());
    }
}

fn get_u16(buf: &[u8; MAX_PACKET], at: usize) -> u16 {
    let mut b = [0u8; 2];
    b.copy_from_slice(&buf[at..at + 2]);
    u16::from_le_bytes(b)
}

fn get_u32(buf: &[u8; MAX_PACKET], at: usize) -> u32 {
    let mut b = [0u8; 4];
    b.copy_from_slice(&buf[at..at + 4]);
    u32::from_le_bytes(b)
}

fn get_u64(buf: &[u8; MAX_PACKET], at: usize) -> u64 {
    let mut b = [0u8; 8];
    b.copy_from_slice(&buf[at..at + 8]);
    u64::from_le_bytes(b)
}

fn get_joints(
    buf: &[u8; MAX_PACKET],
    at: usize,
    field: &'static str,
) -> Result<Joints, DecodeError> {
    let mut q = [0.0; NUM_JOINTS];
    for (i, v) in q.iter_mut().enumerate() {
        *v = f64::from_bits(get_u64(buf, at + 8 * i));
        if !v.is_finite() {
            return Err(DecodeError::NonFinite { field });
        }
    }
    Ok(q)
}

fn put_header(buf: &mut [u8; MAX_PACKET], kind: PacketKind, session: u32, sequence: u32) {
    put_u32(buf, OFF_MAGIC, MAGIC);
    put_u16(buf, OFF_VERSION, VERSION);
    put_u16(buf, OFF_KIND, kind.code());
    put_u32(buf, OFF_SESSION, session);
    put_u32(buf, OFF_SEQUENCE, sequence);
}

/// CRC-32 (IEEE 802.3, as in zlib and Ethernet) of `bytes`.
pub fn crc32(bytes: &[u8]) -> u32 {
    crc32fast::hash(bytes)
}

/// Writes `packet` into `buf` and returns its length ([`PacketKind::wire_len`]);
/// the packet is `&buf[..len]`. Bytes beyond it are left as they were.
/// Never allocates. Non-finite values are written as they are; [`decode`]
/// refuses them.
pub fn encode(packet: &Packet, buf: &mut [u8; MAX_PACKET]) -> usize {
    let kind = packet.kind();
    put_header(buf, kind, packet.session(), packet.sequence());
    match packet {
        Packet::Hello(p) => {
            put_u32(buf, OFF_BODY, p.period_us);
        }
        Packet::Welcome(p) => {
            put_u32(buf, OFF_BODY, p.period_us);
            put_u32(buf, OFF_BODY + 4, p.max_missed);
            put_joints(buf, OFF_BODY + 8, &p.joints);
        }
        Packet::State(p) => {
            put_u64(buf, OFF_BODY, p.arm_time_ns);
            put_joints(buf, OFF_BODY + 8, &p.joints);
            put_joints(buf, OFF_BODY + 8 + JOINTS_LEN, &p.velocity);
            let at = OFF_BODY + 8 + 2 * JOINTS_LEN;
            put_u32(buf, at, p.status);
            put_u32(buf, at + 4, p.fault);
            put_u32(buf, at + 8, p.missed_replies);
            put_u32(buf, at + 12, p.last_echo);
        }
        Packet::Setpoint(p) => {
            put_u32(buf, OFF_BODY, p.echo);
            put_u32(buf, OFF_BODY + 4, p.flags);
            put_joints(buf, OFF_BODY + 8, &p.joints);
        }
        Packet::Bye(p) => {
            put_u32(buf, OFF_BODY, p.reason);
        }
    }
    let len = kind.wire_len();
    let crc = crc32(&buf[..len - CRC_LEN]);
    put_u32(buf, len - CRC_LEN, crc);
    len
}

/// Parses one datagram. Never panics and never allocates; checks, in order:
/// length bounds, magic, CRC, version, kind, the kind's exact length, and
/// that every `f64` is finite. Packets have no reserved bytes: whatever it
/// accepts, [`encode`] writes back byte for byte.
pub fn decode(bytes: &[u8]) -> Result<Packet, DecodeError> {
    let len = bytes.len();
    if len < MIN_PACKET {
        return Err(DecodeError::TooShort);
    }
    if len > MAX_PACKET {
        return Err(DecodeError::TooLong);
    }
    let mut buf = [0u8; MAX_PACKET];
    buf[..len].copy_from_slice(bytes);
    if get_u32(&buf, OFF_MAGIC) != MAGIC {
        return Err(DecodeError::BadMagic);
    }
    if crc32(&buf[..len - CRC_LEN]) != get_u32(&buf, len - CRC_LEN) {
        return Err(DecodeError::BadCrc);
    }
    let version = get_u16(&buf, OFF_VERSION);
    if version != VERSION {
        return Err(DecodeError::BadVersion { got: version });
    }
    let code = get_u16(&buf, OFF_KIND);
    let Some(kind) = PacketKind::from_code(code) else {
        return Err(DecodeError::UnknownKind { kind: code });
    };
    if len != kind.wire_len() {
        return Err(DecodeError::WrongLength { kind, len });
    }
    let session = get_u32(&buf, OFF_SESSION);
    let sequence = get_u32(&buf, OFF_SEQUENCE);
    let packet = match kind {
        PacketKind::Hello => Packet::Hello(Hello {
            session,
            sequence,
            period_us: get_u32(&buf, OFF_BODY),
        }),
        PacketKind::Welcome => Packet::Welcome(Welcome {
            session,
            sequence,
            period_us: get_u32(&buf, OFF_BODY),
            max_missed: get_u32(&buf, OFF_BODY + 4),
            joints: get_joints(&buf, OFF_BODY + 8, "welcome.joints")?,
        }),
        PacketKind::State => {
            let at = OFF_BODY + 8 + 2 * JOINTS_LEN;
            Packet::State(ArmState {
                session,
                sequence,
                arm_time_ns: get_u64(&buf, OFF_BODY),
                joints: get_joints(&buf, OFF_BODY + 8, "state.joints")?,
                velocity: get_joints(&buf, OFF_BODY + 8 + JOINTS_LEN, "state.velocity")?,
                status: get_u32(&buf, at),
                fault: get_u32(&buf, at + 4),
                missed_replies: get_u32(&buf, at + 8),
                last_echo: get_u32(&buf, at + 12),
            })
        }
        PacketKind::Setpoint => Packet::Setpoint(Setpoint {
            session,
            sequence,
            echo: get_u32(&buf, OFF_BODY),
            flags: get_u32(&buf, OFF_BODY + 4),
            joints: get_joints(&buf, OFF_BODY + 8, "setpoint.joints")?,
        }),
        PacketKind::Bye => Packet::Bye(Bye {
            session,
            sequence,
            reason: get_u32(&buf, OFF_BODY),
        }),
    };
    Ok(packet)
}

/// What [`SequenceFilter::check`] made of a packet's session and sequence.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    /// Newer than the last accepted: act on it. `lost` packets were skipped
    /// between the two (0 when it follows directly).
    Accept {
        /// Sequence numbers skipped since the last accepted packet.
        lost: u32,
    },
    /// The same sequence as the last accepted packet: drop it.
    Duplicate,
    /// Older than the last accepted packet (out of order, or replayed): drop it.
    Stale,
    /// Another session's packet: drop it.
    WrongSession,
}

/// Half the sequence space: a sequence at most this far behind the last
/// accepted one is [`Verdict::Stale`], anything else ahead is new.
const SEQUENCE_WINDOW: u32 = 1 << 31;

/// Tracks the last accepted sequence of one session and classifies every
/// arriving packet, with wrapping arithmetic: a sequence less than 2^31 ahead
/// of the last accepted one is newer, anything else is older.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SequenceFilter {
    session: u32,
    last: Option<u32>,
}

impl SequenceFilter {
    /// A filter for `session` that has accepted nothing yet (the first packet
    /// of the session is accepted whatever its sequence).
    pub fn new(session: u32) -> Self {
        Self {
            session,
            last: None,
        }
    }

    /// The session this filter accepts.
    pub fn session(&self) -> u32 {
        self.session
    }

    /// The last accepted sequence, if any.
    pub fn last(&self) -> Option<u32> {
        self.last
    }

    /// Classifies a packet and, when it is accepted, remembers its sequence.
    pub fn check(&mut self, session: u32, sequence: u32) -> Verdict {
        if session != self.session {
            return Verdict::WrongSession;
        }
        let Some(last) = self.last else {
            self.last = Some(sequence);
            return Verdict::Accept { lost: 0 };
        };
        let ahead = sequence.wrapping_sub(last);
        if ahead == 0 {
            Verdict::Duplicate
        } else if ahead < SEQUENCE_WINDOW {
            self.last = Some(sequence);
            Verdict::Accept { lost: ahead - 1 }
        } else {
            Verdict::Stale
        }
    }
}

/// Counters of a link, for status displays. Which side counts `late` is up to
/// the receiver (e.g. a setpoint that echoes a state too old to matter).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LinkStats {
    /// Packets accepted.
    pub received: u64,
    /// Packets lost: gaps between accepted sequences.
    pub lost: u64,
    /// Packets that arrived too late to be used.
    pub late: u64,
    /// Duplicates of the last accepted packet.
    pub duplicated: u64,
    /// Packets older than the last accepted one.
    pub out_of_order: u64,
    /// Datagrams [`decode`] refused.
    pub corrupt: u64,
    /// Well-formed packets refused: another session, another peer, a kind or
    /// a value the receiver does not accept.
    pub rejected: u64,
}

impl LinkStats {
    /// Counts a [`SequenceFilter`] verdict.
    pub fn count_verdict(&mut self, verdict: Verdict) {
        match verdict {
            Verdict::Accept { lost } => {
                self.received += 1;
                self.lost += u64::from(lost);
            }
            Verdict::Duplicate => self.duplicated += 1,
            Verdict::Stale => self.out_of_order += 1,
            Verdict::WrongSession => self.rejected += 1,
        }
    }

    /// Counts a datagram [`decode`] refused.
    pub fn count_corrupt(&mut self) {
        self.corrupt += 1;
    }

    /// Every packet that was dropped, for whatever reason.
    pub fn dropped(&self) -> u64 {
        self.late + self.duplicated + self.out_of_order + self.corrupt + self.rejected
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn samples() -> [Packet; 5] {
        [
            Packet::Hello(Hello {
                session: 0xDEAD_BEEF,
                sequence: 1,
                period_us: 1000,
            }),
            Packet::Welcome(Welcome {
                session: 0xDEAD_BEEF,
                sequence: 0,
                period_us: 1000,
                max_missed: 20,
                joints: [0.0, 0.95, 1.5, -0.0, 0.7, -2.5],
            }),
            Packet::State(ArmState {
                session: 9,
                sequence: u32::MAX,
                arm_time_ns: 123_456_789_012,
                joints: [0.1, 0.2, 0.3, 0.4, 0.5, 0.6],
                velocity: [-1.0, 2.0, -3.0, 4.0, f64::MIN_POSITIVE, 1e300],
                status: STATUS_ENABLED | STATUS_WATCHDOG,
                fault: ArmFault::Watchdog.code(),
                missed_replies: 3,
                last_echo: u32::MAX - 1,
            }),
            Packet::Setpoint(Setpoint {
                session: 9,
                sequence: 77,
                echo: 76,
                joints: [1.0, -1.0, 0.5, -0.5, 0.25, -0.25],
                flags: FLAG_MOTION | FLAG_RESET,
            }),
            Packet::Bye(Bye {
                session: 9,
                sequence: 78,
                reason: ByeReason::Shutdown.code(),
            }),
        ]
    }

    fn encoded(p: &Packet) -> ([u8; MAX_PACKET], usize) {
        let mut buf = [0u8; MAX_PACKET];
        let len = encode(p, &mut buf);
        (buf, len)
    }

    /// Rewrites the CRC after a deliberate change, so that the check after it fires.
    fn reseal(bytes: &mut [u8]) {
        let n = bytes.len();
        let crc = crc32(&bytes[..n - CRC_LEN]);
        bytes[n - CRC_LEN..].copy_from_slice(&crc.to_le_bytes());
    }

    #[test]
    fn every_kind_round_trips_at_its_length() {
        for p in samples() {
            let (buf, len) = encoded(&p);
            assert_eq!(len, p.kind().wire_len());
            assert_eq!(decode(&buf[..len]), Ok(p), "{}", p.kind());
            assert_eq!(PacketKind::from_code(p.kind().code()), Some(p.kind()));
        }
        assert_eq!(
            PacketKind::ALL.map(PacketKind::wire_len).iter().max(),
            Some(&MAX_PACKET)
        );
        assert_eq!(
            PacketKind::ALL.map(PacketKind::wire_len).iter().min(),
            Some(&MIN_PACKET)
        );
    }

    #[test]
    fn header_layout_is_as_documented() {
        let (buf, len) = encoded(&samples()[3]);
        assert_eq!(&buf[0..4], b"UMIM");
        assert_eq!(&buf[0..4], &[0x55, 0x4D, 0x49, 0x4D]);
        assert_eq!(&buf[4..6], &[1, 0]);
        assert_eq!(&buf[6..8], &[4, 0]);
        assert_eq!(&buf[8..12], &9u32.to_le_bytes());
        assert_eq!(&buf[12..16], &77u32.to_le_bytes());
        assert_eq!(&buf[16..20], &76u32.to_le_bytes());
        assert_eq!(&buf[20..24], &3u32.to_le_bytes());
        assert_eq!(&buf[24..32], &1.0f64.to_le_bytes());
        assert_eq!(&buf[64..72], &(-0.25f64).to_le_bytes());
        assert_eq!(&buf[72..76], &crc32(&buf[..72]).to_le_bytes());
        assert_eq!(len, 76);
        // The IEEE polynomial: the standard check value of "123456789".
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
    }

    #[test]
    fn state_layout_is_as_documented() {
        let Packet::State(s) = samples()[2] else {
            unreachable!()
        };
        let (buf, _) = encoded(&Packet::State(s));
        assert_eq!(&buf[16..24], &s.arm_time_ns.to_le_bytes());
        assert_eq!(&buf[24..32], &s.joints[0].to_le_bytes());
        assert_eq!(&buf[72..80], &s.velocity[0].to_le_bytes());
        assert_eq!(&buf[120..124], &s.status.to_le_bytes());
        assert_eq!(&buf[124..128], &s.fault.to_le_bytes());
        assert_eq!(&buf[128..132], &s.missed_replies.to_le_bytes());
        assert_eq!(&buf[132..136], &s.last_echo.to_le_bytes());
        assert_eq!(&buf[136..140], &crc32(&buf[..136]).to_le_bytes());
    }

    #[test]
    fn length_bounds() {
        assert_eq!(decode(&[]), Err(DecodeError::TooShort));
        assert_eq!(decode(&[0x55; MIN_PACKET - 1]), Err(DecodeError::TooShort));
        assert_eq!(decode(&[0; MAX_PACKET + 1]), Err(DecodeError::TooLong));
        assert_eq!(decode(&[0; 4096]), Err(DecodeError::TooLong));
    }

    #[test]
    fn every_header_error() {
        let (buf, len) = encoded(&samples()[0]);
        let mut b = buf[..len].to_vec();
        b[0] ^= 1;
        assert_eq!(decode(&b), Err(DecodeError::BadMagic));

        let mut b = buf[..len].to_vec();
        b[4] = 2;
        assert_eq!(decode(&b), Err(DecodeError::BadCrc));
        reseal(&mut b);
        assert_eq!(decode(&b), Err(DecodeError::BadVersion { got: 2 }));

        let mut b = buf[..len].to_vec();
        b[6] = 0;
        reseal(&mut b);
        assert_eq!(decode(&b), Err(DecodeError::UnknownKind { kind: 0 }));
        b[6] = 6;
        reseal(&mut b);
        assert_eq!(decode(&b), Err(DecodeError::UnknownKind { kind: 6 }));

        // A hello header on a setpoint-sized datagram.
        let mut b = buf[..len].to_vec();
        b.resize(SETPOINT_LEN, 0);
        reseal(&mut b);
        assert_eq!(
            decode(&b),
            Err(DecodeError::WrongLength {
                kind: PacketKind::Hello,
                len: SETPOINT_LEN
            })
        );
        // A state cut short by its last field.
        let (buf, len) = encoded(&samples()[2]);
        let mut b = buf[..len - 4].to_vec();
        reseal(&mut b);
        assert_eq!(
            decode(&b),
            Err(DecodeError::WrongLength {
                kind: PacketKind::State,
                len: STATE_LEN - 4
            })
        );
    }

    #[test]
    fn a_flipped_bit_anywhere_is_refused() {
        for p in samples() {
            let (buf, len) = encoded(&p);
            for byte in 0..len {
                for bit in 0..8 {
                    let mut b = buf;
                    b[byte] ^= 1 << bit;
                    let got = decode(&b[..len]);
                    let want = if byte < 4 {
                        DecodeError::BadMagic
                    } else {
                        DecodeError::BadCrc
                    };
                    assert_eq!(got, Err(want), "{} byte {byte} bit {bit}", p.kind());
                }
            }
        }
    }

    #[test]
    fn non_finite_values_are_refused_in_every_float_field() {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            for i in 0..NUM_JOINTS {
                let Packet::State(mut s) = samples()[2] else {
                    unreachable!()
                };
                s.joints[i] = bad;
                let (buf, len) = encoded(&Packet::State(s));
                assert_eq!(
                    decode(&buf[..len]),
                    Err(DecodeError::NonFinite {
                        field: "state.joints"
                    })
                );
                let Packet::State(mut s) = samples()[2] else {
                    unreachable!()
                };
                s.velocity[i] = bad;
                let (buf, len) = encoded(&Packet::State(s));
                assert_eq!(
                    decode(&buf[..len]),
                    Err(DecodeError::NonFinite {
                        field: "state.velocity"
                    })
                );
                let Packet::Setpoint(mut sp) = samples()[3] else {
                    unreachable!()
                };
                sp.joints[i] = bad;
                let (buf, len) = encoded(&Packet::Setpoint(sp));
                assert_eq!(
                    decode(&buf[..len]),
                    Err(DecodeError::NonFinite {
                        field: "setpoint.joints"
                    })
                );
                let Packet::Welcome(mut w) = samples()[1] else {
                    unreachable!()
                };
                w.joints[i] = bad;
                let (buf, len) = encoded(&Packet::Welcome(w));
                assert_eq!(
                    decode(&buf[..len]),
                    Err(DecodeError::NonFinite {
                        field: "welcome.joints"
                    })
                );
            }
        }
    }

    #[test]
    fn errors_display_their_values() {
        let e = DecodeError::WrongLength {
            kind: PacketKind::State,
            len: 12,
        };
        assert_eq!(e.to_string(), "state packet of 12 bytes, expected 140");
        assert!(DecodeError::BadVersion { got: 3 }.to_string().contains('3'));
        assert!(
            DecodeError::NonFinite {
                field: "state.joints"
            }
            .to_string()
            .contains("state.joints")
        );
    }

    #[test]
    fn codes_round_trip() {
        for code in 0..8 {
            if let Some(f) = ArmFault::from_code(code) {
                assert_eq!(f.code(), code);
            }
            if let Some(r) = ByeReason::from_code(code) {
                assert_eq!(r.code(), code);
            }
        }
        assert_eq!(ArmFault::from_code(6), None);
        assert_eq!(ByeReason::from_code(5), None);
        assert_eq!(PacketKind::from_code(0), None);
    }

    #[test]
    fn sequence_filter_in_order_gaps_duplicates_and_stale() {
        let mut f = SequenceFilter::new(5);
        assert_eq!(f.check(5, 100), Verdict::Accept { lost: 0 });
        assert_eq!(f.check(5, 101), Verdict::Accept { lost: 0 });
        assert_eq!(f.check(5, 101), Verdict::Duplicate);
        assert_eq!(f.check(5, 104), Verdict::Accept { lost: 2 });
        assert_eq!(f.check(5, 103), Verdict::Stale);
        assert_eq!(f.check(5, 100), Verdict::Stale);
        assert_eq!(f.check(6, 105), Verdict::WrongSession);
        assert_eq!(f.last(), Some(104));
        assert_eq!(f.check(5, 105), Verdict::Accept { lost: 0 });
        assert_eq!(f.session(), 5);
    }

    #[test]
    fn sequence_filter_wraps_around() {
        let mut f = SequenceFilter::new(1);
        assert_eq!(f.check(1, u32::MAX - 1), Verdict::Accept { lost: 0 });
        assert_eq!(f.check(1, u32::MAX), Verdict::Accept { lost: 0 });
        assert_eq!(f.check(1, 0), Verdict::Accept { lost: 0 });
        assert_eq!(f.check(1, u32::MAX), Verdict::Stale);
        assert_eq!(f.check(1, 2), Verdict::Accept { lost: 1 });
        assert_eq!(f.check(1, 2), Verdict::Duplicate);
        // The window: up to 2^31 - 1 ahead is new, 2^31 ahead counts as behind.
        let mut f = SequenceFilter::new(1);
        f.check(1, 0);
        assert_eq!(
            f.check(1, (1 << 31) - 1),
            Verdict::Accept {
                lost: (1 << 31) - 2
            }
        );
        let mut f = SequenceFilter::new(1);
        f.check(1, 0);
        assert_eq!(f.check(1, 1 << 31), Verdict::Stale);
    }

    #[test]
    fn link_stats_count_verdicts() {
        let mut s = LinkStats::default();
        let mut f = SequenceFilter::new(1);
        for seq in [1, 2, 2, 5, 4, 6] {
            s.count_verdict(f.check(1, seq));
        }
        s.count_verdict(f.check(2, 7));
        s.count_corrupt();
        assert_eq!(
            s,
            LinkStats {
                received: 4,
                lost: 2,
                late: 0,
                duplicated: 1,
                out_of_order: 1,
                corrupt: 1,
                rejected: 1,
            }
        );
        assert_eq!(s.dropped(), 4);
    }
}

//! The per-cycle state sample `mimicd` publishes on `<prefix>/state`.

use crate::udp::{
    self, LinkStats, STATUS_ENABLED, STATUS_ESTOP, STATUS_PROTECTIVE_STOP,
    STATUS_SETPOINT_REJECTED, STATUS_WATCHDOG,
};
use crate::{Header, Joints, NUM_JOINTS, wire_enum};
use iceoryx2::prelude::ZeroCopySend;

wire_enum! {
    /// The daemon's state machine.
    Mode {
        /// At rest, accepting goals.
        Idle = 0 => "idle",
        /// Executing a goal.
        Moving = 1 => "moving",
        /// Braking to rest after `stop` (or a preemption that needs it).
        Stopping = 2 => "stopping",
        /// E-stopped: braking, then holding; motion rejected until reset.
        Estopped = 3 => "estopped",
        /// Faulted: see [`FaultCode`]; motion rejected until reset.
        Faulted = 4 => "faulted",
    }
}

wire_enum! {
    /// Why the daemon faulted.
    FaultCode {
        /// No fault.
        None = 0 => "none",
        /// A setpoint left the joint's position range.
        PositionLimit = 1 => "position_limit",
        /// A setpoint step implied a velocity above the joint's limit.
        VelocityLimit = 2 => "velocity_limit",
        /// A setpoint step implied an acceleration above the joint's limit.
        AccelerationLimit = 3 => "acceleration_limit",
        /// A setpoint step implied a jerk above the joint's limit.
        JerkLimit = 4 => "jerk_limit",
        /// Too many consecutive missed deadlines.
        DeadlineMiss = 5 => "deadline_miss",
        /// The backend reported a fault.
        Backend = 6 => "backend",
        /// Measured joints lag the setpoint by more than allowed.
        FollowingError = 7 => "following_error",
        /// The generator produced a non-finite setpoint.
        NonFinite = 8 => "non_finite",
        /// The trajectory generator failed.
        Generator = 9 => "generator",
        /// The link to the arm was lost.
        LinkLost = 10 => "link_lost",
    }
}

wire_enum! {
    /// Which backend the daemon drives.
    BackendCode {
        /// Not known to this contract version.
        Unknown = 0 => "unknown",
        /// The simulated RX90 (`mimic-sim`).
        Sim = 1 => "sim",
        /// A hardware driver over UDP.
        Udp = 2 => "udp",
    }
}

wire_enum! {
    /// The state of the backend's link to the arm ([`LinkSample::state`]).
    LinkState {
        /// The backend has no link (the sim): every other field of
        /// [`LinkSample`] is zero.
        None = 0 => "none",
        /// Fresh states arrive from the arm.
        Up = 1 => "up",
        /// The link is lost: too many cycles in a row without a fresh state,
        /// or the arm closed the session.
        Down = 2 => "down",
    }
}

/// The arm's status bits (`udp::STATUS_*`) with their stable names, in bit
/// order: what [`LinkSample::arm_status`] holds.
pub const ARM_STATUS_BITS: [(u32, &str); 5] = [
    (STATUS_ENABLED, "enabled"),
    (STATUS_PROTECTIVE_STOP, "protective_stop"),
    (STATUS_WATCHDOG, "watchdog"),
    (STATUS_SETPOINT_REJECTED, "setpoint_rejected"),
    (STATUS_ESTOP, "estop"),
];

/// The link to the arm as the backend counted it, copied into every
/// [`StateSample`]. Counters run from the daemon's start (they survive a
/// re-established session). All zero, [`LinkState::None`], for a backend
/// without a link (the sim): read the rest only when [`LinkSample::state`] is
/// not `None` (today: when the backend is `udp`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
#[repr(C)]
pub struct LinkSample {
    /// States accepted from the arm.
    pub received: u64,
    /// States lost: gaps between the sequences of accepted states.
    pub lost: u64,
    /// Control cycles that found no fresh state (and reused the last one).
    pub late: u64,
    /// Datagrams the decoder refused (bad length, magic, version, kind, CRC).
    pub corrupt: u64,
    /// Duplicates of the last accepted state.
    pub duplicated: u64,
    /// States older than the last accepted one (stale, reordered).
    pub out_of_order: u64,
    /// Well-formed packets refused: from another address than the arm's, of
    /// another session, or of a kind the arm does not send
    /// ([`LinkStats::rejected`]).
    pub refused: u64,
    /// Setpoints the socket failed to send.
    pub send_errors: u64,
    /// [`LinkState`] code.
    pub state: u32,
    /// The session id in use (0 before the first handshake).
    pub session: u32,
    /// The `udp::STATUS_*` bits of the last accepted state (see
    /// [`ARM_STATUS_BITS`]).
    pub arm_status: u32,
    /// The [`udp::ArmFault`] code of the last accepted state (0: none).
    pub arm_fault: u32,
    /// States in a row the arm saw unanswered, as it last reported.
    pub arm_missed_replies: u32,
    /// Round trip in arm periods: `sequence - last_echo` of the last accepted
    /// state.
    pub echo_lag: u32,
}

impl LinkSample {
    /// No link (the sim): every field zero, [`LinkState::None`].
    pub const NONE: LinkSample = LinkSample {
        received: 0,
        lost: 0,
        late: 0,
        corrupt: 0,
        duplicated: 0,
        out_of_order: 0,
        refused: 0,
        send_errors: 0,
        state: LinkState::None.code(),
        session: 0,
        arm_status: 0,
        arm_fault: 0,
        arm_missed_replies: 0,
        echo_lag: 0,
    };

    /// The counters of `stats`, link state and arm fields zero / `None`
    /// (the caller fills those in).
    pub const fn from_stats(stats: &LinkStats) -> Self {
        LinkSample {
            received: stats.received,
            lost: stats.lost,
            late: stats.late,
            corrupt: stats.corrupt,
            duplicated: stats.duplicated,
            out_of_order: stats.out_of_order,
            refused: stats.rejected,
            ..LinkSample::NONE
        }
    }

    /// The link state, or `None` (the Option) for a code this contract does
    /// not know.
    pub fn state(&self) -> Option<LinkState> {
        LinkState::from_code(self.state)
    }

    /// Every packet dropped on arrival: corrupt, duplicated, out of order
    /// and refused (not `late`, which counts cycles, nor `lost`, which counts
    /// packets that never came).
    pub const fn rejected(&self) -> u64 {
        self.corrupt
            .saturating_add(self.duplicated)
            .saturating_add(self.out_of_order)
            .saturating_add(self.refused)
    }

    /// The arm's fault, `None` (the Option) for an unknown code.
    pub fn arm_fault(&self) -> Option<udp::ArmFault> {
        udp::ArmFault::from_code(self.arm_fault)
    }

    /// The names of the set [`LinkSample::arm_status`] bits, in bit order;
    /// bits this contract does not know are left out (see
    /// [`LinkSample::unknown_arm_status`]).
    pub fn arm_status_names(&self) -> impl Iterator<Item = &'static str> + '_ {
        ARM_STATUS_BITS
            .iter()
            .filter(|(bit, _)| self.arm_status & bit != 0)
            .map(|(_, name)| *name)
    }

    /// The set [`LinkSample::arm_status`] bits this contract does not know.
    pub const fn unknown_arm_status(&self) -> u32 {
        self.arm_status & !udp::STATUS_KNOWN
    }
}

/// Per-joint limits as configured in the daemon.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
pub struct LimitSet {
    /// Lower position bound, rad.
    pub pos_min: Joints,
    /// Upper position bound, rad.
    pub pos_max: Joints,
    /// Velocity bound, rad/s.
    pub vel: Joints,
    /// Acceleration bound, rad/s².
    pub acc: Joints,
    /// Jerk bound, rad/s³.
    pub jerk: Joints,
}

/// One control cycle as the daemon saw it.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("mimic::StateSample.v3")]
#[repr(C)]
pub struct StateSample {
    /// Magic and version.
    pub header: Header,
    /// [`Mode`] code.
    pub mode: u32,
    /// [`FaultCode`] code.
    pub fault: u32,
    /// Cycle number since start, from 0.
    pub cycle: u64,
    /// Control time, seconds (`cycle * period_s`).
    pub time_s: f64,
    /// Control period, seconds.
    pub period_s: f64,
    /// Id of the goal being executed or last executed; 0 if none yet.
    pub goal_id: u64,
    /// Measured joints, rad.
    pub joints: Joints,
    /// Measured joint velocities, rad/s.
    pub joint_vel: Joints,
    /// Commanded joints (setpoint streamed this cycle), rad.
    pub setpoint: Joints,
    /// Commanded velocity, rad/s.
    pub setpoint_vel: Joints,
    /// Commanded acceleration, rad/s².
    pub setpoint_acc: Joints,
    /// End-effector (flange) position of the measured joints, metres, base frame.
    pub ee: [f64; 3],
    /// Configured limits.
    pub limits: LimitSet,
    /// Deadlines missed since start.
    pub deadline_misses: u64,
    /// Time the previous cycle's own work took, nanoseconds (measured after
    /// the sample of that cycle was handed over).
    pub compute_ns: u64,
    /// Joint index the fault refers to, `u32::MAX` if none.
    pub fault_joint: u32,
    /// [`BackendCode`] of the backend the daemon drives.
    pub backend: u32,
    /// The backend's link to the arm after this cycle's read and write;
    /// [`LinkSample::NONE`] for the sim.
    pub link: LinkSample,
}

// Layout is part of the contract (C, C++ and Python clients mirror it): no
// padding, 8-byte alignment.
const _: () = assert!(core::mem::size_of::<LimitSet>() == 5 * 8 * NUM_JOINTS);
const _: () = assert!(core::mem::size_of::<LinkSample>() == 8 * 8 + 6 * 4);
const _: () = assert!(core::mem::align_of::<LinkSample>() == 8);
const _: () = assert!(core::mem::size_of::<StateSample>() == 576 + 88);
const _: () = assert!(core::mem::align_of::<StateSample>() == 8);

impl StateSample {
    /// A sample with every value zero, mode idle, no fault.
    pub const fn zeroed() -> Self {
        const Z: Joints = [0.0; NUM_JOINTS];
        StateSample {
            header: Header::CURRENT,
            mode: Mode::Idle.code(),
            fault: FaultCode::None.code(),
            cycle: 0,
            time_s: 0.0,
            period_s: 0.0,
            goal_id: 0,
            joints: Z,
            joint_vel: Z,
            setpoint: Z,
            setpoint_vel: Z,
            setpoint_acc: Z,
            ee: [0.0; 3],
            limits: LimitSet {
                pos_min: Z,
                pos_max: Z,
                vel: Z,
                acc: Z,
                jerk: Z,
            },
            deadline_misses: 0,
            compute_ns: 0,
            fault_joint: u32::MAX,
            backend: BackendCode::Unknown.code(),
            link: LinkSample::NONE,
        }
    }

    /// The mode, or `None` for a code this contract does not know.
    pub fn mode(&self) -> Option<Mode> {
        Mode::from_code(self.mode)
    }

    /// The fault, or `None` for a code this contract does not know.
    pub fn fault(&self) -> Option<FaultCode> {
        FaultCode::from_code(self.fault)
    }

    /// The backend, or `None` for a code this contract does not know.
    pub fn backend(&self) -> Option<BackendCode> {
        BackendCode::from_code(self.backend)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::udp::ArmFault;

    #[test]
    fn a_zeroed_sample_has_no_link() {
        let s = StateSample::zeroed();
        assert_eq!(s.link, LinkSample::NONE);
        assert_eq!(LinkSample::default(), LinkSample::NONE);
        assert_eq!(s.link.state(), Some(LinkState::None));
        assert_eq!(s.link.rejected(), 0);
        assert_eq!(s.link.arm_status_names().count(), 0);
    }

    #[test]
    fn link_counters_come_from_the_stats_and_rejected_sums_the_drops() {
        let stats = LinkStats {
            received: 100,
            lost: 2,
            late: 3,
            duplicated: 4,
            out_of_order: 5,
            corrupt: 6,
            rejected: 7,
        };
        let l = LinkSample::from_stats(&stats);
        assert_eq!((l.received, l.lost, l.late), (100, 2, 3));
        assert_eq!(
            (l.duplicated, l.out_of_order, l.corrupt, l.refused),
            (4, 5, 6, 7)
        );
        assert_eq!(l.rejected(), 4 + 5 + 6 + 7);
        assert_eq!(l.rejected(), stats.dropped() - stats.late);
        assert_eq!(l.state(), Some(LinkState::None));
    }

    #[test]
    fn arm_status_bits_are_named_in_bit_order() {
        let l = LinkSample {
            arm_status: STATUS_ESTOP | STATUS_ENABLED | STATUS_WATCHDOG | 0x100,
            arm_fault: ArmFault::Watchdog.code(),
            ..LinkSample::NONE
        };
        let names: Vec<&str> = l.arm_status_names().collect();
        assert_eq!(names, ["enabled", "watchdog", "estop"]);
        assert_eq!(l.unknown_arm_status(), 0x100);
        assert_eq!(l.arm_fault(), Some(ArmFault::Watchdog));
        let all = ARM_STATUS_BITS.iter().fold(0, |acc, (bit, _)| acc | bit);
        assert_eq!(all, udp::STATUS_KNOWN);
    }
}

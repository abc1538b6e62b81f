//! The per-cycle state sample `mimicd` publishes on `<prefix>/state`.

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
#[type_name("mimic::StateSample.v2")]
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
}

// Layout is part of the contract (C, C++ and Python clients mirror it): no
// padding, 8-byte alignment.
const _: () = assert!(core::mem::size_of::<LimitSet>() == 5 * 8 * NUM_JOINTS);
const _: () = assert!(core::mem::size_of::<StateSample>() == 576);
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

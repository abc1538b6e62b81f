//! Why the daemon rejects a request: the stable reason codes and the
//! rejection that carries one with the position it names. A leaf module: the
//! goal, command and scene validations all return it.

use crate::wire_enum;

wire_enum! {
    /// Why a command was rejected. Codes are stable.
    RejectReason {
        /// The magic number is not `MIMC`.
        BadMagic = 1 => "bad_magic",
        /// The contract version differs from the daemon's.
        BadVersion = 2 => "bad_version",
        /// Unknown command kind.
        UnknownCommand = 3 => "unknown_command",
        /// Unknown goal space.
        UnknownGoalSpace = 4 => "unknown_goal_space",
        /// Unknown goal form.
        UnknownGoalForm = 5 => "unknown_goal_form",
        /// A goal without waypoints or coefficients.
        NoWaypoints = 6 => "no_waypoints",
        /// More than `MAX_WAYPOINTS` waypoints (or DCT samples).
        TooManyWaypoints = 7 => "too_many_waypoints",
        /// More than `MAX_DCT_COEFFS` coefficients per axis.
        TooManyCoefficients = 8 => "too_many_coefficients",
        /// DCT sample count smaller than the coefficient count or than 2, or
        /// set on a waypoint goal.
        BadSampleCount = 9 => "bad_sample_count",
        /// A NaN or infinite value.
        NonFinite = 10 => "non_finite",
        /// Duration zero, negative or above `MAX_DURATION_S`.
        BadDuration = 11 => "bad_duration",
        /// A value beyond what the contract can mean (e.g. 1 km).
        OutOfRange = 12 => "out_of_range",
        /// A joint waypoint outside the configured joint range.
        JointLimit = 13 => "joint_limit",
        /// A plane waypoint (or the path between) the arm cannot reach.
        Unreachable = 14 => "unreachable",
        /// The daemon is e-stopped: reset first.
        Estopped = 15 => "estopped",
        /// The daemon is faulted: reset first.
        Faulted = 16 => "faulted",
        /// An axis the goal space does not use holds a non-zero value.
        UnusedFieldSet = 17 => "unused_field_set",
        /// The daemon is shutting down.
        ShuttingDown = 18 => "shutting_down",
        /// Reset while the arm is still braking: wait until it is at rest.
        StillBraking = 19 => "still_braking",
        /// `at_cycle` names a cycle that has already passed.
        TooLate = 20 => "too_late",
        /// Every slot for scheduled commands is taken.
        ScheduleFull = 21 => "schedule_full",
        /// Another move is already scheduled at the same cycle.
        ScheduleConflict = 22 => "schedule_conflict",
        /// The scene holds `MAX_OBSTACLES` obstacles already.
        SceneFull = 23 => "scene_full",
        /// No obstacle has this id.
        UnknownObstacle = 24 => "unknown_obstacle",
        /// The command cancelled: an e-stop or shutdown dropped it before the
        /// cycle it was scheduled at.
        Cancelled = 25 => "cancelled",
        /// `at_cycle` is further ahead than the daemon schedules (one hour).
        TooFarAhead = 26 => "too_far_ahead",
    }
}

impl RejectReason {
    /// Whether the daemon's scheduler (not the controller) gave this reason:
    /// such a command never reached the controller, so a replay skips it.
    pub const fn is_schedule_rejection(self) -> bool {
        matches!(
            self,
            RejectReason::TooLate
                | RejectReason::ScheduleFull
                | RejectReason::ScheduleConflict
                | RejectReason::Cancelled
                | RejectReason::TooFarAhead
        )
    }

    /// A sentence for a person: what is wrong and what to do.
    pub const fn describe(self) -> &'static str {
        match self {
            RejectReason::BadMagic => {
                "payload magic is not MIMC: the sender does not speak the mimic contract"
            }
            RejectReason::BadVersion => {
                "contract version mismatch: rebuild the client against this daemon's mimic-shm-types"
            }
            RejectReason::UnknownCommand => "unknown command kind",
            RejectReason::UnknownGoalSpace => "unknown goal space (expected joint or plane)",
            RejectReason::UnknownGoalForm => "unknown goal form (expected waypoints or dct)",
            RejectReason::NoWaypoints => "goal has no waypoints or coefficients",
            RejectReason::TooManyWaypoints => "too many waypoints (more than MAX_WAYPOINTS = 256)",
            RejectReason::TooManyCoefficients => {
                "too many DCT coefficients per axis (more than MAX_DCT_COEFFS = 64)"
            }
            RejectReason::BadSampleCount => {
                "bad DCT sample count (need at least max(2, coefficients), and 0 for waypoint goals)"
            }
            RejectReason::NonFinite => "a value is NaN or infinite",
            RejectReason::BadDuration => "duration must be > 0 and <= 3600 s",
            RejectReason::OutOfRange => "a value is far outside anything the arm can mean",
            RejectReason::JointLimit => "a joint waypoint is outside the configured joint range",
            RejectReason::Unreachable => {
                "a plane waypoint is out of the arm's reach in the end-effector plane"
            }
            RejectReason::Estopped => "daemon is e-stopped: send reset first",
            RejectReason::Faulted => "daemon is faulted: check the fault, then send reset",
            RejectReason::UnusedFieldSet => "a value is set on an axis the goal space does not use",
            RejectReason::ShuttingDown => "daemon is shutting down",
            RejectReason::StillBraking => {
                "the arm is still braking: send reset again once it is at rest"
            }
            RejectReason::TooLate => {
                "at_cycle has already passed: schedule further ahead (see the state's cycle)"
            }
            RejectReason::ScheduleFull => {
                "too many scheduled commands are waiting: wait until some take effect"
            }
            RejectReason::ScheduleConflict => {
                "another move is already scheduled at this cycle: pick another cycle"
            }
            RejectReason::SceneFull => {
                "the scene already holds MAX_OBSTACLES = 32 obstacles: remove one first"
            }
            RejectReason::UnknownObstacle => "no obstacle has this id: list the scene first",
            RejectReason::Cancelled => {
                "the scheduled command was cancelled by an e-stop or shutdown before its cycle"
            }
            RejectReason::TooFarAhead => {
                "at_cycle is more than an hour of cycles ahead: schedule closer to now"
            }
        }
    }
}

/// Why a payload was rejected, and where in it (waypoint or joint index).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Rejection {
    /// The reason.
    pub reason: RejectReason,
    /// Index of the offending waypoint, coefficient or joint, if there is one.
    pub index: Option<u32>,
}

impl Rejection {
    /// A rejection without a position.
    pub const fn new(reason: RejectReason) -> Self {
        Rejection {
            reason,
            index: None,
        }
    }

    /// A rejection at waypoint, coefficient or joint `index`.
    pub const fn at(reason: RejectReason, index: usize) -> Self {
        Rejection {
            reason,
            index: Some(index as u32),
        }
    }
}

impl From<RejectReason> for Rejection {
    fn from(reason: RejectReason) -> Self {
        Rejection::new(reason)
    }
}

impl core::fmt::Display for Rejection {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self.index {
            Some(i) => write!(f, "{} (at index {i})", self.reason.describe()),
            None => f.write_str(self.reason.describe()),
        }
    }
}

impl std::error::Error for Rejection {}

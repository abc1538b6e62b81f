//! Commands a client sends to `mimicd` (request-response) and the replies.

use crate::goal::{GoalForm, GoalSpace, MotionGoal, ValidGoal};
use crate::reject::{RejectReason, Rejection};
use crate::scene::Obstacle;
use crate::{Header, MAX_WAYPOINTS, NUM_JOINTS, wire_enum};
use iceoryx2::prelude::ZeroCopySend;

wire_enum! {
    /// What a command asks for.
    CommandKind {
        /// Start a motion goal (preempts a running one smoothly).
        Move = 1 => "move",
        /// Brake to rest within the limits; the goal is aborted.
        Stop = 2 => "stop",
        /// Fastest stop within the limits, then reject motion until `Reset`.
        Estop = 3 => "estop",
        /// Leave `estopped` or `faulted`; the generator restarts from the
        /// measured state.
        Reset = 4 => "reset",
        /// Add the obstacle in [`CommandRequest::obstacle`] to the scene; the
        /// reply's `goal_id` is the new obstacle's id.
        AddObstacle = 5 => "add_obstacle",
        /// Remove the obstacle whose id is in `obstacle.id`.
        RemoveObstacle = 6 => "remove_obstacle",
    }
}

/// A request on `<prefix>/command`.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("mimic::CommandRequest.v3")]
#[repr(C)]
pub struct CommandRequest {
    /// Magic and version.
    pub header: Header,
    /// [`CommandKind`] code.
    pub kind: u32,
    /// Reserved, zero.
    pub reserved: u32,
    /// Chosen by the client, echoed in the reply and in goal events.
    pub request_id: u64,
    /// The control cycle at which the command shall take effect; 0 for "as soon
    /// as possible". A later cycle holds the command in the daemon until then
    /// (the reply comes when it takes effect), so that a script of commands gives
    /// the same setpoints on every run; a cycle that has passed is rejected
    /// ([`RejectReason::TooLate`]).
    pub at_cycle: u64,
    /// The obstacle, for [`CommandKind::AddObstacle`] (`id` ignored) and
    /// [`CommandKind::RemoveObstacle`] (only `id` used); zero otherwise.
    pub obstacle: Obstacle,
    /// The goal, for [`CommandKind::Move`]; ignored otherwise.
    pub goal: MotionGoal,
}

/// A command whose every field has been checked.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Command<'a> {
    /// Start this goal.
    Move(ValidGoal<'a>),
    /// Brake to rest.
    Stop,
    /// Emergency stop.
    Estop,
    /// Leave estopped or faulted.
    Reset,
    /// Add this obstacle (its `id` is assigned by the daemon).
    AddObstacle(Obstacle),
    /// Remove the obstacle with this id.
    RemoveObstacle(u64),
}

impl CommandRequest {
    /// A request of `kind` without a goal.
    pub const fn new(kind: CommandKind, request_id: u64) -> Self {
        CommandRequest {
            header: Header::CURRENT,
            kind: kind.code(),
            reserved: 0,
            request_id,
            at_cycle: 0,
            obstacle: Obstacle::NONE,
            goal: MotionGoal::zeroed(),
        }
    }

    /// A waypoint move in the end-effector plane (`[x, y]`, metres).
    pub fn plane_move(
        request_id: u64,
        duration_s: f64,
        waypoints: &[[f64; 2]],
    ) -> Result<Self, Rejection> {
        let mut req = CommandRequest::new(CommandKind::Move, request_id);
        req.goal.space = GoalSpace::Plane.code();
        req.goal.form = GoalForm::Waypoints.code();
        req.goal.duration_s = duration_s;
        if waypoints.len() > MAX_WAYPOINTS {
            return Err(Rejection::new(RejectReason::TooManyWaypoints));
        }
        req.goal.count = waypoints.len() as u32;
        for (row, p) in req.goal.points.iter_mut().zip(waypoints) {
            row[0] = p[0];
            row[1] = p[1];
        }
        req.validate()?;
        Ok(req)
    }

    /// A waypoint move in joint space (radians).
    pub fn joint_move(
        request_id: u64,
        duration_s: f64,
        waypoints: &[[f64; NUM_JOINTS]],
    ) -> Result<Self, Rejection> {
        let mut req = CommandRequest::new(CommandKind::Move, request_id);
        req.goal.space = GoalSpace::Joint.code();
        req.goal.form = GoalForm::Waypoints.code();
        req.goal.duration_s = duration_s;
        if waypoints.len() > MAX_WAYPOINTS {
            return Err(Rejection::new(RejectReason::TooManyWaypoints));
        }
        req.goal.count = waypoints.len() as u32;
        req.goal.points[..waypoints.len()].copy_from_slice(waypoints);
        req.validate()?;
        Ok(req)
    }

    /// A DCT move: `coeffs[axis][k]` is coefficient `k` of `axis` (2 axes for
    /// the plane, 6 for joints), decoded to `samples` waypoints.
    pub fn dct_move(
        request_id: u64,
        space: GoalSpace,
        duration_s: f64,
        samples: usize,
        coeffs: &[&[f64]],
    ) -> Result<Self, Rejection> {
        let mut req = CommandRequest::new(CommandKind::Move, request_id);
        req.goal.space = space.code();
        req.goal.form = GoalForm::Dct.code();
        req.goal.duration_s = duration_s;
        req.goal.samples = samples.min(u32::MAX as usize) as u32;
        if coeffs.len() != space.axes() {
            return Err(Rejection::new(RejectReason::UnusedFieldSet));
        }
        let m = coeffs.iter().map(|c| c.len()).max().unwrap_or(0);
        if m > MAX_WAYPOINTS {
            return Err(Rejection::new(RejectReason::TooManyCoefficients));
        }
        req.goal.count = m as u32;
        for (axis, c) in coeffs.iter().enumerate() {
            for (k, &v) in c.iter().enumerate() {
                req.goal.points[k][axis] = v;
            }
        }
        req.validate()?;
        Ok(req)
    }

    /// An `add_obstacle` request: a vertical cylinder of `radius` and `height`
    /// standing on the table at (`x`, `y`), metres.
    pub fn add_obstacle(
        request_id: u64,
        x: f64,
        y: f64,
        radius: f64,
        height: f64,
    ) -> Result<Self, Rejection> {
        let mut req = Self::new(CommandKind::AddObstacle, request_id);
        req.obstacle = Obstacle {
            id: 0,
            x,
            y,
            radius,
            height,
        };
        req.validate()?;
        Ok(req)
    }

    /// A `remove_obstacle` request for obstacle `id`.
    pub fn remove_obstacle(request_id: u64, id: u64) -> Self {
        let mut req = Self::new(CommandKind::RemoveObstacle, request_id);
        req.obstacle.id = id;
        req
    }

    /// This request, to take effect at control cycle `cycle` (0: at once).
    pub const fn at(mut self, cycle: u64) -> Self {
        self.at_cycle = cycle;
        self
    }

    /// Reads a request from raw bytes (a C client's buffer, a fuzzer's input).
    /// `None` when `bytes` is shorter than the request. Every bit pattern is a
    /// valid `CommandRequest` (it holds only integers and floats and has no
    /// padding): what it *means* is decided by [`CommandRequest::validate`].
    pub fn from_bytes(bytes: &[u8]) -> Option<Self> {
        if bytes.len() < core::mem::size_of::<Self>() {
            return None;
        }
        // SAFETY: the length was checked, the read is unaligned-safe, and every
        // bit pattern is a valid value of this plain-old-data struct (no
        // padding: checked by the size assertion below).
        Some(unsafe { core::ptr::read_unaligned(bytes.as_ptr().cast::<Self>()) })
    }

    /// Validates every field a peer controls.
    pub fn validate(&self) -> Result<Command<'_>, Rejection> {
        self.header.check()?;
        let kind = CommandKind::from_code(self.kind)
            .ok_or(Rejection::new(RejectReason::UnknownCommand))?;
        Ok(match kind {
            CommandKind::Move => Command::Move(self.goal.validate()?),
            CommandKind::Stop => Command::Stop,
            CommandKind::Estop => Command::Estop,
            CommandKind::Reset => Command::Reset,
            CommandKind::AddObstacle => Command::AddObstacle(self.obstacle.validate()?),
            CommandKind::RemoveObstacle => Command::RemoveObstacle(self.obstacle.id),
        })
    }
}

// Layout is part of the contract: no padding, 8-byte alignment.
const _: () = assert!(
    core::mem::size_of::<CommandRequest>() == 32 + 40 + 24 + 8 * NUM_JOINTS * MAX_WAYPOINTS
);
const _: () = assert!(core::mem::align_of::<CommandRequest>() == 8);
const _: () = assert!(core::mem::size_of::<CommandReply>() == 48);

wire_enum! {
    /// Whether a command was accepted.
    ReplyStatus {
        /// Accepted; it took effect at `cycle`.
        Accepted = 1 => "accepted",
        /// Rejected for `reason`.
        Rejected = 2 => "rejected",
    }
}

/// The daemon's reply to a [`CommandRequest`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[type_name("mimic::CommandReply.v3")]
#[repr(C)]
pub struct CommandReply {
    /// Magic and version.
    pub header: Header,
    /// [`ReplyStatus`] code.
    pub status: u32,
    /// [`RejectReason`] code when rejected, 0 when accepted.
    pub reason: u32,
    /// The request's `request_id`.
    pub request_id: u64,
    /// Id of the goal a move started, or of the obstacle an `add_obstacle`
    /// created (0 for other commands and for rejections).
    pub goal_id: u64,
    /// Control cycle at which the command took effect (or was rejected).
    pub cycle: u64,
    /// Index of the offending waypoint, coefficient or joint; `u32::MAX` if none.
    pub index: u32,
    /// Reserved, zero.
    pub reserved: u32,
}

impl CommandReply {
    /// Marker for "no index" in [`CommandReply::index`].
    pub const NO_INDEX: u32 = u32::MAX;

    /// An acceptance.
    pub const fn accepted(request_id: u64, goal_id: u64, cycle: u64) -> Self {
        CommandReply {
            header: Header::CURRENT,
            status: ReplyStatus::Accepted.code(),
            reason: 0,
            request_id,
            goal_id,
            cycle,
            index: Self::NO_INDEX,
            reserved: 0,
        }
    }

    /// A rejection.
    pub const fn rejected(request_id: u64, rejection: Rejection, cycle: u64) -> Self {
        CommandReply {
            header: Header::CURRENT,
            status: ReplyStatus::Rejected.code(),
            reason: rejection.reason.code(),
            request_id,
            goal_id: 0,
            cycle,
            index: match rejection.index {
                Some(i) => i,
                None => Self::NO_INDEX,
            },
            reserved: 0,
        }
    }

    /// Decodes the outcome: `Ok(())` if accepted, the rejection otherwise.
    /// A reply that is itself malformed is reported as such.
    pub fn outcome(&self) -> Result<(), Rejection> {
        self.header.check()?;
        match ReplyStatus::from_code(self.status) {
            Some(ReplyStatus::Accepted) => Ok(()),
            Some(ReplyStatus::Rejected) => Err(Rejection {
                reason: RejectReason::from_code(self.reason)
                    .unwrap_or(RejectReason::UnknownCommand),
                index: (self.index != Self::NO_INDEX).then_some(self.index),
            }),
            None => Err(Rejection::new(RejectReason::UnknownCommand)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::MAGIC;

    #[test]
    fn constructors_build_valid_requests() {
        assert!(CommandRequest::plane_move(1, 1.0, &[[0.6, 0.0]]).is_ok());
        assert!(CommandRequest::joint_move(2, 1.0, &[[0.0; 6]]).is_ok());
        let x = [3.0, 0.1, 0.0];
        let y = [0.0, 0.2];
        let req = CommandRequest::dct_move(3, GoalSpace::Plane, 2.0, 20, &[&x, &y]).unwrap();
        assert_eq!(req.goal.count, 3);
        assert_eq!(req.goal.points[1], [0.1, 0.2, 0.0, 0.0, 0.0, 0.0]);
    }

    #[test]
    fn header_and_kind_are_checked_first() {
        let mut req = CommandRequest::new(CommandKind::Stop, 1);
        assert_eq!(req.validate(), Ok(Command::Stop));
        req.kind = 77;
        assert_eq!(
            req.validate().unwrap_err().reason,
            RejectReason::UnknownCommand
        );
        req.header.magic = MAGIC.swap_bytes();
        assert_eq!(req.validate().unwrap_err().reason, RejectReason::BadMagic);
    }

    #[test]
    fn reply_round_trips_its_outcome() {
        assert_eq!(CommandReply::accepted(1, 2, 3).outcome(), Ok(()));
        let r = Rejection::at(RejectReason::Unreachable, 4);
        assert_eq!(CommandReply::rejected(1, r, 3).outcome(), Err(r));
        let r = Rejection::new(RejectReason::Estopped);
        assert_eq!(CommandReply::rejected(1, r, 3).outcome(), Err(r));
    }

    #[test]
    fn every_reason_has_a_distinct_code_and_name() {
        for (i, a) in RejectReason::ALL.iter().enumerate() {
            assert_eq!(RejectReason::from_code(a.code()), Some(*a));
            for b in &RejectReason::ALL[i + 1..] {
                assert_ne!(a.code(), b.code());
                assert_ne!(a.name(), b.name());
            }
        }
        assert_eq!(RejectReason::from_code(0), None);
    }
}

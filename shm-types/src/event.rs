//! Goal life-cycle events on `<prefix>/goal_events`.

use crate::{Header, Joints, wire_enum};
use iceoryx2::prelude::ZeroCopySend;

wire_enum! {
    /// What happened to a goal.
    GoalEventKind {
        /// The goal was accepted and starts this cycle.
        Started = 1 => "started",
        /// The goal's last waypoint was reached at rest.
        Finished = 2 => "finished",
        /// The goal ended before its last waypoint; see [`AbortReason`].
        Aborted = 3 => "aborted",
    }
}

wire_enum! {
    /// Why a goal was aborted.
    AbortReason {
        /// Not aborted.
        None = 0 => "none",
        /// A `stop` command.
        Stopped = 1 => "stopped",
        /// An `estop` command.
        Estopped = 2 => "estopped",
        /// The daemon faulted.
        Fault = 3 => "fault",
        /// A newer goal replaced it.
        Preempted = 4 => "preempted",
        /// The path left the arm's reach between waypoints.
        Unreachable = 5 => "unreachable",
        /// The daemon is shutting down.
        Shutdown = 6 => "shutdown",
    }
}

/// One goal event.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[type_name("mimic::GoalEvent.v3")]
#[repr(C)]
pub struct GoalEvent {
    /// Magic and version.
    pub header: Header,
    /// [`GoalEventKind`] code.
    pub kind: u32,
    /// [`AbortReason`] code.
    pub reason: u32,
    /// The goal.
    pub goal_id: u64,
    /// The request that started the goal.
    pub request_id: u64,
    /// Cycle the event happened at.
    pub cycle: u64,
    /// Control time, seconds.
    pub time_s: f64,
    /// Measured joints at the event, rad.
    pub joints: Joints,
    /// End-effector position at the event, metres.
    pub ee: [f64; 3],
}

// Layout is part of the contract: no padding, 8-byte alignment.
const _: () = assert!(core::mem::size_of::<GoalEvent>() == 120);
const _: () = assert!(core::mem::align_of::<GoalEvent>() == 8);

impl GoalEvent {
    /// The kind, or `None` for an unknown code.
    pub fn kind(&self) -> Option<GoalEventKind> {
        GoalEventKind::from_code(self.kind)
    }

    /// The abort reason, or `None` for an unknown code.
    pub fn reason(&self) -> Option<AbortReason> {
        AbortReason::from_code(self.reason)
    }
}

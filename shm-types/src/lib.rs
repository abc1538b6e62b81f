//! The mimic wire contract.
//!
//! Every payload that crosses shared memory between `mimicd` and its clients is
//! defined here: plain, fixed-size `#[repr(C)]` structs that carry a
//! [`MAGIC`] number and a [`VERSION`], so that C, C++ and Python clients
//! (through iceoryx2's bindings) can speak the same contract. Enumerations travel
//! as `u32` codes, never as Rust enums, because a peer may write any bit pattern:
//! each code has a `from_code` that rejects unknown values.
//!
//! Everything a peer controls is validated here ([`CommandRequest::validate`]),
//! and the pure functions that define what a payload *means* live here too
//! ([`dct`], [`reference`](mod@reference)), so that every client decodes a DCT goal and
//! follows a waypoint goal's reference path exactly as the daemon does.
//!
//! ```
//! use mimic_shm_types::{CommandRequest, GoalSpace, Command};
//!
//! // A plane move through two waypoints, 2 seconds in all.
//! let req = CommandRequest::plane_move(7, 2.0, &[[0.6, 0.1], [0.7, -0.1]]).unwrap();
//! match req.validate() {
//!     Ok(Command::Move(goal)) => {
//!         assert_eq!(goal.space, GoalSpace::Plane);
//!         assert_eq!(goal.waypoint_count(), 2);
//!     }
//!     other => panic!("unexpected {other:?}"),
//! }
//! ```
#![deny(missing_docs)]

use iceoryx2::prelude::ZeroCopySend;

pub mod camera;
pub mod command;
pub mod dct;
pub mod event;
pub mod goal;
pub mod journal;
pub mod reference;
pub mod reject;
pub mod scene;
pub mod services;
pub mod state;
pub mod udp;

pub use camera::{FrameFormat, FrameHeader, PointStatus};
pub use command::{Command, CommandKind, CommandReply, CommandRequest, ReplyStatus};
pub use event::{AbortReason, GoalEvent, GoalEventKind};
pub use goal::{GoalForm, GoalSpace, MotionGoal, ValidGoal};
pub use journal::{CommandRecord, ConfigSample};
pub use reference::ReferencePath;
pub use reject::{RejectReason, Rejection};
pub use scene::{MAX_OBSTACLES, Obstacle, SceneSample};
pub use state::{BackendCode, FaultCode, LimitSet, LinkSample, LinkState, Mode, StateSample};

/// Magic number at the start of every payload: ASCII `MIMC`, little-endian.
pub const MAGIC: u32 = u32::from_le_bytes(*b"MIMC");
/// Version of the wire contract. Bumped on any change of layout or meaning;
/// every payload's `#[type_name]` carries it (`mimic::StateSample.v3`), so
/// that a client of another version cannot even open the services.
///
/// Version 3 added [`StateSample::link`] ([`LinkSample`]: the backend's link
/// to the arm and the arm's status bits), 664 bytes instead of 576.
pub const VERSION: u32 = 3;
/// Number of joints of the arm.
pub const NUM_JOINTS: usize = 6;
/// Largest number of waypoints in one goal (and of samples a DCT goal decodes to).
pub const MAX_WAYPOINTS: usize = 256;
/// Largest number of DCT coefficients per axis in one goal.
pub const MAX_DCT_COEFFS: usize = 64;
/// Longest accepted goal duration, seconds.
pub const MAX_DURATION_S: f64 = 3600.0;
/// Largest magnitude of a plane coordinate accepted on the wire, metres. The
/// arm's reach is about one metre; anything beyond this is certainly a bug.
pub const MAX_PLANE_COORD_M: f64 = 10.0;
/// Largest magnitude of a joint value accepted on the wire, radians.
pub const MAX_JOINT_RAD: f64 = 4.0 * core::f64::consts::PI;

/// Joint vector: six values, radians (or rad/s, rad/s², rad/s³ by context).
pub type Joints = [f64; NUM_JOINTS];

/// The common first fields of every payload.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ZeroCopySend)]
#[repr(C)]
pub struct Header {
    /// Must equal [`MAGIC`].
    pub magic: u32,
    /// Must equal [`VERSION`].
    pub version: u32,
}

impl Header {
    /// The header of this contract version.
    pub const CURRENT: Header = Header {
        magic: MAGIC,
        version: VERSION,
    };

    /// Checks magic and version.
    pub fn check(&self) -> Result<(), RejectReason> {
        if self.magic != MAGIC {
            return Err(RejectReason::BadMagic);
        }
        if self.version != VERSION {
            return Err(RejectReason::BadVersion);
        }
        Ok(())
    }
}

/// Declares a `u32`-coded wire enumeration with `code()`, `from_code()`,
/// `name()` and `Display`.
macro_rules! wire_enum {
    (
        $(#[$meta:meta])*
        $name:ident { $( $(#[$vmeta:meta])* $variant:ident = $code:expr => $text:expr ),+ $(,)? }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        pub enum $name {
            $( $(#[$vmeta])* $variant ),+
        }

        impl $name {
            /// Every variant, in code order.
            pub const ALL: &'static [$name] = &[$($name::$variant),+];

            /// The code this variant travels as.
            pub const fn code(self) -> u32 {
                match self { $($name::$variant => $code),+ }
            }

            /// Decodes a code a peer sent; `None` for an unknown code.
            pub const fn from_code(code: u32) -> Option<Self> {
                match code { $($code => Some($name::$variant),)+ _ => None }
            }

            /// Stable lower-case name (used in JSON and logs).
            pub const fn name(self) -> &'static str {
                match self { $($name::$variant => $text),+ }
            }
        }

        impl core::fmt::Display for $name {
            fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
                f.write_str(self.name())
            }
        }
    };
}
pub(crate) use wire_enum;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn magic_is_ascii_mimc() {
        assert_eq!(&MAGIC.to_le_bytes(), b"MIMC");
    }

    #[test]
    fn header_check_rejects_wrong_magic_and_version() {
        assert_eq!(Header::CURRENT.check(), Ok(()));
        let mut h = Header::CURRENT;
        h.magic ^= 1;
        assert_eq!(h.check(), Err(RejectReason::BadMagic));
        let mut h = Header::CURRENT;
        h.version += 1;
        assert_eq!(h.check(), Err(RejectReason::BadVersion));
    }
}

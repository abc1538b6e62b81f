//! What setting up the daemon's shared-memory ports shares between the
//! command, state and journal ports ([`crate::ipc`]) and the camera's
//! ([`crate::camera`]): the setup error and the journal's back-pressure
//! policy. A leaf module, so that neither of the two imports the other's.

use std::time::Duration;

use iceoryx2::port::{BackpressureAction, BackpressureInfo};

/// Setup failures of [`DaemonPorts::open`](crate::ipc::DaemonPorts::open) and the camera service.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum IpcError {
    /// The prefix is not a valid service prefix.
    #[error("invalid prefix '{prefix}': {reason}")]
    BadPrefix {
        /// The offending prefix.
        prefix: String,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// The iceoryx2 node could not be created.
    #[error(
        "could not create the iceoryx2 node '{node}': {cause:?} (check that /tmp/iceoryx2 and /dev/shm are writable by this user)"
    )]
    Node {
        /// Node name.
        node: &'static str,
        /// iceoryx2's reason.
        cause: iceoryx2::node::NodeCreationFailure,
    },
    /// Another live daemon already serves this prefix.
    #[error(
        "another mimicd{pid} is already running with prefix '{prefix}': stop it, or start this one with a different --prefix",
        pid = match .pid { Some(p) => format!(" (pid {p})"), None => String::new() }
    )]
    PrefixInUse {
        /// The prefix.
        prefix: String,
        /// Process id of the other daemon, if it could be read.
        pid: Option<i32>,
    },
    /// A service exists with a layout or settings this daemon cannot use.
    #[error(
        "service '{service}' exists but is incompatible ({cause}); it was created by a different mimic version or port configuration: stop every mimic process using prefix '{prefix}' (or run `iox2 service list`) and start again, or use another --prefix"
    )]
    Incompatible {
        /// The service name.
        service: String,
        /// The prefix.
        prefix: String,
        /// iceoryx2's reason.
        cause: String,
    },
    /// A service could not be opened or created.
    #[error("could not open or create service '{service}': {cause}")]
    Service {
        /// The service name.
        service: String,
        /// iceoryx2's reason and a hint.
        cause: String,
    },
    /// A port could not be created on a service.
    #[error("could not create the {port} port of service '{service}': {cause}")]
    Port {
        /// The service name.
        service: String,
        /// Which port.
        port: &'static str,
        /// iceoryx2's reason.
        cause: String,
    },
}

/// What a journal (or camera) publisher does when a subscriber's buffer is full.
///
/// The journal services never overflow: a recorder sees every sample or a gap in
/// the cycle numbers, never a silently replaced one. Under the virtual clock the
/// publisher waits for the subscriber (up to `hold`; simulated time is not real
/// time, so a recorder slows the daemon down rather than losing data); under the
/// real-time clock it never waits and the slow subscriber loses the sample. A
/// subscriber that made the publisher wait a whole `hold` (it is stuck or dead)
/// loses samples without waiting for [`STALL_PENALTY`], then gets another chance.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct JournalPolicy {
    /// Longest wait for one subscriber and sample; `None`: never wait.
    pub hold: Option<Duration>,
}

/// How long a subscriber that stalled a whole hold is skipped without waiting.
pub const STALL_PENALTY: Duration = Duration::from_secs(5);
/// Sleep between delivery retries while holding.
const HOLD_RETRY_SLEEP: Duration = Duration::from_micros(50);

impl JournalPolicy {
    /// The policy for the virtual clock: wait up to 2 s.
    pub const VIRTUAL: JournalPolicy = JournalPolicy {
        hold: Some(Duration::from_secs(2)),
    };
    /// The policy for the real-time clock: never wait.
    pub const REALTIME: JournalPolicy = JournalPolicy { hold: None };

    /// The iceoryx2 back-pressure handler for this policy.
    pub fn handler(self) -> impl Fn(&BackpressureInfo) -> BackpressureAction + Send + 'static {
        let stalled: std::sync::Mutex<Option<(u128, std::time::Instant)>> =
            std::sync::Mutex::new(None);
        move |info: &BackpressureInfo| {
            let Some(hold) = self.hold else {
                return BackpressureAction::DiscardData;
            };
            let now = std::time::Instant::now();
            let Ok(mut stalled) = stalled.lock() else {
                return BackpressureAction::DiscardData;
            };
            if let Some((port, until)) = *stalled
                && port == info.receiver_port_id
                && now < until
            {
                return BackpressureAction::DiscardData;
            }
            if info.elapsed_time >= hold {
                *stalled = Some((info.receiver_port_id, now + STALL_PENALTY));
                return BackpressureAction::DiscardData;
            }
            drop(stalled);
            std::thread::sleep(HOLD_RETRY_SLEEP);
            BackpressureAction::Retry
        }
    }
}

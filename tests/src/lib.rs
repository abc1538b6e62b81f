//! Helpers for the hardware-in-the-loop tests: start a real `mimicd --backend
//! sim --clock virtual` on a unique prefix and talk to it through iceoryx2
//! exactly as any client would, with [`mimic_client::Client`].
//!
//! - [`Daemon`] is one `mimicd` process: [`Daemon::start`] finds (or builds)
//!   the binary, spawns it with its stderr in a log file under
//!   [`std::env::temp_dir`], and returns once a client can connect; dropping it
//!   sends SIGTERM and, 3 s later, SIGKILL.
//! - [`LimitAudit`] checks a stream of state samples against the limits the
//!   samples carry, including finite differences of consecutive setpoints.
//! - [`send_ok`], [`run_goal`], [`wait_state`] and [`state_at_or_after`] are
//!   the waits every test needs, each with a timeout.
//! - [`Proxy`] is a fault-injecting UDP proxy between `mimicd --backend udp`
//!   and an arm: seeded drops, delays, duplicates, reorders, replays and
//!   corruption, and link cuts.
//! - [`ChildProcess`] re-executes the current test binary in a "child mode"
//!   (one `#[test]` function that does nothing unless an environment variable
//!   is set) and waits for it to print a `READY` line.
//!
//! Nothing here panics: every failure is a [`HarnessError`] whose message
//! says what happened and where the daemon's log is. Its `Debug` prints the
//! same message, so `.unwrap()` in a test reads well.
//!
//! ```no_run
//! use std::time::Duration;
//! use mimic_shm_types::{CommandRequest, GoalEventKind};
//! use mimic_tests::{Daemon, run_goal};
//!
//! let daemon = Daemon::start("doc_example").unwrap();
//! let mut client = daemon.client().unwrap();
//! let id = client.next_request_id();
//! let req = CommandRequest::plane_move(id, 1.0, &[[0.70, 0.10]]).unwrap();
//! let run = run_goal(&mut client, &req, Duration::from_secs(30)).unwrap();
//! assert_eq!(run.end.kind(), Some(GoalEventKind::Finished));
//! ```

use std::fmt;
use std::fs::File;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, ExitStatus};
use std::time::{Duration, Instant};

use mimic_client::ClientError;
use mimic_shm_types::Rejection;

mod audit;
mod binary;
mod child;
mod daemon;
pub mod proxy;
mod wait;

pub use audit::{LimitAudit, POSITION_TOLERANCE, RELATIVE_TOLERANCE};
pub use binary::{learner_binary, mimic_binary, mimicd_binary};
pub use child::ChildProcess;
pub use daemon::{Daemon, unique_prefix};
pub use proxy::{FaultSchedule, Jitter, LinkFaults, Proxy, ProxyConfig, ProxyStats};
pub use wait::{
    GoalRun, is_mode, max_setpoint_speed, plane_distance, run_goal, send_ok, setpoint_at_rest,
    state_at_or_after, wait_state,
};

/// Longest wait for a started daemon to accept a client.
pub const START_TIMEOUT: Duration = Duration::from_secs(10);
/// Longest wait for a command reply.
pub const REPLY_TIMEOUT: Duration = Duration::from_secs(5);
/// Longest wait for a goal to end (virtual time runs far faster than this).
pub const GOAL_TIMEOUT: Duration = Duration::from_secs(30);
/// Longest wait for a daemon to exit after SIGTERM.
pub const EXIT_TIMEOUT: Duration = Duration::from_secs(10);
/// Grace period between SIGTERM and SIGKILL when a [`Daemon`] is dropped.
pub const DROP_GRACE: Duration = Duration::from_secs(3);
/// Longest a build of `mimicd` by the harness may take.
pub(crate) const BUILD_TIMEOUT: Duration = Duration::from_secs(900);
/// How much of a log file an error message quotes.
const LOG_TAIL_BYTES: u64 = 2000;

/// Failures of the harness. The message names the daemon's log file where
/// there is one.
#[non_exhaustive]
pub enum HarnessError {
    /// The `mimicd` binary could not be found or built.
    Binary(String),
    /// `mimicd` could not be spawned.
    Spawn {
        /// The binary.
        binary: PathBuf,
        /// Why.
        cause: std::io::Error,
    },
    /// The daemon did not accept a client in time.
    NotReady {
        /// The prefix.
        prefix: String,
        /// The daemon's log.
        log: PathBuf,
        /// How long the harness waited.
        after: Duration,
        /// The last connect error.
        last_error: String,
    },
    /// The daemon exited while the harness waited for it.
    Exited {
        /// The prefix.
        prefix: String,
        /// The daemon's log.
        log: PathBuf,
        /// How it exited.
        status: ExitStatus,
        /// The end of its log.
        log_tail: String,
    },
    /// A client call failed.
    Client(ClientError),
    /// A command was rejected where the test expected it to be accepted.
    Rejected {
        /// The request id.
        request_id: u64,
        /// The daemon's reason.
        rejection: Rejection,
    },
    /// Something the test waited for did not happen in time.
    Timeout {
        /// What was awaited, and what was last seen.
        what: String,
        /// The timeout.
        after: Duration,
    },
    /// Any other operating-system failure (signals, waiting, files).
    Io {
        /// What the harness was doing.
        what: String,
        /// Why it failed.
        cause: std::io::Error,
    },
}

impl fmt::Display for HarnessError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            HarnessError::Binary(msg) => write!(f, "mimicd binary: {msg}"),
            HarnessError::Spawn { binary, cause } => {
                write!(f, "could not spawn {}: {cause}", binary.display())
            }
            HarnessError::NotReady {
                prefix,
                log,
                after,
                last_error,
            } => write!(
                f,
                "mimicd on prefix '{prefix}' accepted no client within {after:?} (last error: {last_error}); its log is {}",
                log.display()
            ),
            HarnessError::Exited {
                prefix,
                log,
                status,
                log_tail,
            } => write!(
                f,
                "mimicd on prefix '{prefix}' exited with {status}; its log is {}; it ends with:\n{log_tail}",
                log.display()
            ),
            HarnessError::Client(e) => write!(f, "client: {e}"),
            HarnessError::Rejected {
                request_id,
                rejection,
            } => write!(
                f,
                "request {request_id} was rejected ({}): {rejection}",
                rejection.reason
            ),
            HarnessError::Timeout { what, after } => {
                write!(f, "timed out after {after:?} waiting for {what}")
            }
            HarnessError::Io { what, cause } => write!(f, "{what}: {cause}"),
        }
    }
}

/// Prints the message, so that `.unwrap()` in a test shows it readably.
impl fmt::Debug for HarnessError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Display::fmt(self, f)
    }
}

impl std::error::Error for HarnessError {}

impl From<ClientError> for HarnessError {
    fn from(e: ClientError) -> Self {
        HarnessError::Client(e)
    }
}

/// The last [`LOG_TAIL_BYTES`] of a file, or a note why it cannot be read.
pub(crate) fn log_tail(path: &Path) -> String {
    let mut text = String::new();
    let read = File::open(path).and_then(|mut f| {
        let len = f.metadata()?.len();
        let skip = len.saturating_sub(LOG_TAIL_BYTES);
        std::io::copy(&mut (&mut f).take(skip), &mut std::io::sink())?;
        f.read_to_string(&mut text)
    });
    match read {
        Ok(_) if text.is_empty() => "(empty)".into(),
        Ok(_) => text,
        Err(e) => format!("(cannot read {}: {e})", path.display()),
    }
}

/// Polls `child` until it exits or `timeout` passes (`Ok(None)`).
pub(crate) fn wait_child(
    child: &mut Child,
    timeout: Duration,
) -> std::io::Result<Option<ExitStatus>> {
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait()? {
            return Ok(Some(status));
        }
        if start.elapsed() >= timeout {
            return Ok(None);
        }
        std::thread::sleep(Duration::from_millis(5));
    }
}

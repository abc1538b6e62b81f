//! Failures of the client handles ([`Client`](crate::Client) and the stream
//! handles of [`crate::streams`]), shared by both so that neither imports the
//! other's.

use std::time::Duration;

use mimic_shm_types::RejectReason;

/// Failures of the client handle.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ClientError {
    /// No live daemon serves the prefix.
    #[error(
        "no mimicd is running with prefix '{prefix}' (start one with: mimicd --prefix {prefix})"
    )]
    NoDaemon {
        /// The prefix.
        prefix: String,
    },
    /// The prefix is not a valid service prefix.
    #[error("invalid prefix '{prefix}': {reason}")]
    BadPrefix {
        /// The offending prefix.
        prefix: String,
        /// What is wrong with it.
        reason: &'static str,
    },
    /// Nothing arrived in time.
    #[error("timed out after {after:?} waiting for {what}")]
    Timeout {
        /// What was awaited.
        what: &'static str,
        /// The timeout.
        after: Duration,
    },
    /// The daemon's port limits are reached.
    #[error(
        "too many clients on prefix '{prefix}' ({what}): close some, or restart the daemon with larger port limits"
    )]
    TooManyClients {
        /// The prefix.
        prefix: String,
        /// Which limit.
        what: String,
    },
    /// The daemon speaks a different contract or uses other service settings.
    #[error(
        "service '{service}' is incompatible with this client ({cause}): build the client against the daemon's mimic-shm-types"
    )]
    Incompatible {
        /// The service name.
        service: String,
        /// iceoryx2's reason.
        cause: String,
    },
    /// A reply that does not answer the request or is malformed.
    #[error("bad reply from mimicd: {0}")]
    BadReply(String),
    /// A state sample or goal event with a wrong magic number or version.
    #[error("malformed message on '{service}': {reason}")]
    BadMessage {
        /// The service name.
        service: String,
        /// What is wrong.
        reason: RejectReason,
    },
    /// Any other iceoryx2 failure, with context.
    #[error("iceoryx2: {0}")]
    Ipc(String),
}

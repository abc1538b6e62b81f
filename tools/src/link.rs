//! The connection to a daemon and the pieces every command shares: timeouts,
//! request ids, and reading a reply's outcome.

use std::time::Duration;

use anyhow::Context;
use mimic_client::Client;
use mimic_shm_types::Rejection;
use mimic_shm_types::command::CommandReply;
use mimic_shm_types::{CommandRequest, Joints, StateSample};

use crate::json::Reason;

/// Longest wait for a command reply.
pub const REPLY_TIMEOUT: Duration = Duration::from_secs(3);
/// Longest wait for the first state sample after connecting.
pub const STATE_TIMEOUT: Duration = Duration::from_secs(3);

/// Connects to the daemon of `prefix`. The error is the client's own message
/// (e.g. "no mimicd is running with prefix 'x' ...").
pub fn connect(prefix: &str) -> anyhow::Result<Client> {
    Ok(Client::connect(prefix)?)
}

/// The newest state sample.
pub fn latest(client: &mut Client) -> anyhow::Result<StateSample> {
    client
        .latest_state(STATE_TIMEOUT)
        .context("reading the daemon's state")
}

/// Sends `req` and returns the reply.
pub fn send(client: &mut Client, req: &CommandRequest) -> anyhow::Result<CommandReply> {
    client
        .request(req, REPLY_TIMEOUT)
        .context("sending the command")
}

/// The reason fields of a rejection.
pub fn rejection_reason(r: &Rejection) -> Reason {
    Reason {
        name: Some(r.reason.name()),
        text: Some(r.reason.describe().to_owned()),
        index: r.index,
    }
}

/// `rejected: unreachable (a plane waypoint is out of ...; index 2)`.
pub fn rejection_text(r: &Rejection) -> String {
    match r.index {
        Some(i) => format!(
            "{} ({}; at index {i})",
            r.reason.name(),
            r.reason.describe()
        ),
        None => format!("{} ({})", r.reason.name(), r.reason.describe()),
    }
}

/// Joints in degrees, fixed width.
pub fn degrees(q: &Joints) -> String {
    q.iter()
        .map(|v| format!("{:8.2}", v.to_degrees()))
        .collect::<Vec<_>>()
        .join("")
}

/// `(x, y, z)` in metres with 4 decimals.
pub fn point(p: &[f64; 3]) -> String {
    format!("({:.4}, {:.4}, {:.4})", p[0], p[1], p[2])
}

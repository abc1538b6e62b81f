//! What both sides of the shared memory must agree on, beyond the payload
//! types of `mimic_shm_types`: the iceoryx2 node names, the event ids on
//! `<p>/wake`, the port settings a client relies on, and the iceoryx2 service
//! and node names built from them.
//!
//! `mimicd` builds its services from these constants and the clients of this
//! crate open them with the same ones; a client in another language takes
//! its values from here.

use iceoryx2::prelude::*;
use mimic_shm_types::services;

/// Name of the daemon's iceoryx2 node (clients use [`CLIENT_NODE_NAME`]).
pub const DAEMON_NODE_NAME: &str = "mimicd";
/// Name of a client's iceoryx2 node.
pub const CLIENT_NODE_NAME: &str = "mimic-client";
/// Name of the daemon's camera thread's iceoryx2 node.
pub const CAMERA_NODE_NAME: &str = "mimicd-camera";

/// Event id notified on `<p>/wake` after a goal event was published.
pub const WAKE_GOAL_EVENT: EventId = EventId::new(1);
/// Event id notified on `<p>/wake` after command replies were sent.
pub const WAKE_REPLY: EventId = EventId::new(2);
/// Event id iceoryx2 notifies on `<p>/wake` when the daemon's notifier is dropped
/// (clean exit) or its dead node is cleaned up (crash).
pub const WAKE_DAEMON_GONE: EventId = EventId::new(3);
/// Largest event id used on `<p>/wake`.
pub const WAKE_MAX_EVENT_ID: usize = 3;

/// Borrowed samples per subscriber: a client holds at most one at a time.
pub const SUBSCRIBER_BORROWED: usize = 2;
/// Requests one client may have outstanding at once on `<p>/command`
/// (scheduled commands wait in the daemon with their request open).
pub const MAX_ACTIVE_REQUESTS_PER_CLIENT: usize = 8;
/// Frames a `<p>/camera` subscriber's buffer holds: 320 ms at 25 Hz, the
/// stall a reader may have under the real-time clock before it loses a frame.
pub const CAMERA_BUFFER: usize = 8;
/// Subscribers `<p>/camera` admits (e.g. a recorder, a tracker and a
/// learner). Shared memory grows with buffer x subscribers x frame (about
/// 36 MB at 800x600).
pub const CAMERA_SUBSCRIBERS: usize = 3;

/// Builds `<prefix>/<service>` as an iceoryx2 service name; returns the text
/// too, for messages.
pub fn service_name(prefix: &str, service: &str) -> Result<(String, ServiceName), String> {
    let text = services::name(prefix, service);
    match ServiceName::new(&text) {
        Ok(name) => Ok((text, name)),
        Err(e) => Err(format!(
            "'{text}' is not a valid iceoryx2 service name: {e:?}"
        )),
    }
}

/// The iceoryx2 node name `name` (one of the node names above).
pub fn node_name(name: &'static str) -> Result<NodeName, String> {
    NodeName::new(name).map_err(|e| format!("'{name}' is not a valid node name: {e:?}"))
}

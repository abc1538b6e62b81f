//! The names and ids both sides of the shared memory agree on: the daemon's
//! and the clients' iceoryx2 node names, the event ids on `<p>/wake`, and the
//! iceoryx2 service and node names built from them. A leaf module: the
//! daemon's ports ([`crate::ipc`]), its camera ([`crate::camera`]) and the
//! client handles ([`crate::client`], [`crate::streams`]) all use it.

use iceoryx2::prelude::*;
use mimic_shm_types::services;

/// Name of the daemon's iceoryx2 node (clients use [`CLIENT_NODE_NAME`]).
pub const DAEMON_NODE_NAME: &str = "mimicd";
/// Name of a client's iceoryx2 node.
pub const CLIENT_NODE_NAME: &str = "mimic-client";

/// Event id notified on `<p>/wake` after a goal event was published.
pub const WAKE_GOAL_EVENT: EventId = EventId::new(1);
/// Event id notified on `<p>/wake` after command replies were sent.
pub const WAKE_REPLY: EventId = EventId::new(2);
/// Event id iceoryx2 notifies on `<p>/wake` when the daemon's notifier is dropped
/// (clean exit) or its dead node is cleaned up (crash).
pub const WAKE_DAEMON_GONE: EventId = EventId::new(3);

/// Largest event id used on `<p>/wake`.
pub(crate) const WAKE_MAX_EVENT_ID: usize = 3;

/// Builds `<prefix>/<service>` as an iceoryx2 service name.
pub(crate) fn service_name(prefix: &str, service: &str) -> Result<(String, ServiceName), String> {
    let text = services::name(prefix, service);
    match ServiceName::new(&text) {
        Ok(name) => Ok((text, name)),
        Err(e) => Err(format!(
            "'{text}' is not a valid iceoryx2 service name: {e:?}"
        )),
    }
}

/// The iceoryx2 node name `name` (a compile-time constant of this module).
pub(crate) fn node_name(name: &'static str) -> Result<NodeName, String> {
    NodeName::new(name).map_err(|e| format!("'{name}' is not a valid node name: {e:?}"))
}

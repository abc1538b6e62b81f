//! Whether a daemon serves a prefix: the command service's port factory and
//! the check that a live `mimicd` node serves it, shared by the client
//! handle and the stream handles, and the same check without a node of
//! one's own ([`daemon_alive`], [`live_daemon_pid`]).

use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::request_response;
use mimic_shm_types::{CommandReply, CommandRequest};

use mimic_shm_types::services;

use crate::contract::{DAEMON_NODE_NAME, service_name};

/// The command service as a client opens it.
pub(crate) type CommandService =
    request_response::PortFactory<ipc::Service, CommandRequest, (), CommandReply, ()>;

/// True if the command service has a server and a live node named
/// [`DAEMON_NODE_NAME`] (a node another user owns counts as live). Reads the
/// service's node list; cleans nothing, so it never races other cleaners.
pub(crate) fn daemon_serves(service: &CommandService) -> bool {
    if service.dynamic_config().number_of_servers() == 0 {
        return false;
    }
    let mut alive = false;
    let listed = service.nodes(|state| {
        alive = match &state {
            NodeState::Alive(view) => view
                .details()
                .as_ref()
                .is_some_and(|d| d.name().as_str() == DAEMON_NODE_NAME),
            NodeState::Inaccessible(_) => true,
            NodeState::Dead(_) | NodeState::Undefined(_) => false,
        };
        if alive {
            CallbackProgression::Stop
        } else {
            CallbackProgression::Continue
        }
    });
    // If the list cannot be read, trust the server count.
    alive || listed.is_err()
}

/// Process id of a live daemon node registered with `<prefix>/command`, found
/// without creating a node. `Some(None)` if a live daemon exists but its pid is
/// unreadable (another user); `None` if there is none.
pub fn live_daemon_pid(prefix: &str) -> Option<Option<i32>> {
    let (_, name) = service_name(prefix, services::COMMAND).ok()?;
    let details = ipc::Service::details(
        &name,
        Config::global_config(),
        MessagingPattern::RequestResponse,
    )
    .ok()??;
    let nodes = details.dynamic_details?.nodes;
    nodes.iter().find_map(|state| match state {
        NodeState::Alive(view) => match view.details() {
            Some(d) if d.name().as_str() == DAEMON_NODE_NAME => Some(Some(d.process_id().value())),
            Some(_) => None,
            None => Some(None),
        },
        // Owned by another user: may well be a daemon.
        NodeState::Inaccessible(_) => Some(None),
        NodeState::Dead(_) | NodeState::Undefined(_) => None,
    })
}

/// Whether a live `mimicd` serves `prefix`. Creates no node and cleans nothing,
/// so it is cheap enough for a CLI's `status`, but it does allocate.
pub fn daemon_alive(prefix: &str) -> bool {
    live_daemon_pid(prefix).is_some()
}

//! Whether a daemon serves a prefix: the command service's port factory and
//! the check that a live `mimicd` node serves it, shared by the client
//! handle and the stream handles.

use iceoryx2::node::NodeView;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::request_response;
use mimic_shm_types::{CommandReply, CommandRequest};

use crate::names::DAEMON_NODE_NAME;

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

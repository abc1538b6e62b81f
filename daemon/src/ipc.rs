//! The daemon's side of the wire: the iceoryx2 ports `mimicd` owns.
//!
//! [`DaemonPorts::open`] creates (or, after a crash, re-opens) the services of
//! one prefix (see [`mimic_shm_types::services`]):
//!
//! | service              | pattern           | daemon port | notes                                     |
//! |----------------------|-------------------|-------------|-------------------------------------------|
//! | `<p>/command`        | request-response  | server      | `max_servers(1)`: one daemon per prefix   |
//! | `<p>/state`          | publish-subscribe | publisher   | overwrite oldest, never blocks the loop   |
//! | `<p>/goal_events`    | publish-subscribe | publisher   | deep subscriber buffer, overwrite oldest  |
//! | `<p>/wake`           | event             | notifier    | [`WAKE_GOAL_EVENT`], [`WAKE_REPLY`]       |
//! | `<p>/scene`          | publish-subscribe | publisher   | history 1: a late subscriber gets the scene |
//! | `<p>/config`         | publish-subscribe | publisher   | history 1: the effective configuration    |
//! | `<p>/journal/state`, `/journal/events`, `/journal/commands` | publish-subscribe | publisher | no overflow: see [`JournalPolicy`] |
//!
//! The camera's `<p>/camera` is opened by the camera thread ([`crate::camera`]).
//!
//! Everything per cycle ([`DaemonPorts::serve_commands`], [`DaemonPorts::publish_state`],
//! [`DaemonPorts::publish_event`]) is non-blocking, never panics and reports failures
//! only through the `Copy` counters of [`IpcCounters`]. Setup ([`DaemonPorts::open`])
//! reports [`IpcError`]s that name the service and say what to do.
//!
//! The ports use `ipc::Service`, whose ports are single-threaded (`!Send`): open
//! `DaemonPorts` on the thread that runs the control loop.
//!
//! Allocation (measured in `tests/ipc_roundtrip.rs`): polling for commands when
//! none is pending allocates nothing; iceoryx2 0.10 itself allocates and frees
//! one small reference-counted block per loaned sample (`publish_state`,
//! `publish_event`) and two per served request; a peer connecting makes the
//! next call on that service allocate while it sets up the connection.

use core::fmt;
use std::time::Duration;

use iceoryx2::node::CleanupState;
use iceoryx2::port::notifier::{Notifier, NotifierNotifyError};
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::server::Server;
use iceoryx2::port::{LoanError, ReceiveError, SendError};
use iceoryx2::prelude::*;
use iceoryx2::service::builder::event::{EventOpenError, EventOpenOrCreateError};
use iceoryx2::service::builder::publish_subscribe::{
    PublishSubscribeOpenError, PublishSubscribeOpenOrCreateError,
};
use iceoryx2::service::builder::request_response::{
    RequestResponseOpenError, RequestResponseOpenOrCreateError,
};
use iceoryx2::service::port_factory::request_response;
use iceoryx2::service::port_factory::server::ServerCreateError;
use mimic_shm_types::services::{self, check_prefix};

pub use crate::ipc_setup::{IpcError, JournalPolicy, STALL_PENALTY};
use mimic_client::contract::{
    DAEMON_NODE_NAME, MAX_ACTIVE_REQUESTS_PER_CLIENT, SUBSCRIBER_BORROWED, WAKE_DAEMON_GONE,
    WAKE_GOAL_EVENT, WAKE_MAX_EVENT_ID, WAKE_REPLY, node_name, service_name,
};
use mimic_client::liveness::live_daemon_pid;

mod open;
use mimic_shm_types::{
    CommandRecord, CommandReply, CommandRequest, ConfigSample, GoalEvent, SceneSample, StateSample,
};
use open::{PubSub, open_command_server, open_publisher, open_publishers, open_wake_notifier};

/// How long a cleanup waits for another process that is cleaning the same dead node.
const CLEANUP_WAIT: Duration = Duration::from_millis(500);

/// Sizes of the daemon's services. The first daemon on a prefix fixes them; a
/// restarted daemon must use the same values while clients keep the services alive.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct PortConfig {
    /// Largest state buffer a subscriber can ask for (a client's `drain_states`
    /// holds up to this many cycles, 1024 ≈ 1 s at 1 kHz).
    pub state_buffer: usize,
    /// Largest number of command clients at once.
    pub max_clients: usize,
    /// Largest number of subscribers per publish-subscribe service (and of
    /// listeners on `<p>/wake`).
    pub max_subscribers: usize,
    /// Goal-event buffer per subscriber: events a client may fall behind by
    /// before the oldest is overwritten.
    pub event_buffer: usize,
    /// Largest journal state buffer a subscriber can ask for (4096 ≈ 4 s at
    /// 1 kHz: a recorder's slack before it holds the daemon back or loses data).
    pub journal_buffer: usize,
    /// What the journal publishers do with a full subscriber.
    pub journal: JournalPolicy,
    /// Whether the daemon has a camera: then `<p>/camera` is created with the
    /// other services (the camera thread publishes on it).
    pub camera: bool,
}

impl Default for PortConfig {
    fn default() -> Self {
        PortConfig {
            state_buffer: 1024,
            max_clients: 16,
            max_subscribers: 16,
            event_buffer: 256,
            journal_buffer: 4096,
            journal: JournalPolicy::REALTIME,
            camera: false,
        }
    }
}

impl PortConfig {
    /// Nodes a service admits: the daemon, one per client, and one spare for a
    /// client that is connecting while the last one leaves.
    fn max_nodes(&self) -> usize {
        self.max_clients.max(self.max_subscribers) + 2
    }
}

/// The last failure of a per-cycle operation. `Copy`, allocation-free.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum IpcFault {
    /// Receiving a command failed.
    Receive(ReceiveError),
    /// Loaning memory for a reply or sample failed.
    Loan(LoanError),
    /// Sending a reply or sample failed.
    Send(SendError),
    /// Notifying `<p>/wake` failed.
    Notify(NotifierNotifyError),
}

impl fmt::Display for IpcFault {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            IpcFault::Receive(e) => write!(f, "receive failed: {e:?}"),
            IpcFault::Loan(e) => write!(f, "loan failed: {e:?}"),
            IpcFault::Send(e) => write!(f, "send failed: {e:?}"),
            IpcFault::Notify(e) => write!(f, "notify failed: {e:?}"),
        }
    }
}

impl std::error::Error for IpcFault {}

/// Failure counts of the per-cycle operations since [`DaemonPorts::open`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct IpcCounters {
    /// Commands handled (a reply was attempted).
    pub commands: u64,
    /// `serve_commands` could not receive.
    pub receive_errors: u64,
    /// A command reply could not be loaned or sent.
    pub send_errors: u64,
    /// A state sample or goal event could not be loaned or sent.
    pub publish_errors: u64,
    /// `<p>/wake` could not be notified.
    pub notify_errors: u64,
    /// The most recent failure, if any.
    pub last_fault: Option<IpcFault>,
}

type CommandServer = Server<ipc::Service, CommandRequest, (), CommandReply, ()>;

/// A request taken from `<p>/command`, still to be answered. It refers to
/// shared memory the client can still write: copy the payload before you
/// validate it.
#[derive(Debug)]
pub struct PendingCommand {
    active:
        iceoryx2::active_request::ActiveRequest<ipc::Service, CommandRequest, (), CommandReply, ()>,
}

impl PendingCommand {
    /// The request, in place in shared memory.
    pub fn payload(&self) -> &CommandRequest {
        self.active.payload()
    }
}
type CommandService =
    request_response::PortFactory<ipc::Service, CommandRequest, (), CommandReply, ()>;

/// The daemon's ports: its node, the command server, the state and goal-event
/// publishers and the wake notifier.
#[derive(Debug)]
pub struct DaemonPorts {
    server: CommandServer,
    command_service: CommandService,
    state: Publisher<ipc::Service, StateSample, ()>,
    events: Publisher<ipc::Service, GoalEvent, ()>,
    wake: Notifier<ipc::Service>,
    scene: Publisher<ipc::Service, SceneSample, ()>,
    config: Publisher<ipc::Service, ConfigSample, ()>,
    journal_state: Publisher<ipc::Service, StateSample, ()>,
    journal_events: Publisher<ipc::Service, GoalEvent, ()>,
    journal_commands: Publisher<ipc::Service, CommandRecord, ()>,
    _camera: Option<crate::camera::CameraService>,
    counters: IpcCounters,
    prefix: String,
    // Declared last: dropped after every port.
    node: Node<ipc::Service>,
}

impl DaemonPorts {
    /// Creates the node [`DAEMON_NODE_NAME`], removes the resources of dead nodes
    /// (a daemon or client killed with `kill -9`), then opens or creates the
    /// services of `prefix` and the daemon's ports.
    ///
    /// Fails with [`IpcError::PrefixInUse`] if a live daemon already serves
    /// `prefix` (the command service admits a single server).
    pub fn open(prefix: &str, config: &PortConfig) -> Result<Self, IpcError> {
        check_prefix(prefix).map_err(|reason| IpcError::BadPrefix {
            prefix: prefix.to_owned(),
            reason,
        })?;
        let config = PortConfig {
            state_buffer: config.state_buffer.max(1),
            max_clients: config.max_clients.max(1),
            max_subscribers: config.max_subscribers.max(1),
            event_buffer: config.event_buffer.max(1),
            journal_buffer: config.journal_buffer.max(1),
            journal: config.journal,
            camera: config.camera,
        };
        let name = node_name(DAEMON_NODE_NAME).map_err(|cause| IpcError::Service {
            service: prefix.to_owned(),
            cause,
        })?;
        let node = NodeBuilder::new()
            .name(&name)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|cause| IpcError::Node {
                node: DAEMON_NODE_NAME,
                cause,
            })?;
        // iceoryx2 already does this on node creation and on service open when
        // `cleanup-dead-nodes-on-creation/-open` are on (the default); do it
        // explicitly so that a config file cannot switch it off, and wait for a
        // concurrent cleaner instead of skipping.
        let cleaned = node.blocking_cleanup_dead_nodes(CLEANUP_WAIT);
        if cleaned.cleanups > 0 || cleaned.failed_cleanups > 0 {
            tracing::info!(
                cleaned = cleaned.cleanups,
                failed = cleaned.failed_cleanups,
                "removed the resources of dead iceoryx2 nodes"
            );
        }

        // A live daemon on the prefix: say so before touching its services.
        if let Some(pid) = live_daemon_pid(prefix) {
            return Err(IpcError::PrefixInUse {
                prefix: prefix.to_owned(),
                pid,
            });
        }
        // Every other service first, the command server last: a client that
        // can connect (which needs the command server) finds them all.
        let (state, events) = open_publishers(&node, prefix, &config)?;
        let wake = open_wake_notifier(&node, prefix, &config)?;
        let latest = |service: &'static str| PubSub {
            service,
            buffer: 1,
            history: 1,
            overflow: true,
            policy: JournalPolicy::REALTIME,
        };
        let journal = |service: &'static str, buffer: usize| PubSub {
            service,
            buffer,
            history: 0,
            overflow: false,
            policy: config.journal,
        };
        let scene = open_publisher(&node, prefix, &config, latest(services::SCENE))?;
        let config_port = open_publisher(&node, prefix, &config, latest(services::CONFIG))?;
        let journal_state = open_publisher(
            &node,
            prefix,
            &config,
            journal(services::JOURNAL_STATE, config.journal_buffer),
        )?;
        let journal_events = open_publisher(
            &node,
            prefix,
            &config,
            journal(services::JOURNAL_EVENTS, config.event_buffer),
        )?;
        let journal_commands = open_publisher(
            &node,
            prefix,
            &config,
            journal(
                services::JOURNAL_COMMANDS,
                crate::bridge::IN_FLIGHT_CAPACITY * 4,
            ),
        )?;
        let camera = if config.camera {
            Some(crate::camera::camera_service(&node, prefix)?)
        } else {
            None
        };
        let (command_service, server) = open_command_server(&node, prefix, &config)?;
        Ok(DaemonPorts {
            server,
            command_service,
            state,
            events,
            wake,
            _camera: camera,
            scene,
            config: config_port,
            journal_state,
            journal_events,
            journal_commands,
            counters: IpcCounters::default(),
            prefix: prefix.to_owned(),
            node,
        })
    }

    /// The prefix these ports serve.
    pub fn prefix(&self) -> &str {
        &self.prefix
    }

    /// Takes at most `max` pending requests, calls `handle` for each (the request
    /// is read in place from shared memory) and sends its reply. Non-blocking; a
    /// failure is counted in [`IpcCounters`]. Returns the number handled.
    ///
    /// The request lives in memory the client can still write: `handle` must
    /// validate what it reads and must not read a field twice expecting the same
    /// value (copy the request first if that matters).
    pub fn serve_commands(
        &mut self,
        max: usize,
        mut handle: impl FnMut(&CommandRequest) -> CommandReply,
    ) -> usize {
        let mut handled = 0;
        while handled < max {
            let Some(active) = self.receive_command() else {
                break;
            };
            let reply = handle(active.payload());
            self.reply(active, &reply);
            handled += 1;
        }
        handled
    }

    /// Takes one pending request, if any. Reply to it with
    /// [`DaemonPorts::reply`]; dropping it unanswered tells the client the
    /// request completed without a response. Non-blocking.
    pub fn receive_command(&mut self) -> Option<PendingCommand> {
        match self.server.receive() {
            Ok(Some(active)) => Some(PendingCommand { active }),
            Ok(None) => None,
            Err(e) => {
                self.counters.receive_errors += 1;
                self.counters.last_fault = Some(IpcFault::Receive(e));
                None
            }
        }
    }

    /// Sends the reply to a request taken with [`DaemonPorts::receive_command`]
    /// and notifies `<p>/wake` ([`WAKE_REPLY`]) so a waiting client wakes.
    pub fn reply(&mut self, pending: PendingCommand, reply: &CommandReply) {
        let fault = match pending.active.loan_uninit() {
            Ok(response) => response
                .write_payload(*reply)
                .send()
                .err()
                .map(IpcFault::Send),
            Err(e) => Some(IpcFault::Loan(e)),
        };
        if let Some(fault) = fault {
            self.counters.send_errors += 1;
            self.counters.last_fault = Some(fault);
        }
        self.counters.commands += 1;
        // The request drops here: the client sees it as complete.
        drop(pending);
        self.notify(WAKE_REPLY);
    }

    /// Publishes one state sample on `<p>/state` (non-blocking: a subscriber
    /// whose buffer is full loses its oldest sample) and on `<p>/journal/state`
    /// (see [`JournalPolicy`]).
    pub fn publish_state(&mut self, sample: &StateSample) {
        let fault = send_copy(&self.state, sample);
        self.count(fault);
        let fault = send_copy(&self.journal_state, sample);
        self.count(fault);
    }

    /// Publishes a handled command on `<p>/journal/commands`.
    pub fn publish_command(&mut self, record: &CommandRecord) {
        let fault = send_copy(&self.journal_commands, record);
        self.count(fault);
    }

    /// Publishes a scene revision on `<p>/scene`.
    pub fn publish_scene(&mut self, scene: &SceneSample) {
        let fault = send_copy(&self.scene, scene);
        self.count(fault);
    }

    /// Publishes the effective configuration on `<p>/config`.
    pub fn publish_config(&mut self, config: &ConfigSample) {
        let fault = send_copy(&self.config, config);
        self.count(fault);
    }

    /// Connects subscribers that joined since the last publication, handing
    /// the kept scene and configuration to them. Cheap when nothing changed;
    /// call it every few tens of milliseconds.
    pub fn update_late_subscribers(&mut self) {
        use iceoryx2::port::update_connections::UpdateConnections;
        let _ = self.scene.update_connections();
        let _ = self.config.update_connections();
    }

    fn count(&mut self, fault: Option<IpcFault>) {
        if let Some(fault) = fault {
            self.counters.publish_errors += 1;
            self.counters.last_fault = Some(fault);
        }
    }

    /// Publishes a goal event and notifies `<p>/wake` ([`WAKE_GOAL_EVENT`]).
    /// Non-blocking: a subscriber more than `event_buffer` events behind loses
    /// its oldest event.
    pub fn publish_event(&mut self, event: &GoalEvent) {
        let fault = send_copy(&self.events, event);
        self.count(fault);
        let fault = send_copy(&self.journal_events, event);
        self.count(fault);
        self.notify(WAKE_GOAL_EVENT);
    }

    fn notify(&mut self, id: EventId) {
        if let Err(e) = self.wake.notify_with_custom_event_id(id) {
            self.counters.notify_errors += 1;
            self.counters.last_fault = Some(IpcFault::Notify(e));
        }
    }

    /// Command clients registered with `<p>/command`, dead ones included until
    /// they are cleaned up. Reads shared memory; allocation-free.
    pub fn client_count(&self) -> usize {
        self.command_service.dynamic_config().number_of_clients()
    }

    /// Failure counts since [`DaemonPorts::open`].
    pub fn counters(&self) -> IpcCounters {
        self.counters
    }

    /// Removes the resources of dead nodes (e.g. clients killed with `kill -9`),
    /// freeing their client and subscriber slots. Skips a node another process
    /// is cleaning right now (counted in `failed_cleanups`). **Not for the hot
    /// path**: it lists every iceoryx2 node on the machine (directory scans,
    /// file reads, allocation): measured ~0.5 ms with nothing to clean and
    /// 8-15 ms per dead node removed. Call it from housekeeping, e.g. once a
    /// second, off the loop thread's deadline. Every connecting client does the
    /// same cleanup, so this only matters when no client connects for a while.
    pub fn cleanup_dead_nodes(&self) -> CleanupState {
        self.node.try_cleanup_dead_nodes()
    }
}

/// Loans, writes and sends one `Copy` payload. A subscriber that could not take
/// it is not an error here (its loss shows as a gap); a failed loan or send is.
fn send_copy<T: core::fmt::Debug + Copy + ZeroCopySend>(
    publisher: &Publisher<ipc::Service, T, ()>,
    value: &T,
) -> Option<IpcFault> {
    match publisher.loan_uninit() {
        Ok(s) => match s.write_payload(*value).send() {
            Ok(_) | Err(SendError::UnableToDeliver) => None,
            Err(e) => Some(IpcFault::Send(e)),
        },
        Err(e) => Some(IpcFault::Loan(e)),
    }
}

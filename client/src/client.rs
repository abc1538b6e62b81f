//! The client handle the CLI, the tests and the learner use to talk to a running
//! `mimicd`.
//!
//! [`Client::connect`] opens (never creates) the services of a prefix and creates,
//! right away, the goal-event subscriber: a client that connects and then sends a
//! move cannot miss that move's `finished` event. iceoryx2 keeps no history on
//! these services, so a client sees only what is published after it connected.
//!
//! ```no_run
//! use std::time::Duration;
//! use mimic_client::Client;
//! use mimic_shm_types::CommandRequest;
//!
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let mut client = Client::connect("mimic")?;
//! let id = client.next_request_id();
//! let req = CommandRequest::plane_move(id, 2.0, &[[0.6, 0.1], [0.7, -0.1]])?;
//! let reply = client.request(&req, Duration::from_secs(1))?;
//! reply.outcome()?;
//! let end = client.wait_goal_end(reply.goal_id, Duration::from_secs(10))?;
//! println!("goal {} ended: {:?}", end.goal_id, end.kind());
//! # Ok(())
//! # }
//! ```

use std::sync::atomic::{AtomicU32, Ordering};
use std::time::{Duration, Instant};

use iceoryx2::port::listener::Listener;
use iceoryx2::port::subscriber::{Subscriber, SubscriberCreateError};
use iceoryx2::prelude::*;
use iceoryx2::service::builder::event::EventOpenError;
use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenError;
use iceoryx2::service::builder::request_response::RequestResponseOpenError;
use iceoryx2::service::port_factory::client::ClientCreateError;
use mimic_shm_types::services::{self, check_prefix};
use mimic_shm_types::{
    CommandReply, CommandRequest, ConfigSample, GoalEvent, GoalEventKind, SceneSample, StateSample,
};

use crate::contract::{CLIENT_NODE_NAME, WAKE_DAEMON_GONE, node_name, service_name};
use crate::error::ClientError;
use crate::liveness::{CommandService, daemon_serves};

/// How long opening a service may wait for one that is still being created.
const OPEN_TIMEOUT: Duration = Duration::from_millis(200);
/// Longest single sleep while polling for state samples.
const POLL: Duration = Duration::from_millis(1);
/// While waiting, how often to check that the daemon is still alive.
const LIVENESS_PERIOD: Duration = Duration::from_millis(200);

type CommandPort =
    iceoryx2::port::client::Client<ipc::Service, CommandRequest, (), CommandReply, ()>;

/// A connection to one daemon: a command client, a state subscriber, a
/// goal-event subscriber and a listener on the wake event.
///
/// Uses `ipc::Service`, whose ports are single-threaded: a `Client` is not
/// `Send`; create it on the thread that uses it.
#[derive(Debug)]
pub struct Client {
    prefix: String,
    command: CommandPort,
    command_service: CommandService,
    state: Subscriber<ipc::Service, StateSample, ()>,
    events: Subscriber<ipc::Service, GoalEvent, ()>,
    wake: Listener<ipc::Service>,
    latest: Option<StateSample>,
    missed_states: u64,
    // Declared last: dropped after every port.
    _node: Node<ipc::Service>,
}

/// A request sent with [`Client::submit`] whose reply has not been collected.
#[derive(Debug)]
pub struct Submitted {
    pending: iceoryx2::pending_response::PendingResponse<
        ipc::Service,
        CommandRequest,
        (),
        CommandReply,
        (),
    >,
    request_id: u64,
}

impl Submitted {
    /// The request's id.
    pub fn request_id(&self) -> u64 {
        self.request_id
    }
}

/// Process-wide request counter (several clients in one process stay unique).
static REQUEST_COUNTER: AtomicU32 = AtomicU32::new(1);

impl Client {
    /// Opens the services of `prefix`. Fails quickly with
    /// [`ClientError::NoDaemon`] when no live daemon serves it, including when
    /// the services are still held open by other clients of a daemon that died.
    pub fn connect(prefix: &str) -> Result<Client, ClientError> {
        check_prefix(prefix).map_err(|reason| ClientError::BadPrefix {
            prefix: prefix.to_owned(),
            reason,
        })?;
        let no_daemon = || ClientError::NoDaemon {
            prefix: prefix.to_owned(),
        };
        let (command_text, command_name) =
            service_name(prefix, services::COMMAND).map_err(ClientError::Ipc)?;
        // Fast path: without the service there is no daemon, and no node is needed.
        if let Ok(false) = ipc::Service::does_exist(
            &command_name,
            Config::global_config(),
            MessagingPattern::RequestResponse,
        ) {
            return Err(no_daemon());
        }

        let mut config = Config::global_config().clone();
        config.global.creation_timeout = OPEN_TIMEOUT;
        let node = NodeBuilder::new()
            .name(&node_name(CLIENT_NODE_NAME).map_err(ClientError::Ipc)?)
            .config(&config)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|e| ClientError::Ipc(format!("could not create the client node: {e:?}")))?;

        let too_many = |what: String| ClientError::TooManyClients {
            prefix: prefix.to_owned(),
            what,
        };
        let command_service = node
            .service_builder(&command_name)
            .request_response::<CommandRequest, CommandReply>()
            .open()
            .map_err(|e| {
                use RequestResponseOpenError as E;
                match e {
                    E::DoesNotExist | E::HangsInCreation | E::IsMarkedForDestruction => no_daemon(),
                    E::ExceedsMaxNumberOfNodes => too_many(format!("{command_text}: {e:?}")),
                    E::IncompatibleRequestOrResponseType
                    | E::IncompatibleMessagingPattern
                    | E::VersionMismatch => ClientError::Incompatible {
                        service: command_text.clone(),
                        cause: format!("{e:?}"),
                    },
                    other => ClientError::Ipc(format!("opening '{command_text}': {other:?}")),
                }
            })?;
        if !daemon_serves(&command_service) {
            return Err(no_daemon());
        }

        let (state_text, state_name) =
            service_name(prefix, services::STATE).map_err(ClientError::Ipc)?;
        let (events_text, events_name) =
            service_name(prefix, services::GOAL_EVENTS).map_err(ClientError::Ipc)?;
        let (wake_text, wake_name) =
            service_name(prefix, services::WAKE).map_err(ClientError::Ipc)?;
        let pubsub_error = |text: &str, e: PublishSubscribeOpenError| {
            use PublishSubscribeOpenError as E;
            match e {
                E::DoesNotExist | E::HangsInCreation | E::IsMarkedForDestruction => no_daemon(),
                E::ExceedsMaxNumberOfNodes => too_many(format!("{text}: {e:?}")),
                E::IncompatibleTypes | E::IncompatibleMessagingPattern => {
                    ClientError::Incompatible {
                        service: text.to_owned(),
                        cause: format!("{e:?}"),
                    }
                }
                other => ClientError::Ipc(format!("opening '{text}': {other:?}")),
            }
        };
        let subscriber_error = |text: &str, e: SubscriberCreateError| match e {
            SubscriberCreateError::ExceedsMaxSupportedSubscribers => {
                too_many(format!("{text}: {e:?}"))
            }
            other => ClientError::Ipc(format!("subscribing to '{text}': {other:?}")),
        };

        // Subscribers first, before anything is sent: nothing published after
        // this point is missed.
        let events = node
            .service_builder(&events_name)
            .publish_subscribe::<GoalEvent>()
            .open()
            .map_err(|e| pubsub_error(&events_text, e))?
            .subscriber_builder()
            .create()
            .map_err(|e| subscriber_error(&events_text, e))?;
        let state = node
            .service_builder(&state_name)
            .publish_subscribe::<StateSample>()
            .open()
            .map_err(|e| pubsub_error(&state_text, e))?
            .subscriber_builder()
            .create()
            .map_err(|e| subscriber_error(&state_text, e))?;
        let wake = node
            .service_builder(&wake_name)
            .event()
            .open()
            .map_err(|e| {
                use EventOpenError as E;
                match e {
                    E::DoesNotExist | E::HangsInCreation => no_daemon(),
                    E::ExceedsMaxNumberOfNodes => too_many(format!("{wake_text}: {e:?}")),
                    other => ClientError::Ipc(format!("opening '{wake_text}': {other:?}")),
                }
            })?
            .listener_builder()
            .create()
            .map_err(|e| ClientError::Ipc(format!("listening on '{wake_text}': {e:?}")))?;
        let command = command_service
            .client_builder()
            .create()
            .map_err(|e| match e {
                ClientCreateError::ExceedsMaxSupportedClients => {
                    too_many(format!("{command_text}: {e:?}"))
                }
                other => {
                    ClientError::Ipc(format!("creating a client of '{command_text}': {other:?}"))
                }
            })?;

        Ok(Client {
            prefix: prefix.to_owned(),
            command,
            command_service,
            state,
            events,
            wake,
            latest: None,
            missed_states: 0,
            _node: node,
        })
    }

    /// The prefix this client is connected to.
    pub fn prefix(&self) -> &str {
        &self.prefix
    }

    /// A request id unique on this machine: the process id in the high 32 bits,
    /// a process-wide counter in the low 32 bits. Never 0.
    pub fn next_request_id(&mut self) -> u64 {
        let n = REQUEST_COUNTER.fetch_add(1, Ordering::Relaxed).max(1);
        (u64::from(std::process::id()) << 32) | u64::from(n)
    }

    /// Sends `req` and waits up to `timeout` for its reply (sleeping on the wake
    /// event, which the daemon notifies after replying).
    pub fn request(
        &mut self,
        req: &CommandRequest,
        timeout: Duration,
    ) -> Result<CommandReply, ClientError> {
        let submitted = self.submit(req)?;
        self.wait_reply(submitted, timeout)
    }

    /// Sends `req` without waiting for its reply; collect the reply with
    /// [`Client::wait_reply`]. Several requests may be outstanding at once (up
    /// to the service's limit of active requests per client, 8), e.g. a script
    /// of commands scheduled for later cycles with [`CommandRequest::at`].
    pub fn submit(&mut self, req: &CommandRequest) -> Result<Submitted, ClientError> {
        let pending = match self.command.loan_uninit() {
            Ok(request) => request.write_payload(*req).send(),
            Err(e) => return Err(ClientError::Ipc(format!("loaning a request: {e:?}"))),
        }
        .map_err(|e| ClientError::Ipc(format!("sending a request: {e:?}")))?;
        if pending.number_of_server_connections() == 0 {
            return Err(self.no_daemon());
        }
        Ok(Submitted {
            pending,
            request_id: req.request_id,
        })
    }

    /// Waits up to `timeout` for the reply to a request sent with
    /// [`Client::submit`]. A scheduled command is answered at the cycle it
    /// takes effect, so the timeout must cover the wait until then.
    pub fn wait_reply(
        &mut self,
        submitted: Submitted,
        timeout: Duration,
    ) -> Result<CommandReply, ClientError> {
        let start = Instant::now();
        let Submitted {
            pending,
            request_id,
        } = submitted;
        let mut last_check = start;
        loop {
            let received = pending
                .receive()
                .map_err(|e| ClientError::Ipc(format!("receiving a reply: {e:?}")))?;
            if let Some(response) = received {
                return check_reply(request_id, response.payload());
            }
            if !pending.is_connected() {
                // The daemon released the request; a reply may have landed just before.
                if let Ok(Some(response)) = pending.receive() {
                    return check_reply(request_id, response.payload());
                }
                return Err(if self.daemon_alive() {
                    ClientError::BadReply(format!(
                        "the daemon closed request {request_id} without replying"
                    ))
                } else {
                    self.no_daemon()
                });
            }
            let elapsed = start.elapsed();
            if elapsed >= timeout {
                return Err(ClientError::Timeout {
                    what: "the command reply",
                    after: timeout,
                });
            }
            if last_check.elapsed() >= LIVENESS_PERIOD {
                last_check = Instant::now();
                if !self.daemon_alive() {
                    return Err(self.no_daemon());
                }
            }
            self.wait_wake((timeout - elapsed).min(LIVENESS_PERIOD));
        }
    }

    /// The daemon's current scene (obstacles, workspace corners, marker),
    /// waiting up to `timeout` for it.
    pub fn scene(&mut self, timeout: Duration) -> Result<SceneSample, ClientError> {
        let mut latest =
            crate::streams::Latest::<SceneSample>::open(&self.prefix, services::SCENE)?;
        let scene = latest.wait(timeout, "the scene", || self.daemon_alive())?;
        scene
            .header
            .check()
            .map_err(|reason| ClientError::BadMessage {
                service: services::name(&self.prefix, services::SCENE),
                reason,
            })?;
        Ok(scene)
    }

    /// The daemon's effective configuration as TOML text, waiting up to
    /// `timeout` for it.
    pub fn config_text(&mut self, timeout: Duration) -> Result<String, ClientError> {
        let mut latest =
            crate::streams::Latest::<ConfigSample>::open(&self.prefix, services::CONFIG)?;
        let config = latest.wait(timeout, "the configuration", || self.daemon_alive())?;
        config
            .header
            .check()
            .map_err(|reason| ClientError::BadMessage {
                service: services::name(&self.prefix, services::CONFIG),
                reason,
            })?;
        config
            .text()
            .map(str::to_owned)
            .ok_or_else(|| ClientError::BadReply("the configuration text is not UTF-8".into()))
    }

    /// The newest state sample, waiting up to `timeout` if none has been
    /// received yet. Consumes the samples queued for [`Client::drain_states`].
    pub fn latest_state(&mut self, timeout: Duration) -> Result<StateSample, ClientError> {
        let start = Instant::now();
        let mut last_check = start;
        loop {
            self.receive_states(None)?;
            if let Some(s) = self.latest {
                return Ok(s);
            }
            let elapsed = start.elapsed();
            if elapsed >= timeout {
                return Err(ClientError::Timeout {
                    what: "a state sample",
                    after: timeout,
                });
            }
            if last_check.elapsed() >= LIVENESS_PERIOD {
                last_check = Instant::now();
                if !self.daemon_alive() {
                    return Err(self.no_daemon());
                }
            }
            std::thread::sleep((timeout - elapsed).min(POLL));
        }
    }

    /// Appends every state sample received since the last call, oldest first.
    /// The subscriber holds at most the daemon's `state_buffer` samples; older
    /// ones are overwritten and counted in [`Client::missed_states`].
    pub fn drain_states(&mut self, out: &mut Vec<StateSample>) -> Result<(), ClientError> {
        self.receive_states(Some(out))
    }

    /// Cycles skipped between consecutive samples this client received (the
    /// subscriber buffer overflowed because the client read too slowly).
    pub fn missed_states(&self) -> u64 {
        self.missed_states
    }

    /// The next goal event, sleeping on the wake event up to `timeout`; `None`
    /// on timeout.
    pub fn next_event(&mut self, timeout: Duration) -> Result<Option<GoalEvent>, ClientError> {
        let start = Instant::now();
        let mut last_check = start;
        let mut notifier_gone = false;
        loop {
            if let Some(event) = self.receive_event()? {
                return Ok(Some(event));
            }
            let elapsed = start.elapsed();
            if elapsed >= timeout {
                return Ok(None);
            }
            if notifier_gone || last_check.elapsed() >= LIVENESS_PERIOD {
                last_check = Instant::now();
                if !self.daemon_alive() {
                    return match self.receive_event()? {
                        Some(event) => Ok(Some(event)),
                        None => Err(self.no_daemon()),
                    };
                }
            }
            // The daemon's notifier went away: check liveness right away.
            notifier_gone = self.wait_wake((timeout - elapsed).min(LIVENESS_PERIOD));
        }
    }

    /// Waits until goal `goal_id` is `finished` or `aborted` and returns that
    /// event; other events are skipped.
    pub fn wait_goal_end(
        &mut self,
        goal_id: u64,
        timeout: Duration,
    ) -> Result<GoalEvent, ClientError> {
        let start = Instant::now();
        loop {
            let remaining = timeout.saturating_sub(start.elapsed());
            match self.next_event(remaining)? {
                Some(e)
                    if e.goal_id == goal_id
                        && matches!(
                            e.kind(),
                            Some(GoalEventKind::Finished | GoalEventKind::Aborted)
                        ) =>
                {
                    return Ok(e);
                }
                Some(_) => {}
                None => {
                    return Err(ClientError::Timeout {
                        what: "the goal to finish or abort",
                        after: timeout,
                    });
                }
            }
        }
    }

    fn no_daemon(&self) -> ClientError {
        ClientError::NoDaemon {
            prefix: self.prefix.clone(),
        }
    }

    /// Whether a live daemon still serves the command service (a daemon killed
    /// with `kill -9` is noticed at once: its node is dead).
    pub(crate) fn daemon_alive(&self) -> bool {
        daemon_serves(&self.command_service)
    }

    /// Sleeps on the wake listener up to `timeout`; true if the daemon's notifier
    /// was dropped or cleaned up.
    fn wait_wake(&self, timeout: Duration) -> bool {
        let mut gone = false;
        if self
            .wake
            .timed_wait(|a| gone |= a.id == WAKE_DAEMON_GONE, timeout)
            .is_err()
        {
            // The listener failed: fall back to a plain sleep so callers do not spin.
            std::thread::sleep(timeout.min(POLL));
        }
        gone
    }

    fn receive_event(&mut self) -> Result<Option<GoalEvent>, ClientError> {
        let sample = self
            .events
            .receive()
            .map_err(|e| ClientError::Ipc(format!("receiving a goal event: {e:?}")))?;
        let Some(sample) = sample else {
            return Ok(None);
        };
        let event = *sample.payload();
        event
            .header
            .check()
            .map_err(|reason| ClientError::BadMessage {
                service: services::name(&self.prefix, services::GOAL_EVENTS),
                reason,
            })?;
        Ok(Some(event))
    }

    fn receive_states(
        &mut self,
        mut out: Option<&mut Vec<StateSample>>,
    ) -> Result<(), ClientError> {
        // Bounded: at most a full buffer plus what arrives while draining it.
        let bound = self.state.buffer_size().saturating_mul(2).max(16);
        for _ in 0..bound {
            let sample = self
                .state
                .receive()
                .map_err(|e| ClientError::Ipc(format!("receiving a state sample: {e:?}")))?;
            let Some(sample) = sample else {
                break;
            };
            let s = *sample.payload();
            drop(sample);
            s.header.check().map_err(|reason| ClientError::BadMessage {
                service: services::name(&self.prefix, services::STATE),
                reason,
            })?;
            if let Some(prev) = self.latest
                && s.cycle > prev.cycle.saturating_add(1)
            {
                self.missed_states += s.cycle - prev.cycle - 1;
            }
            self.latest = Some(s);
            if let Some(out) = out.as_deref_mut() {
                out.push(s);
            }
        }
        Ok(())
    }
}

fn check_reply(request_id: u64, reply: &CommandReply) -> Result<CommandReply, ClientError> {
    let reply = *reply;
    reply
        .header
        .check()
        .map_err(|reason| ClientError::BadReply(format!("{reason}: {}", reason.describe())))?;
    if reply.request_id != request_id {
        return Err(ClientError::BadReply(format!(
            "reply to request {} while waiting for request {request_id}",
            reply.request_id
        )));
    }
    Ok(reply)
}

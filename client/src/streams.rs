//! Subscriptions to the daemon's other streams: the latest scene and
//! configuration, the journal a recorder reads, and the camera frames.
//!
//! Each handle has its own iceoryx2 node and, like [`Client`](crate::Client),
//! is not `Send`: create it on the thread that uses it. Every message is
//! checked (magic, version, sizes) before it is handed out.

use std::time::{Duration, Instant};

use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::builder::publish_subscribe::PublishSubscribeOpenError;
use mimic_shm_types::services;
use mimic_shm_types::{CommandRecord, FrameHeader, GoalEvent, StateSample};

use crate::contract::{CLIENT_NODE_NAME, node_name, service_name};
use crate::error::ClientError;
use crate::liveness::{CommandService, daemon_serves};

/// Longest single sleep while polling.
const POLL: Duration = Duration::from_millis(1);
/// How often a waiting handle checks that the daemon is alive.
const LIVENESS_PERIOD: Duration = Duration::from_millis(200);
/// How long opening a service may wait for one that is still being created.
const OPEN_TIMEOUT: Duration = Duration::from_millis(200);

fn create_node() -> Result<Node<ipc::Service>, ClientError> {
    let mut config = Config::global_config().clone();
    config.global.creation_timeout = OPEN_TIMEOUT;
    NodeBuilder::new()
        .name(&node_name(CLIENT_NODE_NAME).map_err(ClientError::Ipc)?)
        .config(&config)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<ipc::Service>()
        .map_err(|e| ClientError::Ipc(format!("could not create the client node: {e:?}")))
}

fn no_daemon(prefix: &str) -> ClientError {
    ClientError::NoDaemon {
        prefix: prefix.to_owned(),
    }
}

fn open_error(prefix: &str, text: &str, e: PublishSubscribeOpenError) -> ClientError {
    use PublishSubscribeOpenError as E;
    match e {
        E::DoesNotExist | E::HangsInCreation | E::IsMarkedForDestruction => no_daemon(prefix),
        E::ExceedsMaxNumberOfNodes => ClientError::TooManyClients {
            prefix: prefix.to_owned(),
            what: format!("{text}: {e:?}"),
        },
        E::IncompatibleTypes | E::IncompatibleMessagingPattern => ClientError::Incompatible {
            service: text.to_owned(),
            cause: format!("{e:?}"),
        },
        other => ClientError::Ipc(format!("opening '{text}': {other:?}")),
    }
}

/// Opens `<prefix>/command` to tell whether the daemon is alive.
fn open_command(node: &Node<ipc::Service>, prefix: &str) -> Result<CommandService, ClientError> {
    let (text, name) = service_name(prefix, services::COMMAND).map_err(ClientError::Ipc)?;
    node.service_builder(&name)
        .request_response::<mimic_shm_types::CommandRequest, mimic_shm_types::CommandReply>()
        .open()
        .map_err(|e| match e {
            iceoryx2::service::builder::request_response::RequestResponseOpenError::DoesNotExist => {
                no_daemon(prefix)
            }
            other => ClientError::Ipc(format!("opening '{text}': {other:?}")),
        })
}

fn subscribe<T: core::fmt::Debug + Copy + ZeroCopySend>(
    node: &Node<ipc::Service>,
    prefix: &str,
    service: &str,
    buffer: Option<usize>,
) -> Result<Subscriber<ipc::Service, T, ()>, ClientError> {
    let (text, name) = service_name(prefix, service).map_err(ClientError::Ipc)?;
    let factory = node
        .service_builder(&name)
        .publish_subscribe::<T>()
        .open()
        .map_err(|e| open_error(prefix, &text, e))?;
    let builder = factory.subscriber_builder();
    let builder = match buffer {
        Some(n) => builder.buffer_size(n.min(factory.static_config().subscriber_max_buffer_size())),
        None => builder,
    };
    builder
        .create()
        .map_err(|e| ClientError::Ipc(format!("subscribing to '{text}': {e:?}")))
}

/// The latest sample of a service that keeps one for late subscribers
/// (`<p>/scene`, `<p>/config`).
#[derive(Debug)]
pub struct Latest<T: core::fmt::Debug + Copy + ZeroCopySend + 'static> {
    subscriber: Subscriber<ipc::Service, T, ()>,
    _node: Node<ipc::Service>,
}

impl<T: core::fmt::Debug + Copy + ZeroCopySend + 'static> Latest<T> {
    /// Subscribes to `<prefix>/<service>`.
    pub fn open(prefix: &str, service: &str) -> Result<Self, ClientError> {
        let node = create_node()?;
        let subscriber = subscribe::<T>(&node, prefix, service, Some(1))?;
        Ok(Latest {
            subscriber,
            _node: node,
        })
    }

    /// The newest sample received since the last call, if any; never waits.
    pub fn try_latest(&mut self) -> Result<Option<T>, ClientError> {
        let mut newest = None;
        while let Some(sample) = self
            .subscriber
            .receive()
            .map_err(|e| ClientError::Ipc(format!("receiving: {e:?}")))?
        {
            newest = Some(*sample.payload());
        }
        Ok(newest)
    }

    /// The newest sample, waiting up to `timeout` for one (the daemon hands
    /// its kept sample to a new subscriber within about 50 ms).
    pub fn wait(
        &mut self,
        timeout: Duration,
        what: &'static str,
        alive: impl Fn() -> bool,
    ) -> Result<T, ClientError> {
        let start = Instant::now();
        let mut last_check = start;
        loop {
            let mut newest = None;
            while let Some(sample) = self
                .subscriber
                .receive()
                .map_err(|e| ClientError::Ipc(format!("receiving {what}: {e:?}")))?
            {
                newest = Some(*sample.payload());
            }
            if let Some(value) = newest {
                return Ok(value);
            }
            if start.elapsed() >= timeout {
                return Err(ClientError::Timeout {
                    what,
                    after: timeout,
                });
            }
            if last_check.elapsed() >= LIVENESS_PERIOD {
                last_check = Instant::now();
                if !alive() {
                    return Err(ClientError::Ipc(format!(
                        "the daemon went away while waiting for {what}"
                    )));
                }
            }
            std::thread::sleep(POLL);
        }
    }
}

/// What a [`Journal`] has received since the last drain.
#[derive(Debug, Default, Clone)]
pub struct JournalBatch {
    /// State samples, one per cycle, oldest first.
    pub states: Vec<StateSample>,
    /// Goal events.
    pub events: Vec<GoalEvent>,
    /// Handled commands, in the order the loop handled them.
    pub commands: Vec<CommandRecord>,
}

impl JournalBatch {
    /// Whether nothing is in the batch.
    pub fn is_empty(&self) -> bool {
        self.states.is_empty() && self.events.is_empty() && self.commands.is_empty()
    }

    /// Empties the batch, keeping its capacity.
    pub fn clear(&mut self) {
        self.states.clear();
        self.events.clear();
        self.commands.clear();
    }
}

/// The daemon's journal (see [`mimic_shm_types::journal`]): every state sample,
/// goal event and handled command, without overflow. Subscribe before the
/// run you want to record; read it often (under the virtual clock a full
/// buffer holds the daemon back; under the real-time clock it loses samples,
/// which shows as a gap in the cycle numbers).
#[derive(Debug)]
pub struct Journal {
    prefix: String,
    states: Subscriber<ipc::Service, StateSample, ()>,
    events: Subscriber<ipc::Service, GoalEvent, ()>,
    commands: Subscriber<ipc::Service, CommandRecord, ()>,
    command_service: CommandService,
    _node: Node<ipc::Service>,
}

impl Journal {
    /// Subscribes to the journal of `prefix`, with the largest buffers the
    /// daemon allows.
    pub fn open(prefix: &str) -> Result<Self, ClientError> {
        let node = create_node()?;
        let command_service = open_command(&node, prefix)?;
        if !daemon_serves(&command_service) {
            return Err(no_daemon(prefix));
        }
        let states = subscribe(&node, prefix, services::JOURNAL_STATE, Some(usize::MAX))?;
        let events = subscribe(&node, prefix, services::JOURNAL_EVENTS, Some(usize::MAX))?;
        let commands = subscribe(&node, prefix, services::JOURNAL_COMMANDS, Some(usize::MAX))?;
        Ok(Journal {
            prefix: prefix.to_owned(),
            states,
            events,
            commands,
            command_service,
            _node: node,
        })
    }

    /// Appends everything waiting to `out`. Bounded: at most twice the
    /// buffers' worth per call.
    pub fn drain(&mut self, out: &mut JournalBatch) -> Result<(), ClientError> {
        let prefix = self.prefix.as_str();
        drain_into(
            &self.states,
            &mut out.states,
            prefix,
            services::JOURNAL_STATE,
            |s| s.header.check(),
        )?;
        drain_into(
            &self.events,
            &mut out.events,
            prefix,
            services::JOURNAL_EVENTS,
            |e| e.header.check(),
        )?;
        drain_into(
            &self.commands,
            &mut out.commands,
            prefix,
            services::JOURNAL_COMMANDS,
            |c| c.header.check(),
        )
    }

    /// Whether the daemon is still alive.
    pub fn daemon_alive(&self) -> bool {
        daemon_serves(&self.command_service)
    }
}

fn drain_into<T: core::fmt::Debug + Copy + ZeroCopySend>(
    subscriber: &Subscriber<ipc::Service, T, ()>,
    out: &mut Vec<T>,
    prefix: &str,
    service: &str,
    check: impl Fn(&T) -> Result<(), mimic_shm_types::RejectReason>,
) -> Result<(), ClientError> {
    let bound = subscriber.buffer_size().saturating_mul(2).max(16);
    for _ in 0..bound {
        let Some(sample) = subscriber
            .receive()
            .map_err(|e| ClientError::Ipc(format!("receiving from '{service}': {e:?}")))?
        else {
            break;
        };
        let value = *sample.payload();
        drop(sample);
        check(&value).map_err(|reason| ClientError::BadMessage {
            service: services::name(prefix, service),
            reason,
        })?;
        out.push(value);
    }
    Ok(())
}

/// One camera frame, copied out of shared memory.
#[derive(Debug, Clone)]
pub struct Frame {
    /// The header (already checked against the pixel bytes).
    pub header: FrameHeader,
    /// RGB8 pixels, `header.stride` bytes per row; empty for point frames.
    pub pixels: Vec<u8>,
}

type FrameSubscriber = Subscriber<ipc::Service, [u8], FrameHeader>;

/// The camera frames of `<prefix>/camera`.
#[derive(Debug)]
pub struct CameraSubscriber {
    prefix: String,
    subscriber: FrameSubscriber,
    command_service: CommandService,
    _node: Node<ipc::Service>,
}

impl CameraSubscriber {
    /// Subscribes to the camera of `prefix`.
    pub fn open(prefix: &str) -> Result<Self, ClientError> {
        let node = create_node()?;
        let command_service = open_command(&node, prefix)?;
        if !daemon_serves(&command_service) {
            return Err(no_daemon(prefix));
        }
        let (text, name) = service_name(prefix, services::CAMERA).map_err(ClientError::Ipc)?;
        let factory = node
            .service_builder(&name)
            .publish_subscribe::<[u8]>()
            .user_header::<FrameHeader>()
            .open()
            .map_err(|e| open_error(prefix, &text, e))?;
        let max = factory.static_config().subscriber_max_buffer_size();
        let subscriber = factory
            .subscriber_builder()
            .buffer_size(max)
            .create()
            .map_err(|e| ClientError::Ipc(format!("subscribing to '{text}': {e:?}")))?;
        Ok(CameraSubscriber {
            prefix: prefix.to_owned(),
            subscriber,
            command_service,
            _node: node,
        })
    }

    /// The next frame, waiting up to `timeout`; `None` on timeout. Copies the
    /// pixels out of shared memory (1.44 MB at 800 × 600); see
    /// [`CameraSubscriber::with_next_frame`] to read them in place.
    pub fn next_frame(&mut self, timeout: Duration) -> Result<Option<Frame>, ClientError> {
        self.with_next_frame(timeout, |header, pixels| Frame {
            header: *header,
            pixels: pixels.to_vec(),
        })
    }

    /// The next frame, waiting up to `timeout`, handed to `f` where it lies in
    /// shared memory: nothing is copied, and the sample is released when `f`
    /// returns. The header has been checked against the pixel bytes (as for
    /// [`CameraSubscriber::next_frame`]); the pixels are the daemon's, to be
    /// read as untrusted input. `None` on timeout; a zero `timeout` looks once
    /// and never sleeps. Taking a frame this way and ignoring it is the cheap
    /// way to keep up with a camera whose frames are not all needed (under the
    /// virtual clock, frames not taken hold the daemon back).
    pub fn with_next_frame<R>(
        &mut self,
        timeout: Duration,
        f: impl FnOnce(&FrameHeader, &[u8]) -> R,
    ) -> Result<Option<R>, ClientError> {
        let start = Instant::now();
        let mut last_check = start;
        loop {
            let received = self
                .subscriber
                .receive()
                .map_err(|e| ClientError::Ipc(format!("receiving a camera frame: {e:?}")))?;
            if let Some(sample) = received {
                let header = *sample.user_header();
                let pixels = sample.payload();
                header
                    .check(pixels.len())
                    .map_err(|reason| ClientError::BadReply(format!("camera frame: {reason}")))?;
                return Ok(Some(f(&header, pixels)));
            }
            if start.elapsed() >= timeout {
                return Ok(None);
            }
            if last_check.elapsed() >= LIVENESS_PERIOD {
                last_check = Instant::now();
                if !self.daemon_alive() {
                    return Err(no_daemon(&self.prefix));
                }
            }
            std::thread::sleep(POLL);
        }
    }

    /// Whether the daemon is still alive.
    pub fn daemon_alive(&self) -> bool {
        daemon_serves(&self.command_service)
    }
}

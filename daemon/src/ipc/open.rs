//! Opening (or, after a crash, re-opening) the services of a prefix and the
//! daemon's ports on them, and the setup errors that say what to do; what
//! [`DaemonPorts::open`](super::DaemonPorts::open) builds on.

use super::*;

pub(super) fn open_command_server(
    node: &Node<ipc::Service>,
    prefix: &str,
    config: &PortConfig,
) -> Result<(CommandService, CommandServer), IpcError> {
    let (text, name) =
        service_name(prefix, services::COMMAND).map_err(|cause| IpcError::Service {
            service: services::name(prefix, services::COMMAND),
            cause,
        })?;
    let service = node
        .service_builder(&name)
        .request_response::<CommandRequest, CommandReply>()
        .max_servers(1)
        .max_clients(config.max_clients)
        .max_nodes(config.max_nodes())
        .max_active_requests_per_client(MAX_ACTIVE_REQUESTS_PER_CLIENT)
        .enable_safe_overflow_for_requests(true)
        .enable_safe_overflow_for_responses(true)
        .enable_fire_and_forget_requests(false)
        .open_or_create()
        .map_err(|e| request_response_error(&text, prefix, e))?;
    match service
        .server_builder()
        .max_loaned_responses_per_request(1)
        .backpressure_strategy(BackpressureStrategy::DiscardData)
        .create()
    {
        Ok(server) => Ok((service, server)),
        Err(ServerCreateError::ExceedsMaxSupportedServers) => Err(IpcError::PrefixInUse {
            prefix: prefix.to_owned(),
            pid: live_daemon_pid(prefix).flatten(),
        }),
        Err(e) => Err(IpcError::Port {
            service: text,
            port: "server",
            cause: format!("{e:?}"),
        }),
    }
}

pub(super) type Publishers = (
    Publisher<ipc::Service, StateSample, ()>,
    Publisher<ipc::Service, GoalEvent, ()>,
);

pub(super) fn open_publishers(
    node: &Node<ipc::Service>,
    prefix: &str,
    config: &PortConfig,
) -> Result<Publishers, IpcError> {
    let service_error = |service: &str, cause: String| IpcError::Service {
        service: services::name(prefix, service),
        cause,
    };
    let (state_text, state_name) = service_name(prefix, services::STATE)
        .map_err(|cause| service_error(services::STATE, cause))?;
    let state = node
        .service_builder(&state_name)
        .publish_subscribe::<StateSample>()
        .max_publishers(1)
        .max_subscribers(config.max_subscribers)
        .max_nodes(config.max_nodes())
        .subscriber_max_buffer_size(config.state_buffer)
        .subscriber_max_borrowed_samples(SUBSCRIBER_BORROWED)
        .history_size(0)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(|e| publish_subscribe_error(&state_text, prefix, e))?;
    let state = state
        .publisher_builder()
        .max_loaned_samples(1)
        .backpressure_strategy(BackpressureStrategy::DiscardData)
        .create()
        .map_err(|e| IpcError::Port {
            service: state_text.clone(),
            port: "publisher",
            cause: format!("{e:?}"),
        })?;

    let (events_text, events_name) = service_name(prefix, services::GOAL_EVENTS)
        .map_err(|cause| service_error(services::GOAL_EVENTS, cause))?;
    let events = node
        .service_builder(&events_name)
        .publish_subscribe::<GoalEvent>()
        .max_publishers(1)
        .max_subscribers(config.max_subscribers)
        .max_nodes(config.max_nodes())
        .subscriber_max_buffer_size(config.event_buffer)
        .subscriber_max_borrowed_samples(SUBSCRIBER_BORROWED)
        .history_size(0)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(|e| publish_subscribe_error(&events_text, prefix, e))?;
    let events = events
        .publisher_builder()
        .max_loaned_samples(1)
        .backpressure_strategy(BackpressureStrategy::DiscardData)
        .create()
        .map_err(|e| IpcError::Port {
            service: events_text.clone(),
            port: "publisher",
            cause: format!("{e:?}"),
        })?;
    Ok((state, events))
}

/// How one of the simpler publish-subscribe services is set up.
#[derive(Debug, Clone, Copy)]
pub(super) struct PubSub {
    pub(super) service: &'static str,
    pub(super) buffer: usize,
    pub(super) history: usize,
    pub(super) overflow: bool,
    pub(super) policy: JournalPolicy,
}

pub(super) fn open_publisher<T: core::fmt::Debug + Copy + ZeroCopySend>(
    node: &Node<ipc::Service>,
    prefix: &str,
    config: &PortConfig,
    spec: PubSub,
) -> Result<Publisher<ipc::Service, T, ()>, IpcError> {
    let (text, name) = service_name(prefix, spec.service).map_err(|cause| IpcError::Service {
        service: services::name(prefix, spec.service),
        cause,
    })?;
    let service = node
        .service_builder(&name)
        .publish_subscribe::<T>()
        .max_publishers(1)
        .max_subscribers(config.max_subscribers)
        .max_nodes(config.max_nodes())
        .subscriber_max_buffer_size(spec.buffer.max(spec.history).max(1))
        .subscriber_max_borrowed_samples(SUBSCRIBER_BORROWED)
        .history_size(spec.history)
        .enable_safe_overflow(spec.overflow)
        .open_or_create()
        .map_err(|e| publish_subscribe_error(&text, prefix, e))?;
    let builder = service.publisher_builder().max_loaned_samples(1);
    let builder = if spec.overflow {
        builder.backpressure_strategy(BackpressureStrategy::DiscardData)
    } else {
        builder
            .backpressure_strategy(BackpressureStrategy::DiscardData)
            .set_backpressure_handler(spec.policy.handler())
    };
    builder.create().map_err(|e| IpcError::Port {
        service: text,
        port: "publisher",
        cause: format!("{e:?}"),
    })
}

pub(super) fn open_wake_notifier(
    node: &Node<ipc::Service>,
    prefix: &str,
    config: &PortConfig,
) -> Result<Notifier<ipc::Service>, IpcError> {
    let (text, name) = service_name(prefix, services::WAKE).map_err(|cause| IpcError::Service {
        service: services::name(prefix, services::WAKE),
        cause,
    })?;
    let service = node
        .service_builder(&name)
        .event()
        .max_notifiers(1)
        .max_listeners(config.max_subscribers)
        .max_nodes(config.max_nodes())
        .event_id_max_value(WAKE_MAX_EVENT_ID)
        .notifier_dropped_event(WAKE_DAEMON_GONE)
        .notifier_dead_event(WAKE_DAEMON_GONE)
        .open_or_create()
        .map_err(|e| event_error(&text, prefix, e))?;
    service
        .notifier_builder()
        .default_event_id(WAKE_GOAL_EVENT)
        .create()
        .map_err(|e| IpcError::Port {
            service: text,
            port: "notifier",
            cause: format!("{e:?}"),
        })
}

pub(super) fn incompatible(service: &str, prefix: &str, cause: String) -> IpcError {
    IpcError::Incompatible {
        service: service.to_owned(),
        prefix: prefix.to_owned(),
        cause,
    }
}

pub(super) fn generic(service: &str, cause: &dyn fmt::Debug) -> IpcError {
    IpcError::Service {
        service: service.to_owned(),
        cause: format!(
            "{cause:?} (if a previous run crashed, `iox2 node list` shows stale nodes; removing /tmp/iceoryx2 and /dev/shm/iox2_* when no iceoryx2 process runs resets everything)"
        ),
    }
}

pub(super) fn request_response_error(
    service: &str,
    prefix: &str,
    e: RequestResponseOpenOrCreateError,
) -> IpcError {
    use RequestResponseOpenError as E;
    match e {
        RequestResponseOpenOrCreateError::RequestResponseOpenError(
            o @ (E::IncompatibleRequestOrResponseType
            | E::IncompatibleAttributes
            | E::IncompatibleMessagingPattern
            | E::IncompatibleOverflowBehaviorForRequests
            | E::IncompatibleOverflowBehaviorForResponses
            | E::IncompatibleBehaviorForFireAndForgetRequests
            | E::DoesNotSupportRequestedAmountOfClientRequestLoans
            | E::DoesNotSupportRequestedAmountOfActiveRequestsPerClient
            | E::DoesNotSupportRequestedResponseBufferSize
            | E::DoesNotSupportRequestedAmountOfServers
            | E::DoesNotSupportRequestedAmountOfClients
            | E::DoesNotSupportRequestedAmountOfNodes
            | E::DoesNotSupportRequestedAmountOfBorrowedResponsesPerPendingResponse
            | E::VersionMismatch),
        ) => incompatible(service, prefix, format!("{o:?}")),
        other => generic(service, &other),
    }
}

pub(super) fn publish_subscribe_error(
    service: &str,
    prefix: &str,
    e: PublishSubscribeOpenOrCreateError,
) -> IpcError {
    use PublishSubscribeOpenError as E;
    match e {
        PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(
            o @ (E::IncompatibleTypes
            | E::IncompatibleMessagingPattern
            | E::IncompatibleAttributes
            | E::DoesNotSupportRequestedMinBufferSize
            | E::DoesNotSupportRequestedMinHistorySize
            | E::DoesNotSupportRequestedMinSubscriberBorrowedSamples
            | E::DoesNotSupportRequestedAmountOfPublishers
            | E::DoesNotSupportRequestedAmountOfSubscribers
            | E::DoesNotSupportRequestedAmountOfNodes
            | E::IncompatibleOverflowBehavior),
        ) => incompatible(service, prefix, format!("{o:?}")),
        other => generic(service, &other),
    }
}

pub(super) fn event_error(service: &str, prefix: &str, e: EventOpenOrCreateError) -> IpcError {
    use EventOpenError as E;
    match e {
        EventOpenOrCreateError::EventOpenError(
            o @ (E::IncompatibleMessagingPattern
            | E::IncompatibleAttributes
            | E::IncompatibleDeadline
            | E::IncompatibleNotifierCreatedEvent
            | E::IncompatibleNotifierDroppedEvent
            | E::IncompatibleNotifierDeadEvent
            | E::DoesNotSupportRequestedAmountOfNotifiers
            | E::DoesNotSupportRequestedAmountOfListeners
            | E::DoesNotSupportRequestedMaxEventId
            | E::DoesNotSupportRequestedAmountOfNodes),
        ) => incompatible(service, prefix, format!("{o:?}")),
        other => generic(service, &other),
    }
}

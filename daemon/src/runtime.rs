//! The daemon's threads: the loop, the IPC thread and the log writer.
//!
//! The **loop thread** runs the controller and the clock and nothing else. One
//! cycle: read the backend → take at most `max_commands_per_cycle` requests
//! from the [`Bridge`] (copies, made by the IPC thread, of what clients wrote
//! to `<prefix>/command`) → run the controller → hand the state sample and any
//! goal events to the bridge → wait for the next deadline (or, with the arm
//! clock, for the arm's next state: [`crate::clock::ArmClock`]). It never touches
//! iceoryx2 (which allocates per sample and makes a system call per
//! notification) and never blocks on another thread.
//!
//! The **IPC thread** owns the iceoryx2 ports: it copies requests into the
//! bridge, sends the loop's replies back in order, and publishes state samples
//! and goal events. It polls the bridge, sleeping [`IPC_POLL`] when there is
//! nothing to do while clients are sending commands and [`IPC_IDLE_POLL`]
//! otherwise (a first command waits up to 1 ms longer; an idle daemon costs
//! little CPU).
//!
//! The **log writer** receives `Copy` records from the loop through a bounded
//! channel (`try_send`: a full channel drops the record and counts it).

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, Sender, SyncSender, TrySendError, channel, sync_channel};
use std::time::{Duration, Instant};

use mimic_shm_types::{
    CommandKind, CommandRecord, CommandReply, ConfigSample, FaultCode, GoalEvent, Mode,
    RejectReason, ReplyStatus, SceneSample,
};

use crate::backend::{Backend, BackendStartError, SimBackend};
use crate::bridge::{Bridge, IN_FLIGHT_CAPACITY, Shutter};
use crate::clock::{
    ArmClock, Clock, RealtimeClock, StateArrival, StateStream, StateWindow, VirtualClock,
};
use crate::controller::Controller;
use crate::intake::Intake;
use crate::ipc::{DaemonPorts, IpcError, JournalPolicy, PendingCommand, PortConfig};
use crate::monitor::Violation;
use mimic_config::{BackendKind, ClockKind, DaemonConfig};

/// Longest a shutdown waits for the arm to come to rest, in control time.
const SHUTDOWN_BRAKE_LIMIT_S: f64 = 10.0;
/// Default spin before a realtime deadline when the config does not say.
const DEFAULT_SPIN_US: u64 = 100;
/// Capacity of the log channel.
const LOG_CAPACITY: usize = 4096;
/// How long the IPC thread sleeps when it found nothing to do, while
/// commands are coming in (within [`IPC_ACTIVE_WINDOW`] of the last one).
pub const IPC_POLL: Duration = Duration::from_micros(200);
/// How long it sleeps when no command came in for a while.
pub const IPC_IDLE_POLL: Duration = Duration::from_millis(1);
/// How long after a command the IPC thread keeps polling fast.
pub const IPC_ACTIVE_WINDOW: Duration = Duration::from_millis(100);

/// How often the IPC thread hands the kept scene and configuration to new
/// subscribers.
const UPDATE_PERIOD: Duration = Duration::from_millis(20);
/// How often the IPC thread removes the resources of dead iceoryx2 nodes.
const CLEANUP_PERIOD: Duration = Duration::from_secs(1);
/// Sleep of the virtual-clock loop while the IPC thread has no room for a sample.
const VIRTUAL_BACKPRESSURE_SLEEP: Duration = Duration::from_micros(50);

/// The scene the daemon starts with.
fn initial_scene(config: &DaemonConfig) -> SceneSample {
    mimic_sim::sample_from_config(&config.scene)
}

/// What went wrong starting or running the daemon.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RuntimeError {
    /// The shared-memory services could not be opened.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// The backend did not start.
    #[error(transparent)]
    Backend(#[from] BackendStartError),
    /// A thread could not be started or ended abnormally.
    #[error("the {0} thread could not be started or died")]
    Thread(&'static str),
    /// `clock = "arm"` with a backend that does not stream the arm's state.
    #[error(
        "clock = arm needs a backend whose arm streams its state (backend = udp); this one cannot pace the loop"
    )]
    ArmClockWithoutStream,
}

/// How the loop waits for the arm's next state (the arm clock), if the
/// backend can.
type ArmWait<B> = Option<fn(&mut B, StateWindow) -> StateArrival>;

/// A record the loop hands to the log writer. `Copy`, no strings.
#[derive(Debug, Clone, Copy)]
enum LoopLog {
    Command {
        kind: u32,
        reply: CommandReply,
    },
    Event(GoalEvent),
    Mode {
        cycle: u64,
        mode: Mode,
        fault: FaultCode,
        violation: Option<Violation>,
    },
}

/// Summary of a run, for the exit log line and the tests.
#[derive(Debug, Clone, Copy, Default)]
pub struct RunReport {
    /// Cycles run.
    pub cycles: u64,
    /// Commands handled.
    pub commands: u64,
    /// Deadlines missed.
    pub deadline_misses: u64,
    /// Largest wake-up lateness, nanoseconds (realtime clock).
    pub max_lateness_ns: u64,
    /// Log records dropped because the writer fell behind.
    pub logs_dropped: u64,
    /// State samples dropped because the IPC thread fell behind.
    pub states_dropped: u64,
    /// Goal events dropped (the controller's queue or the bridge was full).
    pub events_dropped: u64,
    /// Replies lost between the loop and the IPC thread (never expected).
    pub replies_dropped: u64,
    /// Fault-reaction brake steps sent although the monitor refused them.
    pub brake_overrides: u64,
    /// Camera frames published.
    pub frames_published: u64,
    /// Camera exposures dropped because the camera thread was busy (real-time
    /// clock; the virtual clock waits instead).
    pub frames_dropped: u64,
}

fn log_writer(rx: Receiver<LoopLog>) {
    for record in rx {
        match record {
            LoopLog::Command { kind, reply } => {
                let kind = CommandKind::from_code(kind).map_or("unknown", CommandKind::name);
                match ReplyStatus::from_code(reply.status) {
                    Some(ReplyStatus::Accepted) => tracing::info!(
                        cycle = reply.cycle,
                        request = reply.request_id,
                        goal = reply.goal_id,
                        "{kind} accepted"
                    ),
                    _ => {
                        let reason = RejectReason::from_code(reply.reason)
                            .map_or("unknown reason", RejectReason::describe);
                        let index = (reply.index != CommandReply::NO_INDEX).then_some(reply.index);
                        tracing::warn!(
                            cycle = reply.cycle,
                            request = reply.request_id,
                            ?index,
                            "{kind} rejected: {reason}"
                        );
                    }
                }
            }
            LoopLog::Event(e) => {
                let kind = e.kind().map_or("unknown", |k| k.name());
                let reason = e.reason().map_or("unknown", |r| r.name());
                tracing::info!(cycle = e.cycle, goal = e.goal_id, reason, "goal {kind}");
            }
            LoopLog::Mode {
                cycle,
                mode,
                fault,
                violation,
            } => match (fault, violation) {
                (FaultCode::None, _) => tracing::info!(cycle, "mode {mode}"),
                (_, Some(v)) => tracing::error!(cycle, "mode {mode}: fault {fault}: {v}"),
                (_, None) => tracing::error!(cycle, "mode {mode}: fault {fault}"),
            },
        }
    }
}

fn send_log(tx: &SyncSender<LoopLog>, record: LoopLog, dropped: &mut u64) {
    if let Err(TrySendError::Full(_) | TrySendError::Disconnected(_)) = tx.try_send(record) {
        *dropped += 1;
    }
}

/// Applies the realtime settings that the system permits; logs the rest.
fn apply_realtime(config: &DaemonConfig) {
    let rt = &config.realtime;
    // Linux delays timer wake-ups by up to the thread's timer slack (default
    // 50 µs), which eats the spin before each deadline; 1 ns makes the sleep
    // end where asked (measured in BENCHMARKS.md).
    // SAFETY: PR_SET_TIMERSLACK takes one integer argument and touches no memory.
    let rc = unsafe { libc::prctl(libc::PR_SET_TIMERSLACK, 1 as libc::c_ulong, 0, 0, 0) };
    if rc != 0 {
        tracing::warn!(
            "cannot lower the timer slack ({}); deadlines may be met less tightly",
            std::io::Error::last_os_error()
        );
    }
    if rt.lock_memory {
        // SAFETY: mlockall has no memory-safety preconditions.
        let rc = unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) };
        if rc == 0 {
            tracing::info!("memory locked (mlockall)");
        } else {
            tracing::warn!(
                "mlockall not permitted ({}); running without locked memory (grant CAP_IPC_LOCK or raise RLIMIT_MEMLOCK)",
                std::io::Error::last_os_error()
            );
        }
    }
    if let Some(cpu) = rt.cpu {
        // SAFETY: the set is zero-initialised and only manipulated by libc macros.
        let rc = unsafe {
            let mut set: libc::cpu_set_t = core::mem::zeroed();
            libc::CPU_SET(cpu, &mut set);
            libc::sched_setaffinity(0, core::mem::size_of::<libc::cpu_set_t>(), &set)
        };
        if rc == 0 {
            tracing::info!(cpu, "loop pinned to CPU");
        } else {
            tracing::warn!(
                cpu,
                "CPU pinning failed ({}); running unpinned",
                std::io::Error::last_os_error()
            );
        }
    }
    if let Some(priority) = rt.fifo_priority {
        let param = libc::sched_param {
            sched_priority: priority,
        };
        // SAFETY: param is a valid sched_param for this call.
        let rc = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &param) };
        if rc == 0 {
            tracing::info!(priority, "loop runs SCHED_FIFO");
        } else {
            tracing::warn!(
                priority,
                "SCHED_FIFO not permitted ({}); running with the default scheduler (grant CAP_SYS_NICE or set rtprio in limits.conf)",
                std::io::Error::last_os_error()
            );
        }
    }
}

/// Runs the daemon until `stop` is set, then brakes the arm to rest and
/// returns. Blocks the calling thread, which becomes the loop thread.
pub fn run(config: &DaemonConfig, stop: &AtomicBool) -> Result<RunReport, RuntimeError> {
    match config.backend {
        BackendKind::Sim => run_with_backend(config, SimBackend::new(config.sim), stop),
        BackendKind::Udp => {
            let settings = crate::udp_backend::UdpSettings::from_config(config);
            run_with_stream(config, crate::udp_backend::UdpBackend::new(settings), stop)
        }
    }
}

/// What publishers without overflow do with a full subscriber, by clock.
fn journal_policy(config: &DaemonConfig) -> JournalPolicy {
    match config.clock {
        ClockKind::Virtual => JournalPolicy::VIRTUAL,
        ClockKind::Realtime | ClockKind::Arm => JournalPolicy::REALTIME,
    }
}

/// The IPC thread: owns the ports, moves payloads between them and the bridge.
fn ipc_thread(config: &DaemonConfig, bridge: &Bridge, ready: Sender<Result<(), IpcError>>) {
    let port_config = PortConfig {
        journal: journal_policy(config),
        camera: config.backend == BackendKind::Sim,
        ..PortConfig::default()
    };
    let mut ports = match DaemonPorts::open(&config.prefix, &port_config) {
        Ok(ports) => {
            let _ = ready.send(Ok(()));
            ports
        }
        Err(e) => {
            let _ = ready.send(Err(e));
            return;
        }
    };
    match ConfigSample::new(&config.to_toml()) {
        Some(sample) => ports.publish_config(&sample),
        None => tracing::warn!(
            "the configuration does not fit <prefix>/config (16 KiB of TOML): recorders cannot replay this run"
        ),
    }
    // Requests waiting for the loop or scheduled in it, by ticket.
    let mut pending: Vec<(u64, PendingCommand)> = Vec::with_capacity(IN_FLIGHT_CAPACITY);
    let mut next_ticket: u64 = 1;
    let mut last_command = Instant::now();
    let mut last_cleanup = Instant::now();
    let mut last_update = Instant::now();
    loop {
        let mut worked = false;
        while pending.len() < IN_FLIGHT_CAPACITY && bridge.has_room_for_request() {
            let Some(command) = ports.receive_command() else {
                break;
            };
            // The copy is what the loop validates and acts on.
            if bridge.queue_request(next_ticket, *command.payload()) {
                pending.push((next_ticket, command));
                next_ticket += 1;
            }
            worked = true;
            last_command = Instant::now();
        }
        while let Some(handled) = bridge.take_handled() {
            if let Some(i) = pending.iter().position(|(t, _)| *t == handled.ticket) {
                let (_, command) = pending.swap_remove(i);
                ports.reply(command, &handled.record.reply);
            }
            ports.publish_command(&handled.record);
            worked = true;
            last_command = Instant::now();
        }
        for _ in 0..crate::bridge::STATE_CAPACITY {
            let Some(sample) = bridge.take_state() else {
                break;
            };
            ports.publish_state(&sample);
            worked = true;
        }
        while let Some(event) = bridge.take_event() {
            ports.publish_event(&event);
            worked = true;
        }
        if let Some(scene) = bridge.take_scene() {
            ports.publish_scene(&scene);
            worked = true;
        }
        if last_update.elapsed() >= UPDATE_PERIOD {
            last_update = Instant::now();
            ports.update_late_subscribers();
        }
        if last_cleanup.elapsed() >= CLEANUP_PERIOD {
            // Frees the slots of clients killed without closing their ports
            // (a dead recorder would otherwise be waited for).
            last_cleanup = Instant::now();
            let _ = ports.cleanup_dead_nodes();
        }
        if !worked {
            if bridge.is_finished() {
                break;
            }
            // Poll fast while clients are talking (a reply waits at most one
            // poll), slowly otherwise: state samples may wait up to 1 ms.
            let busy = last_command.elapsed() < IPC_ACTIVE_WINDOW || !pending.is_empty();
            std::thread::sleep(if busy { IPC_POLL } else { IPC_IDLE_POLL });
        }
    }
    // Requests the loop never took: say so instead of leaving clients waiting.
    for (_, command) in pending.drain(..) {
        let rejection = mimic_shm_types::Rejection::new(RejectReason::ShuttingDown);
        let reply = CommandReply::rejected(command.payload().request_id, rejection, 0);
        ports.reply(command, &reply);
    }
    let counters = ports.counters();
    if counters.receive_errors + counters.send_errors + counters.publish_errors > 0 {
        tracing::warn!(?counters, "shared-memory errors during the run");
    }
}

/// [`run`] over a given backend. `clock = "arm"` is refused
/// ([`RuntimeError::ArmClockWithoutStream`]): use [`run_with_stream`].
pub fn run_with_backend<B: Backend>(
    config: &DaemonConfig,
    backend: B,
    stop: &AtomicBool,
) -> Result<RunReport, RuntimeError> {
    if config.clock == ClockKind::Arm {
        return Err(RuntimeError::ArmClockWithoutStream);
    }
    run_paced(config, backend, stop, None)
}

/// [`run`] over a backend whose arm streams its state: every clock,
/// including `clock = "arm"`.
pub fn run_with_stream<B: Backend + StateStream>(
    config: &DaemonConfig,
    backend: B,
    stop: &AtomicBool,
) -> Result<RunReport, RuntimeError> {
    run_paced(
        config,
        backend,
        stop,
        Some(<B as StateStream>::wait_for_state),
    )
}

fn run_paced<B: Backend>(
    config: &DaemonConfig,
    mut backend: B,
    stop: &AtomicBool,
    arm_wait: ArmWait<B>,
) -> Result<RunReport, RuntimeError> {
    let bridge = Arc::new(Bridge::default());
    let (ready_tx, ready_rx) = channel();
    let ipc = {
        let bridge = Arc::clone(&bridge);
        let config = config.clone();
        std::thread::Builder::new()
            .name("mimicd-ipc".into())
            .spawn(move || ipc_thread(&config, &bridge, ready_tx))
            .map_err(|_| RuntimeError::Thread("IPC"))?
    };
    match ready_rx.recv() {
        Ok(Ok(())) => {}
        Ok(Err(e)) => {
            let _ = ipc.join();
            return Err(e.into());
        }
        Err(_) => return Err(RuntimeError::Thread("IPC")),
    }
    // The simulated camera: its own thread, so rendering never delays a cycle.
    let camera = if config.backend == BackendKind::Sim {
        let (ready_tx, ready_rx) = channel();
        let thread = {
            let bridge = Arc::clone(&bridge);
            let config = config.clone();
            std::thread::Builder::new()
                .name("mimicd-camera".into())
                .spawn(move || {
                    crate::camera::camera_thread(
                        &config.prefix,
                        &config.camera,
                        &config.scene,
                        journal_policy(&config),
                        &bridge,
                        ready_tx,
                    )
                })
                .map_err(|_| RuntimeError::Thread("camera"))?
        };
        match ready_rx.recv() {
            Ok(Ok(())) => Some(thread),
            Ok(Err(e)) => {
                bridge.finish();
                let _ = thread.join();
                let _ = ipc.join();
                return Err(e.into());
            }
            Err(_) => return Err(RuntimeError::Thread("camera")),
        }
    } else {
        None
    };
    let result: Result<RunReport, RuntimeError> = backend
        .start()
        .map(|initial| {
            run_loop(
                config,
                backend,
                initial,
                &bridge,
                stop,
                camera.is_some(),
                arm_wait,
            )
        })
        .map_err(RuntimeError::from);
    bridge.finish();
    ipc.join().map_err(|_| RuntimeError::Thread("IPC"))?;
    let camera_report = match camera {
        Some(thread) => thread.join().map_err(|_| RuntimeError::Thread("camera"))?,
        None => crate::camera::CameraReport::default(),
    };
    let mut report = result?;
    report.frames_published = camera_report.published;
    report.frames_dropped = bridge.frames_dropped();
    let (states, events, replies) = bridge.dropped();
    report.states_dropped = states;
    report.events_dropped += events;
    report.replies_dropped = replies;
    if report.events_dropped + report.replies_dropped + report.brake_overrides > 0 {
        tracing::warn!(
            events_dropped = report.events_dropped,
            replies_dropped = report.replies_dropped,
            brake_overrides = report.brake_overrides,
            "data was lost or a fault brake was sent over the monitor's refusal"
        );
    }
    tracing::info!(
        cycles = report.cycles,
        commands = report.commands,
        deadline_misses = report.deadline_misses,
        max_lateness_us = report.max_lateness_ns / 1000,
        logs_dropped = report.logs_dropped,
        states_dropped = report.states_dropped,
        "mimicd stopped, arm at rest"
    );
    Ok(report)
}

/// The loop thread's body.
fn run_loop<B: Backend>(
    config: &DaemonConfig,
    backend: B,
    initial: crate::backend::Measured,
    bridge: &Bridge,
    stop: &AtomicBool,
    camera: bool,
    arm_wait: ArmWait<B>,
) -> RunReport {
    let backend_name = backend.name();
    let mut controller = Controller::new(config, backend, initial);
    let period = Duration::from_secs_f64(config.period_s());
    let mut clock = match config.clock {
        ClockKind::Realtime => {
            apply_realtime(config);
            let spin = Duration::from_micros(config.realtime.spin_us.unwrap_or(DEFAULT_SPIN_US));
            Clock::Realtime(RealtimeClock::new(period, spin))
        }
        ClockKind::Virtual => Clock::Virtual(VirtualClock::new(period)),
        ClockKind::Arm => {
            apply_realtime(config);
            let spin = Duration::from_micros(config.realtime.spin_us.unwrap_or(DEFAULT_SPIN_US));
            Clock::Arm(ArmClock::new(period, spin))
        }
    };
    let (tx, rx) = sync_channel::<LoopLog>(LOG_CAPACITY);
    let writer = std::thread::Builder::new()
        .name("mimicd-log".into())
        .spawn(move || log_writer(rx))
        .ok();
    tracing::info!(
        prefix = %config.prefix,
        backend = backend_name,
        clock = ?config.clock,
        rate_hz = config.rate_hz,
        "mimicd running"
    );

    let mut report = RunReport::default();
    let mut last_mode = (Mode::Idle, FaultCode::None);
    let mut shutdown_at: Option<u64> = None;
    let brake_limit = (SHUTDOWN_BRAKE_LIMIT_S / config.period_s()) as u64;
    let max_commands = config.max_commands_per_cycle;

    let virtual_clock = config.clock == ClockKind::Virtual;
    let frame_every = camera.then(|| config.camera.cycles_per_frame(config.rate_hz));
    let mut frame = 0u64;
    let mut intake = Intake::new(config.period_s(), initial_scene(config));
    loop {
        let started = Instant::now();
        controller.begin_cycle();
        let logs_dropped = &mut report.logs_dropped;
        let mut sink = |ticket: u64, record: &CommandRecord| {
            bridge.send_handled(ticket, record);
            send_log(
                &tx,
                LoopLog::Command {
                    kind: record.request.kind,
                    reply: record.reply,
                },
                logs_dropped,
            );
        };
        // Accepting a goal examines it (up to 512 IK, about 0.6 ms): the
        // intake takes at most one per cycle; the rest wait a cycle.
        let taken = intake.run_cycle(
            &mut controller,
            max_commands,
            || bridge.take_request().map(|t| (t.ticket, t.request)),
            &mut sink,
        );
        if stop.load(Ordering::Relaxed) && shutdown_at.is_none() {
            controller.request_shutdown();
            intake.cancel_all(controller.cycle(), RejectReason::ShuttingDown, &mut sink);
            shutdown_at = Some(controller.cycle());
        }
        report.commands += taken as u64;
        if let Some(scene) = intake.take_scene_change() {
            bridge.publish_scene(scene);
        }
        let sample = *controller.end_cycle();
        if virtual_clock {
            // Simulated time waits for the IPC thread rather than losing a
            // sample (it may itself wait for a recorder: see JournalPolicy).
            while bridge.states_full() && !stop.load(Ordering::Relaxed) {
                std::thread::sleep(VIRTUAL_BACKPRESSURE_SLEEP);
            }
        }
        bridge.publish_state(sample);
        if let Some(every) = frame_every
            && sample.cycle.is_multiple_of(every)
        {
            if virtual_clock {
                while bridge.shutters_full() && !stop.load(Ordering::Relaxed) {
                    std::thread::sleep(VIRTUAL_BACKPRESSURE_SLEEP);
                }
            }
            bridge.expose(&Shutter {
                frame,
                cycle: sample.cycle,
                time_s: sample.time_s,
                flange: sample.ee,
                scene: *intake.scene(),
            });
            frame += 1;
        }
        while let Some(event) = controller.pop_event() {
            bridge.publish_event(event);
            send_log(&tx, LoopLog::Event(event), &mut report.logs_dropped);
        }
        let mode = (controller.mode(), controller.fault());
        if mode != last_mode {
            last_mode = mode;
            send_log(
                &tx,
                LoopLog::Mode {
                    cycle: sample.cycle,
                    mode: mode.0,
                    fault: mode.1,
                    violation: controller.last_violation(),
                },
                &mut report.logs_dropped,
            );
        }
        controller.note_compute_ns(started.elapsed().as_nanos() as u64);

        if let Some(at) = shutdown_at
            && (!controller.is_busy() || sample.cycle - at > brake_limit)
        {
            report.cycles = sample.cycle + 1;
            break;
        }
        let busy = controller.is_busy() || taken > 0;
        let tick = match (&mut clock, arm_wait) {
            (Clock::Arm(arm), Some(wait)) => {
                let backend = controller.backend_mut();
                arm.wait(|window| wait(backend, window))
            }
            (clock, _) => clock.wait(busy),
        };
        controller.note_deadline(tick.missed);
        report.max_lateness_ns = report.max_lateness_ns.max(tick.lateness_ns);
    }

    report.deadline_misses = controller.sample().deadline_misses;
    report.events_dropped = controller.events_dropped();
    report.brake_overrides = controller.brake_overrides();
    controller.backend_mut().stop();
    drop(tx);
    if let Some(writer) = writer {
        let _ = writer.join();
    }
    report
}

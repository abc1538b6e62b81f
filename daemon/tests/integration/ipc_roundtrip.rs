//! End-to-end tests of the daemon's ports (`ipc`) and the client handle
//! (`client`) over real iceoryx2 shared memory: round trip, missing daemon,
//! a second daemon on the same prefix, restart after `kill -9` of the daemon and
//! of clients, and allocation counts of the per-cycle calls.
//!
//! Child processes are this test binary re-executed with `MIMIC_IPC_CHILD` set
//! (see `child_process_entry`).

// Test helpers outside `#[test]` functions unwrap too; clippy.toml's
// `allow-unwrap-in-tests` covers only the test functions themselves.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::io::{BufRead, BufReader};
use std::process::{Child, Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::thread;
use std::time::{Duration, Instant};

use mimic_client::liveness::daemon_alive;
use mimic_client::{Client, ClientError};
use mimic_daemon::ipc::{DaemonPorts, IpcCounters, IpcError, PortConfig};
use mimic_shm_types::{
    AbortReason, CommandKind, CommandReply, CommandRequest, GoalEvent, GoalEventKind, Header,
    StateSample,
};
use mimic_test_support::{count_allocations, trace_next_allocations};

// ---------------------------------------------------------------------------
// Counting allocator: counts allocations of the current thread while enabled.

// ---------------------------------------------------------------------------
// A test daemon: serves commands, publishes state and goal events.

const GOAL_CYCLES: u64 = 20;
const LONG: Duration = Duration::from_secs(5);

fn prefix(name: &str) -> String {
    format!("mimic-test-{}-{name}", std::process::id())
}

fn goal_event(kind: GoalEventKind, goal_id: u64, request_id: u64, cycle: u64) -> GoalEvent {
    GoalEvent {
        header: Header::CURRENT,
        kind: kind.code(),
        reason: AbortReason::None.code(),
        goal_id,
        request_id,
        cycle,
        time_s: cycle as f64 * 1e-3,
        joints: [0.0; 6],
        ee: [0.0; 3],
    }
}

fn state_sample(cycle: u64, goal_id: u64) -> StateSample {
    let mut s = StateSample::zeroed();
    s.cycle = cycle;
    s.time_s = cycle as f64 * 1e-3;
    s.period_s = 1e-3;
    s.goal_id = goal_id;
    s
}

enum Ctl {
    /// Clean up dead nodes; reply with (cleanups, failed, duration, clients after).
    Cleanup(mpsc::Sender<(u64, u64, Duration, usize)>),
    Stop,
}

/// The loop of a fake daemon: every ~1 ms, accept every command (goal id =
/// request id + 1), publish `started` at once and `finished` 20 cycles later,
/// and publish a state sample.
fn serve(ports: &mut DaemonPorts, ctl: &mpsc::Receiver<Ctl>) -> IpcCounters {
    let mut cycle = 0u64;
    let mut goal_id = 0u64;
    let mut running: Vec<(u64, u64, u64)> = Vec::new(); // (finish cycle, goal, request)
    loop {
        match ctl.try_recv() {
            Ok(Ctl::Stop) | Err(mpsc::TryRecvError::Disconnected) => break,
            Ok(Ctl::Cleanup(reply)) => {
                let t = Instant::now();
                let c = ports.cleanup_dead_nodes();
                let _ = reply.send((
                    c.cleanups,
                    c.failed_cleanups,
                    t.elapsed(),
                    ports.client_count(),
                ));
            }
            Err(mpsc::TryRecvError::Empty) => {}
        }
        let mut started = Vec::new();
        ports.serve_commands(8, |req| {
            if req.kind == CommandKind::Move.code() {
                started.push(req.request_id);
                CommandReply::accepted(req.request_id, req.request_id + 1, cycle)
            } else {
                CommandReply::accepted(req.request_id, 0, cycle)
            }
        });
        for request_id in started {
            goal_id = request_id + 1;
            ports.publish_event(&goal_event(
                GoalEventKind::Started,
                goal_id,
                request_id,
                cycle,
            ));
            running.push((cycle + GOAL_CYCLES, goal_id, request_id));
        }
        running.retain(|&(at, goal, request)| {
            if at > cycle {
                return true;
            }
            ports.publish_event(&goal_event(GoalEventKind::Finished, goal, request, cycle));
            false
        });
        ports.publish_state(&state_sample(cycle, goal_id));
        cycle += 1;
        thread::sleep(Duration::from_millis(1));
    }
    ports.counters()
}

struct TestDaemon {
    ctl: mpsc::Sender<Ctl>,
    join: Option<thread::JoinHandle<IpcCounters>>,
}

impl TestDaemon {
    fn spawn(prefix: &str, config: PortConfig) -> TestDaemon {
        let (ready_tx, ready_rx) = mpsc::channel();
        let (ctl, ctl_rx) = mpsc::channel();
        let prefix = prefix.to_owned();
        let join = thread::spawn(move || match DaemonPorts::open(&prefix, &config) {
            Ok(mut ports) => {
                ready_tx.send(Ok(())).unwrap();
                serve(&mut ports, &ctl_rx)
            }
            Err(e) => {
                ready_tx.send(Err(e.to_string())).unwrap();
                IpcCounters::default()
            }
        });
        ready_rx.recv_timeout(LONG).unwrap().unwrap();
        TestDaemon {
            ctl,
            join: Some(join),
        }
    }

    fn cleanup(&self) -> (u64, u64, Duration, usize) {
        let (tx, rx) = mpsc::channel();
        self.ctl.send(Ctl::Cleanup(tx)).unwrap();
        rx.recv_timeout(LONG).unwrap()
    }

    fn stop(mut self) -> IpcCounters {
        let _ = self.ctl.send(Ctl::Stop);
        self.join.take().unwrap().join().unwrap()
    }
}

impl Drop for TestDaemon {
    fn drop(&mut self) {
        let _ = self.ctl.send(Ctl::Stop);
        if let Some(j) = self.join.take() {
            let _ = j.join();
        }
    }
}

fn move_request(client: &mut Client) -> CommandRequest {
    let id = client.next_request_id();
    CommandRequest::plane_move(id, 1.0, &[[0.6, 0.1]]).unwrap()
}

// ---------------------------------------------------------------------------
// Child processes.

/// Not a test of its own: the entry point of child processes. Does nothing
/// unless `MIMIC_IPC_CHILD` is `daemon:<prefix>[:<max_clients>]` or
/// `client:<prefix>`; then prints `READY` and runs until killed.
#[test]
fn child_process_entry() {
    let _shared = mimic_test_support::shared();
    let Ok(role) = std::env::var("MIMIC_IPC_CHILD") else {
        return;
    };
    let mut parts = role.split(':');
    let kind = parts.next().unwrap();
    let prefix = parts.next().unwrap().to_owned();
    match kind {
        "daemon" => {
            let mut ports = DaemonPorts::open(&prefix, &PortConfig::default()).unwrap();
            println!("READY");
            let (_keep, ctl) = mpsc::channel();
            serve(&mut ports, &ctl);
        }
        "client" => {
            let mut client = Client::connect(&prefix).unwrap();
            let req = move_request(&mut client);
            client.request(&req, LONG).unwrap();
            client.latest_state(LONG).unwrap();
            println!("READY");
            loop {
                thread::sleep(Duration::from_secs(1));
            }
        }
        other => panic!("unknown child role {other}"),
    }
}

/// A child process, SIGKILLed on drop.
struct ChildProcess(Child);

impl ChildProcess {
    fn start(role: &str) -> ChildProcess {
        let mut child = Command::new(std::env::current_exe().unwrap())
            .args([
                "--exact",
                &mimic_test_support::test_name(module_path!(), "child_process_entry"),
                "--nocapture",
                "--test-threads=1",
            ])
            .env("MIMIC_IPC_CHILD", role)
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .unwrap();
        let stdout = child.stdout.take().unwrap();
        let (tx, rx) = mpsc::channel();
        thread::spawn(move || {
            for line in BufReader::new(stdout).lines() {
                let Ok(line) = line else { break };
                if line.trim_end().ends_with("READY") {
                    let _ = tx.send(());
                }
            }
        });
        let child = ChildProcess(child);
        rx.recv_timeout(Duration::from_secs(20))
            .unwrap_or_else(|_| panic!("child '{role}' did not become ready"));
        child
    }

    /// `kill -9` and reap.
    fn sigkill(mut self) {
        self.0.kill().unwrap(); // SIGKILL on Unix
        self.0.wait().unwrap();
    }
}

impl Drop for ChildProcess {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

// ---------------------------------------------------------------------------
// Tests.

#[test]
fn request_reply_state_and_events_round_trip() {
    let _shared = mimic_test_support::shared();
    let p = prefix("roundtrip");
    let daemon = TestDaemon::spawn(&p, PortConfig::default());
    assert!(daemon_alive(&p));

    let mut client = Client::connect(&p).unwrap();
    let req = move_request(&mut client);
    let reply = client.request(&req, LONG).unwrap();
    assert_eq!(reply.request_id, req.request_id);
    assert_eq!(reply.goal_id, req.request_id + 1);
    assert!(reply.outcome().is_ok());

    // The subscriber existed before the move: `started` and `finished` both arrive.
    let started = client.next_event(LONG).unwrap().unwrap();
    assert_eq!(started.kind(), Some(GoalEventKind::Started));
    assert_eq!(started.goal_id, reply.goal_id);
    assert_eq!(started.request_id, req.request_id);
    let end = client.wait_goal_end(reply.goal_id, LONG).unwrap();
    assert_eq!(end.kind(), Some(GoalEventKind::Finished));
    assert!(end.cycle >= started.cycle + GOAL_CYCLES);

    let s = client.latest_state(LONG).unwrap();
    assert_eq!(s.header, Header::CURRENT);
    assert_eq!(s.goal_id, reply.goal_id);
    thread::sleep(Duration::from_millis(30));
    let mut states = Vec::new();
    client.drain_states(&mut states).unwrap();
    assert!(!states.is_empty());
    assert!(states.windows(2).all(|w| w[1].cycle > w[0].cycle));
    assert!(states[0].cycle > s.cycle);

    // Nothing more happens: next_event times out with None.
    assert_eq!(client.next_event(Duration::from_millis(20)).unwrap(), None);

    // A second request from the same client, a non-move command.
    let stop = CommandRequest::new(CommandKind::Stop, client.next_request_id());
    let reply = client.request(&stop, LONG).unwrap();
    assert_eq!((reply.request_id, reply.goal_id), (stop.request_id, 0));
    assert_ne!(stop.request_id, req.request_id);

    drop(client);
    let counters = daemon.stop();
    assert_eq!(counters.commands, 2);
    assert_eq!(
        (
            counters.receive_errors,
            counters.send_errors,
            counters.publish_errors
        ),
        (0, 0, 0),
        "{counters:?}"
    );
}

#[test]
fn connect_without_daemon_fails_fast_with_no_daemon() {
    let _shared = mimic_test_support::shared();
    let p = prefix("nobody");
    let t = Instant::now();
    let err = Client::connect(&p).unwrap_err();
    assert!(
        t.elapsed() < Duration::from_secs(2),
        "took {:?}",
        t.elapsed()
    );
    assert!(
        matches!(&err, ClientError::NoDaemon { prefix } if *prefix == p),
        "{err:?}"
    );
    assert_eq!(
        err.to_string(),
        format!("no mimicd is running with prefix '{p}' (start one with: mimicd --prefix {p})")
    );
    assert!(!daemon_alive(&p));
    assert!(matches!(
        Client::connect("bad prefix").unwrap_err(),
        ClientError::BadPrefix { .. }
    ));
}

#[test]
fn second_daemon_on_the_same_prefix_is_rejected() {
    let _shared = mimic_test_support::shared();
    let p = prefix("twice");
    let _first = DaemonPorts::open(&p, &PortConfig::default()).unwrap();
    let err = DaemonPorts::open(&p, &PortConfig::default()).unwrap_err();
    match &err {
        IpcError::PrefixInUse { prefix, pid } => {
            assert_eq!(*prefix, p);
            assert_eq!(*pid, Some(std::process::id() as i32));
        }
        other => panic!("expected PrefixInUse, got {other:?}"),
    }
    assert!(err.to_string().contains("--prefix"), "{err}");
    // Another prefix is fine alongside.
    let _other = DaemonPorts::open(&prefix("twice-other"), &PortConfig::default()).unwrap();
}

#[test]
fn daemon_restarts_after_sigkill() {
    let _shared = mimic_test_support::shared();
    // 1. A daemon is killed while nobody else uses the services: a new daemon
    //    opens the prefix (the dead node's services are removed).
    let p = prefix("restart");
    ChildProcess::start(&format!("daemon:{p}")).sigkill();
    let ports = DaemonPorts::open(&p, &PortConfig::default()).unwrap();
    drop(ports);

    // 2. A daemon is killed while a client keeps the services alive: the client
    //    notices, connecting reports NoDaemon, a new daemon opens the prefix and
    //    the old client's next request is served by it.
    let daemon = ChildProcess::start(&format!("daemon:{p}"));
    let mut client = Client::connect(&p).unwrap();
    let req = move_request(&mut client);
    client.request(&req, LONG).unwrap();
    daemon.sigkill();

    let req = move_request(&mut client);
    let err = client.request(&req, LONG).unwrap_err();
    assert!(matches!(err, ClientError::NoDaemon { .. }), "{err:?}");
    let err = Client::connect(&p).unwrap_err();
    assert!(matches!(err, ClientError::NoDaemon { .. }), "{err:?}");
    assert!(!daemon_alive(&p));

    let daemon = TestDaemon::spawn(&p, PortConfig::default());
    let req = move_request(&mut client);
    let reply = client.request(&req, LONG).unwrap();
    assert_eq!(reply.goal_id, req.request_id + 1);
    let end = client.wait_goal_end(reply.goal_id, LONG).unwrap();
    assert_eq!(end.kind(), Some(GoalEventKind::Finished));
    client.latest_state(LONG).unwrap();
    drop(client);
    daemon.stop();
}

#[test]
fn sigkilled_clients_do_not_use_up_client_slots() {
    let _shared = mimic_test_support::shared();
    let p = prefix("deadclients");
    let config = PortConfig {
        max_clients: 2,
        max_subscribers: 2,
        ..PortConfig::default()
    };
    let daemon = TestDaemon::spawn(&p, config);
    // Three times as many clients as there are slots, each killed with -9.
    for _ in 0..6 {
        ChildProcess::start(&format!("client:{p}")).sigkill();
    }
    // Another process (any iceoryx2 node being created) may be cleaning the same
    // dead node right now; `cleanup_dead_nodes` then skips it, so retry.
    let mut clients = usize::MAX;
    for attempt in 0..100 {
        let (cleanups, skipped, took, left) = daemon.cleanup();
        println!(
            "daemon cleanup_dead_nodes #{attempt}: {cleanups} cleaned, {skipped} skipped, took {took:?}"
        );
        clients = left;
        if skipped == 0 && clients == 0 {
            break;
        }
        thread::sleep(Duration::from_millis(20));
    }
    assert_eq!(clients, 0, "dead clients still registered");
    let (_, _, idle_took, _) = daemon.cleanup();
    println!("daemon cleanup_dead_nodes with nothing to clean took {idle_took:?}");

    let mut client = Client::connect(&p).unwrap();
    let req = move_request(&mut client);
    assert_eq!(
        client.request(&req, LONG).unwrap().request_id,
        req.request_id
    );
    let mut second = Client::connect(&p).unwrap();
    let req = move_request(&mut second);
    assert_eq!(
        second.request(&req, LONG).unwrap().request_id,
        req.request_id
    );
    // Both slots taken by live clients: a third is refused with a clear error.
    let err = Client::connect(&p).unwrap_err();
    assert!(matches!(err, ClientError::TooManyClients { .. }), "{err:?}");
    drop((client, second));
    daemon.stop();
}

#[test]
fn per_cycle_allocations() {
    let _shared = mimic_test_support::shared();
    let p = prefix("alloc");
    let trace = std::env::var("MIMIC_ALLOC_TRACE")
        .ok()
        .and_then(|v| v.parse().ok());
    trace_next_allocations(trace.unwrap_or(0));
    let measuring = Arc::new(AtomicBool::new(false));
    let stop = Arc::new(AtomicBool::new(false));
    let (ready_tx, ready_rx) = mpsc::channel();
    let daemon = {
        let (p, measuring, stop) = (p.clone(), measuring.clone(), stop.clone());
        thread::spawn(move || {
            let mut ports = DaemonPorts::open(&p, &PortConfig::default()).unwrap();
            ready_tx.send(()).unwrap();
            // (cycles, allocs) for: idle serve_commands, serving one request,
            // publish_state, publish_event.
            let mut idle = (0u64, 0u64);
            let mut busy = (0u64, 0u64);
            let mut state = (0u64, 0u64);
            let mut event = (0u64, 0u64);
            let mut cycle = 0u64;
            while !stop.load(Ordering::Relaxed) {
                let on = measuring.load(Ordering::Relaxed);
                let (handled, n) = count_allocations(|| {
                    ports.serve_commands(4, |req| {
                        CommandReply::accepted(req.request_id, req.request_id + 1, cycle)
                    })
                });
                let (_, n_event) = count_allocations(|| {
                    if handled > 0 {
                        let e = goal_event(GoalEventKind::Started, cycle, cycle, cycle);
                        ports.publish_event(&e);
                    }
                });
                let sample = state_sample(cycle, 0);
                let (_, n_state) = count_allocations(|| ports.publish_state(&sample));
                if on {
                    let slot = if handled > 0 { &mut busy } else { &mut idle };
                    slot.0 += handled.max(1) as u64;
                    slot.1 += n;
                    state.0 += 1;
                    state.1 += n_state;
                    if handled > 0 {
                        event.0 += 1;
                        event.1 += n_event;
                    }
                }
                cycle += 1;
                thread::sleep(Duration::from_micros(200));
            }
            (idle, busy, state, event, ports.counters())
        })
    };
    ready_rx.recv_timeout(LONG).unwrap();

    // Warm up: connect, one request, one state, one event — every connection up.
    let mut client = Client::connect(&p).unwrap();
    let req = move_request(&mut client);
    client.request(&req, LONG).unwrap();
    client.latest_state(LONG).unwrap();
    client.next_event(LONG).unwrap().unwrap();

    measuring.store(true, Ordering::Relaxed);
    const REQUESTS: u64 = 20;
    for _ in 0..REQUESTS {
        let req = move_request(&mut client);
        client.request(&req, LONG).unwrap();
        client.next_event(LONG).unwrap().unwrap();
    }
    thread::sleep(Duration::from_millis(200));
    stop.store(true, Ordering::Relaxed);
    let (idle, busy, state, event, counters) = daemon.join().unwrap();
    println!(
        "allocations: idle serve_commands {} in {} cycles; serving {} requests {}; \
         publish_state {} in {}; publish_event {} in {}; {counters:?}",
        idle.1, idle.0, busy.0, busy.1, state.1, state.0, event.1, event.0
    );
    assert!(idle.0 > 100 && state.0 > 100);
    assert_eq!(busy.0, REQUESTS);
    // Polling for commands when none is pending does not allocate.
    assert_eq!(idle.1, 0, "idle serve_commands allocated");
    // iceoryx2 0.10 allocates (and frees within the same call) one small
    // reference-counted block per loan: `ChunkMutSharedState::new` in
    // `Publisher::loan_uninit` / `ActiveRequest::loan_uninit`, and one
    // `Arc<AtomicUsize>` per received request (`Server::create_active_request`).
    // Pinned here as upper bounds so that a regression shows, and so that an
    // iceoryx2 that stops allocating passes. A state sample and a goal event
    // each go out twice: on their own service and on the journal.
    assert!(
        state.1 <= 2 * state.0,
        "publish_state: {} allocations in {} calls",
        state.1,
        state.0
    );
    assert!(
        event.1 <= 2 * event.0,
        "publish_event: {} allocations in {} calls",
        event.1,
        event.0
    );
    assert!(
        busy.1 <= 2 * REQUESTS,
        "{} allocations for {REQUESTS} requests",
        busy.1
    );
}

#[test]
fn slow_subscribers_lose_the_oldest_and_never_block_the_publisher() {
    let _shared = mimic_test_support::shared();
    let p = prefix("overflow");
    let config = PortConfig {
        state_buffer: 4,
        event_buffer: 4,
        ..PortConfig::default()
    };
    // Daemon and client on one thread: nothing here waits for the other side.
    let mut ports = DaemonPorts::open(&p, &config).unwrap();
    let mut client = Client::connect(&p).unwrap();
    for cycle in 0..100 {
        ports.publish_state(&state_sample(cycle, 0));
        ports.publish_event(&goal_event(GoalEventKind::Started, cycle, cycle, cycle));
    }
    let counters = ports.counters();
    assert_eq!(
        (counters.publish_errors, counters.notify_errors),
        (0, 0),
        "{counters:?}"
    );

    let mut states = Vec::new();
    client.drain_states(&mut states).unwrap();
    let cycles: Vec<u64> = states.iter().map(|s| s.cycle).collect();
    assert_eq!(cycles, [96, 97, 98, 99]);
    let mut events = Vec::new();
    while let Some(e) = client.next_event(Duration::ZERO).unwrap() {
        events.push(e.cycle);
    }
    assert_eq!(events, [96, 97, 98, 99]);

    // Missed cycles are counted from the gaps between received samples.
    for cycle in 100..110 {
        ports.publish_state(&state_sample(cycle, 0));
    }
    states.clear();
    client.drain_states(&mut states).unwrap();
    assert_eq!(states.first().map(|s| s.cycle), Some(106));
    assert_eq!(client.missed_states(), 6);
}

#[test]
fn waiting_client_notices_the_daemon_exit() {
    let _shared = mimic_test_support::shared();
    let p = prefix("exit");
    let daemon = TestDaemon::spawn(&p, PortConfig::default());
    let mut client = Client::connect(&p).unwrap();
    let stopper = thread::spawn(move || {
        thread::sleep(Duration::from_millis(100));
        daemon.stop()
    });
    let t = Instant::now();
    let err = client.next_event(Duration::from_secs(30)).unwrap_err();
    assert!(matches!(err, ClientError::NoDaemon { .. }), "{err:?}");
    assert!(
        t.elapsed() < Duration::from_secs(10),
        "took {:?}",
        t.elapsed()
    );
    println!("client noticed the daemon exit after {:?}", t.elapsed());
    stopper.join().unwrap();
    let req = move_request(&mut client);
    let err = client.request(&req, Duration::from_secs(30)).unwrap_err();
    assert!(matches!(err, ClientError::NoDaemon { .. }), "{err:?}");
}

//! Command round trip (request sent → reply received) over iceoryx2, next to a
//! UDP loopback round trip of the same payload sizes, in the same run.
//!
//! Run: `cargo bench -p mimic-daemon --bench roundtrip`. Results: `BENCHMARKS.md`.
//!
//! - `iceoryx2_client_request`: what a real client sees: [`Client::request`]
//!   (loan, copy the request in, send, then sleep on the `<p>/wake` listener
//!   until the server's `WAKE_REPLY` notification) against a [`DaemonPorts`]
//!   served by a thread that **busy-polls** `serve_commands` (spinning, then
//!   yielding, between empty polls: see `Backoff`) and replies at once: the
//!   transport plus the client's wake-up, nothing of the daemon's pacing.
//! - `iceoryx2_client_request_to_runtime_1khz`: the same client against the
//!   real daemon (`runtime::run`, realtime clock, 1 kHz, in a thread): the
//!   IPC thread (which sleeps `IPC_POLL` between empty polls) copies the
//!   request into the bridge, the loop answers it at its next cycle, the IPC
//!   thread sends the reply at its next poll. Back-to-back requests are in
//!   phase with the loop, so each one waits about a whole period.
//! - `iceoryx2_raw_spin`: the same server; the client is a bare iceoryx2
//!   request-response client port that busy-polls the pending response
//!   (transport cost without the wake-up).
//! - `udp_blocking`: a `std::net::UdpSocket` pair on 127.0.0.1, an echo thread
//!   blocked in `recv`, the client blocked in `recv` (kernel wake-ups on both
//!   sides).
//! - `udp_spin`: the same sockets non-blocking, both sides busy-polling.
//!
//! Request `size_of::<CommandRequest>()` bytes, reply `size_of::<CommandReply>()`
//! bytes on every path. The iceoryx2 ports are `!Send`: the server thread
//! creates its own `DaemonPorts`; the prefix is unique per process.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    missing_docs,
    missing_debug_implementations
)]

use std::hint::black_box;
use std::net::UdpSocket;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use iceoryx2::prelude::*;
use mimic_client::Client;
use mimic_config::{ClockKind, DaemonConfig};
use mimic_daemon::ipc::{DaemonPorts, PortConfig};
use mimic_daemon::runtime;
use mimic_shm_types::services;
use mimic_shm_types::{CommandKind, CommandReply, CommandRequest};

const REQUEST_BYTES: usize = size_of::<CommandRequest>();
const REPLY_BYTES: usize = size_of::<CommandReply>();
const TIMEOUT: Duration = Duration::from_secs(2);

/// The pause of every busy-polling loop here between empty polls: spin
/// (`std::hint::spin_loop`) for the first [`Backoff::SPIN_POLLS`] empty polls
/// in a row (well over a round trip), then `std::thread::yield_now` at each
/// one, so that on an oversubscribed machine (this one is shared, 2 CPUs) a
/// poller does not hold the CPU its peer needs for a whole time slice.
#[derive(Default)]
struct Backoff(u32);

impl Backoff {
    const SPIN_POLLS: u32 = 1000;

    fn pause(&mut self) {
        if self.0 < Self::SPIN_POLLS {
            self.0 += 1;
            std::hint::spin_loop();
        } else {
            std::thread::yield_now();
        }
    }

    fn reset(&mut self) {
        self.0 = 0;
    }
}

/// A thread serving `<prefix>/command` with a busy-polling loop.
struct Server {
    stop: Arc<AtomicBool>,
    handle: Option<JoinHandle<u64>>,
}

impl Server {
    fn start(prefix: &str) -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        let (ready_tx, ready_rx) = mpsc::channel();
        let prefix = prefix.to_owned();
        let flag = Arc::clone(&stop);
        let handle = std::thread::spawn(move || {
            // The ports are !Send: created on this thread.
            let mut ports = DaemonPorts::open(&prefix, &PortConfig::default()).unwrap();
            ready_tx.send(()).unwrap();
            let mut served = 0;
            let mut backoff = Backoff::default();
            while !flag.load(Ordering::Relaxed) {
                let n = ports.serve_commands(4, |req| CommandReply::accepted(req.request_id, 0, 0));
                if n == 0 {
                    backoff.pause();
                } else {
                    backoff.reset();
                }
                served += n as u64;
            }
            served
        });
        ready_rx.recv().unwrap();
        Server {
            stop,
            handle: Some(handle),
        }
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(h) = self.handle.take() {
            let _ = h.join();
        }
    }
}

fn bench_iceoryx2(c: &mut Criterion) {
    iceoryx2::prelude::set_log_level(iceoryx2::prelude::LogLevel::Error);
    let prefix = format!("bench-rt-{}", std::process::id());
    let server = Server::start(&prefix);
    let mut group = c.benchmark_group("roundtrip");

    {
        let mut client = Client::connect(&prefix).unwrap();
        let mut req = CommandRequest::new(CommandKind::Stop, 0);
        group.bench_function("iceoryx2_client_request", |b| {
            b.iter_custom(|iters| {
                let start = Instant::now();
                for _ in 0..iters {
                    req.request_id = client.next_request_id();
                    black_box(client.request(&req, TIMEOUT).unwrap());
                }
                start.elapsed()
            });
        });
    }

    {
        let node = NodeBuilder::new()
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .unwrap();
        let name = ServiceName::new(&services::name(&prefix, services::COMMAND)).unwrap();
        let service = node
            .service_builder(&name)
            .request_response::<CommandRequest, CommandReply>()
            .open()
            .unwrap();
        let client = service.client_builder().create().unwrap();
        let mut req = CommandRequest::new(CommandKind::Stop, 0);
        let mut id = 0u64;
        group.bench_function("iceoryx2_raw_spin", |b| {
            b.iter_custom(|iters| {
                let start = Instant::now();
                for _ in 0..iters {
                    id += 1;
                    req.request_id = id;
                    let pending = client
                        .loan_uninit()
                        .unwrap()
                        .write_payload(req)
                        .send()
                        .unwrap();
                    let mut backoff = Backoff::default();
                    let reply = loop {
                        if let Some(r) = pending.receive().unwrap() {
                            break *r.payload();
                        }
                        backoff.pause();
                    };
                    assert_eq!(reply.request_id, id);
                    black_box(reply);
                }
                start.elapsed()
            });
        });
    }
    drop(server);

    {
        // The real daemon: `runtime::run` with the realtime clock at 1 kHz.
        let prefix = format!("bench-rt-{}-loop", std::process::id());
        let config = DaemonConfig {
            prefix: prefix.clone(),
            clock: ClockKind::Realtime,
            ..DaemonConfig::default()
        };
        let stop = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&stop);
        let daemon = std::thread::spawn(move || runtime::run(&config, &flag).unwrap());
        let mut client = loop {
            match Client::connect(&prefix) {
                Ok(c) => break c,
                Err(_) => std::thread::sleep(Duration::from_millis(10)),
            }
        };
        let mut req = CommandRequest::new(CommandKind::Stop, 0);
        group.bench_function("iceoryx2_client_request_to_runtime_1khz", |b| {
            b.iter_custom(|iters| {
                let start = Instant::now();
                for _ in 0..iters {
                    req.request_id = client.next_request_id();
                    black_box(client.request(&req, TIMEOUT).unwrap());
                }
                start.elapsed()
            });
        });
        drop(client);
        stop.store(true, Ordering::Relaxed);
        daemon.join().unwrap();
    }

    for (name, spin) in [("udp_blocking", false), ("udp_spin", true)] {
        let server = UdpSocket::bind("127.0.0.1:0").unwrap();
        let client = UdpSocket::bind("127.0.0.1:0").unwrap();
        client.connect(server.local_addr().unwrap()).unwrap();
        server.connect(client.local_addr().unwrap()).unwrap();
        server.set_nonblocking(spin).unwrap();
        client.set_nonblocking(spin).unwrap();
        // Blocking echo: wake up now and then to see the stop flag.
        server
            .set_read_timeout(Some(Duration::from_millis(50)))
            .unwrap();
        let stop = Arc::new(AtomicBool::new(false));
        let flag = Arc::clone(&stop);
        let echo = std::thread::spawn(move || {
            let mut buf = vec![0u8; REQUEST_BYTES + 1];
            let reply = vec![0u8; REPLY_BYTES];
            let mut backoff = Backoff::default();
            while !flag.load(Ordering::Relaxed) {
                match server.recv(&mut buf) {
                    Ok(n) => {
                        assert_eq!(n, REQUEST_BYTES);
                        server.send(&reply).unwrap();
                        backoff.reset();
                    }
                    Err(e)
                        if matches!(
                            e.kind(),
                            std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                        ) =>
                    {
                        backoff.pause();
                    }
                    Err(e) => panic!("echo recv: {e}"),
                }
            }
        });
        let request = vec![0u8; REQUEST_BYTES];
        let mut reply = vec![0u8; REPLY_BYTES + 1];
        group.bench_function(name, |b| {
            b.iter_custom(|iters| {
                let start = Instant::now();
                for _ in 0..iters {
                    client.send(&request).unwrap();
                    let mut backoff = Backoff::default();
                    let n = loop {
                        match client.recv(&mut reply) {
                            Ok(n) => break n,
                            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                                backoff.pause();
                            }
                            Err(e) => panic!("client recv: {e}"),
                        }
                    };
                    assert_eq!(n, REPLY_BYTES);
                    black_box(&reply);
                }
                start.elapsed()
            });
        });
        stop.store(true, Ordering::Relaxed);
        echo.join().unwrap();
    }
    group.finish();
    eprintln!("payload: request {REQUEST_BYTES} bytes, reply {REPLY_BYTES} bytes");
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3))
        .sample_size(30);
    targets = bench_iceoryx2
}
criterion_main!(benches);

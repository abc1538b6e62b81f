//! The UDP link in the state stream: a real `mimicd` (`backend = "udp"`,
//! `clock = "realtime"`, from a TOML file) against `mimic-hw-emulator`'s
//! in-process emulator; its link counters, the arm's status bits and the
//! link-lost fault must reach every `StateSample` a client reads.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::net::SocketAddr;
use std::time::{Duration, Instant};

use mimic_client::Client;
use mimic_shm_types::udp::{ArmFault, STATUS_ENABLED, STATUS_PROTECTIVE_STOP, STATUS_WATCHDOG};
use mimic_shm_types::{BackendCode, FaultCode, LinkState, Mode, StateSample};
use mimic_sim::emulator::{Emulator, EmulatorConfig};

use crate::mimicd::Mimicd;
use crate::relay::RelayThread;

/// Cycles without a fresh state that fault the daemon (`[udp] max_lost_states`).
const MAX_LOST: u64 = 20;

/// `mimicd` from a TOML file: the UDP backend to `robot`, the real-time clock.
fn start_daemon(robot: SocketAddr) -> Mimicd {
    iceoryx2::prelude::set_log_level(iceoryx2::prelude::LogLevel::Error);
    let config = format!(
        "backend = \"udp\"\nclock = \"realtime\"\nrate_hz = 1000.0\n\n\
         [udp]\nrobot = \"{robot}\"\nmax_lost_states = {MAX_LOST}\n"
    );
    Mimicd::spawn(
        format!("udp-status-{}", std::process::id()),
        &[],
        Some(&config),
    )
}

/// Reads the newest samples until `pred` holds (10 s at most).
fn wait_state(
    client: &mut Client,
    d: &Mimicd,
    what: &str,
    pred: impl Fn(&StateSample) -> bool,
) -> StateSample {
    let start = Instant::now();
    loop {
        let s = client.latest_state(Duration::from_secs(2)).unwrap();
        if pred(&s) {
            return s;
        }
        assert!(
            start.elapsed() < Duration::from_secs(10),
            "the state stream never showed {what}: {s:?}\n{}",
            d.log()
        );
        std::thread::sleep(Duration::from_millis(10));
    }
}

#[test]
fn the_udp_links_counters_arm_status_and_loss_reach_the_state_stream() {
    let _exclusive = mimic_test_support::exclusive();
    let emulator = Emulator::spawn(
        "127.0.0.1:0".parse().unwrap(),
        EmulatorConfig {
            // The arm's watchdog trips after the daemon's: a cut shows as
            // link_lost first, then as the arm's protective stop.
            max_missed: 200,
            ..EmulatorConfig::default()
        },
    )
    .unwrap();
    let relay = RelayThread::start(emulator.local_addr());
    let mut d = start_daemon(relay.addr);
    let mut client = d.connect();

    // Up: the counters grow from sample to sample.
    let first = wait_state(&mut client, &d, "received > 0", |s| s.link.received > 0);
    assert_eq!(first.backend(), Some(BackendCode::Udp));
    assert_eq!(first.link.state(), Some(LinkState::Up), "{:?}", first.link);
    assert_ne!(first.link.session, 0);
    assert_eq!(first.link.session, emulator.stats().session);
    assert_eq!(first.link.arm_status & STATUS_ENABLED, STATUS_ENABLED);
    assert_eq!(first.link.arm_fault(), Some(ArmFault::None));
    assert_eq!(first.link.rejected(), 0, "{:?}", first.link);
    let later = wait_state(&mut client, &d, "more states received", |s| {
        s.cycle >= first.cycle + 100
    });
    assert!(
        later.link.received >= first.link.received + 50,
        "{:?} then {:?}",
        first.link,
        later.link
    );
    assert!(later.link.received <= emulator.stats().states_sent);
    assert_eq!(later.mode(), Some(Mode::Idle));

    // Silent cut: the daemon counts late cycles, the link goes down and the
    // daemon faults with link_lost, all in the stream.
    relay.set_cut(true);
    let lost = wait_state(&mut client, &d, "the link-lost fault", |s| {
        s.fault() == Some(FaultCode::LinkLost)
    });
    assert_eq!(lost.mode(), Some(Mode::Faulted));
    assert_eq!(lost.link.state(), Some(LinkState::Down), "{:?}", lost.link);
    assert!(lost.link.late >= MAX_LOST, "{:?}", lost.link);
    let during = wait_state(&mut client, &d, "more cycles of the cut", |s| {
        s.cycle >= lost.cycle + 10
    });
    assert_eq!(during.link.received, lost.link.received, "nothing arrives");

    // The arm's watchdog trips; when the link returns, the states it sent
    // during the cut are counted lost and its stop bits and fault are in
    // the stream, the daemon still faulted until a reset.
    let start = Instant::now();
    while emulator.stats().protective_stops == 0 {
        assert!(
            start.elapsed() < Duration::from_secs(10),
            "the arm never stopped"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    relay.set_cut(false);
    let back = wait_state(&mut client, &d, "the link back up", |s| {
        s.link.state() == Some(LinkState::Up) && s.link.received > during.link.received
    });
    let stop_bits = STATUS_PROTECTIVE_STOP | STATUS_WATCHDOG;
    assert_eq!(
        back.link.arm_status & stop_bits,
        stop_bits,
        "{:?}",
        back.link
    );
    assert_eq!(back.link.arm_fault(), Some(ArmFault::Watchdog));
    assert!(back.link.lost >= 100, "{:?}", back.link);
    assert_eq!(back.mode(), Some(Mode::Faulted));
    drop(client);
    drop(d);
    emulator.stop();
}

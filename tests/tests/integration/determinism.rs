//! Determinism in the style of copper-rs: the same command script, run on two
//! fresh `mimicd --clock virtual` processes and recorded from their journals
//! (A and B), gives bit-identical setpoint streams; replaying A through the
//! daemon's own loop code in-process reproduces A bit for bit too.
//!
//! The script is scheduled at absolute cycles (`CommandRequest::at`), so each
//! command takes effect at the same cycle on every run however the processes
//! are scheduled; it moves, stops mid-motion, changes the scene, runs a DCT
//! goal, e-stops mid-motion, resets and moves again.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use mimic_client::streams::{Journal, JournalBatch};
use mimic_config::DaemonConfig;
use mimic_daemon::replay;
use mimic_shm_types::{
    CommandKind, CommandRecord, CommandRequest, GoalSpace, ReplyStatus, StateSample,
};
use mimic_tests::{Daemon, REPLY_TIMEOUT};

/// First cycle of the script: the daemon idles at real-time pace until then,
/// which leaves the test about 3 s to connect and send the script.
const BASE: u64 = 3000;
/// Last cycle compared.
const END: u64 = BASE + 7000;

fn script(id: &mut impl FnMut() -> u64) -> Vec<CommandRequest> {
    let square = [
        [0.55, -0.15],
        [0.75, -0.15],
        [0.75, 0.15],
        [0.55, 0.15],
        [0.55, -0.15],
    ];
    let xs = [2.6, -0.1, 0.03, 0.0];
    let ys = [0.0, 0.4, 0.0, -0.05];
    vec![
        CommandRequest::plane_move(id(), 3.0, &square)
            .unwrap()
            .at(BASE),
        CommandRequest::new(CommandKind::Stop, id()).at(BASE + 1200),
        CommandRequest::add_obstacle(id(), 0.62, 0.05, 0.05, 0.2)
            .unwrap()
            .at(BASE + 2000),
        CommandRequest::dct_move(id(), GoalSpace::Plane, 1.5, 20, &[&xs, &ys])
            .unwrap()
            .at(BASE + 2500),
        CommandRequest::new(CommandKind::Estop, id()).at(BASE + 3200),
        CommandRequest::new(CommandKind::Reset, id()).at(BASE + 4200),
        CommandRequest::plane_move(id(), 1.0, &[[0.7, -0.1]])
            .unwrap()
            .at(BASE + 4500),
    ]
}

struct Recording {
    config: DaemonConfig,
    states: Vec<StateSample>,
    commands: Vec<CommandRecord>,
}

/// Starts a daemon, subscribes to its journal, sends the script and records
/// until cycle [`END`].
fn record_run(name: &str) -> Recording {
    let daemon = Daemon::start(name).unwrap();
    let mut journal = Journal::open(daemon.prefix()).unwrap();
    let mut client = daemon.client().unwrap();
    let config = DaemonConfig::from_toml(&client.config_text(REPLY_TIMEOUT).unwrap()).unwrap();
    let now = client.latest_state(REPLY_TIMEOUT).unwrap().cycle;
    assert!(
        now + 500 < BASE,
        "the daemon is already at cycle {now}: too slow to schedule the script at {BASE}"
    );
    let mut next = 0;
    let mut id = || {
        next += 1;
        next
    };
    let pending: Vec<_> = script(&mut id)
        .iter()
        .map(|req| client.submit(req).unwrap())
        .collect();

    let mut batch = JournalBatch::default();
    let deadline = Instant::now() + Duration::from_secs(60);
    while batch.states.last().is_none_or(|s| s.cycle < END) {
        assert!(Instant::now() < deadline, "no cycle {END} within 60 s");
        journal.drain(&mut batch).unwrap();
        std::thread::sleep(Duration::from_millis(2));
    }
    for p in pending {
        let reply = client.wait_reply(p, REPLY_TIMEOUT).unwrap();
        assert_ne!(reply.cycle, 0);
    }
    journal.drain(&mut batch).unwrap();
    for w in batch.states.windows(2) {
        assert_eq!(w[1].cycle, w[0].cycle + 1, "the journal lost samples");
    }
    Recording {
        config,
        states: batch.states,
        commands: batch.commands,
    }
}

fn setpoints(r: &Recording) -> BTreeMap<u64, [u64; 6]> {
    r.states
        .iter()
        .filter(|s| s.cycle <= END)
        .map(|s| (s.cycle, s.setpoint.map(f64::to_bits)))
        .collect()
}

#[test]
fn two_runs_of_a_script_and_the_replay_of_one_give_identical_setpoints() {
    let _shared = mimic_test_support::shared();
    // Two daemons side by side (each idles at real-time pace between commands).
    let (a, b) = std::thread::scope(|scope| {
        let b = scope.spawn(|| record_run("determinism-b"));
        let a = record_run("determinism-a");
        (a, b.join().unwrap())
    });

    // The script really ran: every command took effect at its cycle.
    let mut id = {
        let mut n = 0;
        move || {
            n += 1;
            n
        }
    };
    let expected = script(&mut id);
    for run in [&a, &b] {
        for req in &expected {
            let record = run
                .commands
                .iter()
                .find(|c| c.request.request_id == req.request_id)
                .unwrap_or_else(|| panic!("command {} not journaled", req.request_id));
            assert_eq!(record.reply.cycle, req.at_cycle, "{record:?}");
            assert_eq!(
                record.reply.status,
                ReplyStatus::Accepted.code(),
                "{record:?}"
            );
        }
        let moving = run
            .states
            .iter()
            .filter(|s| s.setpoint_vel.iter().any(|v| *v != 0.0));
        assert!(moving.count() > 2000, "the arm must really move");
    }

    // A and B: the same setpoint, bit for bit, at every cycle both recorded.
    let (sa, sb) = (setpoints(&a), setpoints(&b));
    let common: Vec<u64> = sa.keys().filter(|c| sb.contains_key(c)).copied().collect();
    assert!(
        common.first().is_some_and(|c| *c < BASE) && common.last() == Some(&END),
        "the recordings must overlap over the whole script"
    );
    for c in &common {
        assert_eq!(sa[c], sb[c], "runs A and B differ at cycle {c}");
    }

    // Replay A in-process: identical to A.
    let report = replay::verify(&a.config, &a.states, &a.commands).unwrap();
    assert!(
        report.identical(),
        "replay diverged: {:?}",
        report.divergence
    );
    assert!(report.start_cycle < BASE);
    assert_eq!(report.commands_replayed, expected.len() as u64);
    assert!(report.cycles_compared >= END - BASE);
}

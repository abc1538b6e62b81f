//! The transfer learner's online robot against a real `mimicd --backend sim
//! --clock virtual`: trajectories tried as DCT goals and watched through the
//! rendered camera frames report what the offline robot (the simulator
//! in-process with the fast camera) reports for the same coefficients; a
//! trajectory out of reach is refused with its way point and the daemon stays
//! usable; obstacles placed by the robot are in the daemon's scene; an
//! e-stopped daemon is an error that says to reset it; a daemon killed in the
//! middle of a trial is `Gone` at once, not a hang.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::sync::mpsc;
use std::time::{Duration, Instant};

use mimic_learner::transfer::online::OnlineOptions;
use mimic_learner::transfer::robot::OBSTACLE_HEIGHT_M;
use mimic_learner::transfer::{
    OfflineRobot, OnlineRobot, RobotError, TableObstacle, TrajectorySpec, TrialOutcome, TrialRobot,
};
use mimic_shm_types::{CommandKind, CommandRequest};
use mimic_tests::{Daemon, REPLY_TIMEOUT, send_ok};

/// Largest distance allowed between the online and the offline observation of
/// one way point, pixels.
const MATCH_PX: f64 = 1.0;

fn connect(daemon: &Daemon, spec: Option<TrajectorySpec>) -> OnlineRobot {
    OnlineRobot::connect(daemon.prefix(), spec, OnlineOptions::default()).unwrap()
}

/// `f(s)` for `s` in [0, 1] at the way points, encoded.
fn encode(spec: &TrajectorySpec, f: impl Fn(f64) -> [f64; 2]) -> Vec<f64> {
    let n = spec.waypoints;
    let pts: Vec<[f64; 2]> = (0..n).map(|i| f(i as f64 / (n - 1) as f64)).collect();
    spec.encode(&pts)
}

fn executed(outcome: TrialOutcome, what: &str) -> Vec<Option<[f64; 2]>> {
    match outcome {
        TrialOutcome::Executed(obs) => obs.image,
        other => panic!("{what}: not executed: {other:?}"),
    }
}

#[test]
fn online_observations_match_the_offline_robot() {
    let _shared = mimic_test_support::shared();
    let daemon = Daemon::start("transfer-online-match").unwrap();
    let mut online = connect(&daemon, None);
    let mut offline = OfflineRobot::with_defaults(None).unwrap();
    let spec = *online.spec();
    assert_eq!(
        &spec,
        offline.spec(),
        "both default to the workspace centre"
    );
    let [cx, cy] = spec.origin;

    let min_jerk = |s: f64| 10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5);
    let trajectories = [
        ("null", spec.null()),
        (
            "reach across the workspace",
            encode(&spec, |s| {
                let s = min_jerk(s);
                [0.50 + 0.25 * s, -0.25 + 0.50 * s]
            }),
        ),
        (
            "curve (a half circle)",
            encode(&spec, |s| {
                let a = std::f64::consts::PI * (s - 0.5);
                [cx + 0.12 * a.cos() - 0.06, cy + 0.2 * a.sin()]
            }),
        ),
        (
            "S-curve with the higher coefficients",
            (0..spec.dim())
                .map(|i| 0.05 * ((i as f64 * 1.3).sin() + 0.2))
                .collect(),
        ),
    ];

    let started = Instant::now();
    let mut worst: f64 = 0.0;
    for (name, theta) in &trajectories {
        let seen_online = executed(online.try_trajectory(theta).unwrap(), name);
        let seen_offline = executed(offline.try_trajectory(theta).unwrap(), name);
        assert_eq!(seen_online.len(), spec.waypoints);
        let mut this: f64 = 0.0;
        for (i, (a, b)) in seen_online.iter().zip(&seen_offline).enumerate() {
            let (a, b) = match (a, b) {
                (Some(a), Some(b)) => (a, b),
                _ => panic!("{name}: way point {i} seen online {a:?}, offline {b:?}"),
            };
            let d = (a[0] - b[0]).hypot(a[1] - b[1]);
            this = this.max(d);
            assert!(
                d < MATCH_PX,
                "{name}: way point {i} online {a:?} vs offline {b:?}: {d:.2} px"
            );
        }
        let span = {
            let (f, l) = (
                seen_online[0].unwrap(),
                seen_online[spec.waypoints - 1].unwrap(),
            );
            (l[0] - f[0]).hypot(l[1] - f[1])
        };
        eprintln!("{name}: max online-offline {this:.3} px (first to last {span:.0} px)");
        worst = worst.max(this);
    }
    // A visit: the marker at rest.
    let a = online.visit([0.7, 0.2]).unwrap().unwrap();
    let b = offline.visit([0.7, 0.2]).unwrap().unwrap();
    let d = (a[0] - b[0]).hypot(a[1] - b[1]);
    eprintln!("visit (0.7, 0.2): online {a:?} offline {b:?}: {d:.3} px");
    assert!(d < MATCH_PX);
    let elapsed = started.elapsed().as_secs_f64();
    let trials = online.trials();
    assert_eq!(trials, trajectories.len() as u64 + 1);
    eprintln!(
        "online: {trials} trials in {elapsed:.2} s wall ({:.2} trials/s); worst way point {worst:.3} px; camera delay {:.2} ms",
        trials as f64 / elapsed,
        online.camera_delay_s() * 1e3
    );
    drop(online);

    // Too fast for the joint limits: the daemon slows it down, and the way
    // points are still seen where the offline robot sees them.
    let mut fast = spec;
    fast.duration_s = FAST_S;
    let mut online = connect(&daemon, Some(fast));
    let mut offline = OfflineRobot::with_defaults(Some(fast)).unwrap();
    let theta = encode(&fast, |s| {
        let s = min_jerk(s);
        [0.48 + 0.3 * s, -0.3 + 0.6 * s]
    });
    let a = executed(online.try_trajectory(&theta).unwrap(), "fast reach");
    let b = executed(offline.try_trajectory(&theta).unwrap(), "fast reach");
    let stretch = online.last_stretch();
    let mut this: f64 = 0.0;
    for (i, (a, b)) in a.iter().zip(&b).enumerate() {
        let (a, b) = (a.unwrap(), b.unwrap());
        let d = (a[0] - b[0]).hypot(a[1] - b[1]);
        this = this.max(d);
        assert!(
            d < MATCH_PX,
            "fast reach (stretch {stretch:.3}): way point {i} {a:?} vs {b:?}: {d:.2} px"
        );
    }
    eprintln!(
        "fast reach in {FAST_S} s: slowed down by {stretch:.3}; max online-offline {this:.3} px"
    );
    assert!(
        stretch > 1.05,
        "the fast reach was not slowed down ({stretch})"
    );
}

/// Duration of a reach the joint limits cannot follow, seconds.
const FAST_S: f64 = 0.5;

#[test]
fn a_trajectory_out_of_reach_is_refused_and_the_daemon_stays_usable() {
    let _shared = mimic_test_support::shared();
    let daemon = Daemon::start("transfer-online-refused").unwrap();
    let mut online = connect(&daemon, None);
    let spec = *online.spec();
    // From the centre to 1.5 m out along x.
    let far = encode(&spec, |s| [0.6 + 0.9 * s, 0.0]);
    match online.try_trajectory(&far).unwrap() {
        TrialOutcome::Refused {
            waypoint: Some(w),
            reason,
        } => {
            assert!(w > 0 && w < spec.waypoints, "{w}: {reason}");
            eprintln!("refused at way point {w}: {reason}");
        }
        other => panic!("not refused: {other:?}"),
    }
    // Way point 0 itself out of reach: the approach is refused.
    let away = encode(&spec, |_| [1.6, 0.0]);
    match online.try_trajectory(&away).unwrap() {
        TrialOutcome::Refused { waypoint, .. } => assert_eq!(waypoint, Some(0)),
        other => panic!("not refused: {other:?}"),
    }
    let seen = executed(online.try_trajectory(&spec.null()).unwrap(), "null");
    assert!(seen.iter().all(Option::is_some), "{seen:?}");
    assert_eq!(online.trials(), 3, "refused trials count");
}

#[test]
fn obstacles_are_placed_in_the_daemons_scene_and_an_estop_says_to_reset() {
    let _shared = mimic_test_support::shared();
    let daemon = Daemon::start("transfer-online-scene").unwrap();
    let mut client = daemon.client().unwrap();
    let mut online = connect(&daemon, None);
    let first = [
        TableObstacle {
            center: [0.55, -0.2],
            radius: 0.04,
        },
        TableObstacle {
            center: [0.7, 0.2],
            radius: 0.05,
        },
    ];
    online.set_obstacles(&first).unwrap();
    let scene = client.scene(REPLY_TIMEOUT).unwrap();
    assert_eq!(scene.count, 2);
    for (o, want) in scene.obstacles().iter().zip(&first) {
        assert_eq!(
            ([o.x, o.y], o.radius, o.height),
            (want.center, want.radius, OBSTACLE_HEIGHT_M)
        );
    }
    let ids: Vec<u64> = scene.obstacles().iter().map(|o| o.id).collect();
    assert_eq!(online.obstacle_ids(), &ids[..]);

    // Replaced: the old ones are gone.
    let second = [TableObstacle {
        center: [0.6, 0.1],
        radius: 0.03,
    }];
    online.set_obstacles(&second).unwrap();
    let scene = client.scene(REPLY_TIMEOUT).unwrap();
    assert_eq!(scene.count, 1);
    assert_eq!([scene.obstacles()[0].x, scene.obstacles()[0].y], [0.6, 0.1]);
    assert!(!ids.contains(&scene.obstacles()[0].id));
    online.set_obstacles(&[]).unwrap();
    assert_eq!(client.scene(REPLY_TIMEOUT).unwrap().count, 0);
    assert_eq!(online.trials(), 0, "obstacles are not trials");

    // E-stopped: the robot says to reset, and so does a new connection.
    let estop = CommandRequest::new(CommandKind::Estop, client.next_request_id());
    send_ok(&mut client, &estop).unwrap();
    let err = online.try_trajectory(&online.spec().null()).unwrap_err();
    assert!(
        matches!(&err, RobotError::Faulted(m) if m.contains("reset")),
        "{err:?}"
    );
    let err = OnlineRobot::connect(daemon.prefix(), None, OnlineOptions::default()).unwrap_err();
    assert!(
        matches!(&err, RobotError::Faulted(m) if m.contains("reset")),
        "{err:?}"
    );
}

#[test]
fn a_daemon_killed_mid_trial_is_gone_quickly() {
    let _shared = mimic_test_support::shared();
    let mut daemon = Daemon::start("transfer-online-kill").unwrap();
    // A long trajectory, so that the kill lands while it runs.
    let mut spec = TrajectorySpec::new([0.625, 0.0]);
    spec.duration_s = 20.0;
    let mut online = connect(&daemon, Some(spec));
    let theta = encode(&spec, |s| [0.5 + 0.25 * s, -0.2 + 0.4 * s]);
    let (tx, rx) = mpsc::channel();
    let killer = std::thread::spawn(move || {
        std::thread::sleep(Duration::from_millis(700));
        daemon.kill9().unwrap();
        tx.send(Instant::now()).unwrap();
    });
    let result = online.try_trajectory(&theta);
    let returned = Instant::now();
    killer.join().unwrap();
    let killed = rx.recv().unwrap();
    assert!(
        matches!(result, Err(RobotError::Gone(_))),
        "{result:?} (the trial may have ended before the kill)"
    );
    let after = returned.saturating_duration_since(killed);
    eprintln!("Gone {after:?} after the kill: {}", result.unwrap_err());
    assert!(after < Duration::from_secs(3), "{after:?}");
    // And a new call fails the same way, without waiting.
    assert!(matches!(online.visit([0.6, 0.0]), Err(RobotError::Gone(_))));
}

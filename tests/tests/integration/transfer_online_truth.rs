//! The online robot against a real `mimicd --backend sim --clock virtual`,
//! for judging rather than learning: `truth()` reports the arm's true flange
//! path from the daemon's state stream (its way points where the trajectory
//! commanded them, the marker's noise-free projection where the camera saw
//! it, the tool's clearance to an obstacle), `true_table_point()` inverts the
//! daemon's camera onto the marker plane, and a daemon configured with the
//! camera's fast mode is observed through it and says so.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use mimic_learner::transfer::online::OnlineOptions;
use mimic_learner::transfer::{
    OfflineRobot, OnlineRobot, TableObstacle, TrajectorySpec, TrialOutcome, TrialRobot,
};
use mimic_tests::Daemon;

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

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

#[test]
fn the_truth_of_an_online_trial_is_the_arms_path_through_the_way_points() {
    let _shared = mimic_test_support::shared();
    let daemon = Daemon::start("transfer-online-truth").unwrap();
    let mut online = OnlineRobot::connect(daemon.prefix(), None, OnlineOptions::default()).unwrap();
    assert_eq!(online.observation_mode(), "image");
    assert!(online.truth().is_none(), "no trial yet");
    let spec = *online.spec();
    let [cx, cy] = spec.origin;
    let theta = encode(&spec, |s| {
        let a = std::f64::consts::PI * (s - 0.5);
        [cx + 0.12 * a.cos() - 0.06, cy + 0.2 * a.sin()]
    });
    let commanded = spec.decode(&theta);
    let seen = executed(online.try_trajectory(&theta).unwrap(), "curve");
    let truth = online.truth().expect("the sim backend knows the truth");
    assert_eq!(truth.waypoints_m.len(), spec.waypoints);
    assert_eq!(truth.waypoints_px.len(), spec.waypoints);
    assert_eq!(truth.clearance_m, None, "no obstacle");

    // The flange at each way point's moment is where the trajectory put it.
    let mut worst_mm: f64 = 0.0;
    for (i, (t, c)) in truth.waypoints_m.iter().zip(&commanded).enumerate() {
        let d = dist(*t, *c) * 1e3;
        worst_mm = worst_mm.max(d);
        assert!(
            d < 2.0,
            "way point {i}: true {t:?} vs commanded {c:?}: {d:.3} mm"
        );
    }
    // A dense path from the first way point to the last (1 kHz states over
    // about 2.5 s), starting and ending there.
    let path = &truth.path_m;
    assert!(path.len() > 1000, "{} points", path.len());
    assert!(dist(path[0], commanded[0]) < 2e-3, "{:?}", path[0]);
    let last = commanded[spec.waypoints - 1];
    assert!(
        dist(*path.last().unwrap(), last) < 2e-3,
        "{:?}",
        path.last()
    );
    let longest_step = path
        .windows(2)
        .map(|w| dist(w[0], w[1]))
        .fold(0.0, f64::max);
    assert!(longest_step < 2e-3, "a gap of {longest_step} m in the path");

    // The camera saw the marker where its noise-free projection is, and the
    // camera's ray through that projection meets the marker plane at the
    // flange.
    let (mut worst_px, mut worst_ray): (f64, f64) = (0.0, 0.0);
    for (i, ((px, seen), m)) in truth
        .waypoints_px
        .iter()
        .zip(&seen)
        .zip(&truth.waypoints_m)
        .enumerate()
    {
        let (px, seen) = (px.expect("in view"), seen.expect("seen"));
        worst_px = worst_px.max(dist(px, seen));
        assert!(
            dist(px, seen) < 1.0,
            "way point {i}: {px:?} vs tracked {seen:?}"
        );
        let back = online.true_table_point(px).expect("on the marker plane");
        worst_ray = worst_ray.max(dist(back, *m));
        assert!(dist(back, *m) < 1e-6, "way point {i}: {back:?} vs {m:?}");
    }
    eprintln!(
        "truth: way points within {worst_mm:.3} mm of the commanded ones; tracked within \
         {worst_px:.3} px of the true projection; ray back to the flange within {worst_ray:.1e} m; \
         {} path points",
        path.len()
    );

    // An obstacle 0.15 m beside the workspace centre, where the arm rests
    // through a null trial (the approach comes from the curve's end, farther
    // away): the clearance is the gap between the tool's and the obstacle's
    // sides (their heights overlap).
    let radius = 0.03;
    online
        .set_obstacles(&[TableObstacle {
            center: [cx + 0.15, cy],
            radius,
        }])
        .unwrap();
    executed(online.try_trajectory(&spec.null()).unwrap(), "null");
    let truth = online.truth().unwrap();
    let tool = online.daemon_config().scene.tool;
    let expected = 0.15 - radius - tool.radius;
    let clearance = truth.clearance_m.expect("an obstacle");
    eprintln!("clearance {clearance:.5} m, expected {expected:.5} m");
    assert!(
        (clearance - expected).abs() < 1e-3,
        "{clearance} vs {expected}"
    );

    // A refused trajectory has no truth.
    let far = encode(&spec, |s| [0.6 + 0.9 * s, 0.0]);
    assert!(matches!(
        online.try_trajectory(&far).unwrap(),
        TrialOutcome::Refused { .. }
    ));
    assert!(online.truth().is_none());
}

#[test]
fn a_daemon_with_the_fast_camera_is_observed_through_it() {
    let _shared = mimic_test_support::shared();
    let daemon =
        Daemon::start_configured("transfer-online-fast", "[camera]\nmode = \"fast\"\n").unwrap();
    let mut online = OnlineRobot::connect(daemon.prefix(), None, OnlineOptions::default()).unwrap();
    assert_eq!(online.observation_mode(), "fast");
    let mut offline = OfflineRobot::with_defaults(None).unwrap();
    let spec = *online.spec();
    let min_jerk = |s: f64| 10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5);
    let theta = encode(&spec, |s| {
        let s = min_jerk(s);
        [0.50 + 0.25 * s, -0.25 + 0.50 * s]
    });
    let a = executed(online.try_trajectory(&theta).unwrap(), "reach");
    let b = executed(offline.try_trajectory(&theta).unwrap(), "reach");
    let mut worst: f64 = 0.0;
    for (i, (a, b)) in a.iter().zip(&b).enumerate() {
        let d = dist(a.unwrap(), b.unwrap());
        worst = worst.max(d);
        // Both sides carry the fast mode's point noise (sigma 0.2 px each).
        assert!(d < 1.5, "way point {i}: {a:?} vs {b:?}: {d:.2} px");
    }
    let frames = online.frame_counts();
    eprintln!("fast camera: max online-offline {worst:.3} px; frames {frames:?}");
    assert_eq!(online.observation_mode(), "fast");
    assert!(
        frames.points > 0 && frames.window == 0 && frames.whole == 0,
        "{frames:?}"
    );
    let truth = online.truth().expect("sim backend");
    assert!(truth.waypoints_px.iter().all(Option::is_some));
}

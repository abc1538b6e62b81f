//! The transfer learner's trial costs offline: one trial on the in-process
//! simulator with the fast camera (the commanded path observed, and the
//! executed one with servo lag, and the truth of a trial), the eq. 10 reward
//! of one observation, and the default learner's whole first constraint
//! (calibration included), next to the paper's 23 s per trial on the real
//! RX90.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use criterion::{Criterion, criterion_group, criterion_main};
use mimic_human::synth::table::TableObstacleOptions;
use mimic_learner::transfer::continual::{self, Mode, RunOptions};
use mimic_learner::transfer::human_task::{ImageFitOptions, synthetic_image_model};
use mimic_learner::transfer::offline::CellConditions;
use mimic_learner::transfer::reward::{self, RewardConfig};
use mimic_learner::transfer::robot::TableObstacle;
use mimic_learner::transfer::scenario::{Scenario, obstacle_series};
use mimic_learner::transfer::{OfflineRobot, TrialOutcome, TrialRobot};
use mimic_sim::SceneConfig;

fn scenario(count: usize) -> Scenario {
    let camera = mimic_sim::Camera::new(&mimic_sim::CameraConfig::default()).unwrap();
    let plane_z = mimic_sim::EePlane::DEFAULT.z() + mimic_sim::Marker::default().offset;
    let model = synthetic_image_model(
        &camera,
        plane_z,
        &TableObstacleOptions::default(),
        &ImageFitOptions::default(),
    )
    .unwrap();
    Scenario::with_model(model, obstacle_series(count))
}

fn trials(c: &mut Criterion) {
    let mut robot = OfflineRobot::with_defaults(None).unwrap();
    let spec = *robot.spec();
    let pts: Vec<[f64; 2]> = (0..spec.waypoints)
        .map(|i| {
            let s = i as f64 / (spec.waypoints - 1) as f64;
            [
                0.55 + 0.15 * s + 0.05 * (std::f64::consts::PI * s).sin(),
                -0.25 + 0.5 * s,
            ]
        })
        .collect();
    let theta = spec.encode(&pts);
    c.bench_function("offline trial (reach, 20 way points)", |b| {
        b.iter(|| robot.try_trajectory(std::hint::black_box(&theta)).unwrap())
    });
    let mut lagging = OfflineRobot::with_conditions(
        spec,
        &mimic_sim::SimConfig::default(),
        &mimic_sim::SceneConfig::default(),
        &mimic_sim::CameraConfig::default(),
        CellConditions {
            servo_lag: true,
            ..CellConditions::default()
        },
    )
    .unwrap();
    c.bench_function("offline trial with servo lag (reach, 20 way points)", |b| {
        b.iter(|| {
            lagging
                .try_trajectory(std::hint::black_box(&theta))
                .unwrap()
        })
    });
    c.bench_function("truth of the last offline trial (reach)", |b| {
        b.iter(|| std::hint::black_box(&lagging).truth().unwrap())
    });
    let TrialOutcome::Executed(obs) = robot.try_trajectory(&theta).unwrap() else {
        panic!("refused");
    };
    let human: Vec<[f64; 2]> = obs.image.iter().map(|p| p.unwrap()).collect();
    let task = reward::ImageTask {
        start: human[0],
        end: human[19],
        human,
        obstacle: None,
        keep_out: None,
    };
    let config = RewardConfig::default();
    c.bench_function("reward (eq. 10) of one observation", |b| {
        b.iter(|| reward::score(&task, std::hint::black_box(&obs.image), &config))
    });
    // With an obstacle beside the path: the image circle alone (as before
    // the keep-out region), and the keep-out region tested in the
    // table through the map with the commanded way points held out of it
    // too (what every trial now costs).
    let map = continual::calibrate(&mut robot, &SceneConfig::default().workspace).unwrap();
    let obstacle = TableObstacle {
        center: [0.7, 0.0],
        radius: 0.03,
    };
    let keep_out = continual::keep_out(&map, obstacle, 0.03);
    let circle = continual::obstacle_circle(&map, keep_out.center_m, keep_out.radius_m).unwrap();
    let circle_only = reward::ImageTask {
        obstacle: Some(circle),
        ..task.clone()
    };
    let exact = reward::ImageTask {
        keep_out: Some(keep_out),
        ..circle_only.clone()
    };
    let commanded = robot.spec().decode(&theta);
    c.bench_function("reward with an obstacle: image circle only", |b| {
        b.iter(|| reward::score(&circle_only, std::hint::black_box(&obs.image), &config))
    });
    c.bench_function(
        "reward with an obstacle: keep-out in the table and commanded way points",
        |b| {
            b.iter(|| {
                reward::score_commanded(
                    &exact,
                    std::hint::black_box(&obs.image),
                    &commanded,
                    &config,
                )
            })
        },
    );
    let series = scenario(10);
    let mut group = c.benchmark_group("continual learning, 10 obstacle constraints, offline");
    group.sample_size(10);
    for mode in [Mode::Default, Mode::Cmaes] {
        group.bench_function(mode.name(), |b| {
            b.iter(|| {
                let mut robot = OfflineRobot::with_defaults(None).unwrap();
                let ws = robot.scene_config().workspace;
                continual::run(
                    &mut robot,
                    &series,
                    &ws,
                    &RunOptions { mode, seed: 1 },
                    None,
                    &mut |_| {},
                )
                .unwrap()
                .report
                .summary
                .total_trials
            })
        });
    }
    group.finish();
}

criterion_group!(benches, trials);
criterion_main!(benches);

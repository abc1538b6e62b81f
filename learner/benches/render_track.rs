//! Cost per frame of the camera and the perception together, default 800 × 600
//! camera (distortion, pixel noise σ = 2), default scene with two obstacles, the
//! marker moving across the workspace at the default flange plane (the renderer's
//! background cache is hit, as in real use), side by side in one run:
//! - `render`: [`Renderer::render`] only;
//! - `track`: [`MarkerTracker::track`] only, on a rendered frame;
//! - `render_track`: both, the cost of one rendered observation;
//! - `observe_marker`: the fast mode, [`Camera::observe_marker`], which replaces
//!   both offline.
//!
//! Run with `cargo bench -p mimic-learner --bench render_track`; the results go
//! to BENCHMARKS.md, never into a test.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use criterion::{Criterion, criterion_group, criterion_main};
use mimic_learner::perception::{MarkerTracker, RgbImage, TrackerConfig};
use mimic_sim::{CameraConfig, EePlane, Renderer, Scene};
use std::hint::black_box;

/// Marker centre number `k` of a path that sweeps the default workspace (the
/// path of mimic-sim's render bench).
fn marker_path(scene: &Scene, k: u64) -> [f64; 3] {
    let s = (k % 500) as f64 / 500.0 * std::f64::consts::TAU;
    let flange = [
        0.625 + 0.17 * s.cos(),
        0.34 * (2.0 * s).sin(),
        EePlane::default().z(),
    ];
    scene.marker_centre(flange)
}

fn render_track(c: &mut Criterion) {
    let mut scene = Scene::default();
    scene.add(0.60, 0.05, 0.04, 0.15).unwrap();
    scene.add(0.72, -0.20, 0.05, 0.25).unwrap();
    let config = CameraConfig::default();
    let mut renderer = Renderer::new(&config).unwrap();
    let camera = *renderer.camera();
    let (w, h) = (config.width as usize, config.height as usize);
    let mut frame = vec![0u8; renderer.frame_len()];
    let mut tracker = MarkerTracker::new(TrackerConfig::default()).unwrap();
    tracker.reserve(w, h);

    // The whole path is in view and found: every iteration does the full work.
    for k in 0..500 {
        renderer
            .render(&scene, marker_path(&scene, k), k, &mut frame)
            .unwrap();
        let seen = tracker.track(&RgbImage::new(w, h, 3 * w, &frame).unwrap());
        assert!(seen.found, "frame {k}: {seen:?}");
    }

    let mut group = c.benchmark_group("frame_800x600");
    let mut cycle = 0u64;
    group.bench_function("render", |b| {
        b.iter(|| {
            cycle += 1;
            let centre = marker_path(&scene, cycle);
            renderer
                .render(&scene, black_box(centre), cycle, &mut frame)
                .unwrap();
            black_box(&frame);
        })
    });

    renderer
        .render(&scene, marker_path(&scene, 123), 123, &mut frame)
        .unwrap();
    let image = RgbImage::new(w, h, 3 * w, &frame).unwrap();
    group.bench_function("track", |b| b.iter(|| tracker.track(black_box(&image))));

    group.bench_function("render_track", |b| {
        b.iter(|| {
            cycle += 1;
            let centre = marker_path(&scene, cycle);
            renderer
                .render(&scene, black_box(centre), cycle, &mut frame)
                .unwrap();
            let image = RgbImage::new(w, h, 3 * w, &frame).unwrap();
            tracker.track(&image)
        })
    });

    group.bench_function("observe_marker", |b| {
        b.iter(|| {
            cycle += 1;
            camera.observe_marker(&scene, black_box(marker_path(&scene, cycle)), cycle)
        })
    });
    group.finish();
}

criterion_group!(benches, render_track);
criterion_main!(benches);

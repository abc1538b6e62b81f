//! Cost of the camera's per-frame calls on the default 800 × 600 camera: a frame
//! with the marker moving across the workspace (the background cache is hit, as
//! in real use), a frame after a scene change (the cache is rebuilt), the same
//! without pixel noise, and the fast mode's `observe_marker`.
//! Run with `cargo bench -p mimic-sim --bench render`; the results are written
//! down in the docs of `Renderer`, never asserted in a test.

// Like a test, a benchmark whose set-up fails should stop loudly.
#![allow(clippy::unwrap_used)]

use criterion::{Criterion, criterion_group, criterion_main};
use mimic_sim::{CameraConfig, EePlane, Renderer, Scene};
use std::hint::black_box;

/// Marker centre number `k` of a path that sweeps the default workspace.
fn marker_path(scene: &Scene, k: u64) -> [f64; 3] {
    let s = (k % 500) as f64 / 500.0 * std::f64::consts::TAU;
    let flange = [
        0.625 + 0.17 * s.cos(),
        0.34 * (2.0 * s).sin(),
        EePlane::default().z(),
    ];
    scene.marker_centre(flange)
}

fn render(c: &mut Criterion) {
    let mut scene = Scene::default();
    scene.add(0.60, 0.05, 0.04, 0.15).unwrap();
    scene.add(0.72, -0.20, 0.05, 0.25).unwrap();
    let mut renderer = Renderer::new(&CameraConfig::default()).unwrap();
    let mut out = vec![0u8; renderer.frame_len()];

    let mut cycle = 0u64;
    c.bench_function("render_cached_800x600", |b| {
        b.iter(|| {
            cycle += 1;
            let centre = marker_path(&scene, cycle);
            renderer
                .render(&scene, black_box(centre), cycle, &mut out)
                .unwrap();
            black_box(&out);
        })
    });

    c.bench_function("render_after_scene_change_800x600", |b| {
        b.iter(|| {
            cycle += 1;
            let id = scene.add(0.5, 0.25, 0.03, 0.1).unwrap();
            let centre = marker_path(&scene, cycle);
            renderer
                .render(&scene, black_box(centre), cycle, &mut out)
                .unwrap();
            scene.remove(id).unwrap();
            black_box(&out);
        })
    });

    let clean = CameraConfig {
        noise_std: 0.0,
        ..CameraConfig::default()
    };
    let mut quiet = Renderer::new(&clean).unwrap();
    c.bench_function("render_cached_no_noise_800x600", |b| {
        b.iter(|| {
            cycle += 1;
            let centre = marker_path(&scene, cycle);
            quiet
                .render(&scene, black_box(centre), cycle, &mut out)
                .unwrap();
            black_box(&out);
        })
    });

    let camera = *renderer.camera();
    c.bench_function("observe_marker", |b| {
        b.iter(|| {
            cycle += 1;
            let centre = marker_path(&scene, cycle);
            camera.observe_marker(&scene, black_box(centre), cycle)
        })
    });

    c.bench_function("renderer_new_800x600", |b| {
        b.iter(|| Renderer::new(black_box(&CameraConfig::default())).unwrap())
    });
}

criterion_group!(benches, render);
criterion_main!(benches);

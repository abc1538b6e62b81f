//! Cost of one frame: `MarkerTracker::track` on an 800 x 600 frame (the virtual
//! camera's size) with one green marker of radius 12 px on a noisy grey
//! background, and `find_blobs` for the four blue corner dots of a snapshot.
//! Run with `cargo bench -p mimic-learner --bench track`; the result is written
//! down in the docs of the `marker` module, never asserted in a test.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use criterion::{Criterion, criterion_group, criterion_main};
use mimic_learner::perception::{HueThreshold, MarkerTracker, RgbImage, TrackerConfig};
use std::hint::black_box;

#[path = "../tests/support/synth.rs"]
mod synth;
use synth::{BLUE, Canvas, GREEN};

fn track(c: &mut Criterion) {
    let mut frame = Canvas::noisy(800, 600, 0, 1);
    frame.disc(412.3, 287.6, 12.0, GREEN);
    for (x, y) in [(60.0, 80.0), (740.0, 70.0), (760.0, 540.0), (40.0, 530.0)] {
        frame.disc(x, y, 5.0, BLUE);
    }
    let image =
        RgbImage::new(frame.width, frame.height, frame.stride, &frame.data).expect("a valid frame");
    let mut tracker = MarkerTracker::new(TrackerConfig::default()).expect("default config");
    let first = tracker.track(&image);
    assert!(first.found, "{first:?}");

    c.bench_function("track_800x600_r12", |b| {
        b.iter(|| tracker.track(black_box(&image)))
    });
    let mut blobs = Vec::with_capacity(4);
    c.bench_function("find_blobs_800x600_4_dots", |b| {
        b.iter(|| {
            tracker
                .find_blobs(black_box(&image), &HueThreshold::BLUE, 4, &mut blobs)
                .expect("valid threshold")
        })
    });
}

criterion_group!(benches, track);
criterion_main!(benches);

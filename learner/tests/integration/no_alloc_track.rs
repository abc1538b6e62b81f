//! A counting global allocator proves that tracking allocates nothing per frame
//! once the tracker has seen a frame of the size: 60 frames of 640 x 480 with the
//! marker moving, hidden, cut by the edge, doubled and drowned in noise (the
//! worst case of the size, a checkerboard of marker colour, included), and
//! `find_blobs` into a vector with room for its answer.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use mimic_learner::perception::{
    HueThreshold, MarkerTracker, RgbImage, TrackStatus, TrackerConfig,
};

use crate::synth::{BLUE, Canvas, GREEN};
use mimic_test_support::count_allocations;

#[test]
fn tracking_allocates_nothing_per_frame() {
    let (w, h) = (640, 480);
    // Every frame is drawn before counting starts (drawing is the camera's work).
    let mut frames = Vec::new();
    for k in 0..6u32 {
        let mut c = Canvas::noisy(w, h, 0, u64::from(k));
        let t = f64::from(k);
        match k {
            0 => {}
            1 => {
                c.disc(100.0 + 80.0 * t, 240.0 - 20.0 * t, 12.0, GREEN);
            }
            2 => {
                c.disc(3.0, 200.0, 12.0, GREEN);
            }
            3 => {
                c.disc(200.0, 200.0, 12.0, GREEN);
                c.disc(400.0, 200.0, 11.0, GREEN);
                for (x, y) in [(20.0, 20.0), (620.0, 20.0), (620.0, 460.0), (20.0, 460.0)] {
                    c.disc(x, y, 5.0, BLUE);
                }
            }
            4 => {
                for row in 0..h {
                    for col in (row % 2..w).step_by(2) {
                        c.set(col, row, GREEN);
                    }
                }
            }
            _ => {
                c.disc(320.3, 240.7, 12.0, GREEN);
                for i in 0..2000 {
                    c.set((i * 37) % w, (i * 91) % h, GREEN);
                }
            }
        }
        frames.push(c);
    }
    let images: Vec<RgbImage<'_>> = frames
        .iter()
        .map(|c| RgbImage::new(c.width, c.height, c.stride, &c.data).unwrap())
        .collect();
    let mut tracker = MarkerTracker::new(TrackerConfig::default()).unwrap();
    let mut blobs = Vec::with_capacity(4);
    // Reserve ahead, as a real-time loop would; even the first frame then
    // allocates nothing.
    tracker.reserve(w, h);
    let reserved = tracker.scratch_capacity_bytes();

    let mut statuses = [0u32; 6];
    let ((), allocations) = count_allocations(|| {
        for k in 0..60 {
            let image = &images[k % images.len()];
            let obs = tracker.track(image);
            statuses[obs.status as usize] += 1;
            tracker
                .find_blobs(image, &HueThreshold::BLUE, 4, &mut blobs)
                .unwrap();
        }
    });
    assert_eq!(allocations, 0, "allocations in 60 frames");
    assert_eq!(tracker.scratch_capacity_bytes(), reserved);

    // The frames exercised every path.
    let mut tracker = MarkerTracker::new(TrackerConfig::default()).unwrap();
    let seen: Vec<TrackStatus> = images.iter().map(|i| tracker.track(i).status).collect();
    assert_eq!(
        seen,
        [
            TrackStatus::NotFound,
            TrackStatus::Found,
            TrackStatus::TouchesBorder,
            TrackStatus::Ambiguous,
            TrackStatus::TooLarge,
            TrackStatus::Found,
        ]
    );
    assert!(statuses.iter().sum::<u32>() == 60);
    println!("scratch for {w} x {h}: {reserved} bytes");
}

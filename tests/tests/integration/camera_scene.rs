//! The camera and the scene of a real `mimicd --backend sim --clock virtual`,
//! seen through iceoryx2 like any client: frames arrive zero-copy at the
//! configured rate, numbered, stamped with the cycle they show; the marker the
//! tracker finds follows the arm; an obstacle between camera and marker hides
//! it (and the tracker says so); obstacles are added, listed and removed at run
//! time with the reasons for refusals; the fast mode reports the projected
//! point without pixels.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::time::Duration;

use mimic_client::streams::{CameraSubscriber, Frame};
use mimic_learner::perception::{MarkerTracker, Observation, RgbImage, TrackStatus, TrackerConfig};
use mimic_shm_types::camera::{FrameFormat, PointStatus};
use mimic_shm_types::{CommandRequest, RejectReason};
use mimic_tests::{Daemon, GOAL_TIMEOUT, REPLY_TIMEOUT, run_goal, send_ok};

const FRAME_TIMEOUT: Duration = Duration::from_secs(10);

fn next_frame(camera: &mut CameraSubscriber) -> Frame {
    camera
        .next_frame(FRAME_TIMEOUT)
        .unwrap()
        .expect("a camera frame within the timeout")
}

fn track(tracker: &mut MarkerTracker, frame: &Frame) -> Observation {
    let h = frame.header;
    let image = RgbImage::new(
        h.width as usize,
        h.height as usize,
        h.stride as usize,
        &frame.pixels,
    )
    .unwrap();
    tracker.track(&image)
}

/// The first frame taken at or after `cycle`.
fn frame_after(camera: &mut CameraSubscriber, cycle: u64) -> Frame {
    loop {
        let f = next_frame(camera);
        if f.header.cycle >= cycle {
            return f;
        }
    }
}

#[test]
fn frames_are_numbered_stamped_and_show_the_marker_where_the_arm_is() {
    let _shared = mimic_test_support::shared();
    let daemon = Daemon::start("camera-frames").unwrap();
    let mut client = daemon.client().unwrap();
    let mut camera = CameraSubscriber::open(daemon.prefix()).unwrap();
    let mut tracker = MarkerTracker::new(TrackerConfig::default()).unwrap();

    let first = next_frame(&mut camera);
    let mut previous = first.header;
    for _ in 0..5 {
        let f = next_frame(&mut camera);
        let h = f.header;
        assert_eq!(h.format(), Some(FrameFormat::Rgb8));
        assert_eq!((h.width, h.height, h.stride), (800, 600, 2400));
        assert_eq!(f.pixels.len(), 2400 * 600);
        // 25 Hz at 1 kHz: every 40th cycle, no frame missing.
        assert_eq!(h.cycle % 40, 0, "{h:?}");
        assert_eq!(
            h.frame,
            previous.frame + 1,
            "frames are numbered without gaps"
        );
        assert_eq!(h.cycle, previous.cycle + 40);
        assert!((h.time_s - h.cycle as f64 * 0.001).abs() < 1e-12);
        previous = h;
    }
    let at_start = track(&mut tracker, &next_frame(&mut camera));
    assert_eq!(at_start.status, TrackStatus::Found, "{at_start:?}");

    // Move the gripper along +x (towards the far side of the table, away from
    // the camera at -y): the marker moves in the image.
    let req = CommandRequest::plane_move(client.next_request_id(), 0.6, &[[0.78, 0.2]]).unwrap();
    let run = run_goal(&mut client, &req, GOAL_TIMEOUT).unwrap();
    let moved = track(&mut tracker, &frame_after(&mut camera, run.end.cycle + 40));
    assert_eq!(moved.status, TrackStatus::Found, "{moved:?}");
    let du = moved.u - at_start.u;
    let dv = moved.v - at_start.v;
    // +y on the table is away from the camera (up in the image, smaller v);
    // +x is to the right (larger u).
    assert!(
        du > 10.0,
        "marker should move right: {at_start:?} -> {moved:?}"
    );
    assert!(
        dv < -5.0,
        "marker should move up: {at_start:?} -> {moved:?}"
    );
}

#[test]
fn an_obstacle_in_front_hides_the_marker_and_the_scene_changes_at_run_time() {
    let _shared = mimic_test_support::shared();
    let daemon = Daemon::start("camera-scene").unwrap();
    let mut client = daemon.client().unwrap();
    let mut camera = CameraSubscriber::open(daemon.prefix()).unwrap();
    let mut tracker = MarkerTracker::new(TrackerConfig::default()).unwrap();

    let scene = client.scene(REPLY_TIMEOUT).unwrap();
    assert_eq!(scene.count, 0);
    assert_eq!(scene.workspace[0], [0.45, -0.35]);
    let before = track(&mut tracker, &next_frame(&mut camera));
    assert!(before.found, "{before:?}");

    // A tall cylinder between the camera (at y = -1.5) and the marker over
    // (0.65, 0): the marker disappears from the image.
    let add =
        CommandRequest::add_obstacle(client.next_request_id(), 0.65, -0.5, 0.12, 1.2).unwrap();
    let reply = send_ok(&mut client, &add).unwrap();
    let id = reply.goal_id;
    assert!(id >= 1);
    let scene = client.scene(REPLY_TIMEOUT).unwrap();
    assert_eq!(scene.count, 1);
    assert_eq!(scene.obstacles()[0].id, id);
    assert_eq!(scene.obstacles()[0].radius, 0.12);
    let hidden = track(&mut tracker, &frame_after(&mut camera, reply.cycle + 1));
    assert!(
        !hidden.found,
        "the obstacle should hide the marker: {hidden:?}"
    );
    assert!(hidden.u.is_nan() && hidden.v.is_nan());

    // Refusals name their reason and field.
    let mut bad = add;
    bad.request_id = client.next_request_id();
    bad.obstacle.radius = 0.0;
    let r = client
        .request(&bad, REPLY_TIMEOUT)
        .unwrap()
        .outcome()
        .unwrap_err();
    assert_eq!((r.reason, r.index), (RejectReason::OutOfRange, Some(2)));
    let gone = CommandRequest::remove_obstacle(client.next_request_id(), id + 100);
    let r = client
        .request(&gone, REPLY_TIMEOUT)
        .unwrap()
        .outcome()
        .unwrap_err();
    assert_eq!(r.reason, RejectReason::UnknownObstacle);

    // Removed: the marker is back.
    let remove = CommandRequest::remove_obstacle(client.next_request_id(), id);
    let reply = send_ok(&mut client, &remove).unwrap();
    assert_eq!(client.scene(REPLY_TIMEOUT).unwrap().count, 0);
    let back = track(&mut tracker, &frame_after(&mut camera, reply.cycle + 1));
    assert!(back.found, "{back:?}");
    assert!((back.u - before.u).abs() < 1.0 && (back.v - before.v).abs() < 1.0);
}

#[test]
fn the_fast_mode_reports_the_projected_point_and_configured_obstacles_are_there() {
    let _shared = mimic_test_support::shared();
    let config = r#"
[camera]
mode = "fast"
rate_hz = 50.0

[[scene.obstacles]]
x = 0.65
y = -0.5
radius = 0.12
height = 1.2
"#;
    let daemon = Daemon::start_configured("camera-fast", config).unwrap();
    let mut client = daemon.client().unwrap();
    let mut camera = CameraSubscriber::open(daemon.prefix()).unwrap();
    let scene = client.scene(REPLY_TIMEOUT).unwrap();
    assert_eq!(scene.count, 1);
    assert_eq!(scene.obstacles()[0].id, 1);

    let f = next_frame(&mut camera);
    assert_eq!(f.header.format(), Some(FrameFormat::Point));
    assert!(f.pixels.is_empty());
    assert_eq!(f.header.cycle % 20, 0, "50 Hz at 1 kHz");
    // The configured obstacle stands between the camera and the marker.
    assert_eq!(f.header.point_status(), Some(PointStatus::Occluded));

    let remove = CommandRequest::remove_obstacle(client.next_request_id(), 1);
    let reply = send_ok(&mut client, &remove).unwrap();
    let f = frame_after(&mut camera, reply.cycle + 1);
    assert_eq!(f.header.point_status(), Some(PointStatus::Visible));
    let (u, v) = (f.header.point_u, f.header.point_v);
    assert!(
        u > 300.0 && u < 500.0 && v > 100.0 && v < 300.0,
        "({u}, {v})"
    );
}

//! Hardware-in-the-loop recording: a real `mimicd --backend sim --clock virtual`,
//! an obstacle added with `mimic scene add-obstacle`, a `mimic record --images`
//! process recording while the arm first visits the four workspace corners (the
//! robot's own calibration of the paper's four-corner map) and then moves in a
//! square around the obstacle. The MCAP is then read back here with the `mcap`
//! crate directly (not with the recorder's own reader), and the marker path the
//! recorder tracked in the camera frames is checked against the path the
//! controller commanded and the arm measured, through the four-corner mapping
//! fitted to the marker at the corners: no camera model anywhere.
//!
//! The file is left at `target/tmp/hil-square-around-obstacle.mcap`, where CI
//! reads it again with an independent reader (the `mcap` Python package,
//! `scripts/check_recording.py`). `mimic replay --verify` and `mimic plot` run
//! on it too.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use mimic_learner::perception::FourCornerMap;
use mimic_shm_types::CommandRequest;
use mimic_sim::{Kinematics, SimConfig};
use mimic_tests::{Daemon, GOAL_TIMEOUT, REPLY_TIMEOUT, mimic_binary, run_goal};
use serde_json::Value;

const CORNERS: [[f64; 2]; 4] = [[0.45, -0.35], [0.80, -0.35], [0.80, 0.35], [0.45, 0.35]];
const OBSTACLE: [f64; 2] = [0.65, 0.0];
const SQUARE: [[f64; 2]; 5] = [
    [0.55, -0.15],
    [0.75, -0.15],
    [0.75, 0.15],
    [0.55, 0.15],
    [0.55, -0.15],
];

fn output_path(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"));
    std::fs::create_dir_all(dir).unwrap();
    dir.join(name)
}

fn mimic(prefix: &str, args: &[&str]) -> std::process::Output {
    Command::new(mimic_binary().unwrap())
        .arg("--prefix")
        .arg(prefix)
        .args(args)
        .stdin(Stdio::null())
        .output()
        .unwrap()
}

/// Every message of `path`, by topic, as JSON (read with the `mcap` crate).
fn read_mcap(path: &Path) -> BTreeMap<String, Vec<Value>> {
    let bytes = std::fs::read(path).unwrap();
    let mut topics: BTreeMap<String, Vec<Value>> = BTreeMap::new();
    for message in mcap::MessageStream::new(&bytes).unwrap() {
        let message = message.unwrap();
        assert_eq!(message.channel.message_encoding, "json");
        let schema = message
            .channel
            .schema
            .as_ref()
            .expect("every channel has a schema");
        assert_eq!(schema.encoding, "jsonschema");
        let value: Value = serde_json::from_slice(&message.data).unwrap();
        topics
            .entry(message.channel.topic.clone())
            .or_default()
            .push(value);
    }
    topics
}

fn num(v: &Value, key: &str) -> f64 {
    v[key].as_f64().unwrap_or_else(|| panic!("{key} in {v}"))
}

fn cycle(v: &Value) -> u64 {
    v["cycle"].as_u64().unwrap()
}

/// Distance from `p` to the segment `a`-`b`.
fn to_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let t = (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / (dx * dx + dy * dy)).clamp(0.0, 1.0);
    ((p[0] - a[0] - t * dx).powi(2) + (p[1] - a[1] - t * dy).powi(2)).sqrt()
}

/// Whether `p` is inside the closed polygon `poly` (even-odd rule).
fn inside(p: [f64; 2], poly: &[[f64; 2]]) -> bool {
    let mut odd = false;
    for (i, a) in poly.iter().enumerate() {
        let b = poly[(i + 1) % poly.len()];
        if (a[1] > p[1]) != (b[1] > p[1])
            && p[0] < a[0] + (p[1] - a[1]) * (b[0] - a[0]) / (b[1] - a[1])
        {
            odd = !odd;
        }
    }
    odd
}

#[test]
fn a_recorded_square_around_an_obstacle_matches_the_commanded_path_in_the_image() {
    let _shared = mimic_test_support::shared();
    // Frames at 10 Hz: enough for the check, and `--images` (PNG, base64 in
    // JSON, about 1 MB a frame) holds the virtual clock back less.
    let daemon = Daemon::start_configured("record-square", "[camera]\nrate_hz = 10.0\n").unwrap();
    let prefix = daemon.prefix().to_owned();
    let mcap_path = output_path("hil-square-around-obstacle.mcap");
    let _ = std::fs::remove_file(&mcap_path);

    // The obstacle, through the CLI.
    let (x, y) = (OBSTACLE[0].to_string(), OBSTACLE[1].to_string());
    let added = mimic(
        &prefix,
        &[
            "scene",
            "add-obstacle",
            "--x",
            &x,
            "--y",
            &y,
            "--r",
            "0.04",
            "--height",
            "0.15",
        ],
    );
    assert!(added.status.success(), "{added:?}");

    // The recorder, as an operator would start it.
    let mut recorder = Command::new(mimic_binary().unwrap())
        .args(["--prefix", &prefix, "record", "--images", "--json", "--out"])
        .arg(&mcap_path)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut client = daemon.client().unwrap();
    // Let the recorder subscribe (it records from its first state sample).
    let start = client.latest_state(REPLY_TIMEOUT).unwrap().cycle;
    let deadline = Instant::now() + Duration::from_secs(20);
    while !mcap_path.exists() {
        assert!(Instant::now() < deadline, "the recorder did not start");
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(500));

    let mut goals = Vec::new();
    for corner in CORNERS {
        let req = CommandRequest::plane_move(client.next_request_id(), 1.0, &[corner]).unwrap();
        goals.push(run_goal(&mut client, &req, GOAL_TIMEOUT).unwrap());
    }
    // To the square's first corner, then once around it.
    let req = CommandRequest::plane_move(client.next_request_id(), 1.0, &SQUARE[..1]).unwrap();
    run_goal(&mut client, &req, GOAL_TIMEOUT).unwrap();
    let req = CommandRequest::plane_move(client.next_request_id(), 5.0, &SQUARE[1..]).unwrap();
    let square = run_goal(&mut client, &req, GOAL_TIMEOUT).unwrap();
    // A few more frames at rest, then stop the recorder like Ctrl-C does.
    let end = square.end.cycle + 200;
    while client.latest_state(REPLY_TIMEOUT).unwrap().cycle < end {
        std::thread::sleep(Duration::from_millis(5));
    }
    // SAFETY: kill(2) with a child's pid and SIGINT.
    unsafe { libc::kill(recorder.id() as i32, libc::SIGINT) };
    let deadline = Instant::now() + Duration::from_secs(60);
    let status = loop {
        if let Some(status) = recorder.try_wait().unwrap() {
            break status;
        }
        assert!(Instant::now() < deadline, "the recorder did not finish");
        std::thread::sleep(Duration::from_millis(20));
    };
    let output = recorder.wait_with_output().unwrap();
    assert!(
        status.success(),
        "mimic record: {status}; stderr: {}",
        String::from_utf8_lossy(&output.stderr)
    );
    let summary: Value = serde_json::from_slice(&output.stdout).unwrap();
    assert_eq!(summary["lost_states"], 0, "{summary}");
    assert_eq!(summary["lost_frames"], 0, "{summary}");
    assert!(summary["images"].as_u64().unwrap() > 50, "{summary}");

    // ---- read it back with the mcap crate ----
    let topics = read_mcap(&mcap_path);
    let states = &topics["/mimic/state"];
    let markers = &topics["/mimic/markers"];
    let events = &topics["/mimic/goal_events"];
    let scenes = &topics["/mimic/scene"];
    assert!(cycle(&states[0]) <= start + 2000, "recording began late");
    for w in states.windows(2) {
        assert_eq!(cycle(&w[1]), cycle(&w[0]) + 1, "a state sample is missing");
    }
    for w in markers.windows(2) {
        assert_eq!(
            num(&w[1], "frame"),
            num(&w[0], "frame") + 1.0,
            "a frame is missing"
        );
    }
    assert_eq!(topics["/mimic/camera"].len(), markers.len());
    let last_scene = scenes.last().unwrap();
    let obstacle = &last_scene["obstacles"][0];
    assert_eq!((num(obstacle, "x"), num(obstacle, "radius")), (0.65, 0.04));
    let state_at: BTreeMap<u64, &Value> = states.iter().map(|s| (cycle(s), s)).collect();
    let finished = |goal: u64| {
        events
            .iter()
            .find(|e| e["goal_id"] == goal && e["kind"] == "finished")
            .map(cycle)
            .unwrap_or_else(|| panic!("goal {goal} has no finished event"))
    };
    let marker_after = |c: u64| {
        markers
            .iter()
            .find(|m| cycle(m) >= c)
            .unwrap_or_else(|| panic!("no frame after cycle {c}"))
    };

    // The robot's own four-corner map: the marker seen at each corner.
    let mut image_corners = [[0.0; 2]; 4];
    for (i, g) in goals.iter().enumerate() {
        let m = marker_after(finished(g.reply.goal_id) + 1);
        assert_eq!(m["found"], true, "marker at corner {i}: {m}");
        image_corners[i] = [num(m, "u"), num(m, "v")];
    }
    let map = FourCornerMap::new(CORNERS, image_corners).unwrap();

    // The square: every frame of it shows the marker, where the mapping puts
    // the measured flange and near where it puts the commanded one.
    let kinematics = Kinematics::new(SimConfig::default().geometry);
    let (from, to) = (square.reply.cycle, finished(square.reply.goal_id));
    let mut path = Vec::new();
    let (mut worst_measured, mut worst_commanded, mut sum_sq, mut n) = (0.0f64, 0.0f64, 0.0, 0);
    for m in markers.iter().filter(|m| (from..=to).contains(&cycle(m))) {
        assert_eq!(
            m["found"], true,
            "the obstacle must not hide the marker: {m}"
        );
        let seen = [num(m, "u"), num(m, "v")];
        let s = state_at[&cycle(m)];
        let ee = [s["ee"][0].as_f64().unwrap(), s["ee"][1].as_f64().unwrap()];
        let q: Vec<f64> = s["setpoint"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        let commanded = kinematics.forward(&q.try_into().unwrap()).translation;
        let px = |xy: [f64; 2]| map.to_image(xy).unwrap();
        let e_measured = {
            let p = px(ee);
            (p[0] - seen[0]).hypot(p[1] - seen[1])
        };
        let e_commanded = {
            let p = px([commanded[0], commanded[1]]);
            (p[0] - seen[0]).hypot(p[1] - seen[1])
        };
        worst_measured = worst_measured.max(e_measured);
        worst_commanded = worst_commanded.max(e_commanded);
        sum_sq += e_measured * e_measured;
        n += 1;
        path.push(seen);
    }
    assert!(n > 40, "{n} frames of the square");
    // The recorded marker path goes around the obstacle, in the image too.
    assert!(inside(map.to_image(OBSTACLE).unwrap(), &path));
    // The spline through the waypoints passes through each of them, and so
    // does the marker path, through the mapping.
    let mut path_closed = path.clone();
    path_closed.push(path[0]);
    let far = SQUARE
        .iter()
        .map(|c| {
            let p = map.to_image(*c).unwrap();
            path_closed
                .windows(2)
                .map(|w| to_segment(p, w[0], w[1]))
                .fold(f64::INFINITY, f64::min)
        })
        .fold(0.0f64, f64::max);
    println!(
        "marker vs mapped measured flange: max {worst_measured:.2} px, rms {:.2} px; vs commanded: max {worst_commanded:.2} px; \
         farthest commanded waypoint from the marker path: {far:.2} px ({n} frames)",
        (sum_sq / n as f64).sqrt()
    );
    // Bounds: the 4-corner homography ignores the lens's barrel distortion
    // (k1 = -0.05) and the pixel noise (sigma 2 levels) moves the centroid.
    assert!(worst_measured < 3.0, "{worst_measured} px");
    assert!(worst_commanded < 4.0, "{worst_commanded} px");
    assert!(far < 2.0, "{far} px");

    // The CLI reads the same file: replay reproduces it bit for bit, plot draws it.
    let replay = mimic(
        &prefix,
        &["replay", mcap_path.to_str().unwrap(), "--verify", "--json"],
    );
    assert!(replay.status.success(), "{replay:?}");
    let report: Value = serde_json::from_slice(&replay.stdout).unwrap();
    assert_eq!(report["identical"], true, "{report}");
    assert!(
        report["commands_replayed"].as_u64().unwrap() >= 6,
        "{report}"
    );
    let png = output_path("hil-square-around-obstacle.png");
    let plot = mimic(
        &prefix,
        &[
            "plot",
            mcap_path.to_str().unwrap(),
            "--out",
            png.to_str().unwrap(),
        ],
    );
    assert!(plot.status.success(), "{plot:?}");
    assert!(std::fs::metadata(&png).unwrap().len() > 10_000);
}

//! Online trials per second through a running `mimicd --backend sim --clock
//! virtual`, the robot before and after window tracking side by side in one
//! run, with the rendered camera and with the camera's fast mode:
//!
//! | variant | daemon camera | [`Tracking`] |
//! |---|---|---|
//! | `image, whole frames` (before) | rendered 800 × 600 | [`Tracking::WholeFrames`]: every frame copied and searched whole, the goal's end waited for with the next frame |
//! | `image, window` (after) | rendered 800 × 600 | [`Tracking::Window`]: frames read in shared memory, the marker searched in a window (whole frame as the fallback), the last way point from the last frame at rest |
//! | `fast, whole frames` (before) | `[camera] mode = "fast"` | [`Tracking::WholeFrames`] |
//! | `fast, window` (after) | `[camera] mode = "fast"` | [`Tracking::Window`] |
//!
//! Each round runs every variant once, in this order, on a freshly connected
//! robot: `--trials` trials (default 40) of four trajectories in turn (the
//! null trajectory, a reach across the workspace, a half circle, an S-curve:
//! those of `tests/tests/transfer_online.rs`), each an approach (1.25 s) and a
//! 2.75 s DCT goal, 4 s of control time. Only the trials are timed. Afterwards
//! each trial's observation is compared with the offline robot's for the same
//! coefficients (worst and mean distance per way point, pixels), and the CPU
//! time of the daemon's threads and of this process per trial is read from
//! `/proc` (Linux; zero elsewhere). First, the tracker's cost on one rendered
//! frame, whole and in a window, is printed.
//!
//! ```sh
//! cargo build --release -p mimic-daemon --bin mimicd    # the daemon it starts
//! cargo bench -p mimic-learner --bench online            # 3 rounds x 40 trials per variant
//! cargo bench -p mimic-learner --bench online -- --trials 100 --rounds 5
//! ```
//!
//! The daemon is `<target>/release/mimicd` (next to this bench's `deps/`), or
//! `$MIMICD`. Without `--bench` (`cargo test --all-targets`) one round of one
//! trial per variant runs as a smoke test, and nothing runs when no `mimicd`
//! has been built. Results go to BENCHMARKS.md (run J), never into a test.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use mimic_client::Client;
use mimic_learner::perception::{
    MarkerTracker, RgbImage, TrackerConfig, WindowConfig, WindowTracker,
};
use mimic_learner::transfer::online::{FrameCounts, OnlineOptions, Tracking};
use mimic_learner::transfer::{
    OfflineRobot, OnlineRobot, TrajectorySpec, TrialOutcome, TrialRobot,
};
use mimic_sim::{CameraConfig, EePlane, Renderer, Scene};

/// One `mimicd` process, killed when dropped.
struct Daemon {
    child: Child,
    prefix: String,
}

impl Daemon {
    fn start(binary: &PathBuf, name: &str, config: Option<&str>) -> Daemon {
        let prefix = format!("bench-online-{name}-{}", std::process::id());
        let mut cmd = Command::new(binary);
        cmd.args([
            "--backend",
            "sim",
            "--clock",
            "virtual",
            "--log-level",
            "warn",
        ])
        .args(["--prefix", &prefix])
        .stdin(Stdio::null())
        .stdout(Stdio::null());
        if let Some(text) = config {
            let path = std::env::temp_dir().join(format!("{prefix}.toml"));
            std::fs::write(&path, text).unwrap();
            cmd.arg("--config").arg(path);
        }
        let child = cmd.spawn().unwrap();
        let started = Instant::now();
        while Client::connect(&prefix).is_err() {
            assert!(
                started.elapsed() < Duration::from_secs(20),
                "mimicd on {prefix} did not start"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
        Daemon { child, prefix }
    }
}

impl Drop for Daemon {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// CPU time (user + system) of every thread of process `pid`, by thread
/// name, in clock ticks; empty where `/proc` is not there.
fn thread_cpu(pid: u32) -> Vec<(String, u64)> {
    let Ok(tasks) = std::fs::read_dir(format!("/proc/{pid}/task")) else {
        return Vec::new();
    };
    let mut out: Vec<(String, u64)> = Vec::new();
    for task in tasks.flatten() {
        let Ok(stat) = std::fs::read_to_string(task.path().join("stat")) else {
            continue;
        };
        let (Some(open), Some(close)) = (stat.find('('), stat.rfind(')')) else {
            continue;
        };
        let name = stat[open + 1..close].to_owned();
        let fields: Vec<&str> = stat[close + 2..].split(' ').collect();
        let ticks = |i: usize| {
            fields
                .get(i)
                .and_then(|v| v.parse::<u64>().ok())
                .unwrap_or(0)
        };
        let t = ticks(11) + ticks(12);
        match out.iter_mut().find(|(n, _)| *n == name) {
            Some((_, sum)) => *sum += t,
            None => out.push((name, t)),
        }
    }
    out
}

fn ticks_of(list: &[(String, u64)], name: &str) -> u64 {
    list.iter().filter(|(n, _)| n == name).map(|(_, t)| t).sum()
}

/// Milliseconds per trial of `name`'s CPU between two readings.
fn ms_per_trial(
    before: &[(String, u64)],
    after: &[(String, u64)],
    name: &str,
    trials: usize,
) -> f64 {
    let ticks = ticks_of(after, name).saturating_sub(ticks_of(before, name));
    // Clock ticks are 10 ms on Linux (USER_HZ = 100).
    ticks as f64 * 10.0 / trials as f64
}

fn encode(spec: &TrajectorySpec, f: impl Fn(f64) -> [f64; 2]) -> Vec<f64> {
    let n = spec.waypoints;
    let pts: Vec<[f64; 2]> = (0..n).map(|i| f(i as f64 / (n - 1) as f64)).collect();
    spec.encode(&pts)
}

/// The trajectories of `tests/tests/transfer_online.rs`.
fn trajectories(spec: &TrajectorySpec) -> Vec<Vec<f64>> {
    let [cx, cy] = spec.origin;
    let min_jerk = |s: f64| 10.0 * s.powi(3) - 15.0 * s.powi(4) + 6.0 * s.powi(5);
    vec![
        spec.null(),
        encode(spec, |s| {
            let s = min_jerk(s);
            [0.50 + 0.25 * s, -0.25 + 0.50 * s]
        }),
        encode(spec, |s| {
            let a = std::f64::consts::PI * (s - 0.5);
            [cx + 0.12 * a.cos() - 0.06, cy + 0.2 * a.sin()]
        }),
        (0..spec.dim())
            .map(|i| 0.05 * ((i as f64 * 1.3).sin() + 0.2))
            .collect(),
    ]
}

struct Result_ {
    variant: &'static str,
    round: usize,
    trials_per_s: f64,
    /// Median and 90th percentile of one trial's wall time, milliseconds.
    median_ms: f64,
    p90_ms: f64,
    worst_px: f64,
    mean_px: f64,
    unseen: usize,
    cpu_ms: [f64; 4],
    frames: FrameCounts,
    mode: &'static str,
}

fn run_variant(
    daemon: &Daemon,
    variant: &'static str,
    tracking: Tracking,
    round: usize,
    trials: usize,
) -> Result_ {
    let options = OnlineOptions {
        tracking,
        ..OnlineOptions::default()
    };
    let mut robot = OnlineRobot::connect(&daemon.prefix, None, options).unwrap();
    let spec = *robot.spec();
    let thetas = trajectories(&spec);
    let mut seen = Vec::with_capacity(trials);
    let daemon_before = thread_cpu(daemon.child.id());
    let me_before = thread_cpu(std::process::id());
    let mut each = Vec::with_capacity(trials);
    let started = Instant::now();
    for i in 0..trials {
        let theta = &thetas[i % thetas.len()];
        let t = Instant::now();
        let outcome = robot.try_trajectory(theta).unwrap();
        each.push(t.elapsed().as_secs_f64() * 1e3);
        match outcome {
            TrialOutcome::Executed(obs) => seen.push((i % thetas.len(), obs.image)),
            other => panic!("{variant}: trial {i} not executed: {other:?}"),
        }
    }
    let elapsed = started.elapsed().as_secs_f64();
    each.sort_by(f64::total_cmp);
    let median_ms = each[each.len() / 2];
    let p90_ms = each[(each.len() * 9 / 10).min(each.len() - 1)];
    let daemon_after = thread_cpu(daemon.child.id());
    let me_after = thread_cpu(std::process::id());
    let cpu = |name: &str, before: &[(String, u64)], after: &[(String, u64)]| {
        ms_per_trial(before, after, name, trials)
    };
    let me_ticks = |l: &[(String, u64)]| -> Vec<(String, u64)> {
        vec![("all".into(), l.iter().map(|(_, t)| t).sum())]
    };
    let cpu_ms = [
        cpu("mimicd", &daemon_before, &daemon_after),
        cpu("mimicd-ipc", &daemon_before, &daemon_after),
        cpu("mimicd-camera", &daemon_before, &daemon_after),
        cpu("all", &me_ticks(&me_before), &me_ticks(&me_after)),
    ];
    let frames = robot.frame_counts();
    let mode = robot.observation_mode();
    drop(robot);

    let mut offline = OfflineRobot::with_defaults(Some(spec)).unwrap();
    let (mut worst, mut sum, mut count, mut unseen) = (0.0f64, 0.0, 0usize, 0usize);
    for (k, online) in &seen {
        let TrialOutcome::Executed(obs) = offline.try_trajectory(&thetas[*k]).unwrap() else {
            panic!("offline refused trajectory {k}");
        };
        for (a, b) in online.iter().zip(&obs.image) {
            match (a, b) {
                (Some(a), Some(b)) => {
                    let d = (a[0] - b[0]).hypot(a[1] - b[1]);
                    worst = worst.max(d);
                    sum += d;
                    count += 1;
                }
                _ => unseen += 1,
            }
        }
    }
    Result_ {
        variant,
        round,
        trials_per_s: trials as f64 / elapsed,
        median_ms,
        p90_ms,
        worst_px: worst,
        mean_px: sum / count.max(1) as f64,
        unseen,
        cpu_ms,
        frames,
        mode,
    }
}

/// Microseconds per frame of the tracker on a rendered default frame (the
/// marker over the workspace centre, two obstacles): the whole frame, and the
/// window a [`WindowTracker`] predicts for a marker moving 8 px per frame.
fn tracking_cost(repeats: u32) -> (f64, f64, usize) {
    let config = CameraConfig::default();
    let mut renderer = Renderer::new(&config).unwrap();
    let mut scene = Scene::default();
    scene.add(0.60, 0.05, 0.04, 0.15).unwrap();
    scene.add(0.72, -0.20, 0.05, 0.25).unwrap();
    let mut frame = vec![0u8; renderer.frame_len()];
    let (w, h) = (config.width as usize, config.height as usize);
    let flange = [0.625, 0.0, EePlane::default().z()];
    renderer
        .render(&scene, scene.marker_centre(flange), 7, &mut frame)
        .unwrap();
    let image = RgbImage::new(w, h, 3 * w, &frame).unwrap();
    let mut tracker = MarkerTracker::new(TrackerConfig::default()).unwrap();
    let seen = tracker.track(&image);
    assert!(seen.found, "{seen:?}");
    let started = Instant::now();
    for _ in 0..repeats {
        std::hint::black_box(tracker.track(std::hint::black_box(&image)));
    }
    let whole = started.elapsed().as_secs_f64() * 1e6 / f64::from(repeats);
    let mut follower = WindowTracker::new(tracker, WindowConfig::default()).unwrap();
    // Two sightings 8 px apart, one frame period each: the window for the next.
    let mut shifted = frame.clone();
    follower.track(&image, 0.0);
    renderer
        .render(
            &scene,
            scene.marker_centre([0.625, 0.008, EePlane::default().z()]),
            8,
            &mut shifted,
        )
        .unwrap();
    follower.track(&RgbImage::new(w, h, 3 * w, &shifted).unwrap(), 1.0);
    let window = follower.window_at(2.0, w, h).unwrap();
    let tracker = follower.tracker_mut();
    let started = Instant::now();
    for _ in 0..repeats * 10 {
        std::hint::black_box(tracker.track_window(std::hint::black_box(&image), window));
    }
    let windowed = started.elapsed().as_secs_f64() * 1e6 / f64::from(repeats * 10);
    (whole, windowed, window.width() * window.height())
}

fn mimicd_binary() -> Option<PathBuf> {
    if let Some(path) = std::env::var_os("MIMICD") {
        return Some(PathBuf::from(path));
    }
    let exe = std::env::current_exe().ok()?;
    let path = exe.parent()?.parent()?.join("mimicd");
    path.exists().then_some(path)
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let bench = args.iter().any(|a| a == "--bench");
    let value = |name: &str| -> Option<usize> {
        let i = args.iter().position(|a| a == name)?;
        args.get(i + 1)?.parse().ok()
    };
    let trials = value("--trials").unwrap_or(if bench { 40 } else { 1 });
    let rounds = value("--rounds").unwrap_or(if bench { 3 } else { 1 });
    let (whole, windowed, window_px) = tracking_cost(if bench { 300 } else { 3 });
    println!(
        "tracking one rendered 800 x 600 frame: whole {whole:.1} us, window of {window_px} px {windowed:.2} us ({:.0}x)",
        whole / windowed
    );
    let Some(binary) = mimicd_binary() else {
        eprintln!(
            "online bench: no mimicd next to this bench (build it: cargo build --release -p mimic-daemon --bin mimicd, or set MIMICD); skipped"
        );
        return;
    };
    eprintln!(
        "online bench: {} ({trials} trials x {rounds} rounds per variant)",
        binary.display()
    );
    let image = Daemon::start(&binary, "image", None);
    let fast = Daemon::start(&binary, "fast", Some("[camera]\nmode = \"fast\"\n"));
    let variants: [(&'static str, &Daemon, Tracking); 4] = [
        (
            "image, whole frames (before)",
            &image,
            Tracking::WholeFrames,
        ),
        ("image, window (after)", &image, Tracking::Window),
        ("fast, whole frames (before)", &fast, Tracking::WholeFrames),
        ("fast, window (after)", &fast, Tracking::Window),
    ];
    let mut results = Vec::new();
    for round in 1..=rounds {
        for (name, daemon, tracking) in variants {
            let r = run_variant(daemon, name, tracking, round, trials);
            eprintln!(
                "round {round} {name}: {:.1} trials/s, worst {:.3} px",
                r.trials_per_s, r.worst_px
            );
            results.push(r);
        }
    }
    println!(
        "| variant | round | trials/s | median ms/trial | p90 ms/trial | worst px | mean px | unseen | loop ms/trial | ipc ms/trial | camera ms/trial | learner ms/trial | frames: window / whole / points / dropped | observed |"
    );
    println!("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---|---|");
    for r in &results {
        let f = r.frames;
        println!(
            "| {} | {} | {:.1} | {:.1} | {:.1} | {:.3} | {:.3} | {} | {:.1} | {:.1} | {:.1} | {:.1} | {} / {} / {} / {} | {} |",
            r.variant,
            r.round,
            r.trials_per_s,
            r.median_ms,
            r.p90_ms,
            r.worst_px,
            r.mean_px,
            r.unseen,
            r.cpu_ms[0],
            r.cpu_ms[1],
            r.cpu_ms[2],
            r.cpu_ms[3],
            f.window,
            f.whole,
            f.points,
            f.dropped,
            r.mode
        );
    }
    println!();
    println!(
        "| round | image: after ÷ before | fast: after ÷ before | fast after ÷ image before | the same by median trial: image | fast | fast after ÷ image before |"
    );
    println!("|---:|---:|---:|---:|---:|---:|---:|");
    for round in 1..=rounds {
        let of = |v: &str| {
            results
                .iter()
                .find(|r| r.round == round && r.variant.starts_with(v))
        };
        let rate = |v: &str| of(v).map_or(f64::NAN, |r| r.trials_per_s);
        let median = |v: &str| of(v).map_or(f64::NAN, |r| 1e3 / r.median_ms);
        println!(
            "| {round} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} |",
            rate("image, window") / rate("image, whole"),
            rate("fast, window") / rate("fast, whole"),
            rate("fast, window") / rate("image, whole"),
            median("image, window") / median("image, whole"),
            median("fast, window") / median("fast, whole"),
            median("fast, window") / median("image, whole"),
        );
    }
}

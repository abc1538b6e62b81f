//! Sustained throughput of the recorder's writer: encode and write one second
//! of a 1 kHz daemon's data to an MCAP file in the temp dir.
//!
//! Run: `cargo bench -p mimic-tools --bench record`.
//!
//! - `one_second`: 1000 [`StateSample`]s, 25 marker observations (a 25 fps
//!   camera), 3 command records and 2 goal events, then the file is
//!   finalised; throughput in elements = control cycles, so criterion's
//!   "elem/s" is the number of cycles per second of wall time the writer
//!   sustains (a live daemon needs 1000).
//! - `one_second_with_images`: the same plus 25 camera images of 800 x 600
//!   RGB8 (a synthetic frame of flat colours like the simulated camera's:
//!   table, obstacles, the green marker, a little noise-free shading),
//!   PNG-encoded and written as `foxglove.CompressedImage`.
//! - `one_second_with_noisy_images`: the same with the simulated camera's
//!   default pixel noise (about 2 grey levels standard deviation) on top,
//!   which is what a `camera.mode = "render"` frame looks like and what makes
//!   its PNG about 1 MB.
//! - `png_encode_800x600{,_noisy}`: one image's PNG encoding alone.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    missing_docs,
    missing_debug_implementations
)]

use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use mimic_shm_types::command::CommandReply;
use mimic_shm_types::{
    AbortReason, CommandKind, CommandRecord, CommandRequest, GoalEvent, GoalEventKind, Header,
    Mode, StateSample,
};
use mimic_tools::recording::{
    EndReason, MarkerRecord, RecorderCounters, RecordingInfo, RecordingWriter, encode_png,
};

const CYCLES: u64 = 1000;
const FRAMES: u64 = 25;
const WIDTH: u32 = 800;
const HEIGHT: u32 = 600;

fn states() -> Vec<StateSample> {
    (0..CYCLES)
        .map(|c| {
            let mut s = StateSample::zeroed();
            let t = c as f64 * 0.001;
            s.cycle = c;
            s.time_s = t;
            s.period_s = 0.001;
            s.mode = Mode::Moving.code();
            s.goal_id = 3;
            s.backend = 1;
            for j in 0..6 {
                let w = 0.7 + 0.3 * j as f64;
                s.joints[j] = (w * t).sin() * 0.8;
                s.joint_vel[j] = (w * t).cos() * 0.8 * w;
                s.setpoint[j] = s.joints[j] + 1e-5 * (t * 3.1).sin();
                s.setpoint_vel[j] = s.joint_vel[j] * 1.0001;
                s.setpoint_acc[j] = -(w * t).sin() * 0.8 * w * w;
                s.limits.pos_min[j] = -2.7;
                s.limits.pos_max[j] = 2.7;
                s.limits.vel[j] = 2.5;
                s.limits.acc[j] = 6.0;
                s.limits.jerk[j] = 60.0;
            }
            s.ee = [0.6 + 0.1 * t.cos(), 0.1 * t.sin(), 0.3];
            s.compute_ns = 1400 + c % 97;
            s
        })
        .collect()
}

fn markers() -> Vec<MarkerRecord> {
    (0..FRAMES)
        .map(|f| MarkerRecord {
            frame: f,
            cycle: f * 40,
            time_s: f as f64 * 0.04,
            found: true,
            u: Some(400.0 + 0.37 * f as f64),
            v: Some(300.0 - 0.21 * f as f64),
            status: "found".into(),
            pixels: Some(314),
            width: WIDTH,
            height: HEIGHT,
            scene_revision: 1,
        })
        .collect()
}

fn commands() -> Vec<CommandRecord> {
    let reqs = [
        CommandRequest::plane_move(1, 2.0, &[[0.6, 0.1], [0.7, -0.1], [0.65, 0.0]]).unwrap(),
        CommandRequest::add_obstacle(2, 0.65, 0.0, 0.04, 0.3).unwrap(),
        CommandRequest::new(CommandKind::Stop, 3),
    ];
    reqs.iter()
        .enumerate()
        .map(|(i, q)| CommandRecord {
            header: Header::CURRENT,
            sequence: i as u64,
            reply: CommandReply::accepted(q.request_id, i as u64 + 1, 100 * i as u64),
            request: *q,
        })
        .collect()
}

fn events() -> Vec<GoalEvent> {
    [GoalEventKind::Started, GoalEventKind::Aborted]
        .iter()
        .enumerate()
        .map(|(i, k)| GoalEvent {
            header: Header::CURRENT,
            kind: k.code(),
            reason: if i == 0 {
                0
            } else {
                AbortReason::Stopped.code()
            },
            goal_id: 1,
            request_id: 1,
            cycle: 500 * i as u64,
            time_s: 0.5 * i as f64,
            joints: [0.1; 6],
            ee: [0.6, 0.0, 0.3],
        })
        .collect()
}

/// A camera-like frame: sky, table, two obstacles, the green marker disc, the
/// arm as a grey bar; shifted by `shift` pixels so frames differ.
fn frame(shift: usize) -> Vec<u8> {
    let (w, h) = (WIDTH as usize, HEIGHT as usize);
    let mut px = vec![0u8; 3 * w * h];
    for row in 0..h {
        for col in 0..w {
            let c: [u8; 3] = if row < 220 {
                [200, 210, 225]
            } else {
                [150, 120, 90]
            };
            let obstacle = (col as i64 - 300).pow(2) + (row as i64 - 380).pow(2) < 40 * 40
                || (col as i64 - 560).pow(2) + (row as i64 - 420).pow(2) < 30 * 30;
            let c = if obstacle {
                [180, 40, 40]
            } else if (380 + shift..420 + shift).contains(&col) && (120..300).contains(&row) {
                [90, 90, 95]
            } else if (col as i64 - (400 + shift) as i64).pow(2) + (row as i64 - 110).pow(2)
                < 12 * 12
            {
                [30, 200, 50]
            } else {
                c
            };
            px[3 * (row * w + col)..][..3].copy_from_slice(&c);
        }
    }
    px
}

/// `frame` with noise of about `std` grey levels (a sum of four uniform
/// draws: close enough to the camera's Gaussian for the encoder).
fn noisy(frame: &[u8], std: f64, seed: u64) -> Vec<u8> {
    let mut state = seed | 1;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    // The sum of four U(0, 1) has variance 1/3.
    let scale = std * 3f64.sqrt();
    frame
        .iter()
        .map(|&c| {
            let n = (next() + next() + next() + next() - 2.0) * scale;
            (f64::from(c) + n).round().clamp(0.0, 255.0) as u8
        })
        .collect()
}

fn temp(tag: &str) -> PathBuf {
    std::env::temp_dir().join(format!("mimic-bench-{tag}-{}.mcap", std::process::id()))
}

fn write_second(
    path: &Path,
    states: &[StateSample],
    markers: &[MarkerRecord],
    commands: &[CommandRecord],
    events: &[GoalEvent],
    frames: Option<&[Vec<u8>]>,
) {
    let info = RecordingInfo::new("bench", "rate_hz = 1000.0\n", 0.001);
    let mut w = RecordingWriter::create(path, &info).unwrap();
    let mut m = markers.iter();
    for (i, s) in states.iter().enumerate() {
        w.write_state(s).unwrap();
        if i % 40 == 0
            && let Some(marker) = m.next()
        {
            w.write_marker(marker).unwrap();
            if let Some(frames) = frames {
                let f = &frames[marker.frame as usize % frames.len()];
                let png = encode_png(WIDTH, HEIGHT, 3 * WIDTH as usize, f).unwrap();
                w.write_png(marker.cycle, &png).unwrap();
            }
        }
    }
    for c in commands {
        w.write_command(c).unwrap();
    }
    for e in events {
        w.write_event(e).unwrap();
    }
    black_box(
        w.finish(&RecorderCounters::clean(EndReason::Duration))
            .unwrap(),
    );
}

fn bench(c: &mut Criterion) {
    let states = states();
    let markers = markers();
    let commands = commands();
    let events = events();
    let frames: Vec<Vec<u8>> = (0..5).map(|i| frame(i * 7)).collect();
    let noisy_frames: Vec<Vec<u8>> = frames
        .iter()
        .enumerate()
        .map(|(i, f)| noisy(f, 2.0, i as u64 + 1))
        .collect();

    let mut g = c.benchmark_group("record_writer");
    g.throughput(Throughput::Elements(CYCLES));
    g.measurement_time(Duration::from_secs(5));
    let path = temp("plain");
    g.bench_function("one_second", |b| {
        b.iter(|| write_second(&path, &states, &markers, &commands, &events, None))
    });
    let size = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
    eprintln!("one_second: file of {size} bytes");
    let _ = std::fs::remove_file(&path);
    g.sample_size(10);
    let path = temp("images");
    g.bench_function("one_second_with_images", |b| {
        b.iter(|| write_second(&path, &states, &markers, &commands, &events, Some(&frames)))
    });
    let size = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
    eprintln!("one_second_with_images: file of {size} bytes");
    let _ = std::fs::remove_file(&path);
    let path = temp("noisy");
    g.bench_function("one_second_with_noisy_images", |b| {
        b.iter(|| {
            write_second(
                &path,
                &states,
                &markers,
                &commands,
                &events,
                Some(&noisy_frames),
            )
        })
    });
    let size = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
    eprintln!("one_second_with_noisy_images: file of {size} bytes");
    let _ = std::fs::remove_file(&path);
    g.finish();

    let mut g = c.benchmark_group("record_png");
    g.throughput(Throughput::Elements(1));
    g.bench_function("png_encode_800x600", |b| {
        b.iter(|| encode_png(WIDTH, HEIGHT, 3 * WIDTH as usize, black_box(&frames[0])).unwrap())
    });
    g.bench_function("png_encode_800x600_noisy", |b| {
        b.iter(|| {
            encode_png(
                WIDTH,
                HEIGHT,
                3 * WIDTH as usize,
                black_box(&noisy_frames[0]),
            )
            .unwrap()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);

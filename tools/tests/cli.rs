//! End-to-end tests of the `mimic` CLI against real `mimicd` processes
//! (`--backend sim --clock virtual`, one unique prefix per test).
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::sync::OnceLock;
use std::sync::atomic::{AtomicU32, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use mimic_client::Client;
use serde_json::Value;

/// Longest any single CLI invocation may take before the test calls it a hang.
const HANG: Duration = Duration::from_secs(30);

fn mimic_bin() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_mimic"))
}

/// `mimicd` next to `mimic` (same target dir and profile), built on first use
/// if it is not there yet.
fn mimicd_bin() -> &'static Path {
    static BIN: OnceLock<PathBuf> = OnceLock::new();
    BIN.get_or_init(|| {
        let mimic = mimic_bin();
        let dir = mimic.parent().expect("the mimic binary has a directory");
        let path = dir.join("mimicd");
        if !path.is_file() {
            let cargo = std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into());
            let mut build = Command::new(cargo);
            build.args(["build", "-p", "mimic-daemon", "--bin", "mimicd"]);
            if dir.file_name().is_some_and(|n| n == "release") {
                build.arg("--release");
            }
            let status = build
                .status()
                .expect("could not run cargo to build mimicd");
            assert!(
                status.success() && path.is_file(),
                "mimicd is needed at {} and `cargo build -p mimic-daemon --bin mimicd` failed ({status}); build it first",
                path.display()
            );
        }
        path
    })
}

/// A unique prefix for this test process.
fn unique_prefix(tag: &str) -> String {
    static N: AtomicU32 = AtomicU32::new(0);
    format!(
        "clitest-{tag}-{}-{}",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    )
}

/// A running `mimicd` child: SIGTERM on drop, SIGKILL if it does not exit.
struct Daemon {
    child: Child,
    prefix: String,
}

impl Daemon {
    fn start(tag: &str) -> Daemon {
        Daemon::start_with(tag, &["--backend", "sim", "--clock", "virtual"])
    }

    /// A daemon driving the arm at `robot` over UDP, on its own clock.
    fn start_udp(tag: &str, robot: &str) -> Daemon {
        Daemon::start_with(
            tag,
            &["--backend", "udp", "--robot", robot, "--clock", "realtime"],
        )
    }

    fn start_with(tag: &str, backend: &[&str]) -> Daemon {
        // This process connects too (to see when the daemon is up): keep iceoryx2 quiet.
        iceoryx2::prelude::set_log_level(iceoryx2::prelude::LogLevel::Error);
        let prefix = unique_prefix(tag);
        let child = Command::new(mimicd_bin())
            .args(backend)
            .args(["--log-level", "error"])
            .args(["--prefix", &prefix])
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .spawn()
            .expect("spawning mimicd");
        let mut daemon = Daemon { child, prefix };
        let start = Instant::now();
        loop {
            if Client::connect(&daemon.prefix).is_ok() {
                return daemon;
            }
            if let Some(status) = daemon.child.try_wait().unwrap() {
                panic!("mimicd exited early: {status}");
            }
            assert!(
                start.elapsed() < Duration::from_secs(10),
                "mimicd did not serve {} within 10 s",
                daemon.prefix
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// `mimic --prefix <P> <args>`, run to completion.
    fn mimic(&self, args: &[&str]) -> Run {
        let mut full = vec!["--prefix", self.prefix.as_str()];
        full.extend_from_slice(args);
        mimic(&full)
    }

    /// `mimic --prefix <P> <args>`, left running.
    fn spawn(&self, args: &[&str]) -> Child {
        Command::new(mimic_bin())
            .args(["--prefix", &self.prefix])
            .args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawning mimic")
    }

    fn status(&self) -> Value {
        let r = self.mimic(&["status", "--json"]);
        assert_eq!(r.code(), 0, "status failed: {}", r.stderr);
        r.json()
    }
}

impl Drop for Daemon {
    fn drop(&mut self) {
        if let Ok(pid) = libc::pid_t::try_from(self.child.id()) {
            // SAFETY: signalling our own, not yet reaped child.
            unsafe {
                libc::kill(pid, libc::SIGTERM);
            }
        }
        if wait_timeout(&mut self.child, Duration::from_secs(5)).is_none() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

fn wait_timeout(child: &mut Child, timeout: Duration) -> Option<ExitStatus> {
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            return Some(status);
        }
        if start.elapsed() >= timeout {
            return None;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// What a finished invocation printed.
#[derive(Debug)]
struct Run {
    status: ExitStatus,
    stdout: String,
    stderr: String,
    took: Duration,
}

impl Run {
    fn code(&self) -> i32 {
        self.status.code().unwrap_or(-1)
    }

    fn json(&self) -> Value {
        serde_json::from_str(&self.stdout)
            .unwrap_or_else(|e| panic!("not JSON ({e}): {:?}", self.stdout))
    }
}

fn reader(mut pipe: impl Read + Send + 'static) -> JoinHandle<String> {
    std::thread::spawn(move || {
        let mut s = String::new();
        let _ = pipe.read_to_string(&mut s);
        s
    })
}

/// Waits for a spawned `mimic` with a hang guard.
fn finish(mut child: Child) -> Run {
    let start = Instant::now();
    let out = child.stdout.take().map(reader);
    let err = child.stderr.take().map(reader);
    let Some(status) = wait_timeout(&mut child, HANG) else {
        let _ = child.kill();
        let _ = child.wait();
        panic!("mimic hung for {HANG:?}");
    };
    Run {
        status,
        stdout: out.map(|t| t.join().unwrap()).unwrap_or_default(),
        stderr: err.map(|t| t.join().unwrap()).unwrap_or_default(),
        took: start.elapsed(),
    }
}

/// `mimic <args>`, run to completion.
fn mimic(args: &[&str]) -> Run {
    let child = Command::new(mimic_bin())
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawning mimic");
    finish(child)
}

fn floats(v: &Value, n: usize) -> Vec<f64> {
    let a = v.as_array().unwrap_or_else(|| panic!("not an array: {v}"));
    assert_eq!(a.len(), n, "{v}");
    a.iter()
        .map(|x| x.as_f64().unwrap_or_else(|| panic!("not a number: {x}")))
        .collect()
}

#[test]
fn status_json_has_every_contract_key_with_its_type() {
    let d = Daemon::start("status");
    let s = d.status();
    assert_eq!(s["mode"], "idle");
    assert_eq!(s["backend"], "sim");
    assert!(s["cycle"].is_u64());
    assert!(s["time_s"].is_f64());
    assert!(s["deadline_misses"].is_u64());
    assert!(s["compute_ns"].is_u64());
    assert!((s["period_s"].as_f64().unwrap() - 0.001).abs() < 1e-12);
    assert!(s["goal_id"].is_null(), "no goal yet: {}", s["goal_id"]);
    assert!(s["fault"].is_null());
    assert!(s["fault_joint"].is_null());
    floats(&s["joints"], 6);
    floats(&s["setpoint"], 6);
    let ee = floats(&s["ee"], 3);
    assert!((ee[0] - 0.65).abs() < 1e-6 && ee[1].abs() < 1e-6 && (ee[2] - 0.25).abs() < 1e-6);
    for key in ["vel", "acc", "jerk", "pos_min", "pos_max"] {
        floats(&s["limits"][key], 6);
    }
    assert!(floats(&s["limits"]["vel"], 6).iter().all(|v| *v > 0.0));

    assert!(s["link"].is_null(), "the sim has no link: {}", s["link"]);

    let text = d.mimic(&["status"]);
    assert_eq!(text.code(), 0, "{}", text.stderr);
    assert!(text.stdout.contains("idle") && text.stdout.contains("joints (deg)"));
    assert!(
        text.stdout.contains("link             none (sim backend)"),
        "{}",
        text.stdout
    );
}

#[test]
fn status_shows_the_udp_backend_its_link_quality_and_the_arms_status() {
    let emulator = mimic_sim::emulator::Emulator::spawn(
        "127.0.0.1:0".parse().unwrap(),
        mimic_sim::emulator::EmulatorConfig::default(),
    )
    .unwrap();
    let d = Daemon::start_udp("udp-status", &emulator.local_addr().to_string());
    let s = wait_status(&d, "states received", |s| {
        s["link"]["received"].as_u64().is_some_and(|n| n > 0)
    });
    assert_eq!(s["backend"], "udp");
    assert_eq!(s["mode"], "idle");
    assert!(s["fault"].is_null());
    let l = &s["link"];
    assert_eq!(l["state"], "up");
    assert_eq!(
        l["session"].as_u64(),
        Some(u64::from(emulator.stats().session))
    );
    for key in [
        "lost",
        "late",
        "rejected",
        "corrupt",
        "duplicated",
        "out_of_order",
        "refused",
        "send_errors",
        "echo_lag",
        "arm_status_bits",
        "arm_missed_replies",
    ] {
        assert!(l[key].is_u64(), "{key}: {l}");
    }
    for key in ["lost_pct", "late_pct"] {
        let pct = l[key].as_f64().unwrap();
        assert!((0.0..=100.0).contains(&pct), "{key}: {l}");
    }
    assert_eq!(l["rejected"], 0, "{l}");
    assert!(
        l["arm_status"]
            .as_array()
            .unwrap()
            .contains(&Value::from("enabled")),
        "{l}"
    );
    assert!(l["arm_fault"].is_null(), "{l}");

    let text = d.mimic(&["status"]);
    assert_eq!(text.code(), 0, "{}", text.stderr);
    for want in [
        "(backend udp)",
        "link             up (session ",
        "    received       ",
        "% of cycles)",
        "    rejected       0 (corrupt 0, duplicated 0, out of order 0, refused 0)",
        "  arm status       enabled",
        "  arm fault        none",
        "  fault            none",
    ] {
        assert!(
            text.stdout.contains(want),
            "missing {want:?} in\n{}",
            text.stdout
        );
    }
    eprintln!("{}", text.stdout);
    drop(d);
    emulator.stop();
}

#[test]
fn move_wait_finishes_on_the_target() {
    let d = Daemon::start("move");
    let r = d.mimic(&["move", "--xy", "0.7,0.1", "--wait", "--json"]);
    assert_eq!(r.code(), 0, "{} {}", r.stdout, r.stderr);
    let v = r.json();
    assert_eq!(v["result"], "finished");
    assert!(v["reason"].is_null());
    assert!(v["goal_id"].is_u64());
    assert!(v["cycle"].is_u64());
    floats(&v["final_joints"], 6);
    let ee = floats(&v["final_ee"], 3);
    assert!(
        (ee[0] - 0.7).hypot(ee[1] - 0.1) < 1e-4,
        "ended at {ee:?}, not (0.7, 0.1)"
    );

    // --via points come first, --xy is the final point.
    let r = d.mimic(&[
        "move",
        "--via",
        "0.6,-0.1",
        "--via",
        "0.75,0",
        "--xy",
        "0.65,0.05",
        "--duration",
        "1.5",
        "--wait",
        "--json",
    ]);
    assert_eq!(r.code(), 0, "{} {}", r.stdout, r.stderr);
    let ee = floats(&r.json()["final_ee"], 3);
    assert!((ee[0] - 0.65).hypot(ee[1] - 0.05) < 1e-4, "{ee:?}");
    assert!(d.status()["goal_id"].is_u64());
}

#[test]
fn bad_moves_are_rejected_with_exit_2_and_a_reason() {
    let d = Daemon::start("reject");
    let r = d.mimic(&["move", "--xy", "2.0,0", "--wait", "--json"]);
    assert_eq!(r.code(), 2, "{} {}", r.stdout, r.stderr);
    let v = r.json();
    assert_eq!(v["result"], "rejected");
    assert_eq!(v["reason"], "unreachable");
    assert!(v["reason_text"].as_str().unwrap().contains("reach"));
    assert!(v["goal_id"].is_null());
    floats(&v["final_ee"], 3);

    // Caught by the request builder before it is sent: reported the same way.
    let r = d.mimic(&["move", "--xy", "nan,0", "--json"]);
    assert_eq!(r.code(), 2, "{} {}", r.stdout, r.stderr);
    assert_eq!(r.json()["reason"], "non_finite");
    let r = d.mimic(&["move", "--joints", "0,0,0,0,9,0", "--json"]);
    assert_eq!(r.code(), 2, "{} {}", r.stdout, r.stderr);
    let v = r.json();
    assert_eq!(v["reason"], "joint_limit");
    assert_eq!(v["index"], 0);

    let r = d.mimic(&["move", "--xy", "2.0,0"]);
    assert_eq!(r.code(), 2);
    assert!(r.stdout.contains("unreachable"), "{}", r.stdout);
}

#[test]
fn an_unknown_prefix_fails_fast_with_exit_1() {
    let prefix = format!("nobody-{}", std::process::id());
    for args in [
        vec!["--prefix", &prefix, "status"],
        vec!["--prefix", &prefix, "watch", "--json"],
        vec!["--prefix", &prefix, "move", "--xy", "0.7,0", "--wait"],
        vec!["--prefix", &prefix, "stop"],
    ] {
        let r = mimic(&args);
        assert_eq!(r.code(), 1, "{args:?}: {}", r.stderr);
        assert!(
            r.took < Duration::from_secs(5),
            "{args:?} took {:?}",
            r.took
        );
        assert!(r.stderr.contains("no mimicd"), "{args:?}: {}", r.stderr);
        assert_eq!(r.stderr.trim_end().lines().count(), 1, "{}", r.stderr);
        assert!(r.stdout.is_empty());
    }
}

#[test]
fn usage_errors_exit_1_because_2_means_rejected() {
    for args in [
        vec!["move", "--xy", "1"],
        vec!["move"],
        vec!["bogus"],
        vec!["move", "--xy", "0.7,0", "--joints", "0,0,0,0,0,0"],
    ] {
        let r = mimic(&args);
        assert_eq!(r.code(), 1, "{args:?}: {}", r.stderr);
        assert!(r.stderr.contains("error"), "{}", r.stderr);
    }
    assert_eq!(mimic(&["--help"]).code(), 0);
}

#[test]
fn watch_prints_samples_in_cycle_order_and_ends_quietly_on_a_closed_pipe() {
    let d = Daemon::start("watch");
    let r = d.mimic(&["watch", "--json", "--count", "5"]);
    assert_eq!(r.code(), 0, "{}", r.stderr);
    let lines: Vec<Value> = r
        .stdout
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let samples: Vec<&Value> = lines.iter().filter(|v| v.get("gap").is_none()).collect();
    assert_eq!(samples.len(), 5, "{}", r.stdout);
    let cycles: Vec<u64> = samples
        .iter()
        .map(|v| v["cycle"].as_u64().unwrap())
        .collect();
    assert!(cycles.windows(2).all(|w| w[1] > w[0]), "{cycles:?}");
    for s in &samples {
        assert!(s["time_s"].is_f64());
        assert_eq!(s["mode"], "idle");
        floats(&s["joints"], 6);
        floats(&s["setpoint"], 6);
        floats(&s["ee"], 3);
    }

    // `mimic watch | head -1`: the reader goes away, watch ends with exit 0.
    let mut child = d.spawn(&["watch"]);
    let mut stdout = BufReader::new(child.stdout.take().unwrap());
    let mut first = String::new();
    stdout.read_line(&mut first).unwrap();
    assert!(first.starts_with("cycle"), "{first}");
    drop(stdout);
    let r = finish(child);
    assert_eq!(r.code(), 0, "{}", r.stderr);
    assert!(r.stderr.is_empty(), "{}", r.stderr);

    let help = mimic(&["watch", "--help"]);
    assert!(help.stdout.contains("samples missed") && help.stdout.contains("\"gap\""));
}

#[test]
fn estop_rejects_moves_until_reset() {
    let d = Daemon::start("estop");
    let r = d.mimic(&["estop", "--json"]);
    assert_eq!(r.code(), 0, "{}", r.stderr);
    assert_eq!(r.json()["result"], "accepted");
    assert_eq!(d.status()["mode"], "estopped");

    let r = d.mimic(&["move", "--xy", "0.7,0.1", "--wait", "--json"]);
    assert_eq!(r.code(), 2, "{}", r.stdout);
    assert_eq!(r.json()["reason"], "estopped");

    // The arm was at rest, so reset is accepted once the brake is done.
    let start = Instant::now();
    loop {
        let r = d.mimic(&["reset", "--json"]);
        if r.code() == 0 {
            break;
        }
        assert_eq!(r.json()["reason"], "still_braking", "{}", r.stdout);
        assert!(start.elapsed() < Duration::from_secs(10));
    }
    assert_eq!(d.status()["mode"], "idle");
    let r = d.mimic(&[
        "move",
        "--xy",
        "0.7,0.1",
        "--duration",
        "0.5",
        "--wait",
        "--json",
    ]);
    assert_eq!(r.code(), 0, "{} {}", r.stdout, r.stderr);
    assert_eq!(r.json()["result"], "finished");
}

/// Polls `status` until `pred` holds.
fn wait_status(d: &Daemon, what: &str, pred: impl Fn(&Value) -> bool) -> Value {
    let start = Instant::now();
    loop {
        let s = d.status();
        if pred(&s) {
            return s;
        }
        assert!(
            start.elapsed() < Duration::from_secs(10),
            "status never showed {what}: {s}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn stop_aborts_a_move_that_another_process_waits_for() {
    let d = Daemon::start("stop");
    // A very slow move, waited for by another process.
    let waiter = d.spawn(&[
        "move",
        "--xy",
        "0.7,0.1",
        "--duration",
        "3600",
        "--wait",
        "--json",
    ]);
    wait_status(&d, "the move", |s| s["mode"] == "moving");
    let r = d.mimic(&["stop"]);
    assert_eq!(r.code(), 0, "{}", r.stderr);
    assert!(r.stdout.contains("stop accepted"), "{}", r.stdout);
    let r = finish(waiter);
    assert_eq!(r.code(), 3, "{} {}", r.stdout, r.stderr);
    let v = r.json();
    assert_eq!(v["result"], "aborted");
    assert_eq!(v["reason"], "stopped");
    floats(&v["final_ee"], 3);
    wait_status(&d, "idle", |s| s["mode"] == "idle");

    // Without --wait: accepted at once; then stopped.
    let r = d.mimic(&["move", "--xy", "0.6,-0.1", "--duration", "3600", "--json"]);
    assert_eq!(r.code(), 0, "{} {}", r.stdout, r.stderr);
    let v = r.json();
    assert_eq!(v["result"], "accepted");
    let goal = v["goal_id"].as_u64().unwrap();
    assert_eq!(d.status()["goal_id"].as_u64(), Some(goal));
    let r = d.mimic(&["stop", "--json"]);
    assert_eq!(r.code(), 0, "{}", r.stderr);
    assert_eq!(r.json()["result"], "accepted");
    wait_status(&d, "idle", |s| s["mode"] == "idle");
}

#[test]
fn demo_learns_the_obstacles_with_a_child_daemon_and_in_process() {
    mimicd_bin();
    let dir = std::env::temp_dir().join(format!("mimic-demo-test-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = dir.join("text");
    let r = mimic(&["demo", "--constraints", "2", "--out", out.to_str().unwrap()]);
    assert_eq!(r.code(), 0, "{}\n{}", r.stdout, r.stderr);
    let text_stderr = r.stderr.clone();
    for needle in [
        "mimicd child process",
        "SYNTHETIC",
        "constraint",
        "Hausdorff",
        "clearance",
        "scenes       2 drawn from seed 1",
        "solved              2/2",
        "search started",
        "truth solved        2/2",
        "including the 4 calibration moves",
        "paper learner, offline, first constraint:",
        "stopped cleanly",
        "result       all 2 scenes solved, by the robot's test and by the truth",
    ] {
        assert!(r.stdout.contains(needle), "no '{needle}' in:\n{}", r.stdout);
    }
    assert!(!r.stdout.contains("NOT SOLVED"), "{}", r.stdout);
    assert!(r.stderr.contains("[2/2]"), "no progress in:\n{}", r.stderr);
    for file in [
        "robot-model.json",
        "transfer-constraints.png",
        "human-vs-robot.png",
        "q-tree.png",
    ] {
        let len = std::fs::metadata(out.join(file)).map_or(0, |m| m.len());
        assert!(len > 1000, "{file}: {len} bytes");
    }

    let out = dir.join("json");
    let r = mimic(&[
        "demo",
        "--in-process",
        "--json",
        "--constraints",
        "2",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(r.code(), 0, "{}\n{}", r.stdout, r.stderr);
    let v = r.json();
    assert_eq!(v["daemon"]["kind"], "in-process");
    let constraints = v["constraints"].as_array().unwrap();
    assert_eq!(constraints.len(), 2);
    for c in constraints {
        assert_eq!(c["solved"], true, "{c}");
        assert_eq!(c["truth"]["solved"], true, "{c}");
        assert!(c["start"]["used"].is_string(), "{c}");
    }
    assert_eq!(v["summary"]["truth_solved_fraction"], 1.0);
    assert_eq!(v["unsolved"].as_array().map(Vec::len), Some(0));
    // The scenes come from the seed's scene set: each its own start and end,
    // the same for the same seed (the text run above drew them too).
    let scenes = v["scenes"]["constraints"].as_array().unwrap();
    assert_eq!(v["scenes"]["seed"], 1);
    assert_eq!(scenes.len(), 2);
    assert_ne!(scenes[0]["start"], scenes[1]["start"]);
    assert_ne!(scenes[0]["end"], scenes[1]["end"]);
    for (s, c) in scenes.iter().zip(constraints) {
        assert_eq!(s["name"], c["name"]);
        let name = s["name"].as_str().unwrap();
        assert!(text_stderr.contains(name), "no '{name}' in:\n{text_stderr}");
    }
    assert_eq!(v["summary"]["calibration_trials"], 4);
    assert!(v["summary"]["first_trials"].as_u64().unwrap() >= 5);
    assert!(v["paper_offline"]["trials"].as_u64().unwrap() >= 1);
    assert_eq!(v["files"].as_array().unwrap().len(), 4);
    let _ = std::fs::remove_dir_all(&dir);
}

//! Hardware-in-the-loop: the learner as its own process (`mimic-learner
//! transfer --prefix P`) teaching a real `mimicd --backend sim --clock
//! virtual` a short obstacle scenario through its camera, the same scenario
//! offline reaching the same solved fraction, `mimic-learner feed` streaming
//! the robot DCS's trajectory for a new constraint, and a daemon that dies in
//! the middle of a run: a clear error, exit code 5, the robot model file left
//! as it was.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use mimic_tests::{Daemon, learner_binary};

fn human_model() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/transfer/human-image-model.json")
}

fn workdir(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../target/tmp")
        .join(format!("transfer-cli-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A three-obstacle scenario over the example human model.
fn scenario(dir: &Path, extra: &str) -> PathBuf {
    let text = format!(
        "human_model = {:?}\n{extra}\n\
         [[constraint]]\nstart = [0.65, -0.27]\nend = [0.65, 0.27]\nobstacle = {{ center = [0.655, -0.03], radius = 0.03 }}\n\
         [[constraint]]\nstart = [0.65, -0.27]\nend = [0.65, 0.27]\nobstacle = {{ center = [0.65, 0.0], radius = 0.045 }}\n\
         [[constraint]]\nstart = [0.65, -0.27]\nend = [0.65, 0.27]\nobstacle = {{ center = [0.645, 0.03], radius = 0.06 }}\n",
        human_model().display().to_string()
    );
    let p = dir.join("scenario.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn learner(args: &[&str]) -> std::process::Output {
    Command::new(learner_binary().unwrap())
        .args(args)
        .stdin(Stdio::null())
        .output()
        .unwrap()
}

fn json(out: &std::process::Output) -> serde_json::Value {
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| {
        panic!(
            "not JSON ({e}): {}\nstderr: {}",
            String::from_utf8_lossy(&out.stdout),
            String::from_utf8_lossy(&out.stderr)
        )
    })
}

#[test]
fn the_learner_process_teaches_the_daemon_a_scenario_and_feeds_a_new_constraint() {
    let _shared = mimic_test_support::shared();
    let dir = workdir("online");
    let scenario = scenario(&dir, "");
    let daemon = Daemon::start("transfer-cli").unwrap();
    let model = dir.join("robot.json");
    let started = Instant::now();
    let online = learner(&[
        "transfer",
        "--scenario",
        scenario.to_str().unwrap(),
        "--prefix",
        daemon.prefix(),
        "--json",
        "--out",
        model.to_str().unwrap(),
    ]);
    let wall = started.elapsed();
    assert!(
        online.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&online.stderr),
        daemon.log_tail()
    );
    let online = json(&online);
    let offline = learner(&[
        "transfer",
        "--scenario",
        scenario.to_str().unwrap(),
        "--offline",
        "--json",
        "--out",
        dir.join("robot-offline.json").to_str().unwrap(),
    ]);
    assert!(
        offline.status.success(),
        "{}",
        String::from_utf8_lossy(&offline.stderr)
    );
    let offline = json(&offline);
    let summary = |v: &serde_json::Value, k: &str| v["summary"][k].as_f64().unwrap();
    eprintln!(
        "online: {} trials in {:.1} s; first {} later {:?}; offline first {} later {:?}",
        summary(&online, "total_trials"),
        wall.as_secs_f64(),
        summary(&online, "first_trials"),
        online["summary"]["later_trials_mean"],
        summary(&offline, "first_trials"),
        offline["summary"]["later_trials_mean"]
    );
    assert_eq!(summary(&online, "solved_fraction"), 1.0, "{online:#}");
    assert_eq!(
        summary(&online, "solved_fraction"),
        summary(&offline, "solved_fraction")
    );
    for c in online["constraints"].as_array().unwrap() {
        assert!(c["hausdorff_px"].as_f64().unwrap() <= 8.0, "{c}");
        assert!(c["obstacle_clearance_m"].as_f64().unwrap() > 0.0, "{c}");
        assert!(c["end_error_m"].as_f64().unwrap() < 0.01, "{c}");
    }
    assert!(summary(&online, "first_trials") <= 25.0);
    // The report says how the marker was seen: pixels of the daemon's
    // rendered frames online, the fast camera offline.
    assert_eq!(online["summary"]["observation"], "image", "{online:#}");
    assert_eq!(offline["summary"]["observation"], "fast", "{offline:#}");
    // The truth from the daemon's state stream: the tool kept clear.
    for c in online["constraints"].as_array().unwrap() {
        let truth = &c["truth"];
        assert!(truth["clearance_m"].as_f64().unwrap() >= 0.0, "{c}");
    }
    // A new constraint between the learnt ones, from the robot DCS alone.
    let fed = learner(&[
        "feed",
        "--robot-model",
        model.to_str().unwrap(),
        "--prefix",
        daemon.prefix(),
        "--start",
        "0.65,-0.27",
        "--end",
        "0.65,0.27",
        "--obstacle",
        "0.65,-0.01,0.04",
        "--json",
    ]);
    assert!(
        fed.status.success(),
        "{}",
        String::from_utf8_lossy(&fed.stderr)
    );
    let fed = json(&fed);
    eprintln!("feed: {fed:#}");
    assert_eq!(fed["constraints_met"], true);
    assert!(fed["obstacle_clearance_m"].as_f64().unwrap() > 0.0);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_daemon_that_dies_mid_run_is_a_clear_error_and_the_robot_model_is_left_intact() {
    let _shared = mimic_test_support::shared();
    let dir = workdir("gone");
    // The paper's learner needs hundreds of trials: the run is still going
    // when the daemon is killed.
    let scenario = scenario(&dir, "");
    let model = dir.join("robot.json");
    std::fs::write(&model, "previous model\n").unwrap();
    let mut daemon = Daemon::start("transfer-gone").unwrap();
    let mut child = Command::new(learner_binary().unwrap())
        .args([
            "transfer",
            "--scenario",
            scenario.to_str().unwrap(),
            "--prefix",
            daemon.prefix(),
            "--mode",
            "paper",
            "--out",
            model.to_str().unwrap(),
        ])
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_secs(6));
    assert!(
        child.try_wait().unwrap().is_none(),
        "the run ended before the daemon was killed"
    );
    daemon.kill9().unwrap();
    let killed = Instant::now();
    let deadline = killed + Duration::from_secs(20);
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if Instant::now() > deadline {
            let _ = child.kill();
            panic!("mimic-learner did not notice the daemon was gone within 20 s");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    eprintln!("noticed after {:?}: {stderr}", killed.elapsed());
    assert_eq!(status.code(), Some(5), "{stderr}");
    assert!(
        stderr.contains("gone") || stderr.contains("not running"),
        "{stderr}"
    );
    assert!(
        stderr.contains("robot model file was not written"),
        "{stderr}"
    );
    assert_eq!(std::fs::read_to_string(&model).unwrap(), "previous model\n");
    let _ = std::fs::remove_dir_all(&dir);
}

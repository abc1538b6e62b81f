//! `mimic-learner transfer` offline: the JSON report's contract, the Fig. 13
//! scenario (a human path from a CSV, start and end constraints only), and bad
//! scenario files and unreachable constraints: clear errors, the exit codes
//! of `--help`, and an existing robot model file left as it was.

#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn learner(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_mimic-learner"))
        .args(args)
        .output()
        .unwrap()
}

fn examples() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../examples/transfer")
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mimic-transfer-cli-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

#[test]
fn the_fig13_scenario_ends_within_tolerance_and_reports_its_hausdorff_distance() {
    let dir = tmp("fig13");
    let out = dir.join("robot.json");
    let o = learner(&[
        "transfer",
        "--scenario",
        examples().join("fig13.toml").to_str().unwrap(),
        "--offline",
        "--json",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let c = &v["constraints"][0];
    for key in [
        "trials",
        "reward",
        "hausdorff_px",
        "start_error_m",
        "end_error_m",
        "obstacle_clearance_m",
        "solved",
    ] {
        assert!(c.get(key).is_some(), "constraint lacks {key}: {c}");
    }
    for key in [
        "first_trials",
        "later_trials_mean",
        "speedup",
        "solved_fraction",
    ] {
        assert!(v["summary"].get(key).is_some(), "summary lacks {key}: {v}");
    }
    assert_eq!(c["solved"], true);
    assert!(c["obstacle_clearance_m"].is_null());
    assert!(c["end_error_px"].as_f64().unwrap() <= 3.0, "{c}");
    assert!(c["end_error_m"].as_f64().unwrap() < 0.005, "{c}");
    let h = c["hausdorff_px"].as_f64().unwrap();
    assert!(h.is_finite() && h <= 8.0, "{c}");
    assert!(c["trials"].as_u64().unwrap() <= 25);
    // The model file is a robot model that `feed` could read.
    let model: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap();
    assert_eq!(model["format_version"], 2);
    assert_eq!(model["solutions"].as_array().unwrap().len(), 1);
}

#[test]
fn bad_scenarios_and_unreachable_constraints_fail_clearly_and_keep_the_model() {
    let dir = tmp("bad");
    let model = dir.join("robot.json");
    std::fs::write(&model, "previous model\n").unwrap();
    let csv = examples().join("reach.csv");
    let csv = csv.to_str().unwrap();
    let cases: Vec<(String, &str)> = vec![
        ("this is not toml".into(), "is not valid"),
        ("".into(), "no [[constraint]]"),
        (format!("[[constraint]]\nstart = [0.5, -0.2]\nhuman_csv = {csv:?}\n"), "end"),
        (
            format!("[[constraint]]\nstart = [0.5, -0.2]\nend = [0.7, 0.2]\nhuman_csv = {csv:?}\nhuman_demo = 3\n"),
            "demo",
        ),
        (
            format!("[[constraint]]\nstart = [0.5, -0.2]\nend = [1.3, 0.2]\nhuman_csv = {csv:?}\nhuman_units = \"m\"\n"),
            "outside the robot's workspace",
        ),
        (
            "human_model = \"no-such-model.json\"\n[[constraint]]\nstart = [0.5, -0.2]\nend = [0.7, 0.2]\n".into(),
            "no-such-model.json",
        ),
    ];
    for (text, needle) in cases {
        let scenario = dir.join("s.toml");
        std::fs::write(&scenario, &text).unwrap();
        let o = learner(&[
            "transfer",
            "--scenario",
            scenario.to_str().unwrap(),
            "--offline",
            "--out",
            model.to_str().unwrap(),
        ]);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{text:?}: {err}");
        assert!(
            err.contains(needle),
            "{text:?}: expected `{needle}` in {err}"
        );
        assert_eq!(std::fs::read_to_string(&model).unwrap(), "previous model\n");
    }
    // Neither --offline nor --prefix: a usage error.
    let o = learner(&[
        "transfer",
        "--scenario",
        "x.toml",
        "--out",
        model.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
}

#[test]
fn an_unsolved_constraint_exits_6_and_writes_the_solved_ones() {
    let dir = tmp("unsolved");
    let scenario = dir.join("s.toml");
    std::fs::write(
        &scenario,
        format!(
            "max_trials = 3\n[[constraint]]\nstart = [0.52, -0.22]\nend = [0.74, 0.24]\nhuman_csv = {:?}\n",
            examples().join("reach.csv").to_str().unwrap()
        ),
    )
    .unwrap();
    let model = dir.join("robot.json");
    let o = learner(&[
        "transfer",
        "--scenario",
        scenario.to_str().unwrap(),
        "--offline",
        "--mode",
        "random",
        "--json",
        "--out",
        model.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(6), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("not solved within max_trials = 3"),
        "{}",
        stderr(&o)
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["constraints"][0]["solved"], false);
    assert_eq!(
        v["constraints"][0]["trials"], 7,
        "3 trials and 4 calibration moves"
    );
    assert!(model.exists());
}

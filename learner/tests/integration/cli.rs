//! `mimic-learner` end to end on small synthetic sets: synth → fit → generate →
//! eval → cv --json, segment, modes, and bad input.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_mimic-learner"))
}

pub(crate) fn run(dir: &Path, args: &[&str]) -> Output {
    bin().current_dir(dir).args(args).output().unwrap()
}

pub(crate) fn ok(dir: &Path, args: &[&str]) -> Output {
    let o = run(dir, args);
    assert!(
        o.status.success(),
        "{args:?} failed ({:?}): {}",
        o.status.code(),
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

pub(crate) fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mimic-learner-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The first and last frame of the first demo of a chain CSV as `--start` and
/// `--end` values.
fn ends_of_first_demo(file: &Path) -> (String, String) {
    let text = std::fs::read_to_string(file).unwrap();
    let rows: Vec<Vec<String>> = text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("demo,"))
        .map(|l| l.split(',').map(str::to_owned).collect())
        .collect();
    let first = &rows[0][0];
    let demo: Vec<&Vec<String>> = rows.iter().filter(|r| &r[0] == first).collect();
    let pose = |frame: &[&Vec<String>]| {
        frame
            .iter()
            .map(|r| format!("{},{},{}", r[3], r[4], r[5]))
            .collect::<Vec<_>>()
            .join(";")
    };
    (pose(&demo[..3]), pose(&demo[demo.len() - 3..]))
}

#[test]
fn synth_fit_generate_eval_cv() {
    let d = tmp("free");
    ok(
        &d,
        &[
            "synth",
            "--class",
            "free",
            "--samples",
            "24",
            "--seed",
            "3",
            "--out",
            "free.csv",
        ],
    );
    let text = std::fs::read_to_string(d.join("free.csv")).unwrap();
    assert!(text.starts_with("# SYNTHETIC"), "{}", &text[..80]);
    assert!(d.join("free.constraints.csv").exists() && d.join("free.truth.csv").exists());
    let o = ok(
        &d,
        &[
            "fit",
            "--demos",
            "free.csv",
            "--samples",
            "15",
            "--inner-folds",
            "3",
            "--out",
            "m.json",
        ],
    );
    assert!(String::from_utf8_lossy(&o.stderr).contains("(SYNTHETIC)"));
    let model: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("m.json")).unwrap()).unwrap();
    assert_eq!(model["format_version"], 1);
    assert!(model["synthetic"].as_str().unwrap().contains("SYNTHETIC"));

    let (start, end) = ends_of_first_demo(&d.join("free.csv"));
    ok(
        &d,
        &[
            "generate",
            "--model",
            "m.json",
            "--start",
            &start,
            "--end",
            &end,
            "--samples",
            "30",
            "--out",
            "g.csv",
        ],
    );
    let g = std::fs::read_to_string(d.join("g.csv")).unwrap();
    assert!(g.contains("demo,t,joint,x,y,z"));
    assert_eq!(
        g.lines().filter(|l| l.starts_with("generated,")).count(),
        90
    );
    // The chain's end effector (the wrist) alone: the last point of each pose.
    let wrist = |pose: &str| pose.rsplit(';').next().unwrap().to_owned();
    let (ws, we) = (wrist(&start), wrist(&end));
    ok(
        &d,
        &[
            "generate",
            "--model",
            "m.json",
            "--start",
            &ws,
            "--end",
            &we,
            "--samples",
            "12",
            "--out",
            "gw.csv",
        ],
    );
    let g = std::fs::read_to_string(d.join("gw.csv")).unwrap();
    let wrists: Vec<Vec<f64>> = g
        .lines()
        .filter(|l| l.starts_with("generated,") && l.contains(",wrist,"))
        .map(|l| l.split(',').skip(3).map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(wrists.len(), 12);
    let parse = |p: &str| -> Vec<f64> { p.split(',').map(|v| v.parse().unwrap()).collect() };
    for (got, want) in [(&wrists[0], parse(&ws)), (&wrists[11], parse(&we))] {
        let dist = got
            .iter()
            .zip(&want)
            .map(|(a, b)| (a - b) * (a - b))
            .sum::<f64>()
            .sqrt();
        assert!(dist < 0.05, "wrist {got:?} is {dist} from {want:?}");
    }
    // Outside the training range: answered, with a warning.
    let far = end
        .rsplit_once(';')
        .map(|(a, _)| format!("{a};0.9,0,0"))
        .unwrap();
    let o = ok(
        &d,
        &[
            "generate", "--model", "m.json", "--start", &start, "--end", &far, "--out", "g2.csv",
        ],
    );
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("outside the training range"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );

    let o = ok(
        &d,
        &["eval", "--model", "m.json", "--demos", "free.csv", "--json"],
    );
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(r["tests"], 24);
    assert!(r["truth_error"]["mean_error"].is_f64());

    let o = ok(
        &d,
        &[
            "cv",
            "--demos",
            "free.csv",
            "--samples",
            "12",
            "--inner-folds",
            "2",
            "--folds",
            "3",
            "--json",
        ],
    );
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for k in [
        "mean_error",
        "std_error",
        "unit",
        "neurons",
        "components",
        "explained",
        "baselines",
        "truth_error",
    ] {
        assert!(r.get(k).is_some(), "missing {k} in {r}");
    }
    assert_eq!(r["unit"], "deg");
    for b in ["mean_fit", "nearest"] {
        assert!(
            r["baselines"][b]["mean_error"].is_f64() && r["baselines"][b]["std_error"].is_f64()
        );
    }
    for k in ["mean", "min", "max"] {
        assert!(r["neurons"][k].is_number());
    }
    assert!(String::from_utf8_lossy(&o.stderr).contains("cv fold 3/3"));

    ok(&d, &["modes", "--model", "m.json", "--out", "modes.png"]);
    assert!(std::fs::metadata(d.join("modes.png")).unwrap().len() > 1000);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn grasp_eval_reports_the_paper_grasp_measures() {
    let d = tmp("grasp");
    let synth = |seed: &str, out: &str| {
        ok(
            &d,
            &[
                "synth",
                "--class",
                "grasp",
                "--samples",
                "12",
                "--seed",
                seed,
                "--out",
                out,
            ],
        )
    };
    synth("1", "train.csv");
    synth("2", "test.csv");
    ok(
        &d,
        &[
            "fit",
            "--demos",
            "train.csv",
            "--constraints",
            "train.constraints.csv",
            "--samples",
            "12",
            "--inner-folds",
            "2",
            "--out",
            "g.json",
        ],
    );
    let args = [
        "eval",
        "--model",
        "g.json",
        "--demos",
        "test.csv",
        "--constraints",
        "test.constraints.csv",
    ];
    let o = ok(&d, &[&args[..], &["--json"]].concat());
    let r: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let g = &r["grasp"];
    assert!(g["tip_distance_rmse_px"].as_f64().unwrap() >= 0.0, "{r}");
    assert!(g["index_direction_rmse_deg"].as_f64().unwrap() >= 0.0);
    for b in ["mean_fit", "nearest"] {
        assert!(g["baselines"][b]["tip_distance_rmse_px"].is_f64());
        assert!(g["baselines"][b]["index_direction_rmse_deg"].is_f64());
    }
    assert!(g["truth"]["noise"]["tip_distance_rmse_px"].is_f64(), "{r}");
    assert!(g["truth"]["baselines"]["mean_fit"]["index_direction_rmse_deg"].is_f64());
    let o = ok(&d, &args);
    assert!(String::from_utf8_lossy(&o.stdout).contains("grasp RMSE: tip distance model"));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn points_and_constraints() {
    let d = tmp("obstacle");
    ok(
        &d,
        &[
            "synth",
            "--class",
            "obstacle",
            "--samples",
            "15",
            "--noise",
            "1",
            "--out",
            "o.csv",
        ],
    );
    ok(
        &d,
        &[
            "fit",
            "--demos",
            "o.csv",
            "--kind",
            "points",
            "--chain",
            "shoulder,elbow,wrist",
            "--constraints",
            "o.constraints.csv",
            "--endpoints",
            "never",
            "--samples",
            "12",
            "--inner-folds",
            "2",
            "--out",
            "p.json",
        ],
    );
    let o = run(
        &d,
        &[
            "generate",
            "--model",
            "p.json",
            "--start",
            "0.3,0.1,-0.3",
            "--end",
            "0.3,-0.3,-0.3",
            "--out",
            "t.csv",
        ],
    );
    assert_eq!(o.status.code(), Some(3));
    assert!(String::from_utf8_lossy(&o.stderr).contains("constraint `p` is needed"));
    ok(
        &d,
        &[
            "generate",
            "--model",
            "p.json",
            "--start",
            "0.3,0.1,-0.3",
            "--end",
            "0.3,-0.3,-0.3",
            "--constraint",
            "p=0.5",
            "--samples",
            "10",
            "--out",
            "t.csv",
        ],
    );
    let t = std::fs::read_to_string(d.join("t.csv")).unwrap();
    let rows: Vec<&str> = t.lines().filter(|l| !l.starts_with('#')).collect();
    assert_eq!(rows[0], "t,x,y,z");
    assert_eq!(rows.len(), 11);
    assert!(rows[1].starts_with("0,0.3,0.1,-0.3"), "{}", rows[1]);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn segment_cuts_a_concatenation() {
    let d = tmp("segment");
    // Three reaches back to back at 30 frames/s, times missing.
    let mut csv = String::from("clip,t,x,y\n");
    for k in 0..90 {
        let phase = f64::from(k % 30) / 29.0;
        let s = 0.5 - 0.5 * (std::f64::consts::PI * phase).cos();
        let x = f64::from(k / 30) + s;
        csv.push_str(&format!("rec,NaN,{x},0\n"));
    }
    std::fs::write(d.join("rec.csv"), csv).unwrap();
    let o = run(&d, &["segment", "--demos", "rec.csv", "--out", "s.csv"]);
    assert_eq!(o.status.code(), Some(2), "no --fps for NaN times");
    assert!(String::from_utf8_lossy(&o.stderr).contains("rec.csv"));
    let o = ok(
        &d,
        &[
            "segment", "--demos", "rec.csv", "--fps", "30", "--out", "s.csv",
        ],
    );
    let summary = String::from_utf8_lossy(&o.stdout);
    assert!(summary.contains("segmented 1 recording(s)"), "{summary}");
    let s = std::fs::read_to_string(d.join("s.csv")).unwrap();
    assert!(s.contains("rec#"), "{s}");
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn bad_input_is_named() {
    let d = tmp("bad");
    std::fs::write(d.join("bad.csv"), "demo,t,x,y\na,0,1,2\na,0.1,oops,2\n").unwrap();
    let o = run(&d, &["fit", "--demos", "bad.csv", "--out", "m.json"]);
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("bad.csv:3"), "{e}");

    let o = run(&d, &["fit", "--demos", "missing.csv", "--out", "m.json"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("missing.csv"));

    std::fs::write(d.join("m.json"), "{\"format_version\": 7}").unwrap();
    let o = run(
        &d,
        &[
            "generate", "--model", "m.json", "--start", "0,0", "--end", "1,1", "--out", "g.csv",
        ],
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("model m.json"));

    let o = run(&d, &["cv", "--demos", "bad.csv"]);
    assert_eq!(o.status.code(), Some(1), "missing --folds is a usage error");

    let o = run(
        &d,
        &[
            "synth",
            "--class",
            "free",
            "--samples",
            "0",
            "--out",
            "s.csv",
        ],
    );
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("count = 0"));

    let o = bin().arg("--help").output().unwrap();
    assert!(o.status.success());
    assert!(String::from_utf8_lossy(&o.stdout).contains("Exit codes:"));
    let _ = std::fs::remove_dir_all(&d);
}

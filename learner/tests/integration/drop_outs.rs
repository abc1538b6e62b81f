//! Tracker drop-outs through `mimic-learner` (`mimic_human::demos::gaps`):
//! `segment` on a recording with `nan` and `0,0,0` positions finds the
//! movements of the clean recording and says what it filled and cut; a joint
//! lost for good and a demo with nothing left are bad input (exit 2); `cv
//! --json` and `eval --json` report the drop-outs as `gaps`.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::path::Path;

use serde_json::Value;

use super::cli::{ok, run, tmp};

const FPS: f64 = 30.0;

/// Minimum-jerk position profile on [0, 1].
fn mj(tau: f64) -> f64 {
    let t = tau.clamp(0.0, 1.0);
    t * t * t * (10.0 - 15.0 * t + 6.0 * t * t)
}

/// `(shoulder, elbow, wrist, L_wrist)` at frame `i` of a recording of
/// `reaches` reaches of the wrist (0.8 s each, 0.7 s rests, 0.5 s of rest
/// first), out and back; the left wrist drifts slowly.
fn arm(i: usize, reaches: usize) -> [[f64; 3]; 4] {
    let t = i as f64 / FPS;
    let k = ((t - 0.5) / 1.5).floor().clamp(0.0, reaches as f64 - 1.0);
    let phase = mj((t - 0.5 - 1.5 * k) / 0.8);
    let s = if (k as usize).is_multiple_of(2) {
        phase
    } else {
        1.0 - phase
    };
    let wrist = [-0.1 - 0.3 * s, 0.1 * s, 0.7 - 0.1 * s];
    let shoulder = [-0.2, -0.1, 0.9];
    let elbow = [
        (wrist[0] + shoulder[0]) / 2.0,
        (wrist[1] + shoulder[1]) / 2.0 + 0.05,
        (wrist[2] + shoulder[2]) / 2.0,
    ];
    [shoulder, elbow, wrist, [0.25, 0.08 + 0.01 * t, 0.72]]
}

const JOINTS: [&str; 4] = ["R_shoulder", "R_elbow", "R_wrist", "L_wrist"];

/// A recording file like `human-arm/human1.csv` (`clip,frame,t,joint,x,y,z`,
/// times NaN): clips of `(id, reaches)`, the fields of `(clip, frame, joint)`
/// in `lost` written as given instead of the position.
fn recording(clips: &[(&str, usize)], lost: &[(&str, usize, &str, &str)]) -> String {
    let mut text = String::from("clip,frame,t,joint,x,y,z\n");
    for &(clip, reaches) in clips {
        let frames = (reaches as f64 * 1.5 * FPS) as usize + 30;
        for i in 0..frames {
            for (j, p) in arm(i, reaches).iter().enumerate() {
                let name = JOINTS[j];
                let pos = lost
                    .iter()
                    .find(|(c, f, n, _)| *c == clip && *f == i && *n == name)
                    .map_or_else(|| format!("{},{},{}", p[0], p[1], p[2]), |l| l.3.to_owned());
                text.push_str(&format!("{clip},{i},NaN,{name},{pos}\n"));
            }
        }
    }
    text
}

/// `frames` of `joint` in `clip`, each written as `how`.
fn lose<'a>(
    clip: &'a str,
    joint: &'a str,
    frames: std::ops::Range<usize>,
    how: &'a str,
) -> Vec<(&'a str, usize, &'a str, &'a str)> {
    frames.map(|i| (clip, i, joint, how)).collect()
}

fn json(stdout: &[u8]) -> Value {
    serde_json::from_slice(stdout).unwrap()
}

/// Kept movements of a `segment --json` report: (id, first time, last time).
fn kept(report: &Value) -> Vec<(String, f64, f64)> {
    report["records"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|r| r["verdict"]["kind"] == "kept")
        .map(|r| {
            (
                r["verdict"]["id"].as_str().unwrap().to_owned(),
                r["times"][0].as_f64().unwrap(),
                r["times"][1].as_f64().unwrap(),
            )
        })
        .collect()
}

fn segment(dir: &Path, file: &str, extra: &[&str]) -> std::process::Output {
    let mut args = vec![
        "segment", "--demos", file, "--fps", "30", "--by", "R_wrist", "--json", "--out", "out.csv",
    ];
    args.extend(extra);
    run(dir, &args)
}

#[test]
fn segment_fills_and_cuts_drop_outs_and_finds_the_same_movements() {
    let d = tmp("drop-outs");
    let clips = [("rec1", 6), ("rec2", 4)];
    std::fs::write(d.join("clean.csv"), recording(&clips, &[])).unwrap();
    let mut lost = Vec::new();
    // Short gaps of the wrist and the elbow, in three spellings of nan and as
    // 0,0,0, within reaches and at rest.
    lost.extend(lose("rec1", "R_wrist", 25..26, "nan,nan,nan"));
    lost.extend(lose("rec1", "R_wrist", 70..72, "NaN,NaN,NaN"));
    lost.extend(lose("rec1", "R_elbow", 116..119, "NAN,0.1,0.2"));
    lost.extend(lose("rec1", "R_wrist", 160..162, "0,0,0"));
    lost.extend(lose("rec2", "R_elbow", 80..81, "nan,nan,nan"));
    // A long gap of the wrist at a rest: cut out, the clip split.
    lost.extend(lose("rec1", "R_wrist", 178..190, "nan,nan,nan"));
    // A joint that is not used, lost for long.
    lost.extend(lose("rec2", "L_wrist", 40..100, "nan,nan,nan"));
    std::fs::write(d.join("gaps.csv"), recording(&clips, &lost)).unwrap();
    let joints = ["--joints", "R_shoulder,R_elbow,R_wrist"];

    let o = segment(&d, "clean.csv", &joints);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let clean = json(&o.stdout);
    assert!(
        !String::from_utf8_lossy(&o.stderr).contains("drop-outs"),
        "nothing to say about a clean file"
    );
    assert_eq!(clean["gaps"]["demos"], serde_json::json!([]));
    let clean_csv = std::fs::read(d.join("out.csv")).unwrap();
    let want = kept(&clean);
    assert_eq!(want.len(), 10, "{clean}");
    // Without --json the report is on stdout and the CSV the same.
    let o = ok(
        &d,
        &[
            "segment",
            "--demos",
            "clean.csv",
            "--fps",
            "30",
            "--by",
            "R_wrist",
            "--joints",
            "R_shoulder,R_elbow,R_wrist",
            "--out",
            "out.csv",
        ],
    );
    assert!(String::from_utf8_lossy(&o.stdout).starts_with("segmented 2 recording(s)"));
    assert_eq!(std::fs::read(d.join("out.csv")).unwrap(), clean_csv);

    let zero = ["--zero-is-missing", joints[0], joints[1]];
    let o = segment(&d, "gaps.csv", &zero);
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    assert!(
        stderr.contains(
            "gaps.csv: drop-outs: 9 frames filled, 12 frames cut, 1 demo split, 0 pieces dropped"
        ),
        "{stderr}"
    );
    let r = json(&o.stdout);
    let g = &r["gaps"];
    assert_eq!(
        (
            &g["frames_filled"],
            &g["frames_cut"],
            &g["demos_split"],
            &g["pieces_dropped"]
        ),
        (
            &serde_json::json!(9),
            &serde_json::json!(12),
            &serde_json::json!(1),
            &serde_json::json!(0)
        ),
        "{g}"
    );
    assert_eq!(g["demos"][0]["pieces"][1]["id"], "rec1~2");
    let got = kept(&r);
    assert_eq!(got.len(), want.len(), "{got:?} vs {want:?}");
    for (a, b) in got.iter().zip(&want) {
        assert!(
            (a.1 - b.1).abs() < 0.1 && (a.2 - b.2).abs() < 0.1,
            "{a:?} vs {b:?}"
        );
    }
    assert_eq!(got[0].0, "rec1~1#1");
    let out = std::fs::read_to_string(d.join("out.csv")).unwrap();
    assert!(!out.to_lowercase().contains("nan") && !out.contains(",L_wrist,"));

    // Every joint counts without --joints: the left wrist's gap splits rec2.
    let o = segment(&d, "gaps.csv", &["--zero-is-missing"]);
    assert!(o.status.success());
    assert_eq!(json(&o.stdout)["gaps"]["demos_split"], 2);
    // Without --zero-is-missing, 0,0,0 is a position.
    let o = segment(&d, "gaps.csv", &joints);
    assert!(o.status.success());
    assert_eq!(json(&o.stdout)["gaps"]["frames_filled"], 7);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn drop_outs_that_leave_nothing_are_bad_input() {
    let d = tmp("drop-outs-bad");
    let clips = [("rec1", 2), ("rec2", 2)];
    let frames = (2.0 * 1.5 * FPS) as usize + 30;
    let all = lose("rec2", "R_wrist", 0..frames, "nan,nan,nan");
    std::fs::write(d.join("lost.csv"), recording(&clips, &all)).unwrap();
    let o = segment(&d, "lost.csv", &[]);
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("lost.csv:")
            && e.contains("demo `rec2`: joint `R_wrist` is missing (nan) in every frame")
            && e.contains("leave the joint out"),
        "{e}"
    );
    // A short clip whose only gap is longer than --max-gap: nothing left.
    let mut text = String::from("clip,t,x,y\n");
    for i in 0..8 {
        let p = if (2..6).contains(&i) {
            "nan,nan".to_owned()
        } else {
            format!("{},0", f64::from(i) * 0.1)
        };
        text.push_str(&format!("short,{},{p}\n", f64::from(i) / FPS));
    }
    std::fs::write(d.join("short.csv"), text).unwrap();
    let o = run(&d, &["segment", "--demos", "short.csv", "--out", "s.csv"]);
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("short.csv:2: demo `short`: nothing usable is left")
            && e.contains("4 frames of the point from frame 2 (line 4)")
            && e.contains("--max-gap"),
        "{e}"
    );
    let o = ok(
        &d,
        &[
            "segment",
            "--demos",
            "short.csv",
            "--max-gap",
            "4",
            "--out",
            "s.csv",
        ],
    );
    assert!(String::from_utf8_lossy(&o.stderr).contains("drop-outs: 4 frames filled"));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn cv_and_eval_report_the_drop_outs() {
    let d = tmp("drop-outs-cv");
    ok(
        &d,
        &[
            "synth",
            "--class",
            "free",
            "--samples",
            "12",
            "--seed",
            "5",
            "--out",
            "free.csv",
        ],
    );
    // One wrist position of each of the first two demos lost, mid-movement.
    let text = std::fs::read_to_string(d.join("free.csv")).unwrap();
    let mut seen: Vec<String> = Vec::new();
    let mut wrists = 0;
    let lines: Vec<String> = text
        .lines()
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            if l.starts_with('#') || f[0] == "demo" || f[2] != "wrist" {
                return l.to_owned();
            }
            if !seen.iter().any(|s| s == f[0]) {
                seen.push(f[0].to_owned());
                wrists = 0;
            }
            wrists += 1;
            if seen.len() <= 2 && wrists == 3 {
                format!("{},{},{},nan,nan,nan", f[0], f[1], f[2])
            } else {
                l.to_owned()
            }
        })
        .collect();
    std::fs::write(d.join("free.csv"), lines.join("\n") + "\n").unwrap();
    let o = ok(
        &d,
        &[
            "cv",
            "--demos",
            "free.csv",
            "--samples",
            "10",
            "--inner-folds",
            "2",
            "--folds",
            "3",
            "--json",
            "--quiet",
        ],
    );
    let r = json(&o.stdout);
    assert_eq!(r["gaps"]["frames_filled"], 2, "{}", r["gaps"]);
    assert!(r["mean_error"].is_f64() && r["truth_error"].is_object());
    assert!(String::from_utf8_lossy(&o.stderr).contains("drop-outs: 2 frames filled"));
    ok(
        &d,
        &[
            "fit",
            "--demos",
            "free.csv",
            "--samples",
            "10",
            "--inner-folds",
            "2",
            "--out",
            "m.json",
        ],
    );
    let o = ok(
        &d,
        &["eval", "--model", "m.json", "--demos", "free.csv", "--json"],
    );
    let r = json(&o.stdout);
    assert_eq!(r["gaps"]["frames_filled"], 2);
    assert_eq!(r["gaps"]["options"]["max_gap"], 3);
    assert_eq!(r["tests"], 12);
    // --max-gap 0 cuts the gaps out instead: the first two frames of those
    // demos are too short a piece.
    let o = ok(
        &d,
        &[
            "eval",
            "--model",
            "m.json",
            "--demos",
            "free.csv",
            "--max-gap",
            "0",
            "--json",
        ],
    );
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("drop-outs: 0 frames filled, 6 frames cut, 0 demos split, 2 pieces dropped"),
        "{e}"
    );
    assert_eq!(json(&o.stdout)["gaps"]["pieces_dropped"], 2);
    let _ = std::fs::remove_dir_all(&d);
}

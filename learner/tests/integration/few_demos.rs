//! `mimic-learner` on few demonstrations and on another body: the guarded
//! selection's report, `generate --json` outside the training range, `cv
//! --subset`, `synth --class strokes`, body normalisation and `eval`'s
//! within-person ratio.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use crate::cli::{ok, run, tmp};

fn json(o: &std::process::Output) -> serde_json::Value {
    serde_json::from_slice(&o.stdout)
        .unwrap_or_else(|e| panic!("not JSON ({e}): {}", String::from_utf8_lossy(&o.stdout)))
}

#[test]
fn strokes_fit_says_what_it_chose_and_generate_reports_the_nearest_demo() {
    let d = tmp("strokes");
    ok(
        &d,
        &[
            "synth",
            "--class",
            "strokes",
            "--stroke",
            "loop",
            "--samples",
            "6",
            "--seed",
            "3",
            "--out",
            "loop.csv",
        ],
    );
    assert!(d.join("loop.truth.csv").exists());
    let fit = ok(
        &d,
        &[
            "fit",
            "--demos",
            "loop.csv",
            "--samples",
            "40",
            "--out",
            "m.json",
        ],
    );
    let err = String::from_utf8_lossy(&fit.stderr);
    assert!(
        err.contains("selection: by leave-one-out over the 6 demonstrations"),
        "{err}"
    );
    let model: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("m.json")).unwrap()).unwrap();
    let method = model["guard"]["method"].as_str().unwrap().to_owned();
    assert!(["dcs", "mean_fit", "nearest", "shrunk_nearest"].contains(&method.as_str()));

    // Inside the training range: no warning, the model's own method.
    let text = std::fs::read_to_string(d.join("loop.csv")).unwrap();
    let row = |k: usize| -> Vec<String> {
        text.lines()
            .filter(|l| !l.starts_with('#') && !l.starts_with("demo,"))
            .nth(k)
            .unwrap()
            .split(',')
            .map(str::to_owned)
            .collect()
    };
    let first = row(0);
    let last_of_first = text
        .lines()
        .rfind(|l| l.starts_with(&format!("{},", first[0])))
        .unwrap()
        .split(',')
        .map(str::to_owned)
        .collect::<Vec<_>>();
    let start = format!("{},{}", first[2], first[3]);
    let end = format!("{},{}", last_of_first[2], last_of_first[3]);
    let g = json(&ok(
        &d,
        &[
            "generate", "--model", "m.json", "--start", &start, "--end", &end, "--out", "g.csv",
            "--json",
        ],
    ));
    assert_eq!(g["method"], method.as_str());
    assert_eq!(g["outside_training"], false);
    assert_eq!(g["nearest_training"]["demo"], first[0].as_str());
    assert!(g["nearest_training"]["distance"].as_f64().unwrap() < 1e-9);

    // Far outside: exit 0, the warning, and the distance to the nearest demo.
    let o = ok(
        &d,
        &[
            "generate", "--model", "m.json", "--start", "40,40", "--end", "41,40", "--method",
            "dcs", "--out", "far.csv", "--json",
        ],
    );
    let g = json(&o);
    assert_eq!(g["outside_training"], true);
    assert_eq!(g["method"], "dcs");
    assert!(
        g["nearest_training"]["distance"].as_f64().unwrap() > 10.0,
        "{g}"
    );
    assert_eq!(
        g["blend"], 1.0,
        "far away the guarded DCS is the nearest demo's shape"
    );
    assert!(
        g["warnings"][0]
            .as_str()
            .unwrap()
            .contains("outside the training range"),
        "{g}"
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("the nearest training demo is"), "{err}");
}

#[test]
fn cv_on_a_subset_reports_quantiles_and_what_generated() {
    let d = tmp("subset");
    ok(
        &d,
        &[
            "synth",
            "--class",
            "free",
            "--samples",
            "30",
            "--seed",
            "2",
            "--out",
            "free.csv",
        ],
    );
    let r = json(&ok(
        &d,
        &[
            "cv",
            "--demos",
            "free.csv",
            "--subset",
            "6",
            "--folds",
            "6",
            "--samples",
            "12",
            "--json",
            "--quiet",
        ],
    ));
    assert_eq!(r["demos"], 6);
    assert_eq!(r["tests"], 6);
    let m = &r["model"];
    for k in ["mean_error", "median_error", "p90_error", "max_error"] {
        assert!(m[k].as_f64().unwrap() > 0.0, "{k}: {r}");
    }
    assert!(m["max_error"].as_f64() >= m["p90_error"].as_f64());
    let folds: u64 = r["methods"]
        .as_object()
        .unwrap()
        .values()
        .map(|v| v.as_u64().unwrap())
        .sum();
    assert_eq!(folds, 6);
    assert!(r["baselines"]["nearest"]["max_error"].as_f64().unwrap() > 0.0);
    let bad = run(
        &d,
        &["cv", "--demos", "free.csv", "--subset", "2", "--folds", "2"],
    );
    assert_eq!(bad.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--subset 2 is not in 3..=30"));
}

#[test]
fn a_body_frame_model_generates_for_a_turned_bigger_person() {
    // Two people: the second is the first turned by 40° about the vertical
    // (y down, as a camera), moved and 20 % bigger.
    let d = tmp("body");
    ok(
        &d,
        &[
            "synth",
            "--class",
            "free",
            "--samples",
            "40",
            "--seed",
            "4",
            "--noise",
            "1",
            "--out",
            "free.csv",
        ],
    );
    let text = std::fs::read_to_string(d.join("free.csv")).unwrap();
    let (c, s) = (40f64.to_radians().cos(), 40f64.to_radians().sin());
    let mut one = String::from("demo,t,joint,x,y,z\n");
    let mut two = one.clone();
    let mut last: Option<(String, String, [f64; 3])> = None;
    for l in text
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("demo,"))
    {
        let f: Vec<&str> = l.split(',').collect();
        let p: Vec<f64> = f[3..6].iter().map(|v| v.parse().unwrap()).collect();
        // The synthetic arm is z up; as a camera sees it: x right, y down.
        let q = [p[1], -p[2], p[0]];
        if f[2] == "shoulder" {
            // A left shoulder 0.35 m to the body's left.
            let left = [q[0] + 0.35, q[1], q[2]];
            last = Some((f[0].to_owned(), f[1].to_owned(), left));
        }
        let mut rows = Vec::new();
        if let Some((demo, t, left)) = last.as_ref().filter(|_| f[2] == "shoulder") {
            rows.push((demo.clone(), t.clone(), "left".to_owned(), *left));
        }
        rows.push((f[0].to_owned(), f[1].to_owned(), f[2].to_owned(), q));
        for (demo, t, joint, q) in rows {
            one.push_str(&format!("{demo},{t},{joint},{},{},{}\n", q[0], q[1], q[2]));
            let r = [c * q[0] + s * q[2], q[1], -s * q[0] + c * q[2]];
            two.push_str(&format!(
                "{demo},{t},{joint},{},{},{}\n",
                1.2 * r[0] + 0.3,
                1.2 * r[1] - 0.1,
                1.2 * r[2] + 1.0
            ));
        }
    }
    std::fs::write(d.join("one.csv"), one).unwrap();
    std::fs::write(d.join("two.csv"), two).unwrap();
    let eval = |model: &str| {
        json(&ok(
            &d,
            &["eval", "--model", model, "--demos", "two.csv", "--json"],
        ))
    };
    let chain = "shoulder,elbow,wrist";
    ok(
        &d,
        &[
            "fit",
            "--demos",
            "one.csv",
            "--chain",
            chain,
            "--samples",
            "15",
            "--out",
            "plain.json",
        ],
    );
    ok(
        &d,
        &[
            "fit",
            "--demos",
            "one.csv",
            "--chain",
            chain,
            "--samples",
            "15",
            "--body-frame",
            "shoulder,left",
            "--body-scale",
            "--out",
            "body.json",
        ],
    );
    let on_one = json(&ok(
        &d,
        &[
            "eval",
            "--model",
            "body.json",
            "--demos",
            "one.csv",
            "--json",
        ],
    ));
    let plain = eval("plain.json");
    let body = eval("body.json");
    // In the body frame the second person's movements are the first's.
    let e1 = on_one["mean_error"].as_f64().unwrap();
    let e2 = body["mean_error"].as_f64().unwrap();
    assert!((e1 - e2).abs() < 1e-6, "{e1} vs {e2}");
    assert!(body["within"]["ratio"].as_f64().unwrap() > 0.0, "{body}");
    assert!(
        plain["mean_error"].as_f64().unwrap() >= e2,
        "the recording's frame can only lose: {plain} vs {body}"
    );
    // A body frame along the vertical is refused, naming the demo.
    let bad = run(
        &d,
        &[
            "fit",
            "--demos",
            "one.csv",
            "--chain",
            chain,
            "--body-frame",
            "shoulder,left",
            "--up",
            "1,0,0",
            "--out",
            "x.json",
        ],
    );
    assert_eq!(bad.status.code(), Some(3));
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(err.contains("along the vertical"), "{err}");
}

#[test]
fn a_reader_that_goes_away_is_not_a_crash() {
    let d = tmp("pipe");
    ok(
        &d,
        &[
            "synth",
            "--class",
            "strokes",
            "--stroke",
            "u",
            "--samples",
            "5",
            "--out",
            "u.csv",
        ],
    );
    ok(
        &d,
        &[
            "fit",
            "--demos",
            "u.csv",
            "--samples",
            "20",
            "--out",
            "m.json",
        ],
    );
    // `mimic-learner cv ... | head -0`: stdout closed before anything is
    // written.
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_mimic-learner"))
        .current_dir(&d)
        .args([
            "cv",
            "--demos",
            "u.csv",
            "--folds",
            "5",
            "--samples",
            "20",
            "--quiet",
        ])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{:?}: {err}", out.status);
    assert!(!err.contains("panicked"), "{err}");
}

use super::eval::{cross_validate, evaluate, grasp_errors, trajectory_error};
use super::*;
use crate::human::{Components, angle_between};
use crate::synth::{self, MovementClass, SynthOptions, SynthSet};

fn synth_set(class: MovementClass, count: usize, noise_deg: f64) -> SynthSet {
    synth::generate(&SynthOptions {
        class,
        count,
        seed: 3,
        noise_deg,
        fps: None,
    })
    .unwrap()
}

fn small_opts() -> FitOptions {
    FitOptions {
        shape: ShapeOptions {
            samples: 15,
            ..ShapeOptions::default()
        },
        inner_folds: 3,
        candidates: Candidate::default_grid().into_iter().step_by(3).collect(),
        // The pipeline of the paper's DCS; the guarded selection has its own
        // tests below.
        selection: Selection::Search,
        ..FitOptions::default()
    }
}

/// The wrist tracks of a chain set, as 3D point demos.
fn wrists(d: &[ChainDemo]) -> Vec<PointDemo> {
    d.iter()
        .map(|d| PointDemo {
            id: d.id.clone(),
            dim: 3,
            t: d.t.clone(),
            points: d.track(2),
        })
        .collect()
}

#[test]
fn free_chain_model_generates_from_requested_start_to_end() {
    let s = synth_set(MovementClass::Free, 30, 1.0);
    let set = DemoSet::Chains(s.demos.clone());
    let m = HumanModel::fit(&set, None, &small_opts(), 1).unwrap();
    assert_eq!(m.kind, DemoKind::Chain);
    assert_eq!(m.joints, ["shoulder", "elbow", "wrist"]);
    assert_eq!(
        m.constraint_names(),
        ["start_x", "start_y", "start_z", "end_x", "end_y", "end_z"]
    );
    assert!(m.dcs.len() >= 2 && m.dcs.is_connected());
    let d = &s.truth[7];
    let req = GenerateRequest {
        start: d.frames[0].clone(),
        end: d.frames[d.len() - 1].clone(),
        constraints: BTreeMap::new(),
        samples: Some(25),
    };
    let g = m.generate(&req).unwrap();
    assert!(g.warnings.is_empty(), "{:?}", g.warnings);
    let Trajectory::Chain(c) = &g.demo else {
        panic!("not a chain")
    };
    assert_eq!(c.len(), 25);
    // The base stays at the start base; the wrist starts and ends near the
    // requested positions (the fit to endpoints is least squares over links).
    let (first, last) = (&c.frames[0], &c.frames[c.len() - 1]);
    assert!((first[0] - req.start[0]).norm() < 1e-9);
    for j in 1..3 {
        assert!((first[j] - req.start[j]).norm() < 0.03, "start joint {j}");
        assert!((last[j] - req.end[j]).norm() < 0.03, "end joint {j}");
    }
    // Round trip through JSON predicts the same (to rounding: stored unit
    // vectors are renormalised on reading).
    let back = HumanModel::from_json(&m.to_json().unwrap()).unwrap();
    let Trajectory::Chain(c2) = back.generate(&req).unwrap().demo else {
        panic!("not a chain")
    };
    for (a, b) in c.frames.iter().flatten().zip(c2.frames.iter().flatten()) {
        assert!((a - b).norm() < 1e-12);
    }
    let mut bad = serde_json::to_value(&m).unwrap();
    bad["format_version"] = 99.into();
    let e = HumanModel::from_json(&bad.to_string())
        .unwrap_err()
        .to_string();
    assert!(e.contains("format_version 99 is not 1"), "{e}");
}

#[test]
fn points_model_hits_start_and_end_exactly_and_warns_outside_range() {
    let s = synth_set(MovementClass::Free, 25, 0.0);
    let set = DemoSet::Points(wrists(&s.demos));
    let m = HumanModel::fit(&set, None, &small_opts(), 2).unwrap();
    let start = Vector3::new(0.3, 0.1, -0.3);
    let end = Vector3::new(0.45, -0.2, 0.0);
    let g = m
        .generate(&GenerateRequest {
            start: vec![start],
            end: vec![end],
            ..GenerateRequest::default()
        })
        .unwrap();
    let Trajectory::Points(p) = &g.demo else {
        panic!("not points")
    };
    assert!((p.points[0] - start).norm() < 1e-9);
    assert!((p.points[p.len() - 1] - end).norm() < 1e-9);
    let far = m
        .generate(&GenerateRequest {
            start: vec![start],
            end: vec![Vector3::new(2.0, -0.2, 0.0)],
            ..GenerateRequest::default()
        })
        .unwrap();
    assert!(
        far.warnings
            .iter()
            .any(|w| w.starts_with("end_x = 2 is outside the training range")),
        "{:?}",
        far.warnings
    );
}

#[test]
fn own_coefficients_reconstruct_a_training_demo() {
    let s = synth_set(MovementClass::Free, 12, 2.0);
    let set = DemoSet::Chains(s.demos.clone());
    let opts = FitOptions {
        shape: ShapeOptions {
            samples: 12,
            components: Components::All,
            ..ShapeOptions::default()
        },
        candidates: Vec::new(),
        selection: Selection::Search,
        ..FitOptions::default()
    };
    let m = HumanModel::fit(&set, None, &opts, 1).unwrap();
    let d = DemoRef::Chain(s.demos[4].clone());
    let req = m.request_for(&d, None).unwrap();
    let b = m.training[4].coefficients.clone();
    let g = m.place(&b, &req.start, &req.end, None).unwrap();
    // All components: the aligned shape is exact; placing it on the demo's
    // own endpoints undoes the alignment up to the endpoint fit.
    let e = trajectory_error(&m, &g, &d).unwrap();
    assert!(e < 1.0, "own-b reconstruction error {e} deg");
    // The mean shape is worse than the demo's own b.
    let mean = m
        .place(&vec![0.0; b.len()], &req.start, &req.end, None)
        .unwrap();
    assert!(trajectory_error(&m, &mean, &d).unwrap() > e);
}

#[test]
fn baselines_and_requests() {
    let s = synth_set(MovementClass::Obstacle, 20, 0.0);
    let set = DemoSet::Chains(s.demos.clone());
    let m = HumanModel::fit(&set, Some(&s.constraints), &small_opts(), 1).unwrap();
    assert_eq!(m.constraint_names(), ["p"]);
    let d = &s.demos[3];
    let mut req = GenerateRequest {
        start: d.frames[0].clone(),
        end: d.frames[d.len() - 1].clone(),
        ..GenerateRequest::default()
    };
    let e = m.generate(&req).unwrap_err().to_string();
    assert!(e.contains("constraint `p` is needed"), "{e}");
    req.constraints.insert("q".into(), 0.5);
    let e = m.generate(&req).unwrap_err().to_string();
    assert!(
        e.contains("unknown constraint `q` (the model knows: p)"),
        "{e}"
    );
    req.constraints.clear();
    req.constraints
        .insert("p".into(), s.constraints.values[3][0]);
    let mean = m.mean_fit(&req).unwrap();
    assert!(mean.coefficients.iter().all(|b| *b == 0.0));
    let near = m.nearest(&req).unwrap();
    assert_eq!(near.coefficients, m.training[3].coefficients);
    req.start.pop();
    let e = m.generate(&req).unwrap_err().to_string();
    assert!(
        e.contains("one position per joint (shoulder;elbow;wrist)"),
        "{e}"
    );
    // Evaluating the model on its own training demos.
    let r = evaluate(
        &m,
        &set,
        Some(&s.constraints),
        Some(&DemoSet::Chains(s.truth.clone())),
    )
    .unwrap();
    assert_eq!(r.unit, "deg");
    assert_eq!(r.tests, 20);
    assert!(r.mean_error < r.baselines.mean_fit.mean_error, "{r:?}");
    assert!(r.truth_error.is_some());
}

#[test]
fn cv_report_has_the_issue_fields() {
    let s = synth_set(MovementClass::Obstacle, 24, 2.0);
    let set = DemoSet::Chains(s.demos.clone());
    let truth = DemoSet::Chains(s.truth.clone());
    let mut calls = Vec::new();
    let r = cross_validate(
        &set,
        Some(&s.constraints),
        Some(&truth),
        &small_opts(),
        4,
        2,
        5,
        &mut |d, t| calls.push((d, t)),
    )
    .unwrap();
    assert_eq!(calls.last(), Some(&(8, 8)));
    assert_eq!(r.tests, 48);
    let v = serde_json::to_value(&r).unwrap();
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
        assert!(v.get(k).is_some(), "missing {k}");
    }
    for b in ["mean_fit", "nearest"] {
        assert!(v["baselines"][b]["mean_error"].is_f64());
        assert!(v["baselines"][b]["std_error"].is_f64());
    }
    for k in ["mean", "min", "max"] {
        assert!(v["neurons"].get(k).is_some());
    }
    assert_eq!(r.explained.len(), r.components);
    assert!(r.mean_error.is_finite() && r.std_error >= 0.0);
    assert!(v.get("grasp").is_none(), "grasp measures only for the hand");
    assert!(
        cross_validate(&set, None, None, &small_opts(), 1, 1, 0, &mut |_, _| {})
            .unwrap_err()
            .to_string()
            .contains("folds = 1")
    );
}

#[test]
fn chain_spec_errors_name_the_joint() {
    let s = synth_set(MovementClass::Free, 5, 0.0);
    let set = DemoSet::Chains(s.demos.clone());
    let opts = FitOptions {
        chain: vec![vec!["shoulder".into(), "hand".into()]],
        ..small_opts()
    };
    let e = HumanModel::fit(&set, None, &opts, 1)
        .unwrap_err()
        .to_string();
    assert_eq!(
        e,
        "chain shoulder,hand: joint `hand` is not in the demos (they have shoulder,elbow,wrist)"
    );
    let e = HumanModel::fit(
        &DemoSet::Chains(s.demos[..2].to_vec()),
        None,
        &small_opts(),
        1,
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("2 demonstrations given, at least 3"), "{e}");
}

#[test]
fn grasp_uses_the_hand_tree_and_its_constraints() {
    let s = synth_set(MovementClass::Grasp, 15, 0.0);
    let set = DemoSet::Chains(s.demos.clone());
    let m = HumanModel::fit(&set, Some(&s.constraints), &small_opts(), 1).unwrap();
    assert_eq!(
        m.constraint_names(),
        ["object_size_px", "object_orientation_deg"]
    );
    let ShapeKind::Chain { links } = &m.shape.kind else {
        panic!("not a chain")
    };
    assert_eq!(links.len(), 8);
    assert_eq!(m.shape.align.rotation, RotationFreedom::AboutZ);
    let r = evaluate(&m, &set, Some(&s.constraints), None).unwrap();
    let g = r.grasp.expect("grasp measures for the hand");
    for e in [g.baselines.mean_fit, g.baselines.nearest] {
        assert!(e.tip_distance_rmse_px.is_finite() && e.index_direction_rmse_deg.is_finite());
    }
    assert!(g.tip_distance_rmse_px >= 0.0 && g.index_direction_rmse_deg < 180.0);
    let v = serde_json::to_value(&r).unwrap();
    assert!(v["grasp"]["tip_distance_rmse_px"].is_f64());
    assert!(v["grasp"]["baselines"]["nearest"]["index_direction_rmse_deg"].is_f64());
}

#[test]
fn grasp_errors_on_a_hand_made_case() {
    let joints: Vec<String> = [
        "wrist", "thumb1", "thumb2", "thumb3", "thumb4", "index1", "index2", "index3", "index4",
    ]
    .map(String::from)
    .to_vec();
    let v = |x: f64, y: f64| Vector3::new(x, y, 0.0);
    // Wrist at the origin, the arm (wrist -> index1) along +x, index3 at
    // (20, 0); `tip` is index4 and `thumb` thumb4.
    let hand = |tip: Vector3<f64>, thumb: Vector3<f64>| {
        vec![
            v(0.0, 0.0),
            v(5.0, 5.0),
            v(10.0, 8.0),
            v(15.0, 10.0),
            thumb,
            v(10.0, 0.0),
            v(15.0, 0.0),
            v(20.0, 0.0),
            tip,
        ]
    };
    let actual = vec![
        hand(v(30.0, 0.0), v(30.0, 10.0)), // tip along the arm (0°), tips 10 apart
        hand(v(30.0, 0.0), v(30.0, 10.0)),
        hand(v(10.0, 0.1), v(10.0, 5.1)), // tip at ~+179.4°, tips 5 apart
    ];
    let a30 = 30f64.to_radians();
    let tip30 = v(20.0 + 10.0 * a30.cos(), 10.0 * a30.sin());
    let generated = vec![
        hand(tip30, tip30 + v(0.0, 14.0)), // +30°, tips 14 apart: errors 30°, 4
        hand(v(30.0, 0.0), v(30.0, 10.0)), // exact
        hand(v(10.0, -0.1), v(10.0, 4.9)), // ~-179.4°: 1.15° across ±180°, not 358.9°
    ];
    let (d2, a2) = grasp_errors(&generated, &actual, &joints).unwrap();
    let wrap = 2.0 * (0.1f64 / 10.0).atan().to_degrees();
    assert!((d2 - 16.0 / 3.0).abs() < 1e-9, "{d2}");
    assert!((a2 - (900.0 + wrap * wrap) / 3.0).abs() < 1e-9, "{a2}");
    // Joints without the hand's names give no measure.
    assert!(grasp_errors(&actual, &actual, &joints[..4]).is_none());
    assert_eq!(grasp_errors(&actual, &actual, &joints), Some((0.0, 0.0)));
}

/// Measurements for EVALUATION.md (slow): `cargo test -p mimic-human --release
/// model::tests::timing -- --ignored --nocapture`.
#[test]
#[ignore = "measurement"]
fn timing() {
    let s = synth_set(MovementClass::Free, 100, 4.6);
    let set = DemoSet::Chains(s.demos.clone());
    let t0 = std::time::Instant::now();
    let m = HumanModel::fit(&set, None, &FitOptions::default(), 1).unwrap();
    println!(
        "fit 100: {:?}, {} units, q {}",
        t0.elapsed(),
        m.dcs.len(),
        m.shape.pca.len()
    );
    for c in &m.smoothing {
        println!("{:?} {:?}", c.candidate, c.inner_rms);
    }
}

#[test]
fn free_chain_model_generates_from_end_effector_points() {
    let s = synth_set(MovementClass::Free, 30, 1.0);
    let set = DemoSet::Chains(s.demos.clone());
    let m = HumanModel::fit(&set, None, &small_opts(), 1).unwrap();
    let base = m.base_position().unwrap();
    let reach = m.reach().unwrap();
    let mut worst: f64 = 0.0;
    for k in [3, 7, 12, 20] {
        let d = &s.truth[k];
        let (start, end) = (d.frames[0][2], d.frames[d.len() - 1][2]);
        let req = GenerateRequest {
            start: vec![start],
            end: vec![end],
            constraints: BTreeMap::new(),
            samples: Some(25),
        };
        let g = m.generate(&req).unwrap();
        assert!(g.warnings.is_empty(), "{:?}", g.warnings);
        // The endpoint constraints are the wrist relative to the base.
        let want: Vec<f64> = (start - base)
            .iter()
            .chain((end - base).iter())
            .copied()
            .collect();
        for (a, b) in g.inputs.iter().zip(&want) {
            assert!((a - b).abs() < 1e-12);
        }
        let Trajectory::Chain(c) = &g.demo else {
            panic!("not a chain")
        };
        assert_eq!(c.len(), 25);
        assert!(c.frames.iter().all(|f| (f[0] - base).norm() < 1e-12));
        let (first, last) = (&c.frames[0], &c.frames[c.len() - 1]);
        let err = (first[2] - start).norm().max((last[2] - end).norm());
        worst = worst.max(err);
        eprintln!("demo {k}: wrist off by {err:.5}");
        assert!(err < 0.03, "demo {k}: wrist off by {err} (reach {reach})");
    }
    eprintln!("end-effector placement: worst start/end error {worst:.5} (reach {reach:.4})");

    // Too far: answered with a warning and the closest placement, the wrist
    // stretched toward the requested point.
    let d = &s.truth[7];
    let far = base + (d.frames[d.len() - 1][2] - base).normalize() * (2.0 * reach);
    let req = GenerateRequest {
        start: vec![d.frames[0][2]],
        end: vec![far],
        constraints: BTreeMap::new(),
        samples: Some(10),
    };
    let g = m.generate(&req).unwrap();
    assert!(
        g.warnings
            .iter()
            .any(|w| w.contains("farther than the chain reaches")),
        "{:?}",
        g.warnings
    );
    let Trajectory::Chain(c) = &g.demo else {
        panic!("not a chain")
    };
    let tip = c.frames[c.len() - 1][2] - base;
    assert!(tip.norm() <= reach + 1e-9);
    assert!(angle_between(&tip, &(far - base)).to_degrees() < 30.0);

    // A half-and-half request, and a model written before the base was kept.
    let mixed = GenerateRequest {
        start: vec![d.frames[0][2]],
        end: d.frames[d.len() - 1].clone(),
        ..GenerateRequest::default()
    };
    let e = m.generate(&mixed).unwrap_err().to_string();
    assert!(e.contains("one end-effector (wrist) position"), "{e}");
    let mut old = serde_json::to_value(&m).unwrap();
    old.as_object_mut().unwrap().remove("base");
    let old = HumanModel::from_json(&old.to_string()).unwrap();
    let e = old
        .generate(&GenerateRequest {
            samples: None,
            ..req
        })
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("refit") && e.contains("shoulder;elbow;wrist"),
        "{e}"
    );
}

/// Six SYNTHETIC strokes of one shape, as point demos.
fn stroke_set(stroke: crate::synth::strokes::Stroke, seed: u64) -> DemoSet {
    let s = crate::synth::strokes::strokes(&crate::synth::strokes::StrokeOptions {
        stroke,
        count: 6,
        seed,
        noise: 0.005,
    })
    .unwrap();
    DemoSet::Points(s.demos)
}

#[test]
fn guarded_fit_scores_every_variant_by_leave_one_out_and_says_why() {
    let set = stroke_set(crate::synth::strokes::Stroke::Wave, 3);
    let opts = FitOptions {
        shape: ShapeOptions {
            samples: 30,
            ..ShapeOptions::default()
        },
        ..FitOptions::default()
    };
    assert_eq!(opts.selection, Selection::Guarded);
    let m = HumanModel::fit(&set, None, &opts, 1).unwrap();
    let g = m.guard.as_ref().expect("a guarded model has a guard");
    assert_eq!(g.folds, 6, "six demos: leave-one-out");
    // Two baselines, three shrink weights, every candidate at every level.
    let levels = GUARD_LEVELS.iter().filter(|l| **l < 0.95).count() + 1;
    assert_eq!(g.scores.len(), 5 + levels * opts.candidates.len());
    assert_eq!(g.scores[0].method, m.method());
    assert!(
        g.reason.contains("leave-one-out over the 6 demonstrations"),
        "{}",
        g.reason
    );
    assert!(g.reason.contains("nested leave-one-out"), "{}", g.reason);
    // Every score is a real held-out error.
    assert!(
        g.scores
            .iter()
            .all(|s| s.mean_error.is_finite() && s.max_error >= s.mean_error)
    );
    // The chosen variant is no worse than the better baseline on the mean.
    let base = |m: Method| g.scores.iter().find(|s| s.method == m).unwrap().mean_error;
    let better = base(Method::MeanFit).min(base(Method::Nearest));
    assert!(g.scores[0].mean_error <= better + 1e-12, "{g:?}");
    // Deterministic (compared as text: unscored candidates hold NaN), and the
    // guard survives the file.
    assert_eq!(
        m.to_json().unwrap(),
        HumanModel::fit(&set, None, &opts, 1)
            .unwrap()
            .to_json()
            .unwrap()
    );
    let back = HumanModel::from_json(&m.to_json().unwrap()).unwrap();
    assert_eq!(back.guard.as_ref().map(|g| g.method), Some(m.method()));
}

#[test]
fn guarded_dcs_degrades_to_the_nearest_shape_far_outside_the_training_constraints() {
    let set = stroke_set(crate::synth::strokes::Stroke::C, 5);
    let DemoSet::Points(demos) = &set else {
        unreachable!()
    };
    // Local linear maps extrapolate without limit: the unguarded DCS's
    // coefficients grow with the distance of the request.
    let linear = vec![Candidate {
        output: OutputMode::LocalLinear,
        width_factor: 1.5,
        support: Support::Nearest { k: 8 },
        max_units: 40,
        target_error: ErrorTarget::Relative(0.05),
    }];
    let opts = |selection| FitOptions {
        shape: ShapeOptions {
            samples: 30,
            ..ShapeOptions::default()
        },
        candidates: linear.clone(),
        selection,
        ..FitOptions::default()
    };
    let free = HumanModel::fit(&set, None, &opts(Selection::Search), 1).unwrap();
    let guarded = HumanModel::fit(&set, None, &opts(Selection::Guarded), 1).unwrap();
    let g = guarded.guard.as_ref().unwrap();
    let d = &demos[2];
    let far = |k: f64| GenerateRequest {
        start: vec![d.points[0] + Vector3::new(k, -k, 0.0)],
        end: vec![d.points[d.len() - 1] + Vector3::new(k, k, 0.0)],
        ..GenerateRequest::default()
    };
    let size = |b: &[f64]| b.iter().map(|v| v * v).sum::<f64>().sqrt();
    let near = free.generate_with(Method::Dcs, &far(0.0)).unwrap();
    let away = free.generate_with(Method::Dcs, &far(20.0)).unwrap();
    assert!(
        size(&away.coefficients) > 5.0 * size(&near.coefficients).max(1e-3),
        "the unguarded DCS extrapolates: {:?} vs {:?}",
        away.coefficients,
        near.coefficients
    );
    assert!(away.warnings.iter().any(|w| w.contains("extrapolates")));
    // Guarded: inside the bounds everywhere, and the nearest demo's shape
    // itself once twice the training spacing away.
    for k in [0.0, 0.5, 2.0, 20.0, 1e6] {
        let r = guarded.generate_with(Method::Dcs, &far(k)).unwrap();
        for ((b, lo), hi) in r.coefficients.iter().zip(&g.lower).zip(&g.upper) {
            assert!(
                lo - 1e-12 <= *b && *b <= hi + 1e-12,
                "k = {k}: {b} not in [{lo}, {hi}]"
            );
        }
        assert!((0.0..=1.0).contains(&r.blend));
        if r.nearest.distance >= 2.0 * g.spacing {
            assert_eq!(r.blend, 1.0);
            let n = guarded.nearest(&far(k)).unwrap();
            assert_eq!(r.coefficients, n.coefficients, "k = {k}");
            assert_eq!(r.nearest.demo, n.nearest.demo);
        }
    }
    let r = guarded.generate_with(Method::Dcs, &far(20.0)).unwrap();
    assert!(r.nearest.distance > 2.0 * g.spacing && r.blend == 1.0);
}

#[test]
fn guarded_fit_keeps_the_dcs_where_it_beats_both_baselines() {
    // Noise-free free reaches: the shape follows the start and end, which the
    // DCS learns and neither baseline can.
    let s = synth_set(MovementClass::Free, 24, 0.0);
    let set = DemoSet::Chains(s.demos.clone());
    let opts = FitOptions {
        shape: ShapeOptions {
            samples: 15,
            ..ShapeOptions::default()
        },
        inner_folds: 3,
        ..FitOptions::default()
    };
    let m = HumanModel::fit(&set, None, &opts, 1).unwrap();
    let g = m.guard.as_ref().unwrap();
    assert_eq!(m.method(), Method::Dcs, "{}", g.reason);
    assert_eq!(g.folds, 3, "24 demos: inner folds, not leave-one-out");
    assert!(
        g.reason.contains("the DCS") || g.reason.contains("explained"),
        "{}",
        g.reason
    );
}

#[test]
fn a_model_without_a_guard_still_reads_and_generates_by_its_dcs() {
    let set = stroke_set(crate::synth::strokes::Stroke::S, 2);
    let opts = FitOptions {
        shape: ShapeOptions {
            samples: 20,
            ..ShapeOptions::default()
        },
        selection: Selection::Search,
        ..FitOptions::default()
    };
    let m = HumanModel::fit(&set, None, &opts, 1).unwrap();
    let text = m.to_json().unwrap();
    assert!(!text.contains("\"guard\""));
    let back = HumanModel::from_json(&text).unwrap();
    assert_eq!(back.method(), Method::Dcs);
    let DemoSet::Points(d) = &set else {
        unreachable!()
    };
    let req = back.request_for(&DemoRef::Points(&d[1]), None).unwrap();
    let g = back.generate(&req).unwrap();
    assert_eq!(g.method, Method::Dcs);
    assert_eq!(g.blend, 0.0);
    assert_eq!(
        g.coefficients,
        back.coefficients(Method::Dcs, &g.inputs).unwrap()
    );
}

#[test]
fn paper_selection_uses_only_the_dcs_of_eq_5() {
    let s = synth_set(MovementClass::Obstacle, 12, 1.0);
    let set = DemoSet::Chains(s.demos.clone());
    let opts = FitOptions {
        selection: Selection::Paper,
        ..small_opts()
    };
    let m = HumanModel::fit(&set, Some(&s.constraints), &opts, 1).unwrap();
    assert!(m.guard.is_none());
    assert!(!m.smoothing.is_empty());
    for c in &m.smoothing {
        assert_eq!(c.candidate.output, OutputMode::Constant);
        assert_eq!(c.candidate.support, Support::WinnerAndNeighbours);
    }
}

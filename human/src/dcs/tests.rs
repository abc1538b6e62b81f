use super::*;
use proptest::prelude::*;
use proptest::test_runner::RngSeed;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::TAU;

// ----- data -----------------------------------------------------------------

/// `y = sin(2 pi x)`, `x` uniform on [0, 1].
fn sin_data(n: usize, seed: u64) -> (Vec<[f64; 1]>, Vec<[f64; 1]>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let xs: Vec<[f64; 1]> = (0..n).map(|_| [rng.random::<f64>()]).collect();
    let ys = xs.iter().map(|x| [(TAU * x[0]).sin()]).collect();
    (xs, ys)
}

fn f2(x: &[f64; 2]) -> [f64; 2] {
    [x[0] * x[0] + x[1], x[0].sin() * x[1].cos()]
}

/// `y = (x1² + x2, sin x1 cos x2)`, `x` uniform on [-1, 1]².
fn data2(n: usize, seed: u64) -> (Vec<[f64; 2]>, Vec<[f64; 2]>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let xs: Vec<[f64; 2]> = (0..n)
        .map(|_| [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)])
        .collect();
    let ys = xs.iter().map(f2).collect();
    (xs, ys)
}

fn sq(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum()
}

fn rms<I: AsRef<[f64]>, O: AsRef<[f64]>>(net: &Dcs, xs: &[I], ys: &[O]) -> f64 {
    let s: f64 = xs
        .iter()
        .zip(ys)
        .map(|(x, y)| sq(&net.predict(x.as_ref()).unwrap(), y.as_ref()))
        .sum();
    (s / xs.len() as f64).sqrt()
}

/// RMS error of predicting the output of the nearest training input.
fn nearest_neighbour_rms<const N: usize, const M: usize>(
    xs: &[[f64; N]],
    ys: &[[f64; M]],
    test_x: &[[f64; N]],
    test_y: &[[f64; M]],
) -> f64 {
    let s: f64 = test_x
        .iter()
        .zip(test_y)
        .map(|(t, u)| {
            let i = (0..xs.len())
                .min_by(|&a, &b| sq(&xs[a], t).total_cmp(&sq(&xs[b], t)))
                .unwrap();
            sq(&ys[i], u)
        })
        .sum();
    (s / test_x.len() as f64).sqrt()
}

fn local_linear() -> DcsConfig {
    DcsConfig {
        output: OutputMode::LocalLinear,
        ..DcsConfig::default()
    }
}

/// Every structural invariant the brief asks for.
fn assert_sound(net: &Dcs) {
    net.validate().unwrap();
    assert!(net.len() <= net.config().max_units);
    assert!(net.is_connected());
    if net.len() >= 2 {
        for (i, u) in net.units().iter().enumerate() {
            assert!(!u.links.is_empty(), "unit {i} has no neighbour");
        }
    }
    for e in net.edges() {
        assert!(e.a < e.b && e.strength > 0.0 && e.strength <= 1.0, "{e:?}");
    }
}

// ----- fitting known mappings ------------------------------------------------

/// 1-D: 100 samples of sin(2 pi x), 500 held-out points. Measured values in
/// the test's output (`--nocapture`) and in the module docs.
#[test]
fn fits_sin_1d() {
    let (xs, ys) = sin_data(100, 1);
    let (tx, ty) = sin_data(500, 2);
    let nn = nearest_neighbour_rms(&xs, &ys, &tx, &ty);
    println!("1-D nearest sample: {nn:.4}");
    for (name, cfg, bound, max_units) in [
        ("constant", DcsConfig::default(), 0.025, 30),
        ("local linear", local_linear(), 0.02, 16),
    ] {
        let net = fit(&xs, &ys, &cfg, 5).unwrap();
        let report = net.fit_report().unwrap();
        let test = rms(&net, &tx, &ty);
        println!(
            "1-D {name}: {} units, held-out RMS {test:.4}, {report:?}",
            net.len()
        );
        assert_eq!(report.stop, StopReason::TargetReached, "{report:?}");
        assert!(report.train_rms <= report.target_rms);
        assert!(test < bound && test < nn, "{name}: test {test}, nn {nn}");
        assert!(net.len() <= max_units, "{} units", net.len());
        assert_sound(&net);
    }
}

/// 2-D: 350 samples of (x1² + x2, sin x1 cos x2) on [-1, 1]², 1000 held-out
/// points (output spread 0.79). Local linear maps reach the 2 % target with
/// few units. Constant outputs over the winner and its neighbours (eq. 5 as
/// printed) cannot: the support changes abruptly from one winner to the next,
/// and with 60 units they stay behind the nearest training sample; over the 32
/// nearest units the blend is smooth and they reach the target too, with
/// several times the units of local linear maps.
#[test]
fn fits_2d_mapping() {
    let (xs, ys) = data2(350, 3);
    let (tx, ty) = data2(1000, 4);
    let nn = nearest_neighbour_rms(&xs, &ys, &tx, &ty);
    println!("2-D nearest sample: {nn:.4}");
    let cases = [
        (
            "local linear",
            local_linear(),
            nn / 2.5,
            30,
            StopReason::TargetReached,
        ),
        (
            "constant, 32 nearest, width 1.5, 150 units",
            DcsConfig {
                support: Support::Nearest { k: 32 },
                width_factor: 1.5,
                max_units: 150,
                output_ridge: 1e-2,
                ..DcsConfig::default()
            },
            0.035,
            100,
            StopReason::TargetReached,
        ),
        (
            "constant, 60 units",
            DcsConfig {
                max_units: 60,
                ..DcsConfig::default()
            },
            0.13,
            60,
            StopReason::UnitCap,
        ),
    ];
    for (name, cfg, bound, max_units, stop) in cases {
        let net = fit(&xs, &ys, &cfg, 5).unwrap();
        let report = net.fit_report().unwrap();
        let test = rms(&net, &tx, &ty);
        println!(
            "2-D {name}: {} units, held-out RMS {test:.4}, {report:?}",
            net.len()
        );
        assert_eq!(report.stop, stop, "{report:?}");
        assert!(test < bound, "{name}: {test}, nn {nn}");
        assert!(net.len() <= max_units, "{} units", net.len());
        assert_sound(&net);
    }
}

#[test]
fn stops_at_the_target_the_cap_or_the_epoch_limit() {
    let (xs, ys) = sin_data(100, 1);
    let net = fit(
        &xs,
        &ys,
        &DcsConfig {
            target_error: ErrorTarget::Absolute(0.1),
            ..DcsConfig::default()
        },
        1,
    )
    .unwrap();
    let r = net.fit_report().unwrap();
    assert_eq!(r.stop, StopReason::TargetReached);
    assert!(r.train_rms <= 0.1 && r.target_rms == 0.1, "{r:?}");

    let net = fit(
        &xs,
        &ys,
        &DcsConfig {
            max_units: 5,
            ..DcsConfig::default()
        },
        1,
    )
    .unwrap();
    let r = net.fit_report().unwrap();
    assert_eq!((r.stop, r.units, net.len()), (StopReason::UnitCap, 5, 5));

    // Never more units than samples.
    let net = fit(
        &xs[..12],
        &ys[..12],
        &DcsConfig {
            target_error: ErrorTarget::Absolute(0.0),
            insert_every: 5,
            ..DcsConfig::default()
        },
        1,
    )
    .unwrap();
    let r = net.fit_report().unwrap();
    assert_eq!((r.stop, net.len()), (StopReason::UnitCap, 12));

    let net = fit(
        &xs,
        &ys,
        &DcsConfig {
            max_epochs: 3,
            ..DcsConfig::default()
        },
        1,
    )
    .unwrap();
    let r = net.fit_report().unwrap();
    assert_eq!(
        (r.stop, r.epochs, r.steps),
        (StopReason::EpochLimit, 3, 300)
    );
    assert!(r.least_squares && r.samples == 100);

    // Without least squares the settle epochs run.
    let net = fit(
        &xs,
        &ys,
        &DcsConfig {
            max_epochs: 3,
            settle_epochs: 4,
            least_squares_outputs: false,
            ..DcsConfig::default()
        },
        1,
    )
    .unwrap();
    let r = net.fit_report().unwrap();
    assert_eq!((r.settle_epochs, r.steps, r.least_squares), (4, 700, false));
}

/// The normalisation makes the fit independent of the inputs' units.
#[test]
fn input_scaling_makes_units_irrelevant() {
    let (xs, ys) = data2(120, 8);
    let scaled: Vec<[f64; 2]> = xs
        .iter()
        .map(|x| [1000.0 * x[0] + 5.0, 0.01 * x[1]])
        .collect();
    let a = fit(&xs, &ys, &DcsConfig::default(), 3).unwrap();
    let b = fit(&scaled, &ys, &DcsConfig::default(), 3).unwrap();
    assert_eq!(a.len(), b.len());
    for (x, s) in xs.iter().zip(&scaled).take(20) {
        let (pa, pb) = (a.predict(x).unwrap(), b.predict(s).unwrap());
        assert!(sq(&pa, &pb).sqrt() < 1e-6, "{pa:?} vs {pb:?}");
    }
    let (sa, sb) = (a.scaling(), b.scaling());
    assert!((sb.scale()[0] / sa.scale()[0] - 1000.0).abs() < 1e-9);
    assert!((sb.scale()[1] / sa.scale()[1] - 0.01).abs() < 1e-15);
    assert!((sb.offset()[0] - (1000.0 * sa.offset()[0] + 5.0)).abs() < 1e-9);
    // A constant dimension keeps scale 1.
    let flat: Vec<[f64; 2]> = xs.iter().map(|x| [x[0], 7.0]).collect();
    let c = fit(&flat, &ys, &DcsConfig::default(), 3).unwrap();
    assert_eq!(
        (c.scaling().offset()[1], c.scaling().scale()[1]),
        (7.0, 1.0)
    );
    let back = c.scaling().denormalise(&c.scaling().normalise(&[0.3, 7.0]));
    assert!((back[0] - 0.3).abs() < 1e-15 && back[1] == 7.0);
}

// ----- determinism and storage -------------------------------------------------

#[test]
fn same_seed_same_network_and_serde_round_trip() {
    let (xs, ys) = data2(150, 11);
    for cfg in [DcsConfig::default(), local_linear()] {
        let a = fit(&xs, &ys, &cfg, 42).unwrap();
        let b = fit(&xs, &ys, &cfg, 42).unwrap();
        assert_eq!(a, b);
        let c = fit(&xs, &ys, &cfg, 43).unwrap();
        assert_ne!(a, c, "a different seed shuffles differently");

        let json = serde_json::to_string(&a).unwrap();
        let back: Dcs = serde_json::from_str(&json).unwrap();
        assert_eq!(a, back);
        assert_eq!(serde_json::to_string(&back).unwrap(), json);
        let (tx, _) = data2(50, 12);
        for x in &tx {
            let (p, q) = (a.predict(x).unwrap(), back.predict(x).unwrap());
            assert!(p.iter().zip(&q).all(|(u, v)| u.to_bits() == v.to_bits()));
        }
        // A restored network goes on learning exactly like the original.
        let (mut a, mut back) = (a, back);
        for (x, y) in xs.iter().zip(&ys).take(300) {
            a.train_one(x, y).unwrap();
            back.train_one(x, y).unwrap();
        }
        assert_eq!(a, back);
    }
}

#[test]
fn stored_networks_are_checked() {
    let (xs, ys) = sin_data(40, 1);
    let net = fit(&xs, &ys, &DcsConfig::default(), 1).unwrap();
    let mut v: serde_json::Value = serde_json::to_value(&net).unwrap();
    assert_eq!(v["format_version"], DCS_FORMAT_VERSION);

    let refuse = |v: &serde_json::Value| -> String {
        serde_json::from_value::<Dcs>(v.clone())
            .unwrap_err()
            .to_string()
    };
    let mut w = v.clone();
    w["format_version"] = 2.into();
    assert!(refuse(&w).contains("format version 2"), "{}", refuse(&w));
    let mut w = v.clone();
    w["units"][0]["links"][0]["strength"] = 0.5.into();
    assert!(refuse(&w).contains("not symmetric"), "{}", refuse(&w));
    let mut w = v.clone();
    w["units"][1]["width"] = (-1.0).into();
    assert!(refuse(&w).contains("unit 1 width -1"), "{}", refuse(&w));
    let mut w = v.clone();
    w["units"][0]["centre"] = serde_json::json!([0.1, 0.2]);
    assert!(
        refuse(&w).contains("unit 0 centre has 2 dimensions"),
        "{}",
        refuse(&w)
    );
    let mut w = v.clone();
    w["scaling"]["scale"][0] = 0.0.into();
    assert!(refuse(&w).contains("scale[0] = 0"), "{}", refuse(&w));
    let mut w = v.clone();
    w["config"]["edge_decay"] = 1.5.into();
    assert!(refuse(&w).contains("edge_decay = 1.5"), "{}", refuse(&w));
    let mut w = v.clone();
    w["units"][0]["links"] = serde_json::json!([]);
    let msg = refuse(&w);
    assert!(
        msg.contains("not symmetric") || msg.contains("not connected"),
        "{msg}"
    );
    v["surprise"] = 1.into();
    assert!(refuse(&v).contains("surprise"));
}

// ----- online use ----------------------------------------------------------------

#[test]
fn inserted_samples_are_predicted_back() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for cfg in [DcsConfig::default(), local_linear()] {
        let mut net = Dcs::new_online(2, 3, cfg).unwrap();
        let mut samples = Vec::new();
        for k in 0..5 {
            let x = [rng.random_range(0.0..1.0), rng.random_range(0.0..1.0)];
            let y = [
                rng.random_range(-2.0..2.0),
                rng.random::<f64>(),
                f64::from(k),
            ];
            assert_eq!(net.insert(&x, &y).unwrap(), Inserted::Added(k as usize));
            samples.push((x, y));
            assert_sound(&net);
        }
        for (x, y) in &samples {
            let p = net.predict(x).unwrap();
            assert!(sq(&p, y).sqrt() < 1e-4, "{:?}: {p:?} vs {y:?}", cfg.output);
        }
        // A new solution for a known constraint replaces the old one.
        let (x, _) = samples[2];
        assert_eq!(
            net.insert(&x, &[9.0, 9.0, 9.0]).unwrap(),
            Inserted::Updated(2)
        );
        assert_eq!(net.len(), 5);
        let p = net.predict(&x).unwrap();
        assert!(sq(&p, &[9.0, 9.0, 9.0]).sqrt() < 1e-4, "{p:?}");
        assert!(net.units()[2].remembered.is_some());
    }
}

/// Local linear maps estimated from remembered solutions reproduce a linear
/// mapping between and slightly beyond them.
#[test]
fn local_linear_memory_interpolates_a_linear_map() {
    let lin = |x: &[f64; 2]| [2.0 * x[0] - x[1] + 3.0, 0.5 * x[1]];
    let mut net = Dcs::new_online(2, 2, local_linear()).unwrap();
    for x in [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0], [0.5, 0.5]] {
        net.insert(&x, &lin(&x)).unwrap();
    }
    for x in [[0.25, 0.7], [0.9, 0.1], [0.5, 1.1], [-0.1, 0.4]] {
        let p = net.predict(&x).unwrap();
        assert!(
            sq(&p, &lin(&x)).sqrt() < 0.02,
            "{x:?}: {p:?} vs {:?}",
            lin(&x)
        );
    }
    // Constant outputs reproduce the remembered samples but blend (flat)
    // between and beyond them, inside the range of the unit outputs.
    let mut flat = Dcs::new_online(2, 2, DcsConfig::default()).unwrap();
    for x in [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0], [0.5, 0.5]] {
        flat.insert(&x, &lin(&x)).unwrap();
    }
    for x in [[1.0, 0.0], [0.5, 0.5]] {
        assert!(sq(&flat.predict(&x).unwrap(), &lin(&x)).sqrt() < 1e-4);
    }
    let (lo, hi) = flat.units().iter().fold((f64::MAX, f64::MIN), |(l, h), u| {
        (l.min(u.output[0]), h.max(u.output[0]))
    });
    let p = flat.predict(&[-1.0, 0.4]).unwrap();
    assert!(
        p[0] >= lo - 1e-9 && p[0] <= hi + 1e-9,
        "{p:?} outside [{lo}, {hi}]"
    );
}

#[test]
fn insert_into_a_trained_network_and_when_full() {
    let (xs, ys) = sin_data(100, 1);
    let mut net = fit(&xs, &ys, &DcsConfig::default(), 5).unwrap();
    let before = net.len();
    let r = net.insert(&[0.37], &[3.0]).unwrap();
    assert_eq!(r, Inserted::Added(before));
    assert!((net.predict(&[0.37]).unwrap()[0] - 3.0).abs() < 1e-4);
    assert_sound(&net);

    let cfg = DcsConfig {
        max_units: 3,
        ..DcsConfig::default()
    };
    let mut small = Dcs::new_online(1, 1, cfg).unwrap();
    for x in [0.0, 0.5, 1.0] {
        small.insert(&[x], &[x]).unwrap();
    }
    assert_eq!(
        small.insert(&[0.7], &[1.0]),
        Err(DcsError::Full { max_units: 3 })
    );
    // Updating an existing unit still works when full.
    assert_eq!(small.insert(&[0.5], &[2.0]), Ok(Inserted::Updated(1)));
}

/// An online stream: the first two distinct samples become units, growth every
/// `insert_every` steps, never beyond the bound, and the Q-function-like use
/// (local linear maps, 20000 samples of the 2-D mapping) learns it.
#[test]
fn online_training_grows_and_learns() {
    let mut net = Dcs::new_online(1, 1, DcsConfig::default()).unwrap();
    assert_eq!(net.predict(&[0.0]), Err(DcsError::Empty));
    net.train_one(&[0.2], &[1.0]).unwrap();
    net.train_one(&[0.2], &[1.0]).unwrap();
    assert_eq!(net.len(), 1);
    net.train_one(&[0.8], &[0.0]).unwrap();
    assert_eq!((net.len(), net.edges().len()), (2, 1));

    let scaling = InputScaling::new(vec![-1.0, -1.0], vec![2.0, 2.0]).unwrap();
    let cfg = DcsConfig {
        output: OutputMode::LocalLinear,
        ..DcsConfig::default()
    };
    let mut net = Dcs::new_online_scaled(scaling, 2, cfg).unwrap();
    let (xs, ys) = data2(20_000, 9);
    let (tx, ty) = data2(1000, 4);
    for (k, (x, y)) in xs.iter().zip(&ys).enumerate() {
        net.train_one(x, y).unwrap();
        // Growth happens only at insertion times (after the first two units).
        if k >= 2 {
            assert!(net.len() <= 2 + (k - 1) / 100, "{k}: {}", net.len());
        }
    }
    assert_sound(&net);
    let test = rms(&net, &tx, &ty);
    println!(
        "online, local linear: {} units, held-out RMS {test:.4}",
        net.len()
    );
    assert!(test < 0.02, "{test} with {} units", net.len());
    assert!(net.len() < 200, "the 2 % target stops growth");
    assert!(net.recent_error().unwrap() < 0.02);
    assert!(
        (net.target_spread() - 0.79).abs() < 0.03,
        "{}",
        net.target_spread()
    );
    assert_eq!(net.steps(), 20_000);
}

/// dcs.md step 5 on a controlled network: the new unit sits between the unit of
/// largest resource and its neighbour, a quarter of the way when the neighbour
/// has no resource; the edge is split and the resources halved.
#[test]
fn insertion_splits_the_edge_of_largest_resource() {
    let cfg = DcsConfig {
        insert_every: 10,
        ..DcsConfig::default()
    };
    let mut net = Dcs::new_online(1, 1, cfg).unwrap();
    net.train_one(&[0.0], &[0.0]).unwrap();
    net.train_one(&[1.0], &[0.0]).unwrap();
    for _ in 0..9 {
        net.train_one(&[0.1], &[1.0]).unwrap();
    }
    assert_eq!(net.len(), 2);
    let tau_before = net.units()[0].resource;
    assert!(tau_before > 0.0 && net.units()[1].resource == 0.0);
    net.train_one(&[0.1], &[1.0]).unwrap();
    assert_eq!(net.len(), 3);
    let u = net.units();
    let (w0, w1, w2) = (u[0].centre[0], u[1].centre[0], u[2].centre[0]);
    assert!(
        (w2 - (w0 + 0.25 * (w1 - w0))).abs() < 1e-12,
        "{w0} {w1} {w2}"
    );
    let o = (u[0].output[0], u[1].output[0], u[2].output[0]);
    assert!((o.2 - (o.0 + 0.25 * (o.1 - o.0))).abs() < 1e-12, "{o:?}");
    let edges: Vec<(usize, usize)> = net.edges().iter().map(|e| (e.a, e.b)).collect();
    assert_eq!(edges, vec![(0, 2), (1, 2)]);
    assert!(u[0].resource < tau_before);
    assert!((u[2].resource - 0.75 * u[0].resource).abs() < 1e-12);
}

/// dcs.md step 2: an edge the winner does not refresh decays and is pruned,
/// unless it is the only path to a unit.
#[test]
fn hebbian_pruning_keeps_the_graph_connected() {
    let cfg = DcsConfig::default();
    let mut net = Dcs::new_online(1, 1, cfg).unwrap();
    // Remembered units do not move, so the geometry stays fixed.
    for x in [0.0, 1.0, 0.5] {
        net.insert(&[x], &[0.0]).unwrap();
    }
    let edges =
        |net: &Dcs| -> Vec<(usize, usize)> { net.edges().iter().map(|e| (e.a, e.b)).collect() };
    assert_eq!(edges(&net), vec![(0, 1), (0, 2), (1, 2)]);
    // Winner 0, second 2: the edge 0-1 decays by 0.92 per step and dies after
    // ln 0.02 / ln 0.92 ≈ 47 steps.
    for k in 0..60 {
        net.train_one(&[0.1], &[0.0]).unwrap();
        let has = edges(&net).contains(&(0, 1));
        assert_eq!(has, k < 46, "step {k}");
    }
    assert_eq!(edges(&net), vec![(0, 2), (1, 2)]);
    // Winner 2, second 0: the edge 2-1 decays but is the only path to unit 1.
    for _ in 0..200 {
        net.train_one(&[0.4], &[0.0]).unwrap();
    }
    let e = net.edges();
    assert_eq!(edges(&net), vec![(0, 2), (1, 2)]);
    assert_eq!(e[1].strength, cfg.edge_threshold);
    assert_sound(&net);
}

#[test]
fn prediction_support_and_out_of_range_inputs() {
    let (xs, ys) = data2(200, 5);
    let net = fit(&xs, &ys, &DcsConfig::default(), 2).unwrap();
    let inside = net.predict_with_support(&[0.1, -0.2]).unwrap();
    let total: f64 = inside.support.iter().map(|c| c.weight).sum();
    assert!((total - 1.0).abs() < 1e-12);
    assert_eq!(inside.support[0].unit, inside.winner);
    assert_eq!(
        inside.support.len(),
        1 + net.units()[inside.winner].links.len()
    );
    assert_eq!(inside.output, net.predict(&[0.1, -0.2]).unwrap());
    assert!(inside.distance_in_widths() < 2.0, "{inside:?}");
    let far = net.predict_with_support(&[30.0, -40.0]).unwrap();
    assert!(far.distance_in_widths() > 50.0 && far.winner_distance > 10.0);
    // No 0/0 far away: the output stays a convex combination of unit outputs.
    let far = net.predict(&[1e9, -1e9]).unwrap();
    assert!(far.iter().all(|v| v.is_finite()));
    let (lo, hi) = net.units().iter().fold((f64::MAX, f64::MIN), |(l, h), u| {
        (l.min(u.output[0]), h.max(u.output[0]))
    });
    assert!(far[0] >= lo - 1e-9 && far[0] <= hi + 1e-9);

    // The k nearest units instead of the graph neighbourhood.
    let cfg = DcsConfig {
        support: Support::Nearest { k: 5 },
        ..DcsConfig::default()
    };
    let net = fit(&xs, &ys, &cfg, 2).unwrap();
    let p = net.predict_with_support(&[0.1, -0.2]).unwrap();
    assert_eq!(p.support.len(), 5);
    let d = |i: usize| {
        sq(
            &net.units()[i].centre,
            &net.scaling().normalise(&[0.1, -0.2]),
        )
    };
    let mut order: Vec<usize> = (0..net.len()).collect();
    order.sort_by(|&a, &b| d(a).total_cmp(&d(b)));
    let mut got: Vec<usize> = p.support.iter().map(|c| c.unit).collect();
    got.sort_unstable();
    let mut want = order[..5].to_vec();
    want.sort_unstable();
    assert_eq!(got, want);

    let mut out = [0.0; 2];
    net.predict_into(&[0.1, -0.2], &mut out).unwrap();
    assert_eq!(out.to_vec(), p.output);
}

// ----- smoothing by leave-one-out ------------------------------------------------

#[test]
fn choose_smoothing_by_leave_one_out() {
    // Eight noisy demonstrations of a smooth 1-D mapping.
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let xs: Vec<[f64; 1]> = (0..8).map(|i| [f64::from(i) / 7.0]).collect();
    let ys: Vec<[f64; 1]> = xs
        .iter()
        .map(|x| [(3.0 * x[0]).sin() + rng.random_range(-0.05..0.05)])
        .collect();
    let candidates = Smoothing::grid(
        &[0.5, 1.5],
        &[Support::WinnerAndNeighbours, Support::Nearest { k: 4 }],
        &[3, 8],
        &[ErrorTarget::Relative(0.05)],
    );
    assert_eq!(candidates.len(), 8);
    let base = local_linear();
    let choice = choose_smoothing(&xs, &ys, &base, &candidates, 1).unwrap();
    assert_eq!(choice.scores.len(), 8);
    let best = choice
        .scores
        .iter()
        .map(|s| s.loo_rms)
        .fold(f64::INFINITY, f64::min);
    let chosen = choice
        .scores
        .iter()
        .find(|s| s.smoothing == choice.chosen)
        .unwrap();
    assert_eq!(chosen.loo_rms, best);
    assert_eq!(choice.config, choice.chosen.apply(&base));
    assert_eq!(Smoothing::of(&choice.config), choice.chosen);
    // The scores are honest leave-one-out errors: recompute one.
    let s = choice.scores[3];
    let cfg = s.smoothing.apply(&base);
    let mut sse = 0.0;
    for left in 0..8 {
        let (tx, ty): (Vec<_>, Vec<_>) = xs
            .iter()
            .zip(&ys)
            .enumerate()
            .filter(|(i, _)| *i != left)
            .map(|(_, (x, y))| (*x, *y))
            .unzip();
        let net = fit(&tx, &ty, &cfg, 1).unwrap();
        sse += sq(&net.predict(&xs[left]).unwrap(), &ys[left]);
    }
    assert!(((sse / 8.0).sqrt() - s.loo_rms).abs() < 1e-12);
    // Deterministic.
    assert_eq!(
        choose_smoothing(&xs, &ys, &base, &candidates, 1).unwrap(),
        choice
    );

    assert_eq!(
        choose_smoothing(&xs, &ys, &base, &[], 1),
        Err(DcsError::NoCandidates)
    );
    let bad = Smoothing {
        width_factor: -1.0,
        ..candidates[0]
    };
    assert!(matches!(
        choose_smoothing(&xs, &ys, &base, &[bad], 1),
        Err(DcsError::OutOfRange {
            field: "width_factor",
            ..
        })
    ));
    assert!(matches!(
        choose_smoothing(&xs[..1], &ys[..1], &base, &candidates, 1),
        Err(DcsError::TooFewSamples {
            need: 2,
            got: 1,
            ..
        })
    ));
}

// ----- errors -------------------------------------------------------------------

#[test]
fn bad_configs_name_the_field_and_value() {
    let d = DcsConfig::default();
    assert_eq!(d.validate(), Ok(()));
    let cases: Vec<(DcsConfig, &str)> = vec![
        (
            DcsConfig {
                eps_winner: 0.0,
                ..d
            },
            "eps_winner = 0 is outside (0, 1]",
        ),
        (
            DcsConfig {
                eps_neighbour: 0.1,
                ..d
            },
            "eps_neighbour = 0.1 is outside [0, eps_winner]",
        ),
        (
            DcsConfig {
                edge_decay: f64::NAN,
                ..d
            },
            "edge_decay is not finite (NaN)",
        ),
        (
            DcsConfig {
                edge_threshold: 1.0,
                ..d
            },
            "edge_threshold = 1 is outside (0, 1)",
        ),
        (
            DcsConfig {
                resource_decay: 1.0,
                ..d
            },
            "resource_decay = 1",
        ),
        (
            DcsConfig {
                resource_split: 0.0,
                ..d
            },
            "resource_split = 0",
        ),
        (
            DcsConfig {
                insert_fraction_min: 0.6,
                ..d
            },
            "insert_fraction_min = 0.6",
        ),
        (
            DcsConfig {
                learning_rate: 2.0,
                ..d
            },
            "learning_rate = 2",
        ),
        (
            DcsConfig {
                jacobian_rate: -0.1,
                ..d
            },
            "jacobian_rate = -0.1",
        ),
        (
            DcsConfig {
                width_factor: 0.0,
                ..d
            },
            "width_factor = 0",
        ),
        (
            DcsConfig {
                min_width: f64::INFINITY,
                ..d
            },
            "min_width is not finite (inf)",
        ),
        (
            DcsConfig {
                output_ridge: -1.0,
                ..d
            },
            "output_ridge = -1",
        ),
        (
            DcsConfig {
                jacobian_ridge: 2.0,
                ..d
            },
            "jacobian_ridge = 2",
        ),
        (
            DcsConfig {
                recall_ridge: 1.5,
                ..d
            },
            "recall_ridge = 1.5",
        ),
        (
            DcsConfig {
                merge_distance: -1.0,
                ..d
            },
            "merge_distance = -1",
        ),
        (
            DcsConfig {
                target_error: ErrorTarget::Relative(-0.1),
                ..d
            },
            "target_error = -0.1",
        ),
        (
            DcsConfig { max_units: 1, ..d },
            "max_units = 1 is outside [2, 10000]",
        ),
        (
            DcsConfig {
                max_units: 10_001,
                ..d
            },
            "max_units = 10001",
        ),
        (
            DcsConfig {
                insert_every: 0,
                ..d
            },
            "insert_every = 0",
        ),
        (DcsConfig { max_epochs: 0, ..d }, "max_epochs = 0"),
        (
            DcsConfig {
                settle_epochs: 100_001,
                ..d
            },
            "settle_epochs = 100001",
        ),
        (
            DcsConfig {
                support: Support::Nearest { k: 0 },
                ..d
            },
            "support.k = 0 is outside [1, 32]",
        ),
        (
            DcsConfig {
                support: Support::Nearest { k: 33 },
                ..d
            },
            "support.k = 33",
        ),
    ];
    for (cfg, msg) in cases {
        let err = cfg.validate().unwrap_err().to_string();
        assert!(err.contains(msg), "{err:?} lacks {msg:?}");
        let (xs, ys) = sin_data(10, 1);
        assert!(fit(&xs, &ys, &cfg, 0).is_err());
        assert!(Dcs::new_online(1, 1, cfg).is_err());
    }
    // Configuration files: unknown fields are refused, missing ones default.
    let cfg: DcsConfig =
        serde_json::from_str(r#"{"max_units": 12, "support": {"nearest": {"k": 3}}}"#).unwrap();
    assert_eq!(
        (cfg.max_units, cfg.support),
        (12, Support::Nearest { k: 3 })
    );
    assert!(serde_json::from_str::<DcsConfig>(r#"{"max_unit": 12}"#).is_err());
}

#[test]
fn bad_data_and_dimension_mismatches() {
    let d = DcsConfig::default();
    assert_eq!(
        Dcs::new_online(0, 1, d).unwrap_err(),
        DcsError::ZeroDimension { what: "input" }
    );
    assert_eq!(
        Dcs::new_online(1, 0, d).unwrap_err(),
        DcsError::ZeroDimension { what: "output" }
    );
    let mut net = Dcs::new_online(2, 1, d).unwrap();
    let e = net.train_one(&[0.0], &[1.0]).unwrap_err();
    assert_eq!(e.to_string(), "input has 1 dimensions, expected 2");
    let e = net.train_one(&[0.0, 1.0], &[1.0, 2.0]).unwrap_err();
    assert_eq!(e.to_string(), "output has 2 dimensions, expected 1");
    let e = net.insert(&[0.0, f64::NAN], &[1.0]).unwrap_err();
    assert_eq!(e.to_string(), "input[1] is not finite (NaN)");
    net.insert(&[0.0, 0.0], &[1.0]).unwrap();
    assert!(net.predict(&[1.0, 2.0, 3.0]).is_err());
    let mut out = [0.0; 2];
    assert!(matches!(
        net.predict_into(&[1.0, 2.0], &mut out),
        Err(DcsError::DimensionMismatch {
            expected: 1,
            got: 2,
            ..
        })
    ));
    assert_eq!(net.steps(), 0, "refused samples take no step");

    let xs = vec![vec![0.0, 1.0], vec![1.0]];
    let ys = vec![vec![0.0], vec![1.0]];
    assert_eq!(
        fit(&xs, &ys, &d, 0).unwrap_err().to_string(),
        "input 1 has 1 dimensions, expected 2"
    );
    let ys3 = vec![vec![0.0], vec![1.0], vec![2.0]];
    assert_eq!(
        fit(&xs, &ys3, &d, 0).unwrap_err(),
        DcsError::LengthMismatch {
            inputs: 2,
            outputs: 3
        }
    );
    let empty: Vec<Vec<f64>> = Vec::new();
    assert!(matches!(
        fit(&empty, &empty, &d, 0),
        Err(DcsError::TooFewSamples {
            need: 1,
            got: 0,
            ..
        })
    ));
    let xs = vec![vec![0.0], vec![1.0]];
    let ys = vec![vec![0.0], vec![f64::INFINITY]];
    assert_eq!(
        fit(&xs, &ys, &d, 0).unwrap_err().to_string(),
        "output 1[0] is not finite (inf)"
    );
    assert_eq!(
        InputScaling::new(vec![0.0], vec![0.0])
            .unwrap_err()
            .to_string(),
        "input scaling: scale[0] = 0 (offsets must be finite, scales finite and > 0)"
    );
    assert!(InputScaling::new(vec![0.0, 1.0], vec![1.0]).is_err());

    // One sample: a single unit that answers with it everywhere.
    let net = fit(&[[0.5]], &[[2.0]], &d, 0).unwrap();
    assert_eq!((net.len(), net.predict(&[9.0]).unwrap()), (1, vec![2.0]));
}

// ----- invariants under random streams (seeded) -----------------------------------

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 256,
        rng_seed: RngSeed::Fixed(0x0dc5),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    /// Random online streams — clustered, with duplicates, mixed with explicit
    /// insertions — under random configurations keep every invariant, and
    /// predictions are finite with support weights summing to 1.
    #[test]
    fn random_streams_keep_the_invariants(
        seed in any::<u64>(),
        input_dim in 1usize..4,
        output_dim in 1usize..3,
        max_units in 2usize..25,
        insert_every in 1usize..30,
        nearest in 0usize..6,
        local in any::<bool>(),
        steps in 1usize..400,
        insert_one_in in 0usize..20,
        clusters in 1usize..4,
    ) {
        let cfg = DcsConfig {
            max_units,
            insert_every,
            support: if nearest == 0 { Support::WinnerAndNeighbours } else { Support::Nearest { k: nearest } },
            output: if local { OutputMode::LocalLinear } else { OutputMode::Constant },
            target_error: ErrorTarget::Absolute(0.0),
            ..DcsConfig::default()
        };
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let centres: Vec<Vec<f64>> = (0..clusters)
            .map(|_| (0..input_dim).map(|_| rng.random_range(-3.0..3.0)).collect())
            .collect();
        let mut net = Dcs::new_online(input_dim, output_dim, cfg).unwrap();
        for _ in 0..steps {
            let c = &centres[rng.random_range(0..clusters)];
            let x: Vec<f64> = c
                .iter()
                .map(|v| if rng.random_bool(0.1) { *v } else { v + rng.random_range(-0.3..0.3) })
                .collect();
            let y: Vec<f64> = (0..output_dim).map(|_| rng.random_range(-5.0..5.0)).collect();
            if insert_one_in > 0 && rng.random_range(0..insert_one_in) == 0 {
                match net.insert(&x, &y) {
                    Ok(_) | Err(DcsError::Full { .. }) => {}
                    Err(e) => prop_assert!(false, "{e}"),
                }
            } else {
                net.train_one(&x, &y).unwrap();
            }
        }
        prop_assert!(net.len() <= max_units);
        prop_assert!(net.validate().is_ok(), "{:?}", net.validate());
        prop_assert!(net.is_connected());
        for (i, u) in net.units().iter().enumerate() {
            prop_assert!(net.len() < 2 || !u.links.is_empty(), "unit {i} alone");
            prop_assert!(u.width > 0.0 && u.resource >= 0.0);
        }
        for e in net.edges() {
            prop_assert!(e.strength > 0.0 && e.strength <= 1.0);
        }
        for _ in 0..10 {
            let x: Vec<f64> = (0..input_dim).map(|_| rng.random_range(-6.0..6.0)).collect();
            let p = net.predict_with_support(&x).unwrap();
            prop_assert!(p.output.iter().all(|v| v.is_finite()));
            let total: f64 = p.support.iter().map(|c| c.weight).sum();
            prop_assert!((total - 1.0).abs() < 1e-9);
        }
        let json = serde_json::to_string(&net).unwrap();
        let back: Dcs = serde_json::from_str(&json).unwrap();
        prop_assert_eq!(back, net);
    }
}

/// Prints the measurements quoted in the docs (`cargo test -p mimic-human
/// --lib dcs::tests::measurements -- --ignored --nocapture`): held-out RMS and
/// units over five data sets and seeds.
#[test]
#[ignore]
fn measurements() {
    let cases: Vec<(&str, DcsConfig)> = vec![
        ("constant (default)", DcsConfig::default()),
        (
            "constant, max_units 60",
            DcsConfig {
                max_units: 60,
                ..DcsConfig::default()
            },
        ),
        (
            "constant, 32 nearest, width_factor 1.5, output_ridge 1e-2",
            DcsConfig {
                support: Support::Nearest { k: 32 },
                width_factor: 1.5,
                output_ridge: 1e-2,
                ..DcsConfig::default()
            },
        ),
        ("local linear", local_linear()),
        (
            "local linear, width_factor 1.5",
            DcsConfig {
                width_factor: 1.5,
                ..local_linear()
            },
        ),
    ];
    for (name, cfg) in cases {
        for dim in [1, 2] {
            let (mut errs, mut units, mut nns, mut ms) = (vec![], vec![], vec![], vec![]);
            for seed in 0..5u64 {
                let t = std::time::Instant::now();
                let (net, test, nn) = if dim == 1 {
                    let (xs, ys) = sin_data(100, 10 + seed);
                    let (tx, ty) = sin_data(500, 20 + seed);
                    let net = fit(&xs, &ys, &cfg, seed).unwrap();
                    let test = rms(&net, &tx, &ty);
                    (net, test, nearest_neighbour_rms(&xs, &ys, &tx, &ty))
                } else {
                    let (xs, ys) = data2(350, 10 + seed);
                    let (tx, ty) = data2(1000, 20 + seed);
                    let net = fit(&xs, &ys, &cfg, seed).unwrap();
                    let test = rms(&net, &tx, &ty);
                    (net, test, nearest_neighbour_rms(&xs, &ys, &tx, &ty))
                };
                ms.push(t.elapsed().as_secs_f64() * 1e3);
                errs.push(test);
                units.push(net.len());
                nns.push(nn);
            }
            let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
            println!(
                "{name}, {dim}-D: test RMS mean {:.4} max {:.4}, units {:?}, nearest sample {:.4}, fit+test {:.0} ms",
                mean(&errs),
                errs.iter().cloned().fold(0.0, f64::max),
                units,
                mean(&nns),
                mean(&ms)
            );
        }
    }
}

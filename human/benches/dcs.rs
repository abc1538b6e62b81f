//! Cost of the Dynamic Cell Structure: batch fits of the paper's sizes (2-D
//! constraints → 20 PCA-like coefficients, 100 and 350 samples; §2.5 used 100
//! and 280 + 70), one prediction, one online step and one remembered insertion.
//! Run with `cargo bench -p mimic-human --bench dcs`; the results are written
//! down in the docs of the `dcs` module, never asserted in a test.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use mimic_human::dcs::{Dcs, DcsConfig, OutputMode, fit};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::hint::black_box;

const OUTPUTS: usize = 20;

/// A smooth map from a 2-D constraint to 20 coefficients whose amplitudes
/// decay like PCA variances (0.8^k).
fn coefficients(x: &[f64; 2]) -> Vec<f64> {
    (0..OUTPUTS)
        .map(|k| {
            let k = k as f64;
            0.8f64.powf(k)
                * ((1.0 + 0.1 * k) * x[0] + 0.5 * x[1] + k).sin()
                * (0.5 * x[1] + 0.2 * k).cos()
        })
        .collect()
}

fn data(n: usize, seed: u64) -> (Vec<[f64; 2]>, Vec<Vec<f64>>) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let xs: Vec<[f64; 2]> = (0..n)
        .map(|_| [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)])
        .collect();
    let ys = xs.iter().map(coefficients).collect();
    (xs, ys)
}

fn configs() -> [(&'static str, DcsConfig); 2] {
    [
        ("constant", DcsConfig::default()),
        (
            "local_linear",
            DcsConfig {
                output: OutputMode::LocalLinear,
                ..DcsConfig::default()
            },
        ),
    ]
}

fn fits(c: &mut Criterion) {
    let mut group = c.benchmark_group("dcs_fit");
    group.sample_size(10);
    for n in [100, 350] {
        let (xs, ys) = data(n, 1);
        for (name, cfg) in configs() {
            let net = fit(&xs, &ys, &cfg, 7).unwrap();
            let r = net.fit_report().unwrap();
            eprintln!(
                "fit {name} n={n}: {} units, {} epochs, train RMS {:.4} (target {:.4}, {:?})",
                r.units, r.epochs, r.train_rms, r.target_rms, r.stop
            );
            group.bench_function(format!("{name}_{n}"), |b| {
                b.iter(|| fit(black_box(&xs), black_box(&ys), &cfg, 7).unwrap())
            });
        }
    }
    group.finish();
}

fn predict(c: &mut Criterion) {
    let (xs, ys) = data(350, 1);
    let (qs, _) = data(64, 2);
    for (name, cfg) in configs() {
        let net = fit(&xs, &ys, &cfg, 7).unwrap();
        let mut out = vec![0.0; OUTPUTS];
        let mut k = 0;
        c.bench_function(&format!("dcs_predict_{name}_{}_units", net.len()), |b| {
            b.iter(|| {
                k = (k + 1) % qs.len();
                net.predict_into(black_box(&qs[k]), &mut out).unwrap();
            })
        });
    }
    // The Q-function's size: 200 units on a 25-D input (constraint, state,
    // action), one output.
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let mut q = Dcs::new_online(25, 1, DcsConfig::default()).unwrap();
    let mut samples = Vec::new();
    while q.len() < 200 {
        let x: Vec<f64> = (0..25).map(|_| rng.random_range(0.0..1.0)).collect();
        let y = [x.iter().sum::<f64>().sin()];
        q.train_one(&x, &y).unwrap();
        samples.push((x, y));
    }
    let mut out = [0.0];
    let mut k = 0;
    c.bench_function("dcs_predict_q_25d_200_units", |b| {
        b.iter(|| {
            k = (k + 1) % samples.len();
            q.predict_into(black_box(&samples[k].0), &mut out).unwrap();
        })
    });
    c.bench_function("dcs_train_one_q_25d_200_units", |b| {
        b.iter_batched_ref(
            || q.clone(),
            |net| {
                k = (k + 1) % samples.len();
                net.train_one(&samples[k].0, &samples[k].1).unwrap();
            },
            BatchSize::LargeInput,
        )
    });
    // The robot's memory: a 20th remembered solution added to 19.
    let (mx, my) = data(20, 4);
    let mut memory = Dcs::new_online(
        2,
        OUTPUTS,
        DcsConfig {
            output: OutputMode::LocalLinear,
            ..DcsConfig::default()
        },
    )
    .unwrap();
    for (x, y) in mx.iter().zip(&my).take(19) {
        memory.insert(x, y).unwrap();
    }
    c.bench_function("dcs_insert_local_linear_20th", |b| {
        b.iter_batched_ref(
            || memory.clone(),
            |net| net.insert(&mx[19], &my[19]).unwrap(),
            BatchSize::SmallInput,
        )
    });
}

criterion_group!(benches, fits, predict);
criterion_main!(benches);

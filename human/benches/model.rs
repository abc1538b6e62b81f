//! The human model: fit time for 6, 100 and 350 demos (synthetic free
//! reaches, 50 samples) with the search selection (the DCS settings by
//! coefficient error) and the guarded one (the default: held-out generated
//! movements, nested leave-one-out at 6 demos) side by side, and the time to
//! generate one trajectory by each. `cargo bench -p mimic-human --bench model`.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::collections::BTreeMap;
use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use mimic_human::demos::DemoSet;
use mimic_human::model::{FitOptions, GenerateRequest, HumanModel, Selection};
use mimic_human::synth::{self, MovementClass, SynthOptions};

fn set(count: usize) -> synth::SynthSet {
    synth::generate(&SynthOptions {
        class: MovementClass::Free,
        count,
        seed: 1,
        ..SynthOptions::default()
    })
    .unwrap()
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("human_model");
    g.sample_size(10);
    let with = |selection| FitOptions {
        selection,
        ..FitOptions::default()
    };
    for n in [6, 100, 350] {
        let s = DemoSet::Chains(set(n).demos);
        for (name, sel) in [
            ("search", Selection::Search),
            ("guarded", Selection::Guarded),
        ] {
            g.bench_function(format!("fit_{n}_{name}"), |b| {
                b.iter(|| HumanModel::fit(black_box(&s), None, &with(sel), 1).unwrap())
            });
        }
    }
    let s = set(100);
    let fit =
        |sel| HumanModel::fit(&DemoSet::Chains(s.demos.clone()), None, &with(sel), 1).unwrap();
    let (m, search) = (fit(Selection::Guarded), fit(Selection::Search));
    let d = &s.truth[5];
    let req = GenerateRequest {
        start: d.frames[0].clone(),
        end: d.frames[d.len() - 1].clone(),
        constraints: BTreeMap::new(),
        samples: None,
    };
    g.sample_size(50);
    g.bench_function("generate_one_guarded", |b| {
        b.iter(|| m.generate(black_box(&req)).unwrap())
    });
    g.bench_function("generate_one_search", |b| {
        b.iter(|| search.generate(black_box(&req)).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);

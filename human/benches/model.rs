//! The human model: fit time for 100 and 350 demos (synthetic free reaches,
//! 50 samples, the default training-only DCS search) and the time to generate
//! one trajectory. `cargo bench -p mimic-human --bench model`.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use std::collections::BTreeMap;
use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use mimic_human::demos::DemoSet;
use mimic_human::model::{FitOptions, GenerateRequest, HumanModel};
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
    for n in [100, 350] {
        let s = DemoSet::Chains(set(n).demos);
        g.bench_function(format!("fit_{n}"), |b| {
            b.iter(|| HumanModel::fit(black_box(&s), None, &FitOptions::default(), 1).unwrap())
        });
    }
    let s = set(100);
    let m = HumanModel::fit(
        &DemoSet::Chains(s.demos.clone()),
        None,
        &FitOptions::default(),
        1,
    )
    .unwrap();
    let d = &s.truth[5];
    let req = GenerateRequest {
        start: d.frames[0].clone(),
        end: d.frames[d.len() - 1].clone(),
        constraints: BTreeMap::new(),
        samples: None,
    };
    g.sample_size(50);
    g.bench_function("generate_one", |b| {
        b.iter(|| m.generate(black_box(&req)).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);

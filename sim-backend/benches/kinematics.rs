//! Cost of the per-cycle calls: FK, all IK branches, nearest IK, one servo step.
//! Run with `cargo bench -p mimic-sim`; the results are written down in the docs of
//! the `kinematics` module, never asserted in a test.

use criterion::{Criterion, criterion_group, criterion_main};
use mimic_sim::{IkSolutions, SimArm, SimConfig};
use std::hint::black_box;

fn kinematics(c: &mut Criterion) {
    let config = SimConfig::default();
    let arm = SimArm::new(config);
    let kin = *arm.kinematics();
    let limits = *arm.limits();
    let q = config.initial_joints;
    let pose = arm.plane().pose(0.72, -0.13);
    let mut solutions = IkSolutions::new();

    c.bench_function("forward", |b| b.iter(|| kin.forward(black_box(&q))));
    c.bench_function("inverse_all", |b| {
        b.iter(|| kin.inverse_all(black_box(&pose), &mut solutions))
    });
    c.bench_function("inverse_nearest", |b| {
        b.iter(|| kin.inverse_nearest(black_box(&pose), black_box(&q), &limits))
    });
    let mut arm = SimArm::new(config);
    c.bench_function("sim_arm_step", |b| {
        b.iter(|| arm.step(black_box(&q), black_box(0.001)))
    });
}

criterion_group!(benches, kinematics);
criterion_main!(benches);

//! Proves with a counting global allocator that the per-cycle calls of the
//! simulator never touch the heap: `forward`, `inverse_all`, `inverse_nearest`,
//! `SimArm::step` (also while faulted and on bad input) and the readers; and the
//! camera's per-frame calls: `Renderer::render` (also across cache rebuilds) and
//! the fast mode's `Camera::observe_marker`.

use mimic_sim::{
    CameraConfig, EePlane, IkSolutions, Joints, Kinematics, Pose, Renderer, Scene, SimArm,
    SimConfig,
};
use mimic_test_support::count_allocations;

fn allocations_during(f: impl FnOnce()) -> u64 {
    count_allocations(f).1
}

#[test]
fn per_cycle_calls_do_not_allocate() {
    let mut arm = SimArm::new(SimConfig::default());
    let kin: Kinematics = *arm.kinematics();
    let limits = *arm.limits();
    let plane = *arm.plane();
    let start = arm.measured();
    let mut solutions = IkSolutions::new();
    let mut nan_setpoint: Joints = start;
    nan_setpoint[3] = f64::NAN;
    let bad_pose = Pose::new([[f64::NAN; 3]; 3], [f64::INFINITY; 3]);

    let n = allocations_during(|| {
        let mut acc = 0.0;
        for k in 0..5_000 {
            let t = k as f64 * 0.001;
            let pose = plane.pose(0.6 + 0.1 * t.sin(), 0.2 * t.cos());
            acc += kin.inverse_all(&pose, &mut solutions) as f64;
            let q = kin
                .inverse_nearest(&pose, &arm.measured(), &limits)
                .unwrap_or(start);
            acc += kin.forward(&q).translation[0];
            arm.step(&q, 0.001);
            acc += arm.ee_position()[2] + arm.measured_velocity()[0];
            acc += kin
                .inverse_nearest(&bad_pose, &q, &limits)
                .map_or(1.0, |v| v[0]);
        }
        // Faults and bad input on the step path.
        arm.step(&nan_setpoint, 0.001);
        arm.step(&start, 0.001);
        arm.inject_fault();
        arm.clear_fault();
        arm.reset_to(&start);
        arm.step(&start, f64::NAN);
        std::hint::black_box(acc);
    });
    assert_eq!(n, 0, "{n} heap allocations in the per-cycle calls");
    // The counter itself works.
    assert!(allocations_during(|| drop(std::hint::black_box(vec![1u8; 16]))) > 0);
}

#[test]
fn per_frame_calls_do_not_allocate() {
    let mut r = Renderer::new(&CameraConfig::default()).unwrap();
    let mut scene = Scene::default();
    let mut out = vec![0u8; r.frame_len()];
    let cam = *r.camera();
    let z = EePlane::default().z() + scene.marker().offset;
    let n = allocations_during(|| {
        let mut acc = 0.0;
        for k in 0..20u64 {
            let x = 0.45 + 0.35 * (k as f64 / 20.0);
            let centre = [x, 0.3 * (k as f64).sin(), z];
            if k % 5 == 0 {
                let id = scene.add(x, -0.3, 0.03, 0.1).unwrap();
                if k % 10 == 0 {
                    scene.remove(id).unwrap();
                }
            }
            r.render(&scene, centre, k, &mut out).unwrap();
            acc += cam.observe_marker(&scene, centre, k).u;
        }
        let _ = r.render(&scene, [0.6, 0.0, z], 0, &mut out[1..]);
        std::hint::black_box(acc);
    });
    assert_eq!(n, 0, "{n} heap allocations per frame");
    assert!(r.cache_rebuilds() > 2);
    assert!(allocations_during(|| drop(std::hint::black_box(vec![1u8; 16]))) > 0);
}

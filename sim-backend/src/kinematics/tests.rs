//! Tests of the closed-form kinematics against the DH table, hand-derived poses and
//! seeded random round trips.

use super::*;
use crate::pose::{rot_x, rot_z};
use proptest::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const G: Rx90Geometry = Rx90Geometry::RX90;

/// Modified DH table: (α(i−1), a(i−1), d(i)) per joint, straight from notes/rx90.md.
fn dh_table() -> [(f64, f64, f64); 6] {
    [
        (0.0, 0.0, G.d1),
        (-FRAC_PI_2, 0.0, 0.0),
        (0.0, G.a3, 0.0),
        (-FRAC_PI_2, 0.0, G.d4),
        (FRAC_PI_2, 0.0, 0.0),
        (-FRAC_PI_2, 0.0, G.d6),
    ]
}

/// Reference FK: the literal product of the six modified-DH link transforms
/// `Rx(α) · Tx(a) · Rz(θ) · Tz(d)`.
fn dh_chain_forward(q: &Joints) -> Pose {
    let mut rot = crate::pose::IDENTITY3;
    let mut pos = [0.0; 3];
    for (i, (alpha, a, d)) in dh_table().into_iter().enumerate() {
        let theta = q[i] + DH_THETA_OFFSETS[i];
        // p += R · Rx(α) · (a, 0, 0) then R = R · Rx(α) · Rz(θ), then p += R · (0, 0, d)
        let rx = rot_x(alpha);
        let step = mul3(&rot, &rx);
        for k in 0..3 {
            pos[k] += step[k][0] * a;
        }
        rot = mul3(&step, &rot_z(theta));
        for k in 0..3 {
            pos[k] += rot[k][2] * d;
        }
    }
    Pose::new(rot, pos)
}

/// Rotation about base y by `angle`.
fn rot_y(angle: f64) -> Mat3 {
    let (s, c) = angle.sin_cos();
    [[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]]
}

fn assert_pose_eq(a: &Pose, b: &Pose, tol: f64) {
    assert!(a.position_error(b) <= tol, "position {a:?} vs {b:?}");
    assert!(a.rotation_error(b) <= tol, "rotation {a:?} vs {b:?}");
}

fn angle_diff(a: f64, b: f64) -> f64 {
    wrap(a - b).abs()
}

fn same_modulo_turns(a: &Joints, b: &Joints, tol: f64) -> bool {
    (0..NUM_JOINTS).all(|i| angle_diff(a[i], b[i]) <= tol)
}

/// Random joints inside the default limits, away from the three singularities
/// (wrist centre on the J1 axis, arm stretched or folded, J5 = 0).
fn random_generic_joints(rng: &mut ChaCha8Rng, kin: &Kinematics) -> Joints {
    let l = JointLimits::default();
    loop {
        let mut q = [0.0; NUM_JOINTS];
        for i in 0..NUM_JOINTS {
            q[i] = rng.random_range(l.min[i]..=l.max[i]);
        }
        let w = kin.wrist_center(&q);
        if q[4].sin().abs() > 0.05 && q[2].sin().abs() > 0.05 && w[0].hypot(w[1]) > 0.05 {
            return q;
        }
    }
}

// Hand-derived poses. With J1 = J4 = 0 the axes of J2, J3 and J5 are all parallel
// to base +y (from the table: z2 = Rx(−90°)·ẑ = +y, and frames 3 and 5 keep it), and
// at q = 0 every link points straight up, so the flange frame is the base frame
// lifted by d1 + a3 + d4 + d6 = 1.405 m. Turning J2, J3 or J5 by θ then rotates
// everything beyond that joint by Ry(θ) about the joint's centre (0, 0, 0.420),
// (0, 0, 0.870) or (0, 0, 1.320); J1, J4 and J6 at q = 0 turn about base z.

#[test]
fn zero_pose_is_straight_up_with_identity_orientation() {
    let k = Kinematics::default();
    let p = k.forward(&[0.0; 6]);
    assert_pose_eq(
        &p,
        &Pose::new(crate::pose::IDENTITY3, [0.0, 0.0, 1.405]),
        1e-15,
    );
    assert_pose_eq(&dh_chain_forward(&[0.0; 6]), &p, 1e-15);
}

#[test]
fn hand_derived_poses() {
    let k = Kinematics::default();
    let h = FRAC_PI_2;
    let cases: [(Joints, Mat3, [f64; 3]); 7] = [
        // Whole arm horizontal along +x: 0.450 + 0.450 + 0.085 from the shoulder.
        ([0.0, h, 0.0, 0.0, 0.0, 0.0], rot_y(h), [0.985, 0.0, 0.420]),
        // Base turned a quarter turn: still vertical, flange frame turned about z.
        ([h, 0.0, 0.0, 0.0, 0.0, 0.0], rot_z(h), [0.0, 0.0, 1.405]),
        // Forearm horizontal from the elbow at 0.870 m.
        ([0.0, 0.0, h, 0.0, 0.0, 0.0], rot_y(h), [0.535, 0.0, 0.870]),
        // Only the wrist bent: flange 0.085 ahead of the wrist centre at 1.320 m.
        ([0.0, 0.0, 0.0, 0.0, h, 0.0], rot_y(h), [0.085, 0.0, 1.320]),
        // J4 and J6 both turn about the vertical at q = 0.
        (
            [0.0, 0.0, 0.0, 0.3, 0.0, 0.4],
            rot_z(0.7),
            [0.0, 0.0, 1.405],
        ),
        // Upper arm forward, forearm down: the tool points at the floor.
        ([0.0, h, h, 0.0, 0.0, 0.0], rot_y(PI), [0.450, 0.0, -0.115]),
        // J2 = 90° lays the upper arm forward, J3 = −90° stands the forearm back up
        // on the elbow at (0.450, 0, 0.420), J5 = 90° bends the flange forward.
        (
            [0.0, h, -h, 0.0, h, 0.0],
            rot_y(h),
            [0.450 + 0.085, 0.0, 0.420 + 0.450],
        ),
    ];
    for (q, rotation, translation) in cases {
        let expected = Pose::new(rotation, translation);
        assert_pose_eq(&k.forward(&q), &expected, 1e-12);
        assert_pose_eq(&dh_chain_forward(&q), &expected, 1e-12);
    }
}

#[test]
fn closed_form_matches_the_dh_chain_on_random_joints() {
    let k = Kinematics::default();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for _ in 0..2_000 {
        let mut q = [0.0; 6];
        for v in &mut q {
            *v = rng.random_range(-7.0..7.0);
        }
        assert_pose_eq(&k.forward(&q), &dh_chain_forward(&q), 1e-13);
        let w = k.wrist_center(&q);
        let p = k.forward(&q);
        let z = p.z_axis();
        for i in 0..3 {
            assert!((p.translation[i] - G.d6 * z[i] - w[i]).abs() < 1e-14);
        }
    }
}

#[test]
fn round_trip_on_ten_thousand_random_poses() {
    let k = Kinematics::default();
    let mut rng = ChaCha8Rng::seed_from_u64(0x5eed_0001);
    let mut sols = IkSolutions::new();
    let (mut worst_pos, mut worst_rot) = (0.0_f64, 0.0_f64);
    for _ in 0..10_000 {
        let q = random_generic_joints(&mut rng, &k);
        let pose = k.forward(&q);
        let n = k.inverse_all(&pose, &mut sols);
        assert_eq!(n, 8, "generic pose must have 8 solutions: {q:?}");
        for s in &sols {
            let p = k.forward(s);
            worst_pos = worst_pos.max(p.position_error(&pose));
            worst_rot = worst_rot.max(p.rotation_error(&pose));
        }
        assert!(
            sols.iter().any(|s| same_modulo_turns(s, &q, 1e-7)),
            "original {q:?} not among {sols:?}"
        );
    }
    println!("round trip: worst position error {worst_pos:e} m, rotation {worst_rot:e} rad");
    assert!(worst_pos <= 1e-9, "worst position error {worst_pos}");
    assert!(worst_rot <= 1e-9, "worst rotation error {worst_rot}");
}

#[test]
fn generic_poses_have_eight_distinct_branches() {
    let k = Kinematics::default();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut sols = IkSolutions::new();
    for _ in 0..500 {
        let q = random_generic_joints(&mut rng, &k);
        assert_eq!(k.inverse_all(&k.forward(&q), &mut sols), 8);
        for i in 0..8 {
            for j in (i + 1)..8 {
                assert!(!same_modulo_turns(
                    &sols.as_slice()[i],
                    &sols.as_slice()[j],
                    1e-6
                ));
            }
        }
    }
}

#[test]
fn branch_bits_mean_what_they_say() {
    let k = Kinematics::default();
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    let mut sols = IkSolutions::new();
    for _ in 0..500 {
        let q = random_generic_joints(&mut rng, &k);
        let pose = k.forward(&q);
        k.inverse_all(&pose, &mut sols);
        let w = k.wrist_center(&q);
        for (i, s) in sols.iter().enumerate() {
            let b = IkBranch::from_index(i);
            // Shoulder: J1 points at the wrist centre, or away from it.
            let facing = s[0].cos() * w[0] + s[0].sin() * w[1];
            assert_eq!(facing < 0.0, b.shoulder_back, "{i} {s:?}");
            // Elbow: above or below the line from shoulder to wrist centre, measured
            // in the arm's plane (normal n = J2 axis).
            let elbow = [
                s[0].cos() * G.a3 * s[1].sin(),
                s[0].sin() * G.a3 * s[1].sin(),
                G.a3 * s[1].cos(),
            ];
            let to_wrist = [w[0], w[1], w[2] - G.d1];
            let n = [-s[0].sin(), s[0].cos(), 0.0];
            let cross = [
                to_wrist[1] * elbow[2] - to_wrist[2] * elbow[1],
                to_wrist[2] * elbow[0] - to_wrist[0] * elbow[2],
                to_wrist[0] * elbow[1] - to_wrist[1] * elbow[0],
            ];
            let side = cross[0] * n[0] + cross[1] * n[1] + cross[2] * n[2];
            let up = if b.shoulder_back {
                side > 0.0
            } else {
                side < 0.0
            };
            assert_eq!(up, !b.elbow_down, "{i} {s:?}");
            assert_eq!(s[4] < 0.0, b.wrist_flipped, "{i} {s:?}");
        }
    }
}

#[test]
fn nearest_picks_the_original_configuration_when_close_to_it() {
    let k = Kinematics::default();
    let l = JointLimits::default();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for _ in 0..2_000 {
        let q = random_generic_joints(&mut rng, &k);
        let mut current = q;
        for v in &mut current {
            *v += rng.random_range(-0.01..0.01);
        }
        let current = l.clamp(&current);
        let got = k.inverse_nearest(&k.forward(&q), &current, &l).unwrap();
        for i in 0..NUM_JOINTS {
            assert!((got[i] - q[i]).abs() < 1e-7, "{got:?} vs {q:?}");
        }
    }
}

#[test]
fn nearest_uses_the_extra_half_turn_of_j4_and_j6() {
    let k = Kinematics::default();
    let l = JointLimits::default();
    let q = [0.2, 0.4, 1.2, 4.0, 0.8, -4.2];
    let mut sols = IkSolutions::new();
    k.inverse_all(&k.forward(&q), &mut sols);
    assert!(sols.iter().all(|s| s[3].abs() <= PI && s[5].abs() <= PI));
    let got = k.inverse_nearest(&k.forward(&q), &q, &l).unwrap();
    assert!(
        (got[3] - 4.0).abs() < 1e-9 && (got[5] + 4.2).abs() < 1e-9,
        "{got:?}"
    );
}

#[test]
fn far_point_is_unreachable() {
    let k = Kinematics::default();
    let l = JointLimits::default();
    // 1.2 m from the shoulder, along a slanted direction, tool pointing down.
    let dir = [0.6, 0.48, 0.64];
    let pose = Pose::new(rot_y(PI), [1.2 * dir[0], 1.2 * dir[1], G.d1 + 1.2 * dir[2]]);
    assert_eq!(
        k.inverse_nearest(&pose, &[0.0; 6], &l),
        Err(IkError::Unreachable)
    );
    let mut sols = IkSolutions::new();
    assert_eq!(k.inverse_all(&pose, &mut sols), 0);
}

#[test]
fn folded_arm_is_outside_joint_limits() {
    let k = Kinematics::default();
    let l = JointLimits::default();
    // Wrist centre 0.2 m in front of the shoulder: needs |J3| ≈ 154° > 142.5° on
    // every branch, though the point is geometrically reachable.
    let pose = Pose::new(crate::pose::IDENTITY3, [0.2, 0.0, G.d1 + G.d6]);
    let mut sols = IkSolutions::new();
    assert_eq!(k.inverse_all(&pose, &mut sols), 8);
    assert!(sols.iter().all(|s| !l.contains(s)));
    assert_eq!(
        k.inverse_nearest(&pose, &[0.0; 6], &l),
        Err(IkError::OutsideJointLimits)
    );
}

#[test]
fn singular_wrist_keeps_the_current_j4() {
    let k = Kinematics::default();
    let l = JointLimits::default();
    let q = [0.3, 0.5, 1.0, 0.7, 0.0, -0.2];
    let pose = k.forward(&q);
    let current = [0.3, 0.5, 1.0, 0.5, 0.01, 0.0];
    let got = k.inverse_nearest(&pose, &current, &l).unwrap();
    assert!((got[3] - 0.5).abs() < 1e-12, "{got:?}");
    assert!((got[3] + got[5] - 0.5).abs() < 1e-9, "{got:?}");
    assert_pose_eq(&k.forward(&got), &pose, 1e-12);
}

#[test]
fn singular_shoulder_keeps_the_current_j1() {
    let k = Kinematics::default();
    let l = JointLimits::default();
    // a3 = d4, so J3 = −2·J2 puts the wrist centre on the J1 axis.
    let q = [0.9, 0.5, -1.0, 0.2, 0.6, 0.1];
    let w = k.wrist_center(&q);
    assert!(w[0].hypot(w[1]) < 1e-15);
    let pose = k.forward(&q);
    let current = [0.4, 0.5, -1.0, 0.0, 0.5, 0.0];
    let got = k.inverse_nearest(&pose, &current, &l).unwrap();
    assert!((got[0] - 0.4).abs() < 1e-12, "{got:?}");
    assert_pose_eq(&k.forward(&got), &pose, 1e-12);
}

#[test]
fn stretched_arm_is_solved_exactly() {
    let k = Kinematics::default();
    let l = JointLimits::default();
    let q = [0.1, 0.8, 0.0, 0.3, 0.9, -0.4];
    let pose = k.forward(&q);
    let got = k.inverse_nearest(&pose, &q, &l).unwrap();
    assert_pose_eq(&k.forward(&got), &pose, 1e-9);
}

#[test]
fn non_finite_or_non_rigid_input_is_rejected() {
    let k = Kinematics::default();
    let l = JointLimits::default();
    let good = k.forward(&[0.1, 0.5, 1.2, 0.0, 0.7, 0.0]);
    let q0 = [0.1, 0.5, 1.2, 0.0, 0.7, 0.0];
    assert!(k.inverse_nearest(&good, &q0, &l).is_ok());
    let mut bad = good;
    bad.translation[1] = f64::NAN;
    assert_eq!(k.inverse_nearest(&bad, &q0, &l), Err(IkError::Unreachable));
    let mut bad = good;
    bad.rotation[0][0] = f64::INFINITY;
    assert_eq!(k.inverse_nearest(&bad, &q0, &l), Err(IkError::Unreachable));
    let mut current = q0;
    current[3] = f64::NEG_INFINITY;
    assert_eq!(
        k.inverse_nearest(&good, &current, &l),
        Err(IkError::Unreachable)
    );
    let mut scaled = good;
    scaled.rotation[0] = [
        2.0 * scaled.rotation[0][0],
        2.0 * scaled.rotation[0][1],
        2.0 * scaled.rotation[0][2],
    ];
    assert_eq!(
        k.inverse_nearest(&scaled, &q0, &l),
        Err(IkError::Unreachable)
    );
    let mut sols = IkSolutions::new();
    assert_eq!(k.inverse_all(&bad, &mut sols), 0);
}

#[test]
fn error_messages_are_static() {
    assert!(IkError::Unreachable.to_string().contains("unreachable"));
    assert!(IkError::OutsideJointLimits.to_string().contains("limits"));
}

fn any_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        4 => -2.0..2.0f64,
        1 => proptest::num::f64::ANY,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(4096))]

    #[test]
    fn nearest_never_panics(
        rot in proptest::array::uniform9(any_f64()),
        pos in proptest::array::uniform3(any_f64()),
        current in proptest::array::uniform6(any_f64()),
    ) {
        let k = Kinematics::default();
        let l = JointLimits::default();
        let pose = Pose::new([[rot[0], rot[1], rot[2]], [rot[3], rot[4], rot[5]], [rot[6], rot[7], rot[8]]], pos);
        let result = k.inverse_nearest(&pose, &current, &l);
        let finite = pose.is_finite() && current.iter().all(|v| v.is_finite());
        if !finite {
            prop_assert_eq!(result, Err(IkError::Unreachable));
        }
        if let Ok(q) = result {
            prop_assert!(l.contains(&q));
            prop_assert!(k.forward(&q).position_error(&pose) < 1e-6);
        }
        let mut sols = IkSolutions::new();
        let _ = k.inverse_all(&pose, &mut sols);
    }

    #[test]
    fn nearest_on_random_rotations_round_trips(
        angles in proptest::array::uniform3(-PI..PI),
        pos in proptest::array::uniform3(-0.9..0.9f64),
    ) {
        let k = Kinematics::default();
        let l = JointLimits::default();
        let rotation = mul3(&rot_z(angles[0]), &mul3(&rot_x(angles[1]), &rot_z(angles[2])));
        let pose = Pose::new(rotation, [pos[0], pos[1], pos[2] + G.d1]);
        if let Ok(q) = k.inverse_nearest(&pose, &[0.0; 6], &l) {
            let p = k.forward(&q);
            prop_assert!(p.position_error(&pose) < 1e-9);
            prop_assert!(p.rotation_error(&pose) < 1e-9);
        }
    }
}

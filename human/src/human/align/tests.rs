use super::*;
use crate::human::directions::path_distance;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A smooth random path of `links` directions over `samples` samples: each link
/// turns from a random start about a random axis by up to ~80°, with a wobble.
fn smooth_path(rng: &mut ChaCha8Rng, samples: usize, links: usize) -> DirectionPath {
    let mut starts = Vec::new();
    let mut axes = Vec::new();
    for _ in 0..links {
        starts.push(random_unit(rng));
        axes.push((
            random_unit(rng),
            rng.random_range(0.4..1.4),
            rng.random_range(-0.3..0.3),
        ));
    }
    let mut dirs = Vec::new();
    for i in 0..samples {
        let tau = i as f64 / (samples - 1) as f64;
        for j in 0..links {
            let (axis, sweep, wobble) = axes[j];
            let angle = sweep * tau + wobble * (std::f64::consts::PI * tau).sin();
            dirs.push(Rotation3::new(axis * angle) * starts[j]);
        }
    }
    DirectionPath::new(samples, links, dirs).unwrap()
}

/// Angle between two rotations, accurate near zero (unlike `acos` of the
/// trace): the Frobenius distance is `2√2 sin(θ/2)`.
fn rot_err(a: &Rotation3<f64>, b: &Rotation3<f64>) -> f64 {
    let d = (a.matrix() - b.matrix()).norm() / (2.0 * 2.0_f64.sqrt());
    2.0 * d.min(1.0).asin()
}

fn random_unit(rng: &mut ChaCha8Rng) -> Vector3<f64> {
    loop {
        let v = Vector3::from_fn(|_, _| rng.random_range(-1.0..1.0));
        if v.norm() > 0.2 && v.norm() < 1.0 {
            return v.normalize();
        }
    }
}

/// Each direction turned by a random small rotation (angle std about `sigma`).
fn jitter(path: &DirectionPath, rng: &mut ChaCha8Rng, sigma: f64) -> DirectionPath {
    path.map(|_, _, u| {
        Rotation3::new(Vector3::from_fn(|_, _| {
            sigma * (rng.random::<f64>() - 0.5) * 3.46
        })) * u
    })
}

#[test]
fn euler_angles_round_trip() {
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for _ in 0..200 {
        let angles = [
            rng.random_range(-3.1..3.1),
            rng.random_range(-1.5..1.5),
            rng.random_range(-3.1..3.1),
        ];
        let s = Similarity { angles, scale: 1.0 };
        let back = Similarity::new(&s.rotation(), 1.0);
        for k in 0..3 {
            assert!(
                (back.angles[k] - angles[k]).abs() < 1e-9,
                "{angles:?} -> {:?}",
                back.angles
            );
        }
    }
    // Gimbal lock: the rotation, not the angles, is recovered.
    let s = Similarity {
        angles: [0.3, std::f64::consts::FRAC_PI_2, 0.2],
        scale: 1.0,
    };
    let back = Similarity::new(&s.rotation(), 1.0);
    assert!((back.rotation().matrix() - s.rotation().matrix()).norm() < 1e-9);
}

#[test]
fn fit_recovers_a_known_rotation_and_scale() {
    let mut rng = ChaCha8Rng::seed_from_u64(42);
    let mut worst: f64 = 0.0;
    for case in 0..20 {
        let source = smooth_path(&mut rng, 30, 2);
        // Rotations up to about 170° and scales 0.6-1.5.
        let truth = Similarity {
            angles: [
                rng.random_range(-1.5..1.5),
                rng.random_range(-1.2..1.2),
                rng.random_range(-1.5..1.5),
            ],
            scale: rng.random_range(0.6..1.5),
        };
        let target = truth.apply_directions(&source);
        let fit = fit_directions(&source, &target, &AlignOptions::default()).unwrap();
        let r_err = rot_err(&fit.rotation(), &truth.rotation());
        let scale_err = (fit.scale - truth.scale).abs();
        worst = worst.max(r_err).max(scale_err);
        assert!(
            r_err < 1e-9 && scale_err < 1e-9,
            "case {case}: {truth:?} fitted as {fit:?}"
        );
        let back = fit.inverse().apply_directions(&target);
        assert!(path_distance(&back, &source).unwrap() < 1e-9);
    }
    assert!(worst < 1e-9, "{worst}");
    println!("noise-free recovery of 20 random rotations and scales: worst error {worst:.1e}");
}

#[test]
fn fit_under_noise_is_close() {
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let source = smooth_path(&mut rng, 50, 2);
    let truth = Similarity {
        angles: [0.5, -0.4, 0.9],
        scale: 1.25,
    };
    let target = jitter(&truth.apply_directions(&source), &mut rng, 0.03);
    let fit = fit_directions(&source, &target, &AlignOptions::default()).unwrap();
    let r_err = rot_err(&fit.rotation(), &truth.rotation());
    assert!(
        r_err < 0.02 && (fit.scale - 1.25).abs() < 0.03,
        "{fit:?} err {r_err}"
    );
    println!(
        "recovery under 2.4 deg RMS direction jitter: rotation error {:.3} deg, scale error {:.4}",
        r_err.to_degrees(),
        (fit.scale - 1.25).abs()
    );
}

#[test]
fn about_z_and_no_scale_are_respected() {
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let source = smooth_path(&mut rng, 20, 1);
    let truth = Similarity {
        angles: [0.0, 0.0, 0.8],
        scale: 0.7,
    };
    let target = truth.apply_directions(&source);
    let z = AlignOptions {
        rotation: RotationFreedom::AboutZ,
        ..AlignOptions::default()
    };
    let fit = fit_directions(&source, &target, &z).unwrap();
    assert!((fit.angles[2] - 0.8).abs() < 1e-9 && fit.angles[0] == 0.0 && fit.angles[1] == 0.0);
    assert!((fit.scale - 0.7).abs() < 1e-9);
    let fixed = AlignOptions {
        scale: false,
        ..AlignOptions::default()
    };
    assert_eq!(fit_directions(&source, &target, &fixed).unwrap().scale, 1.0);
}

#[test]
fn set_alignment_converges_and_undoes_the_transforms() {
    let mut rng = ChaCha8Rng::seed_from_u64(77);
    let base = smooth_path(&mut rng, 25, 2);
    let truths: Vec<Similarity> = (0..12)
        .map(|_| Similarity {
            angles: [
                rng.random_range(-0.8..0.8),
                rng.random_range(-0.8..0.8),
                rng.random_range(-0.8..0.8),
            ],
            scale: rng.random_range(0.7..1.4),
        })
        .collect();
    let paths: Vec<DirectionPath> = truths.iter().map(|t| t.apply_directions(&base)).collect();
    let a = align_directions(&paths, &AlignOptions::default()).unwrap();
    assert!(
        a.converged && a.iterations <= 5,
        "{} iterations, change {}",
        a.iterations,
        a.mean_change
    );
    // Without noise every aligned path is the mean, and the mean is the
    // reference path (the gauge).
    for p in &a.aligned {
        assert!(path_distance(p, &a.mean).unwrap() < 1e-9);
    }
    assert!(path_distance(&a.mean, &paths[0]).unwrap() < 1e-9);
    // T_k ∘ truth_k is the same for all k (here: truth_0).
    for (t, truth) in a.transforms.iter().zip(&truths) {
        let composed = t.rotation() * truth.rotation();
        assert!(rot_err(&composed, &truths[0].rotation()) < 1e-8);
        assert!((t.scale * truth.scale - truths[0].scale).abs() < 1e-8);
    }
}

#[test]
fn set_alignment_with_noise_recovers_relative_transforms() {
    let mut rng = ChaCha8Rng::seed_from_u64(78);
    let base = smooth_path(&mut rng, 40, 2);
    let truths: Vec<Similarity> = (0..15)
        .map(|_| Similarity {
            angles: [
                rng.random_range(-0.6..0.6),
                rng.random_range(-0.6..0.6),
                rng.random_range(-0.6..0.6),
            ],
            scale: rng.random_range(0.8..1.25),
        })
        .collect();
    let paths: Vec<DirectionPath> = truths
        .iter()
        .map(|t| jitter(&t.apply_directions(&base), &mut rng, 0.02))
        .collect();
    let a = align_directions(&paths, &AlignOptions::default()).unwrap();
    assert!(a.converged);
    let mut worst: f64 = 0.0;
    for (t, truth) in a.transforms.iter().zip(&truths) {
        let composed = Similarity::new(&(t.rotation() * truth.rotation()), t.scale * truth.scale);
        let reference = Similarity::new(&(a.transforms[0].rotation() * truths[0].rotation()), 1.0);
        worst = worst.max(rot_err(&composed.rotation(), &reference.rotation()));
    }
    assert!(worst < 0.03, "{worst}");
    // The aligned set is tight: mean angle to the mean about the noise level.
    for p in &a.aligned {
        assert!(path_distance(p, &a.mean).unwrap() < 0.04);
    }
}

fn point_path(rng: &mut ChaCha8Rng, n: usize) -> Vec<Vector3<f64>> {
    let bow = rng.random_range(-0.3..0.3);
    (0..n)
        .map(|i| {
            let t = i as f64 / (n - 1) as f64;
            Vector3::new(t, bow * (std::f64::consts::PI * t).sin(), 0.2 * t * t)
        })
        .collect()
}

#[test]
fn points_fit_recovers_rotation_and_scale() {
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let source = point_path(&mut rng, 20);
    let truth = Similarity {
        angles: [0.4, -0.9, 2.0],
        scale: 1.7,
    };
    let target: Vec<Vector3<f64>> = truth
        .apply_points(&source)
        .iter()
        .map(|p| p + Vector3::new(1.0, 2.0, 3.0))
        .collect();
    let fit = fit_points(&source, &target, &AlignOptions::default()).unwrap();
    assert!(rot_err(&fit.rotation(), &truth.rotation()) < 1e-12);
    assert!((fit.scale - 1.7).abs() < 1e-12);
    // And a set of them aligns onto one shape.
    let paths: Vec<Vec<Vector3<f64>>> = (0..6)
        .map(|k| {
            let t = Similarity {
                angles: [0.1 * k as f64, -0.2, 0.3 * k as f64],
                scale: 1.0 + 0.1 * k as f64,
            };
            t.apply_points(&source)
        })
        .collect();
    let a = align_points(&paths, &AlignOptions::default()).unwrap();
    assert!(a.converged);
    for p in &a.aligned {
        assert_eq!(p[0], Vector3::zeros());
        for (q, m) in p.iter().zip(&a.mean) {
            assert!((q - m).norm() < 1e-9);
        }
    }
}

#[test]
fn endpoint_fits() {
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let shape = point_path(&mut rng, 15);
    let (start, end) = (Vector3::new(0.5, 0.5, 0.0), Vector3::new(0.2, 0.9, 0.4));
    let (t, placed) =
        fit_points_to_endpoints(&shape, &start, &end, &AlignOptions::default()).unwrap();
    assert!(
        (placed[0] - start).norm() < 1e-12 && (placed[14] - end).norm() < 1e-12,
        "{t:?}"
    );
    // 2D: about z only, still exact.
    let flat: Vec<Vector3<f64>> = shape.iter().map(|p| Vector3::new(p.x, p.y, 0.0)).collect();
    let z = AlignOptions {
        rotation: RotationFreedom::AboutZ,
        ..AlignOptions::default()
    };
    let (t, placed) =
        fit_points_to_endpoints(&flat, &start, &Vector3::new(-0.3, 0.1, 0.0), &z).unwrap();
    assert!((placed[14] - Vector3::new(-0.3, 0.1, 0.0)).norm() < 1e-12);
    assert!(t.angles[0] == 0.0 && t.angles[1] == 0.0 && placed.iter().all(|p| p.z == 0.0));
    // Opposite direction: half a turn.
    let (_, placed) =
        fit_points_to_endpoints(&shape, &shape[14], &shape[0], &AlignOptions::default()).unwrap();
    assert!((placed[14] - shape[0]).norm() < 1e-12);
    // A closed shape cannot be fitted.
    let closed = vec![Vector3::zeros(), Vector3::x(), Vector3::zeros()];
    assert!(matches!(
        fit_points_to_endpoints(&closed, &start, &end, &AlignOptions::default()),
        Err(HumanError::DegenerateShape { .. })
    ));

    // Directions: a shape placed by a known transform is recovered from its
    // end samples alone (2 links x 2 samples).
    let shape = smooth_path(&mut rng, 30, 2);
    let truth = Similarity {
        angles: [-0.3, 0.5, 1.1],
        scale: 1.2,
    };
    let want = truth.apply_directions(&shape);
    let (fit, placed) = fit_directions_to_endpoints(
        &shape,
        want.sample(0),
        want.sample(29),
        &AlignOptions::default(),
    )
    .unwrap();
    assert!(rot_err(&fit.rotation(), &truth.rotation()) < 1e-9 && (fit.scale - 1.2).abs() < 1e-9);
    assert!(path_distance(&placed, &want).unwrap() < 1e-9);
}

#[test]
fn bad_input() {
    let mut rng = ChaCha8Rng::seed_from_u64(6);
    let a = smooth_path(&mut rng, 10, 2);
    let b = smooth_path(&mut rng, 11, 2);
    assert!(fit_directions(&a, &b, &AlignOptions::default()).is_err());
    assert!(align_directions(&[], &AlignOptions::default()).is_err());
    let bad = AlignOptions {
        tolerance: 0.0,
        ..AlignOptions::default()
    };
    assert_eq!(
        fit_directions(&a, &a, &bad).unwrap_err().to_string(),
        "tolerance = 0 is not in (0, 0.1]"
    );
}

use super::*;
use crate::demos::{ReadOptions, read_chains, write_chains};
use crate::human::{
    AlignOptions, Components, DirectionPath, RotationFreedom, ShapeModel, ShapeOptions,
    angle_between,
};

fn set(class: MovementClass, count: usize, seed: u64, noise_deg: f64) -> SynthSet {
    generate(&SynthOptions {
        class,
        count,
        seed,
        noise_deg,
        fps: None,
    })
    .unwrap()
}

#[test]
fn deterministic_labelled_and_consistent() {
    for class in [
        MovementClass::Free,
        MovementClass::Obstacle,
        MovementClass::Grasp,
    ] {
        let a = set(class, 12, 5, 4.6);
        assert_eq!(a, set(class, 12, 5, 4.6), "{class}");
        assert_ne!(a.truth, set(class, 12, 6, 4.6).truth);
        // The noise has its own stream: changing it keeps the movements.
        assert_eq!(a.truth, set(class, 12, 5, 1.0).truth);
        assert!(
            a.demos
                .iter()
                .all(|d| d.id.starts_with(&format!("synthetic-{class}-")))
        );
        assert!(a.comments()[0].starts_with("SYNTHETIC DATA"));
        assert_eq!(a.constraints.ids.len(), 12);
        for (d, t) in a.demos.iter().zip(&a.truth) {
            d.validate().unwrap();
            assert_eq!((&d.id, &d.t, &d.joints), (&t.id, &t.t, &t.joints));
            assert!(d.len() >= 8, "{} frames", d.len());
            // Link lengths are kept by the noise.
            let (ld, lt) = (
                a.links.lengths(&d.frames).unwrap(),
                a.links.lengths(&t.frames).unwrap(),
            );
            for (x, y) in ld.iter().zip(&lt) {
                assert!((x - y).abs() < 1e-9);
            }
        }
        assert_eq!(a.planar, class == MovementClass::Grasp);
    }
}

#[test]
fn constraints_describe_the_movements() {
    let free = set(MovementClass::Free, 20, 1, 0.0);
    assert_eq!(free.demos, free.truth, "no noise at 0 deg");
    for (d, c) in free.truth.iter().zip(&free.constraints.values) {
        let (first, last) = (d.frames[0][2], d.frames[d.len() - 1][2]);
        assert!((first - Vector3::new(c[0], c[1], c[2])).norm() < 1e-12);
        assert!((last - Vector3::new(c[3], c[4], c[5])).norm() < 1e-12);
        // The shoulder stays put; the arm's lengths are the model's.
        assert!(d.frames.iter().all(|f| f[0] == Vector3::zeros()));
        let l = free.links.lengths(&d.frames).unwrap();
        assert!((l[0] - 0.30).abs() < 1e-9 && (l[1] - 0.28).abs() < 1e-9);
    }
    let obstacle = set(MovementClass::Obstacle, 20, 1, 0.0);
    for (d, c) in obstacle.truth.iter().zip(&obstacle.constraints.values) {
        assert!((0.2..0.8).contains(&c[0]));
        // The wrist backs away: it rises above the straight line.
        let w: Vec<f64> = d.frames.iter().map(|f| f[2].z).collect();
        let top = w.iter().copied().fold(f64::MIN, f64::max);
        assert!(top > w[0] + 0.05, "{w:?}");
    }
    let grasp = set(MovementClass::Grasp, 20, 1, 0.0);
    for (d, c) in grasp.truth.iter().zip(&grasp.constraints.values) {
        assert!((40.0..120.0).contains(&c[0]) && (0.0..60.0).contains(&c[1]));
        let last = &d.frames[d.len() - 1];
        assert!(((last[4] - last[8]).norm() - c[0]).abs() < 1e-6);
        assert!(d.frames.iter().flatten().all(|p| p.z == 0.0));
    }
}

#[test]
fn tracker_noise_has_the_asked_spread() {
    for class in [MovementClass::Free, MovementClass::Grasp] {
        let s = set(class, 30, 3, 4.6);
        let mut sum = 0.0;
        let mut n = 0;
        for (d, t) in s.demos.iter().zip(&s.truth) {
            let a = DirectionPath::from_frames(&d.frames, &s.links).unwrap();
            let b = DirectionPath::from_frames(&t.frames, &s.links).unwrap();
            for (u, v) in a.as_slice().iter().zip(b.as_slice()) {
                sum += angle_between(u, v).powi(2);
                n += 1;
            }
        }
        let rms = (sum / f64::from(n)).sqrt().to_degrees();
        let want = 4.6;
        assert!(
            (rms - want).abs() < 0.1 * want,
            "{class}: rms {rms:.2} deg, want {want:.2}"
        );
    }
}

#[test]
fn files_carry_the_label() {
    let s = set(MovementClass::Obstacle, 3, 1, 4.6);
    let comments = s.comments();
    let lines: Vec<&str> = comments.iter().map(String::as_str).collect();
    let mut buf = Vec::new();
    write_chains(&mut buf, "mem", &s.demos, &lines).unwrap();
    let text = String::from_utf8(buf.clone()).unwrap();
    assert!(text.starts_with("# SYNTHETIC DATA"), "{}", &text[..80]);
    assert_eq!(
        read_chains(&buf[..], "mem", &ReadOptions::default()).unwrap(),
        s.demos
    );
}

#[test]
fn options_are_checked() {
    let bad = SynthOptions {
        noise_deg: -1.0,
        ..SynthOptions::default()
    };
    assert_eq!(
        generate(&bad).unwrap_err().to_string(),
        "synthetic noise_deg = -1 is not in [0, 45] deg"
    );
    assert!("jump".parse::<MovementClass>().is_err());
    assert_eq!(
        "grasp".parse::<MovementClass>().unwrap(),
        MovementClass::Grasp
    );
}

/// The intrinsic features of the synthetic classes: how much the first PCA
/// components explain (the paper: 72/11/3 % for its free movements; one
/// component for obstacle avoidance). Run with `--nocapture` to see them.
#[test]
fn pca_of_synthetic_classes() {
    for (class, count) in [
        (MovementClass::Free, 100),
        (MovementClass::Obstacle, 100),
        (MovementClass::Grasp, 60),
    ] {
        for noise in [0.0, 4.6] {
            let s = set(class, count, 1, noise);
            let opts = ShapeOptions {
                samples: 20,
                align: AlignOptions {
                    rotation: if s.planar {
                        RotationFreedom::AboutZ
                    } else {
                        RotationFreedom::Full
                    },
                    ..AlignOptions::default()
                },
                components: Components::Explained(0.95),
            };
            let (model, _) = ShapeModel::fit_chains(&s.demos, &s.links, &opts).unwrap();
            let first: Vec<String> = model
                .pca
                .explained
                .iter()
                .take(3)
                .map(|e| format!("{:.1}%", 100.0 * e))
                .collect();
            println!(
                "{class} ({count} demos, noise {noise} deg): {} components for 95 %, first {}",
                model.pca.len(),
                first.join(" / ")
            );
            assert!(
                model.pca.explained.windows(2).all(|w| w[0] >= w[1])
                    && model.pca.explained_total() <= 1.0 + 1e-12
            );
            if noise == 0.0 {
                let three: f64 = model.pca.explained.iter().take(3).sum();
                assert!(three > 0.8, "{class}: {:?}", model.pca.explained);
            }
        }
    }
}

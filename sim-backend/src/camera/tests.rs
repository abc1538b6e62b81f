//! Tests of the camera model, the renderer and the fast mode.

use super::*;
use crate::EePlane;
use crate::scene::{Obstacle, SceneConfig, Workspace};

fn ideal() -> CameraConfig {
    CameraConfig {
        k1: 0.0,
        k2: 0.0,
        noise_std: 0.0,
        point_noise_std_px: 0.0,
        ..CameraConfig::default()
    }
}

fn clean_distorted() -> CameraConfig {
    CameraConfig {
        noise_std: 0.0,
        point_noise_std_px: 0.0,
        ..CameraConfig::default()
    }
}

/// The marker plane of the default scene and arm: flange plane + marker offset.
fn marker_z() -> f64 {
    EePlane::default().z() + Scene::default().marker().offset
}

fn render(r: &mut Renderer, scene: &Scene, centre: [f64; 3], cycle: u64) -> Vec<u8> {
    let mut out = vec![0u8; r.frame_len()];
    r.render(scene, centre, cycle, &mut out).unwrap();
    out
}

/// Count and centroid (pixel-centre convention) of the pixels of exactly `rgb`.
fn centroid(image: &[u8], width: usize, rgb: [u8; 3]) -> (usize, [f64; 2]) {
    let (mut n, mut su, mut sv) = (0usize, 0.0, 0.0);
    for (k, px) in image.chunks_exact(3).enumerate() {
        if px == rgb {
            n += 1;
            su += (k % width) as f64 + 0.5;
            sv += (k / width) as f64 + 0.5;
        }
    }
    (n, [su / n as f64, sv / n as f64])
}

fn pixel(image: &[u8], width: usize, uv: [f64; 2]) -> [u8; 3] {
    let k = 3 * (uv[1] as usize * width + uv[0] as usize);
    [image[k], image[k + 1], image[k + 2]]
}

/// HSV hue of an 8-bit colour, degrees.
fn hue(rgb: [u8; 3]) -> f64 {
    let [r, g, b] = rgb.map(f64::from);
    let (max, min) = (r.max(g).max(b), r.min(g).min(b));
    let d = max - min;
    let h = if d == 0.0 {
        0.0
    } else if max == r {
        60.0 * ((g - b) / d)
    } else if max == g {
        60.0 * ((b - r) / d) + 120.0
    } else {
        60.0 * ((r - g) / d) + 240.0
    };
    h.rem_euclid(360.0)
}

#[test]
fn default_config_is_valid() {
    let c = CameraConfig::default();
    c.validate().unwrap();
    assert_eq!((c.width, c.height, c.frame_len()), (800, 600, 1_440_000));
    assert_eq!((c.cx, c.cy), (400.0, 300.0));
    assert_eq!(c.mode, CameraMode::Render);
    let cam = Camera::new(&c).unwrap();
    // Right is base +x, forward is towards +y and down.
    let r = cam.rotation();
    assert!((r[0][0] - 1.0).abs() < 1e-15 && r[0][2] == 0.0);
    assert!(r[2][1] > 0.8 && r[2][2] < -0.4);
    let tilt = (-r[2][2]).asin().to_degrees();
    assert!((tilt - 29.54).abs() < 0.01, "{tilt}");
}

/// All four workspace corners on the table, and the marker disc over each corner
/// at the default flange plane, project at least 30 px inside the image; so does
/// the whole table top (with less margin).
#[test]
fn default_camera_sees_the_whole_workspace() {
    let cam = Camera::new(&CameraConfig::default()).unwrap();
    let scene = Scene::default();
    let z = marker_z();
    for c in scene.workspace().corners {
        let p = cam.project([c[0], c[1], scene.table_z()]).unwrap();
        assert!(cam.contains(p, 30.0), "corner {c:?} at {p:?}");
        let b = cam
            .disc_footprint([c[0], c[1], z], scene.marker().radius)
            .unwrap();
        for uv in [[b[0], b[2]], [b[1], b[3]]] {
            assert!(cam.contains(uv, 30.0), "marker over {c:?}: {b:?}");
        }
        let seen = cam.observe_marker(&scene, [c[0], c[1], z], 0);
        assert_eq!(seen.why, Visibility::Visible);
    }
    for x in scene.table_x() {
        for y in scene.table_y() {
            let p = cam.project([x, y, scene.table_z()]).unwrap();
            assert!(cam.contains(p, 10.0), "table corner ({x}, {y}) at {p:?}");
        }
    }
}

#[test]
fn projection_matches_hand_computation() {
    // Camera at (0, −2, 0) looking along +y: right = +x, down = −z, depth = y + 2.
    let c = CameraConfig {
        position: [0.0, -2.0, 0.0],
        look_at: [0.0, 0.0, 0.0],
        fx: 800.0,
        fy: 700.0,
        cx: 410.0,
        cy: 290.0,
        ..ideal()
    };
    let cam = Camera::new(&c).unwrap();
    let expect = [
        ([0.0, 0.0, 0.0], [410.0, 290.0]),
        ([0.0, 3.0, 0.0], [410.0, 290.0]),
        ([0.1, 0.0, 0.2], [410.0 + 800.0 * 0.05, 290.0 - 700.0 * 0.1]),
        (
            [-0.3, 1.0, -0.15],
            [410.0 - 800.0 * 0.1, 290.0 + 700.0 * 0.05],
        ),
    ];
    for (p, uv) in expect {
        let got = cam.project(p).unwrap();
        let ideal = cam.project_undistorted(p).unwrap();
        for k in 0..2 {
            assert!((got[k] - uv[k]).abs() < 1e-6, "{p:?}: {got:?} vs {uv:?}");
            assert!((ideal[k] - uv[k]).abs() < 1e-6);
        }
    }
    assert_eq!(cam.to_camera([0.1, 0.0, 0.2]), [0.1, -0.2, 2.0]);

    // The default pose: right = +x, down = (0, f_z, −f_y), at the look-at depth.
    let c = ideal();
    let cam = Camera::new(&c).unwrap();
    let d: [f64; 3] = [0.0, 1.5, -0.85];
    let depth = (d[1] * d[1] + d[2] * d[2]).sqrt();
    let (fy_, fz_) = (d[1] / depth, d[2] / depth);
    let down = [0.0, fz_, -fy_];
    let (a, b) = (0.1, -0.05);
    let p = [
        c.look_at[0] + a,
        c.look_at[1] + b * down[1],
        c.look_at[2] + b * down[2],
    ];
    let got = cam.project(p).unwrap();
    let uv = [400.0 + 900.0 * a / depth, 300.0 + 900.0 * b / depth];
    assert!(
        (got[0] - uv[0]).abs() < 1e-6 && (got[1] - uv[1]).abs() < 1e-6,
        "{got:?} {uv:?}"
    );
    let axis = cam.project(c.look_at).unwrap();
    assert!((axis[0] - 400.0).abs() < 1e-9 && (axis[1] - 300.0).abs() < 1e-9);
    // Along the optical axis, anywhere in front.
    let far = [0.625, 3.0, 0.9 - 4.5 * 0.85 / 1.5];
    let got = cam.project(far).unwrap();
    assert!((got[0] - 400.0).abs() < 1e-6 && (got[1] - 300.0).abs() < 1e-6);
}

#[test]
fn points_behind_the_camera_do_not_project() {
    let cam = Camera::new(&CameraConfig::default()).unwrap();
    assert_eq!(cam.project([0.625, -2.0, 0.9]), None);
    assert_eq!(cam.project(cam.position()), None);
    assert_eq!(cam.project_undistorted([0.625, -3.0, 1.0]), None);
    assert_eq!(cam.project([f64::NAN, 0.0, 0.0]), None);
    assert_eq!(cam.project([0.6, f64::INFINITY, 0.0]), None);
}

#[test]
fn distortion_round_trip_within_the_image() {
    for (k1, k2) in [(-0.05, 0.0), (-0.2, 0.05), (0.1, -0.02), (0.0, 0.0)] {
        let c = CameraConfig {
            k1,
            k2,
            ..CameraConfig::default()
        };
        let cam = Camera::new(&c).unwrap();
        let mut worst: f64 = 0.0;
        for j in 0..=30 {
            for i in 0..=40 {
                let uv = [20.0 * i as f64, 20.0 * j as f64];
                let ideal = cam.undistort(uv).unwrap();
                let back = cam.distort(ideal).unwrap();
                worst = worst.max((back[0] - uv[0]).abs().max((back[1] - uv[1]).abs()));
                let again = cam.undistort(cam.distort(uv).unwrap()).unwrap();
                worst = worst.max((again[0] - uv[0]).abs().max((again[1] - uv[1]).abs()));
                // A point along the pixel's ray projects back onto the pixel.
                let ray = cam.pixel_ray(uv[0], uv[1]).unwrap();
                assert!((norm(ray) - 1.0).abs() < 1e-12);
                let p = cam.position();
                let q = [
                    p[0] + 1.3 * ray[0],
                    p[1] + 1.3 * ray[1],
                    p[2] + 1.3 * ray[2],
                ];
                let seen = cam.project(q).unwrap();
                worst = worst.max((seen[0] - uv[0]).abs().max((seen[1] - uv[1]).abs()));
            }
        }
        assert!(worst < 1e-9, "k1 {k1} k2 {k2}: {worst} px");
        if k1 == 0.0 && k2 == 0.0 {
            assert!(worst == 0.0 || worst < 1e-12);
        }
    }
    // Barrel distortion pulls image corners in and leaves the centre alone.
    let cam = Camera::new(&CameraConfig::default()).unwrap();
    let d = cam.distort([0.0, 0.0]).unwrap();
    assert!(d[0] > 0.0 && d[1] > 0.0 && d[0] < 20.0);
    assert_eq!(cam.distort([400.0, 300.0]), Some([400.0, 300.0]));
    let ray = cam.pixel_ray(400.0, 300.0).unwrap();
    let f = cam.rotation()[2];
    assert!((ray[0] - f[0]).abs() < 1e-15 && (ray[1] - f[1]).abs() < 1e-15);
}

#[test]
fn points_beyond_the_fold_do_not_project() {
    // k1 = −0.05 folds over at r² = 1/0.15: about 69° off axis.
    let cam = Camera::new(&CameraConfig::default()).unwrap();
    let p = cam.position();
    let r = cam.rotation();
    // 80° off the optical axis, to the right.
    let (s, c) = 80f64.to_radians().sin_cos();
    let dir = [0, 1, 2].map(|k| c * r[2][k] + s * r[0][k]);
    assert_eq!(
        cam.project([p[0] + dir[0], p[1] + dir[1], p[2] + dir[2]]),
        None
    );
    assert!(
        cam.project_undistorted([p[0] + dir[0], p[1] + dir[1], p[2] + dir[2]])
            .is_some()
    );
    assert_eq!(cam.undistort([1e5, 300.0]), None);
}

#[test]
fn validation_names_the_offending_value() {
    let bad = |f: fn(&mut CameraConfig)| {
        let mut c = CameraConfig::default();
        f(&mut c);
        c.validate().unwrap_err()
    };
    assert_eq!(
        bad(|c| c.width = 0),
        CameraError::BadSize {
            field: "width",
            value: 0
        }
    );
    assert_eq!(
        bad(|c| c.height = 5000),
        CameraError::BadSize {
            field: "height",
            value: 5000
        }
    );
    let field_of = |e: CameraError| match e {
        CameraError::BadValue { field, .. } => field,
        other => panic!("{other:?}"),
    };
    assert_eq!(field_of(bad(|c| c.fx = f64::NAN)), "fx");
    assert_eq!(field_of(bad(|c| c.fy = 0.0)), "fy");
    assert_eq!(field_of(bad(|c| c.cx = 900.0)), "cx");
    assert_eq!(field_of(bad(|c| c.cy = -1.0)), "cy");
    assert_eq!(field_of(bad(|c| c.position[1] = f64::INFINITY)), "position");
    assert_eq!(field_of(bad(|c| c.look_at[2] = 1e3)), "look_at");
    assert_eq!(field_of(bad(|c| c.k1 = f64::NAN)), "k1");
    assert_eq!(field_of(bad(|c| c.k2 = 11.0)), "k2");
    assert_eq!(field_of(bad(|c| c.noise_std = -0.5)), "noise_std");
    assert_eq!(field_of(bad(|c| c.noise_std = 25.0)), "noise_std");
    assert_eq!(
        field_of(bad(|c| c.point_noise_std_px = f64::NAN)),
        "point_noise_std_px"
    );
    assert_eq!(field_of(bad(|c| c.rate_hz = 0.0)), "rate_hz");
    assert!(matches!(
        bad(|c| c.look_at = c.position),
        CameraError::LookAtIsPosition { .. }
    ));
    assert!(matches!(
        bad(|c| c.look_at = [c.position[0], c.position[1], 0.0]),
        CameraError::LooksVertical { .. }
    ));
    let e = bad(|c| c.k1 = -0.8);
    assert!(
        matches!(e, CameraError::DistortionFolds { k1: -0.8, .. }),
        "{e:?}"
    );
    assert!(e.to_string().contains("folds over"));
    assert_eq!(
        bad(|c| c.fx = -3.0).to_string(),
        "camera fx = -3 is not in [1, 1e5] px"
    );
    assert!(
        Camera::new(&CameraConfig {
            width: 0,
            ..CameraConfig::default()
        })
        .is_err()
    );
    assert!(
        Renderer::new(&CameraConfig {
            rate_hz: f64::NAN,
            ..CameraConfig::default()
        })
        .is_err()
    );
}

#[test]
fn serde_partial_input_and_mode_names() {
    let c: CameraConfig =
        serde_json::from_str(r#"{"mode": "fast", "k1": 0.0, "seed": 7}"#).unwrap();
    assert_eq!(c.mode, CameraMode::Fast);
    assert_eq!((c.k1, c.seed, c.width), (0.0, 7, 800));
    assert_eq!(c.position, CameraConfig::default().position);
    let back: CameraConfig = serde_json::from_str(&serde_json::to_string(&c).unwrap()).unwrap();
    assert_eq!(back, c);
    assert!(serde_json::from_str::<CameraConfig>(r#"{"mode": "Fast"}"#).is_err());
    assert!(serde_json::from_str::<CameraConfig>(r#"{"focal": 3.0}"#).is_err());
    let render: CameraConfig = serde_json::from_str(r#"{"mode": "render"}"#).unwrap();
    assert_eq!(render.mode, CameraMode::Render);
}

#[test]
fn frame_layout_and_colours() {
    let mut r = Renderer::new(&ideal()).unwrap();
    let mut scene = Scene::default();
    let obstacle = scene.add(0.625, -0.1, 0.05, 0.2).unwrap();
    let cam = *r.camera();
    let img = render(&mut r, &scene, [f64::NAN; 3], 0);
    assert_eq!(img.len(), 800 * 600 * 3);
    // Top-left is beyond the table: background.
    assert_eq!(pixel(&img, 800, [0.5, 0.5]), BACKGROUND_RGB);
    // Table between the workspace and the table's near corner.
    let p = cam.project([0.3, -0.5, 0.0]).unwrap();
    assert_eq!(pixel(&img, 800, p), TABLE_RGB);
    // Corner dots, blue, hue 230°.
    for c in scene.workspace().corners {
        let p = cam.project([c[0], c[1], 0.0]).unwrap();
        assert_eq!(pixel(&img, 800, p), CORNER_RGB, "corner {c:?}");
    }
    assert!((hue(CORNER_RGB) - 230.0).abs() < 1.0);
    // The outline half-way along the near edge.
    let p = cam.project([0.625, -0.35, 0.0]).unwrap();
    let near_edge = (-2..=2)
        .filter(|dv| pixel(&img, 800, [p[0], p[1] + *dv as f64]) == OUTLINE_RGB)
        .count();
    assert!(near_edge >= 1, "outline not found near {p:?}");
    // The obstacle: its side facing the camera and its top, reddish brown,
    // shaded differently.
    let side = pixel(&img, 800, cam.project([0.625, -0.15, 0.1]).unwrap());
    let top = pixel(&img, 800, cam.project([0.625, -0.1, 0.2]).unwrap());
    assert_ne!(side, top);
    for rgb in [side, top] {
        assert!((hue(rgb) - hue(OBSTACLE_RGB)).abs() < 3.0, "{rgb:?}");
    }
    // The obstacle hides the table behind it.
    let behind = cam.project([0.625, 0.0, 0.0]).unwrap();
    assert_ne!(pixel(&img, 800, behind), TABLE_RGB);
    scene.remove(obstacle).unwrap();
    let img = render(&mut r, &scene, [f64::NAN; 3], 0);
    assert_eq!(pixel(&img, 800, behind), TABLE_RGB);
    // Colour choices: the marker's hue is far from everything else's.
    let marker_hue = hue(scene.marker().rgb);
    assert_eq!(marker_hue, 120.0);
    for rgb in [TABLE_RGB, CORNER_RGB, OBSTACLE_RGB] {
        let d = (hue(rgb) - marker_hue).abs();
        assert!(d > 60.0, "{rgb:?}");
    }
}

/// The centroid of the rendered marker pixels is within 0.5 px of the projected
/// marker centre all over the workspace, with and without distortion.
#[test]
fn rendered_marker_centroid_matches_projection() {
    let scene = Scene::default();
    let z = marker_z();
    for config in [ideal(), clean_distorted()] {
        let mut r = Renderer::new(&config).unwrap();
        let cam = *r.camera();
        let rgb = scene.marker().rgb;
        for (k, (x, y)) in [
            (0.625, 0.0),
            (0.45, -0.35),
            (0.80, -0.35),
            (0.80, 0.35),
            (0.45, 0.35),
            (0.52, 0.17),
            (0.71, -0.23),
        ]
        .into_iter()
        .enumerate()
        {
            let centre = [x, y, z];
            let img = render(&mut r, &scene, centre, k as u64);
            let (n, c) = centroid(&img, 800, rgb);
            let p = cam.project(centre).unwrap();
            let err = (c[0] - p[0]).hypot(c[1] - p[1]);
            assert!(n > 100, "({x}, {y}): only {n} marker pixels");
            println!(
                "k1 {}: ({x}, {y}) {n} px, centroid error {err:.3} px",
                config.k1
            );
            assert!(
                err < 0.5,
                "k1 {}: ({x}, {y}) centroid {c:?} vs {p:?}: {err} px",
                config.k1
            );
            let seen = cam.observe_marker(&scene, centre, k as u64);
            assert_eq!(seen.why, Visibility::Visible);
            assert!(seen.visible && seen.u == p[0] && seen.v == p[1]);
        }
        assert_eq!(
            r.cache_rebuilds(),
            1,
            "a moving marker never rebuilds the cache"
        );
    }
}

#[test]
fn an_obstacle_in_front_hides_the_marker() {
    let mut scene = Scene::default();
    let mut r = Renderer::new(&clean_distorted()).unwrap();
    let cam = *r.camera();
    let centre = [0.625, 0.0, marker_z()];
    let rgb = scene.marker().rgb;
    assert!(centroid(&render(&mut r, &scene, centre, 1), 800, rgb).0 > 100);
    // On the line of sight: at y = −0.35 the ray to the marker is 0.44 m high.
    let id = scene.add(0.625, -0.35, 0.06, 0.6).unwrap();
    let img = render(&mut r, &scene, centre, 1);
    assert_eq!(centroid(&img, 800, rgb).0, 0);
    let seen = cam.observe_marker(&scene, centre, 1);
    assert_eq!((seen.visible, seen.why), (false, Visibility::Occluded));
    assert!(seen.u.is_finite() && seen.v.is_finite());
    // Too low to hide it: visible again.
    scene.remove(id).unwrap();
    scene.add(0.625, -0.35, 0.06, 0.3).unwrap();
    assert!(centroid(&render(&mut r, &scene, centre, 1), 800, rgb).0 > 100);
    assert_eq!(
        cam.observe_marker(&scene, centre, 1).why,
        Visibility::Visible
    );
    // Behind the marker, an obstacle does not hide it, and the marker hides the
    // obstacle.
    let mut scene = Scene::default();
    scene.add(0.625, 0.2, 0.06, 0.5).unwrap();
    let img = render(&mut r, &scene, centre, 1);
    let (n, c) = centroid(&img, 800, rgb);
    assert!(n > 100);
    let p = cam.project(centre).unwrap();
    assert!((c[0] - p[0]).hypot(c[1] - p[1]) < 0.5);
    assert_eq!(
        cam.observe_marker(&scene, centre, 1).why,
        Visibility::Visible
    );
    // Partly hidden: fewer pixels, the fast mode looks at the centre only.
    let mut scene = Scene::default();
    scene.add(0.70, -0.35, 0.06, 0.6).unwrap();
    let partial = centroid(&render(&mut r, &scene, centre, 1), 800, rgb).0;
    assert!(partial > 0 && partial < n, "{partial} of {n}");
    assert_eq!(
        cam.observe_marker(&scene, centre, 1).why,
        Visibility::Visible
    );
}

#[test]
fn out_of_view_and_behind_the_camera() {
    let scene = Scene::default();
    let mut r = Renderer::new(&clean_distorted()).unwrap();
    let cam = *r.camera();
    let rgb = scene.marker().rgb;
    let z = marker_z();
    // Far to the right of the image.
    let seen = cam.observe_marker(&scene, [2.5, 0.0, z], 3);
    assert_eq!((seen.visible, seen.why), (false, Visibility::OutOfView));
    assert!(seen.u > 800.0);
    assert_eq!(
        centroid(&render(&mut r, &scene, [2.5, 0.0, z], 3), 800, rgb).0,
        0
    );
    // Straddling the left edge: partly rendered, but out of view.
    let edge = (0..2000)
        .map(|k| [0.625 - 0.001 * k as f64, 0.0, z])
        .find(|p| cam.project(*p).is_some_and(|uv| uv[0] < 0.0))
        .unwrap();
    let half = [edge[0] + 0.005, edge[1], edge[2]];
    assert_eq!(
        cam.observe_marker(&scene, half, 3).why,
        Visibility::OutOfView
    );
    let n = centroid(&render(&mut r, &scene, half, 3), 800, rgb).0;
    assert!(n > 0, "the visible part is rendered");
    // Behind the camera.
    let seen = cam.observe_marker(&scene, [0.625, -2.0, z], 3);
    assert_eq!((seen.visible, seen.why), (false, Visibility::BehindCamera));
    assert!(seen.u.is_nan() && seen.v.is_nan());
    assert_eq!(
        centroid(&render(&mut r, &scene, [0.625, -2.0, z], 3), 800, rgb).0,
        0
    );
    // Non-finite input.
    let seen = cam.observe_marker(&scene, [f64::NAN, 0.0, z], 3);
    assert_eq!(seen.why, Visibility::OutOfView);
    assert!(!seen.visible && seen.u.is_nan() && seen.v.is_nan());
}

#[test]
fn frames_are_deterministic_and_noise_is_per_cycle() {
    let mut scene = Scene::default();
    scene.add(0.7, 0.1, 0.04, 0.15).unwrap();
    let centre = [0.6, -0.1, marker_z()];
    let mut a = Renderer::new(&CameraConfig::default()).unwrap();
    let mut b = Renderer::new(&CameraConfig::default()).unwrap();
    let f1 = render(&mut a, &scene, centre, 17);
    assert_eq!(f1, render(&mut b, &scene, centre, 17));
    assert_eq!(f1, render(&mut a, &scene, centre, 17));
    let f2 = render(&mut a, &scene, centre, 18);
    assert_ne!(f1, f2);
    let other_seed = CameraConfig {
        seed: 99,
        ..CameraConfig::default()
    };
    assert_ne!(
        f1,
        render(&mut Renderer::new(&other_seed).unwrap(), &scene, centre, 17)
    );
    // The noise has the configured σ and no bias, and differs between cycles
    // everywhere, not just shifted in places.
    let clean_config = clean_distorted();
    let clean = render(
        &mut Renderer::new(&clean_config).unwrap(),
        &scene,
        centre,
        17,
    );
    let (mut n, mut s, mut s2, mut same) = (0.0, 0.0, 0.0, 0usize);
    for ((x, y), z) in f1.iter().zip(&clean).zip(&f2) {
        if (5..250).contains(y) {
            let d = f64::from(*x) - f64::from(*y);
            n += 1.0;
            s += d;
            s2 += d * d;
        }
        same += usize::from(x == z);
    }
    let mean = s / n;
    let std = (s2 / n - mean * mean).sqrt();
    assert!(mean.abs() < 0.02, "{mean}");
    assert!((std - 2.0).abs() < 0.05, "{std}");
    // Two independent rounded N(0, 2²) samples agree about 1/(2σ√π) = 14 % of
    // the time.
    let frac = same as f64 / f1.len() as f64;
    assert!(frac > 0.12 && frac < 0.17, "{frac}");
    // Fast mode: deterministic per cycle, σ as configured.
    let cam = *a.camera();
    let p = cam.project(centre).unwrap();
    assert_eq!(
        cam.observe_marker(&scene, centre, 5),
        cam.observe_marker(&scene, centre, 5)
    );
    let (mut s, mut s2) = ([0.0; 2], [0.0; 2]);
    let m = 20_000;
    for cycle in 0..m {
        let seen = cam.observe_marker(&scene, centre, cycle);
        for (k, v) in [seen.u - p[0], seen.v - p[1]].into_iter().enumerate() {
            s[k] += v;
            s2[k] += v * v;
        }
    }
    for k in 0..2 {
        let mean = s[k] / m as f64;
        let std = (s2[k] / m as f64 - mean * mean).sqrt();
        assert!(
            mean.abs() < 0.01 && (std - 0.2).abs() < 0.01,
            "{mean} {std}"
        );
    }
}

#[test]
fn the_background_is_cached_by_content() {
    let mut scene = Scene::default();
    let mut r = Renderer::new(&ideal()).unwrap();
    let z = marker_z();
    let first = render(&mut r, &scene, [0.6, 0.0, z], 0);
    render(&mut r, &scene, [0.7, 0.1, z], 1);
    assert_eq!(r.cache_rebuilds(), 1);
    let id = scene.add(0.6, 0.2, 0.05, 0.1).unwrap();
    let with = render(&mut r, &scene, [0.6, 0.0, z], 0);
    assert_eq!(r.cache_rebuilds(), 2);
    assert_ne!(with, first);
    // A clone, or a new scene with the same content, hits the cache.
    let copy = scene.clone();
    render(&mut r, &copy, [0.6, 0.0, z], 0);
    assert_eq!(r.cache_rebuilds(), 2);
    // A different scene with the same revision does not.
    let mut other = Scene::default();
    other.add(0.5, -0.2, 0.05, 0.1).unwrap();
    assert_eq!(other.revision(), scene.revision());
    let o = render(&mut r, &other, [0.6, 0.0, z], 0);
    assert_eq!(r.cache_rebuilds(), 3);
    assert_ne!(o, with);
    // Back to the first content: the same frame as at first.
    scene.remove(id).unwrap();
    assert_eq!(render(&mut r, &scene, [0.6, 0.0, z], 0), first);
    // A marker change alone is drawn without a rebuild.
    let rebuilds = r.cache_rebuilds();
    scene
        .set_marker(crate::Marker {
            rgb: [200, 0, 200],
            ..crate::Marker::default()
        })
        .unwrap();
    let img = render(&mut r, &scene, [0.6, 0.0, z], 0);
    assert_eq!(r.cache_rebuilds(), rebuilds);
    assert!(centroid(&img, 800, [200, 0, 200]).0 > 100);
}

#[test]
fn wrong_buffer_size_is_refused() {
    let mut r = Renderer::new(&CameraConfig {
        width: 64,
        height: 48,
        cx: 32.0,
        cy: 24.0,
        fx: 72.0,
        fy: 72.0,
        ..CameraConfig::default()
    })
    .unwrap();
    assert_eq!(r.frame_len(), 64 * 48 * 3);
    let mut out = vec![0u8; 64 * 48 * 3 - 1];
    assert_eq!(
        r.render(&Scene::default(), [0.6, 0.0, 0.3], 0, &mut out),
        Err(CameraError::BufferSize {
            expected: 9216,
            got: 9215
        })
    );
    let mut out = vec![0u8; 64 * 48 * 3];
    r.render(&Scene::default(), [0.6, 0.0, 0.3], 0, &mut out)
        .unwrap();
    assert!(format!("{r:?}").contains("rebuilds: 1"));
}

#[test]
fn scene_from_config_renders_its_obstacles() {
    let config = SceneConfig {
        obstacles: vec![Obstacle::new(0.625, 0.0, 0.08, 0.1)],
        ..SceneConfig::default()
    };
    let scene = Scene::new(&config).unwrap();
    let mut r = Renderer::new(&ideal()).unwrap();
    let img = render(&mut r, &scene, [f64::NAN; 3], 0);
    let top = r.camera().project([0.625, 0.0, 0.1]).unwrap();
    assert!((hue(pixel(&img, 800, top)) - hue(OBSTACLE_RGB)).abs() < 3.0);
}

/// Largest distance, pixels, of the projected workspace edges (at height `z`)
/// from the straight lines through their projected corners.
fn edge_sag(camera: &Camera, z: f64) -> f64 {
    let c = Workspace::default().corners;
    let mut worst: f64 = 0.0;
    for i in 0..4 {
        let (a, b) = (c[i], c[(i + 1) % 4]);
        let pa = camera.project([a[0], a[1], z]).unwrap();
        let pb = camera.project([b[0], b[1], z]).unwrap();
        let (dx, dy) = (pb[0] - pa[0], pb[1] - pa[1]);
        for k in 0..=50 {
            let t = k as f64 / 50.0;
            let p = camera
                .project([a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), z])
                .unwrap();
            let off = (dx * (p[1] - pa[1]) - dy * (p[0] - pa[0])).abs() / dx.hypot(dy);
            worst = worst.max(off);
        }
    }
    worst
}

/// Distance, pixels, between the projected workspace centre (at height `z`)
/// and the crossing of the projected diagonals, where any homography of the
/// four corners puts the centre of the rectangle.
fn centre_off_homography(camera: &Camera, z: f64) -> f64 {
    let c = Workspace::default().corners;
    let p: Vec<[f64; 2]> = c
        .iter()
        .map(|q| camera.project([q[0], q[1], z]).unwrap())
        .collect();
    // p0 + s (p2 − p0) = p1 + t (p3 − p1).
    let (d1, d2) = (
        [p[2][0] - p[0][0], p[2][1] - p[0][1]],
        [p[3][0] - p[1][0], p[3][1] - p[1][1]],
    );
    let r = [p[1][0] - p[0][0], p[1][1] - p[0][1]];
    let det = d1[0] * (-d2[1]) - d1[1] * (-d2[0]);
    let s = (r[0] * (-d2[1]) - r[1] * (-d2[0])) / det;
    let cross = [p[0][0] + s * d1[0], p[0][1] + s * d1[1]];
    let m = Workspace::default().centre();
    let centre = camera.project([m[0], m[1], z]).unwrap();
    (centre[0] - cross[0]).hypot(centre[1] - cross[1])
}

#[test]
fn strong_distortion_bends_the_workspace_by_pixels() {
    let default = Camera::new(&clean_distorted()).unwrap();
    let strong_config = clean_distorted().with_strong_distortion();
    assert_eq!((strong_config.k1, strong_config.k2), (-1.5, 1.2));
    let strong = Camera::new(&strong_config).unwrap();
    let (mz, tz) = (marker_z(), 0.0);
    let (sag_default, sag_marker, sag_table) = (
        edge_sag(&default, mz),
        edge_sag(&strong, mz),
        edge_sag(&strong, tz),
    );
    assert!(sag_default < 0.1, "{sag_default}");
    assert!((2.0..2.5).contains(&sag_marker), "{sag_marker}");
    assert!((2.5..3.1).contains(&sag_table), "{sag_table}");
    let (off_default, off_strong) = (
        centre_off_homography(&default, mz),
        centre_off_homography(&strong, mz),
    );
    assert!(off_default < 0.15, "{off_default}");
    assert!(off_strong > 2.0, "{off_strong}");
    // The whole table is still in the image.
    let s = Scene::default();
    for x in s.table_x() {
        for y in s.table_y() {
            let uv = strong.project([x, y, 0.0]).unwrap();
            assert!(strong.contains(uv, 10.0), "{uv:?}");
        }
    }
    // Any image size: the lens never folds over.
    let big = CameraConfig {
        width: 4096,
        height: 4096,
        cx: 2048.0,
        cy: 2048.0,
        ..strong_config
    };
    big.validate().unwrap();
    println!(
        "edge sag: default {sag_default:.2} px, strong {sag_marker:.2} px (marker), \
         {sag_table:.2} px (table); centre off the corner homography: \
         {off_default:.2} px vs {off_strong:.2} px"
    );
}

#[test]
fn a_moved_camera_turns_and_shifts_rigidly() {
    let camera = Camera::new(&ideal()).unwrap();
    // Identity.
    let same = camera.moved([0.0; 3], [0.0; 3], 0.0).unwrap();
    assert_eq!(
        (same.rotation(), same.position()),
        (camera.rotation(), camera.position())
    );
    // A shift moves the centre and keeps the axes: a point moved with it
    // projects where it did.
    let p = [0.6, 0.1, 0.3];
    let shift = [0.01, -0.02, 0.005];
    let shifted = camera.moved(shift, [0.0, 0.0, 1.0], 0.0).unwrap();
    assert_eq!(shifted.rotation(), camera.rotation());
    let a = camera.project(p).unwrap();
    let b = shifted
        .project([p[0] + shift[0], p[1] + shift[1], p[2] + shift[2]])
        .unwrap();
    assert!((a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9);
    // A turn about the vertical through the camera: a point turned with it
    // projects where it did; the horizon stays level, and the configuration
    // rebuilds the same camera.
    let angle = 0.5f64.to_radians();
    let turned = camera.moved([0.0; 3], [0.0, 0.0, 2.0], angle).unwrap();
    let c = camera.position();
    let (s, co) = angle.sin_cos();
    let d = [p[0] - c[0], p[1] - c[1], p[2] - c[2]];
    let q = [
        c[0] + co * d[0] - s * d[1],
        c[1] + s * d[0] + co * d[1],
        c[2] + d[2],
    ];
    let a2 = turned.project(q).unwrap();
    assert!((a[0] - a2[0]).abs() < 1e-9 && (a[1] - a2[1]).abs() < 1e-9);
    let rebuilt = Camera::new(turned.config()).unwrap();
    for (r1, r2) in rebuilt.rotation().iter().zip(turned.rotation().iter()) {
        for (x, y) in r1.iter().zip(r2) {
            assert!((x - y).abs() < 1e-12);
        }
    }
    // Half a degree of pan moves a fixed point by about fx·0.5° ≈ 7.9 px.
    let moved_px = turned.project(p).unwrap();
    let du = (moved_px[0] - a[0]).hypot(moved_px[1] - a[1]);
    assert!((7.0..8.5).contains(&du), "{du}");
    // A roll about the optical axis is kept in the camera.
    let forward = camera.rotation()[2];
    let rolled = camera.moved([0.0; 3], forward, 0.1).unwrap();
    let centre_ray = rolled.pixel_ray(400.0, 300.0).unwrap();
    assert!((0..3).all(|i| (centre_ray[i] - forward[i]).abs() < 1e-9));
    assert!(
        rolled.rotation()[0][2].abs() > 0.05,
        "rolled: x axis not level"
    );
    // Refused.
    assert!(
        camera
            .moved([f64::NAN, 0.0, 0.0], [0.0, 0.0, 1.0], 0.0)
            .is_err()
    );
    assert!(camera.moved([0.0; 3], [0.0; 3], 0.1).is_err());
    assert!(
        camera
            .moved([0.0; 3], [0.0, 0.0, 1.0], f64::INFINITY)
            .is_err()
    );
    assert!(
        camera
            .moved([200.0, 0.0, 0.0], [0.0, 0.0, 1.0], 0.0)
            .is_err()
    );
}

use super::*;
use crate::transfer::reward::point_polyline_distance;
use mimic_sim::{CameraConfig, EePlane, Marker};
use std::sync::OnceLock;
use std::time::Instant;

fn camera() -> Camera {
    Camera::new(&CameraConfig::default()).expect("default camera")
}

fn plane_z() -> f64 {
    EePlane::default().z() + Marker::default().offset
}

/// The synthetic image model, fitted once for all tests.
fn model() -> &'static HumanModel {
    static MODEL: OnceLock<HumanModel> = OnceLock::new();
    MODEL.get_or_init(|| {
        let t0 = Instant::now();
        let m = synthetic_image_model(
            &camera(),
            plane_z(),
            &TableObstacleOptions::default(),
            &ImageFitOptions::default(),
        )
        .expect("fit");
        eprintln!(
            "fitted the image model on {} demos in {:.2} s: {} PCA components, {} DCS units",
            TableObstacleOptions::default().count,
            t0.elapsed().as_secs_f64(),
            m.shape.pca.len(),
            m.dcs.len()
        );
        m
    })
}

/// The four-corner map of the default camera at the marker plane (as the
/// robot would observe it).
fn map() -> FourCornerMap {
    let c = camera();
    let table = [[0.45, -0.35], [0.80, -0.35], [0.80, 0.35], [0.45, 0.35]];
    let image = table.map(|[x, y]| c.project([x, y, plane_z()]).expect("corner"));
    FourCornerMap::new(table, image).expect("map")
}

fn temp(name: &str, text: &str) -> std::path::PathBuf {
    let p = std::env::temp_dir().join(format!("mimic-human-{}-{name}", std::process::id()));
    std::fs::write(&p, text).expect("write temp file");
    p
}

#[test]
fn projected_demos_stay_inside_the_image() {
    let cam = camera();
    let (demos, table) =
        table::table_obstacle_demos(&TableObstacleOptions::default()).expect("demos");
    let (img, itable) = image_demos(&cam, plane_z(), &demos, &table).expect("image demos");
    assert_eq!(itable.names, IMAGE_CONSTRAINTS);
    assert_eq!(itable.ids, table.ids);
    let (mut umin, mut umax, mut vmin, mut vmax) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for (d, i) in demos.iter().zip(&img) {
        assert_eq!((d.id.as_str(), &d.t), (i.id.as_str(), &i.t));
        i.validate().expect("valid");
        for p in &i.points {
            assert!(cam.contains([p.x, p.y], 0.0), "{}: {p}", i.id);
            assert_eq!(p.z, 0.0);
            (umin, umax) = (umin.min(p.x), umax.max(p.x));
            (vmin, vmax) = (vmin.min(p.y), vmax.max(p.y));
        }
    }
    eprintln!("image demos span u {umin:.0}..{umax:.0}, v {vmin:.0}..{vmax:.0} px");
    // The paths are big enough in the image to be worth imitating.
    assert!(umax - umin > 50.0 && vmax - vmin > 50.0);
    let radii: Vec<f64> = itable.values.iter().map(|r| r[2]).collect();
    eprintln!(
        "obstacle radii {:.1}..{:.1} px",
        radii.iter().copied().fold(f64::MAX, f64::min),
        radii.iter().copied().fold(f64::MIN, f64::max)
    );
    for (row, irow) in table.values.iter().zip(&itable.values) {
        let c = cam.project([row[0], row[1], plane_z()]).expect("centre");
        assert_eq!([irow[0], irow[1]], c);
        // The circle is about the rim's size.
        let rim = cam
            .project([row[0] + row[2], row[1], plane_z()])
            .expect("rim");
        let r_side = (rim[0] - c[0]).hypot(rim[1] - c[1]);
        assert!(
            irow[2] > 0.5 * r_side && irow[2] < 1.2 * r_side,
            "{irow:?} {r_side}"
        );
    }
    let e = image_demos(
        &cam,
        plane_z(),
        &demos,
        &ConstraintTable {
            names: vec!["obstacle_x".into(), "obstacle_r".into()],
            ids: vec![],
            values: vec![],
            source: "t.csv".into(),
        },
    )
    .expect_err("partial")
    .to_string();
    assert!(e.contains("`obstacle_y`") && e.contains("t.csv"), "{e}");
}

#[test]
fn the_image_model_goes_round_a_mid_range_obstacle() {
    let m = model();
    assert_eq!(m.constraint_names(), RELATIVE_CONSTRAINTS);
    assert!(
        m.synthetic
            .as_deref()
            .is_some_and(|s| s.contains("SYNTHETIC"))
    );
    let cam = camera();
    let z = plane_z();
    let start = cam
        .project([table::NOMINAL_START[0], table::NOMINAL_START[1], z])
        .expect("start");
    let end = cam
        .project([table::NOMINAL_END[0], table::NOMINAL_END[1], z])
        .expect("end");
    // Mid-range obstacles: middle of the line, middle radius, and two more.
    for (p, r) in [(0.5, 0.045), (0.42, 0.03), (0.58, 0.06)] {
        let x = table::NOMINAL_START[0] + p * (table::NOMINAL_END[0] - table::NOMINAL_START[0]);
        let y = table::NOMINAL_START[1] + p * (table::NOMINAL_END[1] - table::NOMINAL_START[1]);
        let circle = project_obstacle(&cam, z, x, y, r).expect("circle");
        let source = HumanSource::Model(Box::new(m.clone()));
        let task = source
            .task(None, start, end, Some(circle), &map(), 20)
            .expect("task");
        assert_eq!(task.human.len(), 20);
        let d = |a: [f64; 2], b: [f64; 2]| (a[0] - b[0]).hypot(a[1] - b[1]);
        assert!(
            d(task.human[0], start) < 1.0,
            "{:?} vs {start:?}",
            task.human[0]
        );
        assert!(
            d(task.human[19], end) < 1.0,
            "{:?} vs {end:?}",
            task.human[19]
        );
        assert_eq!(
            (task.start, task.end, task.obstacle),
            (start, end, Some(circle))
        );
        let clearance = point_polyline_distance(circle.center, &task.human) - circle.radius;
        eprintln!(
            "obstacle p {p} r {r} m = {:.1} px: generated path clears it by {clearance:.1} px",
            circle.radius
        );
        assert!(clearance > 2.0, "clearance {clearance} px");
    }
    // Over the whole training range (straight line through the obstacle):
    // the generated path keeps out of the circle.
    let mut worst = f64::INFINITY;
    for i in 0..=6 {
        for j in 0..=6 {
            let p = 0.36 + 0.28 * f64::from(i) / 6.0;
            let r = 0.021 + 0.048 * f64::from(j) / 6.0;
            let x = table::NOMINAL_START[0];
            let y = table::NOMINAL_START[1] + p * (table::NOMINAL_END[1] - table::NOMINAL_START[1]);
            let circle = project_obstacle(&cam, z, x, y, r).expect("circle");
            let task = HumanSource::Model(Box::new(m.clone()))
                .task(None, start, end, Some(circle), &map(), 20)
                .expect("task");
            worst = worst.min(point_polyline_distance(circle.center, &task.human) - circle.radius);
        }
    }
    eprintln!("smallest clearance over the training range: {worst:.1} px");
    assert!(worst > 0.0, "{worst}");
    // Deterministic for a seed (same model, same path) and JSON round trip.
    let back = HumanModel::from_json(&m.to_json().expect("json")).expect("read");
    let circle = project_obstacle(&cam, z, 0.65, 0.0, 0.045).expect("circle");
    let a =
        HumanSource::Model(Box::new(m.clone())).task(None, start, end, Some(circle), &map(), 20);
    let b = HumanSource::Model(Box::new(back)).task(None, start, end, Some(circle), &map(), 20);
    let (a, b) = (a.expect("a"), b.expect("b"));
    for (p, q) in a.human.iter().zip(&b.human) {
        assert!((p[0] - q[0]).abs() < 1e-6 && (p[1] - q[1]).abs() < 1e-6);
    }
    // Without an obstacle the model cannot say where to go round.
    let e = HumanSource::Model(Box::new(m.clone()))
        .task(None, start, end, None, &map(), 20)
        .expect_err("needs the obstacle")
        .to_string();
    assert!(
        e.contains("`obstacle_along`") && e.contains("no obstacle"),
        "{e}"
    );
    // Nor place a path on a start that is its end.
    let e = HumanSource::Model(Box::new(m.clone()))
        .task(None, start, start, Some(circle), &map(), 20)
        .expect_err("start = end")
        .to_string();
    assert!(e.contains("coincide"), "{e}");
}

/// The image model of the spread synthetic demos, fitted once for all
/// tests.
fn spread_model() -> &'static HumanModel {
    static MODEL: OnceLock<HumanModel> = OnceLock::new();
    MODEL.get_or_init(|| {
        let t0 = Instant::now();
        let m = synthetic_image_model(
            &camera(),
            plane_z(),
            &spread_table_options(),
            &ImageFitOptions::default(),
        )
        .expect("fit");
        eprintln!(
            "fitted the spread image model ({}) in {:.2} s: {} PCA components, {} DCS units, ranges {:?}",
            m.synthetic.as_deref().and_then(|s| s.rsplit("; ").next()).unwrap_or("?"),
            t0.elapsed().as_secs_f64(),
            m.shape.pca.len(),
            m.dcs.len(),
            m.constraints
        );
        m
    })
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

#[test]
fn relative_constraints_are_measured_along_and_left_of_the_line() {
    // A movement to the right; an obstacle above it on screen (smaller v)
    // is to its left: positive across.
    let (s, e) = ([100.0, 200.0], [300.0, 200.0]);
    let c = ImageCircle {
        center: [150.0, 180.0],
        radius: 10.0,
    };
    let r = RelativeObstacle::of(s, e, c).expect("relative");
    assert!((r.along - 0.25).abs() < 1e-12, "{r:?}");
    assert!((r.across - 0.1).abs() < 1e-12, "{r:?}");
    assert!((r.radius - 0.05).abs() < 1e-12, "{r:?}");
    assert_eq!(r.values(), [r.along, r.across, r.radius]);
    let back = r.circle(s, e);
    assert!(dist(back.center, c.center) < 1e-9 && (back.radius - c.radius).abs() < 1e-12);
    // Turned, scaled and moved together, the numbers stay.
    let (angle, k, shift) = (2.1_f64, 0.37, [40.0, -7.0]);
    let f = |p: [f64; 2]| {
        [
            shift[0] + k * (angle.cos() * p[0] - angle.sin() * p[1]),
            shift[1] + k * (angle.sin() * p[0] + angle.cos() * p[1]),
        ]
    };
    let moved = ImageCircle {
        center: f(c.center),
        radius: k * c.radius,
    };
    let r2 = RelativeObstacle::of(f(s), f(e), moved).expect("relative");
    for (a, b) in r.values().iter().zip(r2.values()) {
        assert!((a - b).abs() < 1e-12, "{r:?} vs {r2:?}");
    }
    // Reflected about the line, across changes sign and nothing else.
    let mirrored = ImageCircle {
        center: reflect(c.center, s, e),
        radius: c.radius,
    };
    let m = RelativeObstacle::of(s, e, mirrored).expect("relative");
    assert!((m.along - r.along).abs() < 1e-12 && (m.across + r.across).abs() < 1e-12);
    // No line, no relative obstacle.
    assert_eq!(RelativeObstacle::of(s, s, c), None);
}

/// The relative across of `path` where it first reaches `along` of the
/// line from `s` to `e` (linear between samples).
fn passing_across(path: &[[f64; 2]], s: [f64; 2], e: [f64; 2], along: f64) -> f64 {
    let rel = |p: [f64; 2]| {
        RelativeObstacle::of(
            s,
            e,
            ImageCircle {
                center: p,
                radius: 0.0,
            },
        )
        .expect("relative")
    };
    for w in path.windows(2) {
        let (a, b) = (rel(w[0]), rel(w[1]));
        if (a.along - along) * (b.along - along) <= 0.0 && a.along != b.along {
            let f = (along - a.along) / (b.along - a.along);
            return a.across + f * (b.across - a.across);
        }
    }
    f64::NAN
}

/// Start and end pairs (table metres) over the workspace: long and short,
/// across the image and into it, both ways.
const PAIRS: [([f64; 2], [f64; 2]); 8] = [
    ([0.65, -0.27], [0.65, 0.27]),
    ([0.65, 0.27], [0.65, -0.27]),
    ([0.48, -0.30], [0.77, -0.30]),
    ([0.77, 0.30], [0.48, 0.30]),
    ([0.47, -0.33], [0.78, 0.33]),
    ([0.60, 0.10], [0.60, 0.33]),
    ([0.70, -0.10], [0.52, 0.05]),
    ([0.78, -0.20], [0.55, 0.00]),
];

#[test]
fn a_model_of_spread_demos_goes_round_every_obstacle_on_either_side() {
    let m = spread_model();
    assert_eq!(m.constraint_names(), RELATIVE_CONSTRAINTS);
    let cam = camera();
    let z = plane_z();
    let project = |p: [f64; 2]| cam.project([p[0], p[1], z]).expect("projects");
    let source = HumanSource::Model(Box::new(m.clone()));
    let (mut worst, mut worst_at) = (f64::INFINITY, String::new());
    let (mut paths, mut mirrored, mut elapsed) = (0_u32, 0_u32, 0.0);
    let (mut infeasible, mut near_end) = (0_u32, 0_u32);
    for (s, e) in PAIRS {
        let len = dist(s, e);
        assert!(len >= 0.22, "{s:?} {e:?}");
        let d = [(e[0] - s[0]) / len, (e[1] - s[1]) / len];
        let left = [-d[1], d[0]];
        let (s_px, e_px) = (project(s), project(e));
        for along in [0.35, 0.5, 0.65] {
            for fraction in [-0.5, -0.25, 0.0, 0.25, 0.5] {
                for radius in [0.02, 0.035, 0.05] {
                    let off = fraction * radius;
                    let c = [
                        s[0] + along * (e[0] - s[0]) + off * left[0],
                        s[1] + along * (e[1] - s[1]) + off * left[1],
                    ];
                    let circle = project_obstacle(&cam, z, c[0], c[1], radius).expect("circle");
                    let rel = RelativeObstacle::of(s_px, e_px, circle).expect("relative");
                    if must_mirror(m, &rel).expect("side") {
                        mirrored += 1;
                    }
                    let t0 = Instant::now();
                    let task = source
                        .task(None, s_px, e_px, Some(circle), &map(), 20)
                        .expect("task");
                    elapsed += t0.elapsed().as_secs_f64();
                    paths += 1;
                    assert_eq!(task.human.len(), 20);
                    assert_eq!((task.human[0], task.human[19]), (s_px, e_px));
                    let clearance =
                        point_polyline_distance(circle.center, &task.human) - circle.radius;
                    // The evaluation keeps the rim 4 cm from the start and
                    // end (scenes.rs); and seen from the side, a disc near
                    // the start or end of a movement into the image can
                    // have the start or end nearly inside its round image
                    // circle, where no path clears it by 2 px.
                    let gap = dist(s, c).min(dist(e, c)) - radius;
                    let room =
                        dist(s_px, circle.center).min(dist(e_px, circle.center)) - circle.radius;
                    if gap < 0.04 {
                        near_end += 1;
                        continue;
                    }
                    if room < 4.0 {
                        eprintln!(
                            "no room: {s:?}->{e:?} along {along} across {fraction} r radius {radius} m: the start or end is {room:.1} px from the circle; the path clears it by {clearance:.1} px"
                        );
                        infeasible += 1;
                        // It comes no nearer than its own start or end.
                        assert!(clearance >= room - 0.5, "{clearance} px, room {room} px");
                        continue;
                    }
                    if clearance < 4.0 {
                        eprintln!(
                            "close: {s:?}->{e:?} along {along} across {fraction} r radius {radius} m ({rel:?}): {clearance:.1} px"
                        );
                    }
                    if clearance < worst {
                        worst = clearance;
                        worst_at = format!(
                            "{s:?}->{e:?} along {along} across {fraction} r radius {radius} m ({rel:?}, {:.1} px)",
                            circle.radius
                        );
                    }
                    // Off the line by half its radius, the path goes round
                    // the side away from the offset: where it passes the
                    // centre (along the line) it is across the line from
                    // it. (Nearer the line either side is right: the demos
                    // cover a little of the passing side, and seen from
                    // the side an offset in depth looks smaller.)
                    if fraction.abs() >= 0.5 {
                        let side = passing_across(&task.human, s_px, e_px, rel.along);
                        assert!(
                            side * rel.across < 0.0,
                            "{s:?}->{e:?} along {along} across {fraction} r: passes at {side} for an obstacle at {rel:?}"
                        );
                    }
                }
            }
        }
    }
    eprintln!(
        "{paths} paths ({mirrored} mirrored; {near_end} with the rim within 4 cm of the start or end, {infeasible} more with the start or end within 4 px of the circle): smallest clearance of the others {worst:.1} px at {worst_at}; {:.1} us per path",
        1e6 * elapsed / f64::from(paths)
    );
    assert!(mirrored > 0 && mirrored < paths);
    assert!(worst >= 2.0, "clearance {worst} px at {worst_at}");
}

#[test]
fn an_old_model_with_absolute_constraints_still_works_as_before() {
    // Fitted as image models were before the relative constraints.
    let cam = camera();
    let (demos, table) =
        table::table_obstacle_demos(&TableObstacleOptions::default()).expect("demos");
    let (img, itable) = image_demos(&cam, plane_z(), &demos, &table).expect("image demos");
    let old = fit_points_model(&img, &itable, &ImageFitOptions::default()).expect("fit");
    assert_eq!(old.constraint_names(), IMAGE_CONSTRAINTS);
    let p = temp("old-model.json", &old.to_json().expect("json"));
    let source = HumanSource::from_model_file(&p).expect("an old file loads");
    std::fs::remove_file(&p).ok();
    let start = cam
        .project([table::NOMINAL_START[0], table::NOMINAL_START[1], plane_z()])
        .expect("start");
    let end = cam
        .project([table::NOMINAL_END[0], table::NOMINAL_END[1], plane_z()])
        .expect("end");
    let circle = project_obstacle(&cam, plane_z(), 0.65, 0.0, 0.045).expect("circle");
    let task = source
        .task(None, start, end, Some(circle), &map(), 20)
        .expect("task");
    // The path it gave before: the model asked with the circle in pixels.
    let before = old
        .generate(&GenerateRequest {
            start: vec![Vector3::new(start[0], start[1], 0.0)],
            end: vec![Vector3::new(end[0], end[1], 0.0)],
            constraints: IMAGE_CONSTRAINTS
                .iter()
                .map(|n| (*n).to_owned())
                .zip([circle.center[0], circle.center[1], circle.radius])
                .collect(),
            samples: Some(20),
        })
        .expect("generate");
    let Trajectory::Points(before) = before.demo else {
        panic!("points")
    };
    for (a, b) in task.human.iter().zip(&before.points) {
        assert!(dist(*a, [b.x, b.y]) < 1e-9, "{a:?} vs {b}");
    }
    assert!(point_polyline_distance(circle.center, &task.human) > circle.radius + 2.0);
}

#[test]
fn csv_paths_are_placed_on_the_constraints_start_and_end() {
    // A bowed path from (100, 100) to (200, 100).
    let mut text = String::from("demo,t,u,v\n");
    for k in 0..=10 {
        let s = f64::from(k) / 10.0;
        let (u, v) = (
            100.0 + 100.0 * s,
            100.0 - 30.0 * (std::f64::consts::PI * s).sin(),
        );
        text.push_str(&format!("bow,{s},{u},{v}\n"));
    }
    let p = temp("bow.csv", &text);
    let source = HumanSource::from_csv_file(&p, CsvUnit::Pixels).expect("csv");
    std::fs::remove_file(&p).ok();
    // Turned a quarter turn (to run down the image) and halved, moved.
    let (start, end) = ([400.0, 300.0], [400.0, 350.0]);
    let task = source
        .task(None, start, end, None, &map(), 11)
        .expect("task");
    assert_eq!((task.human[0], task.human[10]), (start, end));
    for (k, h) in task.human.iter().enumerate() {
        let s = k as f64 / 10.0;
        // (du, dv) = (100 s, −30 sin πs) turned by +90° (u → v) and halved:
        // (−dv, du) / 2.
        let want = [
            400.0 + 15.0 * (std::f64::consts::PI * s).sin(),
            300.0 + 50.0 * s,
        ];
        assert!(dist(*h, want) < 1e-9, "{k}: {h:?} vs {want:?}");
    }
    // The other way round, the bow stays on the path's own left.
    let back = source
        .task(None, [200.0, 100.0], [100.0, 100.0], None, &map(), 11)
        .expect("task");
    assert!(
        (back.human[5][1] - 130.0).abs() < 1e-9,
        "{:?}",
        back.human[5]
    );
    // Nothing to place it on.
    let e = source
        .task(None, start, start, None, &map(), 11)
        .expect_err("start = end")
        .to_string();
    assert!(e.contains("coincide"), "{e}");
}

#[test]
fn too_short_or_closed_csv_paths_are_refused_by_file_and_demo() {
    let map = map();
    let p = temp(
        "short.csv",
        "demo,t,u,v\n\
         two,0,1,2\ntwo,1,5,6\n\
         still,0,1,2\nstill,1,1,2\nstill,2,1,2\n\
         almost,0,1000,2000\nalmost,1,1000,2000.0000000001\nalmost,2,1010,2000\n\
         loop,0,10,10\nloop,1,20,10\nloop,2,20,20\nloop,3,10,10\n",
    );
    let source = HumanSource::from_csv_file(&p, CsvUnit::Pixels).expect("csv");
    let file = p.display().to_string();
    for (index, id, distinct) in [(0, "two", 2), (1, "still", 1), (2, "almost", 2)] {
        let e = source
            .task(Some(index), [0.0, 0.0], [10.0, 0.0], None, &map, 5)
            .expect_err(id);
        match &e {
            HumanTaskError::TooFewPoints {
                file: f,
                demo,
                distinct: got,
                ..
            } => assert_eq!(
                (f.as_str(), demo.as_str(), *got),
                (file.as_str(), id, distinct)
            ),
            other => panic!("{id}: {other}"),
        }
        let e = e.to_string();
        assert!(
            e.contains(&file) && e.contains(&format!("`{id}`")) && e.contains("at least 3"),
            "{e}"
        );
    }
    let e = source
        .task(Some(3), [0.0, 0.0], [10.0, 0.0], None, &map, 5)
        .expect_err("loop");
    assert!(
        matches!(&e, HumanTaskError::EndsCoincide { demo, at, .. } if demo == "loop" && *at == [10.0, 10.0]),
        "{e}"
    );
    let e = e.to_string();
    assert!(
        e.contains(&file) && e.contains("`loop`") && e.contains("cannot be placed"),
        "{e}"
    );
    std::fs::remove_file(&p).ok();
    assert_eq!(distinct_points(&[], 3), 0);
    assert_eq!(distinct_points(&[[1.0, 1.0]; 4], 3), 1);
    assert_eq!(
        distinct_points(&[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]], 3),
        3
    );
}

#[test]
fn fitting_is_deterministic_for_a_seed() {
    let cam = camera();
    let o = TableObstacleOptions {
        count: 20,
        ..TableObstacleOptions::default()
    };
    let f = ImageFitOptions {
        samples: 20,
        ..ImageFitOptions::default()
    };
    let a = synthetic_image_model(&cam, plane_z(), &o, &f).expect("a");
    let b = synthetic_image_model(&cam, plane_z(), &o, &f).expect("b");
    assert_eq!(a, b);
}

#[test]
fn csv_in_metres_maps_through_the_four_corner_map() {
    let map = map();
    let p = temp(
        "metres.csv",
        "# a hand in table metres\ndemo,t,x,y\na,0.0,0.50,-0.20\na,0.5,0.60,0.00\na,1.0,0.70,0.20\n",
    );
    let source = HumanSource::from_csv_file(&p, CsvUnit::Metres).expect("csv");
    // The constraint's start and end are where the path's own ends map:
    // the path is used as tracked.
    let (start, end) = (
        map.to_image([0.50, -0.20]).expect("start"),
        map.to_image([0.70, 0.20]).expect("end"),
    );
    let task = source
        .task(Some(0), start, end, None, &map, 5)
        .expect("task");
    let want = [
        [0.50, -0.20],
        [0.55, -0.10],
        [0.60, 0.00],
        [0.65, 0.10],
        [0.70, 0.20],
    ];
    // The samples map exactly; between them the path is interpolated in
    // time in the image.
    assert!(task.human.iter().flatten().all(|v| v.is_finite()));
    for (k, w) in [(0, want[0]), (2, want[2]), (4, want[4])] {
        let m = map.to_image(w).expect("maps");
        assert!((task.human[k][0] - m[0]).abs() < 1e-9 && (task.human[k][1] - m[1]).abs() < 1e-9);
    }
    // It is where the camera would have seen it (no distortion beyond a few px).
    let cam = camera();
    let seen = cam.project([0.60, 0.0, plane_z()]).expect("seen");
    assert!((task.human[2][0] - seen[0]).hypot(task.human[2][1] - seen[1]) < 3.0);
    assert_eq!((task.start, task.end, task.obstacle), (start, end, None));
    assert_eq!((task.human[0], task.human[4]), (start, end));
    // The same file read as pixels, placed on its own ends, is taken as it
    // is.
    let px = HumanSource::from_csv_file(&p, CsvUnit::Pixels).expect("csv");
    let t = px
        .task(None, [0.50, -0.20], [0.70, 0.20], None, &map, 3)
        .expect("task");
    for (got, want) in t
        .human
        .iter()
        .zip([[0.50, -0.20], [0.60, 0.00], [0.70, 0.20]])
    {
        assert!((got[0] - want[0]).abs() < 1e-12 && (got[1] - want[1]).abs() < 1e-12);
    }
    std::fs::remove_file(&p).ok();
}

#[test]
fn csv_resampling_is_equally_spaced_in_time() {
    // u = 100 + 100 t at uneven times: equal times give equal steps in u;
    // resampling by index would not.
    let times = [0.0, 0.05, 0.1, 0.5, 0.55, 1.6, 2.0];
    let mut text = String::from("demo,t,u,v\n");
    for (d, shift) in [("first", 0.0), ("second", 50.0)] {
        for t in times {
            text.push_str(&format!(
                "{d},{t},{},{}\n",
                100.0 + 100.0 * t,
                300.0 - shift * t
            ));
        }
    }
    let p = temp("uneven.csv", &text);
    let source = HumanSource::from_csv_file(&p, CsvUnit::Pixels).expect("csv");
    // Placed on its own start and end: as tracked.
    let task = source
        .task(Some(1), [100.0, 300.0], [300.0, 200.0], None, &map(), 9)
        .expect("task");
    for (i, h) in task.human.iter().enumerate() {
        let t = 2.0 * i as f64 / 8.0;
        assert!((h[0] - (100.0 + 100.0 * t)).abs() < 1e-9, "{i}: {h:?}");
        assert!((h[1] - (300.0 - 50.0 * t)).abs() < 1e-9, "{i}: {h:?}");
    }
    assert_eq!(resample_time(&[0.0], &[[1.0, 2.0]], 3), vec![[1.0, 2.0]; 3]);
    std::fs::remove_file(&p).ok();
}

#[test]
fn bad_inputs_give_named_errors() {
    let map = map();
    // A missing file.
    let missing = std::env::temp_dir().join("mimic-human-no-such-file.json");
    let e = load_model(&missing).expect_err("missing").to_string();
    assert!(e.contains("mimic-human-no-such-file.json"), "{e}");
    let e = load_csv(&missing, CsvUnit::Pixels)
        .expect_err("missing")
        .to_string();
    assert!(e.contains("mimic-human-no-such-file.json"), "{e}");
    // Not a model.
    let p = temp("garbage.json", "{\"format_version\": 1}");
    let e = load_model(&p).expect_err("garbage").to_string();
    assert!(
        e.contains("garbage.json") && e.contains("not usable"),
        "{e}"
    );
    std::fs::remove_file(&p).ok();
    // A model in metres.
    let mut metres = model().clone();
    metres.options.unit = "m".into();
    let p = temp("metres.json", &metres.to_json().expect("json"));
    let e = load_model(&p).expect_err("metres").to_string();
    assert!(
        e.contains("metres.json") && e.contains("unit is `m`, not `px`"),
        "{e}"
    );
    std::fs::remove_file(&p).ok();
    // A good model file loads.
    let p = temp("good.json", &model().to_json().expect("json"));
    assert!(matches!(
        HumanSource::from_model_file(&p),
        Ok(HumanSource::Model(_))
    ));
    std::fs::remove_file(&p).ok();
    // CSV problems.
    for (name, text, unit, want) in [
        (
            "uv-m.csv",
            "demo,t,u,v\na,0,1,2\n",
            CsvUnit::Metres,
            "human_units = m",
        ),
        (
            "u-only.csv",
            "demo,t,u,y\na,0,1,2\n",
            CsvUnit::Pixels,
            "mixes",
        ),
        (
            "v-only.csv",
            "demo,t,x,v\na,0,1,2\n",
            CsvUnit::Pixels,
            "mixes",
        ),
        ("u-no-v.csv", "demo,t,u\na,0,1\n", CsvUnit::Pixels, "no `v`"),
        (
            "z.csv",
            "demo,t,x,y,z\na,0,1,2,3\n",
            CsvUnit::Metres,
            "`z` column",
        ),
        (
            "bad-number.csv",
            "demo,t,u,v\na,0,1,oops\n",
            CsvUnit::Pixels,
            ":2:4 (column `v`)",
        ),
        (
            "no-rows.csv",
            "demo,t,u,v\n",
            CsvUnit::Pixels,
            "no data rows",
        ),
    ] {
        let p = temp(name, text);
        let e = load_csv(&p, unit).expect_err(name).to_string();
        assert!(e.contains(name) && e.contains(want), "{name}: {e}");
        std::fs::remove_file(&p).ok();
    }
    // Demo index out of range, and no index for several demos.
    let p = temp(
        "two.csv",
        "demo,t,u,v\na,0,1,2\na,1,2,3\nb,0,1,2\nb,1,2,3\n",
    );
    let s = HumanSource::from_csv_file(&p, CsvUnit::Pixels).expect("csv");
    let e = s
        .task(Some(2), [0.0; 2], [0.0; 2], None, &map, 5)
        .expect_err("range")
        .to_string();
    assert!(
        e.contains("demo 2 is out of range") && e.contains("holds 2 demos"),
        "{e}"
    );
    let e = s
        .task(None, [0.0; 2], [0.0; 2], None, &map, 5)
        .expect_err("index")
        .to_string();
    assert!(e.contains("two.csv holds 2 human demos"), "{e}");
    let e = s
        .task(Some(0), [0.0; 2], [0.0; 2], None, &map, 1)
        .expect_err("n")
        .to_string();
    assert!(e.contains("1 way points"), "{e}");
    std::fs::remove_file(&p).ok();
    // A model needing a constraint no scenario gives.
    let mut odd = model().clone();
    odd.constraints[1].name = "table_colour".into();
    let e = HumanSource::Model(Box::new(odd))
        .task(
            None,
            [0.0; 2],
            [1.0; 2],
            Some(ImageCircle {
                center: [0.0; 2],
                radius: 1.0,
            }),
            &map,
            5,
        )
        .expect_err("odd")
        .to_string();
    assert!(e.contains("`table_colour`"), "{e}");
    // Fitting needs the image obstacle columns.
    let e = fit_image_model(
        &[],
        &ConstraintTable {
            names: vec!["obstacle_u".into()],
            ids: vec![],
            values: vec![],
            source: "c.csv".into(),
        },
        &ImageFitOptions::default(),
    )
    .expect_err("columns")
    .to_string();
    assert!(e.contains("c.csv") && e.contains("`obstacle_v`"), "{e}");
    assert_eq!("m".parse::<CsvUnit>(), Ok(CsvUnit::Metres));
    assert!("mm".parse::<CsvUnit>().is_err());
}

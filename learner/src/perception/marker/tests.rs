use super::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

#[path = "../../../tests/support/synth.rs"]
pub(crate) mod synth;
use synth::{BLUE, Canvas, GREEN, GREY};

fn image(c: &Canvas) -> RgbImage<'_> {
    RgbImage::new(c.width, c.height, c.stride, &c.data).unwrap()
}

fn tracker() -> MarkerTracker {
    MarkerTracker::new(TrackerConfig::default()).unwrap()
}

// ---------------------------------------------------------------- threshold

#[test]
fn threshold_defaults_and_known_colours() {
    let t = HueThreshold::default();
    assert_eq!(t, HueThreshold::GREEN);
    assert_eq!(
        (t.hue_deg, t.tolerance_deg, t.min_saturation, t.min_value),
        (120.0, 25.0, 0.45, 0.25)
    );
    assert!(t.validate().is_ok() && HueThreshold::BLUE.validate().is_ok());
    assert!(t.passes(GREEN));
    assert!(t.passes([0, 255, 0]));
    assert!(!t.passes(BLUE));
    assert!(HueThreshold::BLUE.passes(BLUE));
    assert!(!HueThreshold::BLUE.passes(GREEN));
    assert!(!t.passes([GREY; 3]), "grey");
    assert!(!t.passes([0, 0, 0]), "black");
    assert!(!t.passes([10, 50, 12]), "dark green: value 0.196");
    assert!(!t.passes([150, 200, 150]), "pale green: saturation 0.25");
    assert!(!t.passes([200, 200, 40]), "yellow: hue 60");
    assert!(!t.passes([40, 200, 200]), "cyan: hue 180");
    // A window across 0°: 350 ± 20 takes reds of hue 0..10 and 330..360.
    let red = HueThreshold {
        hue_deg: 350.0,
        tolerance_deg: 20.0,
        ..t
    };
    assert!(red.passes([255, 0, 0]));
    assert!(red.passes([255, 40, 0]), "hue 9.4");
    assert!(red.passes([255, 0, 120]), "hue 331.8");
    assert!(!red.passes([255, 60, 0]), "hue 14.1");
    assert!(!red.passes([255, 0, 150]), "hue 324.7");
}

#[test]
fn hue_window_edges_are_inclusive() {
    // (255, g, 0) has hue 60 g / 255 and (255, 0, b) has hue 360 - 60 b / 255:
    // g = b = 51 puts the hue exactly 12° either side of red.
    let t = HueThreshold {
        hue_deg: 0.0,
        tolerance_deg: 12.0,
        ..HueThreshold::GREEN
    };
    assert!(t.passes([255, 51, 0]), "hue exactly 12");
    assert!(!t.passes([255, 52, 0]), "hue 12.24");
    assert!(t.passes([255, 0, 51]), "hue exactly 348");
    assert!(!t.passes([255, 0, 52]), "hue 347.76");
    let c = CompiledThreshold::new(&t).unwrap();
    for rgb in [[255, 51, 0], [255, 52, 0], [255, 0, 51], [255, 0, 52]] {
        assert_eq!(c.passes(rgb), t.passes(rgb), "{rgb:?}");
    }
}

#[test]
fn threshold_validation_names_the_value() {
    let t = HueThreshold::GREEN;
    let cases = [
        (
            HueThreshold {
                hue_deg: 360.0,
                ..t
            },
            "hue_deg",
        ),
        (HueThreshold { hue_deg: -1.0, ..t }, "hue_deg"),
        (
            HueThreshold {
                hue_deg: f64::NAN,
                ..t
            },
            "hue_deg",
        ),
        (
            HueThreshold {
                tolerance_deg: 0.0,
                ..t
            },
            "tolerance_deg",
        ),
        (
            HueThreshold {
                tolerance_deg: 181.0,
                ..t
            },
            "tolerance_deg",
        ),
        (
            HueThreshold {
                min_saturation: 1.5,
                ..t
            },
            "min_saturation",
        ),
        (
            HueThreshold {
                min_value: -0.1,
                ..t
            },
            "min_value",
        ),
        (
            HueThreshold {
                min_value: f64::INFINITY,
                ..t
            },
            "min_value",
        ),
    ];
    for (bad, field) in cases {
        let err = bad.validate().unwrap_err();
        match err {
            MarkerError::NonFinite { field: f, .. } | MarkerError::OutOfRange { field: f, .. } => {
                assert_eq!(f, field, "{bad:?}")
            }
            other => panic!("{other:?}"),
        }
        assert!(err.to_string().contains(field), "{err}");
        let config = TrackerConfig {
            threshold: bad,
            ..TrackerConfig::default()
        };
        // Debug strings compare NaN equal.
        let debug = format!("{err:?}");
        assert_eq!(
            format!("{:?}", MarkerTracker::new(config).unwrap_err()),
            debug
        );
        let c = Canvas::uniform(4, 4, [GREY; 3]);
        let from_blobs = tracker()
            .find_blobs(&image(&c), &bad, 4, &mut Vec::new())
            .unwrap_err();
        assert_eq!(format!("{from_blobs:?}"), debug);
    }
    let err = HueThreshold {
        tolerance_deg: 200.0,
        ..t
    }
    .validate()
    .unwrap_err();
    assert_eq!(err.to_string(), "tolerance_deg = 200 is outside (0, 180]");
}

/// The tracker's integer tables decide exactly as the HSV definition, over a
/// strided sweep of the RGB cube and every colour around the bounds.
#[test]
fn compiled_threshold_agrees_with_the_definition() {
    let thresholds = [
        HueThreshold::GREEN,
        HueThreshold::BLUE,
        // Bounds that land exactly on integer ratios: value 100/255, saturation 1/2.
        HueThreshold {
            hue_deg: 0.0,
            tolerance_deg: 60.0,
            min_saturation: 0.5,
            min_value: 100.0 / 255.0,
        },
        HueThreshold {
            hue_deg: 359.0,
            tolerance_deg: 180.0,
            min_saturation: 0.0,
            min_value: 0.0,
        },
        HueThreshold {
            hue_deg: 200.0,
            tolerance_deg: 10.0,
            min_saturation: 1.0,
            min_value: 1.0,
        },
    ];
    for t in thresholds {
        let c = CompiledThreshold::new(&t).unwrap();
        let mut passing = 0u32;
        for r in (0..=255u8).step_by(3) {
            for g in (0..=255u8).step_by(3) {
                for b in (0..=255u8).step_by(3) {
                    let rgb = [r, g, b];
                    assert_eq!(c.passes(rgb), t.passes(rgb), "{t:?} {rgb:?}");
                    passing += u32::from(t.passes(rgb));
                }
            }
        }
        // Exhaustively along the value and saturation bounds: every max, every spread.
        for m in 0..=255u8 {
            for d in 0..=m {
                for rgb in [[m, m - d, 0], [m - d, m, m - d], [m - d / 2, m - d, m]] {
                    let rgb = rgb.map(|x| x.min(m));
                    assert_eq!(c.passes(rgb), t.passes(rgb), "{t:?} {rgb:?}");
                }
            }
        }
        assert!(passing > 0, "{t:?} passes nothing");
    }
}

// ---------------------------------------------------------------- config

#[test]
fn tracker_config_validation() {
    let d = TrackerConfig::default();
    assert_eq!(
        (
            d.min_pixels,
            d.max_pixels,
            d.connectivity,
            d.ambiguity_ratio
        ),
        (12, 40_000, Connectivity::Eight, Some(0.5))
    );
    assert!(d.validate().is_ok());
    for (min_pixels, max_pixels) in [(0, 10), (20, 19)] {
        let c = TrackerConfig {
            min_pixels,
            max_pixels,
            ..d
        };
        assert_eq!(
            MarkerTracker::new(c).unwrap_err(),
            MarkerError::PixelBounds {
                min_pixels,
                max_pixels
            }
        );
    }
    for ratio in [0.0, -0.5, 1.01, f64::NAN] {
        let c = TrackerConfig {
            ambiguity_ratio: Some(ratio),
            ..d
        };
        let err = c.validate().unwrap_err();
        assert!(err.to_string().contains("ambiguity_ratio"), "{err}");
    }
    let ok = TrackerConfig {
        ambiguity_ratio: None,
        min_pixels: 1,
        max_pixels: 1,
        ..d
    };
    assert_eq!(MarkerTracker::new(ok).unwrap().config(), &ok);
}

#[test]
fn tracker_config_serde_defaults_and_names() {
    let c: TrackerConfig = serde_json::from_str(
        r#"{"min_pixels": 30, "connectivity": "four", "threshold": {"hue_deg": 230}}"#,
    )
    .unwrap();
    assert_eq!(c.min_pixels, 30);
    assert_eq!(c.connectivity, Connectivity::Four);
    assert_eq!(c.threshold, HueThreshold::BLUE);
    assert_eq!(c.max_pixels, TrackerConfig::default().max_pixels);
    let back: TrackerConfig = serde_json::from_str(&serde_json::to_string(&c).unwrap()).unwrap();
    assert_eq!(back, c);
    assert!(serde_json::from_str::<TrackerConfig>(r#"{"min_pixel": 3}"#).is_err());
}

// ---------------------------------------------------------------- tracking

/// Centroid accuracy over discs of radius 4..=25 px at random sub-pixel centres on
/// a noisy background: the tracker reports exactly the mean of the drawn pixel
/// centres, and that mean is within the stated bound of the true centre (the grid
/// sampling error of an aliased disc).
#[test]
fn centroid_of_discs_is_sub_pixel_accurate() {
    const TRIALS: u64 = 200;
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut t = tracker();
    let mut worst = Vec::new();
    for radius in 4..=25u32 {
        let r = f64::from(radius) + rng.random_range(0.0..1.0);
        let side = (2.0 * r) as usize + 24;
        let (mut err_max, mut err_sq): (f64, f64) = (0.0, 0.0);
        for trial in 0..TRIALS {
            let mut c = Canvas::noisy(side, side, 0, u64::from(radius) * 1000 + trial);
            let (cu, cv) = (
                rng.random_range(r + 3.0..side as f64 - r - 3.0),
                rng.random_range(r + 3.0..side as f64 - r - 3.0),
            );
            let drawn = c.disc(cu, cv, r, GREEN);
            let obs = t.track(&image(&c));
            assert_eq!(obs.status, TrackStatus::Found, "r {r} at ({cu}, {cv})");
            assert!(obs.found);
            assert_eq!(obs.pixels, drawn.pixels);
            assert!((obs.u - drawn.u).abs() < 1e-9 && (obs.v - drawn.v).abs() < 1e-9);
            assert_eq!(obs.position(), Some([obs.u, obs.v]));
            let err = (obs.u - cu).hypot(obs.v - cv);
            err_max = err_max.max(err);
            err_sq += err * err;
        }
        worst.push((radius, err_max, (err_sq / f64::from(TRIALS as u32)).sqrt()));
    }
    println!("radius px, worst and rms centroid error px: {worst:.3?}");
    for (radius, err, _) in worst {
        let bound = match radius {
            4..=8 => 0.25,
            9..=16 => 0.2,
            _ => 0.15,
        };
        assert!(err <= bound, "radius {radius}: error {err} > {bound}");
    }
}

#[test]
fn nothing_in_view_is_not_found() {
    let mut t = tracker();
    for c in [
        Canvas::noisy(200, 150, 0, 1),
        Canvas::uniform(64, 48, [GREY; 3]),
        Canvas::uniform(64, 48, [0, 0, 0]),
        Canvas::uniform(64, 48, BLUE),
    ] {
        let obs = t.track(&image(&c));
        assert_eq!(obs.status, TrackStatus::NotFound);
        assert!(!obs.found && obs.u.is_nan() && obs.v.is_nan());
        assert_eq!(obs.pixels, 0);
        assert_eq!(obs.position(), None);
    }
}

#[test]
fn small_or_mostly_occluded_marker_is_too_small() {
    let mut t = tracker();
    let mut c = Canvas::noisy(80, 60, 0, 2);
    let drawn = c.disc(40.3, 30.7, 1.8, GREEN);
    assert!(drawn.pixels < 12, "{drawn:?}");
    let obs = t.track(&image(&c));
    assert_eq!(obs.status, TrackStatus::TooSmall);
    assert_eq!(obs.pixels, drawn.pixels);
    assert!(!obs.found && obs.u.is_nan());

    // A marker of radius 8 with all but a sliver covered by a grey object.
    let mut c = Canvas::noisy(80, 60, 0, 3);
    c.disc(40.0, 30.0, 8.0, GREEN);
    for row in 20..40 {
        for col in 30..47 {
            c.set(col, row, [GREY; 3]);
        }
    }
    let obs = t.track(&image(&c));
    assert_eq!(obs.status, TrackStatus::TooSmall, "{obs:?}");
    assert!(obs.pixels > 0 && obs.pixels < 12);
}

#[test]
fn marker_cut_by_any_edge_touches_border() {
    let mut t = tracker();
    for (cu, cv) in [
        (3.0, 30.0),
        (77.5, 30.0),
        (40.0, 2.2),
        (40.0, 59.0),
        (0.0, 0.0),
    ] {
        let mut c = Canvas::noisy(80, 60, 0, 4);
        let drawn = c.disc(cu, cv, 8.0, GREEN);
        let obs = t.track(&image(&c));
        assert_eq!(obs.status, TrackStatus::TouchesBorder, "({cu}, {cv})");
        assert_eq!(obs.pixels, drawn.pixels);
        assert!(!obs.found && obs.u.is_nan() && obs.v.is_nan());
    }
    // One pixel clear of the edge is fine.
    let mut c = Canvas::noisy(80, 60, 0, 4);
    c.disc(9.5, 30.0, 8.0, GREEN);
    assert_eq!(t.track(&image(&c)).status, TrackStatus::Found);
}

#[test]
fn largest_component_wins_over_stray_pixels_and_blobs() {
    let mut t = tracker();
    let mut c = Canvas::noisy(160, 120, 0, 5);
    let drawn = c.disc(101.37, 64.81, 9.0, GREEN);
    // A smaller green blob (about a quarter of the marker's size) and 40 single
    // green pixels scattered away from the marker.
    c.disc(30.0, 30.0, 4.5, GREEN);
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let mut strays = 0;
    while strays < 40 {
        let (col, row) = (rng.random_range(1..159), rng.random_range(1..119));
        let far = (col as f64 - 101.0).hypot(row as f64 - 65.0) > 15.0
            && (col as f64 - 30.0).hypot(row as f64 - 30.0) > 8.0;
        if far {
            c.set(col, row, GREEN);
            strays += 1;
        }
    }
    let obs = t.track(&image(&c));
    assert_eq!(obs.status, TrackStatus::Found, "{obs:?}");
    assert_eq!(obs.pixels, drawn.pixels);
    assert!((obs.u - drawn.u).abs() < 1e-9 && (obs.v - drawn.v).abs() < 1e-9);
    assert!((obs.u - 101.37).hypot(obs.v - 64.81) < 0.06);
}

#[test]
fn two_similar_markers_are_ambiguous_unless_disabled() {
    let mut c = Canvas::noisy(160, 120, 0, 6);
    let big = c.disc(40.0, 60.0, 10.0, GREEN);
    let other = c.disc(120.0, 60.0, 8.0, GREEN);
    assert!(f64::from(other.pixels) >= 0.5 * f64::from(big.pixels));
    let obs = tracker().track(&image(&c));
    assert_eq!(obs.status, TrackStatus::Ambiguous);
    assert_eq!(obs.pixels, big.pixels);
    assert!(!obs.found && obs.u.is_nan());

    let mut lenient = MarkerTracker::new(TrackerConfig {
        ambiguity_ratio: None,
        ..TrackerConfig::default()
    })
    .unwrap();
    let obs = lenient.track(&image(&c));
    assert_eq!(obs.status, TrackStatus::Found);
    assert!((obs.u - big.u).abs() < 1e-9 && (obs.v - big.v).abs() < 1e-9);

    // Two equal components: the first in row-major order is taken.
    let mut c = Canvas::uniform(40, 20, [GREY; 3]);
    for (col, row) in [(25, 5), (26, 5), (5, 12), (6, 12)] {
        c.set(col, row, GREEN);
    }
    let mut single = MarkerTracker::new(TrackerConfig {
        ambiguity_ratio: None,
        min_pixels: 1,
        ..TrackerConfig::default()
    })
    .unwrap();
    let obs = single.track(&image(&c));
    assert_eq!((obs.u, obs.v, obs.pixels), (26.0, 5.5, 2));
}

#[test]
fn a_view_full_of_marker_colour_is_too_large() {
    let mut t = MarkerTracker::new(TrackerConfig {
        max_pixels: 1000,
        ..TrackerConfig::default()
    })
    .unwrap();
    let mut c = Canvas::noisy(160, 120, 0, 8);
    let drawn = c.disc(80.0, 60.0, 30.0, GREEN);
    let obs = t.track(&image(&c));
    assert_eq!(obs.status, TrackStatus::TooLarge);
    assert_eq!(obs.pixels, drawn.pixels);
    let obs = tracker().track(&image(&Canvas::uniform(300, 200, GREEN)));
    assert_eq!((obs.status, obs.pixels), (TrackStatus::TooLarge, 60_000));
}

#[test]
fn row_padding_changes_nothing() {
    let mut t = tracker();
    let mut tight = Canvas::noisy(90, 70, 0, 9);
    let mut padded = Canvas::noisy(90, 70, 7, 9);
    let a = tight.disc(44.2, 35.9, 6.5, GREEN);
    let b = padded.disc(44.2, 35.9, 6.5, GREEN);
    assert_eq!(a, b);
    // The last row of the padded frame needs no padding.
    let end = padded.stride * 69 + 3 * 90;
    let img = RgbImage::new(90, 70, padded.stride, &padded.data[..end]).unwrap();
    let (p, q) = (t.track(&image(&tight)), t.track(&img));
    assert_eq!(p, q);
    assert_eq!(p.status, TrackStatus::Found);
}

#[test]
fn diagonal_neighbours_join_only_with_eight_connectivity() {
    // A diagonal line of 20 green pixels.
    let mut c = Canvas::uniform(30, 30, [GREY; 3]);
    for k in 0..20 {
        c.set(5 + k, 5 + k, GREEN);
    }
    let mut out = Vec::new();
    let mut eight = tracker();
    assert_eq!(
        eight
            .find_blobs(&image(&c), &HueThreshold::GREEN, 8, &mut out)
            .unwrap(),
        1
    );
    assert_eq!(out[0].pixels, 20);
    assert_eq!((out[0].u, out[0].v), (15.0, 15.0));
    let obs = eight.track(&image(&c));
    assert_eq!((obs.status, obs.pixels), (TrackStatus::Found, 20));

    let mut four = MarkerTracker::new(TrackerConfig {
        connectivity: Connectivity::Four,
        ..TrackerConfig::default()
    })
    .unwrap();
    assert_eq!(
        four.find_blobs(&image(&c), &HueThreshold::GREEN, 8, &mut out)
            .unwrap(),
        20
    );
    assert_eq!(out.len(), 8);
    assert!(out.iter().all(|b| b.pixels == 1));
    // Ties in row-major order.
    assert_eq!((out[0].u, out[0].v), (5.5, 5.5));
    assert_eq!((out[7].u, out[7].v), (12.5, 12.5));
    assert_eq!(four.track(&image(&c)).status, TrackStatus::TooSmall);
}

#[test]
fn find_blobs_returns_the_corner_dots_largest_first() {
    let mut c = Canvas::noisy(320, 240, 0, 10);
    let dots = [
        c.disc(30.2, 25.7, 5.0, BLUE),
        c.disc(291.1, 22.4, 4.2, BLUE),
        c.disc(300.6, 219.3, 6.1, BLUE),
        c.disc(18.9, 210.0, 5.5, BLUE),
    ];
    c.disc(160.0, 120.0, 12.0, GREEN);
    // Stray blue pixels.
    for (col, row) in [(100, 100), (200, 50), (150, 200)] {
        c.set(col, row, BLUE);
    }
    let mut t = tracker();
    let mut out = Vec::with_capacity(4);
    let total = t
        .find_blobs(&image(&c), &HueThreshold::BLUE, 4, &mut out)
        .unwrap();
    assert_eq!(total, 7);
    assert_eq!(out.len(), 4);
    let mut expected = dots;
    expected.sort_by_key(|d| std::cmp::Reverse(d.pixels));
    for (blob, dot) in out.iter().zip(expected) {
        assert_eq!(blob.pixels, dot.pixels);
        assert!((blob.u - dot.u).abs() < 1e-9 && (blob.v - dot.v).abs() < 1e-9);
        assert!(!blob.touches_border);
        let b = blob.bbox;
        assert!(b.col_min as f64 <= blob.u && blob.u <= b.col_max as f64 + 1.0);
        assert!(b.row_min as f64 <= blob.v && blob.v <= b.row_max as f64 + 1.0);
    }
    // The tracker's own threshold is untouched by find_blobs.
    assert_eq!(t.track(&image(&c)).status, TrackStatus::Found);
    // max = 0 returns none but counts them.
    assert_eq!(
        t.find_blobs(&image(&c), &HueThreshold::BLUE, 0, &mut out)
            .unwrap(),
        7
    );
    assert!(out.is_empty());
}

#[test]
fn blob_bbox_and_border_flag() {
    let mut c = Canvas::uniform(10, 8, [GREY; 3]);
    for (col, row) in [(2, 3), (3, 3), (4, 3), (3, 4), (3, 5), (9, 7)] {
        c.set(col, row, GREEN);
    }
    let mut out = Vec::new();
    tracker()
        .find_blobs(&image(&c), &HueThreshold::GREEN, 10, &mut out)
        .unwrap();
    assert_eq!(out.len(), 2);
    assert_eq!(
        out[0].bbox,
        PixelBox {
            col_min: 2,
            row_min: 3,
            col_max: 4,
            row_max: 5
        }
    );
    assert!(!out[0].touches_border);
    assert_eq!((out[0].u, out[0].v), (3.5, 4.1));
    assert_eq!(out[1].pixels, 1);
    assert!(out[1].touches_border);
}

/// The run-based labelling matches a plain flood fill on random binary images of
/// every density, both connectivities, including one-row and one-column frames.
#[test]
fn labelling_matches_flood_fill() {
    let mut rng = ChaCha8Rng::seed_from_u64(12);
    for connectivity in [Connectivity::Four, Connectivity::Eight] {
        let mut t = MarkerTracker::new(TrackerConfig {
            connectivity,
            ..TrackerConfig::default()
        })
        .unwrap();
        let mut out = Vec::new();
        for _ in 0..400 {
            let (w, h) = (rng.random_range(1..24), rng.random_range(1..24));
            let density = rng.random_range(0.0..1.0);
            let mut c = Canvas::uniform(w, h, [GREY; 3]);
            let mut mask = vec![false; w * h];
            for (i, m) in mask.iter_mut().enumerate() {
                if rng.random_bool(density) {
                    *m = true;
                    c.set(i % w, i / w, GREEN);
                }
            }
            let total = t
                .find_blobs(&image(&c), &HueThreshold::GREEN, usize::MAX, &mut out)
                .unwrap();
            let mut expected = flood_fill(&mask, w, h, connectivity);
            // Largest first, ties by first pixel in row-major order.
            expected.sort_by(|a, b| b.0.cmp(&a.0).then(a.3.cmp(&b.3)));
            assert_eq!(total, expected.len());
            assert_eq!(out.len(), expected.len());
            for (blob, (n, u, v, _)) in out.iter().zip(&expected) {
                assert_eq!(blob.pixels, *n);
                assert!((blob.u - u).abs() < 1e-9 && (blob.v - v).abs() < 1e-9);
            }
        }
    }
}

/// (pixels, u, v, first pixel index) per component.
fn flood_fill(
    mask: &[bool],
    w: usize,
    h: usize,
    conn: Connectivity,
) -> Vec<(u32, f64, f64, usize)> {
    let mut seen = vec![false; mask.len()];
    let mut comps = Vec::new();
    for start in 0..mask.len() {
        if !mask[start] || seen[start] {
            continue;
        }
        let (mut n, mut su, mut sv) = (0u32, 0.0, 0.0);
        let mut stack = vec![start];
        seen[start] = true;
        while let Some(i) = stack.pop() {
            let (x, y) = ((i % w) as i64, (i / w) as i64);
            n += 1;
            su += x as f64 + 0.5;
            sv += y as f64 + 0.5;
            for dy in -1..=1i64 {
                for dx in -1..=1i64 {
                    let diagonal = dx != 0 && dy != 0;
                    if (dx == 0 && dy == 0) || (diagonal && conn == Connectivity::Four) {
                        continue;
                    }
                    let (nx, ny) = (x + dx, y + dy);
                    if nx < 0 || ny < 0 || nx >= w as i64 || ny >= h as i64 {
                        continue;
                    }
                    let j = ny as usize * w + nx as usize;
                    if mask[j] && !seen[j] {
                        seen[j] = true;
                        stack.push(j);
                    }
                }
            }
        }
        comps.push((n, su / f64::from(n), sv / f64::from(n), start));
    }
    comps
}

#[test]
fn scratch_is_reserved_once_per_size_and_reused() {
    let mut t = tracker();
    assert_eq!(t.scratch_capacity_bytes(), 0);
    let mut a = Canvas::noisy(320, 240, 0, 13);
    a.disc(100.0, 100.0, 12.0, GREEN);
    t.track(&image(&a));
    let reserved = t.scratch_capacity_bytes();
    assert!(reserved > 0);
    // The worst frame of the size (a checkerboard of marker colour) fits.
    let mut worst = Canvas::uniform(320, 240, [GREY; 3]);
    for row in 0..240 {
        for col in (row % 2..320).step_by(2) {
            worst.set(col, row, GREEN);
        }
    }
    for frame in [&a, &worst, &a, &Canvas::noisy(100, 80, 3, 14)] {
        t.track(&image(frame));
        let mut out = Vec::with_capacity(8);
        t.find_blobs(&image(frame), &HueThreshold::BLUE, 8, &mut out)
            .unwrap();
        assert_eq!(t.scratch_capacity_bytes(), reserved);
    }
    // A larger frame reserves more, once.
    let big = Canvas::noisy(400, 300, 0, 15);
    t.track(&image(&big));
    let bigger = t.scratch_capacity_bytes();
    assert!(bigger > reserved);
    t.track(&image(&big));
    t.track(&image(&a));
    assert_eq!(t.scratch_capacity_bytes(), bigger);
    println!("scratch for 400 x 300, 8-connected: {bigger} bytes");
    // Reserving ahead gives the same buffers as the first frame would.
    let mut ahead = tracker();
    ahead.reserve(400, 300);
    assert_eq!(ahead.scratch_capacity_bytes(), bigger);
    ahead.track(&image(&big));
    assert_eq!(ahead.scratch_capacity_bytes(), bigger);
}

use super::*;
use crate::demos::{
    ReadOptions, SegmentOptions, read_chains_with_report, read_points_with_report, segment_chains,
    write_chains,
};
use proptest::prelude::*;

const NAN: f64 = f64::NAN;

fn v(x: f64, y: f64, z: f64) -> Vector3<f64> {
    Vector3::new(x, y, z)
}

/// A 3-D point demo along x = frame index, at uneven times.
fn line(n: usize) -> PointDemo {
    let t: Vec<f64> = (0..n)
        .map(|i| (i * i) as f64 * 0.01 + i as f64 * 0.1)
        .collect();
    PointDemo {
        id: "a".into(),
        dim: 3,
        points: t.iter().map(|&t| v(t, 2.0 * t, 1.0)).collect(),
        t,
    }
}

fn with_missing(mut d: PointDemo, frames: &[usize], p: Vector3<f64>) -> PointDemo {
    for &i in frames {
        d.points[i] = p;
    }
    d
}

fn mend_one(d: PointDemo, opts: &GapOptions) -> Result<(Vec<PointDemo>, GapReport), DemoError> {
    mend_points(vec![d], opts)
}

#[test]
fn short_interior_gaps_are_interpolated_in_time() {
    let clean = line(10);
    let d = with_missing(clean.clone(), &[3, 4, 5], v(NAN, 0.0, 0.0));
    let (out, report) = mend_one(d, &GapOptions::default()).unwrap();
    assert_eq!(out.len(), 1);
    assert_eq!(out[0].id, "a");
    assert_eq!(out[0].t, clean.t);
    // The track is linear in time, so interpolation in time gives it back.
    for (p, q) in out[0].points.iter().zip(&clean.points) {
        assert!((p - q).norm() < 1e-12, "{p:?} vs {q:?}");
    }
    assert_eq!(
        (report.frames_filled, report.frames_cut, report.demos_split),
        (3, 0, 0)
    );
    assert_eq!(
        report.demos[0].missing,
        [TrackGaps {
            joint: None,
            missing: 3,
            gaps: 1,
            longest: 3
        }]
    );
    assert_eq!(
        report.to_string(),
        "drop-outs: 3 frames filled, 0 frames cut, 0 demos split, 0 pieces dropped \
         (missing: nan; gaps of up to 3 frames filled)"
    );
}

#[test]
fn long_gaps_split_and_ends_are_cut() {
    let clean = line(20);
    // A gap of 4 (> 3) at 6..10, one of 1 at the start, one of 2 at the end.
    let d = with_missing(clean.clone(), &[0, 6, 7, 8, 9, 18, 19], v(NAN, NAN, NAN));
    let (out, report) = mend_one(d, &GapOptions::default()).unwrap();
    assert_eq!(
        out.iter().map(|d| d.id.as_str()).collect::<Vec<_>>(),
        ["a~1", "a~2"]
    );
    assert_eq!(out[0].t, clean.t[1..6]);
    assert_eq!(out[1].t, clean.t[10..18]);
    assert_eq!(out[1].points, clean.points[10..18]);
    assert_eq!(
        (
            report.frames_filled,
            report.frames_cut,
            report.demos_split,
            report.pieces_dropped
        ),
        (0, 7, 1, 0)
    );
    assert_eq!(
        report.demos[0].pieces,
        [
            GapPiece {
                id: "a~1".into(),
                frames: (1, 5)
            },
            GapPiece {
                id: "a~2".into(),
                frames: (10, 17)
            }
        ]
    );
    // With max_gap 4 the interior gap is filled: one piece, its id kept.
    let d = with_missing(clean.clone(), &[0, 6, 7, 8, 9], v(NAN, NAN, NAN));
    let (out, report) = mend_one(
        d,
        &GapOptions {
            max_gap: 4,
            ..GapOptions::default()
        },
    )
    .unwrap();
    assert_eq!((out.len(), out[0].id.as_str(), out[0].len()), (1, "a", 19));
    assert_eq!((report.frames_filled, report.frames_cut), (4, 1));
    // max_gap 0 fills nothing.
    let d = with_missing(clean, &[5], v(NAN, NAN, NAN));
    let (out, _) = mend_one(
        d,
        &GapOptions {
            max_gap: 0,
            ..GapOptions::default()
        },
    )
    .unwrap();
    assert_eq!(out.len(), 2);
}

#[test]
fn pieces_shorter_than_three_frames_are_dropped() {
    let clean = line(16);
    // Frames 0-1 valid, 2-5 missing, 6-15 valid: the first piece is too short.
    let d = with_missing(clean.clone(), &[2, 3, 4, 5], v(NAN, 0.0, 0.0));
    let (out, report) = mend_one(d, &GapOptions::default()).unwrap();
    assert_eq!(out.len(), 1);
    // One piece left: the demo keeps its id.
    assert_eq!(out[0].id, "a");
    assert_eq!(out[0].t, clean.t[6..]);
    assert_eq!(
        (report.frames_cut, report.demos_split, report.pieces_dropped),
        (6, 0, 1)
    );
    assert!(report.to_string().contains("1 piece dropped"), "{report}");
}

#[test]
fn zero_is_missing_only_when_asked() {
    let clean = line(8);
    let d = with_missing(clean.clone(), &[4], Vector3::zeros());
    let (out, report) = mend_one(d.clone(), &GapOptions::default()).unwrap();
    assert!(report.is_clean());
    assert_eq!(report.to_string(), "drop-outs: none");
    assert_eq!(out[0].points[4], Vector3::zeros());
    let on = GapOptions {
        zero_is_missing: true,
        ..GapOptions::default()
    };
    let (out, report) = mend_one(d, &on).unwrap();
    assert!((out[0].points[4] - clean.points[4]).norm() < 1e-12);
    assert_eq!(report.frames_filled, 1);
    assert!(report.to_string().contains("missing: nan or 0,0,0"));
    // Only a position that is zero in every coordinate.
    let d = with_missing(clean, &[4], v(0.0, 0.0, 1.0));
    assert!(mend_one(d, &on).unwrap().1.is_clean());
}

fn chain(n: usize) -> ChainDemo {
    let t: Vec<f64> = (0..n).map(|i| i as f64 / 30.0).collect();
    ChainDemo {
        id: "c".into(),
        joints: vec!["s".into(), "e".into(), "w".into()],
        frames: t
            .iter()
            .map(|&t| vec![v(0.0, 0.0, 1.0), v(0.3, t, 1.0), v(0.5, 2.0 * t, 1.0)])
            .collect(),
        t,
    }
}

#[test]
fn chains_cut_where_any_joint_cannot_be_filled() {
    let mut d = chain(30);
    // e: a short gap (filled); w: a long one (cut); both together at 20.
    for i in [3, 4, 20] {
        d.frames[i][1] = v(NAN, NAN, NAN);
    }
    for i in 10..15 {
        d.frames[i][2] = v(NAN, NAN, NAN);
    }
    d.frames[20][2] = v(NAN, NAN, NAN);
    let (out, report) = mend_chains(vec![d], &GapOptions::default()).unwrap();
    assert_eq!(
        out.iter()
            .map(|d| (d.id.as_str(), d.len()))
            .collect::<Vec<_>>(),
        [("c~1", 10), ("c~2", 15)]
    );
    let clean = chain(30);
    assert!((out[0].frames[3][1] - clean.frames[3][1]).norm() < 1e-12);
    assert!((out[1].frames[5][2] - clean.frames[20][2]).norm() < 1e-12);
    assert!(out.iter().all(|d| d.validate().is_ok()));
    let g = &report.demos[0];
    assert_eq!((g.filled, g.cut), (3, 5));
    assert_eq!(
        g.missing
            .iter()
            .map(|m| (m.joint.as_deref(), m.missing, m.longest))
            .collect::<Vec<_>>(),
        [(Some("e"), 3, 2), (Some("w"), 6, 5)]
    );
}

#[test]
fn a_joint_missing_everywhere_is_an_error() {
    let mut d = chain(5);
    for f in &mut d.frames {
        f[2] = v(NAN, NAN, NAN);
    }
    let e = mend_chains(vec![d.clone()], &GapOptions::default()).unwrap_err();
    assert_eq!(
        e.to_string(),
        "demo `c`: joint `w` is missing (nan) in every frame (5 frames); check the tracker's \
         output for that joint, or leave the joint out (mimic-learner: --joints for segment, \
         --chain for fit and cv)"
    );
    // Without that joint the demo is clean.
    let s = d.select(&["s", "e"]).unwrap();
    assert!(
        mend_chains(vec![s], &GapOptions::default())
            .unwrap()
            .1
            .is_clean()
    );
    let p = with_missing(line(3), &[0, 1, 2], v(NAN, 0.0, 0.0));
    assert!(matches!(
        mend_one(p, &GapOptions::default()),
        Err(DemoError::AllMissing { joint: None, .. })
    ));
}

#[test]
fn a_demo_with_nothing_usable_left_is_an_error() {
    // 2 valid, 4 missing, 2 valid: both pieces too short.
    let d = with_missing(line(8), &[2, 3, 4, 5], v(NAN, NAN, NAN));
    let e = mend_one(d, &GapOptions::default()).unwrap_err();
    let text = e.to_string();
    assert!(
        text.starts_with("demo `a`: nothing usable is left after its drop-outs: 4 of its 8 frames"),
        "{text}"
    );
    assert!(
        text.contains(
            "the longest gap that cannot be filled is 4 frames of the point from frame 2"
        ) && text.contains("--max-gap"),
        "{text}"
    );
    // A short demo without drop-outs is left alone.
    let (out, report) = mend_one(line(2), &GapOptions::default()).unwrap();
    assert_eq!((out[0].len(), report.is_clean()), (2, true));
}

#[test]
fn a_piece_id_taken_by_another_demo_is_an_error() {
    let d = with_missing(line(12), &[5, 6, 7, 8], v(NAN, NAN, NAN));
    let mut other = line(4);
    other.id = "a~2".into();
    let e = mend_points(vec![d, other], &GapOptions::default()).unwrap_err();
    assert_eq!(
        e.to_string(),
        "demo `a` is split at its drop-outs into pieces `a~1`, `a~2`, ..., but demo `a~2` is \
         already in the set; rename that demo"
    );
}

// ---------------------------------------------------------------- through the readers

#[test]
fn readers_take_nan_in_any_case_as_missing() {
    let text = "demo,t,x,y\na,0,0,0\na,1,1,1\na,2,nan,2\na,3,3,NaN\na,4,NAN,4\na,5,5,5\na,6,6,6\n";
    let (d, report) =
        read_points_with_report(text.as_bytes(), "p.csv", &ReadOptions::default()).unwrap();
    assert_eq!(d[0].len(), 7);
    assert_eq!(d[0].points[2], v(2.0, 2.0, 0.0));
    assert_eq!(d[0].points[3], v(3.0, 3.0, 0.0));
    assert_eq!(report.frames_filled, 3);
    // 2-D zero: x = y = 0 (z is always 0 there).
    let opts = ReadOptions {
        gaps: GapOptions {
            zero_is_missing: true,
            ..GapOptions::default()
        },
        ..ReadOptions::default()
    };
    let (d, report) = read_points_with_report(text.as_bytes(), "p.csv", &opts).unwrap();
    assert_eq!((d[0].len(), d[0].t[0]), (6, 1.0));
    assert_eq!((report.frames_filled, report.frames_cut), (3, 1));
    // Infinity and text stay errors.
    for (bad, msg) in [
        ("inf", "p.csv:3:3 (column `x`): inf is not a finite number"),
        (
            "-Infinity",
            "p.csv:3:3 (column `x`): -inf is not a finite number",
        ),
        ("n/a", "p.csv:3:3 (column `x`): `n/a` is not a number"),
    ] {
        let text = format!("demo,t,x,y\na,0,0,0\na,1,{bad},1\n");
        let e =
            read_points_with_report(text.as_bytes(), "p.csv", &ReadOptions::default()).unwrap_err();
        assert_eq!(e.to_string(), msg);
    }
}

/// A chains file of `n` frames of joints s, e, w, the positions of `(frame,
/// joint)` in `gaps` written as `nan` (or `0,0,0` when `zero`).
fn chain_csv(n: usize, gaps: &[(usize, &str)], zero: bool) -> String {
    let mut text = String::from("demo,frame,t,joint,x,y,z\n");
    for i in 0..n {
        for (j, name) in ["s", "e", "w"].iter().enumerate() {
            let p = if gaps.contains(&(i, name)) {
                if zero {
                    "0,0,0".to_owned()
                } else {
                    "nan,nan,nan".to_owned()
                }
            } else {
                format!("{},{},1", j as f64 * 0.2, i as f64 * 0.01)
            };
            text.push_str(&format!("c,{i},NaN,{name},{p}\n"));
        }
    }
    text
}

#[test]
fn readers_count_only_the_joints_asked_for() {
    let fps = ReadOptions::with_fps(30.0);
    let text = chain_csv(
        12,
        &[(4, "s"), (5, "s"), (6, "s"), (7, "s"), (2, "w")],
        false,
    );
    let (d, report) = read_chains_with_report(text.as_bytes(), "c.csv", &fps).unwrap();
    assert_eq!(
        d.iter().map(|d| d.id.as_str()).collect::<Vec<_>>(),
        ["c~1", "c~2"]
    );
    assert_eq!(report.frames_filled, 1);
    // Without s (the joints in the file's order, whatever the order asked).
    let opts = fps.clone().with_joints(&["w", "e"]);
    let (d, report) = read_chains_with_report(text.as_bytes(), "c.csv", &opts).unwrap();
    assert_eq!((d.len(), d[0].id.as_str(), d[0].len()), (1, "c", 12));
    assert_eq!(d[0].joints, ["e", "w"]);
    assert_eq!(report.frames_filled, 1);
    // A joint the file does not have.
    let e = read_chains_with_report(text.as_bytes(), "c.csv", &fps.clone().with_joints(&["hip"]))
        .unwrap_err();
    assert_eq!(
        e.to_string(),
        "c.csv:2: demo `c` has no joint `hip` (it has s,e,w); name only joints the file has"
    );
    // Errors name the file, the demo's first line, the demo and the joint.
    let all: Vec<(usize, &str)> = (0..12).map(|i| (i, "e")).collect();
    let (_, report) =
        read_chains_with_report(chain_csv(12, &all, true).as_bytes(), "c.csv", &fps).unwrap();
    assert!(report.is_clean(), "zero is a position unless asked");
    let opts = ReadOptions {
        gaps: GapOptions {
            zero_is_missing: true,
            ..GapOptions::default()
        },
        ..fps.clone()
    };
    let e = read_chains_with_report(chain_csv(12, &all, true).as_bytes(), "c.csv", &opts)
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with(
            "c.csv:2: demo `c`: joint `e` is missing (nan or 0,0,0) in every frame (12 frames)"
        ),
        "{e}"
    );
    let gap: Vec<(usize, &str)> = (2..10).map(|i| (i, "w")).collect();
    let e = read_chains_with_report(chain_csv(12, &gap, false).as_bytes(), "c.csv", &fps)
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("c.csv:2: demo `c`: nothing usable is left")
            && e.contains("8 frames of joint `w` from frame 2 (line 8)"),
        "{e}"
    );
}

#[test]
fn a_clean_file_reads_as_before() {
    let text = chain_csv(9, &[], false);
    let fps = ReadOptions::with_fps(30.0);
    let (d, report) = read_chains_with_report(text.as_bytes(), "c.csv", &fps).unwrap();
    assert!(report.is_clean());
    let mut out = Vec::new();
    write_chains(&mut out, "mem", &d, &[]).unwrap();
    let (again, _) = read_chains_with_report(&out[..], "mem", &ReadOptions::default()).unwrap();
    assert_eq!(again, d);
}

// ---------------------------------------------------------------- segmentation

/// A wrist making `reaches` minimum-jerk reaches of 0.3 m in 0.8 s with 0.7 s
/// rests at 30 frames/s, a still shoulder and an elbow half way.
fn reaching_arm(reaches: usize) -> ChainDemo {
    let mj = |tau: f64| {
        let t = tau.clamp(0.0, 1.0);
        t * t * t * (10.0 - 15.0 * t + 6.0 * t * t)
    };
    let n = (reaches as f64 * 1.5 * 30.0) as usize + 30;
    let t: Vec<f64> = (0..n).map(|i| i as f64 / 30.0).collect();
    let frames = t
        .iter()
        .map(|&t| {
            let k = ((t - 0.5) / 1.5).floor().clamp(0.0, reaches as f64 - 1.0);
            let phase = mj((t - 0.5 - 1.5 * k) / 0.8);
            let dir = if (k as usize).is_multiple_of(2) {
                phase
            } else {
                1.0 - phase
            };
            let wrist = v(0.3 * dir, 0.1 * dir, 0.8);
            vec![v(0.0, 0.0, 1.0), (wrist + v(0.0, 0.0, 1.0)) / 2.0, wrist]
        })
        .collect();
    ChainDemo {
        id: "rec".into(),
        joints: vec!["shoulder".into(), "elbow".into(), "wrist".into()],
        t,
        frames,
    }
}

#[test]
fn segmentation_after_drop_outs_finds_the_same_movements() {
    let clean = reaching_arm(6);
    let opts = SegmentOptions::default();
    let (moves, _) = segment_chains(std::slice::from_ref(&clean), "wrist", &opts).unwrap();
    assert_eq!(moves.len(), 6);
    let mut d = clean.clone();
    let lost = v(NAN, NAN, NAN);
    // Short gaps of the wrist and elbow in mid-reach and at rest, a long one
    // at a rest.
    for i in [25, 26, 27, 70, 115, 116] {
        d.frames[i][2] = lost;
    }
    for i in [60, 61, 200] {
        d.frames[i][1] = lost;
    }
    for i in 178..188 {
        d.frames[i][2] = lost;
    }
    let (mended, report) = mend_chains(vec![d], &GapOptions::default()).unwrap();
    assert_eq!(
        (report.frames_filled, report.frames_cut, report.demos_split),
        (9, 10, 1)
    );
    let (again, _) = segment_chains(&mended, "wrist", &opts).unwrap();
    assert_eq!(again.len(), moves.len());
    for (a, b) in again.iter().zip(&moves) {
        let (ta, tb) = ((a.t[0], a.t[a.len() - 1]), (b.t[0], b.t[b.len() - 1]));
        assert!(
            (ta.0 - tb.0).abs() < 0.1 && (ta.1 - tb.1).abs() < 0.1,
            "{} {ta:?} vs {} {tb:?}",
            a.id,
            b.id
        );
    }
    assert_eq!(again[0].id, "rec~1#1");
    assert!(again.iter().all(|m| m.validate().is_ok()));
}

// ---------------------------------------------------------------- properties

proptest! {
    /// Random drop-out masks on a point demo: no NaN comes out, times still
    /// increase, every short interior gap is filled and nothing else: each
    /// output frame is an input frame, valid ones unchanged.
    #[test]
    fn random_masks_fill_exactly_the_short_interior_gaps(
        mask in proptest::collection::vec(proptest::bool::weighted(0.3), 1..60),
        max_gap in 0usize..5,
    ) {
        let n = mask.len();
        let clean = line(n);
        let frames: Vec<usize> = (0..n).filter(|&i| mask[i]).collect();
        let d = with_missing(clean.clone(), &frames, v(NAN, 1.0, 1.0));
        let opts = GapOptions { max_gap, ..GapOptions::default() };
        // Which frames the rules keep and fill.
        let runs = runs(&mask);
        let fills = |i: usize| {
            runs.iter()
                .any(|&(a, b)| a <= i && i < b && a > 0 && b < n && b - a <= max_gap)
        };
        let kept: Vec<bool> = (0..n).map(|i| !mask[i] || fills(i)).collect();
        let expected: Vec<usize> = super::runs(&kept)
            .into_iter()
            .filter(|(a, b)| b - a >= MIN_PIECE_FRAMES)
            .flat_map(|(a, b)| a..b)
            .collect();
        match mend_one(d, &opts) {
            Ok((out, report)) => {
                prop_assert!(!frames.is_empty() || report.is_clean());
                let mut got = Vec::new();
                for piece in &out {
                    prop_assert!(piece.validate().is_ok());
                    prop_assert!(piece.t.windows(2).all(|w| w[1] > w[0]));
                    for (t, p) in piece.t.iter().zip(&piece.points) {
                        prop_assert!(p.iter().all(|c| c.is_finite()));
                        let i = clean.t.iter().position(|c| c == t).unwrap();
                        if mask[i] {
                            prop_assert!(fills(i));
                            prop_assert!((p - clean.points[i]).norm() < 1e-9);
                        } else {
                            prop_assert_eq!(*p, clean.points[i]);
                        }
                        got.push(i);
                    }
                }
                if frames.is_empty() {
                    prop_assert_eq!(got, (0..n).collect::<Vec<_>>());
                } else {
                    prop_assert_eq!(&got, &expected);
                    prop_assert_eq!(
                        report.frames_filled,
                        got.iter().filter(|&&i| mask[i]).count()
                    );
                    prop_assert_eq!(report.frames_cut, n - got.len());
                }
            }
            Err(DemoError::AllMissing { .. }) => prop_assert_eq!(frames.len(), n),
            Err(DemoError::TooFewFrames { .. }) => prop_assert!(expected.is_empty()),
            Err(e) => prop_assert!(false, "unexpected error {e}"),
        }
    }
}

proptest! {
    /// The same for chains of two joints with masks of their own: a frame is
    /// kept exactly when every joint is valid there or in a short interior
    /// gap of its own, within a piece of at least 3 such frames.
    #[test]
    fn random_chain_masks_keep_the_frames_every_joint_allows(
        masks in proptest::collection::vec(
            proptest::collection::vec(proptest::bool::weighted(0.2), 2), 1..50),
        max_gap in 0usize..4,
    ) {
        let n = masks.len();
        let mut clean = chain(n);
        clean.joints.truncate(2);
        clean.frames.iter_mut().for_each(|f| f.truncate(2));
        let mut d = clean.clone();
        for (i, m) in masks.iter().enumerate() {
            for (j, &lost) in m.iter().enumerate() {
                if lost {
                    d.frames[i][j] = v(1.0, NAN, 0.0);
                }
            }
        }
        let column = |j: usize| masks.iter().map(|m| m[j]).collect::<Vec<bool>>();
        let allowed = |j: usize, i: usize| {
            !masks[i][j]
                || runs(&column(j))
                    .iter()
                    .any(|&(a, b)| a <= i && i < b && a > 0 && b < n && b - a <= max_gap)
        };
        let ok: Vec<bool> = (0..n).map(|i| allowed(0, i) && allowed(1, i)).collect();
        let expected: Vec<usize> = runs(&ok)
            .into_iter()
            .filter(|(a, b)| b - a >= MIN_PIECE_FRAMES)
            .flat_map(|(a, b)| a..b)
            .collect();
        let any = masks.iter().flatten().any(|&m| m);
        let opts = GapOptions { max_gap, ..GapOptions::default() };
        match mend_chains(vec![d], &opts) {
            Ok((out, _)) => {
                let mut got = Vec::new();
                for piece in &out {
                    prop_assert!(piece.validate().is_ok());
                    for (t, f) in piece.t.iter().zip(&piece.frames) {
                        let i = clean.t.iter().position(|c| c == t).unwrap();
                        for (p, q) in f.iter().zip(&clean.frames[i]) {
                            prop_assert!((p - q).norm() < 1e-9);
                        }
                        got.push(i);
                    }
                }
                if any {
                    prop_assert_eq!(got, expected);
                } else {
                    prop_assert_eq!(got, (0..n).collect::<Vec<_>>());
                }
            }
            Err(DemoError::AllMissing { .. }) => {
                prop_assert!((0..2).any(|j| column(j).iter().all(|&m| m)));
            }
            Err(DemoError::TooFewFrames { .. }) => prop_assert!(expected.is_empty()),
            Err(e) => prop_assert!(false, "unexpected error {e}"),
        }
    }
}

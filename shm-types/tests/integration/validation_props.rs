//! Property tests: no payload a peer can write makes validation panic, and
//! whatever validation accepts decodes to finite waypoints.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use mimic_shm_types::{Command, CommandRequest, GoalForm, GoalSpace, MAX_WAYPOINTS, NUM_JOINTS};
use proptest::prelude::*;

const SIZE: usize = core::mem::size_of::<CommandRequest>();

fn check(req: &CommandRequest) {
    if let Ok(Command::Move(goal)) = req.validate() {
        let mut out = [[0.0; NUM_JOINTS]; MAX_WAYPOINTS];
        let n = goal.write_waypoints(&mut out);
        assert!((1..=MAX_WAYPOINTS).contains(&n));
        assert!(out[..n].iter().flatten().all(|v| v.is_finite()));
    }
}

/// Any f64 bit pattern, with the interesting ones over-represented.
fn any_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        any::<f64>(),
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(-0.0),
        -2.0..2.0f64,
        any::<u64>().prop_map(f64::from_bits),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2048))]

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), SIZE..=SIZE)) {
        let req = CommandRequest::from_bytes(&bytes).unwrap();
        check(&req);
    }

    #[test]
    fn random_fields_over_a_valid_header_never_panic(
        kind in 0u32..6,
        space in 0u32..4,
        form in 0u32..4,
        count in prop_oneof![0u32..8, Just(64), Just(65), Just(256), Just(257), any::<u32>()],
        samples in prop_oneof![0u32..40, Just(256), Just(257), any::<u32>()],
        duration in any_f64(),
        values in proptest::collection::vec(any_f64(), 0..64),
    ) {
        let mut req = CommandRequest::new(mimic_shm_types::CommandKind::Move, 1);
        req.kind = kind;
        req.goal.space = space;
        req.goal.form = form;
        req.goal.count = count;
        req.goal.samples = samples;
        req.goal.duration_s = duration;
        for (i, v) in values.iter().enumerate() {
            req.goal.points[i / NUM_JOINTS][i % NUM_JOINTS] = *v;
        }
        check(&req);
    }

    #[test]
    fn valid_plane_goals_are_accepted(
        pts in proptest::collection::vec((0.4..0.8f64, -0.3..0.3f64), 1..MAX_WAYPOINTS),
        duration in 0.01..100.0f64,
    ) {
        let pts: Vec<[f64; 2]> = pts.into_iter().map(|(x, y)| [x, y]).collect();
        let req = CommandRequest::plane_move(1, duration, &pts).unwrap();
        match req.validate().unwrap() {
            Command::Move(g) => {
                prop_assert_eq!(g.space, GoalSpace::Plane);
                prop_assert_eq!(g.form, GoalForm::Waypoints);
                prop_assert_eq!(g.waypoint_count(), pts.len());
            }
            other => panic!("{other:?}"),
        }
    }
}

#[test]
fn short_buffers_are_refused() {
    assert!(CommandRequest::from_bytes(&[0u8; SIZE - 1]).is_none());
    let req = CommandRequest::plane_move(9, 1.0, &[[0.6, 0.1]]).unwrap();
    // SAFETY: viewing a plain-old-data struct as bytes.
    let bytes =
        unsafe { core::slice::from_raw_parts((&req as *const CommandRequest).cast::<u8>(), SIZE) };
    assert_eq!(CommandRequest::from_bytes(bytes), Some(req));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2048))]

    /// A frame header a peer wrote never makes the check panic, and what it
    /// accepts describes exactly the bytes that came with it.
    #[test]
    fn random_frame_headers_are_checked_without_panic(
        bytes in proptest::collection::vec(any::<u8>(), 80..=80),
        payload_len in prop_oneof![Just(0usize), Just(2400 * 600), 0usize..10_000_000],
    ) {
        let h = mimic_shm_types::FrameHeader::from_bytes(&bytes).unwrap();
        if let Ok(format) = h.check(payload_len) {
            prop_assert!(h.width >= 1 && h.height >= 1);
            match format {
                mimic_shm_types::FrameFormat::Rgb8 => {
                    prop_assert!(h.stride as u64 >= 3 * h.width as u64);
                    prop_assert_eq!(h.stride as u64 * h.height as u64, payload_len as u64);
                }
                mimic_shm_types::FrameFormat::Point => prop_assert_eq!(payload_len, 0),
            }
        }
    }

    /// Whatever `add_obstacle` accepts is a finite obstacle within the bounds.
    #[test]
    fn accepted_obstacles_are_within_bounds(
        x in any_f64(), y in any_f64(), radius in any_f64(), height in any_f64(),
    ) {
        if let Ok(req) = CommandRequest::add_obstacle(1, x, y, radius, height) {
            let Ok(Command::AddObstacle(o)) = req.validate() else {
                panic!("constructor and validation disagree");
            };
            prop_assert!(o.x.abs() <= 10.0 && o.y.abs() <= 10.0);
            prop_assert!(o.radius > 0.0 && o.radius <= 1.0);
            prop_assert!(o.height > 0.0 && o.height <= 2.0);
        }
    }
}

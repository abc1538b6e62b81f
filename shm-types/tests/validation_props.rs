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

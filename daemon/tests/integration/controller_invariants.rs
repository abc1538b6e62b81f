//! Seeded random goals in virtual time against the controller's invariants:
//! the setpoint stream never breaks a limit, goals that run to the end arrive
//! exactly, stop and estop behave, bad input is rejected.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use mimic_config::DaemonConfig;
use mimic_daemon::backend::{Backend, SimBackend};
use mimic_daemon::controller::Controller;
use mimic_shm_types::{
    CommandKind, CommandRequest, GoalEventKind, GoalSpace, Joints, LimitSet, Mode, RejectReason,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Checks the setpoint stream with its own finite differences (independent of
/// the daemon's monitor).
struct StreamCheck {
    limits: LimitSet,
    dt: f64,
    p: Joints,
    v: Joints,
    a: Joints,
    worst: [f64; 3],
}

impl StreamCheck {
    fn new(limits: LimitSet, dt: f64, q: Joints) -> Self {
        StreamCheck {
            limits,
            dt,
            p: q,
            v: [0.0; 6],
            a: [0.0; 6],
            worst: [0.0; 3],
        }
    }

    fn reset(&mut self, q: Joints) {
        self.p = q;
        self.v = [0.0; 6];
        self.a = [0.0; 6];
    }

    #[allow(clippy::needless_range_loop)]
    fn push(&mut self, q: &Joints, cycle: u64) {
        let l = &self.limits;
        for j in 0..6 {
            assert!(q[j].is_finite(), "cycle {cycle}: joint {j} not finite");
            assert!(
                q[j] >= l.pos_min[j] - 1e-9 && q[j] <= l.pos_max[j] + 1e-9,
                "cycle {cycle}: joint {j} position {} outside range",
                q[j]
            );
            let v = (q[j] - self.p[j]) / self.dt;
            let a = (v - self.v[j]) / self.dt;
            let jerk = (a - self.a[j]) / self.dt;
            let ratios = [
                v.abs() / l.vel[j],
                a.abs() / l.acc[j],
                jerk.abs() / l.jerk[j],
            ];
            for (k, r) in ratios.iter().enumerate() {
                self.worst[k] = self.worst[k].max(*r);
                assert!(
                    *r <= 1.0 + 1e-6,
                    "cycle {cycle}: joint {j} limit {k} ratio {r}"
                );
            }
            self.v[j] = v;
            self.a[j] = a;
        }
        self.p = *q;
    }
}

struct Harness {
    c: Controller<SimBackend>,
    check: StreamCheck,
}

impl Harness {
    fn new() -> Self {
        let config = DaemonConfig::default();
        let mut backend = SimBackend::new(config.sim);
        let initial = backend.start().unwrap();
        let c = Controller::new(&config, backend, initial);
        let check = StreamCheck::new(c.sample().limits, config.period_s(), initial.joints);
        Harness { c, check }
    }

    fn cycle(&mut self, cmd: Option<&CommandRequest>) -> Option<mimic_shm_types::CommandReply> {
        self.c.begin_cycle();
        let reply = cmd.map(|r| self.c.handle_command(r));
        let s = *self.c.end_cycle();
        if let (Some(r), Some(reply)) = (cmd, reply)
            && r.kind == CommandKind::Reset.code()
            && reply.outcome().is_ok()
        {
            // The generator restarts from the measured joints (by design).
            self.check.reset(s.setpoint);
        }
        self.check.push(&s.setpoint, s.cycle);
        assert_ne!(
            s.mode,
            Mode::Faulted.code(),
            "faulted at cycle {}: {:?}",
            s.cycle,
            self.c.last_violation()
        );
        reply
    }

    /// One cycle with a command, without the stream check (for commands that
    /// are expected to restart the generator).
    fn cycle_unchecked(&mut self, cmd: &CommandRequest) -> mimic_shm_types::CommandReply {
        self.c.begin_cycle();
        let reply = self.c.handle_command(cmd);
        self.c.end_cycle();
        reply
    }

    /// Runs until the goal ends; returns the kind of its last event.
    fn run_to_end(&mut self, goal_id: u64, max_cycles: usize) -> GoalEventKind {
        for _ in 0..max_cycles {
            self.cycle(None);
            while let Some(e) = self.c.pop_event() {
                if e.goal_id == goal_id && e.kind != GoalEventKind::Started.code() {
                    if e.kind == GoalEventKind::Aborted.code() {
                        println!(
                            "goal {goal_id} aborted: {:?} at cycle {}",
                            e.reason(),
                            e.cycle
                        );
                    }
                    return e.kind().unwrap();
                }
            }
        }
        panic!("goal {goal_id} did not end in {max_cycles} cycles");
    }
}

fn plane_point(rng: &mut ChaCha8Rng) -> [f64; 2] {
    // The reach with the tool pointing down ends at 0.896 m from the J1 axis.
    [rng.random_range(0.45..0.80), rng.random_range(-0.35..0.35)]
}

#[test]
fn thousand_random_goals_keep_every_limit_and_arrive() {
    let _shared = mimic_test_support::shared();
    let mut rng = ChaCha8Rng::seed_from_u64(0x5eed_0001);
    let mut h = Harness::new();
    let home = h.c.setpoint().position;
    let (mut finished, mut preempted, mut stopped, mut estopped) = (0, 0, 0, 0);
    let mut unreachable = 0;
    for i in 0..1000u64 {
        let duration = rng.random_range(0.05..1.5);
        let n = rng.random_range(1..6);
        let joint = rng.random_bool(0.3);
        let req = if joint {
            let wps: Vec<Joints> = (0..n)
                .map(|_| {
                    let mut q = home;
                    for x in q.iter_mut() {
                        *x += rng.random_range(-0.4..0.4);
                    }
                    q
                })
                .collect();
            CommandRequest::joint_move(i, duration, &wps).unwrap()
        } else {
            let wps: Vec<[f64; 2]> = (0..n).map(|_| plane_point(&mut rng)).collect();
            CommandRequest::plane_move(i, duration, &wps).unwrap()
        };
        let reply = h.cycle(Some(&req)).unwrap();
        match reply.outcome() {
            Ok(()) => {}
            // Random points near the edge of the reach: the spline between
            // them may leave it, which the daemon must refuse up front.
            Err(r) if !joint && r.reason == RejectReason::Unreachable => {
                unreachable += 1;
                continue;
            }
            Err(r) => panic!("goal {i} rejected: {r:?}"),
        }
        let goal_id = reply.goal_id;
        let roll: f64 = rng.random();
        if roll < 0.6 {
            assert_eq!(
                h.run_to_end(goal_id, 60_000),
                GoalEventKind::Finished,
                "goal {i}"
            );
            finished += 1;
            let s = *h.c.sample();
            if joint {
                let last = req.goal.points[n - 1];
                assert_eq!(s.setpoint, last, "goal {i}: joint goal must end exactly");
            } else {
                let last = req.goal.points[n - 1];
                let err = ((s.ee[0] - last[0]).powi(2) + (s.ee[1] - last[1]).powi(2)).sqrt();
                assert!(err < 1e-4, "goal {i}: plane end error {err} m");
            }
            assert!(s.setpoint_vel.iter().all(|&v| v == 0.0));
        } else {
            for _ in 0..rng.random_range(1..400) {
                h.cycle(None);
            }
            if roll < 0.7 {
                h.cycle(Some(&CommandRequest::new(CommandKind::Stop, 10_000 + i)));
                let mut guard = 0;
                while h.c.mode() != Mode::Idle {
                    h.cycle(None);
                    guard += 1;
                    assert!(guard < 20_000);
                }
                stopped += 1;
            } else if roll < 0.75 {
                h.cycle(Some(&CommandRequest::new(CommandKind::Estop, 20_000 + i)));
                let mut guard = 0;
                while !h.c.setpoint().is_at_rest() {
                    h.cycle(None);
                    guard += 1;
                    assert!(guard < 20_000);
                }
                let r = h
                    .cycle(Some(&CommandRequest::new(CommandKind::Reset, 30_000 + i)))
                    .unwrap();
                assert!(r.outcome().is_ok());
                estopped += 1;
            } else {
                preempted += 1;
            }
            while h.c.pop_event().is_some() {}
        }
    }
    println!(
        "finished {finished}, preempted {preempted}, stopped {stopped}, estopped {estopped}, unreachable {unreachable}; worst ratio v {:.3} a {:.3} j {:.3}",
        h.check.worst[0], h.check.worst[1], h.check.worst[2]
    );
    assert!(finished > 500 && preempted > 100 && stopped > 50 && estopped > 20);
    assert!(
        unreachable < 30,
        "{unreachable} random plane goals refused as unreachable"
    );
    assert_eq!(h.c.brake_overrides(), 0);
}

#[test]
fn slow_waypoint_goals_pass_within_two_millimetres_of_every_waypoint() {
    let _shared = mimic_test_support::shared();
    let mut h = Harness::new();
    let square = [
        [0.55, -0.1],
        [0.55, 0.1],
        [0.75, 0.1],
        [0.75, -0.1],
        [0.55, -0.1],
    ];
    let req = CommandRequest::plane_move(1, 8.0, &square).unwrap();
    let reply = h.cycle(Some(&req)).unwrap();
    let kin = mimic_sim::Kinematics::default();
    let mut nearest = [f64::INFINITY; 5];
    let goal = reply.goal_id;
    loop {
        h.cycle(None);
        let p = kin.forward(&h.c.setpoint().position).translation;
        for (d, w) in nearest.iter_mut().zip(&square) {
            *d = d.min(((p[0] - w[0]).powi(2) + (p[1] - w[1]).powi(2)).sqrt());
        }
        if h.c.mode() == Mode::Idle {
            break;
        }
    }
    let _ = goal;
    println!("closest approach to each waypoint (m): {nearest:?}");
    for d in nearest {
        // Documented tolerance (daemon README): 2 mm for references well
        // inside the limits; measured 1.04 mm at the sharpest corner here.
        assert!(d < 2e-3, "{nearest:?}");
    }
}

#[test]
fn stop_brakes_to_rest_and_estop_blocks_motion_until_reset() {
    let _shared = mimic_test_support::shared();
    let mut h = Harness::new();
    let req = CommandRequest::plane_move(1, 1.0, &[[0.8, 0.3]]).unwrap();
    h.cycle(Some(&req));
    for _ in 0..400 {
        h.cycle(None);
    }
    assert!(h.c.setpoint().velocity.iter().any(|v| v.abs() > 0.1));
    h.cycle(Some(&CommandRequest::new(CommandKind::Stop, 2)));
    assert_eq!(h.c.mode(), Mode::Stopping);
    let mut events = vec![];
    while h.c.mode() != Mode::Idle {
        h.cycle(None);
        while let Some(e) = h.c.pop_event() {
            events.push(e);
        }
    }
    assert!(h.c.setpoint().is_at_rest());
    assert!(
        events
            .iter()
            .any(|e| e.kind == GoalEventKind::Aborted.code())
    );

    h.cycle(Some(&CommandRequest::new(CommandKind::Estop, 3)));
    assert_eq!(h.c.mode(), Mode::Estopped);
    let r = h.cycle(Some(&req)).unwrap();
    assert_eq!(r.outcome().unwrap_err().reason, RejectReason::Estopped);
    h.cycle(Some(&CommandRequest::new(CommandKind::Reset, 4)))
        .unwrap()
        .outcome()
        .unwrap();
    assert_eq!(h.c.mode(), Mode::Idle);
    let r = h.cycle(Some(&req)).unwrap();
    assert!(r.outcome().is_ok());
}

#[test]
fn unreachable_and_out_of_range_goals_are_rejected_with_their_index() {
    let _shared = mimic_test_support::shared();
    let mut h = Harness::new();
    let far = CommandRequest::plane_move(1, 1.0, &[[0.6, 0.0], [1.5, 0.0]]).unwrap();
    let r = h.cycle(Some(&far)).unwrap().outcome().unwrap_err();
    assert_eq!((r.reason, r.index), (RejectReason::Unreachable, Some(1)));
    let mut q = h.c.setpoint().position;
    q[4] = 3.0; // J5 range is -105..+120 degrees
    let r = h
        .cycle(Some(
            &CommandRequest::joint_move(2, 1.0, &[h.c.setpoint().position, q]).unwrap(),
        ))
        .unwrap()
        .outcome()
        .unwrap_err();
    assert_eq!((r.reason, r.index), (RejectReason::JointLimit, Some(1)));
    assert_eq!(h.c.mode(), Mode::Idle);
}

#[test]
fn dct_plane_goal_decodes_and_arrives_at_its_last_sample() {
    let _shared = mimic_test_support::shared();
    let mut h = Harness::new();
    // A path from (0.55, -0.2) to (0.75, 0.2) with a bulge, 20 samples, 5 coefficients.
    let n = 20;
    let xs: Vec<f64> = (0..n).map(|i| 0.55 + 0.2 * i as f64 / 19.0).collect();
    let ys: Vec<f64> = (0..n)
        .map(|i| {
            -0.2 + 0.4 * i as f64 / 19.0 + 0.05 * (std::f64::consts::PI * i as f64 / 19.0).sin()
        })
        .collect();
    let mut cx = [0.0; 5];
    let mut cy = [0.0; 5];
    mimic_shm_types::dct::encode(&xs, &mut cx);
    mimic_shm_types::dct::encode(&ys, &mut cy);
    let req = CommandRequest::dct_move(1, GoalSpace::Plane, 3.0, n, &[&cx, &cy]).unwrap();
    let reply = h.cycle(Some(&req)).unwrap();
    assert!(reply.outcome().is_ok());
    let mut end_x = [0.0; 20];
    let mut end_y = [0.0; 20];
    mimic_shm_types::dct::decode(&cx, &mut end_x);
    mimic_shm_types::dct::decode(&cy, &mut end_y);
    assert_eq!(h.run_to_end(reply.goal_id, 20_000), GoalEventKind::Finished);
    let ee = h.c.sample().ee;
    assert!(
        (ee[0] - end_x[19]).abs() < 1e-4 && (ee[1] - end_y[19]).abs() < 1e-4,
        "{ee:?}"
    );
}

#[test]
fn a_backend_fault_brakes_latches_and_reset_restarts_from_the_measured_arm() {
    let _shared = mimic_test_support::shared();
    let mut h = Harness::new();
    let req = CommandRequest::plane_move(1, 2.0, &[[0.75, 0.2]]).unwrap();
    h.cycle(Some(&req));
    for _ in 0..700 {
        h.cycle(None);
    }
    // The simulated drive stops dead (an injected fault): the arm holds still
    // wherever it is while the setpoint brakes on.
    h.c.backend_mut().arm_mut().inject_fault();
    h.c.begin_cycle();
    let s = *h.c.end_cycle();
    h.check.push(&s.setpoint, s.cycle);
    assert_eq!(h.c.mode(), Mode::Faulted);
    assert_eq!(h.c.fault(), mimic_shm_types::FaultCode::Backend);
    let mut events = vec![];
    let mut guard = 0;
    while !h.c.setpoint().is_at_rest() {
        h.c.begin_cycle();
        let s = *h.c.end_cycle();
        h.check.push(&s.setpoint, s.cycle);
        while let Some(e) = h.c.pop_event() {
            events.push(e);
        }
        guard += 1;
        assert!(guard < 20_000);
    }
    assert_eq!(h.c.brake_overrides(), 0);
    let r = h.cycle_unchecked(&req);
    assert_eq!(r.outcome().unwrap_err().reason, RejectReason::Faulted);
    let r = h.cycle_unchecked(&CommandRequest::new(CommandKind::Reset, 2));
    assert!(r.outcome().is_ok(), "{:?}", r.outcome());
    assert_eq!(h.c.mode(), Mode::Idle);
    let measured = h.c.sample().joints;
    assert_eq!(
        h.c.setpoint().position,
        measured,
        "restarted from the measured arm"
    );
    h.check.reset(measured);
    let r = h.cycle(Some(&req)).unwrap();
    assert_eq!(h.run_to_end(r.goal_id, 20_000), GoalEventKind::Finished);
}

#[test]
fn reset_right_after_an_estop_keeps_the_setpoint_when_the_arm_only_lags() {
    let _shared = mimic_test_support::shared();
    let mut h = Harness::new();
    h.cycle(Some(
        &CommandRequest::plane_move(1, 2.0, &[[0.75, 0.2]]).unwrap(),
    ));
    for _ in 0..700 {
        h.cycle(None);
    }
    h.cycle(Some(&CommandRequest::new(CommandKind::Estop, 2)));
    while !h.c.setpoint().is_at_rest() {
        h.cycle(None);
    }
    let held = h.c.setpoint().position;
    let lag = (0..6)
        .map(|j| (h.c.sample().joints[j] - held[j]).abs())
        .fold(0.0, f64::max);
    assert!(lag > 0.0, "the servo still lags right after the brake");
    // Harness::cycle would re-seed its check on an accepted reset; use the
    // raw cycle so that any step of the stream is caught.
    h.c.begin_cycle();
    assert!(
        h.c.handle_command(&CommandRequest::new(CommandKind::Reset, 3))
            .outcome()
            .is_ok()
    );
    let s = *h.c.end_cycle();
    h.check.push(&s.setpoint, s.cycle);
    assert_eq!(s.setpoint, held);
}

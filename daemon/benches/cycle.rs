//! Cost of one full control cycle of [`Controller`] over [`SimBackend`]
//! (`begin_cycle` + `end_cycle` while a plane goal runs; no waiting, no IPC),
//! next to the bare `rsruckig` updates it contains and the other parts of the
//! cycle, measured in the same run so that the ratios are comparable.
//!
//! Run: `cargo bench -p mimic-daemon --bench cycle`. Results: `BENCHMARKS.md`.
//!
//! Every part is fed the same data: a fixed, deterministic list of plane goals
//! ([`GOALS`]) is turned once, before measuring, into the joint reference the
//! controller follows (IK of the plane path, finite differences, exactly as
//! `Controller::step_goal` does), and the generator states along it.
//!
//! - `controller_cycle`: the controller; when a goal's setpoint comes to rest
//!   at its end (the goal then only waits for the servo to settle), the next
//!   goal is started outside the timed section (`iter_custom`), so every timed
//!   cycle is a tracking cycle.
//! - `generator_track`: `MotionGenerator::track` on the recorded reference
//!   (one Trackig update plus one stop-within-range probe).
//! - `trackig_update`: a bare `Trackig<6, IgnoreErrorHandler>` update on the
//!   recorded moving target, same limits (including the joint ranges as
//!   position limits), `Synchronization::None`.
//! - `stop_probe`: the probe alone: a velocity-interface `Ruckig::calculate`
//!   to rest plus `get_position_extrema`, from the recorded states.
//! - `ruckig_update_new_target_{time,none}`: a plain `Ruckig<6, _>` update to
//!   a new (seeded random) target every iteration, time synchronisation or
//!   none.
//! - `ik_plane_inverse_nearest`, `fk_forward`, `sim_backend_read_write`,
//!   `monitor_check`, `reference_sample`: the rest of a plane-goal cycle.
//! - `bridge_take_request_publish_state`: what the loop thread adds to the
//!   controller per cycle to talk to the IPC thread (poll the request queue,
//!   queue the state sample).
//! - `goal_start_handle_command`: accepting a plane goal (validation, path
//!   load, reach check with IK at every waypoint and half-way): once per goal,
//!   not part of `controller_cycle`; `..._max_waypoints` for a plane goal of
//!   `MAX_WAYPOINTS` (256) waypoints.
#![allow(
    clippy::unwrap_used,
    clippy::expect_used,
    clippy::panic,
    clippy::needless_range_loop,
    missing_docs,
    missing_debug_implementations
)]

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{Criterion, criterion_group, criterion_main};
use mimic_config::DaemonConfig;
use mimic_daemon::backend::{Backend, SimBackend};
use mimic_daemon::bridge::Bridge;
use mimic_daemon::controller::Controller;
use mimic_daemon::generator::{MotionGenerator, SetpointState, StepStatus};
use mimic_daemon::monitor::LimitMonitor;
use mimic_shm_types::ReferencePath;
use mimic_shm_types::{CommandRequest, Joints, LimitSet, MAX_WAYPOINTS, Mode, NUM_JOINTS};
use mimic_sim::Kinematics;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rsruckig::prelude::*;

/// The plane goals, run in this order, over and over: (duration s, waypoints
/// `[x, y]` m). All inside the reachable workspace x ∈ [0.45, 0.80],
/// y ∈ [−0.35, 0.35] of the default plane.
const GOALS: &[(f64, &[[f64; 2]])] = &[
    (1.0, &[[0.70, 0.10]]),
    (1.5, &[[0.55, -0.20], [0.75, 0.0]]),
    (0.8, &[[0.60, 0.25]]),
    (2.0, &[[0.50, 0.0], [0.65, -0.25], [0.78, 0.15]]),
    (
        2.5,
        &[
            [0.55, -0.1],
            [0.55, 0.1],
            [0.75, 0.1],
            [0.75, -0.1],
            [0.55, -0.1],
        ],
    ),
    (1.2, &[[0.65, 0.0]]),
];

fn config() -> DaemonConfig {
    DaemonConfig::default()
}

/// The limits exactly as `Controller::new` builds them.
fn limit_set(config: &DaemonConfig) -> LimitSet {
    LimitSet {
        pos_min: config.sim.limits.min,
        pos_max: config.sim.limits.max,
        vel: config.limits.vel,
        acc: config.limits.acc,
        jerk: config.limits.jerk,
    }
}

fn requests() -> Vec<CommandRequest> {
    GOALS
        .iter()
        .enumerate()
        .map(|(i, (d, wps))| CommandRequest::plane_move(i as u64 + 1, *d, wps).unwrap())
        .collect()
}

// ---------------------------------------------------------------------------
// The controller, kept busy with goals.

struct Cycler {
    c: Controller<SimBackend>,
    requests: Vec<CommandRequest>,
    next: usize,
}

impl Cycler {
    fn new() -> Self {
        let config = config();
        let mut backend = SimBackend::new(config.sim);
        let initial = backend.start().unwrap();
        Cycler {
            c: Controller::new(&config, backend, initial),
            requests: requests(),
            next: 0,
        }
    }

    /// A goal is running and its setpoint still moves (not settling, not idle).
    fn tracking(&self) -> bool {
        self.c.mode() == Mode::Moving && !self.c.setpoint().is_at_rest()
    }

    /// One full cycle that starts the next goal (preempting a settling one).
    fn start_next_goal(&mut self) {
        let req = &self.requests[self.next % self.requests.len()];
        self.next += 1;
        self.c.begin_cycle();
        let reply = self.c.handle_command(req);
        assert!(reply.outcome().is_ok(), "goal rejected: {reply:?}");
        self.c.end_cycle();
        while self.c.pop_event().is_some() {}
        // The reference blends in from rest: its first few samples may not
        // move the setpoint at all (below floating-point resolution).
        for _ in 0..1000 {
            if self.tracking() {
                break;
            }
            self.cycle();
        }
        assert!(self.tracking(), "goal did not start moving");
    }

    fn cycle(&mut self) {
        self.c.begin_cycle();
        black_box(self.c.end_cycle());
    }
}

/// Runs the goal list once and checks that every goal tracks to its end
/// without abort or fault; returns the tracking cycles per goal.
fn check_goal_list() -> Vec<u64> {
    let mut cy = Cycler::new();
    let mut counts = Vec::new();
    for _ in 0..GOALS.len() {
        cy.start_next_goal();
        let mut n = 1;
        while cy.tracking() {
            cy.cycle();
            n += 1;
            assert!(n < 100_000);
        }
        assert_eq!(cy.c.mode(), Mode::Moving, "goal aborted or faulted");
        counts.push(n);
    }
    counts
}

// ---------------------------------------------------------------------------
// The recorded reference: what the controller feeds its generator.

struct Reference {
    /// Target (position, velocity, acceleration) of each tracking cycle.
    target: Vec<(Joints, Joints, Joints)>,
    /// Generator state before each cycle.
    before: Vec<SetpointState>,
    /// Generator state after each cycle (what the stop probe checks).
    after: Vec<SetpointState>,
    /// Plane point of each cycle and the IK seed (previous joint reference).
    ik: Vec<([f64; 2], Joints)>,
    /// (reference path, sample time) of each cycle.
    samples: Vec<(usize, f64)>,
    paths: Vec<ReferencePath>,
}

/// Replays `Controller::start_goal`/`step_goal` for plane goals: the joint
/// reference is the IK of the plane path, following the reference's own IK
/// branch, differentiated by finite differences, zero velocity and
/// acceleration once the path ends; the generator tracks it until it reports
/// `Reached` at the end.
fn record_reference() -> Reference {
    let config = config();
    let dt = config.period_s();
    let limits = limit_set(&config);
    let kin = Kinematics::new(config.sim.geometry);
    let joint_limits = config.sim.limits;
    let plane = config.sim.plane;
    let mut generator = MotionGenerator::new(dt, &limits, config.sim.initial_joints);
    let mut r = Reference {
        target: Vec::new(),
        before: Vec::new(),
        after: Vec::new(),
        ik: Vec::new(),
        samples: Vec::new(),
        paths: Vec::new(),
    };
    for (duration, wps) in GOALS {
        let current = generator.state().position;
        let flange = kin.forward(&current).translation;
        let start = [flange[0], flange[1], 0.0, 0.0, 0.0, 0.0];
        let waypoints: Vec<Joints> = wps
            .iter()
            .map(|p| [p[0], p[1], 0.0, 0.0, 0.0, 0.0])
            .collect();
        let mut path = ReferencePath::default();
        path.load(&start, &waypoints, *duration);
        let p0 = path.sample(0.0).0;
        let mut ik_prev = kin
            .inverse_nearest(&plane.pose(p0[0], p0[1]), &current, &joint_limits)
            .unwrap();
        let mut ik_prev_vel = [0.0; NUM_JOINTS];
        let mut t = 0.0;
        loop {
            t += dt;
            let p = path.sample(t).0;
            let seed = ik_prev;
            let q = kin
                .inverse_nearest(&plane.pose(p[0], p[1]), &ik_prev, &joint_limits)
                .unwrap();
            let mut qd = [0.0; NUM_JOINTS];
            let mut qdd = [0.0; NUM_JOINTS];
            for j in 0..NUM_JOINTS {
                qd[j] = (q[j] - ik_prev[j]) / dt;
                qdd[j] = (qd[j] - ik_prev_vel[j]) / dt;
            }
            if t >= path.duration() {
                qd = [0.0; NUM_JOINTS];
                qdd = [0.0; NUM_JOINTS];
            }
            ik_prev = q;
            ik_prev_vel = qd;
            r.before.push(*generator.state());
            let status = generator.track(&q, &qd, &qdd).unwrap();
            r.after.push(*generator.state());
            r.target.push((q, qd, qdd));
            r.ik.push(([p[0], p[1]], seed));
            r.samples.push((r.paths.len(), t));
            if status == StepStatus::Reached && t >= path.duration() {
                break;
            }
        }
        r.paths.push(path);
    }
    r
}

fn track_input(config: &DaemonConfig) -> InputParameter<NUM_JOINTS> {
    let limits = limit_set(config);
    let mut input = InputParameter::new(None);
    for j in 0..NUM_JOINTS {
        input.max_velocity[j] = limits.vel[j];
        input.max_acceleration[j] = limits.acc[j];
        input.max_jerk[j] = limits.jerk[j];
    }
    input.synchronization = Synchronization::None;
    let mut min = DataArrayOrVec::new(None, 0.0);
    let mut max = DataArrayOrVec::new(None, 0.0);
    for j in 0..NUM_JOINTS {
        min[j] = limits.pos_min[j];
        max[j] = limits.pos_max[j];
    }
    input.min_position = Some(min);
    input.max_position = Some(max);
    input
}

fn load_current(input: &mut InputParameter<NUM_JOINTS>, s: &SetpointState) {
    for j in 0..NUM_JOINTS {
        input.current_position[j] = s.position[j];
        input.current_velocity[j] = s.velocity[j];
        input.current_acceleration[j] = s.acceleration[j];
    }
}

// ---------------------------------------------------------------------------
// Benchmarks.

fn bench_cycle(c: &mut Criterion) {
    let counts = check_goal_list();
    let reference = record_reference();
    eprintln!(
        "goal list: {} plane goals, tracking cycles per goal {:?} (controller) / {} in total (recorded reference)",
        GOALS.len(),
        counts,
        reference.target.len()
    );
    let config = config();
    let dt = config.period_s();
    let mut group = c.benchmark_group("cycle");

    let mut cy = Cycler::new();
    group.bench_function("controller_cycle", |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            let mut done = 0;
            while done < iters {
                if !cy.tracking() {
                    cy.start_next_goal();
                }
                let start = Instant::now();
                while done < iters && cy.tracking() {
                    cy.cycle();
                    done += 1;
                }
                total += start.elapsed();
            }
            total
        });
    });

    let limits = limit_set(&config);
    let mut generator = MotionGenerator::new(dt, &limits, config.sim.initial_joints);
    let mut i = 0;
    group.bench_function("generator_track", |b| {
        b.iter(|| {
            if i == reference.target.len() {
                i = 0;
                generator.restore(reference.before[0]);
            }
            let (q, qd, qdd) = &reference.target[i];
            i += 1;
            black_box(generator.track(q, qd, qdd).unwrap())
        });
    });

    let mut tracker = Trackig::<NUM_JOINTS, IgnoreErrorHandler>::new(None, dt);
    let mut input = track_input(&config);
    let mut output = OutputParameter::<NUM_JOINTS>::new(None);
    let mut target = TargetState::<NUM_JOINTS>::new(None);
    load_current(&mut input, &reference.before[0]);
    let mut i = 0;
    group.bench_function("trackig_update", |b| {
        b.iter(|| {
            if i == reference.target.len() {
                i = 0;
                tracker.reset();
                load_current(&mut input, &reference.before[0]);
            }
            let (q, qd, qdd) = &reference.target[i];
            i += 1;
            for j in 0..NUM_JOINTS {
                target.position[j] = q[j];
                target.velocity[j] = qd[j];
                target.acceleration[j] = qdd[j];
            }
            let r = tracker.update(&target, &input, &mut output).unwrap();
            output.pass_to_input(&mut input);
            black_box(r)
        });
    });

    let mut probe = Ruckig::<NUM_JOINTS, IgnoreErrorHandler>::new(None, dt);
    let mut probe_input = InputParameter::<NUM_JOINTS>::new(None);
    for j in 0..NUM_JOINTS {
        probe_input.max_velocity[j] = limits.vel[j];
        probe_input.max_acceleration[j] = limits.acc[j];
        probe_input.max_jerk[j] = limits.jerk[j];
    }
    probe_input.control_interface = ControlInterface::Velocity;
    probe_input.synchronization = Synchronization::None;
    let mut trajectory = Trajectory::<NUM_JOINTS>::new(None);
    let mut i = 0;
    group.bench_function("stop_probe", |b| {
        b.iter(|| {
            let s = &reference.after[i];
            i = (i + 1) % reference.after.len();
            load_current(&mut probe_input, s);
            let r = probe.calculate(&probe_input, &mut trajectory).unwrap();
            let extrema = trajectory.get_position_extrema();
            black_box((r, extrema[0].min, extrema[NUM_JOINTS - 1].max))
        });
    });

    // A new random target near home every iteration, from the moving state
    // the previous update reached.
    let mut rng = ChaCha8Rng::seed_from_u64(0xbe4c_0001);
    let home = config.sim.initial_joints;
    let targets: Vec<Joints> = (0..4096)
        .map(|_| {
            let mut q = home;
            for x in q.iter_mut() {
                *x += rng.random_range(-0.5..0.5);
            }
            q
        })
        .collect();
    for (name, sync) in [
        ("ruckig_update_new_target_time", Synchronization::Time),
        ("ruckig_update_new_target_none", Synchronization::None),
    ] {
        let mut otg = Ruckig::<NUM_JOINTS, IgnoreErrorHandler>::new(None, dt);
        let mut input = InputParameter::<NUM_JOINTS>::new(None);
        for j in 0..NUM_JOINTS {
            input.max_velocity[j] = limits.vel[j];
            input.max_acceleration[j] = limits.acc[j];
            input.max_jerk[j] = limits.jerk[j];
            input.current_position[j] = home[j];
        }
        input.synchronization = sync;
        let mut output = OutputParameter::<NUM_JOINTS>::new(None);
        let mut i = 0;
        group.bench_function(name, |b| {
            b.iter(|| {
                let t = &targets[i];
                i = (i + 1) % targets.len();
                for j in 0..NUM_JOINTS {
                    input.target_position[j] = t[j];
                }
                let r = otg.update(&input, &mut output).unwrap();
                output.pass_to_input(&mut input);
                black_box(r)
            });
        });
    }

    let kin = Kinematics::new(config.sim.geometry);
    let joint_limits = config.sim.limits;
    let plane = config.sim.plane;
    let mut i = 0;
    group.bench_function("ik_plane_inverse_nearest", |b| {
        b.iter(|| {
            let (p, seed) = &reference.ik[i];
            i = (i + 1) % reference.ik.len();
            black_box(kin.inverse_nearest(&plane.pose(p[0], p[1]), seed, &joint_limits))
        });
    });

    let mut i = 0;
    group.bench_function("fk_forward", |b| {
        b.iter(|| {
            let q = &reference.after[i].position;
            i = (i + 1) % reference.after.len();
            black_box(kin.forward(q).translation)
        });
    });

    let mut backend = SimBackend::new(config.sim);
    backend.start().unwrap();
    let mut i = 0;
    group.bench_function("sim_backend_read_write", |b| {
        b.iter(|| {
            if i == reference.after.len() {
                i = 0;
                backend.arm_mut().reset_to(&config.sim.initial_joints);
            }
            let q = &reference.after[i].position;
            i += 1;
            let m = backend.read().unwrap();
            backend.write(q, dt).unwrap();
            black_box(m)
        });
    });

    let mut monitor = LimitMonitor::new(limits, dt, config.sim.initial_joints);
    let mut i = 0;
    group.bench_function("monitor_check", |b| {
        b.iter(|| {
            if i == reference.after.len() {
                i = 0;
                monitor.reset_to(config.sim.initial_joints);
            }
            let q = &reference.after[i].position;
            i += 1;
            black_box(monitor.check(q)).unwrap();
        });
    });

    let mut i = 0;
    group.bench_function("reference_sample", |b| {
        b.iter(|| {
            let (path, t) = reference.samples[i];
            i = (i + 1) % reference.samples.len();
            black_box(reference.paths[path].sample(t))
        });
    });

    // The loop thread's side of the hand-over to the IPC thread, per cycle:
    // poll for a request (none) and queue the state sample. The IPC thread's
    // side (taking the samples) runs untimed between batches.
    let bridge = Bridge::default();
    let sample = *Cycler::new().c.sample();
    group.bench_function("bridge_take_request_publish_state", |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            let mut done = 0;
            while done < iters {
                let n = (iters - done).min(1024);
                let start = Instant::now();
                for _ in 0..n {
                    black_box(bridge.take_request());
                    bridge.publish_state(black_box(sample));
                }
                total += start.elapsed();
                done += n;
                while bridge.take_state().is_some() {}
            }
            total
        });
    });

    // At rest at home: every request preempts the previous (not yet moved)
    // goal, so each one is checked from the same start.
    let mut cy = Cycler::new();
    group.bench_function("goal_start_handle_command", |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for _ in 0..iters {
                let req = &cy.requests[cy.next % cy.requests.len()];
                cy.next += 1;
                cy.c.begin_cycle();
                let start = Instant::now();
                let reply = cy.c.handle_command(req);
                total += start.elapsed();
                assert!(reply.outcome().is_ok(), "goal rejected: {reply:?}");
                while cy.c.pop_event().is_some() {}
            }
            total
        });
    });

    // The largest plane goal: MAX_WAYPOINTS waypoints on a circle of 0.15 m
    // radius around the middle of the workspace, checked for reach at
    // 2·MAX_WAYPOINTS + 1 points in the cycle that accepts it.
    let circle: Vec<[f64; 2]> = (0..MAX_WAYPOINTS)
        .map(|i| {
            let a = i as f64 / MAX_WAYPOINTS as f64 * std::f64::consts::TAU;
            [0.65 + 0.15 * a.cos() - 0.15, 0.15 * a.sin()]
        })
        .collect();
    let big = CommandRequest::plane_move(1, 20.0, &circle).unwrap();
    let mut cy = Cycler::new();
    group.bench_function("goal_start_handle_command_max_waypoints", |b| {
        b.iter_custom(|iters| {
            let mut total = Duration::ZERO;
            for _ in 0..iters {
                cy.c.begin_cycle();
                let start = Instant::now();
                let reply = cy.c.handle_command(&big);
                total += start.elapsed();
                assert!(reply.outcome().is_ok(), "goal rejected: {reply:?}");
                while cy.c.pop_event().is_some() {}
            }
            total
        });
    });
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3))
        .sample_size(30);
    targets = bench_cycle
}
criterion_main!(benches);

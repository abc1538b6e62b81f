//! A counting global allocator proves that the control cycle allocates nothing
//! after start-up: 10,000 cycles of executing goals, with new goals, stops and
//! an e-stop/reset accepted along the way, every command arriving through the
//! loop's side of the bridge and every state sample and goal event leaving
//! through it, exactly as the loop thread does it.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

use mimic_config::DaemonConfig;
use mimic_daemon::backend::{Backend, SimBackend};
use mimic_daemon::bridge::Bridge;
use mimic_daemon::controller::Controller;
use mimic_daemon::intake::Intake;
use mimic_shm_types::{CommandKind, CommandRequest, GoalSpace, Mode, SceneSample};
use mimic_test_support::count_allocations;

#[test]
fn ten_thousand_cycles_of_goals_allocate_nothing() {
    let _shared = mimic_test_support::shared();
    let config = DaemonConfig::default();
    let mut backend = SimBackend::new(config.sim);
    let initial = backend.start().unwrap();
    let mut c = Controller::new(&config, backend, initial);

    // Every request is built before counting starts (building is the client's work).
    let star: Vec<[f64; 2]> = (0..10)
        .map(|i| {
            let r = if i % 2 == 0 { 0.12 } else { 0.05 };
            let a = std::f64::consts::PI * (0.5 + i as f64 / 5.0);
            [0.65 + r * a.cos(), r * a.sin()]
        })
        .collect();
    let plane = CommandRequest::plane_move(1, 1.5, &star).unwrap();
    let mut joints = c.setpoint().position;
    joints[0] += 0.3;
    joints[3] -= 0.4;
    let joint = CommandRequest::joint_move(2, 0.8, &[joints]).unwrap();
    let xs = [2.9, -0.05, 0.02, 0.0, 0.01];
    let ys = [0.0, 0.3, 0.0, -0.02, 0.0];
    let dct = CommandRequest::dct_move(3, GoalSpace::Plane, 1.2, 20, &[&xs, &ys]).unwrap();
    let stop = CommandRequest::new(CommandKind::Stop, 4);
    let estop = CommandRequest::new(CommandKind::Estop, 5);
    let reset = CommandRequest::new(CommandKind::Reset, 6);
    let mut bad = plane;
    bad.goal.points[3][0] = f64::NAN;
    let add = CommandRequest::add_obstacle(7, 0.6, 0.1, 0.05, 0.3).unwrap();
    let remove = CommandRequest::remove_obstacle(8, 1);
    let bridge = Bridge::default();
    let mut intake = Intake::new(config.period_s(), SceneSample::empty());
    // Warm up one cycle, then count.
    c.begin_cycle();
    c.end_cycle();

    let script = [
        &plane, &joint, &add, &dct, &bad, &plane, &stop, &dct, &estop, &reset, &remove, &joint,
    ];
    let mut next = 0;
    let mut accepted = 0;
    let mut moving_cycles = 0;
    let mut scheduled_done = 0;
    let ((), allocations) = count_allocations(|| {
        for cycle in 0..10_000u64 {
            c.begin_cycle();
            // A command every 900 cycles: goals preempt, stop and estop interrupt.
            if cycle % 900 == 0 {
                // The IPC thread's side (not counted in a real daemon, but it
                // does not allocate either).
                assert!(bridge.queue_request(next as u64, *script[next % script.len()]));
                next += 1;
                // And a stop scheduled 850 cycles ahead, every fourth time.
                if next % 4 == 0 {
                    let at = c.cycle() + 850;
                    assert!(bridge.queue_request(0, stop.at(at)));
                }
            }
            if c.mode() == Mode::Estopped && c.setpoint().is_at_rest() {
                assert!(bridge.queue_request(0, reset));
            }
            intake.run_cycle(
                &mut c,
                4,
                || bridge.take_request().map(|t| (t.ticket, t.request)),
                &mut |ticket, record| {
                    accepted += (record.reply.outcome().is_ok()
                        && record.request.kind == CommandKind::Move.code())
                        as u32;
                    scheduled_done += (record.request.at_cycle != 0) as u32;
                    bridge.send_handled(ticket, record);
                },
            );
            if let Some(scene) = intake.take_scene_change() {
                bridge.publish_scene(scene);
            }
            bridge.publish_state(*c.end_cycle());
            while let Some(event) = c.pop_event() {
                bridge.publish_event(event);
            }
            while bridge.take_handled().is_some() {}
            let _ = bridge.take_scene();
            while bridge.take_event().is_some() {}
            if cycle % 64 == 0 {
                while bridge.take_state().is_some() {}
            }
            moving_cycles += (c.mode() == Mode::Moving) as u32;
        }
    });
    println!("{accepted} moves accepted, {moving_cycles} cycles moving, {allocations} allocations");
    assert!(
        accepted >= 6,
        "the script must really run goals ({accepted} moves accepted)"
    );
    assert!(
        moving_cycles > 5_000,
        "goals must really execute ({moving_cycles} cycles moving)"
    );
    assert!(
        scheduled_done >= 2,
        "scheduled commands must really run ({scheduled_done})"
    );
    assert!(intake.scene().revision > 2, "the scene must really change");
    assert_ne!(c.mode(), Mode::Faulted);
    assert_eq!(allocations, 0, "the control cycle allocated");
}

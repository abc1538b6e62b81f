//! 01: a plane move on the controller, in-process, cycle by cycle.
//!
//! No daemon, no shared memory: the same `Controller` that `mimicd` runs,
//! over the simulated RX90, stepped by hand. Prints the end-effector path
//! every 100 cycles and where the arm ends.
//!
//! Run: `cargo run -p mimic-daemon --example 01_plane_move`

use mimic_config::DaemonConfig;
use mimic_daemon::backend::{Backend, SimBackend};
use mimic_daemon::controller::Controller;
use mimic_shm_types::{CommandRequest, GoalEventKind, Mode};

fn main() -> anyhow::Result<()> {
    let config = DaemonConfig::default();
    let mut backend = SimBackend::new(config.sim);
    let initial = backend.start()?;
    let mut controller = Controller::new(&config, backend, initial);

    // Three waypoints in the end-effector plane (metres, robot base frame), 2 s.
    let request = CommandRequest::plane_move(1, 2.0, &[[0.60, -0.15], [0.75, 0.0], [0.65, 0.15]])?;
    controller.begin_cycle();
    let reply = controller.handle_command(&request);
    reply.outcome()?;
    controller.end_cycle();
    println!("goal {} accepted at cycle {}", reply.goal_id, reply.cycle);

    let mut off_plane: f64 = 0.0;
    while controller.mode() == Mode::Moving {
        controller.begin_cycle();
        let s = *controller.end_cycle();
        off_plane = off_plane.max((s.ee[2] - config.sim.plane.z()).abs());
        if s.cycle % 100 == 0 {
            println!(
                "cycle {:5}  t {:5.2} s  ee ({:.4}, {:.4}, {:.4}) m",
                s.cycle, s.time_s, s.ee[0], s.ee[1], s.ee[2]
            );
        }
        while let Some(event) = controller.pop_event() {
            if event.kind == GoalEventKind::Finished.code() {
                println!(
                    "finished at cycle {}: ee ({:.6}, {:.6}) m",
                    event.cycle, event.ee[0], event.ee[1]
                );
            }
        }
    }
    println!(
        "largest distance from the plane while moving: {:.3} mm",
        off_plane * 1e3
    );
    Ok(())
}
